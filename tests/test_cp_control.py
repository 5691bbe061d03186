r"""Tests of :mod:`cpmodel.cp_control`: the CP control law (12), its gain, the ideal ZMP and the
CPS saw-tooth schedule.

The defining property of eq. (12) is checked by two independent routes: the constant ZMP it
returns, held for exactly ``dT``, moves the CP to ``cp_desired`` under eq. (13)
(:func:`cpmodel.lip.cp_solution`) and under a ``solve_ivp`` integration of the LIP (2).
The gain, the paper's two printed forms of (12), the CPT form ``p = p_ref + K (xi - xi_ref)``
and the CasADi Jacobians are compared with NumPy / finite differences.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cpmodel.cp_control import (
    ControlMode,
    CptReference,
    build_cp_control_law,
    build_cps_dT,
    build_ideal_zmp,
    cp_control_law,
    cp_gain,
    ideal_zmp,
)
from cpmodel.errors import InvalidParameterError
from cpmodel.lip import capture_point, cp_solution

IVP = {"method": "DOP853", "rtol": 1e-11, "atol": 1e-13}


def _random_law_case(rng: np.random.Generator, n: int | None = None):
    """CP [m], desired CP [m], omega [1/s], dT [s] (a control horizon of 20-800 ms)."""
    shape = (2,) if n is None else (n, 2)
    return (
        rng.uniform(-0.3, 0.3, shape),
        rng.uniform(-0.3, 0.3, shape),
        float(rng.uniform(2.5, 5.0)),
        float(rng.uniform(0.02, 0.8)),
    )


# --------------------------------------------------------------------------------------------
# eq. (12): the defining property
# --------------------------------------------------------------------------------------------


def test_control_law_reaches_cp_desired_in_dT_eq13(rng: np.random.Generator) -> None:
    for _ in range(50):
        xi, xi_d, w, dT = _random_law_case(rng)
        p = cp_control_law(xi, xi_d, w, dT)
        assert p.shape == (2,)
        # |p| <= K |xi - xi_d| + |xi_d| ~ 30 m at dT = 20 ms; eq. (13) then multiplies by
        # e^{omega dT} <= e^4: round-off ~ eps * 30 * 55 ~ 4e-13, far below 1e-10
        np.testing.assert_allclose(cp_solution(xi, p, w, dT), xi_d, rtol=0, atol=1e-10)


def test_control_law_reaches_cp_desired_vectorised(rng: np.random.Generator) -> None:
    xi, xi_d, w, dT = _random_law_case(rng, n=40)
    p = cp_control_law(xi, xi_d, w, dT)
    assert p.shape == (40, 2)
    np.testing.assert_allclose(cp_solution(xi, p, w, dT), xi_d, rtol=0, atol=1e-10)
    for k in (0, 17, 39):
        # row k of the (N, 2) evaluation is the (2,) evaluation of row k
        np.testing.assert_allclose(p[k], cp_control_law(xi[k], xi_d[k], w, dT), rtol=0, atol=0)
    # a single desired CP broadcasts over N current CPs
    p_b = cp_control_law(xi, xi_d[0], w, dT)
    np.testing.assert_allclose(cp_solution(xi, p_b, w, dT), np.broadcast_to(xi_d[0], (40, 2)),
                               rtol=0, atol=1e-10)


def test_control_law_reaches_cp_desired_under_lip_solve_ivp(rng: np.random.Generator) -> None:
    """Second route: integrate the LIP (2) itself with the constant ZMP of (12) for dT."""
    worst = 0.0
    for _ in range(10):
        x0, v0 = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.6, 0.6, 2)
        xi_d = rng.uniform(-0.3, 0.3, 2)
        w, dT = float(rng.uniform(2.5, 5.0)), float(rng.uniform(0.05, 0.55))
        p = cp_control_law(capture_point(x0, v0, w), xi_d, w, dT)

        def rhs(_t: float, y: np.ndarray, p: np.ndarray = p, w: float = w) -> np.ndarray:
            return np.concatenate([y[2:], w**2 * (y[:2] - p)])

        sol = solve_ivp(rhs, (0.0, dT), np.concatenate([x0, v0]), **IVP)
        xi_end = capture_point(sol.y[:2, -1], sol.y[2:, -1], w)
        worst = max(worst, float(np.max(np.abs(xi_end - xi_d))))
    # DOP853 at rtol 1e-11 over <= 0.55 s: global error ~1e-11 * |y| with |v| <= ~10 m/s for
    # the aggressive ZMPs of short dT, divided by omega in eq. (7); measured 3e-12
    assert worst < 1e-9


def test_paper_forms_of_eq12_agree(rng: np.random.Generator) -> None:
    for _ in range(50):
        xi, xi_d, w, dT = _random_law_case(rng)
        b = np.exp(w * dT)
        first = (xi_d - b * xi) / (1 - b)  # left form of (12)
        second = 1 / (1 - b) * xi_d - b / (1 - b) * xi  # right form of (12)
        got = cp_control_law(xi, xi_d, w, dT)
        # both forms and cpmodel are a handful of roundings of numbers up to K |xi| ~ 15 m;
        # 1/(1-b) itself carries eps / (omega dT) ~ 4e-15 relative at dT = 20 ms
        np.testing.assert_allclose(first, second, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(got, first, rtol=1e-13, atol=1e-13)


def test_cp_control_law_fixed_point_and_direction(rng: np.random.Generator) -> None:
    xi, xi_d, w, dT = _random_law_case(rng)
    # xi_d = xi: the ZMP sits under the CP (the CP then stays where it is, eq. 9)
    np.testing.assert_allclose(cp_control_law(xi, xi, w, dT), xi, rtol=0, atol=1e-15)
    # otherwise the ZMP lies on the line through xi and xi_d, behind xi as seen from xi_d
    p = cp_control_law(xi, xi_d, w, dT)
    d, e = xi - p, xi_d - xi
    assert abs(d[0] * e[1] - d[1] * e[0]) < 1e-14
    assert float(np.dot(d, e)) > 0.0


# --------------------------------------------------------------------------------------------
# gain, CPT form, ideal ZMP
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("w", "dT"),
    [(3.1421, 0.05), (3.5018, 0.05), (3.5018, 0.8), (5.0, 0.001), (2.5, 3.0)],
    ids=["fig11", "default-cpt", "default-step", "tiny-dT", "long-dT"],
)
def test_cp_gain_closed_forms(w: float, dT: float) -> None:
    b = np.exp(w * dT)
    k = cp_gain(w, dT)
    assert isinstance(k, float)
    # b/(b-1) loses ~eps/(omega dT) relative to cancellation in b - 1 (2e-13 at 5 ms^-1 * 1 ms)
    assert k == pytest.approx(b / (b - 1), rel=1e-12)
    assert k == pytest.approx(1 / (1 - np.exp(-w * dT)), rel=1e-12)
    assert k > 1.0


def test_cp_gain_is_the_jacobian_of_the_law() -> None:
    """d p / d xi = -b/(1-b) = K and d p / d xi_d = 1/(1-b) = 1 - K (CasADi, symbolic)."""
    import casadi as ca

    f = build_cp_control_law()
    cp, cpd = ca.SX.sym("cp", 2), ca.SX.sym("cp_desired", 2)
    w, dT = 3.1421, 0.05
    p = f(cp, cpd, w, dT)
    j_cp = np.asarray(ca.evalf(ca.jacobian(p, cp)))
    j_cpd = np.asarray(ca.evalf(ca.jacobian(p, cpd)))
    k = cp_gain(w, dT)
    # K ~ 6.9: both are a few roundings of exp(w dT) and divisions
    np.testing.assert_allclose(j_cp, k * np.eye(2), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(j_cpd, (1 - k) * np.eye(2), rtol=1e-13, atol=1e-13)


def test_cpt_form_with_constant_reference_zmp(rng: np.random.Generator) -> None:
    """NOTES: with xi_d = xi_ref(t + dT) under a constant p_ref, p = p_ref + K (xi - xi_ref)."""
    for _ in range(30):
        xi, xi_ref, w, dT = _random_law_case(rng)
        p_ref = rng.uniform(-0.3, 0.3, 2)
        xi_d = cp_solution(xi_ref, p_ref, w, dT)
        got = cp_control_law(xi, xi_d, w, dT)
        expected = p_ref + cp_gain(w, dT) * (xi - xi_ref)
        # round-off of terms up to K * 0.6 ~ 30 m amplified by e^{omega dT} in xi_d
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


def test_ideal_zmp_consistent_with_the_law(rng: np.random.Generator) -> None:
    law, ideal = build_cp_control_law(), build_ideal_zmp()
    for _ in range(20):
        c0, c1, w, T = _random_law_case(rng)
        p = ideal_zmp(c0, c1, w, T)
        # the same expression: identical numbers
        np.testing.assert_array_equal(p, cp_control_law(c0, c1, w, T))
        np.testing.assert_array_equal(
            np.asarray(ideal(c0, c1, w, T)), np.asarray(law(c0, c1, w, T))
        )
        # the CP starting at c0 reaches c1 after the phase duration T under the ideal ZMP
        np.testing.assert_allclose(cp_solution(c0, p, w, T), c1, rtol=0, atol=1e-10)


@pytest.mark.parametrize(
    ("argument", "value"),
    [
        pytest.param("duration", 0.0, id="duration-zero"),
        pytest.param("duration", -0.8, id="duration-negative"),
        pytest.param("cp_start", [0.0, 0.0, 0.0], id="cp_start-shape"),
        pytest.param("cp_end", [float("nan"), 0.0], id="cp_end-nan"),
        pytest.param("omega", 0.0, id="omega-zero"),
    ],
)
def test_ideal_zmp_bad_input_names_its_own_arguments(argument: str, value: object) -> None:
    kwargs = {"cp_start": [0.0, 0.0], "cp_end": [0.05, 0.05], "omega": 3.5, "duration": 0.8}
    kwargs[argument] = value
    with pytest.raises(InvalidParameterError, match=f"^`{argument}` must be "):
        ideal_zmp(**kwargs)


# --------------------------------------------------------------------------------------------
# CPS schedule: dT(tau) = max(T - tau, dT_min)
# --------------------------------------------------------------------------------------------


def test_cps_dT_values_slope_and_saturation() -> None:
    f = build_cps_dT()
    T, dT_min = 0.8, 0.05  # [s] default step time and CPS lower limit
    tau = np.linspace(0.0, T, 801)
    dT = np.array([float(f(s, T, dT_min)) for s in tau])
    # fmax of the same float64 operands: exactly NumPy's maximum
    np.testing.assert_array_equal(dT, np.maximum(T - tau, dT_min))
    assert dT[0] == T  # re-initialised to the phase duration at the phase start
    free = T - tau[1:] > dT_min  # both ends of the interval unsaturated
    slope = np.diff(dT) / np.diff(tau)
    # differences of numbers ~0.8 over 1 ms steps: round-off ~ eps * 0.8 / 1e-3 ~ 2e-13
    np.testing.assert_allclose(slope[free], -1.0, rtol=0, atol=1e-10)
    saturated = tau >= T - dT_min + 1e-12  # (T - tau is 0.05 + 4e-17 at tau = 0.75)
    assert np.count_nonzero(saturated) == 50
    np.testing.assert_array_equal(dT[saturated], dT_min)
    assert np.all(dT >= dT_min)


def test_cps_dT_saw_tooth_over_phases() -> None:
    f = build_cps_dT()
    T, dT_min, n_phases = 0.8, 0.05, 3
    t = np.arange(0, n_phases * 800) * 1e-3  # [s] a 1 kHz control clock
    tau = t - np.floor(t / T + 1e-9) * T
    dT = np.array([float(f(s, T, dT_min)) for s in tau])
    starts = np.flatnonzero(np.isclose(tau, 0.0, atol=1e-9))
    assert starts.tolist() == [0, 800, 1600]
    # at each phase start the saw tooth jumps from dT_min back up to T
    for k in starts[1:]:
        assert dT[k - 1] == dT_min
        assert dT[k] == pytest.approx(T, abs=1e-12)
    # periodic: every phase has the same profile (tau computed from t carries ~1e-16 error)
    np.testing.assert_allclose(dT[:800], dT[800:1600], rtol=0, atol=1e-12)
    np.testing.assert_allclose(dT[:800], dT[1600:], rtol=0, atol=1e-12)


def test_cps_dT_overrun_keeps_minimum() -> None:
    f = build_cps_dT()
    for tau in (0.8, 0.9, 5.0):  # a phase that lasts longer than planned
        assert float(f(tau, 0.8, 0.05)) == 0.05


def test_cps_dT_jacobian_slope_minus_one() -> None:
    import casadi as ca

    f = build_cps_dT()
    tau, T, m = ca.SX.sym("tau"), ca.SX.sym("T"), ca.SX.sym("m")
    expr = f(tau, T, m)
    grad = ca.Function("cps_dT_grad", [tau, T, m], [ca.gradient(expr, ca.vertcat(tau, T, m))])
    np.testing.assert_array_equal(np.asarray(grad(0.2, 0.8, 0.05)).ravel(), [-1.0, 1.0, 0.0])
    np.testing.assert_array_equal(np.asarray(grad(0.79, 0.8, 0.05)).ravel(), [0.0, 0.0, 1.0])


# --------------------------------------------------------------------------------------------
# Jacobians vs finite differences; names; enums
# --------------------------------------------------------------------------------------------

CP_BUILDERS = {
    "cp_control_law": build_cp_control_law,
    "ideal_zmp": build_ideal_zmp,
    "cps_dT": build_cps_dT,
}


@pytest.mark.parametrize("name", list(CP_BUILDERS))
def test_jacobian_vs_finite_differences(name, rng, sample_inputs, jacobian_pairs) -> None:
    f = CP_BUILDERS[name]()
    h = 1e-6  # relative FD step, near the optimum eps^(1/3) of a central difference
    checked = 0
    while checked < 3:
        args = sample_inputs(f, rng)
        if name == "cps_dT" and abs(args[1] - args[0] - args[2]) < 1e-3:
            continue  # stay clear of the kink of max(T - tau, dT_min)
        checked += 1
        for out_name, in_name, j_sym, j_fd in jacobian_pairs(f, args, h):
            # truncation h^2/6 |p'''| with |d^3 p / d dT^3| <= ~1e3 m/s^3 at dT = 20 ms
            # (~2e-10) plus round-off eps |p| / h ~ 2e-16 * 30 / 1e-6 ~ 6e-9; measured <= 2e-10
            np.testing.assert_allclose(
                j_sym, j_fd, rtol=1e-7, atol=1e-7, err_msg=f"d {out_name} / d {in_name}"
            )


EXPECTED_NAMES = [
    (build_cp_control_law, "cp_control_law", ["cp", "cp_desired", "omega", "dT"],
     ["zmp_desired"]),
    (build_ideal_zmp, "ideal_zmp", ["cp_start", "cp_end", "omega", "duration"], ["zmp"]),
    (build_cps_dT, "cps_dT", ["time_in_phase", "phase_duration", "dT_min"], ["dT"]),
]


@pytest.mark.parametrize(
    ("builder", "name", "inputs", "outputs"), EXPECTED_NAMES, ids=[e[1] for e in EXPECTED_NAMES]
)
def test_function_names_and_keyword_call(builder, name, inputs, outputs, rng, sample_inputs):
    f = builder()
    assert f.name() == name
    assert f.name_in() == inputs
    assert f.name_out() == outputs
    assert builder() is f
    args = sample_inputs(f, rng)
    positional = f.call(args)
    by_keyword = f(**dict(zip(inputs, args, strict=True)))
    assert set(by_keyword) == set(outputs)
    for out_name, value in zip(outputs, positional, strict=True):
        np.testing.assert_array_equal(np.asarray(by_keyword[out_name]), np.asarray(value))


def test_keyword_call_matches_wrapper() -> None:
    out = build_cp_control_law()(cp=[0.1, 0.0], cp_desired=[0.2, 0.05], omega=3.5, dT=0.05)
    np.testing.assert_array_equal(
        np.asarray(out["zmp_desired"]).ravel(), cp_control_law([0.1, 0.0], [0.2, 0.05], 3.5, 0.05)
    )


def test_enums_match_the_fmu_interface() -> None:
    # DESIGN.md: controller parameter `mode`: 0 = CPT, 1 = CPS
    assert ControlMode.CPT == 0 and ControlMode.CPS == 1
    assert ControlMode(1) is ControlMode.CPS
    assert [m.name for m in CptReference] == ["NEXT_PHASE", "EXTRAPOLATE"]
    assert CptReference(0) is CptReference.NEXT_PHASE


# --------------------------------------------------------------------------------------------
# Bad input; no NaN leaks
# --------------------------------------------------------------------------------------------

_GOOD = {"cp": [0.1, 0.0], "cp_desired": [0.2, 0.05], "omega": 3.5, "dT": 0.05}

_POINT_BAD = [
    pytest.param([0.1, 0.2, 0.3], id="shape(3,)"),
    pytest.param(np.zeros((2, 3)), id="shape(2,3)"),
    pytest.param([[0.0, 1.0], [2.0]], id="ragged"),
    pytest.param("ab", id="string"),
    pytest.param(0.1, id="scalar"),
    pytest.param([float("nan"), 0.0], id="nan"),
    pytest.param([0.0, -float("inf")], id="-inf"),
]

_POSITIVE_BAD = [
    pytest.param(0.0, id="zero"),
    pytest.param(-0.05, id="negative"),
    pytest.param(float("nan"), id="nan"),
    pytest.param(float("inf"), id="inf"),
    pytest.param("abc", id="string"),
    pytest.param(True, id="bool"),
    pytest.param(None, id="None"),
]


def _law_cases() -> list:
    cases = []
    for arg in _GOOD:
        table = _POINT_BAD if arg in ("cp", "cp_desired") else _POSITIVE_BAD
        cases += [pytest.param(arg, p.values[0], id=f"{arg}-{p.id}") for p in table]
    return cases


@pytest.mark.parametrize(("argument", "value"), _law_cases())
def test_cp_control_law_bad_input(argument: str, value: object) -> None:
    kwargs = dict(_GOOD, **{argument: value})
    with pytest.raises(InvalidParameterError, match=f"^`{argument}` must be "):
        cp_control_law(**kwargs)


@pytest.mark.parametrize(
    ("cp", "cp_desired"),
    [
        pytest.param(np.zeros(2), np.zeros((3, 2)), id="(2,)-vs-(3,2)"),
        pytest.param(np.zeros((4, 2)), np.zeros((3, 2)), id="(4,2)-vs-(3,2)"),
        pytest.param(np.zeros((1, 2)), np.zeros((3, 2)), id="(1,2)-vs-(3,2)"),
    ],
)
def test_cp_control_law_mismatched_shapes(cp: np.ndarray, cp_desired: np.ndarray) -> None:
    with pytest.raises(InvalidParameterError, match=r"^`cp_desired` must be an array of shape"):
        cp_control_law(cp, cp_desired, 3.5, 0.05)


@pytest.mark.parametrize(("argument", "value"),
                         [pytest.param(a, p.values[0], id=f"{a}-{p.id}")
                          for a in ("omega", "dT") for p in _POSITIVE_BAD])
def test_cp_gain_bad_input(argument: str, value: object) -> None:
    kwargs = dict({"omega": 3.5, "dT": 0.05}, **{argument: value})
    with pytest.raises(InvalidParameterError, match=f"^`{argument}` must be "):
        cp_gain(**kwargs)


@pytest.mark.parametrize(
    ("w", "dT"),
    [(3.5, 10.0), (8.0, 87.5), (8.0, 100.0), (100.0, 50.0)],
    ids=["omega*dT=35", "omega*dT=700", "omega*dT=800", "omega*dT=5000"],
)
def test_no_nan_from_cp_control_law_at_large_omega_dT(w: float, dT: float) -> None:
    """b = e^{omega dT} overflows to inf beyond 709.78; (xi_d - inf xi)/(1 - inf) = NaN.

    The exact law tends to p = xi (the CP has all the time in the world): 1/(b - 1) < 1e-15
    already at omega dT = 35, so the result is xi to round-off.
    """
    xi, xi_d = np.array([0.1, -0.05]), np.array([0.2, 0.05])
    p = cp_control_law(xi, xi_d, w, dT)
    assert not np.any(np.isnan(p)), f"cp_control_law returned {p}"
    np.testing.assert_allclose(p, xi, rtol=0, atol=1e-15)
    # the symbolic Function (what the FMUs evaluate) must not produce NaN either
    p_sym = np.asarray(build_cp_control_law()(xi, xi_d, w, dT)).ravel()
    np.testing.assert_allclose(p_sym, xi, rtol=0, atol=1e-15)
    # 1/(1 - e^{-omega dT}) = 1 + e^{-omega dT} + ...: 1 to within 1 ulp beyond omega dT = 35
    assert cp_gain(w, dT) == pytest.approx(1.0, rel=0, abs=1e-15)


def test_cp_control_law_small_dT_is_accurate() -> None:
    """At dT -> 0 the gain grows like 1/(omega dT); 1 - b must not lose the digits.

    Reference: p = xi - (xi_d - xi) / expm1(omega dT), algebraically equal to (12) and free of
    the cancellation in 1 - e^{omega dT}.
    """
    xi, xi_d, w = np.array([0.1, -0.05]), np.array([0.2, 0.05]), 3.5
    for dT in (1e-3, 1e-5, 1e-7):
        expected = xi - (xi_d - xi) / np.expm1(w * dT)
        # |p| ~ 0.1 / (w dT); 1 - exp(w dT) computed directly is only good to eps / (w dT)
        # relative; 1e-9 relative still admits the direct form down to dT = 1e-7 s
        np.testing.assert_allclose(cp_control_law(xi, xi_d, w, dT), expected, rtol=1e-9)
    # a CP already on target needs no ZMP shift, however small dT
    np.testing.assert_allclose(cp_control_law(xi, xi, w, 1e-9), xi, rtol=0, atol=1e-15)
