r"""The LIP plant with first-order ZMP lag, COM measurement bias and push force (2-D).

Per horizontal axis, with the COM position :math:`x`, velocity :math:`v`, the real ZMP
:math:`p`, the commanded ZMP :math:`p_c` and an external force :math:`F` on the COM:

.. math::

    \dot x = v, \qquad
    \dot v = \omega^2 (x - p) + F / m  \qquad (2) \text{ plus the push},\qquad
    \dot p = (p_c - p) / T \qquad (24)

Both inputs are held constant over a control period :math:`T_s` (zero-order hold), and the
plant is advanced by the exact discretisation
:math:`s_{k+1} = A_d s_k + B_d u_k` (:func:`build_lip_plant_step`), with :math:`[A_d\ B_d]`
in closed form (:func:`build_lip_discretization`, the exponential
:math:`\exp\!\big(\begin{bmatrix}A & B\\ 0 & 0\end{bmatrix} T_s\big)` of
:func:`build_lip_plant_dynamics` solved by hand; the tests compare it with ``expm``).
With :math:`T = 0` the real ZMP equals the command (:math:`p_{k+1} = p_{c,k}`: the state keeps
the ZMP applied over the last period, which is what the plant reports as ``zmp``).

Measured outputs (eq. 16-18): ``com = x + com_bias`` (constant bias), ``com_vel = v``
(eq. 17), ``zmp = p``, ``cp = com + com_vel / omega`` (the CP of the measured state).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np
from scipy.signal import lfilter

from cpmodel._validation import check_finite, check_nonnegative, check_points, check_positive
from cpmodel.errors import InvalidParameterError, SimulationError
from cpmodel.fast import BufferedFunction
from cpmodel.lip import build_capture_point, build_lip_dynamics
from cpmodel.parameters import check_parameters, dataclass_values

__all__ = [
    "LipPlant",
    "LipPlantParameters",
    "build_lip_discretization",
    "build_lip_plant_advance",
    "build_lip_plant_dynamics",
    "build_lip_plant_output",
    "build_lip_plant_step",
    "build_zmp_lag_dynamics",
    "build_zmp_lag_step",
    "lip_discretization",
    "zmp_lag_response",
]

#: Upper limit of the ZMP lag accepted by the plant [s] (beyond, nothing walks).
MAX_ZMP_LAG = 1.0


@cache
def build_zmp_lag_dynamics() -> ca.Function:
    r"""Eq. (24), 2-D: ``(zmp, zmp_cmd, zmp_lag) -> (zmp_dot)``, :math:`\dot p = (p_c - p)/T`.

    The first-order ZMP response; ``zmp_lag`` :math:`T > 0` (the plant with :math:`T = 0`
    has :math:`p = p_c`, see :func:`build_lip_discretization`).
    """
    p, pc, T = ca.SX.sym("zmp", 2), ca.SX.sym("zmp_cmd", 2), ca.SX.sym("zmp_lag")
    return ca.Function(
        "zmp_lag_dynamics", [p, pc, T], [(pc - p) / T], ["zmp", "zmp_cmd", "zmp_lag"],
        ["zmp_dot"],
    )  # fmt: skip


@cache
def build_zmp_lag_step() -> ca.Function:
    r"""Exact ZOH step of eq. (24), 1-D: ``(zmp, zmp_cmd, zmp_lag, Ts) -> (zmp_next)``.

    :math:`p_{k+1} = p_{c,k} + e^{-T_s/T}(p_k - p_{c,k})` for :math:`T > 0`,
    :math:`p_{k+1} = p_{c,k}` for :math:`T = 0` (the ZMP row of
    :func:`build_lip_discretization`, the solution of :func:`build_zmp_lag_dynamics` with the
    command held).
    """
    p, pc, T, h = (ca.SX.sym(n) for n in ("zmp", "zmp_cmd", "zmp_lag", "Ts"))
    lagged = T > 0.0
    a = 1.0 / ca.if_else(lagged, T, 1.0)  # 1/T (unused, but finite, when T = 0)
    d = ca.if_else(lagged, p - pc, 0.0)  # the lagged part of the real ZMP
    return ca.Function(
        "zmp_lag_step", [p, pc, T, h], [pc + d * ca.exp(-a * h)],
        ["zmp", "zmp_cmd", "zmp_lag", "Ts"], ["zmp_next"],
    )  # fmt: skip


def zmp_lag_response(cmd: np.ndarray, zmp0: float, zmp_lag: float, Ts: float) -> np.ndarray:
    """ZMP of eq. (24) under a held command sequence, by :func:`build_zmp_lag_step`.

    Parameters
    ----------
    cmd : array_like, shape (N,)
        Commanded ZMP of each period [m].
    zmp0 : float
        Real ZMP at the start [m].
    zmp_lag : float
        ZMP lag T [s], >= 0.
    Ts : float
        Period [s], > 0.

    Returns
    -------
    ndarray, shape (N,)
        ``out[k]`` is the real ZMP at the start of period ``k`` (``out[0] = zmp0``).
    """
    c = np.asarray(cmd, dtype=float).ravel()
    T = check_nonnegative(zmp_lag, "zmp_lag", "s")
    h = check_positive(Ts, "Ts", "s")
    p0 = check_finite(zmp0, "zmp0")
    out = np.empty_like(c)
    if c.size == 0:
        return out
    # the step is linear, p+ = a p + b p_cmd: its coefficients from the Function itself, the
    # recurrence evaluated as a linear filter (fast for the identification's many calls)
    step = build_zmp_lag_step()
    a = float(step(1.0, 0.0, T, h))
    b = float(step(0.0, 1.0, T, h))
    out[0] = p0
    if c.size > 1:
        zi = np.array([a * p0])
        out[1:] = lfilter([b], [1.0, -a], c[:-1], zi=zi)[0]
    return out


@cache
def build_lip_plant_dynamics() -> ca.Function:
    r"""Continuous-time plant of one axis: eq. (2) plus the push, and eq. (24).

    ``(state [x, v, p], input [p_cmd, F], omega, zmp_lag, mass) -> (state_dot)`` with
    :math:`\dot x = v`, :math:`\dot v = \omega^2 (x - p) + F/m` (:func:`cpmodel.lip.
    build_lip_dynamics`), :math:`\dot p = (p_c - p)/T` (:func:`build_zmp_lag_dynamics`),
    ``zmp_lag > 0``. :func:`build_lip_discretization` is its exact ZOH discretisation in
    closed form (the tests compare it with ``expm`` of this system's Jacobians).
    """
    s, u = ca.SX.sym("state", 3), ca.SX.sym("input", 2)
    w, T, m = ca.SX.sym("omega"), ca.SX.sym("zmp_lag"), ca.SX.sym("mass")
    zero = ca.SX(0.0)
    vel_dot, acc = build_lip_dynamics()(ca.vertcat(s[0], zero), ca.vertcat(s[1], zero),
                                        ca.vertcat(s[2], zero), w)  # fmt: skip
    p_dot = build_zmp_lag_dynamics()(ca.vertcat(s[2], zero), ca.vertcat(u[0], zero), T)
    rhs = ca.vertcat(vel_dot[0], acc[0] + u[1] / m, p_dot[0])
    return ca.Function(
        "lip_plant_dynamics", [s, u, w, T, m], [rhs],
        ["state", "input", "omega", "zmp_lag", "mass"], ["state_dot"],
    )  # fmt: skip


@cache
def build_lip_discretization() -> ca.Function:
    r"""Exact ZOH discretisation of one LIP axis with ZMP lag, in closed form (CasADi SX).

    ``(omega, zmp_lag, Ts, mass) -> (Ad (3x3), Bd (3x2))``: state ``[x, v, p]``, inputs
    ``[p_cmd, F]`` held over ``Ts`` (:func:`build_lip_plant_dynamics`). The single source of
    the plant's :math:`[A_d\ B_d]` (Python plant, FMU slave, generated C of the native FMU).
    ``zmp_lag = 0`` gives the pendulum alone with ``p_{k+1} = p_cmd``. NaN-free for
    ``omega, Ts, mass > 0`` and ``zmp_lag >= 0`` (the resonance ``zmp_lag = 1/omega``
    included).

    Notes
    -----
    Per axis with :math:`q = p_c - F/(m\omega^2)`, :math:`z = x - q`, :math:`d = p - p_c`,
    :math:`a = 1/T` and the CP-like coordinates :math:`\xi = z + v/\omega`,
    :math:`\eta = z - v/\omega`, the lagged ZMP :math:`p(t) = p_c + d\,e^{-at}` gives

    .. math::

        \xi(h) &= e^{\omega h}\xi_0 - \omega d\, A, \qquad
            A = e^{\omega h}\,\frac{1 - e^{-(\omega + a) h}}{\omega + a} \\
        \eta(h) &= e^{-\omega h}\eta_0 + \omega d\, B, \qquad
            B = e^{-\omega h}\,\frac{e^{(\omega - a) h} - 1}{\omega - a}

    (:math:`B` uses ``expm1`` and its limit :math:`h e^{-\omega h}` at the resonance
    :math:`T = 1/\omega`). The matrices are the Jacobians of this SX expression with respect
    to the state and the inputs (exact, as it is linear). They agree with ``expm`` of the
    continuous system to round-off where ``expm`` is accurate (tests); for stiff lags
    (:math:`T \ll h`) the closed form is the more accurate one.
    """
    w, T, h, m = (ca.SX.sym(n) for n in ("omega", "zmp_lag", "Ts", "mass"))
    x0, v0, p0, pc, f = (ca.SX.sym(n) for n in ("x", "v", "p", "p_cmd", "F"))
    wh = w * h
    sh = ca.sinh(wh)
    cm1 = 2.0 * ca.sinh(0.5 * wh) ** 2  # cosh(wh) - 1 without cancellation
    z0 = x0 - (pc - f / (m * w * w))  # offset from the pendulum's equilibrium
    lagged = T > 0.0
    a = 1.0 / ca.if_else(lagged, T, 1.0)  # 1/T (unused, but finite, when T = 0)
    d = ca.if_else(lagged, p0 - pc, 0.0)  # the lagged part of the real ZMP
    big_a = ca.exp(wh) * -ca.expm1(-(w + a) * h) / (w + a)
    c = w - a
    y = c * h
    near = ca.fabs(y) < 1e-8  # resonance T = 1/omega: (e^{ch} - 1)/c -> h (series)
    g = ca.if_else(near, h * (1.0 + y / 2.0 + y * y / 6.0),
                   ca.expm1(y) / ca.if_else(near, 1.0, c))  # fmt: skip
    big_b = ca.exp(-wh) * g
    x = x0 + cm1 * z0 + sh / w * v0 + 0.5 * w * d * (big_b - big_a)
    v = v0 + w * sh * z0 + cm1 * v0 - 0.5 * w * w * d * (big_a + big_b)
    p = build_zmp_lag_step()(p0, pc, T, h)
    nxt = ca.vertcat(x, v, p)
    ad = ca.densify(ca.jacobian(nxt, ca.vertcat(x0, v0, p0)))
    bd = ca.densify(ca.jacobian(nxt, ca.vertcat(pc, f)))
    return ca.Function(
        "lip_discretization",
        [w, T, h, m],
        [ad, bd],
        ["omega", "zmp_lag", "Ts", "mass"],
        ["Ad", "Bd"],
    )


def lip_discretization(
    omega: float, zmp_lag: float, Ts: float, mass: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation ``(Ad (3, 3), Bd (3, 2))`` of one axis.

    State ``[x, v, p]``, input ``[p_cmd, F]``; evaluates :func:`build_lip_discretization`.

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    zmp_lag : float
        ZMP lag T of eq. (24) [s], >= 0.
    Ts : float
        Step (hold) time [s], > 0.
    mass : float
        [kg], > 0.
    """
    w = check_positive(omega, "omega", "1/s")
    T = check_nonnegative(zmp_lag, "zmp_lag", "s")
    h = check_positive(Ts, "Ts", "s")
    m = check_positive(mass, "mass", "kg")
    ad, bd = build_lip_discretization()(w, T, h, m)
    return np.array(ad), np.array(bd)


@cache
def build_lip_plant_step() -> ca.Function:
    """Symbolic plant update, 2-D: ``(state (3x2), zmp_cmd, push_force, Ad, Bd) -> state``.

    ``state`` columns are the x and y axes, rows ``[x, v, p]``.
    """
    s = ca.SX.sym("state", 3, 2)
    pc, f = ca.SX.sym("zmp_cmd", 2), ca.SX.sym("push_force", 2)
    ad, bd = ca.SX.sym("Ad", 3, 3), ca.SX.sym("Bd", 3, 2)
    u = ca.horzcat(pc, f).T  # (2 inputs) x (2 axes)
    nxt = ca.mtimes(ad, s) + ca.mtimes(bd, u)
    return ca.Function(
        "lip_plant_step",
        [s, pc, f, ad, bd],
        [nxt],
        ["state", "zmp_cmd", "push_force", "Ad", "Bd"],
        ["state_next"],
    )


@cache
def build_lip_plant_output() -> ca.Function:
    """Symbolic plant outputs: ``(state, com_bias, omega) -> (com, com_vel, zmp, cp)``.

    ``cp`` is eq. (7) of the measured state (:func:`cpmodel.lip.build_capture_point`).
    """
    s = ca.SX.sym("state", 3, 2)
    bias, w = ca.SX.sym("com_bias", 2), ca.SX.sym("omega")
    com = s[0, :].T + bias
    vel = s[1, :].T
    cp = build_capture_point()(com, vel, w)
    return ca.Function(
        "lip_plant_output",
        [s, bias, w],
        [com, vel, s[2, :].T, cp],
        ["state", "com_bias", "omega"],
        ["com", "com_vel", "zmp", "cp"],
    )


@cache
def build_lip_plant_advance() -> ca.Function:
    """One plant period and the outputs after it, for loops that publish every step.

    ``(state, zmp_cmd, push_force, Ad, Bd, com_bias, omega) -> (state_next, outputs)``:
    :func:`build_lip_plant_step`, then :func:`build_lip_plant_output` of ``state_next``
    stacked as ``outputs = [com (2), com_vel (2), zmp (2), cp (2)]`` (one vector: one read
    per step).
    """
    s = ca.SX.sym("state", 3, 2)
    pc, f = ca.SX.sym("zmp_cmd", 2), ca.SX.sym("push_force", 2)
    ad, bd = ca.SX.sym("Ad", 3, 3), ca.SX.sym("Bd", 3, 2)
    bias, w = ca.SX.sym("com_bias", 2), ca.SX.sym("omega")
    nxt = build_lip_plant_step()(s, pc, f, ad, bd)
    return ca.Function(
        "lip_plant_advance",
        [s, pc, f, ad, bd, bias, w],
        [nxt, ca.vertcat(*build_lip_plant_output()(nxt, bias, w))],
        ["state", "zmp_cmd", "push_force", "Ad", "Bd", "com_bias", "omega"],
        ["state_next", "outputs"],
    )


@dataclass(frozen=True)
class LipPlantParameters:
    """Parameters of :class:`LipPlant`.

    Parameters
    ----------
    com_height : float
        [m], > 0.
    gravity : float
        [m/s^2], > 0.
    zmp_lag : float
        First-order ZMP lag :math:`T` of eq. (24) [s], in [0, 1]; 0 = ideal.
    com_bias : tuple of float
        Constant COM measurement error :math:`\\Delta x_c` (eq. 16), (x, y) [m], |.| <= 0.5.
    mass : float
        [kg], > 0 (only scales the push force).
    Ts : float
        Control period [s], > 0.
    """

    com_height: float = 0.80
    gravity: float = 9.81
    zmp_lag: float = 0.0
    com_bias: tuple[float, float] = (0.0, 0.0)
    mass: float = 50.0
    Ts: float = 0.001

    def __post_init__(self) -> None:
        # every range and cross rule: the one parameter table (cpmodel.parameters)
        check_parameters(dataclass_values(self), "LipPlantParameters")

    @property
    def omega(self) -> float:
        """LIP natural frequency [1/s]."""
        return float(np.sqrt(self.gravity / self.com_height))


class LipPlant:
    """Numeric LIP plant (2-D) advanced by exact ZOH steps of ``Ts``.

    The step and the outputs evaluate :func:`build_lip_plant_step` and
    :func:`build_lip_plant_output` through buffers (:class:`~cpmodel.fast.BufferedFunction`),
    with :math:`(A_d, B_d)` of :func:`build_lip_discretization`.

    Parameters
    ----------
    params : LipPlantParameters
    com0 : array_like, shape (2,)
        Initial true COM position [m].
    com_vel0 : array_like, shape (2,)
        Initial COM velocity [m/s].
    zmp0 : array_like, shape (2,), optional
        Initial real ZMP [m]; defaults to ``com0`` (at rest).
    """

    def __init__(
        self,
        params: LipPlantParameters | None = None,
        com0: np.ndarray | tuple[float, float] = (0.0, 0.0),
        com_vel0: np.ndarray | tuple[float, float] = (0.0, 0.0),
        zmp0: np.ndarray | tuple[float, float] | None = None,
    ) -> None:
        self.params = params if params is not None else LipPlantParameters()
        p = self.params
        self.omega = p.omega
        self.Ad, self.Bd = lip_discretization(self.omega, p.zmp_lag, p.Ts, p.mass)
        c = check_points(com0, "com0")[0][0]
        v = check_points(com_vel0, "com_vel0")[0][0]
        z = c if zmp0 is None else check_points(zmp0, "zmp0")[0][0]
        self.bias = np.asarray(p.com_bias, dtype=float)
        self._step = BufferedFunction(build_lip_plant_step())
        self._step.set(3, self.Ad)
        self._step.set(4, self.Bd)
        self._out = BufferedFunction(build_lip_plant_output())
        self._out.set(1, self.bias)
        self._out.set(2, self.omega)
        # the state (3 x 2, column-major: x, v, p of the x axis, then of the y axis) lives in
        # the output Function's input buffer
        self._s = self._out.inputs[0]
        self.state = np.vstack([c, v, z])  # (3, 2): rows x, v, p; columns axes
        self.time = 0.0

    @property
    def state(self) -> np.ndarray:
        """The state, shape (3, 2): rows COM position, velocity, real ZMP; columns x, y (a copy)."""
        return self._s.reshape(2, 3).T.copy()

    @state.setter
    def state(self, value: np.ndarray) -> None:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (3, 2):
            raise InvalidParameterError("state", value, "an array of shape (3, 2)")
        self._s[:] = arr.ravel(order="F")

    def outputs(self) -> dict[str, np.ndarray]:
        """Measured outputs at the current time: com, com_vel, zmp, cp (each (2,))."""
        out = self._out
        out.evaluate()
        com, vel, zmp, cp = out.outputs
        return {"com": com.copy(), "com_vel": vel.copy(), "zmp": zmp.copy(), "cp": cp.copy()}

    def step(self, zmp_cmd: np.ndarray, push_force: np.ndarray | None = None) -> None:
        """Advance one period ``Ts`` with the inputs held constant."""
        ins = self._step.inputs
        ins[1][:] = zmp_cmd
        if push_force is None:
            ins[2][:] = 0.0
        else:
            ins[2][:] = push_force
        if not (np.isfinite(ins[1]).all() and np.isfinite(ins[2]).all()):
            raise SimulationError(
                f"non-finite plant input at t = {self.time:.6g} s: zmp_cmd {ins[1]}, "
                f"push_force {ins[2]}"
            )
        ins[0][:] = self._s
        self._step.evaluate()
        self._s[:] = self._step.outputs[0]
        self.time += self.params.Ts
