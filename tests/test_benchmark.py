"""Tests of the LIP walking benchmark (:mod:`verification.benchmark`, ``cpwalk bench``).

* every controller in every scenario of :data:`~verification.scenarios.SCENARIOS` keeps the
  commanded ZMP inside the support polygon (checked against polygons rebuilt from the recorded
  feet with SciPy) and ends as the analysis predicts (at rest; with a COM bias at the offset of
  eq. (23) or of the preview stabiliser's DC gain);
* the metrics on results with known errors, the COM lag of a time-shifted copy;
* the stability sweeps; bad input rejected with exit code 2 before anything runs; the files
  ``cpwalk bench`` writes (CSV schema of DESIGN.md, metrics.json, report.md, figures).
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import math
import re
from dataclasses import replace
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from cpmodel.errors import InvalidParameterError, InvalidPlanError
from cpmodel.gait import GaitPlan, default_gait
from cpmodel.simulation import CSV_COLUMNS, SimulationResult
from verification.bench_report import paper_findings
from verification.benchmark import (
    DT_SWEEP,
    LAG_SWEEP,
    SWEEP_EXTRA_TIME,
    check_controllers,
    run_benchmark,
    simulate_controller,
    sweep_dT,
    sweep_zmp_lag,
)
from verification.cli import main
from verification.metrics import com_lag, compute_metrics
from verification.scenarios import CONTROLLERS, SCENARIOS, Scenario, get_scenario

TS = 0.001  # control period [s]

#: The time-series schema, copied from DESIGN.md (independent of ``CSV_COLUMNS``).
DESIGN_COLUMNS = (
    "time", "com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "zmp_cmd_x", "zmp_cmd_y",
    "zmp_des_x", "zmp_des_y", "cp_x", "cp_y", "cp_des_x", "cp_des_y", "cp_ref_x", "cp_ref_y",
    "dT_now", "foot_left_x", "foot_left_y", "foot_left_z", "foot_right_x", "foot_right_y",
    "foot_right_z", "support", "step_index",
)  # fmt: skip

PAIRS = [(c, s) for s in SCENARIOS for c in CONTROLLERS]


@pytest.fixture(scope="module")
def plan() -> GaitPlan:
    return default_gait()


@pytest.fixture(scope="module")
def runs(plan: GaitPlan) -> dict[tuple[str, str], SimulationResult]:
    """Every controller in every benchmark scenario (18 runs, ~4 s: preview dominates)."""
    return {(c, s): simulate_controller(c, plan, SCENARIOS[s]) for c, s in PAIRS}


def _support_margin(r: SimulationResult) -> np.ndarray:
    """Signed distance [m] (> 0 inside) of ``zmp_cmd`` to the support polygon rebuilt from the
    recorded ``support`` and foot columns: the stance foot's rectangle in single support, the
    SciPy convex hull of both feet in double support."""
    p = r.plan.params
    hl, hw = 0.5 * p.foot_length, 0.5 * p.foot_width
    zmp = r.xy("zmp_cmd")
    support, step = r["support"], r["step_index"]
    feet = {s: np.column_stack([r[f"foot_{s}_x"], r[f"foot_{s}_y"]]) for s in ("left", "right")}
    out = np.full(len(zmp), np.nan)
    for side, code in (("left", 1), ("right", 2)):
        rows = support == code
        d = np.abs(zmp[rows] - feet[side][rows])
        out[rows] = np.minimum(hl - d[:, 0], hw - d[:, 1])
    for k in np.unique(step[support == 0]):
        rows = np.nonzero((support == 0) & (step == k))[0]
        corners = []
        for f in feet.values():
            assert np.ptp(f[rows], axis=0).max() == 0.0  # feet at rest in double support
            corners += [f[rows[0]] + [sx * hl, sy * hw] for sx in (-1, 1) for sy in (-1, 1)]
        eq = ConvexHull(np.array(corners)).equations  # unit outward normals: n.x + c <= 0
        out[rows] = -np.max(zmp[rows] @ eq[:, :2].T + eq[:, 2], axis=1)
    assert not np.any(np.isnan(out))
    return out


# ---------------------------------------------------------------------------------------------
# every controller, every scenario
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("controller", "scenario"), PAIRS, ids=[f"{c}-{s}" for c, s in PAIRS])
def test_commanded_zmp_stays_in_the_support_polygon(
    runs: dict, controller: str, scenario: str
) -> None:
    r = runs[(controller, scenario)]
    margin = _support_margin(r)
    # Tilting avoidance (CP controllers) and the Euclidean clamp (preview) put a clipped ZMP
    # exactly on an edge; computed in floating point, its signed distance is round-off of
    # coordinates ~0.5 m (measured >= -6e-17 m). -1e-12 m admits that and nothing physical.
    assert margin.min() >= -1e-12
    # the same figure from the metrics module (cpmodel.polygon vs SciPy / the rectangles)
    m = compute_metrics(r)
    assert m.min_zmp_cmd_margin == pytest.approx(margin.min(), abs=1e-12)


@pytest.mark.parametrize(("controller", "scenario"), PAIRS, ids=[f"{c}-{s}" for c, s in PAIRS])
def test_every_run_ends_as_analysed(runs: dict, controller: str, scenario: str) -> None:
    """At rest centred between the final feet; with a COM bias dx_c at the steady state of the
    loop: x_c - r = -e^(w dT) dx_c for CPT/CPS (eq. 23; CPS holds dT_min when standing), and
    k_x/(1 - k_x) dx_c for preview (its stabiliser p = p_ref + k_x (c_m - c_ref) + ...)."""
    r = runs[(controller, scenario)]
    plan = r.plan
    bias = np.asarray(SCENARIOS[scenario].com_bias)
    if controller == "preview":
        kx = r.meta["stabilizer"].gain_position
        offset = kx / (1.0 - kx) * bias
    else:
        offset = -math.exp(plan.omega * plan.params.dT) * bias  # dT = dT_min = 0.05 s
    com_true = r.xy("com")[-1] - bias
    # after 2 s of final double support the COM transient (rate omega) is down to ~5e-5 m
    np.testing.assert_allclose(com_true - plan.rest_point, offset, rtol=0, atol=1e-4)
    m = compute_metrics(r)
    assert m.stable
    assert m.final_com_speed < 1e-3  # measured <= 1.9e-4 m/s
    assert m.final_com_error == pytest.approx(np.linalg.norm(com_true - plan.rest_point),
                                              abs=1e-15)  # fmt: skip
    assert m.ends_at_rest == (not np.any(bias))


# ---------------------------------------------------------------------------------------------
# metrics on results with known errors
# ---------------------------------------------------------------------------------------------


def _with(r: SimulationResult, **columns: np.ndarray) -> SimulationResult:
    return replace(r, columns={**r.columns, **columns})


def test_metrics_of_known_errors(plan: GaitPlan) -> None:
    from cpmodel.cp_control import CptReference

    base = simulate_controller(
        "cpt", plan, SCENARIOS["nominal"], cpt_reference=CptReference.EXTRAPOLATE
    )
    m0 = compute_metrics(base)
    assert m0.max_cp_error < 1e-12  # the run is on the plan (eq. 12 claim)
    assert m0.max_zmp_tracking_error == 0.0  # ideal plant: p(t_k) = p_cmd(t_{k-1}) exactly
    dx, dy = 0.003, -0.004  # a CP offset of 5 mm
    off = _with(base, cp_x=base["cp_x"] + dx, cp_y=base["cp_y"] + dy,
                zmp_x=base["zmp_x"] + 0.002)  # fmt: skip
    m = compute_metrics(off)
    # round-off of the base run's 2e-15 m error only
    assert m.rms_cp_error == pytest.approx(0.005, abs=1e-12)
    assert m.max_cp_error == pytest.approx(0.005, abs=1e-12)
    assert m.rms_cp_error_x == pytest.approx(abs(dx), abs=1e-12)
    assert m.rms_cp_error_y == pytest.approx(abs(dy), abs=1e-12)
    assert len(m.cp_error_end_of_step) == plan.n_phases - 1
    assert len(m.cp_error_mid_step) == plan.params.n_steps
    np.testing.assert_allclose(m.cp_error_end_of_step, 0.005, atol=1e-12)
    np.testing.assert_allclose(m.cp_error_mid_step, 0.005, atol=1e-12)
    # the real ZMP 2 mm off the command it follows
    assert m.rms_zmp_tracking_error == pytest.approx(0.002, abs=1e-12)
    assert m.max_zmp_tracking_error == pytest.approx(0.002, abs=1e-12)
    # the commanded ZMP is untouched: excursion and margins as before
    assert m.max_zmp_excursion == m0.max_zmp_excursion < 1e-12
    assert m.min_zmp_cmd_margin == m0.min_zmp_cmd_margin == pytest.approx(plan.zmp_margin)
    assert m.stable and m.projection_active_fraction == 0.0 and m.projection_episodes == 0
    # a CP error above the divergence limit marks the run unstable
    assert not compute_metrics(off, divergence_limit=0.004).stable


def test_run_outcome_is_the_metrics_subset(plan: GaitPlan, runs: dict) -> None:
    """The campaign's outcome equals compute_metrics' figures, and the first divergence time
    is the sample where a CP error ramp crosses the limit (known from the ramp)."""
    from verification.metrics import run_outcome

    for name in ("cpt", "cps"):
        r = runs[(name, "lag")]
        m, o = compute_metrics(r), run_outcome(r)
        assert (o.max_cp_error, o.min_zmp_margin, o.final_com_error, o.stable) == (
            m.max_cp_error, m.min_zmp_margin, m.final_com_error, m.stable)
        assert math.isnan(o.first_divergence_time)
    from cpmodel.cp_control import CptReference

    base = simulate_controller(  # on the plan: CP error < 1e-12 m
        "cpt", plan, SCENARIOS["nominal"], cpt_reference=CptReference.EXTRAPOLATE
    )
    t = base.time
    ramp = np.where(t > 2.0, (t - 2.0) * 0.25, 0.0)  # 0.25 m/s: 0.5 m at t = 4.0 s
    o = run_outcome(_with(base, cp_x=base["cp_x"] + ramp))
    i = int(np.flatnonzero(ramp >= 0.5)[0])
    assert o.first_divergence_time == pytest.approx(4.0, abs=2 * TS)
    assert o.first_divergence_time == t[i] and not o.stable


@pytest.mark.parametrize("shift", [37, 0, -25], ids=["later", "same", "earlier"])
def test_com_lag_of_a_shifted_copy(plan: GaitPlan, runs: dict, shift: int) -> None:
    ref = runs[("cpt", "nominal")]
    x = ref["com_x"]
    if shift >= 0:  # the copy moves `shift` samples later (it stands still before)
        moved = np.concatenate([np.full(shift, x[0]), x[: len(x) - shift]])
    else:
        moved = np.concatenate([x[-shift:], np.full(-shift, x[-1])])
    copy = _with(ref, com_x=moved)
    assert com_lag(copy, ref) == pytest.approx(shift * TS, abs=1e-12)
    assert com_lag(ref, copy) == pytest.approx(-shift * TS, abs=1e-12)
    assert compute_metrics(copy, ref).com_lag == pytest.approx(shift * TS, abs=1e-12)


# ---------------------------------------------------------------------------------------------
# sweeps
# ---------------------------------------------------------------------------------------------


def test_sweep_zmp_lag_marks_the_stability_limit(plan: GaitPlan) -> None:
    w = plan.omega
    values = (0.05, 0.32)  # below and above 1/omega = 0.2856 s
    pts = sweep_zmp_lag(plan, values=values, controllers=("cpt", "cps"))
    assert [(p.controller, p.value) for p in pts] == list(itertools.product(("cpt", "cps"), values))
    for p in pts:
        assert p.parameter == "zmp_lag" and p.zmp_lag == p.value
        assert p.stable == (p.value < 1.0 / w), p
        if p.stable:
            assert p.max_cp_error < 0.05 and p.final_com_error < 1e-3
        else:
            # diverged during the 2 s added after the plan (measured > 1e7 m)
            assert p.max_cp_error > 1.0
        assert set(p.to_dict()) == {
            "controller", "parameter", "value", "zmp_lag", "stable", "max_cp_error",
            "min_zmp_margin", "projection_active_fraction", "final_com_error",
        }  # fmt: skip


def test_sweep_dT_structure(plan: GaitPlan) -> None:
    values, lags = (0.02, 0.3), (0.0, 0.05)
    pts = sweep_dT(plan, values=values, zmp_lags=lags)
    assert [(p.zmp_lag, p.value) for p in pts] == list(itertools.product(lags, values))
    assert all(p.controller == "cpt" and p.parameter == "dT" and p.stable for p in pts)
    # a sweep point is the metrics of the same run done by hand
    run = simulate_controller("cpt", plan, Scenario("lag0.0", "", zmp_lag=0.0), dT=0.3,
                              extra_time=SWEEP_EXTRA_TIME)  # fmt: skip
    m = compute_metrics(run)
    p = pts[1]
    assert (p.max_cp_error, p.min_zmp_margin, p.final_com_error) == (
        m.max_cp_error, m.min_zmp_margin, m.final_com_error,
    )  # fmt: skip
    assert run.time[-1] == pytest.approx(plan.duration + SWEEP_EXTRA_TIME)
    # a larger dT is a lower gain K = 1/(1 - e^(-w dT)): the CP leaves the reference further
    # (ideal plant: measured 4.0 mm at 20 ms vs 55.9 mm at 0.3 s)
    assert pts[1].max_cp_error > 5.0 * pts[0].max_cp_error


# ---------------------------------------------------------------------------------------------
# bad input: CLI (exit code 2, the parameter named on stderr, nothing written) and Python API
# ---------------------------------------------------------------------------------------------

_BENCH = ["bench", "--quiet", "--no-sweeps", "--no-figures", "--scenario", "nominal",
          "--controller", "cpt"]  # fmt: skip


@pytest.mark.parametrize(
    ("args", "name"),
    [
        (["--scenario", "bogus"], "scenario"),
        (["--scenario", "nominal", "lag", "Nominal"], "scenario"),
        (["--controller", "bogus"], "controller"),
        (["--controller", "cpt", "mpc"], "controller"),
        (["--step-time", "0.05"], "step_time"),  # == dT_min
        (["--step-time", "0.03"], "step_time"),
        (["--dT-min", "0.8"], "step_time"),  # step_time = 0.8 <= dT_min
        (["--n-steps", "-1"], "n_steps"),
        (["--step-width", "0.1"], "step_width"),  # feet 0.12 m wide overlap
        (["--step-width", "-0.2"], "step_width"),
        (["--step-length", "2.0"], "step_length"),
        (["--dT", "0"], "dT"),
        (["--dT-min", "-0.01"], "dT_min"),
        (["--zmp-lag", "1.5"], "zmp_lag"),
        (["--zmp-lag", "-0.01"], "zmp_lag"),
        (["--zmp-lag", "nan"], "zmp_lag"),
        (["--com-bias", "0.6", "0"], "com_bias"),
        (["--com-bias", "0", "inf"], "com_bias"),
    ],
    ids=lambda v: "_".join(v) if isinstance(v, list) else v,
)
def test_cli_rejects_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], name: str
) -> None:
    out = tmp_path / "out"
    argv = [*_BENCH, "--out", str(out), *args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("cpwalk bench: error: ")
    assert f"`{name}`" in err
    assert not out.exists()  # rejected before anything ran


@pytest.mark.parametrize(
    ("args", "option"),
    [(["--eos-method", "spline"], "--eos-method"), (["--n-steps", "2.5"], "--n-steps"),
     (["--zmp-lag", "fast"], "--zmp-lag"), (["--com-bias", "0.1"], "--com-bias")],
    ids=["eos_method", "n_steps_float", "zmp_lag_text", "com_bias_one_value"],
)  # fmt: skip
def test_cli_argument_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], option: str
) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*_BENCH, "--out", str(tmp_path / "out"), *args])
    assert exc.value.code == 2  # argparse's usage error, the same exit code
    assert option in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_cli_rejects_a_huge_dT(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*_BENCH, "--out", str(tmp_path / "out"), "--dT", "1000"]) == 2
    assert "`dT`" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("call", "error", "name"),
    [
        (lambda: get_scenario("bogus"), InvalidParameterError, "scenario"),
        (lambda: check_controllers(["cpt", "bogus"]), InvalidParameterError, "controller"),
        (lambda: Scenario("x", "", zmp_lag=1.5).plant(), InvalidParameterError, "zmp_lag"),
        (lambda: Scenario("x", "", zmp_lag=-0.1).plant(), InvalidParameterError, "zmp_lag"),
        (lambda: Scenario("x", "", com_bias=(0.0, 0.6)).plant(), InvalidParameterError,
         "com_bias"),
        (lambda: Scenario("x", "", com_bias=(0.1,)).plant(), InvalidParameterError, "com_bias"),
        (lambda: Scenario("x", "", mass=0.0).plant(), InvalidParameterError, "mass"),
        (lambda: Scenario("x", "").plant(com_height=-0.8), InvalidParameterError, "com_height"),
        (lambda: default_gait(step_time=0.05), InvalidPlanError, "step_time"),
        (lambda: default_gait(n_steps=-1), InvalidParameterError, "n_steps"),
        (lambda: default_gait(step_width=0.12), InvalidPlanError, "step_width"),
        (lambda: default_gait(final_ds_time=0.01), InvalidPlanError, "final_ds_time"),
        (lambda: default_gait(stride=0.1), InvalidParameterError, "overrides"),
        (lambda: simulate_controller("mpc", default_gait(), SCENARIOS["nominal"]),
         InvalidParameterError, "controller"),
    ],
    ids=["scenario", "controllers", "lag_high", "lag_negative", "bias_high", "bias_shape",
         "mass", "com_height", "step_time", "n_steps", "feet_overlap", "final_ds_time",
         "unknown_gait_field", "simulate_controller"],
)  # fmt: skip
def test_api_rejects_bad_input(call, error: type, name: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(error, match=re.escape(f"`{name}`")):
        call()


@pytest.mark.parametrize(
    "kwargs",
    [{"scenarios": ["nominal", "bogus"]}, {"controllers": ["cpt", "bogus"]}],
    ids=["scenario", "controller"],
)
def test_run_benchmark_validates_before_running(tmp_path: Path, kwargs: dict) -> None:
    out = tmp_path / "out"
    with pytest.raises(InvalidParameterError, match=r"`(scenario|controller)`"):
        run_benchmark(out, sweeps=False, figures=False, progress=False, **kwargs)
    assert not out.exists()


def test_cli_bench_without_steps(tmp_path: Path) -> None:
    assert main([*_BENCH, "--out", str(tmp_path / "out"), "--n-steps", "0"]) == 0
    assert "nan" not in (tmp_path / "out" / "report.md").read_text()


# ---------------------------------------------------------------------------------------------
# cpwalk bench end to end
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bench_out(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, str]:
    """``cpwalk bench --out tmp --scenario nominal --controller cpt --no-sweeps --quiet``."""
    out = tmp_path_factory.mktemp("bench")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(["bench", "--out", str(out), "--scenario", "nominal", "--controller", "cpt",
                     "--no-sweeps", "--quiet"])  # fmt: skip
    return out, code, stdout.getvalue()


def test_bench_cli_writes_the_csv_schema(bench_out: tuple, plan: GaitPlan, runs: dict) -> None:
    out, code, stdout = bench_out
    assert code == 0
    assert "cpwalk bench: 2 runs" in stdout  # cpt and the eq. (12) check (cpt_extrapolate)
    assert sorted(p.name for p in (out / "csv").iterdir()) == [
        "cpt_extrapolate_nominal.csv", "cpt_nominal.csv",
    ]  # fmt: skip
    path = out / "csv" / "cpt_nominal.csv"
    header = path.read_text().split("\n", 1)[0].split(",")
    assert tuple(header[: len(DESIGN_COLUMNS)]) == DESIGN_COLUMNS == CSV_COLUMNS
    assert len(set(header)) == len(header)
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    # one row per control period, t_k = k Ts, over the whole plan
    n = round(plan.duration / TS) + 1
    assert data.shape == (n, len(header))
    np.testing.assert_allclose(data[:, 0], np.arange(n) * TS, rtol=0, atol=1e-12)
    # the file holds the in-process run to repr precision (deterministic, same evaluator)
    mem = runs[("cpt", "nominal")]
    assert header == mem.column_names()
    for j, name in enumerate(header):
        np.testing.assert_array_equal(data[:, j], np.asarray(mem[name], dtype=float), name)


def test_bench_cli_writes_metrics_report_and_figures(bench_out: tuple) -> None:
    out, code, _ = bench_out
    assert code == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) >= {"plan", "runs", "realtime_factor", "sweeps", "extras"}
    assert set(metrics["runs"]) == {"cpt/nominal", "cpt_extrapolate/nominal"}
    run = metrics["runs"]["cpt/nominal"]
    assert run["stable"] is True
    assert all(math.isfinite(v) for v in run.values() if isinstance(v, float))
    assert metrics["extras"]["cpt_extrapolate_max_zmp_deviation"] < 1e-12
    assert metrics["sweeps"] == []
    report = (out / "report.md").read_text()
    for section in ("## Metrics", "## The ideal LIP: the paper's claim for eq. (12)",
                    "## The paper's qualitative findings (Sec. V-A)", "## Speed", "## Figures"):
        assert section in report  # fmt: skip
    assert "| nominal | cpt |" in report
    assert "nan" not in report.lower()
    figures = sorted((out / "figures").iterdir())
    assert {f.name for f in figures} >= {"cpt_modes.png", "fig13_nominal.png", "top_nominal.png"}
    for f in figures:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f.stat().st_size > 20_000  # measured 39-76 kB
        img = matplotlib.image.imread(f)
        assert min(img.shape[:2]) > 300 and float(np.std(img[..., :3])) > 0.05  # not blank
        assert f"figures/{f.name}" in report


def _strict_json(text: str) -> object:
    def reject(const: str) -> None:
        raise ValueError(f"{const} in metrics.json")

    return json.loads(text, parse_constant=reject)


def test_bench_metrics_json_is_strict_json(bench_out: tuple) -> None:
    _strict_json((bench_out[0] / "metrics.json").read_text())


# ---------------------------------------------------------------------------------------------
# the whole benchmark once (~15 s)
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_full_benchmark(tmp_path: Path) -> None:
    res = run_benchmark(tmp_path, progress=False, figures=False)
    plan = res.plan
    assert set(res.metrics) == {*PAIRS, ("cpt_extrapolate", "nominal")}
    assert res.extras["cpt_extrapolate_max_zmp_deviation"] < 1e-12
    for key, m in res.metrics.items():
        assert m.stable, key
        assert m.min_zmp_cmd_margin >= -1e-12, key
    # sweeps: dT x (ideal, lag) for CPT, the lag sweep for every controller
    dts = [(p.zmp_lag, p.value) for p in res.sweeps if p.parameter == "dT"]
    assert dts == list(itertools.product((0.0, 0.05), DT_SWEEP))
    lags = [(p.controller, p.value) for p in res.sweeps if p.parameter == "zmp_lag"]
    assert lags == list(itertools.product(CONTROLLERS, LAG_SWEEP))
    for p in res.sweeps:
        if p.zmp_lag > 1.0 / plan.omega:
            assert not p.stable, p  # T > 1/omega: every controller falls
        if p.zmp_lag == 0.0 and p.value <= 0.3:
            # the ideal plant walks with every lag-sweep controller and with dT up to 0.3 s
            # (CPT with its default next-phase target falls for dT >= 0.5 s: the ZMP then
            # departs for most of each step and tilting avoidance saturates)
            assert p.stable, p
    # the paper's findings: the table is complete, two hold on the LIP unconditionally
    findings = paper_findings(res)
    assert len(findings) == 5
    assert all({"claim", "numbers", "confirmed"} <= set(f) for f in findings)
    by_claim = {f["claim"]: f["confirmed"] for f in findings}
    assert by_claim["CPT tracks the reference best (smallest CP error)"] is True
    assert by_claim["CPS deviates more than CPT mid-step"] is True
    report = (tmp_path / "report.md").read_text()
    for f in findings:
        verdict = "**confirmed**" if f["confirmed"] else "**not confirmed**"
        assert f"- {f['claim']}: {verdict}." in report
    assert report.count("\n| cpt | dT |") == len(DT_SWEEP) * 2
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert len(metrics["runs"]) == len(PAIRS) + 1
    assert len(metrics["sweeps"]) == len(res.sweeps) == 2 * len(DT_SWEEP) + 3 * len(LAG_SWEEP)
    assert len(list((tmp_path / "csv").iterdir())) == len(PAIRS) + 1
