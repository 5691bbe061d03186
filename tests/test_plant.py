r"""Tests of :mod:`cpmodel.plant`: the exact ZOH discretisation of the LIP with ZMP lag and push.

Second computations:

* ``zmp_lag = 0``: one step of ``(Ad, Bd)`` equals eq. (4) (:func:`cpmodel.lip.lip_solution`)
  plus the closed-form response to a constant force,
  :math:`\Delta x = F (\cosh\omega T_s - 1)/(m\omega^2)`,
  :math:`\Delta v = F \sinh(\omega T_s)/(m\omega)`;
* ``zmp_lag > 0``: ``solve_ivp`` of the 3-state system
  :math:`\dot x = v,\ \dot v = \omega^2(x - p) + F/m,\ \dot p = (p_c - p)/T` (2, 24) restarted
  at every sample over random zero-order-hold input sequences, and the closed form of the
  decoupled lag :math:`p_{k+1} = p_c + e^{-T_s/T}(p_k - p_c)`;
* the symbolic ``lip_plant_step`` / ``lip_plant_output`` against the numeric
  :class:`~cpmodel.plant.LipPlant`.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from cpmodel.errors import InvalidParameterError, SimulationError
from cpmodel.lip import lip_solution
from cpmodel.plant import (
    LipPlant,
    LipPlantParameters,
    build_lip_discretization,
    build_lip_plant_dynamics,
    build_lip_plant_output,
    build_lip_plant_step,
    build_zmp_lag_dynamics,
    lip_discretization,
    zmp_lag_response,
)

IVP = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14}


def _random_state(rng: np.random.Generator) -> np.ndarray:
    """(3, 2) state: COM [m], velocity [m/s], real ZMP [m]; columns x, y."""
    return np.vstack(
        [rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.6, 0.6, 2), rng.uniform(-0.3, 0.3, 2)]
    )


def test_discretization_without_lag_is_eq4_plus_push(rng: np.random.Generator) -> None:
    for _ in range(50):
        w = float(rng.uniform(2.5, 5.0))
        h = float(rng.uniform(1e-4, 0.05))
        m = float(rng.uniform(20.0, 100.0))
        ad, bd = lip_discretization(w, 0.0, h, m)
        assert ad.shape == (3, 3) and bd.shape == (3, 2)
        for axis in range(2):
            x, v, p = _random_state(rng)[:, axis]
            pc, f = float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-200.0, 200.0))
            nxt = ad @ [x, v, p] + bd @ [pc, f]
            com, vel = lip_solution([x, 0.0], [v, 0.0], [pc, 0.0], w, h)
            dx = f * (math.cosh(w * h) - 1.0) / (m * w * w)
            dv = f * math.sinh(w * h) / (m * w)
            # expm (Pade, scaling and squaring) vs. cosh/sinh: relative ~1e-15 of <= 1 m
            np.testing.assert_allclose(nxt[:2], [com[0] + dx, vel[0] + dv], rtol=0, atol=1e-13)
            # the ZMP state holds the command just applied; the old ZMP has no influence
            assert nxt[2] == pc
        np.testing.assert_array_equal(ad[2], 0.0)
        np.testing.assert_array_equal(ad[:, 2], 0.0)
        np.testing.assert_array_equal(bd[2], [1.0, 0.0])


def _integrate_lagged(
    state: np.ndarray, u: np.ndarray, w: float, lag: float, m: float, h: float
) -> np.ndarray:
    """solve_ivp of the 3-state axis model over one sample with the inputs held (ZOH)."""
    pc, f = u

    def rhs(_t: float, s: np.ndarray) -> np.ndarray:
        return np.array([s[1], w * w * (s[0] - s[2]) + f / m, (pc - s[2]) / lag])

    sol = solve_ivp(rhs, (0.0, h), state, **IVP)
    assert sol.success
    return sol.y[:, -1]


@pytest.mark.parametrize("lag", [0.005, 0.05, 0.3])
def test_discretization_with_lag_vs_solve_ivp(lag: float, rng: np.random.Generator) -> None:
    w, m, h, n = math.sqrt(9.81 / 0.8), 50.0, 0.01, 40
    ad, bd = lip_discretization(w, lag, h, m)
    for _ in range(2):
        s_disc = _random_state(rng)[:, 0]
        s_ivp = s_disc.copy()
        u = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-100.0, 100.0, n)])
        for k in range(n):
            s_disc = ad @ s_disc + bd @ u[k]
            s_ivp = _integrate_lagged(s_ivp, u[k], w, lag, m, h)
        # rtol 1e-12 per sample over 40 samples, growth e^{omega 0.4} ~ 4: |error| ~ 1e-11 on
        # states of ~1 (m, m/s); 1e-9 leaves room for the stiff lag (h/T = 2 at T = 5 ms)
        np.testing.assert_allclose(s_disc, s_ivp, rtol=0, atol=1e-9)


@pytest.mark.parametrize("lag", [0.005, 0.05, 0.3])
def test_lag_state_is_first_order_closed_form(lag: float, rng: np.random.Generator) -> None:
    w, m, h = 3.5, 50.0, 0.001
    ad, bd = lip_discretization(w, lag, h, m)
    for _ in range(20):
        s = _random_state(rng)[:, 0]
        pc, f = float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-100.0, 100.0))
        nxt = ad @ s + bd @ [pc, f]
        # p is independent of x, v and F (24): p+ = pc + e^{-h/T}(p - pc)
        assert nxt[2] == pytest.approx(pc + math.exp(-h / lag) * (s[2] - pc), abs=1e-15)


def test_small_lag_approaches_the_ideal_plant(rng: np.random.Generator) -> None:
    """T -> 0+: the lagged model converges to the T = 0 model (ZMP follows within ~T).

    Over a sample the COM sees the old ZMP p for about T instead of the command pc: the
    velocity differs by ~omega^2 T |p - pc| and the position by ~omega^2 T h |p - pc|
    (first order in T; checked with 2 % slack at T = 1e-7 s, h = 1 ms).
    """
    w, m, h, lag = 3.5, 50.0, 0.001, 1e-7
    ad0, bd0 = lip_discretization(w, 0.0, h, m)
    ad1, bd1 = lip_discretization(w, lag, h, m)
    for _ in range(20):
        s = _random_state(rng)[:, 0]
        u = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-100.0, 100.0)])
        diff = np.abs((ad1 @ s + bd1 @ u) - (ad0 @ s + bd0 @ u))
        gap = abs(s[2] - u[0])
        assert diff[0] <= 1.02 * w * w * lag * h * gap + 1e-15
        assert diff[1] <= 1.02 * w * w * lag * gap + 1e-15
        assert diff[2] <= 1e-15  # e^{-h/T} = e^{-10000}: the ZMP has reached the command


@pytest.mark.parametrize("lag", [0.0, 0.05])
def test_lip_plant_step_matches_solve_ivp_2d(lag: float, rng: np.random.Generator) -> None:
    params = LipPlantParameters(zmp_lag=lag, Ts=0.005, mass=60.0)
    w, h, m = params.omega, params.Ts, params.mass
    com0, vel0 = np.array([0.02, -0.01]), np.array([0.1, 0.05])
    plant = LipPlant(params, com0, vel0)
    s_ref = np.vstack([com0, vel0, com0])  # (3, 2), rows x, v, p
    for _ in range(30):
        pc, f = rng.uniform(-0.2, 0.2, 2), rng.uniform(-80.0, 80.0, 2)
        plant.step(pc, f)
        for axis in range(2):
            if lag > 0:
                s_ref[:, axis] = _integrate_lagged(s_ref[:, axis], (pc[axis], f[axis]), w,
                                                   lag, m, h)  # fmt: skip
            else:
                # ideal ZMP: eq. (4) with the push as a ZMP shift -F/(m omega^2)
                c, v = lip_solution(
                    [s_ref[0, axis], 0.0], [s_ref[1, axis], 0.0],
                    [pc[axis] - f[axis] / (m * w * w), 0.0], w, h,
                )  # fmt: skip
                s_ref[:, axis] = [c[0], v[0], pc[axis]]
        # 30 samples, rtol 1e-12 per sample: ~1e-12 accumulated; 1e-10 as bound
        np.testing.assert_allclose(plant.state, s_ref, rtol=0, atol=1e-10)
    assert plant.time == pytest.approx(30 * h, abs=1e-15)


def test_lip_plant_outputs_and_zmp_semantics() -> None:
    params = LipPlantParameters(com_bias=(0.01, -0.02))
    w = params.omega
    com0, vel0 = np.array([0.05, 0.01]), np.array([0.2, -0.1])
    plant = LipPlant(params, com0, vel0)
    out = plant.outputs()
    np.testing.assert_array_equal(out["com"], com0 + np.array([0.01, -0.02]))  # eq. (16) bias
    np.testing.assert_array_equal(out["com_vel"], vel0)  # eq. (17): velocity unbiased
    np.testing.assert_array_equal(out["zmp"], com0)  # zmp0 defaults to the true COM
    np.testing.assert_allclose(out["cp"], out["com"] + vel0 / w, rtol=0, atol=1e-16)
    # T = 0: after a step the ZMP output is exactly the command applied over that step
    for cmd in ([0.1, 0.0], [-0.05, 0.07]):
        plant.step(np.array(cmd))
        np.testing.assert_array_equal(plant.outputs()["zmp"], cmd)
    # the outputs are copies: mutating them does not touch the state
    out = plant.outputs()
    out["com"][:] = 99.0
    out["zmp"][:] = 99.0
    assert np.all(plant.state < 10.0)
    # zmp0 given explicitly
    p2 = LipPlant(params, com0, vel0, zmp0=(0.3, 0.3))
    np.testing.assert_array_equal(p2.outputs()["zmp"], [0.3, 0.3])


def test_rest_is_an_equilibrium() -> None:
    """COM at rest over the commanded ZMP, no push: the state does not move."""
    plant = LipPlant(LipPlantParameters(zmp_lag=0.02), (0.1, -0.05), (0.0, 0.0))
    for _ in range(100):
        plant.step(np.array([0.1, -0.05]))
    np.testing.assert_allclose(plant.state, [[0.1, -0.05], [0, 0], [0.1, -0.05]], atol=1e-15)


@pytest.mark.parametrize("lag", [0.0, 0.05])
def test_plant_step_and_outputs_equal_matrix_arithmetic(
    lag: float, rng: np.random.Generator
) -> None:
    """LipPlant (the Functions through buffers) against NumPy: ``Ad s + Bd u`` and eqs.
    (16)-(18), (7) typed here; and the symbolic Functions called directly."""
    params = LipPlantParameters(zmp_lag=lag, com_bias=(0.02, 0.01))
    plant = LipPlant(params, rng.uniform(-0.1, 0.1, 2), rng.uniform(-0.3, 0.3, 2))
    step, output = build_lip_plant_step(), build_lip_plant_output()
    assert step.name() == "lip_plant_step" and output.name() == "lip_plant_output"
    assert step.name_in() == ["state", "zmp_cmd", "push_force", "Ad", "Bd"]
    assert output.name_out() == ["com", "com_vel", "zmp", "cp"]
    bias, w = np.array([0.02, 0.01]), params.omega
    for _ in range(20):
        pc, f = rng.uniform(-0.2, 0.2, 2), rng.uniform(-50.0, 50.0, 2)
        before = plant.state.copy()
        ref = plant.Ad @ before + plant.Bd @ np.vstack([pc, f])
        sym = np.asarray(
            step(state=before, zmp_cmd=pc, push_force=f, Ad=plant.Ad, Bd=plant.Bd)["state_next"]
        )
        plant.step(pc, f)
        # same products in another summation order: round-off of values <= 1
        np.testing.assert_allclose(plant.state, ref, rtol=0, atol=1e-15)
        np.testing.assert_allclose(sym, plant.state, rtol=0, atol=1e-15)
        out = plant.outputs()
        com = plant.state[0] + bias
        expected = {"com": com, "com_vel": plant.state[1], "zmp": plant.state[2],
                    "cp": com + plant.state[1] / w}  # fmt: skip
        res = output(state=plant.state, com_bias=plant.bias, omega=plant.omega)
        for key, value in expected.items():
            np.testing.assert_allclose(out[key], value, rtol=0, atol=1e-16)
            np.testing.assert_allclose(np.asarray(res[key]).ravel(), value, rtol=0, atol=1e-16)


def test_zmp_lag_and_continuous_plant_functions(rng: np.random.Generator) -> None:
    """Eq. (24) and the continuous plant (2) + push + (24) against values typed here."""
    lag_f, plant_f = build_zmp_lag_dynamics(), build_lip_plant_dynamics()
    assert lag_f.name_in() == ["zmp", "zmp_cmd", "zmp_lag"]
    assert plant_f.name_in() == ["state", "input", "omega", "zmp_lag", "mass"]
    for _ in range(20):
        p, pc = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.3, 0.3, 2)
        T, w, m = rng.uniform(0.01, 0.5), rng.uniform(2.5, 5.0), rng.uniform(20.0, 100.0)
        got = np.asarray(lag_f(p, pc, T)).ravel()
        np.testing.assert_allclose(got, (pc - p) / T, rtol=1e-15, atol=0)
        s, u = _random_state(rng)[:, 0], np.array([pc[0], rng.uniform(-100.0, 100.0)])
        rhs = np.asarray(plant_f(s, u, w, T, m)).ravel()
        want = [s[1], w * w * (s[0] - s[2]) + u[1] / m, (u[0] - s[2]) / T]
        np.testing.assert_allclose(rhs, want, rtol=1e-14, atol=1e-14)


def test_state_setter_checks_the_shape() -> None:
    plant = LipPlant()
    plant.state = np.arange(6.0).reshape(3, 2)
    np.testing.assert_array_equal(plant.state, np.arange(6.0).reshape(3, 2))
    np.testing.assert_array_equal(plant.outputs()["com_vel"], [2.0, 3.0])
    with pytest.raises(InvalidParameterError, match="`state`"):
        plant.state = np.zeros(6)


# ---------------------------------------------------------------------------------- discretisation
#: (omega, T, h) where expm is accurate (h/T <= 10; stiffer lags: see the next test)
_GRID = [(w, T, h) for w in (2.5, 3.5, 5.0) for T in (0.0, 0.001, 0.01, 0.05, 0.3, 1.0)
         for h in (1e-4, 1e-3, 1e-2, 0.1) if T == 0.0 or h <= 10 * T]  # fmt: skip


def _expm_discretization(w: float, T: float, h: float, m: float) -> tuple[np.ndarray, ...]:
    """Independent ZOH discretisation: top rows of ``expm([[A, B], [0, 0]] h)``.

    ``A``, ``B`` are typed from eqs. (2) + push and (24) (and checked against the Jacobians
    of :func:`build_lip_plant_dynamics`); ``T = 0``: the 2-state pendulum, ``p+ = p_cmd``.
    """
    if T > 0.0:
        a = np.array([[0.0, 1.0, 0.0], [w * w, 0.0, -w * w], [0.0, 0.0, -1.0 / T]])
        b = np.array([[0.0, 0.0], [0.0, 1.0 / m], [1.0 / T, 0.0]])
        f = build_lip_plant_dynamics()
        s, u = ca.SX.sym("s", 3), ca.SX.sym("u", 2)
        rhs = f(s, u, w, T, m)
        ja = np.array(ca.evalf(ca.jacobian(rhs, s)))
        jb = np.array(ca.evalf(ca.jacobian(rhs, u)))
        np.testing.assert_allclose(ja, a, rtol=1e-15, atol=0)
        np.testing.assert_allclose(jb, b, rtol=1e-15, atol=0)
        big = np.zeros((5, 5))
        big[:3, :3], big[:3, 3:] = a * h, b * h
        e = expm(big)
        return e[:3, :3], e[:3, 3:]
    a = np.array([[0.0, 1.0], [w * w, 0.0]])
    b = np.array([[0.0, 0.0], [-w * w, 1.0 / m]])
    big = np.zeros((4, 4))
    big[:2, :2], big[:2, 2:] = a * h, b * h
    e = expm(big)
    ad, bd = np.zeros((3, 3)), np.zeros((3, 2))
    ad[:2, :2], bd[:2, :] = e[:2, :2], e[:2, 2:]
    bd[2, 0] = 1.0
    return ad, bd


def test_discretization_matches_expm() -> None:
    for w, T, h in _GRID:
        Ad, Bd = _expm_discretization(w, T, h, 50.0)
        ad, bd = lip_discretization(w, T, h, 50.0)
        # expm (Pade, scaling and squaring) and the closed form agree to a few ulps of the
        # matrix norm (<= ~e^{omega h}); measured: max |diff| 8.9e-16, max |diff|/e^{omega h}
        # 5.4e-16 over the grid (4.9e-17 at the benchmark's omega, T = 0.05 s, h = 1 ms)
        tol = 1e-15 * np.exp(w * h)
        np.testing.assert_allclose(ad, Ad, rtol=0, atol=tol, err_msg=str((w, T, h)))
        np.testing.assert_allclose(bd, Bd, rtol=0, atol=tol, err_msg=str((w, T, h)))


def test_discretization_semigroup_resonance_and_stiff_limit() -> None:
    f = build_lip_discretization()

    def mats(w: float, T: float, h: float) -> tuple[np.ndarray, np.ndarray]:
        a, b = f(w, T, h, 50.0)
        return np.array(a), np.array(b)

    for w, T, h in [(3.5, 0.05, 0.001), (3.5, 1 / 3.5, 0.01), (2.0, 1e-7, 0.01)]:
        a1, b1 = mats(w, T, h)
        a2, b2 = mats(w, T, 2 * h)
        # two steps of h = one step of 2h (exact ZOH with a held input)
        np.testing.assert_allclose(a1 @ a1, a2, rtol=0, atol=1e-15)
        np.testing.assert_allclose(a1 @ b1 + b1, b2, rtol=0, atol=1e-15)
    # the resonance T = 1/omega and the switch to the series of (e^{ch} - 1)/c at |c h| = 1e-8
    # (here at eps = 1e-8/(omega h) = 2.9e-7): smooth, second differences at round-off
    # (the function's own are ~1e-17 on this scale), no jump between the branches
    w = 3.5
    for centre in (0.0, 2.9e-7, -2.9e-7):
        eps = centre + 1e-7 * np.arange(-2, 3)
        vals = [np.concatenate([m.ravel() for m in mats(w, (1 + e) / w, 0.01)]) for e in eps]
        second = np.diff(np.array(vals), n=2, axis=0)
        assert np.max(np.abs(second)) < 1e-14, (centre, second)
    a0, b0 = mats(w, 0.0, 0.01)
    ae, be = mats(w, 1e-14, 0.01)  # T -> 0 is the pendulum alone (the lag enters as ~omega^2 T)
    np.testing.assert_allclose(ae[:2], a0[:2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(be, b0, rtol=0, atol=1e-12)
    for T in (1e-14, 1e-6, 0.001, 0.05):  # stiff or not: the pendulum block is cosh/sinh
        a, _ = mats(w, T, 0.1)
        np.testing.assert_allclose(a[:2, :2], [[np.cosh(0.35), np.sinh(0.35) / w],
                                               [w * np.sinh(0.35), np.cosh(0.35)]],
                                   rtol=4e-16, atol=0)  # fmt: skip



# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "value"),
    [
        pytest.param("zmp_lag", -0.01, id="lag-negative"),
        pytest.param("zmp_lag", 1.5, id="lag-above-1"),
        pytest.param("zmp_lag", float("nan"), id="lag-nan"),
        pytest.param("com_bias", (0.6, 0.0), id="bias-x-large"),
        pytest.param("com_bias", (0.0, -0.51), id="bias-y-large"),
        pytest.param("com_bias", (0.1,), id="bias-short"),
        pytest.param("com_bias", (0.1, 0.2, 0.3), id="bias-long"),
        pytest.param("com_bias", (float("nan"), 0.0), id="bias-nan"),
        pytest.param("mass", 0.0, id="mass-zero"),
        pytest.param("mass", -50.0, id="mass-negative"),
        pytest.param("Ts", 0.0, id="Ts-zero"),
        pytest.param("Ts", -0.001, id="Ts-negative"),
        pytest.param("Ts", float("inf"), id="Ts-inf"),
        pytest.param("com_height", 0.0, id="height-zero"),
        pytest.param("com_height", float("nan"), id="height-nan"),
        pytest.param("gravity", -9.81, id="gravity-negative"),
    ],
)
def test_plant_parameters_bad_input(name: str, value: object) -> None:
    with pytest.raises(InvalidParameterError, match=f"`{name}`") as info:
        LipPlantParameters(**{name: value})
    assert isinstance(info.value, ValueError)
    assert info.value.name == name


def test_plant_parameters_accept_the_limits() -> None:
    p = LipPlantParameters(zmp_lag=1.0, com_bias=(0.5, -0.5))
    assert p.zmp_lag == 1.0 and p.com_bias == (0.5, -0.5)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        pytest.param({"omega": 0.0}, "omega", id="omega"),
        pytest.param({"zmp_lag": -1.0}, "zmp_lag", id="lag"),
        pytest.param({"Ts": 0.0}, "Ts", id="Ts"),
        pytest.param({"mass": float("nan")}, "mass", id="mass"),
    ],
)
def test_lip_discretization_bad_input(kwargs: dict, name: str) -> None:
    args = {"omega": 3.5, "zmp_lag": 0.0, "Ts": 0.001, "mass": 50.0} | kwargs
    with pytest.raises(InvalidParameterError, match=f"`{name}`"):
        lip_discretization(**args)


@pytest.mark.parametrize(
    ("zmp_cmd", "push"),
    [
        pytest.param([float("nan"), 0.0], None, id="zmp-nan"),
        pytest.param([0.0, float("inf")], None, id="zmp-inf"),
        pytest.param([0.0, 0.0], [float("nan"), 0.0], id="push-nan"),
    ],
)
def test_plant_step_non_finite_input(zmp_cmd: list, push: list | None) -> None:
    plant = LipPlant()
    before = plant.state.copy()
    with pytest.raises(SimulationError, match="non-finite"):
        plant.step(np.array(zmp_cmd), None if push is None else np.array(push))
    np.testing.assert_array_equal(plant.state, before)  # the state is left untouched
    assert plant.time == 0.0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        pytest.param({"com0": (0.0, 0.0, 0.0)}, "com0", id="com0-shape"),
        pytest.param({"com_vel0": (float("nan"), 0.0)}, "com_vel0", id="vel-nan"),
        pytest.param({"zmp0": (0.0,)}, "zmp0", id="zmp0-shape"),
    ],
)
def test_plant_bad_initial_state(kwargs: dict, name: str) -> None:
    with pytest.raises(InvalidParameterError, match=f"`{name}`"):
        LipPlant(LipPlantParameters(), **kwargs)


def test_scalar_com_bias_names_the_field() -> None:
    with pytest.raises(InvalidParameterError, match="`com_bias`"):
        LipPlantParameters(com_bias=0.1)  # type: ignore[arg-type]


@pytest.mark.parametrize("lag", [0.0, 0.03])
def test_zmp_lag_response_is_the_zoh_recurrence(lag: float, rng: np.random.Generator) -> None:
    """zmp_lag_response (build_zmp_lag_step accumulated) against the recurrence typed here,
    and the ZMP row of the plant's discretisation."""
    h, p0 = 0.001, 0.02
    cmd = rng.uniform(-0.1, 0.1, 500)
    a = math.exp(-h / lag) if lag > 0.0 else 0.0
    want, p = np.empty_like(cmd), p0
    for k, c in enumerate(cmd):
        want[k] = p
        p = a * p + (1.0 - a) * c
    got = zmp_lag_response(cmd, p0, lag, h)
    # a p + (1 - a) c versus c + a (p - c): round-off of values <= 0.1 (measured 5e-17)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-16)
    ad, bd = lip_discretization(3.5, lag, h, 50.0)
    s = np.array([0.0, 0.0, p0])
    for k in range(1, 20):
        s = ad @ s + bd @ [cmd[k - 1], 0.0]
        assert s[2] == pytest.approx(got[k], abs=1e-16)
    assert zmp_lag_response([], p0, lag, h).shape == (0,)
    with pytest.raises(InvalidParameterError, match="`zmp_lag`"):
        zmp_lag_response(cmd, p0, -0.01, h)


def test_lip_plant_slave_equals_lip_plant_and_keeps_the_state_on_overflow() -> None:
    """The pythonfmu slave's doStep (lip_plant_advance through two swapping buffers) against
    LipPlant; a step that overflows is refused and leaves state and outputs untouched."""
    from fmu.slaves.cpwalk_lip_plant import LipPlant as LipPlantSlave
    from fmu.slaves.cpwalk_lip_plant import value_references

    vr = value_references("LipPlant")
    s = LipPlantSlave(instance_name="t", resources=None, visible=False, logger=None)
    s.enter_initialization_mode()
    s._v[vr["zmp_lag"]], s._v[vr["com_bias_x"]] = 0.03, 0.01
    s.exit_initialization_mode()
    ref = LipPlant(LipPlantParameters(zmp_lag=0.03, com_bias=(0.01, 0.0)))
    names = ["com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y"]
    rng = np.random.default_rng(3)
    t = 0.0
    for k in range(7):  # an odd number of steps: both buffers in use
        u, f = rng.uniform(-0.05, 0.05, 2), rng.uniform(-20.0, 20.0, 2)
        s._v[vr["zmp_cmd_x"]], s._v[vr["zmp_cmd_y"]] = u
        s._v[vr["push_force_x"]], s._v[vr["push_force_y"]] = f
        assert s.do_step(t, 0.001)
        t += 0.001
        ref.step(u, f)
        y = ref.outputs()
        want = [*y["com"], *y["com_vel"], *y["zmp"], *y["cp"]]
        # the same Functions, evaluated by the same CasADi VM: equal
        assert [s._v[vr[n]] for n in names] == want, k
    before = [s._v[vr[n]] for n in names]
    state = s._save_model()["state"]
    assert not s.do_step(t, 300.0)  # e^{omega h} overflows: a non-finite next state
    assert [s._v[vr[n]] for n in names] == before
    assert s._save_model()["state"] == state
    assert s.do_step(t, 0.001)  # the plant goes on from the kept state
    ref.step(u, f)
    y = ref.outputs()
    assert [s._v[vr[n]] for n in names] == [*y["com"], *y["com_vel"], *y["zmp"], *y["cp"]]


def test_old_home_of_the_discretisation_warns() -> None:
    import fmu.native_build as native_build

    with pytest.warns(DeprecationWarning, match="moved to cpmodel.plant"):
        old = native_build.build_lip_discretization
    assert old is build_lip_discretization
    assert native_build.model_functions("LipPlant")[0] is build_lip_discretization()
