"""CPS as a linear periodic system: step maps, closed forms, stable lag sets, computed sentences.

Independent computations compared:

* the continuous step map (sixth-order Magnus on the CasADi A(tau)) vs the exact solution
  (closed form without lag; hypergeometric saw-tooth solution with quadrature with lag);
* the sampled map (ordered product of ZOH matrices of the analysis model) vs the scalar
  closed form, vs one step of the in-process LIP (cpmodel.LipPlant, lip_discretization)
  column by column, vs the per-sample matrices of ``discrete_closed_loop``, and vs the
  LipPlant FMU through fmpy (marked ``fmu``);
* limits from the batched scan + regula falsi vs brentq on the exact map;
* the sentences of the report vs synthetic (reversed) numbers.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from cpmodel.errors import InvalidParameterError
from verification.analysis import discrete_closed_loop
from verification.cps_stability import (
    _expm_batch,
    closed_form_cps_block_det,
    closed_form_cps_det,
    closed_form_cps_sampled_xi_multiplier,
    closed_form_cps_step_map,
    closed_form_cps_xi_multiplier,
    cps_floquet,
    cps_lag_limit,
    cps_spectral_radius,
    cps_stable_lags,
    cps_step_map,
)
from verification.cps_walk import (
    BenchmarkGap,
    StepTimeDependence,
    explain_benchmark_gap,
    explain_step_time_dependence,
    simulate_cps_step,
)

W = math.sqrt(9.81 / 0.8)  # benchmark omega [1/s]
# (omega, step_time, dT_min, T): other than the report's benchmark point
POINTS = [(3.1421, 0.7, 0.03, 0.08), (4.2, 0.55, 0.1, 0.12), (2.7, 1.1, 0.02, 0.2)]


def _rho(M: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(M))))


@pytest.mark.parametrize(("w", "ts", "dm"), [(3.1421, 0.7, 0.03), (4.2, 0.55, 0.1),
                                             (W, 0.8, 1e-4), (2.7, 1.1, 1.05)])
def test_no_lag_continuous_map_equals_closed_form(w: float, ts: float, dm: float) -> None:
    M = cps_step_map(w, ts, dm)
    # Magnus refines until its Richardson estimate is <= 1e-12 relative; measured <= 8e-13
    np.testing.assert_allclose(M, closed_form_cps_step_map(w, ts, dm), rtol=0, atol=2e-12)
    assert M[1, 1] == pytest.approx(closed_form_cps_xi_multiplier(w, ts, dm), rel=1e-11)
    assert M[0, 0] == pytest.approx(math.exp(-w * ts), rel=1e-12)
    assert M[1, 0] == 0.0  # x_c never feeds xi: block-triangular
    assert 0.0 < M[1, 1] < 1.0


@pytest.mark.parametrize(("w", "ts", "dm", "T"), POINTS)
def test_lag_continuous_map_equals_exact_solution(w: float, ts: float, dm: float,
                                                  T: float) -> None:
    f = cps_floquet(w, ts, dm, T)
    exact = closed_form_cps_step_map(w, ts, dm, T)
    # Magnus estimate <= 1e-12 relative, quadrature 2e-14; measured <= 5e-12 (entries up to ~10)
    np.testing.assert_allclose(f.matrix, exact, rtol=0, atol=2e-11)
    assert f.error_estimate <= 1e-12
    assert np.linalg.det(f.matrix) == pytest.approx(closed_form_cps_det(w, ts, T), rel=1e-9,
                                                    abs=1e-14)
    assert np.linalg.det(f.matrix[1:, 1:]) == pytest.approx(
        closed_form_cps_block_det(w, ts, T), rel=1e-9, abs=1e-14)
    # one multiplier is always the COM's
    assert np.min(np.abs(f.multipliers - math.exp(-w * ts))) < 1e-12


def test_expm_batch_matches_scipy(rng: np.random.Generator) -> None:
    from scipy.linalg import expm

    X = rng.normal(size=(20, 3, 3)) * np.geomspace(1e-3, 30.0, 20)[:, None, None]
    got = _expm_batch(X)
    for x, g in zip(X, got, strict=True):
        ref = expm(x)
        # scaling and squaring both ways: relative to the norm of the result
        assert np.max(np.abs(g - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))


@pytest.mark.parametrize(("w", "ts", "dm", "h"), [(3.1421, 0.7, 0.03, 1e-3),
                                                  (4.2, 0.5, 0.1, 5e-3), (W, 0.8, 5e-4, 1e-3)])
def test_sampled_no_lag_multiplier_closed_form(w: float, ts: float, dm: float, h: float) -> None:
    M = cps_step_map(w, ts, dm, 0.0, h)
    # product of ~1000 factors in [0, 1): round-off ~N eps relative
    assert M[1, 1] == pytest.approx(closed_form_cps_sampled_xi_multiplier(w, ts, dm, h),
                                    rel=1e-11, abs=1e-15)
    assert M[0, 0] == pytest.approx(math.exp(-w * ts), rel=1e-11)
    if dm <= h:  # dT = Ts in the last sample: dead-beat
        assert abs(M[1, 1]) < 1e-15


@pytest.mark.parametrize("delay", [False, True], ids=["no delay", "delay"])
@pytest.mark.parametrize("T", [0.0, 0.09])
def test_sampled_map_equals_in_process_lip_step(T: float, delay: bool) -> None:
    w, ts, dm, h = 3.1421, 0.5, 0.04, 2e-3
    M = cps_step_map(w, ts, dm, T, h, delay=delay)
    n = M.shape[0]
    S = np.column_stack([simulate_cps_step(w, ts, dm, T, h, np.eye(n)[i], delay=delay)
                         for i in range(n)])
    # two exact ZOH discretisations (analysis open loop vs cpmodel lip_discretization) and two
    # evaluations of the law: round-off only, measured <= 3e-13; the bound is 1e-9
    np.testing.assert_allclose(S, M, rtol=0, atol=1e-9)
    assert np.max(np.abs(S - M)) < 1e-11


def test_per_sample_matrices_are_those_of_discrete_closed_loop() -> None:
    # a step of exactly one sample has dT_0 = step_time: the map is one sample of the
    # constant-dT sampled loop of verification.analysis
    w, T, h = 3.5, 0.07, 0.01
    for delay in (False, True):
        M = cps_step_map(w, h, h / 2, T, h, delay=delay)
        A = discrete_closed_loop(w, h, T, h, delay=delay).A
        np.testing.assert_allclose(M, A, rtol=0, atol=1e-13)


def test_sampled_map_converges_to_continuous_first_order() -> None:
    w, ts, dm, T = POINTS[0]
    Mc = cps_step_map(w, ts, dm, T)
    e = [float(np.max(np.abs(cps_step_map(w, ts, dm, T, h) - Mc))) for h in (7e-3, 7e-4)]
    assert e[1] < e[0]
    # first order (gain held over the period); higher-order terms ~ omega*Ts
    assert math.log10(e[0] / e[1]) == pytest.approx(1.0, abs=0.1)


@pytest.mark.parametrize(("w", "ts", "dm", "T"), POINTS)
def test_lag_limit_equals_root_of_exact_map(w: float, ts: float, dm: float, T: float) -> None:
    sl = cps_stable_lags(w, ts, dm, n_grid=200)
    L = sl.first_limit
    assert 0.0 < L < 1.0 / w + 1e-9
    exact = brentq(lambda t: _rho(closed_form_cps_step_map(w, ts, dm, t)) - 1.0,
                   L - 2e-3, min(L + 2e-3, 1.5 / w), xtol=1e-13)
    # the issue checks 1e-4 s; regula falsi to 1e-12 s on a map accurate to 1e-12: measured
    # <= 1e-12 s
    assert L == pytest.approx(exact, abs=1e-9)
    assert cps_lag_limit(w, ts, dm, n_grid=200) == L
    c = sl.first_crossing
    assert c is not None and abs(abs(c.multiplier) - 1.0) < 1e-8
    # just inside / outside
    r = cps_spectral_radius(w, ts, dm, np.array([L - 1e-6, L + 1e-6]))
    assert r[0] < 1.0 < r[1]
    _ = T


def test_benchmark_limits_and_crossings() -> None:
    cont = cps_stable_lags(W, 0.8, 0.05)
    samp = cps_stable_lags(W, 0.8, 0.05, 1e-3)
    dly = cps_stable_lags(W, 0.8, 0.05, 1e-3, delay=True)
    # values of the report (measured 0.140165, 0.139647, 0.138407 s), far below CPT's 1/omega
    assert cont.first_limit == pytest.approx(0.140165, abs=1e-6)
    assert dly.first_limit < samp.first_limit < cont.first_limit < 0.5 / W
    for s in (cont, samp, dly):
        assert s.first_crossing is not None and s.first_crossing.kind == "-1"
        assert len(s.intervals) == 1 and s.intervals[0][0] == 0.0


def test_stable_set_not_an_interval_and_complex_crossing_at_1_over_omega() -> None:
    s = cps_stable_lags(W, 0.5, 0.05, T_max=1.2 / W, n_grid=150)
    assert len(s.intervals) == 2  # lost and regained below 1/omega
    kinds = [c.kind for c in s.crossings]
    assert kinds == ["-1", "-1", "complex"]
    assert [c.loses_stability for c in s.crossings] == [True, False, True]
    # |mu|^2 = det M_xi_p = exp((omega - 1/T) t_step) = 1 exactly at T = 1/omega
    assert s.crossings[-1].zmp_lag == pytest.approx(1.0 / W, abs=1e-10)
    assert s.contains(0.1) and not s.contains(0.17) and s.contains(0.2)


def test_no_lag_stable_for_every_dT_min() -> None:
    for dm in (1e-4, 1e-3, 0.01, 0.3, 0.79):
        for Ts, delay in ((None, False), (1e-3, False), (1e-3, True)):
            assert cps_floquet(W, 0.8, dm, 0.0, Ts, delay=delay).is_stable()


@pytest.mark.parametrize(
    ("kwargs", "name", "match"),
    [
        ({"step_time": 0.05, "dT_min": 0.05}, "step_time", r"> dT_min = 0.05 s"),
        ({"step_time": 0.04, "dT_min": 0.05}, "step_time", r"> dT_min"),
        ({"Ts": 0.0007}, "Ts", r"divisor of step_time = 0.8 s"),
        ({"Ts": -1e-3}, "Ts", r"> 0 s"),
        ({"zmp_lag": -0.01}, "zmp_lag", r">= 0 s"),
        ({"zmp_lag": math.nan}, "zmp_lag", r"finite"),
        ({"omega": math.inf}, "omega", r"finite"),
        ({"dT_min": 0.0}, "dT_min", r"> 0 s"),
        ({"delay": True}, "delay", r"False when Ts is None"),
    ],
    ids=["equal", "below", "Ts not dividing", "Ts negative", "negative lag", "nan lag",
         "inf omega", "zero dT_min", "delay without Ts"],
)
def test_bad_arguments(kwargs: dict[str, object], name: str, match: str) -> None:
    args: dict[str, object] = {"omega": W, "step_time": 0.8, "dT_min": 0.05, "zmp_lag": 0.05,
                               "Ts": None} | kwargs
    delay = args.pop("delay", False)
    with pytest.raises(InvalidParameterError, match=match) as exc:
        cps_step_map(**args, delay=delay)  # type: ignore[arg-type]
    assert exc.value.name == name
    if name == "zmp_lag":  # cps_lag_limit has no lag argument
        return
    with pytest.raises(InvalidParameterError):
        cps_lag_limit(args["omega"], args["step_time"], args["dT_min"], args["Ts"],  # type: ignore[arg-type]
                      delay=delay)  # type: ignore[arg-type]  # fmt: skip


# ------------------------------------------------------------------- computed sentences
def _dep(limits: list[float], kinds: list[str], regain: list[float]) -> StepTimeDependence:
    return StepTimeDependence(np.array([0.3, 0.5, 0.8, 1.2][: len(limits)]), np.array(limits),
                              tuple(kinds), np.ones(len(limits), dtype=int), np.array(regain),
                              np.array([1.0 / W]), W)  # fmt: skip


def test_step_time_sentences_follow_the_numbers() -> None:
    real = _dep([0.2856, 0.15, 0.14, 0.147], ["complex", "-1", "-1", "-1"],
                [math.nan, 0.186, math.nan, math.nan])
    rising = _dep([0.10, 0.12, 0.13, 0.14], ["+1", "+1", "+1", "+1"], [math.nan] * 4)
    falling = _dep(list(reversed([0.10, 0.12, 0.13, 0.14])), ["+1"] * 4, [math.nan] * 4)
    a, b, c = (" ".join(explain_step_time_dependence(d)) for d in (real, rising, falling))
    assert "non-monotonically" in a and "jumps" in a and "not an interval" in a
    assert "−1" in a and "complex pair" in a
    assert "rises monotonically from 0.1000 s to 0.1400 s" in b
    assert "falls monotonically from 0.1400 s to 0.1000 s" in c
    assert "+1" in b and "period doubling" not in b and "jumps" not in b
    assert "one interval" in b and "not an interval" not in b
    far = StepTimeDependence(real.step_times, real.limits, real.kinds, real.n_intervals,
                             real.regain, np.array([0.2]), W)  # fmt: skip
    assert "lie up to" in " ".join(explain_step_time_dependence(far))


def _point(value: float, stable: bool, err: float, frac: float = 0.0) -> object:
    from verification.benchmark import SweepPoint

    return SweepPoint("cps", "zmp_lag", value, value, stable, err, -0.1 if not stable else 0.01,
                      frac, 0.0)  # fmt: skip


def test_benchmark_gap_sentence_follows_the_numbers() -> None:
    lags = np.array([0.0, 0.08, 0.13, 0.15])
    dom = np.array([-0.05, -0.33, -0.8, -1.1], dtype=complex)
    poly = tuple(_point(v, v < 0.08, 1.0 if v >= 0.08 else 0.01, 0.8 if v >= 0.08 else 0.01)
                 for v in lags)  # fmt: skip
    free = tuple(_point(v, v < 0.14, 0.01 + v) for v in lags)
    g = BenchmarkGap(lags, poly, free, 0.1396, 0.2856, dom)  # type: ignore[arg-type]
    text = explain_benchmark_gap(g)
    assert "fails from T = 0.08 s" in text and "below the Floquet limit" in text
    assert "brackets the limit" in text and "caused by the support polygon" in text
    # reversed: the polygon run survives, the free run fails early
    poly2 = tuple(_point(v, True, 0.01) for v in lags)
    free2 = tuple(_point(v, v < 0.08, 0.01) for v in lags)
    text2 = explain_benchmark_gap(BenchmarkGap(lags, poly2, free2, 0.1396, 0.2856, dom))  # type: ignore[arg-type]
    assert "does not fail on the sweep" in text2 and "does not bracket the limit" in text2
    assert "caused by the support polygon" not in text2


# ------------------------------------------------------------------- long walk
@pytest.mark.slow
def test_long_walk_follows_the_map() -> None:
    from verification.cps_walk import cps_periodic_walk

    for T in (0.1, 0.16):
        wk = cps_periodic_walk(T, n_steps=30)
        # linear loop: simulation = M^j d_0 to round-off (relative), measured <= 7e-12
        assert wk.prediction_error() < 1e-9
        # measured per-step rate vs |mu_dominant| (subdominant transients ~ 0.12^15)
        assert wk.growth_rate() == pytest.approx(wk.spectral_radius, rel=1e-4)
        assert (wk.growth_rate() < 1.0) == (wk.spectral_radius < 1.0)


# ------------------------------------------------------------------- LipPlant FMU
@pytest.fixture(scope="session")
def lip_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The pythonfmu LipPlant FMU (the folder the other FMU tests share)."""
    from fmu.build import build_fmus

    root = tmp_path_factory.getbasetemp() / "cpwalk_fmus"
    if not (root / "LipPlant.fmu").is_file():
        build_fmus(root, ("LipPlant",))
    return root / "LipPlant.fmu"


@pytest.mark.fmu
@pytest.mark.slow
@pytest.mark.parametrize("T", [0.0, 0.09])
def test_sampled_map_equals_lip_plant_fmu_step(lip_fmu: Path, T: float) -> None:
    """One CPS step through the LipPlant FMU (fmpy) reproduces the map column by column.

    The FMU starts at rest with its ZMP under the COM, so a few preparation periods with
    chosen commands create initial states whose columns span the state space; the step
    then runs from there (controller time restarts at 0), with the law and schedule of
    cpmodel evaluated on the FMU's outputs.
    """
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from cpmodel.cp_control import build_cp_control_law, build_cps_dT
    from cpmodel.fast import BufferedFunction

    w, ts, dm, h = 3.1421, 0.5, 0.04, 1e-3
    M = cps_step_map(w, ts, dm, T, h)
    n = M.shape[0]
    md = read_model_description(str(lip_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(lip_fmu))
    law, sched = BufferedFunction(build_cp_control_law()), BufferedFunction(build_cps_dT())
    starts = [((1.0, 0.0), []), ((0.0, 0.3), []), ((0.2, 0.0), [0.5] * 20)][:n]
    S0, S1 = [], []
    for (x0, v0), prep in starts:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=
                        md.coSimulation.modelIdentifier, instanceName="lip")  # fmt: skip
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["com_height"], vr["zmp_lag"], vr["com0_x"], vr["com_vx0"]],
                    [9.81 / w**2, T, x0, v0])
        fmu.exitInitializationMode()
        t = 0.0
        out_vrs = [vr["com_x"], vr["cp_x"], vr["zmp_x"]][:n]
        for c in prep:
            fmu.setReal([vr["zmp_cmd_x"]], [c])
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h
        S0.append(np.array(fmu.getReal(out_vrs)))
        for k in range(round(ts / h)):
            sched.inputs[0][0], sched.inputs[1][0], sched.inputs[2][0] = k * h, ts, dm
            sched.evaluate()
            law.inputs[0][:] = (fmu.getReal([vr["cp_x"]])[0], 0.0)
            law.inputs[1][:] = 0.0
            law.inputs[2][0], law.inputs[3][0] = w, sched.outputs[0][0]
            law.evaluate()
            fmu.setReal([vr["zmp_cmd_x"]], [float(law.outputs[0][0])])
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h
        S1.append(np.array(fmu.getReal(out_vrs)))
        fmu.terminate()
        fmu.freeInstance()
    S0, S1 = np.array(S0).T, np.array(S1).T
    assert abs(np.linalg.det(S0)) > 1e-3  # the initial states span the state space
    # M S0 = S1 column by column: FMU (pythonfmu, same plant code) vs the analysis map;
    # round-off only, measured <= 1e-13; the bound 1e-9
    np.testing.assert_allclose(S1, M @ S0, rtol=0, atol=1e-9)
