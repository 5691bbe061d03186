"""Tests of verification.analysis: the python-control models derived from CasADi vs. independent
computations (closed forms typed in here, finite differences, scipy solve_ivp of the LIP,
matrix exponentials, bisection on other quantities)."""

from __future__ import annotations

import dataclasses
import json
import math

import casadi as ca
import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq, linear_sum_assignment

from cpmodel.errors import InvalidParameterError
from verification.analysis import (
    INPUT_NAMES,
    OUTPUT_NAMES,
    build_closed_loop_linearization,
    build_closed_loop_rhs,
    closed_form_discrete_dT_limit,
    closed_form_margins,
    closed_form_poles,
    closed_form_steady_state_com,
    closed_loop_model,
    closed_loop_poles,
    critical_dT,
    critical_dT_from_poles,
    discrete_closed_loop,
    discrete_closed_loop_poles,
    discrete_dT_limit,
    discrete_lag_limit,
    is_stable,
    loop_margins,
    real_pole_transition_dT,
    sort_poles,
    steady_state_com,
)

OMEGAS = (2.5, 3.1421, 3.5018, 4.5)
DTS = (0.01, 0.05, 0.2, 1.0)
LAGS = (0.0, 0.01, 0.05, 0.1)


def _matched_error(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance after a one-to-one matching of two pole sets."""
    cost = np.abs(np.asarray(a)[:, None] - np.asarray(b)[None, :])
    r, c = linear_sum_assignment(cost)
    return float(cost[r, c].max())


def _char_poly_roots(w: float, dT: float, T: float) -> np.ndarray:
    """Roots of the characteristic polynomial written from the paper's matrices (15)/(26)."""
    b = math.exp(w * dT)
    if T == 0.0:
        return np.roots(np.polymul([1.0, w], [1.0, -w / (1.0 - b)]))
    # det(sI - A) of (26) = (s + w) * (s^2 - (w - 1/T) s + w / (T (b - 1)))
    return np.roots(np.polymul([1.0, w], [1.0, -(w - 1.0 / T), w / (T * (b - 1.0))]))


def _lip_rhs(w: float, dT: float, T: float, xi_d: float, dx_c: float):
    """Independent LIP closed loop in plain NumPy: state [x, x_dot, p] (p only with lag).

    x'' = w^2 (x - p) (eq. 2), measured CP from the biased COM (eqs. 7, 16-18), law (12),
    first-order ZMP lag (24).
    """
    b = math.exp(w * dT)

    def zmp_desired(x: float, v: float) -> float:
        cp_m = (x + dx_c) + v / w
        return (xi_d - b * cp_m) / (1.0 - b)

    def rhs(_t: float, s: np.ndarray) -> list[float]:
        x, v = s[0], s[1]
        pd = zmp_desired(x, v)
        if T == 0.0:
            return [v, w * w * (x - pd)]
        p = s[2]
        return [v, w * w * (x - p), (pd - p) / T]

    return rhs


# ---------------------------------------------------------------------------------------------
# poles
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("T", LAGS, ids=lambda t: f"T={t}")
@pytest.mark.parametrize("dT", DTS, ids=lambda d: f"dT={d}")
@pytest.mark.parametrize("w", OMEGAS, ids=lambda w: f"w={w}")
def test_poles_match_closed_forms(w: float, dT: float, T: float) -> None:
    poles = closed_loop_poles(w, dT, T)
    assert poles.dtype == complex
    assert poles.shape == ((2,) if T == 0.0 else (3,))
    scale = w + (1.0 / T if T > 0.0 else 1.0 / dT)
    # eigenvalues vs roots of the typed characteristic polynomial: both backward stable,
    # error ~ eps * |A|; 1e-9 relative leaves room for the ill-conditioning near double roots
    assert _matched_error(poles, _char_poly_roots(w, dT, T)) <= 1e-9 * scale
    # ... and vs the closed forms (15)/(27) of the module
    assert _matched_error(poles, closed_form_poles(w, dT, T)) <= 1e-9 * scale
    # lambda = -w is always a pole (eqs. 15, 27), exactly: A is block-triangular
    assert np.min(np.abs(poles + w)) <= 1e-12 * w


def test_poles_sorted_by_real_then_imag() -> None:
    p = closed_loop_poles(3.1421, 0.05, 0.05)  # complex pair + real pole
    assert np.all(np.diff(p.real) >= 0.0)
    assert p[0].imag < 0.0 < p[1].imag and p[0].real == p[1].real
    shuffled = np.array([1 + 1j, -2.0, 1 - 1j, -2.0 + 3j])
    np.testing.assert_array_equal(sort_poles(shuffled), [-2.0, -2.0 + 3j, 1 - 1j, 1 + 1j])


def test_nominal_poles_eq15_exact() -> None:
    # (15): lambda_2 = w / (1 - b); for small dT it approaches -1/dT
    w, dT = 3.5018, 1e-4
    p = closed_loop_poles(w, dT)
    lam2 = w / (1.0 - math.exp(w * dT))
    assert p[0] == pytest.approx(lam2, rel=1e-10)  # round-off of 1 - b at w dT = 3.5e-4
    assert lam2 == pytest.approx(-1.0 / dT, rel=w * dT)  # first-order expansion


# ---------------------------------------------------------------------------------------------
# CasADi Jacobians vs finite differences of the RHS
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("with_lag", [False, True], ids=["no_lag", "lag"])
def test_jacobians_vs_central_differences(with_lag: bool, rng: np.random.Generator) -> None:
    rhs = build_closed_loop_rhs(with_lag)
    lin = build_closed_loop_linearization(with_lag)
    n = 3 if with_lag else 2
    for _ in range(5):
        x = rng.uniform(-0.2, 0.2, n)
        u = rng.uniform(-0.1, 0.1, 2)
        w, dT, T = rng.uniform(2.5, 5.0), rng.uniform(0.02, 0.8), rng.uniform(0.01, 0.15)

        def f(xx: np.ndarray, uu: np.ndarray, w=w, dT=dT, T=T) -> np.ndarray:
            xd, y = rhs(xx, uu, w, dT, T)
            return np.concatenate([np.asarray(xd).ravel(), np.asarray(y).ravel()])

        h = 1e-6
        jx = np.column_stack([(f(x + h * e, u) - f(x - h * e, u)) / (2 * h) for e in np.eye(n)])
        ju = np.column_stack([(f(x, u + h * e) - f(x, u - h * e)) / (2 * h) for e in np.eye(2)])
        A, B, C, D = (np.asarray(ca.DM(m)) for m in lin(x, u, w, dT, T))
        # the RHS is linear, so central differences are exact up to round-off
        # eps * |f| / h ~ 1e-16 * 1e2 / 1e-6 = 1e-8
        np.testing.assert_allclose(A, jx[:n], atol=1e-6, rtol=1e-7)
        np.testing.assert_allclose(C, jx[n:], atol=1e-6, rtol=1e-7)
        np.testing.assert_allclose(B, ju[:n], atol=1e-6, rtol=1e-7)
        np.testing.assert_allclose(D, ju[n:], atol=1e-6, rtol=1e-7)


def test_model_matrices_are_the_jacobians_at_zero() -> None:
    m = closed_loop_model(3.5018, 0.05, 0.05)
    A, B, C, D = (np.asarray(ca.DM(x)) for x in build_closed_loop_linearization(True)(
        np.zeros(3), np.zeros(2), 3.5018, 0.05, 0.05))
    for got, ref in ((m.A, A), (m.B, B), (m.C, C), (m.D, D)):
        np.testing.assert_array_equal(got, ref)  # buffered evaluation, same expression graph
    assert m.ss.input_labels == list(INPUT_NAMES)
    assert m.ss.output_labels == list(OUTPUT_NAMES)


def test_model_is_frozen_and_readonly() -> None:
    m = closed_loop_model(3.5018, 0.05)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.omega = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        m.A[0, 0] = 1.0


# ---------------------------------------------------------------------------------------------
# time domain: python-control model vs solve_ivp of the LIP
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("T", [0.0, 0.05], ids=["no_lag", "lag"])
def test_forced_response_matches_solve_ivp(T: float, rng: np.random.Generator) -> None:
    w, dT = 3.5018, 0.1
    xi_d, dx_c = 0.07, -0.01
    x0, v0 = rng.uniform(-0.05, 0.05), rng.uniform(-0.2, 0.2)
    p0 = 0.02
    t = np.linspace(0.0, 3.0, 301)
    s0 = [x0, v0] + ([p0] if T > 0 else [])
    sol = solve_ivp(_lip_rhs(w, dT, T, xi_d, dx_c), (0.0, 3.0), s0, t_eval=t,
                    rtol=1e-11, atol=1e-13, method="DOP853")
    m = closed_loop_model(w, dT, T)
    theta0 = [x0, x0 + v0 / w] + ([p0] if T > 0 else [])
    u = np.tile(np.array([[xi_d], [dx_c]]), (1, t.size))
    resp = control.forced_response(m.ss, T=t, U=u, X0=theta0)
    y = np.asarray(resp.outputs)
    xi_ivp = sol.y[0] + sol.y[1] / w
    # solve_ivp at rtol 1e-11 vs the exact ZOH-of-constant-input discretisation
    np.testing.assert_allclose(y[0], sol.y[0], atol=1e-8)
    np.testing.assert_allclose(y[1], xi_ivp, atol=1e-8)
    if T > 0:
        np.testing.assert_allclose(y[2], sol.y[2], atol=1e-8)


@pytest.mark.parametrize(("w", "dT", "T"), [(3.5018, 0.05, 0.0), (3.1421, 0.3, 0.05),
                                            (2.5, 0.8, 0.1)])
def test_steady_state_com_eq23_vs_long_simulation(w: float, dT: float, T: float) -> None:
    xi_d, dx_c = 0.1, 0.004
    slow = float(np.min(np.abs(closed_loop_poles(w, dT, T).real)))
    tf = 40.0 / slow  # e^-40: transient gone
    s0 = [0.0, 0.0] + ([0.0] if T > 0 else [])
    sol = solve_ivp(_lip_rhs(w, dT, T, xi_d, dx_c), (0.0, tf), s0, rtol=1e-11, atol=1e-13,
                    method="DOP853")
    x_final = sol.y[0, -1]
    eq23 = xi_d - math.exp(w * dT) * dx_c
    assert steady_state_com(xi_d, dx_c, w, dT, zmp_lag=T) == pytest.approx(eq23, abs=1e-12)
    assert closed_form_steady_state_com(xi_d, dx_c, w, dT) == pytest.approx(eq23, abs=1e-15)
    # integration error of a 40-time-constant run at rtol 1e-11
    assert x_final == pytest.approx(eq23, abs=1e-8)
    assert abs(sol.y[1, -1]) < 1e-8  # at rest


def test_steady_state_com_broadcasts() -> None:
    w, dT = 3.5018, 0.05
    xd = np.array([0.0, 0.1, 0.2])
    out = steady_state_com(xd, 0.01, w, dT)
    assert isinstance(out, np.ndarray) and out.shape == (3,)
    np.testing.assert_allclose(out, xd - math.exp(w * dT) * 0.01, atol=1e-14)
    assert isinstance(steady_state_com(0.1, 0.0, w, dT), float)


def _xi_step_overshoot(w: float, dT: float, T: float) -> tuple[float, float]:
    """Overshoot of xi and p after a unit step in xi_d, from solve_ivp of the LIP."""
    tf = 40.0 / float(np.min(np.abs(closed_loop_poles(w, dT, T).real)))
    t = np.linspace(0.0, tf, 20001)
    sol = solve_ivp(_lip_rhs(w, dT, T, 1.0, 0.0), (0.0, tf), [0.0, 0.0, 0.0], t_eval=t,
                    rtol=1e-11, atol=1e-13, method="DOP853")
    xi = sol.y[0] + sol.y[1] / w
    return float(xi.max() - 1.0), float(sol.y[2].max() - 1.0)


def test_overshoot_below_dT_crit_only() -> None:
    w, T = 3.1421, 0.05
    dc = critical_dT(w, T)
    ov_xi, ov_p = _xi_step_overshoot(w, 0.5 * dc, T)
    # complex poles with damping ~0.7: overshoot of order 1e-2, far above integration error
    assert ov_xi > 1e-3 and ov_p > 1e-3
    ov_xi, ov_p = _xi_step_overshoot(w, 1.5 * dc, T)
    # real poles and no zero in xi_d -> xi: monotone; integration error ~1e-9
    assert ov_xi < 1e-8 and ov_p < 1e-8
    # the python-control model agrees
    m = closed_loop_model(w, 0.5 * dc, T)
    y = np.asarray(control.step_response(m.ss, T=np.linspace(0, 10, 5001), input=0).outputs)
    assert y[1].max() - 1.0 == pytest.approx(_xi_step_overshoot(w, 0.5 * dc, T)[0], rel=1e-3)


# ---------------------------------------------------------------------------------------------
# critical dT, stability limit
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("w", "T"), [(2.5, 0.01), (3.1421, 0.05), (3.5018, 0.1), (4.5, 0.2)])
def test_critical_dT_vs_bisection(w: float, T: float) -> None:
    def disc(dT: float) -> float:
        # discriminant of the (xi, p) block of the CasADi-derived A: tr^2 - 4 det
        blk = closed_loop_model(w, dT, T).A[1:, 1:]
        return float(np.trace(blk) ** 2 - 4.0 * np.linalg.det(blk))

    root = brentq(disc, 1e-4, 20.0 / w, xtol=1e-14, rtol=1e-13)
    dc = critical_dT(w, T)
    assert dc == pytest.approx(root, rel=1e-9)  # brentq converges to ~1e-13
    assert dc == pytest.approx(2.0 / w * math.log((1 + w * T) / (1 - w * T)), rel=1e-14)
    # the module's own bisection on Im(lambda) (threshold-limited, see its docstring)
    assert critical_dT_from_poles(w, T) == pytest.approx(dc, rel=2e-7)


def test_critical_dT_small_T_slope_4() -> None:
    for w in OMEGAS:
        h = 1e-5
        # slope 4 / (1 - w^2 T^2): the secant at h differs from 4 by (4/3) (w h)^2 ~ 3e-9
        assert critical_dT(w, h) / h == pytest.approx(4.0, abs=1e-8)
    assert critical_dT(3.0, 0.0) == 0.0


def test_real_pole_transition_above_one_over_omega() -> None:
    w = 3.5018
    for wt in (1.2, 2.0, 3.0):
        T = wt / w
        d = real_pole_transition_dT(w, T)
        assert d == pytest.approx(critical_dT_from_poles(w, T), rel=2e-7)
        assert not is_stable(w, d, T)
    assert real_pole_transition_dT(w, 0.05) == pytest.approx(critical_dT(w, 0.05), rel=1e-14)


@pytest.mark.parametrize("dT", [0.01, 0.1, 1.0, 3.0])
def test_stable_iff_T_below_one_over_omega(dT: float) -> None:
    w = 3.5018
    for wt in (0.1, 0.5, 0.9, 0.99):
        assert is_stable(w, dT, wt / w)
    for wt in (1.01, 1.5, 3.0):
        # trace of (26) = w - 1/T > 0: at least one pole in the RHP
        p = closed_loop_poles(w, dT, wt / w)
        assert np.max(p.real) > 0.0
        assert not is_stable(w, dT, wt / w)


def test_large_dT_limits_eq30_31_as_a_set() -> None:
    w, T = 3.1421, 0.05
    p = closed_loop_poles(w, 30.0 / w, T)
    # eqs. (30), (31) and lambda_3; neglected terms ~ w e^-30 / (1 - wT) ~ 4e-13
    assert _matched_error(p, np.array([w - 1.0 / T, 0.0, -w])) <= 1e-9
    # the '+' root of (27) is the one that tends to 0 (labels swapped in the paper)
    plus, minus, _ = closed_form_poles(w, 30.0 / w, T)
    assert abs(plus) < 1e-9 and minus.real == pytest.approx(w - 1.0 / T, abs=1e-9)


# ---------------------------------------------------------------------------------------------
# sampled-data loop
# ---------------------------------------------------------------------------------------------


def _typed_discrete(w: float, dT: float, T: float, Ts: float, delay: bool) -> np.ndarray:
    """Closed-loop discrete matrix from eq. (25)/(10) typed in and scipy expm (ZOH)."""
    b = math.exp(w * dT)
    if T == 0.0:
        A = np.array([[-w, w], [0.0, w]])
        B = np.array([[0.0], [-w]])
    else:
        A = np.array([[-w, w, 0.0], [0.0, w, -w], [0.0, 0.0, -1.0 / T]])
        B = np.array([[0.0], [0.0], [1.0 / T]])
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * Ts)
    Phi, Gam = E[:n, :n], E[:n, n:]
    k = np.zeros((1, n))
    k[0, 1] = -b / (1.0 - b)  # p_d = -b/(1-b) xi + ...
    if not delay:
        return Phi + Gam @ k
    return np.block([[Phi, Gam], [k, np.zeros((1, 1))]])


@pytest.mark.parametrize("delay", [False, True], ids=["no_delay", "delay"])
@pytest.mark.parametrize(("w", "dT", "T", "Ts"), [(3.5018, 0.05, 0.0, 1e-3),
                                                   (3.5018, 0.05, 0.05, 1e-3),
                                                   (2.5, 0.01, 0.1, 5e-3),
                                                   (4.5, 1.0, 0.01, 1e-2)])
def test_discrete_poles_vs_expm(w: float, dT: float, T: float, Ts: float, delay: bool) -> None:
    ref = np.linalg.eigvals(_typed_discrete(w, dT, T, Ts, delay))
    got = discrete_closed_loop_poles(w, dT, T, Ts, delay=delay)
    assert got.size == ref.size
    # c2d (python-control) vs scipy expm: both accurate to ~1e-15 on |z| <= 1
    assert _matched_error(got, ref) <= 1e-10


def test_discrete_loop_vs_python_control_feedback() -> None:
    w, dT, T, Ts = 3.5018, 0.05, 0.05, 1e-3
    b = math.exp(w * dT)
    plant = control.ss([[-w, w, 0], [0, w, -w], [0, 0, -1 / T]], [[0], [0], [1 / T]],
                       [[0, 1, 0]], [[0]])
    gd = control.c2d(plant, Ts, "zoh")
    k = control.ss([], [], [], [[-b / (1 - b)]], Ts)
    cl = control.feedback(gd, k, sign=1)  # positive feedback p_d = K xi
    assert _matched_error(cl.poles(), discrete_closed_loop_poles(w, dT, T, Ts)) <= 1e-12
    dcl = discrete_closed_loop(w, dT, T, Ts)
    assert dcl.ss.dt == Ts and dcl.is_stable()


def test_discrete_deadbeat_at_dT_equal_Ts() -> None:
    w, Ts = 3.5018, 1e-3
    z = discrete_closed_loop_poles(w, Ts, 0.0, Ts)
    np.testing.assert_allclose(np.sort(np.abs(z)), [0.0, math.exp(-w * Ts)], atol=1e-12)


@pytest.mark.parametrize("delay", [False, True], ids=["no_delay", "delay"])
@pytest.mark.parametrize("Ts", [1e-3, 1e-2])
def test_discrete_dT_limit_vs_closed_form(Ts: float, delay: bool) -> None:
    w = 3.5018
    lim = discrete_dT_limit(w, 0.0, Ts, delay=delay)
    assert lim == pytest.approx(closed_form_discrete_dT_limit(w, Ts, delay=delay), rel=1e-8)
    # stability changes across the limit (spectral radius, 1 % either side)
    assert discrete_closed_loop(w, 1.01 * lim, 0.0, Ts, delay=delay).is_stable()
    assert not discrete_closed_loop(w, 0.99 * lim, 0.0, Ts, delay=delay).is_stable()
    # about half a sample (no delay) or one sample (delay), to first order in w Ts
    assert lim / Ts == pytest.approx(1.0 if delay else 0.5, abs=1.2 * w * Ts)


def test_discrete_lag_limit_tends_to_continuous() -> None:
    w, dT = 3.5018, 0.05
    K = 1.0 / (1.0 - math.exp(-w * dT))
    for Ts in (1e-5, 1e-3):
        t0 = discrete_lag_limit(w, dT, Ts)
        t1 = discrete_lag_limit(w, dT, Ts, delay=True)
        assert t1 < t0 < 1.0 / w
        # first order in the equivalent delay tau = Ts/2 (+ Ts): 1/w - K tau; 1 % of the shift
        assert 1.0 / w - t0 == pytest.approx(K * 0.5 * Ts, rel=1e-2)
        assert 1.0 / w - t1 == pytest.approx(K * 1.5 * Ts, rel=1e-2)
    assert discrete_lag_limit(w, 0.5 * 1e-3, 1e-3, delay=True) == 0.0  # unstable even at T=0


# ---------------------------------------------------------------------------------------------
# margins
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("dT", [0.01, 0.05, 0.2, 1.0])
def test_margins_without_lag(dT: float) -> None:
    w = 3.5018
    m = loop_margins(w, dT)
    K = 1.0 / (1.0 - math.exp(-w * dT))
    # L = K w / (s - w): lower gain margin 1/K at w = 0, no upper one, PM = arccos(1/K)
    assert m.gain_margin_lower == pytest.approx(1.0 / K, rel=1e-9)
    assert math.isinf(m.gain_margin_upper)
    assert m.phase_margin == pytest.approx(math.degrees(math.acos(1.0 / K)), rel=1e-9)
    assert m.phase_crossover == pytest.approx(0.0, abs=1e-9)
    # S = (s - w) / (s + w (K - 1)): sup |S| = max(1, 1/(K - 1))
    assert m.stability_margin == pytest.approx(min(1.0, K - 1.0), rel=1e-6)
    cf = closed_form_margins(w, dT)
    assert cf.phase_margin == pytest.approx(m.phase_margin, rel=1e-9)


@pytest.mark.parametrize(("dT", "T"), [(0.05, 0.05), (0.2, 0.01), (1.0, 0.2)])
def test_margins_with_lag_vs_frequency_response(dT: float, T: float) -> None:
    w = 3.5018
    m = loop_margins(w, dT, T)
    K = 1.0 / (1.0 - math.exp(-w * dT))

    def L(x: float) -> complex:
        s = 1j * x
        return K * w / ((s - w) * (1.0 + s * T))

    assert m.gain_crossover is not None
    assert abs(L(m.gain_crossover)) == pytest.approx(1.0, abs=1e-9)
    pm = math.degrees(np.angle(L(m.gain_crossover))) + 180.0
    assert m.phase_margin == pytest.approx(pm, abs=1e-7)
    assert m.delay_margin == pytest.approx(math.radians(m.phase_margin) / m.gain_crossover)
    ww = np.geomspace(1e-3, 1e4, 200001)
    dist = np.abs(1.0 + K * w / ((1j * ww - w) * (1.0 + 1j * ww * T)))
    # dense-grid minimum is an upper bound, close to the H-infinity result
    assert m.stability_margin is not None
    assert m.stability_margin <= min(dist.min(), K - 1.0) + 1e-9
    assert m.stability_margin == pytest.approx(min(dist.min(), K - 1.0), rel=1e-4)


def test_delay_margin_by_pade() -> None:
    w, dT, T = 3.5018, 0.05, 0.05
    m = loop_margins(w, dT, T)
    K = 1.0 / (1.0 - math.exp(-w * dT))
    L = control.tf([K * w], np.polymul([1.0, -w], [T, 1.0]))
    for factor, stable in ((0.95, True), (1.05, False)):
        num, den = control.pade(factor * m.delay_margin, 8)
        cl = control.feedback(L * control.tf(num, den), 1)
        assert (np.max(cl.poles().real) < 0.0) == stable


def test_margins_json_safe_and_no_nan() -> None:
    m = loop_margins(3.5018, 0.05, 0.0)
    d = m.to_dict()
    text = json.dumps(d, allow_nan=False)
    assert '"gain_margin_upper": "inf"' in text
    for v in d.values():
        assert not (isinstance(v, float) and math.isnan(v))


# ---------------------------------------------------------------------------------------------
# bad input, no NaN leaks
# ---------------------------------------------------------------------------------------------

BAD_LOOP = [
    ({"omega": 0.0}, "omega"),
    ({"omega": -3.0}, "omega"),
    ({"omega": math.nan}, "omega"),
    ({"omega": math.inf}, "omega"),
    ({"omega": True}, "omega"),
    ({"omega": "fast"}, "omega"),
    ({"dT": 0.0}, "dT"),
    ({"dT": -0.05}, "dT"),
    ({"dT": math.nan}, "dT"),
    ({"dT": math.inf}, "dT"),
    ({"dT": 1000.0}, "dT"),  # omega*dT > 700: exp overflows
    ({"dT": 1e-13}, "dT"),  # omega*dT < 1e-10: 1 - b has no digits
    ({"zmp_lag": -0.01}, "zmp_lag"),
    ({"zmp_lag": math.nan}, "zmp_lag"),
    ({"zmp_lag": math.inf}, "zmp_lag"),
    ({"zmp_lag": 1e-20}, "zmp_lag"),  # omega*T < 1e-9: below round-off next to 1/T
]


@pytest.mark.parametrize(("bad", "name"), BAD_LOOP, ids=[f"{k}={v}" for (b, _) in BAD_LOOP
                                                         for k, v in b.items()])
def test_bad_loop_parameters(bad: dict, name: str) -> None:
    kw = {"omega": 3.5018, "dT": 0.05, "zmp_lag": 0.05} | bad
    for f in (closed_loop_poles, closed_loop_model, is_stable, closed_form_poles):
        with pytest.raises(InvalidParameterError, match=rf"`{name}` must be"):
            f(**kw)
    if name != "zmp_lag":
        with pytest.raises(InvalidParameterError, match=f"`{name}`"):
            steady_state_com(0.1, 0.01, kw["omega"], kw["dT"])


@pytest.mark.parametrize(("kwargs", "name", "msg"), [
    ({"omega": 3.5018, "zmp_lag": 0.3}, "zmp_lag", "unstable for every dT"),
    ({"omega": 2.0, "zmp_lag": 0.5}, "zmp_lag", "< 1/omega"),
    ({"omega": 3.5018, "zmp_lag": -0.1}, "zmp_lag", ">= 0"),
    ({"omega": -1.0, "zmp_lag": 0.1}, "omega", "> 0"),
    ({"omega": 3.0, "zmp_lag": math.nan}, "zmp_lag", "finite"),
], ids=["wT>1", "wT=1", "T<0", "omega<0", "T=nan"])
def test_bad_critical_dT(kwargs: dict, name: str, msg: str) -> None:
    with pytest.raises(InvalidParameterError, match=rf"`{name}`.*{msg}"):
        critical_dT(**kwargs)


def test_bad_other_inputs() -> None:
    with pytest.raises(InvalidParameterError, match="`cp_desired`"):
        steady_state_com(math.nan, 0.0, 3.5, 0.05)
    with pytest.raises(InvalidParameterError, match="`com_bias`"):
        steady_state_com(0.1, [0.0, math.inf], 3.5, 0.05)
    with pytest.raises(InvalidParameterError, match="`com_bias`"):
        steady_state_com([0.1, 0.2], [0.0, 0.1, 0.2], 3.5, 0.05)
    with pytest.raises(InvalidParameterError, match=r"`zmp_lag`.*no steady state"):
        steady_state_com(0.1, 0.0, 3.5, 0.05, zmp_lag=0.5)
    with pytest.raises(InvalidParameterError, match="`Ts` must be > 0"):
        discrete_closed_loop(3.5, 0.05, 0.0, 0.0)
    with pytest.raises(InvalidParameterError, match="`Ts`"):
        discrete_lag_limit(3.5, 0.05, -1e-3)
    with pytest.raises(InvalidParameterError, match="`Ts`"):
        closed_form_discrete_dT_limit(3.5, 0.5, delay=True)  # e^{w Ts} >= 2
    with pytest.raises(InvalidParameterError, match=r"`zmp_lag`.*margins are undefined"):
        loop_margins(3.5, 0.05, 0.3)
    with pytest.raises(InvalidParameterError, match="`zmp_lag`"):
        real_pole_transition_dT(2.0, 0.5)  # omega*T == 1
    with pytest.raises(InvalidParameterError, match="`zmp_lag` must be > 0"):
        critical_dT_from_poles(3.5, 0.0)


def test_no_nan_leaks_over_wide_ranges(rng: np.random.Generator) -> None:
    for _ in range(40):
        w = float(10.0 ** rng.uniform(-1, 2))
        wd = float(10.0 ** rng.uniform(-10, math.log10(700.0)))
        T = float(rng.uniform(0.0, 3.0)) / w
        p = closed_loop_poles(w, wd / w, T)
        assert np.all(np.isfinite(p))
        assert np.all(np.isfinite(closed_form_poles(w, wd / w, T)))
        if w * T < 1.0:
            assert math.isfinite(steady_state_com(0.1, 1e-3, w, wd / w, zmp_lag=T))
            assert math.isfinite(critical_dT(w, T))
    m = loop_margins(3.5, 1e-9, 0.0)  # huge gain K ~ 3e8
    assert all(v is None or not math.isnan(v) for v in m.to_dict().values()
               if not isinstance(v, str))
