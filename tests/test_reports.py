"""The report writers compute their sentences: a synthetic result in which a finding reverses
reverses the text, and a missing value prints as missing (never as 0).

The results are built from real ideal-LIP runs of the benchmark plan (fast, in process), with
single fields replaced to reverse one finding at a time. The biped report is fed LIP runs in
place of biped runs: the writer only reads the recorded columns and the result objects.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import pytest

from cpmodel.cp_control import ControlMode
from cpmodel.gait import GaitPlan, default_gait
from cpmodel.simulation import SimulationResult, simulate_cp, simulate_preview
from verification.bench_report import MISSING, paper_findings, write_benchmark_report
from verification.benchmark import BenchmarkResult
from verification.biped.impact import ImpactStats
from verification.biped.push import PushRecovery, PushResponse
from verification.biped.report import biped_findings, write_biped_report
from verification.biped.results import BipedBenchResult
from verification.metrics import RunMetrics, compute_metrics

CONTROLLERS = ("cpt", "cps", "preview")


def _runs(plan: GaitPlan) -> dict[str, SimulationResult]:
    return {
        "cpt": simulate_cp(plan, ControlMode.CPT),
        "cps": simulate_cp(plan, ControlMode.CPS),
        "preview": simulate_preview(plan),
    }


@pytest.fixture(scope="module")
def lip() -> tuple[GaitPlan, dict[str, SimulationResult], dict[str, RunMetrics]]:
    plan = default_gait()
    runs = _runs(plan)
    return plan, runs, {c: compute_metrics(r, runs["cpt"]) for c, r in runs.items()}


def _bench(
    plan: GaitPlan, runs: dict[str, SimulationResult], metrics: dict[str, RunMetrics]
) -> BenchmarkResult:
    return BenchmarkResult(
        plan=plan,
        runs={(c, "nominal"): r for c, r in runs.items()},
        metrics={(c, "nominal"): m for c, m in metrics.items()},
    )


# ------------------------------------------------------------------------------ LIP report
def test_lip_report_missing_com_lag_is_missing(lip: tuple, tmp_path: Path) -> None:
    plan, runs, metrics = lip
    gone = {**metrics, "preview": replace(metrics["preview"], com_lag=None)}
    first = paper_findings(_bench(plan, runs, gone))[0]
    assert "delayed" in first["claim"]
    assert first["confirmed"] is None  # undecided, not "not confirmed" and not 0 ms
    assert f"nominal {MISSING}" in str(first["numbers"])
    text = write_benchmark_report(_bench(plan, runs, gone), tmp_path / "r.md").read_text()
    line = next(x for x in text.splitlines() if "action is delayed" in x)
    assert "**undecided**" in line and MISSING in line and " 0 ms" not in line


@pytest.mark.parametrize(("lag", "verdict"), [(0.12, True), (-0.12, False)])
def test_lip_report_delay_finding_follows_the_lag(lip: tuple, lag: float, verdict: bool) -> None:
    plan, runs, metrics = lip
    changed = {**metrics, "preview": replace(metrics["preview"], com_lag=lag)}
    first = paper_findings(_bench(plan, runs, changed))[0]
    assert first["confirmed"] is verdict
    assert f"nominal {1e3 * lag:.0f} ms" in str(first["numbers"])


@pytest.mark.parametrize("dT_min", [0.05, 0.02])
def test_lip_report_saturation_sentence_uses_the_plan(dT_min: float) -> None:
    """The "dT_min = ... ms, decays to ... %" sentence: from the plan's dT_min, its decay
    against the closed form exp(-ω dT_min / (e^(ω dT_min) - 1)) of eq. (15)."""
    plan = default_gait(dT_min=dT_min)
    runs = _runs(plan)
    metrics = {c: compute_metrics(r, runs["cpt"]) for c, r in runs.items()}
    found = {str(f["claim"]): f for f in paper_findings(_bench(plan, runs, metrics))}
    detail = str(next(f["detail"] for k, f in found.items() if k.startswith("CPS ends")))
    w = plan.omega
    decay = math.exp(-w * dT_min / math.expm1(w * dT_min))
    assert f"dT_min = {1e3 * dT_min:g} ms" in detail
    assert f"to {100 * decay:.0f} % over the last {1e3 * dT_min:g} ms" in detail


# ------------------------------------------------------------------------------ biped report
def _impact(controller: str, lead: float) -> ImpactStats:
    return ImpactStats(
        controller=controller, contact_lead=[lead] * 4, zmp_toward_middle=[0.004] * 4,
        zmp_peak_x=[0.01] * 4, zmp_peak_y=[0.02] * 4, zmp_rms_mid_x=0.001, zmp_rms_mid_y=0.002,
        cp_error_after_step=[0.003] * 4, zmp_margin_away=0.01,
    )  # fmt: skip


def _push(controller: str, force: float) -> PushRecovery:
    return PushRecovery(
        controller=controller, case="forward", direction="x", description="+x (forward)",
        t_start=2.0, duration=0.1, force=force, first_failing=force + 2.5,
        impulse=0.1 * force, tolerance=2.5, trials=[(0.0, True), (force, True)], wall_time=1.0,
    )  # fmt: skip


def _response(controller: str, fallen: bool, at_edge: float) -> PushResponse:
    return PushResponse(
        controller=controller, case="forward", force=150.0, fallen=fallen,
        fall_time=2.5 if fallen else None, cmd_at_edge=at_edge, meas_at_edge=at_edge,
        cp_error_at_step_end=0.01,
    )  # fmt: skip


def _biped(
    lip: tuple, *, lead: float = 0.04, forces: dict[str, float] | None = None,
    responses: list[PushResponse] | None = None, preview_lag: float | None = 0.1,
) -> BipedBenchResult:  # fmt: skip
    plan, runs, metrics = lip
    m = {**metrics, "preview": replace(metrics["preview"], com_lag=preview_lag)}
    extras = {c: {"fallen": False, "fall_time": None, "landing_errors": [0.001] * 5,
                  "max_landing_error": 0.001, "max_torso_tilt_deg": 0.3,
                  "final_true_com_error": 0.0006, "max_com_estimate_error": 0.001,
                  "real_time_factor": 1.0} for c in CONTROLLERS}  # fmt: skip
    res = BipedBenchResult(
        plan=plan, runs=dict(runs), metrics=m, lip_metrics=dict(metrics), biped_extras=extras,
        impacts={c: _impact(c, lead) for c in CONTROLLERS},
        pushes=[_push(c, f) for c, f in (forces or {}).items()],
        push_responses=list(responses or []),
    )  # fmt: skip
    return res


def _report(res: BipedBenchResult, tmp_path: Path) -> str:
    return write_biped_report(res, tmp_path / "report.md").read_text()


def test_biped_report_push_ranking_reverses(lip: tuple, tmp_path: Path) -> None:
    cpt_best = _report(_biped(lip, forces={"cpt": 90.0, "cps": 60.0, "preview": 50.0}), tmp_path)
    assert "forward: cpt (90.0 N)" in cpt_best
    assert "survives the largest push in every case, in agreement" in cpt_best
    assert "contradicts" not in cpt_best
    cps_best = _report(_biped(lip, forces={"cpt": 60.0, "cps": 90.0, "preview": 50.0}), tmp_path)
    assert "forward: cps (90.0 N)" in cps_best
    assert "is not the most robust in forward, which contradicts it" in cps_best
    assert "in agreement" not in cps_best


def test_biped_report_push_mechanism_follows_the_response(lip: tuple, tmp_path: Path) -> None:
    forces = {"cpt": 100.0, "cps": 90.0, "preview": 80.0}
    cpt_falls = [_response("cpt", True, 0.6), _response("cps", False, 0.2),
                 _response("preview", True, 0.5)]  # fmt: skip
    text = _report(_biped(lip, forces=forces, responses=cpt_falls), tmp_path)
    assert "at the foot edge more often than CPS's (60 % vs 20 %)" in text
    assert "CPS survived the common push while CPT fell" in text
    cps_falls = [_response("cpt", False, 0.1), _response("cps", True, 0.4),
                 _response("preview", True, 0.5)]  # fmt: skip
    text = _report(_biped(lip, forces=forces, responses=cps_falls), tmp_path)
    assert "at the foot edge not more often than CPS's (10 % vs 40 %)" in text
    assert "CPT survived, CPS fell: the common push does not separate them" in text
    assert "CPS survived the common push while CPT fell" not in text


@pytest.mark.parametrize(("lead", "phrase"), [(0.04, "40 ms before"), (-0.03, "30 ms after")])
def test_biped_report_impact_timing_follows_the_contact(
    lip: tuple, tmp_path: Path, lead: float, phrase: str
) -> None:
    text = _report(_biped(lip, lead=lead), tmp_path)
    line = next(x for x in text.splitlines() if x.startswith("- Swing-leg impact"))
    assert phrase in line
    assert ("experiment (premature impact)" in line) == (lead > 0)
    assert ("no premature impact" in line) == (lead < 0)
    impact = next(f for f in biped_findings(_biped(lip, lead=lead))
                  if str(f["claim"]).startswith("Fig. 14: the (premature)"))  # fmt: skip
    assert impact["biped"] is (lead > 0)  # the finding reverses with the contact time


def test_biped_report_missing_com_lag_is_missing(lip: tuple, tmp_path: Path) -> None:
    res = _biped(lip, preview_lag=None)
    first = biped_findings(res)[0]
    assert "delayed" in str(first["claim"]) and first["biped"] is None
    text = _report(res, tmp_path)
    row = next(x for x in text.splitlines() if x.startswith("| preview | biped |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[13] == MISSING  # COM lag column
    assert not re.search(r"\| 0 \|", row)


def test_diverging_lip_prediction_is_named_not_measured() -> None:
    """A LIP prediction whose loop diverged (RMS CP error 1 m or more: e.g. 1.8e6 m, seen
    with an identified lag of 85 ms) is reported as diverging, not as a size in mm."""
    from verification.biped.report import _rms_cp_text

    assert _rms_cp_text(0.0123) == "12.3 mm"
    assert _rms_cp_text(1.765e6) == "diverging (above 1 m)"
    assert _rms_cp_text(float("nan")) == f"{MISSING} mm"
