"""Tests of the multibody biped benchmark (``cpwalk biped``, :mod:`verification.biped`).

One quick benchmark (``quick=True``: the three controllers on the biped, k_z = 0 for CPT, the
LIP through the FMUs, one push search with a 20 N tolerance, a small GIF) is shared by the
tests of the module. Each test checks a real property against a second computation: the
analytic quantities against :mod:`verification.analysis` and the closed form of eq. (28),
the fit quality against an own first-order simulation, the FMU LIP against the in-process
LIP, the push search against two fresh simulations.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from cpmodel.biped import simulate_biped
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import default_gait
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import CSV_COLUMNS, PushProfile, simulate_cp
from verification.analysis import closed_loop_poles
from verification.biped.bench import run_biped_bench
from verification.biped.identification import identify_lag
from verification.biped.prediction import run_lip
from verification.biped.push import push_recovery, push_response
from verification.biped.render import render_biped
from verification.biped.report import biped_findings
from verification.biped.results import BipedBenchResult
from verification.cli import main

pytestmark = pytest.mark.mujoco


@pytest.fixture(scope="module")
def bench(
    tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path
) -> tuple[BipedBenchResult, Path]:
    """The quick benchmark; its LIP runs use the session's pythonfmu FMUs (tests/conftest.py)
    instead of building the same FMUs again into the output folder."""
    out = tmp_path_factory.mktemp("biped_bench")
    res = run_biped_bench(out, quick=True, progress=False, push_workers=1, fmu_dir=fmu_dir)
    return res, out


def _strict_json(text: str) -> object:
    def refuse(name: str) -> object:
        raise ValueError(f"non-strict JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def _bisect(pred: Callable[[float], bool], lo: float, hi: float, n: int = 80) -> float:
    """Boundary of ``pred`` in [lo, hi] (``pred(lo)`` true, ``pred(hi)`` false), bisection."""
    assert pred(lo) and not pred(hi)
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if pred(mid) else (lo, mid)
    return 0.5 * (lo + hi)


def _complex_poles(omega: float, dT: float, T: float) -> bool:
    poles = closed_loop_poles(omega, dT, T)
    return bool(np.max(np.abs(poles.imag)) > 1e-7 * np.max(np.abs(poles)))


def _stable(omega: float, dT: float, T: float) -> bool:
    return bool(np.max(closed_loop_poles(omega, dT, T).real) < 0.0)


def _zoh_lag(cmd: np.ndarray, p0: float, T: float, Ts: float) -> np.ndarray:
    """Own ZOH recurrence of eq. (24), p[k+1] = a p[k] + (1 - a) cmd[k] (the module filters)."""
    a = math.exp(-Ts / T) if T > 0.0 else 0.0
    out = np.empty(len(cmd))
    p = float(p0)
    for k, c in enumerate(cmd):
        out[k] = p
        p = a * p + (1.0 - a) * float(c)
    return out


# ------------------------------------------------------------------------------ outputs
@pytest.mark.slow
@pytest.mark.fmu
def test_report_metrics_figures_and_csv(bench: tuple[BipedBenchResult, Path]) -> None:
    res, out = bench
    report = (out / "report.md").read_text()
    for heading in ("## Metrics: biped vs. LIP", "## The paper's findings",
                    "## Model-based-design loop", "## Push recovery", "## Rendering"):  # fmt: skip
        assert heading in report, heading
    data = _strict_json((out / "metrics.json").read_text())  # NaN/Infinity refused
    assert isinstance(data, dict)
    assert set(data["biped"]) == set(data["lip"]) == {"cpt", "cps", "preview"}
    assert len(data["zmp_lag_identification"]) == len(res.lags) == 4  # 3 at k_z = 3, CPT k_z = 0
    for name in ("fig14_biped", "fig13_lip", "fig13_vs_fig14", "zmp_impact", "zmp_lag_fit",
                 "lip_prediction", "push_recovery"):  # fmt: skip
        png = out / "figures" / f"{name}.png"
        assert png.read_bytes()[:4] == b"\x89PNG", name
    with (out / "csv" / "biped_cpt.csv").open() as fh:
        header = fh.readline().strip().split(",")
    assert header[: len(CSV_COLUMNS)] == list(CSV_COLUMNS)  # DESIGN.md schema first
    assert {"com_true_x", "torso_tilt", "fallen"} <= set(header)
    # every finding is decided (True/False) or marked not applicable (None) per plant
    assert len(biped_findings(res)) >= 8  # type: ignore[arg-type]
    for f in data["findings"]:
        assert f["lip"] in (True, False, None) and f["biped"] in (True, False)
    # the biped walked the benchmark with all three controllers at the default k_z
    for c in ("cpt", "cps", "preview"):
        assert not res.biped_extras[c]["fallen"]
        # measured <= 0.91 mm (tests/test_biped.py::test_benchmark_walk)
        assert res.biped_extras[c]["max_landing_error"] < 3e-3  # type: ignore[operator]


# ------------------------------------------------------------------------------ MBD loop
@pytest.mark.slow
@pytest.mark.fmu
def test_identified_lag_and_analysis_are_consistent(bench: tuple[BipedBenchResult, Path]) -> None:
    res, _ = bench
    for x in res.lags:
        assert x.fit.T >= 0.0 and 0.0 <= x.fit.r_squared <= 1.0
        w, T = x.omega, x.fit.T
        # eq. (28) (closed form in verification.analysis) vs. a bisection on the poles that
        # python-control computes from the CasADi state-space model of (26): dT_crit is the
        # dT at which the complex pair becomes real (measured agreement ~1e-14 relative)
        d_bisect = _bisect(lambda d, w=w, T=T: _complex_poles(w, d, T), 1e-6, 0.5)
        assert x.dT_crit == pytest.approx(d_bisect, rel=1e-9, abs=1e-12)
        assert x.real_poles == (not _complex_poles(w, x.dT, T))
        # the stability limit 1/w (lag_limit, lag_margin) vs. a bisection on T of the real
        # part of the poles at the law's dT (measured agreement ~1e-16 relative)
        t_limit = _bisect(lambda t, w=w, d=x.dT: _stable(w, d, t), 0.0, 2.0 / w)
        assert x.lag_limit == pytest.approx(t_limit, rel=1e-9)
        assert x.lag_margin == pytest.approx(t_limit - T, rel=1e-9, abs=1e-12)
        assert x.stable == _stable(w, x.dT, T) == all(re < 0.0 for re, _ in x.poles)
        # r^2 recomputed with an own ZOH recurrence (identify_zmp_lag uses scipy's lfilter)
        run = res.sweep_runs[(x.controller, x.zmp_feedback)]
        sel = (run.time >= x.t_min) & (run.time <= x.t_max)
        ss_res = ss_tot = 0.0
        for ax in "xy":
            p = run[f"zmp_{ax}"][sel]
            model = _zoh_lag(run[f"zmp_cmd_{ax}"][sel], p[0], T, run.Ts)
            ss_res += float(np.sum((model - p) ** 2))
            ss_tot += float(np.sum((p - p.mean()) ** 2))
        assert 1.0 - ss_res / ss_tot == pytest.approx(x.fit.r_squared, abs=1e-12)
    nominal = res.lag("cpt", 3.0)
    # measured: T = 0.2-0.8 ms with r^2 >= 0.996 at k_z = 3 (an almost lag-free inner loop)
    assert nominal.fit.T < 5e-3 and nominal.fit.r_squared > 0.99 and nominal.real_poles
    weak = res.lag("cpt", 0.0)
    # k_z = 0: the robot falls (measured ~3.4 s); identified on [0, 2.4 s] only
    assert weak.fall_time is not None and weak.t_max <= min(2.4, weak.fall_time - 0.5) + 1e-12
    assert weak.fit.T > nominal.fit.T and weak.fit.r_squared < nominal.fit.r_squared


@pytest.mark.slow
@pytest.mark.fmu
def test_lip_prediction_of_the_biped(bench: tuple[BipedBenchResult, Path]) -> None:
    res, _ = bench
    plan = res.plan
    for x in res.predictions:
        vals = (x.rms_com_x, x.rms_com_y, x.rms_cp_x, x.rms_cp_y, x.rms_com, x.rms_cp)
        assert all(math.isfinite(v) and v >= 0.0 for v in vals)
        if x.zmp_feedback == 3.0:
            # measured (quick run): RMS COM <= 2.4 mm, RMS CP <= 4.1 mm (CPS the largest).
            # Bounds with ~2x head room; 5 mm COM is 5 % of the step length, i.e. the LIP
            # still predicts the multibody walk, which a model error would break at once.
            assert x.rms_com < 5e-3 and x.rms_cp < 10e-3, x
        else:
            # k_z = 0 before the fall: measured RMS CP ~30 mm; the LIP stays bounded
            assert x.rms_cp < 0.1, x
    # the FMU LIP (fmpy master) vs. the in-process LIP with the identified lag
    T = res.lag("cps", 3.0).fit.T
    fmu_run = res.lip_runs[("cps", "Tid")]
    local = run_lip("cps", plan, T, backend="inprocess", extra_time=0.5)
    for name in ("com_x", "com_y", "cp_x", "cp_y", "zmp_cmd_y"):
        # same arithmetic in both paths: round-off only
        np.testing.assert_allclose(fmu_run[name], local[name], rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------ pushes
@pytest.mark.slow
@pytest.mark.fmu
def test_push_search_brackets_the_limit(bench: tuple[BipedBenchResult, Path]) -> None:
    res, _ = bench
    (found,) = res.pushes  # quick: CPT, forward, 20 N tolerance
    assert found.controller == "cpt" and found.direction == "x" and found.force > 0.0
    assert found.first_failing is not None and found.first_failing - found.force <= 20.0
    # two fresh simulations: the force survives, 1.5 times it does not (1.5 F exceeds the
    # first failing force because the tolerance, 20 N, is below F / 2)
    assert 1.5 * found.force > found.first_failing
    plan = res.plan
    push = PushProfile((found.force, 0.0), found.t_start, found.duration)
    run = simulate_biped(plan, "cpt", push=push, extra_time=1.0, record_qpos=False)
    assert not run.meta["fallen"]
    over = push_response(plan, "cpt", "forward", 1.5 * found.force)
    assert over.fallen and over.fall_time is not None and over.fall_time > found.t_start
    # the mechanism the report describes: after the push CPT's command sits on the foot edge
    # (measured: ~60 % of the rest of the step at 100 N; the nominal walk: ~6 %)
    assert over.cmd_at_edge > 0.2 and over.meas_at_edge > 0.2
    assert found.impulse == pytest.approx(found.force * 0.1, rel=1e-12)


@pytest.mark.slow
def test_push_recovery_by_stepping_section(
    bench: tuple[BipedBenchResult, Path], tmp_path: Path
) -> None:
    """The section of the full ``cpwalk biped`` (not run in quick mode): the torque-controlled
    biped under the forward push, fixed footholds and location + timing. A coarse search here
    (bisection to 50 N from [0, 400] N; measured 100 N fixed, 250 N stepping, for CPS),
    whose records carry the plan's adjustment and the plant's torque control; the report
    shows the table and the ratio of the two figures."""
    from dataclasses import replace

    from cpmodel.biped import biped_gait
    from cpmodel.gait import GaitPlan
    from verification.biped.report import write_biped_report

    res, _ = bench
    got = []
    for adjust in ("fixed", "timing"):
        plan = GaitPlan.from_parameters(replace(biped_gait(res.plan.params),
                                                step_adjustment=adjust))  # fmt: skip
        (x,) = push_recovery(plan, ["cps"], ["forward"], tolerance=50.0, high=400.0,
                             workers=1, torque_control=True)  # fmt: skip
        assert x.torque_control and x.step_adjustment == adjust
        got.append(x)
    fixed, stepping = got
    assert stepping.force >= fixed.force + 100.0
    report = write_biped_report(replace(res, pushes_stepping=got), tmp_path / "report.md")
    text = report.read_text()
    assert "## Push recovery by stepping (torque control)" in text
    ratio = stepping.force / fixed.force
    assert f"CPS {ratio:.1f}×" in text
    assert f"| cps | location + timing | {stepping.force:.1f} |" in text


# ------------------------------------------------------------------------------ render
@pytest.mark.slow
@pytest.mark.fmu
def test_render_gif_and_key_frames(bench: tuple[BipedBenchResult, Path]) -> None:
    from cpmodel.biped.render import available_backend

    if available_backend() is None:
        pytest.skip("no headless OpenGL (EGL/OSMesa); apt-get install libegl1 libgl1 libosmesa6")
    res, out = bench
    assert res.render is not None
    gif = res.render.gif
    assert gif.parent == out / "render" and gif.stat().st_size > 1000
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    assert res.render.n_frames > 10  # 7.3 s at 8 fps
    assert len(res.render.key_frames) == 3
    for png in res.render.key_frames:
        assert png.read_bytes()[:4] == b"\x89PNG"


def test_render_needs_recorded_configurations() -> None:
    lip = simulate_cp(default_gait(n_steps=1))  # a LIP run: no qpos
    with pytest.raises(InvalidParameterError, match="run"):
        render_biped(lip, "unused")


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"controllers": ["foo"]}, "controller"),
        ({"controllers": []}, "controllers"),
        ({"render_controller": "bar"}, "controller"),
        ({"lip_backend": "matlab"}, "lip_backend"),
        ({"zmp_feedbacks": [20.0]}, "zmp_feedback"),
        ({"push_tolerance": 0.0}, "push_tolerance"),
        ({"push_cases": ["backflip"]}, "push case"),
    ],
    ids=["controller", "no-controllers", "render-controller", "backend", "kz", "tolerance",
         "push-case"],
)  # fmt: skip
def test_bad_bench_arguments(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        run_biped_bench(None, progress=False, **kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"tolerance": -1.0}, "tolerance"), ({"high": 0.0}, "high"),
     ({"cases": ["nope"]}, "push case"), ({"controllers": ["x"]}, "controller"),
     ({"workers": 0}, "workers")],
    ids=["tolerance", "high", "case", "controller", "workers"],
)  # fmt: skip
def test_bad_push_arguments(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        push_recovery(**kwargs)  # type: ignore[arg-type]


def test_lip_fmu_backend_needs_a_directory() -> None:
    with pytest.raises(InvalidParameterError, match="fmu_dir"):
        run_lip("cpt", default_gait(), 0.01, backend="fmu")
    with pytest.raises(InvalidParameterError, match="backend"):
        run_lip("cpt", default_gait(), 0.01, backend="simulink")  # type: ignore[arg-type]


def test_cli_rejects_an_unknown_controller(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["render", "--controller", "foo"])
    assert exc.value.code == 2 and "invalid choice" in capsys.readouterr().err


@pytest.mark.parametrize("lag", [0.0005, 0.03, 0.1])
def test_identify_lag_analysis_against_pole_bisection(lag: float) -> None:
    """identify_lag on a LIP run with a known lag: the fitted T, and its dT_crit / stability
    margin against bisections on the poles python-control computes (independent of eq. 28)."""
    plan = default_gait(n_steps=2)
    run = simulate_cp(plan, plant=LipPlantParameters(zmp_lag=lag))
    x = identify_lag(run)
    # the LIP plant's ZMP is the exact ZOH lag of the command: the fit is exact up to the
    # bounded search's xatol = 1e-5 s
    assert x.fit.T == pytest.approx(lag, abs=2e-5)
    d_bisect = _bisect(lambda d: _complex_poles(x.omega, d, x.fit.T), 1e-6, 1.0)
    assert x.dT_crit == pytest.approx(d_bisect, rel=1e-9)
    t_limit = _bisect(lambda t: _stable(x.omega, x.dT, t), 0.0, 2.0 / x.omega)
    assert x.lag_margin == pytest.approx(t_limit - x.fit.T, rel=1e-9)
    assert x.real_poles == (x.dT > d_bisect)
