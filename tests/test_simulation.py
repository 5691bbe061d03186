"""Tests of the in-process closed loop on the LIP (:mod:`cpmodel.simulation`).

What the paper claims and what the analysis predicts, checked on simulated walks:

* eq. (12) with the current phase's reference extrapolated (CPT, ``EXTRAPOLATE``): the
  commanded ZMP is the plan's piecewise-constant ideal ZMP and the CP follows ξ_ref;
* the default modes (CPT ``NEXT_PHASE``, CPS with dT saturated at dT_min) leave the ideal path
  only in the last dT / dT_min of a phase; afterwards the error decays exactly as predicted:
  CPT with the sampled eigenvalue of eq. (15), CPS on its constant-ZMP path to ξ_eos;
* every controller ends at rest centred between the final feet;
* with a COM bias, CPT standing reaches the steady state of eq. (23);
* with a ZMP lag, the loop follows the sampled-data model of Sec. IV-C (overshoot below
  dT_crit, none above; decay for T < 1/ω, growth for T > 1/ω, eq. 27);
* preview control anticipates the ZMP steps and tracks its pattern;
* the fast path (compiled ``mapaccum``) equals the step-wise loop and the CasADi VM, and the
  CSV round-trips.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np
import pytest

from cpmodel.cp_control import ControlMode, CptReference
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitPlan, default_gait
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import (
    CSV_COLUMNS,
    PushProfile,
    SimulationResult,
    simulate_cp,
    simulate_preview,
    simulate_stepwise,
)
from verification.analysis import (
    closed_form_poles,
    closed_form_steady_state_com,
    critical_dT,
    discrete_closed_loop,
    steady_state_com,
)

TS = 0.001  # control period [s] (DESIGN.md)
DT = 0.05  # CPT dT and CPS dT_min of the default gait [s]


@pytest.fixture(scope="module")
def plan() -> GaitPlan:
    return default_gait()


@pytest.fixture(scope="module")
def standing() -> GaitPlan:
    """No steps: initial and final double support on the hull of both feet (2.8 s)."""
    return default_gait(n_steps=0)


@pytest.fixture(scope="module")
def nominal(plan: GaitPlan) -> dict[str, SimulationResult]:
    """The nominal walk (ideal LIP) of every controller mode."""
    return {
        "cpt": simulate_cp(plan, ControlMode.CPT),
        "cpt_extrapolate": simulate_cp(
            plan, ControlMode.CPT, cpt_reference=CptReference.EXTRAPOLATE
        ),
        "cps": simulate_cp(plan, ControlMode.CPS),
        "preview": simulate_preview(plan),
    }


def _window(t: np.ndarray, start: float, stop: float) -> np.ndarray:
    """Indices of the samples in ``[start, stop)`` (1e-9 s guards against grid round-off)."""
    return np.arange(np.searchsorted(t, start - 1e-9), np.searchsorted(t, stop - 1e-9))


def _cp_error(r: SimulationResult) -> np.ndarray:
    return r.xy("cp") - r.xy("cp_ref")


def _zmp_departure(r: SimulationResult) -> np.ndarray:
    plan = r.plan
    return r.xy("zmp_cmd") - plan.zmp_ideal[plan.phase_index(r.time)]


# ---------------------------------------------------------------------------------------------
# eq. (12) on the ideal LIP: the extrapolated reference and the default modes
# ---------------------------------------------------------------------------------------------


def test_cpt_extrapolate_is_the_ideal_plan(plan: GaitPlan, nominal: dict) -> None:
    r = nominal["cpt_extrapolate"]
    t = r.time
    # the commanded ZMP is the plan's ideal ZMP (measured 1.2e-14 m: round-off of eq. 12
    # with gains b/(b-1) ~ 6 on coordinates ~ 0.5 m)
    np.testing.assert_allclose(_zmp_departure(r), 0.0, atol=1e-12)
    # ... piecewise constant: constant over every phase, a jump at every phase change
    for ph in plan.phases:
        rows = _window(t, ph.t_start, ph.t_end if ph.index < plan.n_phases - 1 else t[-1] + TS)
        assert np.ptp(r.xy("zmp_cmd")[rows], axis=0).max() < 1e-12
    jumps = np.abs(np.diff(plan.zmp_ideal, axis=0)).max(axis=1)
    assert np.all(jumps > 0.04)
    # the paper's claim for eq. (12): the CP follows xi_ref over the whole walk (measured 2e-15)
    assert np.max(np.linalg.norm(_cp_error(r), axis=1)) < 1e-9
    assert r.max_cp_error() < 1e-9
    # and tilting avoidance never has to act
    assert np.all(r["projection_case"] == 1)
    np.testing.assert_array_equal(r.xy("zmp_des"), r.xy("zmp_cmd"))


def test_cpt_default_departs_only_in_the_last_dT(plan: GaitPlan, nominal: dict) -> None:
    """CPT, target xi_ref(t + dT) in the next phase: the ZMP departs in the last dT of a phase;
    elsewhere it is the ideal ZMP plus the feedback K (xi - xi_ref), and the CP error decays by
    the sampled eigenvalue z = (b - a)/(b - 1) per period, the discrete image of eq. (15)."""
    r = nominal["cpt"]
    t, w = r.time, plan.omega
    b, a = math.exp(w * DT), math.exp(w * TS)
    K, z = b / (b - 1.0), (b - a) / (b - 1.0)
    lam2 = w / (1.0 - b)  # eq. (15): -18.30 1/s
    e, dp, case = _cp_error(r), _zmp_departure(r), r["projection_case"]
    for ph in plan.phases:
        last = ph.index == plan.n_phases - 1
        # the final phase is standing: its target is the constant rest point, no last-dT window
        body = _window(t, ph.t_start, t[-1] + TS if last else ph.t_end - DT)
        free = body[case[body] == 1]
        # in the body of the phase the ZMP is the ideal one plus the linear CP feedback:
        # round-off only (measured < 1e-15 m)
        np.testing.assert_allclose(dp[free], K * e[free], rtol=0, atol=1e-12)
        # the projection acts in the body only in the first 2 ms of step 5 (measured)
        assert len(body) - len(free) <= 2
        # exact sampled decay of the CP error between unprojected samples
        i = free[np.isin(free + 1, body)]
        np.testing.assert_allclose(e[i + 1], z * e[i], rtol=0, atol=1e-12)
        if ph.index == 0:
            # the walk starts on the plan: nothing departs before the last dT of phase 0
            assert np.abs(e[body]).max() < 1e-12
            assert np.abs(dp[body]).max() < 1e-12
        elif not last:
            # the error inherited from the phase change (~1 cm) has decayed by z^750 ~ 1e-6
            # by the start of the last dT (measured <= 9.8e-9 m)
            assert np.linalg.norm(e[body[-1]]) < 1e-7
        if not last:
            # the departure itself: in the last dT the ZMP leaves the ideal one by 6-7 cm
            tail = _window(t, ph.t_end - DT, ph.t_end)
            assert np.linalg.norm(dp[tail], axis=1).max() > 0.03
    # continuous-time rate of the decay after a step start (step 2, first 0.1 s): the
    # slope of log|e| is ln(z)/Ts (-18.50 1/s) to round-off, and eq. (15)'s lambda_2 up to
    # the sampling effect  ln(z)/Ts = lambda_2 (1 + omega Ts b/(2(b-1)) + ...) (1.1 %)
    rows = _window(t, plan.phases[2].t_start, plan.phases[2].t_start + 0.1)
    assert np.all(case[rows] == 1)
    slope = np.polyfit(t[rows], np.log(np.linalg.norm(e[rows], axis=1)), 1)[0]
    assert slope == pytest.approx(math.log(z) / TS, rel=1e-9)
    assert slope == pytest.approx(lam2, rel=0.015)


def test_cps_departs_only_in_the_last_dT_min(plan: GaitPlan, nominal: dict) -> None:
    """CPS: while dT = t_phase - tau > dT_min, eq. (12) aims at xi_eos in the remaining time,
    so the ZMP is constant along the path and the sampled loop is exact: from a CP error e0 at
    the phase start the error is e0 (B - e^(w tau))/(B - 1) with B = e^(w t_phase), the ZMP
    the ideal one plus B/(B - 1) e0. Only with dT saturated at dT_min does it depart."""
    r = nominal["cps"]
    t, w = r.time, plan.omega
    e, dp, case, dts = _cp_error(r), _zmp_departure(r), r["projection_case"], r["dT_now"]
    for ph in plan.phases[:-1]:
        body = _window(t, ph.t_start, ph.t_end - DT + TS)  # dT from t_phase down to dT_min
        tau = t[body] - ph.t_start
        # the saw tooth of dT (round-off of t_end - t: measured 5e-16 s)
        np.testing.assert_allclose(dts[body], ph.duration - tau, rtol=0, atol=1e-12)
        assert np.all(case[body] == 1)
        big = math.exp(w * ph.duration)
        e0 = e[body[0]]
        pred = e0[None, :] * ((big - np.exp(w * tau)) / (big - 1.0))[:, None]
        # round-off of ~750 recomputations of eq. (12) (measured 8e-15 m)
        np.testing.assert_allclose(e[body], pred, rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            dp[body], np.broadcast_to(big / (big - 1.0) * e0, dp[body].shape), rtol=0, atol=1e-12
        )
        if ph.index == 0:
            assert np.abs(e[body]).max() < 1e-12  # starts on the plan
        else:
            assert np.linalg.norm(e0) > 1e-3  # the error inherited from the last step
        # saturated: dT = dT_min and the ZMP departs (by 5-7 cm, measured)
        tail = _window(t, ph.t_end - DT + TS, ph.t_end)
        np.testing.assert_array_equal(dts[tail], DT)
        assert np.linalg.norm(dp[tail], axis=1).max() > 0.03
    # the final standing phase keeps dT = dT_min: the CP error decays by z(dT_min) per period
    fin = _window(t, plan.phases[-1].t_start, t[-1] + TS)
    np.testing.assert_array_equal(dts[fin], DT)
    b, a = math.exp(w * DT), math.exp(w * TS)
    i = fin[case[fin] == 1][:-1]
    i = i[np.isin(i + 1, fin)]
    np.testing.assert_allclose(e[i + 1], (b - a) / (b - 1.0) * e[i], rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["cpt", "cpt_extrapolate", "cps", "preview"])
def test_walk_ends_at_rest_between_the_final_feet(
    plan: GaitPlan, nominal: dict, name: str
) -> None:
    r = nominal[name]
    # the rest point from the recorded feet, independent of the plan's own rest_point
    fl = np.array([r["foot_left_x"][-1], r["foot_left_y"][-1]])
    fr = np.array([r["foot_right_x"][-1], r["foot_right_y"][-1]])
    rest = 0.5 * (fl + fr)
    np.testing.assert_allclose(rest, plan.rest_point, atol=1e-15)
    assert r["support"][-1] == 0 and r["walking_done"][-1] == 1
    assert r["foot_left_z"][-1] == 0.0 and r["foot_right_z"][-1] == 0.0
    # the bounds; after 2 s of final double support the COM converges with 1/omega
    # (measured 4.6e-5 m and 1.6e-4 m/s for every controller)
    assert np.linalg.norm(r.xy("com")[-1] - rest) < 1e-3
    assert math.hypot(r["com_vx"][-1], r["com_vy"][-1]) < 1e-3


# ---------------------------------------------------------------------------------------------
# standing experiments against the analysis of Sec. IV
# ---------------------------------------------------------------------------------------------


def test_com_bias_steady_state_eq23(standing: GaitPlan) -> None:
    """CPT standing with a constant xi_d and a COM bias: the true COM settles at
    xi_d - e^(w dT) dx_c (eq. 23), compared with python-control's DC gain and the closed
    form."""
    w = standing.omega
    cp_desired = np.array([0.02, 0.01])
    bias = np.array([0.01, -0.01])
    # the slow closed-loop eigenvalue is -omega (the COM); from an initial error ~3 cm, run
    # until 3e-2 exp(-omega t) < 1e-8 m, far below the 1e-6 m tolerance
    extra = math.log(3e-2 / 1e-8) / w
    r = simulate_cp(
        standing,
        ControlMode.CPT,
        plant=LipPlantParameters(com_bias=tuple(bias)),
        targets=lambda t: (cp_desired, DT),
        extra_time=extra,
    )
    assert r.time[-1] > standing.duration + extra - TS
    # the ZMP stays inside the double-support hull: the linear analysis applies throughout
    assert np.all(r["projection_case"] == 1)
    com_true = r.xy("com")[-1] - bias
    expected_dc = steady_state_com(cp_desired, bias, w, DT)  # python-control DC gain
    expected_23 = closed_form_steady_state_com(cp_desired, bias, w, DT)  # eq. (23)
    np.testing.assert_allclose(com_true, expected_dc, rtol=0, atol=1e-6)
    np.testing.assert_allclose(com_true, expected_23, rtol=0, atol=1e-6)
    np.testing.assert_allclose(com_true, cp_desired - math.exp(w * DT) * bias, atol=1e-6)
    # at rest: the real ZMP under the true COM, and the measured CP is off xi_d by
    # (b - 1) dx_c: the controller believes it has not arrived
    assert math.hypot(r["com_vx"][-1], r["com_vy"][-1]) < 1e-6
    np.testing.assert_allclose(r.xy("zmp")[-1], com_true, atol=1e-6)
    np.testing.assert_allclose(
        r.xy("cp")[-1], cp_desired - (math.exp(w * DT) - 1.0) * bias, atol=1e-6
    )


@pytest.mark.parametrize("dT", [0.05, 0.4], ids=["dT50ms_complex", "dT400ms_real"])
def test_lag_overshoot_below_dT_crit(standing: GaitPlan, dT: float) -> None:
    """Step of 2 cm in xi_d (y) with ZMP lag T = 0.05 s: below dT_crit (eq. 28, 0.202 s) the
    poles (27) are complex and the CP overshoots; above they are real and it does not. The
    simulation is also the sampled-data model of verification.analysis, sample by sample."""
    w, lag, step, t_step = standing.omega, 0.05, 0.02, 0.5
    d_crit = critical_dT(w, lag)
    assert d_crit == pytest.approx(2.0 / w * math.log((1 + w * lag) / (1 - w * lag)), rel=1e-9)
    assert d_crit == pytest.approx(0.202, abs=1e-3)

    def targets(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cpd = np.zeros((len(t), 2))
        cpd[t >= t_step - 1e-12, 1] = step
        return cpd, np.full(len(t), dT)

    r = simulate_cp(
        standing, ControlMode.CPT, plant=LipPlantParameters(zmp_lag=lag), targets=targets,
        extra_time=6.0,
    )  # fmt: skip
    # the step needs p_d = 0.02/(1 - b) = -0.105 m at most: inside the hull (|y| <= 0.16 m),
    # so the projection never interferes
    assert np.all(r["projection_case"] == 1)
    np.testing.assert_array_equal(r["cp_x"], 0.0)
    # sample by sample equal to the python-control sampled-data loop (ZOH, law at the samples);
    # 1e-12 m covers round-off (measured 4e-15 m)
    loop = discrete_closed_loop(w, dT, lag, TS)
    x = np.zeros(loop.A.shape[0])
    y = np.empty((len(r.time), loop.C.shape[0]))
    for k, cpd in enumerate(r["cp_des_y"]):
        u = np.array([cpd, 0.0])
        y[k] = loop.C @ x + loop.D @ u
        x = loop.A @ x + loop.B @ u
    for j, col in enumerate(("com_y", "cp_y", "zmp_y", "zmp_cmd_y")):
        np.testing.assert_allclose(r[col], y[:, j], rtol=0, atol=1e-12, err_msg=col)
    overshoot = (r["cp_y"].max() - step) / step
    poles = closed_form_poles(w, dT, lag)[:2]
    if dT < d_crit:
        assert np.all(poles.imag != 0.0)
        # the CP subsystem (xi, p) has no zero: overshoot of the 2nd-order system,
        # exp(-pi zeta / sqrt(1 - zeta^2)) = 22.3 %; measured 22.8 %: the ZOH of the command
        # acts like a Ts/2 delay that lowers the damping a little -> 5 % relative
        zeta = -poles[0].real / abs(poles[0])
        predicted = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))
        assert overshoot == pytest.approx(predicted, rel=0.05)
    else:
        assert np.all(poles.imag == 0.0)
        assert r["cp_y"].max() <= step  # monotone (measured max 3e-6 below the step)
    # converged: the slow real pole of dT = 0.4 s is -1.53 1/s (measured 6.5e-8 m after 6 s)
    assert abs(r["cp_y"][-1] - step) < 1e-6


@pytest.mark.parametrize("mode", [ControlMode.CPT, ControlMode.CPS], ids=["cpt", "cps"])
@pytest.mark.parametrize("lag", [0.2, 0.35], ids=["T_below_1_over_omega", "T_above"])
def test_lag_stability_boundary(standing: GaitPlan, mode: ControlMode, lag: float) -> None:
    """A push while standing (final phase, dT = 0.05 s for both modes): with T < 1/omega
    (0.2856 s) the CP oscillation decays, with T > 1/omega it grows, at the rate
    Re(lambda) = (omega T - 1)/(2 T) of the complex pair of eq. (27)."""
    w = standing.omega
    t_push = 1.0  # in the final double support (it starts at 0.8 s)
    r = simulate_cp(
        standing, mode, plant=LipPlantParameters(zmp_lag=lag),
        push=PushProfile(force=(10.0, 10.0), t_start=t_push, duration=0.1), extra_time=4.0,
    )  # fmt: skip
    np.testing.assert_array_equal(r["dT_now"][r.time >= t_push], DT)
    lam = closed_form_poles(w, DT, lag)[0]
    assert lam.imag != 0.0
    assert lam.real == pytest.approx((w * lag - 1.0) / (2.0 * lag), rel=1e-12)
    period = 2.0 * math.pi / abs(lam.imag)
    t = r.time
    err = np.linalg.norm(r.xy("cp") - standing.rest_point, axis=1)

    def envelope(t0: float) -> float:
        return float(err[(t >= t0) & (t < t0 + period)].max())

    t_a, t_b = 1.5, 1.5 + 2.0 * period
    # the linear regime: no projection up to the end of the measurement window
    assert np.all(r["projection_case"][t < t_b + period] == 1)
    rate = math.log(envelope(t_b) / envelope(t_a)) / (t_b - t_a)
    # peak envelope on a 1 ms grid over one period: measured -0.722 vs -0.749 and 0.338 vs
    # 0.322 1/s
    assert rate == pytest.approx(lam.real, rel=0.1)
    if lag < 1.0 / w:
        assert rate < 0.0
        assert err[-1] < 2e-4  # 4 s after the push (measured 7e-5 m)
    else:
        assert rate > 0.0
        # it keeps growing until tilting avoidance saturates (measured x5.4 by the end)
        assert envelope(t[-1] - period) > 3.0 * envelope(t_a)
        assert np.any(r["projection_case"] != 1)


# ---------------------------------------------------------------------------------------------
# preview control in the closed loop
# ---------------------------------------------------------------------------------------------


def test_preview_anticipates_every_zmp_step(plan: GaitPlan, nominal: dict) -> None:
    r = nominal["preview"]
    ref = plan.footstep_zmp
    t = r.time
    vel = np.column_stack([r["com_vx"], r["com_vy"]])
    before = 0.1  # [s]
    for i in range(1, plan.n_phases):
        k = int(np.searchsorted(t, plan.phase_starts[i] - before - 1e-9))
        for axis in (0, 1):
            d = ref[i, axis] - ref[i - 1, axis]
            if abs(d) > 1e-9:
                # 0.1 s before the reference steps the COM already moves towards it
                # (>= 5 cm/s; measured 7.8-21.8 cm/s)
                assert np.sign(d) * vel[k, axis] > 0.05, (i, axis)
    # before the first ZMP step (t = 0.8 s) the COM has left the centre line towards the first
    # stance foot (left, +y): measured 3.0 cm at 0.7 s
    assert r["com_y"][round(0.7 / TS)] > 0.02


def test_preview_tracking_bounds(plan: GaitPlan, nominal: dict) -> None:
    r = nominal["preview"]
    pat = r.meta["pattern"]
    t = r.time
    ref = plan.footstep_zmp[plan.phase_index(t)]
    dist = np.min(np.abs(t[:, None] - plan.phase_starts[None, 1:]), axis=1)  # to a step [s]
    cmd = r.xy("zmp_cmd")
    # (i) the pattern against its reference: intrinsic error at the jumps (the cart-table ZMP
    # is continuous); RMS over the walk measured 3.7 mm (x) and 7.8 mm (y)
    rms_pattern = np.sqrt(np.mean((pat.zmp - ref) ** 2, axis=0))
    assert rms_pattern[0] < 0.004 and rms_pattern[1] < 0.0085
    # (ii) the closed loop adds little: the commanded ZMP stays within 3 mm of the pattern's
    # 50 ms or more from a step and within 0.5 mm 0.2 s from it (measured 2.3 / 0.44 mm);
    # RMS 2.2 mm
    dev = np.abs(cmd - pat.zmp)
    assert dev[dist > 0.05].max() < 3e-3
    assert dev[dist > 0.2].max() < 5e-4
    assert np.sqrt(np.mean(dev**2, axis=0)).max() < 3e-3
    # the Euclidean clamp to the support polygon acts only within 10 ms of a step (the
    # pattern ZMP moves continuously while the support switches; measured 7 ms)
    clamped = r["projection_case"] != 1
    assert np.any(clamped)
    assert dist[clamped].max() < 0.01
    # (iii) the COM follows the pattern to 0.5 mm (measured 0.18 mm), the CP target column is
    # the pattern's CP and the ideal plant applies each command one period later
    assert np.abs(r.xy("com") - pat.com).max() < 5e-4
    np.testing.assert_allclose(r.xy("cp_des"), pat.com + pat.com_vel / plan.omega, atol=1e-15)
    np.testing.assert_array_equal(r.xy("zmp")[1:], cmd[:-1])
    assert np.all(r["dT_now"] == 0.0)


def test_preview_zmp_step_overshoot(plan: GaitPlan, nominal: dict) -> None:
    """Every step of the footstep ZMP reference: the ZMP overshoots the new value by a few per
    cent (Kajita's ~3 % for the pattern), peaking 25 ms after the step."""
    r = nominal["preview"]
    pat = r.meta["pattern"]
    t = r.time
    ref = plan.footstep_zmp
    cmd = r.xy("zmp_cmd")
    for i in range(1, plan.n_phases):
        # the first half of the phase: later the ZMP already anticipates the next step
        # (forward steps follow each other, lateral ones dip first: non-minimum phase)
        rows = _window(t, plan.phases[i].t_start, plan.phases[i].t_start + 0.4)
        for axis in (0, 1):
            d = ref[i, axis] - ref[i - 1, axis]
            if abs(d) < 1e-9:
                continue
            ov_cmd = np.max(np.sign(d) * (cmd[rows, axis] - ref[i, axis])) / abs(d)
            ov_pat = np.max(np.sign(d) * (pat.zmp[rows, axis] - ref[i, axis])) / abs(d)
            # measured 1.1-3.2 % (pattern) and 1.6-4.7 % (command: the clamp transients at the
            # support switch add to it); the bound of the command is the 5 %
            assert 0.0 < ov_pat < 0.035, (i, axis)
            assert 0.0 < ov_cmd < 0.05, (i, axis)


# ---------------------------------------------------------------------------------------------
# two computations: fast path vs step-wise loop vs CasADi VM; CSV round trip
# ---------------------------------------------------------------------------------------------

_PERTURBED = {
    "plant": LipPlantParameters(zmp_lag=0.05, com_bias=(0.01, -0.01)),
    "push": PushProfile(force=(40.0, -30.0), t_start=2.0, duration=0.1),
}


@pytest.mark.parametrize(
    ("mode", "reference", "perturbed"),
    [
        (ControlMode.CPT, CptReference.NEXT_PHASE, False),
        (ControlMode.CPT, CptReference.NEXT_PHASE, True),
        (ControlMode.CPT, CptReference.EXTRAPOLATE, True),
        (ControlMode.CPS, CptReference.NEXT_PHASE, False),
        (ControlMode.CPS, CptReference.NEXT_PHASE, True),
    ],
    ids=["cpt-nominal", "cpt-lag_bias_push", "cpt_extrapolate-lag_bias_push", "cps-nominal",
         "cps-lag_bias_push"],
)  # fmt: skip
def test_fast_path_equals_stepwise(
    plan: GaitPlan, mode: ControlMode, reference: CptReference, perturbed: bool
) -> None:
    kw = _PERTURBED if perturbed else {}
    fast = simulate_cp(plan, mode, cpt_reference=reference, **kw)
    slow = simulate_stepwise(plan, mode, cpt_reference=reference, **kw)
    assert fast.meta["evaluator"] in ("compiled", "vm")
    assert slow.meta["evaluator"] == "stepwise"
    assert fast.column_names() == slow.column_names()
    assert fast.column_names()[: len(CSV_COLUMNS)] == list(CSV_COLUMNS)
    # every column, every sample: the same Functions evaluated as a compiled map vs one
    # buffered call per step (and the plan's vectorised targets vs the controller's own);
    # round-off only (measured < 1e-14)
    for name in fast.column_names():
        np.testing.assert_allclose(fast[name], slow[name], rtol=0, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(fast.meta["final_state"], slow.meta["final_state"], atol=1e-12)
    if perturbed:
        assert np.any(fast["push_force_x"] != 0.0)
        assert np.any(fast["projection_case"] != 1)


@pytest.mark.parametrize("mode", [ControlMode.CPT, ControlMode.CPS], ids=["cpt", "cps"])
def test_vm_equals_compiled(plan: GaitPlan, mode: ControlMode) -> None:
    compiled = simulate_cp(plan, mode, evaluator="compiled", **_PERTURBED)
    vm = simulate_cp(plan, mode, evaluator="vm", **_PERTURBED)
    assert compiled.meta["evaluator"] == "compiled"
    assert vm.meta["evaluator"] == "vm"
    for name in compiled.column_names():
        np.testing.assert_allclose(compiled[name], vm[name], rtol=0, atol=1e-12, err_msg=name)


def test_csv_round_trip(plan: GaitPlan, nominal: dict, tmp_path: Path) -> None:
    r = nominal["cps"]
    path = r.to_csv(tmp_path / "sub" / "cps.csv")
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert header == r.column_names()
    assert header[: len(CSV_COLUMNS)] == list(CSV_COLUMNS)
    assert header[0] == "time"
    # one row per control period over the plan
    n = round(plan.duration / TS) + 1
    assert len(body) == len(r.time) == n
    np.testing.assert_allclose(r.time, np.arange(n) * TS, rtol=0, atol=1e-12)
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (n, len(header))
    for j, name in enumerate(header):
        # repr() round-trips a double exactly; integer columns are written as integers
        np.testing.assert_array_equal(data[:, j], np.asarray(r[name], dtype=float), err_msg=name)
    assert body[0][header.index("support")] == "0"
    assert all("." not in row[header.index("step_index")] for row in body)


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda p: simulate_cp(p, plant=LipPlantParameters(com_height=0.9)), "plant.com_height"),
        (lambda p: simulate_cp(p, extra_time=-1.0), "extra_time"),
        (lambda p: simulate_cp(p, com0=(np.nan, 0.0)), "com0"),
        (lambda p: simulate_cp(p, dT=0.0), "dT"),
        (lambda p: simulate_cp(p, mode=3), "mode"),
        (lambda p: simulate_cp(p, cpt_reference=7), "cpt_reference"),
        (lambda p: simulate_cp(p, ControlMode.CPS, dT_min=-0.01), "dT_min"),
        (lambda p: simulate_stepwise(p, dT=-1.0), "dT"),
        (lambda p: simulate_stepwise(p, mode=3), "mode"),
        (lambda p: simulate_preview(p, reference="bogus"), "reference"),
        (lambda p: simulate_preview(p, extra_time=-0.5), "extra_time"),
        (lambda p: PushProfile(force=(2e4, 0.0)), "force"),
        (lambda p: PushProfile(force=(1.0,)), "force"),
        (lambda p: PushProfile(duration=-0.1), "duration"),
        (lambda p: PushProfile(t_start=np.inf), "t_start"),
    ],
    ids=["com_height_mismatch", "negative_extra_time", "nan_com0", "zero_dT", "unknown_mode",
         "unknown_cpt_reference", "negative_dT_min",
         "stepwise_negative_dT", "stepwise_unknown_mode", "preview_reference",
         "preview_extra_time", "huge_force", "force_shape", "negative_duration", "inf_t_start"],
)  # fmt: skip
def test_bad_input(plan: GaitPlan, call, match: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidParameterError, match=re.escape(f"`{match}`")):
        call(plan)


def test_compiled_event_loop_refuses_wrong_sizes() -> None:
    from cpmodel.simulation import _event_loop

    loop = _event_loop()
    if loop is None:
        pytest.skip("needs a C compiler")
    table = default_gait().records
    with pytest.raises(InvalidParameterError, match="`state0`"):
        loop(3, np.zeros(5), table=table)
    with pytest.raises(InvalidParameterError, match="`input 1`"):
        loop(3, np.zeros(loop.n_state), np.zeros(2), table=table)
    with pytest.raises(InvalidParameterError, match="`table`"):
        loop(3, np.zeros(loop.n_state), table=table[:, :4])
    state = np.zeros(loop.n_state)
    state[loop.n_fast] = len(table)  # a phase index past the plan
    with pytest.raises(InvalidParameterError, match="`state0 phase index`"):
        loop(3, state, table=table)
