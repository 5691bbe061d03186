r"""Tests of :mod:`cpmodel.lip` (paper eqs. 2-14) and of the validation helpers it uses.

Every equation is checked against an independent computation:

* eq. (2)/(3) and the closed form (4): ``scipy.integrate.solve_ivp`` of
  :math:`\ddot x = \omega^2 (x - p)` written here in NumPy, and of the CasADi right-hand side;
* eq. (7)-(9), (14): finite differences of :math:`\xi = x + \dot x/\omega` along a
  ``solve_ivp`` trajectory, and the matrix form (10);
* eq. (11)/(13): ``solve_ivp`` of the CP ODE and, by a second route, eq. (7) of eq. (4);
* CasADi Jacobians of every builder vs. central finite differences;
* named inputs/outputs and keyword calls; the bad-input tables of the numeric wrappers; no NaN
  leaking out of the public functions.
"""

from __future__ import annotations

import math
import re

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cpmodel._validation import (
    check_finite,
    check_in_range,
    check_nonnegative,
    check_points,
    check_positive,
    check_positive_int,
)
from cpmodel.errors import CPWalkError, InvalidParameterError
from cpmodel.lip import (
    GRAVITY,
    build_capture_point,
    build_com_dynamics,
    build_cp_dynamics,
    build_cp_solution,
    build_lip_dynamics,
    build_lip_solution,
    build_theta_dynamics,
    capture_point,
    cp_solution,
    lip_solution,
    omega,
)

# solve_ivp settings used throughout: DOP853 (8th order) with a local error target far below
# the tolerances asserted below, so that the integrator is the independent "truth".
IVP = {"method": "DOP853", "rtol": 1e-11, "atol": 1e-13}

N_CASES = 12  # random states per ODE comparison (each solve_ivp takes a few ms)


def _lip_rhs(p: np.ndarray, w: float):
    """Eq. (2) written independently of cpmodel: y = [x, y, vx, vy]."""

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[2:], w**2 * (y[:2] - p)])

    return rhs


def _random_case(
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """COM position [m], velocity [m/s], ZMP [m], omega [1/s], horizon t [s]."""
    return (
        rng.uniform(-0.3, 0.3, 2),
        rng.uniform(-0.6, 0.6, 2),
        rng.uniform(-0.3, 0.3, 2),
        float(rng.uniform(2.5, 5.0)),
        float(rng.uniform(0.05, 1.0)),
    )


# --------------------------------------------------------------------------------------------
# omega()
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("com_height", "gravity"),
    [(0.8, GRAVITY), (0.814, 9.81), (1.0, 9.80665), (0.25, 1.62), (3.0, 24.79)],
    ids=["default-0.8m", "kajita-0.814m", "1m-standard-g", "moon", "jupiter"],
)
def test_omega_closed_form(com_height: float, gravity: float) -> None:
    w = omega(com_height, gravity)
    assert isinstance(w, float)
    # closed form with the math module (independent of NumPy); both are correctly rounded
    # square roots of the same quotient, so they agree to the last bit
    assert w == math.sqrt(gravity / com_height)
    # defining property of the LIP frequency: omega^2 z_c = g (a few ulp from two roundings)
    assert w**2 * com_height == pytest.approx(gravity, rel=4e-16)


def test_omega_default_gravity_and_paper_value() -> None:
    assert omega(0.8) == omega(0.8, 9.81)
    # hand value: sqrt(9.81 / 0.8) = sqrt(12.2625) = 3.50178...
    assert omega(0.8) == pytest.approx(3.5017852, abs=1e-7)
    # Fig. 11 of the paper uses omega = 3.1421 1/s, i.e. z_c = g / omega^2 = 0.99364 m
    assert omega(9.81 / 3.1421**2) == pytest.approx(3.1421, rel=1e-14)


_BAD_SCALARS = [
    pytest.param(0.0, "0.0", id="zero"),
    pytest.param(-0.1, "-0.1", id="negative"),
    pytest.param(float("nan"), "nan", id="nan"),
    pytest.param(float("inf"), "inf", id="inf"),
    pytest.param(-float("inf"), "-inf", id="-inf"),
    pytest.param("abc", "'abc'", id="string"),
    pytest.param(True, "True", id="bool"),
    pytest.param(None, "None", id="None"),
    pytest.param([0.8, 0.9], "[0.8, 0.9]", id="list"),
    pytest.param(1 + 0j, "(1+0j)", id="complex"),
]


@pytest.mark.parametrize("argument", ["com_height", "gravity"])
@pytest.mark.parametrize(("value", "shown"), _BAD_SCALARS)
def test_omega_bad_input(argument: str, value: object, shown: str) -> None:
    kwargs = {"com_height": 0.8, "gravity": GRAVITY, argument: value}
    pattern = f"^`{argument}` must be .*, got {re.escape(shown)}$"
    with pytest.raises(InvalidParameterError, match=pattern) as exc:
        omega(**kwargs)
    assert isinstance(exc.value, ValueError)
    assert isinstance(exc.value, CPWalkError)
    assert exc.value.name == argument
    assert exc.value.value is value


def test_omega_message_names_allowed_range() -> None:
    with pytest.raises(InvalidParameterError, match=r"^`com_height` must be > 0 m, got -0\.1$"):
        omega(-0.1)
    with pytest.raises(InvalidParameterError, match=r"^`gravity` must be > 0 m/s\^2, got 0$"):
        omega(0.8, 0)


# --------------------------------------------------------------------------------------------
# eq. (2)/(3): LIP dynamics; eq. (4): closed-form solution
# --------------------------------------------------------------------------------------------


def test_lip_dynamics_matches_state_space_form_eq3(rng: np.random.Generator) -> None:
    f = build_lip_dynamics()
    for _ in range(20):
        x, v, p, w, _t = _random_case(rng)
        vel, acc = (np.asarray(o).ravel() for o in f(x, v, p, w))
        for axis in range(2):
            # eq. (3): sigma_dot = [[0, 1], [w^2, 0]] sigma + [0, -w^2] p, per axis
            a = np.array([[0.0, 1.0], [w**2, 0.0]])
            b = np.array([0.0, -(w**2)])
            sigma_dot = a @ np.array([x[axis], v[axis]]) + b * p[axis]
            # same arithmetic in a different order: a few ulp of |w^2 x| ~ 10
            np.testing.assert_allclose([vel[axis], acc[axis]], sigma_dot, rtol=0, atol=1e-14)


def test_lip_solution_eq4_vs_solve_ivp(rng: np.random.Generator) -> None:
    worst = 0.0
    for _ in range(N_CASES):
        x0, v0, p, w, t = _random_case(rng)
        sol = solve_ivp(_lip_rhs(p, w), (0.0, t), np.concatenate([x0, v0]), **IVP)
        assert sol.success
        com, vel = lip_solution(x0, v0, p, w, t)
        ref = sol.y[:, -1]
        scale = max(1.0, float(np.max(np.abs(ref))))
        worst = max(worst, float(np.max(np.abs(np.concatenate([com, vel]) - ref))) / scale)
    # DOP853 at rtol 1e-11 over <= 70 steps, amplified by the unstable mode e^{omega t} <= e^5:
    # the global error stays a few 1e-12 relative (measured 3e-12); 1e-9 leaves a wide margin
    # while any wrong sign or factor in eq. (4) would show at the 1e-2 level.
    assert worst < 1e-9


def test_lip_dynamics_integrated_equals_eq4(rng: np.random.Generator) -> None:
    """Integrate the CasADi right-hand side (eq. 2/3) and compare with the CasADi eq. (4)."""
    dyn, closed = build_lip_dynamics(), build_lip_solution()
    for _ in range(4):
        x0, v0, p, w, t = _random_case(rng)

        def rhs(_t: float, y: np.ndarray, p: np.ndarray = p, w: float = w) -> np.ndarray:
            vel, acc = dyn(y[:2], y[2:], p, w)
            return np.concatenate([np.asarray(vel).ravel(), np.asarray(acc).ravel()])

        sol = solve_ivp(rhs, (0.0, t), np.concatenate([x0, v0]), **IVP)
        com, vel = closed(x0, v0, p, w, t)
        got = np.concatenate([np.asarray(com).ravel(), np.asarray(vel).ravel()])
        # same integrator error budget as above (relative to max(1, |y|))
        scale = max(1.0, float(np.max(np.abs(got))))
        np.testing.assert_allclose(got, sol.y[:, -1], rtol=0, atol=1e-9 * scale)


def test_lip_solution_at_t0_and_equilibrium(rng: np.random.Generator) -> None:
    x0, v0, p, w, _t = _random_case(rng)
    com, vel = lip_solution(x0, v0, p, w, 0.0)
    # cosh(0) = 1, sinh(0) = 0: the initial state comes back exactly
    np.testing.assert_array_equal(com, x0)
    np.testing.assert_array_equal(vel, v0)
    # COM at rest over the ZMP is an equilibrium for any t (unstable, but exact)
    com, vel = lip_solution(p, [0.0, 0.0], p, w, 0.7)
    np.testing.assert_allclose(com, p, rtol=0, atol=1e-15)
    np.testing.assert_allclose(vel, 0.0, rtol=0, atol=1e-15)


def test_lip_solution_vectorised_and_broadcast(rng: np.random.Generator) -> None:
    n = 7
    x0, v0 = rng.uniform(-0.3, 0.3, (n, 2)), rng.uniform(-0.6, 0.6, (n, 2))
    p, w, t = rng.uniform(-0.3, 0.3, 2), 3.5, 0.4
    com, vel = lip_solution(x0, v0, p, w, t)
    assert com.shape == vel.shape == (n, 2)
    for k in range(n):
        c1, v1 = lip_solution(x0[k], v0[k], p, w, t)
        # the (N, 2) path and the (2,) path evaluate the same expression
        np.testing.assert_allclose(com[k], c1, rtol=0, atol=1e-15)
        np.testing.assert_allclose(vel[k], v1, rtol=0, atol=1e-15)
    # a single velocity broadcasts over N positions
    com_b, _ = lip_solution(x0, v0[0], p, w, t)
    np.testing.assert_allclose(com_b[0], com[0], rtol=0, atol=1e-15)


# --------------------------------------------------------------------------------------------
# eq. (7): capture point; eq. (8)/(14), (9), (10) along a trajectory
# --------------------------------------------------------------------------------------------


def test_capture_point_shapes_and_values(rng: np.random.Generator) -> None:
    x, v, w = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.6, 0.6, 2), 3.5
    xi = capture_point(x, v, w)
    assert xi.shape == (2,)
    # eq. (7) in NumPy; one multiply-add of the same operands
    np.testing.assert_allclose(xi, x + v / w, rtol=0, atol=1e-16)
    xs, vs = rng.uniform(-0.3, 0.3, (5, 2)), rng.uniform(-0.6, 0.6, (5, 2))
    xis = capture_point(xs, vs, w)
    assert xis.shape == (5, 2)
    np.testing.assert_allclose(xis, xs + vs / w, rtol=0, atol=1e-16)
    # a (1, 2) input stays 2-D; plain lists are accepted
    assert capture_point([[0.1, 0.2]], [[0.0, 0.0]], w).shape == (1, 2)
    np.testing.assert_allclose(capture_point([0.1, 0.2], [0.35, 0.0], w), [0.2, 0.2], atol=1e-16)


def test_com_and_cp_dynamics_along_trajectory(rng: np.random.Generator) -> None:
    """Eq. (8)/(14) and (9) vs. finite differences of eq. (7) along a solve_ivp trajectory."""
    com_dyn, cp_dyn, cp_fun = build_com_dynamics(), build_cp_dynamics(), build_capture_point()
    h = 1e-3  # [s] step of the 4th-order central difference
    worst_com, worst_cp = 0.0, 0.0
    for _ in range(4):
        x0, v0, p, w, _t = _random_case(rng)
        sol = solve_ivp(
            _lip_rhs(p, w), (0.0, 1.0), np.concatenate([x0, v0]), dense_output=True, **IVP
        )

        def com_of(s: float, sol=sol) -> np.ndarray:
            return sol.sol(s)[:2]

        def xi_of(s: float, sol=sol, w: float = w) -> np.ndarray:
            y = sol.sol(s)
            return np.asarray(cp_fun(y[:2], y[2:], w)).ravel()

        def deriv(fun, s: float) -> np.ndarray:
            return (-fun(s + 2 * h) + 8 * fun(s + h) - 8 * fun(s - h) + fun(s - 2 * h)) / (12 * h)

        for s in np.linspace(0.05, 0.95, 7):
            xi = xi_of(s)
            com_vel = np.asarray(com_dyn(com_of(s), xi, w)).ravel()
            cp_vel = np.asarray(cp_dyn(xi, p, w)).ravel()
            d_com, d_xi = deriv(com_of, s), deriv(xi_of, s)
            worst_com = max(worst_com, float(np.max(np.abs(com_vel - d_com) / (1 + np.abs(d_com)))))
            worst_cp = max(worst_cp, float(np.max(np.abs(cp_vel - d_xi) / (1 + np.abs(d_xi)))))
    # error budget of the finite difference: truncation h^4/30 |xi^(5)| <= 1e-12/30 * w^5 * 100
    # ~ 1e-8 and the dense-output interpolation error (~1e-11 relative) amplified by 1.5/h;
    # measured 5e-10 relative. A wrong eq. (8)/(9) (sign, factor omega) is off by O(1).
    assert worst_com < 1e-7
    assert worst_cp < 1e-7


def test_theta_dynamics_eq10_matches_eq8_and_eq9(rng: np.random.Generator) -> None:
    theta_dyn, com_dyn, cp_dyn = build_theta_dynamics(), build_com_dynamics(), build_cp_dynamics()
    for _ in range(20):
        x, v, p, w, _t = _random_case(rng)
        xi = x + v / w
        for axis in range(2):
            theta = np.array([x[axis], xi[axis]])
            got = np.asarray(theta_dyn(theta, p[axis], w)).ravel()
            # eq. (10) as printed in the paper
            a = np.array([[-w, w], [0.0, w]])
            b = np.array([0.0, -w])
            np.testing.assert_allclose(got, a @ theta + b * p[axis], rtol=0, atol=1e-15)
            # the rows of (10) are eq. (8) and eq. (9)
            x_dot = np.asarray(com_dyn(x, xi, w)).ravel()[axis]
            xi_dot = np.asarray(cp_dyn(xi, p, w)).ravel()[axis]
            # same products summed in another order: a few ulp of |w * 0.6| ~ 3
            np.testing.assert_allclose(got, [x_dot, xi_dot], rtol=0, atol=4e-15)
            # and eq. (8) returns the velocity that defined xi (eq. 7 solved for x_dot)
            np.testing.assert_allclose(x_dot, v[axis], rtol=0, atol=4e-15)


# --------------------------------------------------------------------------------------------
# eq. (11)/(13): CP solution
# --------------------------------------------------------------------------------------------


def test_cp_solution_vs_solve_ivp_of_cp_ode(rng: np.random.Generator) -> None:
    worst = 0.0
    for _ in range(N_CASES):
        x0, v0, p, w, t = _random_case(rng)
        xi0 = x0 + v0 / w
        sol = solve_ivp(lambda _s, y, p=p, w=w: w * (y - p), (0.0, t), xi0, **IVP)
        ref = sol.y[:, -1]
        worst = max(worst, float(np.max(np.abs(cp_solution(xi0, p, w, t) - ref))) / max(
            1.0, float(np.max(np.abs(ref)))
        ))
    # as for eq. (4): measured 4e-13 relative; 1e-9 is the integrator budget with margin
    assert worst < 1e-9


def test_cp_solution_equals_capture_point_of_lip_solution(rng: np.random.Generator) -> None:
    """Second route: eq. (7) applied to eq. (4) gives eq. (13)."""
    n = 25
    x0, v0 = rng.uniform(-0.3, 0.3, (n, 2)), rng.uniform(-0.6, 0.6, (n, 2))
    p, w = rng.uniform(-0.3, 0.3, 2), 4.2
    for t in (0.0, 0.05, 0.4, 1.0, -0.3):
        com, vel = lip_solution(x0, v0, p, w, t)
        route_a = capture_point(com, vel, w)
        route_b = cp_solution(capture_point(x0, v0, w), p, w, t)
        # cosh + sinh = exp: both are round-off of values up to e^{4.2} * 0.45 ~ 30
        np.testing.assert_allclose(route_a, route_b, rtol=1e-13, atol=1e-14)


def test_cp_moves_on_a_straight_line_eq13(rng: np.random.Generator) -> None:
    xi0, p, w = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.3, 0.3, 2), 3.5
    d0 = xi0 - p
    for t in np.linspace(0.0, 1.0, 11):
        d = cp_solution(xi0, p, w, t) - p
        # the paper: "for a constant p the CP moves on a straight line" (away from p)
        assert abs(d[0] * d0[1] - d[1] * d0[0]) <= 1e-14 * max(1.0, float(np.hypot(*d)))
        assert float(np.dot(d, d0)) >= 0.0
    np.testing.assert_array_equal(cp_solution(xi0, p, w, 0.0), xi0)


# --------------------------------------------------------------------------------------------
# Jacobians vs finite differences; names
# --------------------------------------------------------------------------------------------

LIP_BUILDERS = {
    "lip_dynamics": build_lip_dynamics,
    "lip_solution": build_lip_solution,
    "capture_point": build_capture_point,
    "com_dynamics": build_com_dynamics,
    "cp_dynamics": build_cp_dynamics,
    "theta_dynamics": build_theta_dynamics,
    "cp_solution": build_cp_solution,
}


@pytest.mark.parametrize("name", list(LIP_BUILDERS))
def test_jacobian_vs_finite_differences(name, rng, sample_inputs, jacobian_pairs) -> None:
    f = LIP_BUILDERS[name]()
    h = 1e-6  # relative FD step, near the optimum eps^(1/3) ~ 6e-6 of a central difference
    for _ in range(3):
        args = sample_inputs(f, rng)
        for out_name, in_name, j_sym, j_fd in jacobian_pairs(f, args, h):
            # central difference error: truncation h^2/6 |f'''| (<= 1e-12 * 100 here, the
            # largest third derivative being t^3 sinh(omega t) ~ 75 of eq. 4) plus round-off
            # eps |f| / h ~ 2e-16 * 30 / 1e-6 ~ 6e-9; measured <= 2e-10 over all builders
            np.testing.assert_allclose(
                j_sym, j_fd, rtol=1e-7, atol=1e-7, err_msg=f"d {out_name} / d {in_name}"
            )


EXPECTED_NAMES = [
    (build_lip_dynamics, "lip_dynamics", ["com", "com_vel", "zmp", "omega"],
     ["com_vel_dot", "com_acc"]),
    (build_lip_solution, "lip_solution", ["com0", "com_vel0", "zmp", "omega", "t"],
     ["com", "com_vel"]),
    (build_capture_point, "capture_point", ["com", "com_vel", "omega"], ["cp"]),
    (build_com_dynamics, "com_dynamics", ["com", "cp", "omega"], ["com_vel"]),
    (build_cp_dynamics, "cp_dynamics", ["cp", "zmp", "omega"], ["cp_vel"]),
    (build_theta_dynamics, "theta_dynamics", ["theta", "zmp", "omega"], ["theta_dot"]),
    (build_cp_solution, "cp_solution", ["cp0", "zmp", "omega", "t"], ["cp"]),
]


@pytest.mark.parametrize(
    ("builder", "name", "inputs", "outputs"), EXPECTED_NAMES, ids=[e[1] for e in EXPECTED_NAMES]
)
def test_function_names_and_keyword_call(builder, name, inputs, outputs, rng, sample_inputs):
    f = builder()
    assert f.name() == name
    assert f.name_in() == inputs
    assert f.name_out() == outputs
    assert builder() is f  # cached builder: one Function object per process
    args = sample_inputs(f, rng)
    positional = f.call(args)
    by_keyword = f(**dict(zip(inputs, args, strict=True)))
    assert set(by_keyword) == set(outputs)
    for out_name, value in zip(outputs, positional, strict=True):
        # the same evaluation, only the argument passing differs
        np.testing.assert_array_equal(np.asarray(by_keyword[out_name]), np.asarray(value))


def test_theta_dynamics_is_1d_and_others_2d() -> None:
    assert build_theta_dynamics().size_in(1) == (1, 1)  # one axis: zmp is a scalar
    for builder in (build_lip_dynamics, build_capture_point, build_cp_solution):
        f = builder()
        assert all(f.size_in(i) in ((2, 1), (1, 1)) for i in range(f.n_in()))
        assert all(f.size_out(i) == (2, 1) for i in range(f.n_out()))
        assert isinstance(f, ca.Function)


# --------------------------------------------------------------------------------------------
# Bad input tables of the numeric wrappers; no NaN leaks
# --------------------------------------------------------------------------------------------

_GOOD = {
    "com": [0.1, 0.0],
    "com_vel": [0.2, 0.1],
    "com0": [0.1, 0.0],
    "com_vel0": [0.2, 0.1],
    "cp0": [0.1, 0.0],
    "zmp": [0.0, 0.05],
    "omega": 3.5,
    "t": 0.3,
}

_POINT_BAD = [
    pytest.param([0.1, 0.2, 0.3], id="shape(3,)"),
    pytest.param(np.zeros((2, 3)), id="shape(2,3)"),
    pytest.param(np.zeros((0, 2)), id="shape(0,2)"),
    pytest.param(0.1, id="scalar"),
    pytest.param([[0.0, 1.0], [2.0]], id="ragged"),
    pytest.param("ab", id="string"),
    pytest.param([float("nan"), 0.0], id="nan"),
    pytest.param([0.0, float("inf")], id="inf"),
    pytest.param(None, id="None"),
]

_OMEGA_BAD = [
    pytest.param(0.0, id="zero"),
    pytest.param(-3.5, id="negative"),
    pytest.param(float("nan"), id="nan"),
    pytest.param(float("inf"), id="inf"),
    pytest.param("abc", id="string"),
    pytest.param(True, id="bool"),
    pytest.param(np.array([3.5, 3.5]), id="array"),
]

_T_BAD = [
    pytest.param(float("nan"), id="nan"),
    pytest.param(float("inf"), id="inf"),
    pytest.param("abc", id="string"),
    pytest.param(None, id="None"),
]

_WRAPPERS = {
    "capture_point": (capture_point, ["com", "com_vel", "omega"]),
    "cp_solution": (cp_solution, ["cp0", "zmp", "omega", "t"]),
    "lip_solution": (lip_solution, ["com0", "com_vel0", "zmp", "omega", "t"]),
}


def _bad_cases() -> list:
    cases = []
    for fname, (_f, args) in _WRAPPERS.items():
        for arg in args:
            table = {"omega": _OMEGA_BAD, "t": _T_BAD}.get(arg, _POINT_BAD)
            for p in table:
                cases.append(pytest.param(fname, arg, p.values[0], id=f"{fname}-{arg}-{p.id}"))
    return cases


@pytest.mark.parametrize(("fname", "argument", "value"), _bad_cases())
def test_wrapper_bad_input(fname: str, argument: str, value: object) -> None:
    f, names = _WRAPPERS[fname]
    kwargs = {n: _GOOD[n] for n in names}
    kwargs[argument] = value
    with pytest.raises(InvalidParameterError, match=f"^`{argument}` must be "):
        f(**kwargs)


_MISMATCH = [
    pytest.param("capture_point", {"com": np.zeros((4, 2)), "com_vel": np.zeros((3, 2))},
                 "com_vel", id="capture_point-4vs3"),
    pytest.param("capture_point", {"com": np.zeros(2), "com_vel": np.zeros((3, 2))},
                 "com_vel", id="capture_point-1vs3"),
    pytest.param("cp_solution", {"cp0": np.zeros((4, 2)), "zmp": np.zeros((3, 2))},
                 "zmp", id="cp_solution-4vs3"),
    pytest.param("cp_solution", {"cp0": np.zeros(2), "zmp": np.zeros((3, 2))},
                 "zmp", id="cp_solution-1vs3"),
    pytest.param("lip_solution", {"com0": np.zeros((4, 2)), "com_vel0": np.zeros((3, 2))},
                 "com_vel0", id="lip_solution-vel-4vs3"),
    pytest.param("lip_solution", {"com0": np.zeros(2), "com_vel0": np.zeros((3, 2))},
                 "com_vel0", id="lip_solution-vel-1vs3"),
    pytest.param("lip_solution", {"com0": np.zeros((4, 2)), "zmp": np.zeros((3, 2))},
                 "zmp", id="lip_solution-zmp-4vs3"),
]


@pytest.mark.parametrize(("fname", "override", "argument"), _MISMATCH)
def test_wrapper_mismatched_shapes(fname: str, override: dict, argument: str) -> None:
    f, names = _WRAPPERS[fname]
    kwargs = {n: _GOOD[n] for n in names} | override
    with pytest.raises(InvalidParameterError, match=f"^`{argument}` must be "):
        f(**kwargs)


_LARGE_W_T = pytest.mark.parametrize(
    "w_t", [50.0, 700.0, 800.0, 5000.0], ids=lambda v: f"omega*t={v:g}"
)


@_LARGE_W_T
def test_no_nan_from_cp_solution_at_large_omega_t(w_t: float) -> None:
    """Either a finite result or a clear error for ``t`` -- never NaN.

    With the CP on the ZMP the exact answer stays at the ZMP for any t; exp(omega t) overflows
    to inf for omega t > 709.78 and inf * 0 = NaN.
    """
    w = 4.0
    p = np.array([0.05, -0.02])
    try:
        xi = cp_solution(p, p, w, w_t / w)
    except InvalidParameterError as exc:
        assert exc.name == "t"
    else:
        assert not np.any(np.isnan(xi)), f"cp_solution returned {xi}"
        np.testing.assert_array_equal(xi, p)  # (exp(w t) * 0 = 0 exactly while finite)


@_LARGE_W_T
def test_lip_solution_equilibrium_no_nan_at_large_omega_t(w_t: float) -> None:
    """As above for eq. (4): COM at rest over the ZMP stays there for any t.

    Written as ``cosh * com0 + (1 - cosh) * zmp`` eq. (4) cancels catastrophically for large
    omega t (``1 - cosh`` rounds to ``-cosh``) and overflows to inf - inf = NaN beyond 709.78.
    """
    w = 4.0
    p = np.array([0.05, -0.02])
    try:
        com, vel = lip_solution(p, [0.0, 0.0], p, w, w_t / w)
    except InvalidParameterError as exc:
        assert exc.name == "t"
    else:
        assert not np.any(np.isnan(com)) and not np.any(np.isnan(vel)), f"got {com}, {vel}"
        # the exact answer; the well-conditioned form zmp + cosh (com0 - zmp) gives it exactly
        np.testing.assert_allclose(com, p, rtol=0, atol=1e-15)
        np.testing.assert_allclose(vel, 0.0, rtol=0, atol=1e-15)


# --------------------------------------------------------------------------------------------
# _validation helpers (shared by every public entry point)
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "expected"),
    [(1, 1.0), (-2.5, -2.5), (0.0, 0.0), (np.float32(0.5), 0.5), (np.int64(3), 3.0),
     (np.array(2.0), 2.0)],
    ids=["int", "negative-float", "zero", "float32", "int64", "0-d-array"],
)
def test_check_finite_good(value: object, expected: float) -> None:
    got = check_finite(value, "x")
    assert type(got) is float
    assert got == expected


@pytest.mark.parametrize(
    "value",
    [float("nan"), float("inf"), -float("inf"), "abc", None, True, False, [1.0], 1j,
     np.array([1.0, 2.0])],
    ids=["nan", "inf", "-inf", "string", "None", "True", "False", "list", "complex", "array"],
)
def test_check_finite_bad(value: object) -> None:
    with pytest.raises(InvalidParameterError, match=r"^`x` must be a finite real number, got "):
        check_finite(value, "x")


@pytest.mark.parametrize(
    ("check", "value", "ok"),
    [
        (check_positive, 1e-300, True),
        (check_positive, 0.0, False),
        (check_positive, -0.0, False),
        (check_positive, -1e-300, False),
        (check_nonnegative, 0.0, True),
        (check_nonnegative, -0.0, True),
        (check_nonnegative, 2.0, True),
        (check_nonnegative, -1e-300, False),
    ],
    ids=["pos-tiny", "pos-zero", "pos-negzero", "pos-negtiny",
         "nonneg-zero", "nonneg-negzero", "nonneg-two", "nonneg-negtiny"],
)
def test_check_positive_and_nonnegative(check, value: float, ok: bool) -> None:
    if ok:
        assert check(value, "zmp_lag", "s") == value
    else:
        allowed = "> 0 s" if check is check_positive else ">= 0 s"
        with pytest.raises(InvalidParameterError, match=f"^`zmp_lag` must be {allowed}, got "):
            check(value, "zmp_lag", "s")


def test_check_positive_without_unit_and_nonfinite() -> None:
    with pytest.raises(InvalidParameterError, match=r"^`k` must be > 0, got -1$"):
        check_positive(-1, "k")
    with pytest.raises(InvalidParameterError, match="finite real number"):
        check_nonnegative(float("nan"), "zmp_lag", "s")


@pytest.mark.parametrize(
    ("value", "low_inclusive", "high_inclusive", "ok"),
    [
        (0.0, True, True, True),
        (1.0, True, True, True),
        (0.5, False, False, True),
        (0.0, False, True, False),
        (1.0, True, False, False),
        (-0.1, True, True, False),
        (1.1, True, True, False),
    ],
    ids=["low-closed", "high-closed", "inside-open", "low-open", "high-open", "below", "above"],
)
def test_check_in_range(value: float, low_inclusive: bool, high_inclusive: bool, ok: bool) -> None:
    kwargs = {"low_inclusive": low_inclusive, "high_inclusive": high_inclusive}
    if ok:
        assert check_in_range(value, "alpha", 0.0, 1.0, **kwargs) == value
    else:
        interval = ("[" if low_inclusive else "(") + "0, 1" + ("]" if high_inclusive else ")")
        with pytest.raises(
            InvalidParameterError, match=f"^`alpha` must be in {re.escape(interval)} m, got "
        ):
            check_in_range(value, "alpha", 0.0, 1.0, "m", **kwargs)


@pytest.mark.parametrize(
    ("value", "allow_zero", "expected"),
    [(5, False, 5), (np.int32(2), False, 2), (0, True, 0)],
    ids=["int", "numpy-int", "zero-allowed"],
)
def test_check_positive_int_good(value: object, allow_zero: bool, expected: int) -> None:
    got = check_positive_int(value, "n_steps", allow_zero=allow_zero)
    assert type(got) is int
    assert got == expected


@pytest.mark.parametrize(
    ("value", "allow_zero", "allowed"),
    [(0, False, ">= 1"), (-1, True, ">= 0"), (2.0, False, "an integer"),
     (True, False, "an integer"), ("3", False, "an integer"), (None, False, "an integer")],
    ids=["zero", "negative", "float", "bool", "string", "None"],
)
def test_check_positive_int_bad(value: object, allow_zero: bool, allowed: str) -> None:
    with pytest.raises(InvalidParameterError, match=f"^`n_steps` must be {allowed}, got "):
        check_positive_int(value, "n_steps", allow_zero=allow_zero)


def test_check_points_good() -> None:
    arr, single = check_points([1, 2], "p")
    assert single and arr.shape == (1, 2) and arr.dtype == np.float64
    src = np.ones((4, 2))
    arr, single = check_points(src, "p")
    assert not single and arr.shape == (4, 2)
    arr[0, 0] = 5.0
    assert src[0, 0] == 1.0  # a copy, the caller's array is untouched
    arr, single = check_points(np.zeros((3, 3)), "p3", dim=3)
    assert not single and arr.shape == (3, 3)


@pytest.mark.parametrize("value", [p.values[0] for p in _POINT_BAD], ids=[p.id for p in _POINT_BAD])
def test_check_points_bad(value: object) -> None:
    with pytest.raises(InvalidParameterError, match=r"^`p` must be "):
        check_points(value, "p")


def test_error_carries_value_and_truncates_message() -> None:
    big = list(range(100))
    with pytest.raises(InvalidParameterError) as exc:
        check_finite(big, "big")
    assert exc.value.value is big
    assert exc.value.allowed == "a finite real number"
    assert str(exc.value).endswith("...")
    assert len(str(exc.value)) < 160
