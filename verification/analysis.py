r"""Analytic verification of the CP control loop with python-control (paper Sec. IV).

The 1-D closed loop is assembled **symbolically** from the CasADi model of :mod:`cpmodel`
(LIP/CP dynamics (10), capture point (7), COM velocity (8), control law (12)) plus the
first-order ZMP lag (24); its state-space matrices are the CasADi Jacobians of the
closed-loop right-hand side, evaluated numerically and handed to :func:`control.ss`.
Nothing here types in the paper's matrices: the closed forms live in the ``closed_form_*``
functions (plain NumPy) and are what the model is checked against.

Model
-----
State :math:`x = [x_c, \xi]` (no lag) or :math:`x = [x_c, \xi, p]` (lag :math:`T > 0`),
inputs :math:`u = [\xi_d, \Delta x_c]` (desired CP and constant COM measurement bias),
outputs :math:`y = [x_c, \xi, p]` (without lag, :math:`p = p_d` is a direct feed-through).

.. math::

    x_{c,m} &= x_c + \Delta x_c,\quad \dot x_{c,m} = \dot x_c = -\omega(x_c - \xi)
                                                                     && (16), (17), (8) \\
    \xi_m &= x_{c,m} + \dot x_{c,m}/\omega = \xi + \Delta x_c          && (7), (18) \\
    p_d &= \frac{1}{1-b}\xi_d - \frac{b}{1-b}\xi_m,\quad b = e^{\omega dT} && (12), (19)\\
    \dot p &= (p_d - p)/T \quad (T > 0), \qquad p = p_d \quad (T = 0)     && (24) \\
    \dot\theta &= \begin{bmatrix}-\omega&\omega\\0&\omega\end{bmatrix}\theta
                 + \begin{bmatrix}0\\-\omega\end{bmatrix}p                 && (10)

which gives (15)/(20) without lag and (26) with lag.

Closed forms (checked against the model)
----------------------------------------
.. math::

    \lambda_{1} = -\omega,\ \lambda_2 = \frac{\omega}{1-b}              && (15) \\
    x_c|_{ss} = \xi_d - e^{\omega dT}\Delta x_c                         && (23) \\
    \lambda_{1,2} = \frac{\omega T - 1 \pm \rho}{2T},\
    \rho^2 = (1+\omega T)^2 + 4\omega T\frac{b}{1-b},\ \lambda_3 = -\omega && (27) \\
    dT_{crit} = \frac{2}{\omega}\ln\frac{1+\omega T}{1-\omega T}
              = \frac{4}{\omega}\operatorname{artanh}(\omega T)          && (28) \\
    \operatorname{Re}\lambda_{1,2}|_{dT<dT_{crit}} = \tfrac12(\omega - 1/T) && (29)

As :math:`dT \to \infty` (:math:`b \to \infty`, :math:`\rho \to |1-\omega T|`) the two roots
tend to :math:`\omega - 1/T` and :math:`0` (30), (31). With the sign convention of (27) and
:math:`\omega T < 1` it is the "+" root that tends to 0 and the "−" root that tends to
:math:`\omega - 1/T`: (30)/(31) swap the labels of (27).

Beyond the paper
----------------
* Sampled-data loop: the open-loop plant (10)+(24) with input :math:`p_d` discretised by
  zero-order hold at the control period :math:`T_s` (:func:`control.c2d`), the law (12)
  applied to the sampled measured CP, optionally one sample of computation delay
  (:func:`discrete_closed_loop`, :func:`discrete_lag_limit`, :func:`discrete_dT_limit`).
  Without lag the CP pole is :math:`z = (b - a)/(b - 1)`, :math:`a = e^{\omega T_s}`, so the
  loop is stable iff :math:`dT > \ln\frac{1 + a}{2}/\omega \approx T_s/2`; with one sample
  of delay iff :math:`dT > -\ln(2 - a)/\omega \approx T_s` (:func:`closed_form_discrete_dT_limit`).
  At :math:`dT = T_s` (no delay) the law is dead-beat (:math:`z = 0`).
* Margins of the loop broken at the ZMP command, :math:`L(s) = K\omega/((s-\omega)(1+sT))`
  with :math:`K = b/(b-1)` (:func:`loop_margins`, :func:`closed_form_margins`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import casadi as ca
import control
import numpy as np

from cpmodel._validation import check_nonnegative, check_positive
from cpmodel.cp_control import build_cp_control_law, cp_gain
from cpmodel.errors import InvalidParameterError
from cpmodel.fast import BufferedFunction
from cpmodel.lip import build_capture_point, build_com_dynamics, build_theta_dynamics
from cpmodel.plant import build_zmp_lag_dynamics

__all__ = [
    "INPUT_NAMES",
    "MAX_OMEGA_DT",
    "MIN_OMEGA_DT",
    "MIN_OMEGA_LAG",
    "OUTPUT_NAMES",
    "ClosedLoopModel",
    "DiscreteClosedLoop",
    "LoopMargins",
    "build_closed_loop_linearization",
    "build_closed_loop_matrices",
    "build_closed_loop_rhs",
    "build_open_loop_matrices",
    "closed_form_discrete_dT_limit",
    "closed_form_margins",
    "closed_form_poles",
    "closed_form_steady_state_com",
    "closed_loop_model",
    "closed_loop_poles",
    "critical_dT",
    "critical_dT_from_poles",
    "discrete_closed_loop",
    "discrete_closed_loop_poles",
    "discrete_dT_limit",
    "discrete_lag_limit",
    "is_stable",
    "loop_margins",
    "real_pole_transition_dT",
    "sort_poles",
    "steady_state_com",
]

#: Closed-loop inputs: desired CP :math:`\xi_d` [m] and COM measurement bias :math:`\Delta x_c` [m].
INPUT_NAMES: tuple[str, str] = ("xi_d", "dx_c")
#: Closed-loop outputs: COM :math:`x_c`, CP :math:`\xi` and (real) ZMP :math:`p` [m].
OUTPUT_NAMES: tuple[str, str, str] = ("x_c", "xi", "p")
#: Allowed range of :math:`\omega\,dT`: below, :math:`1 - e^{\omega dT}` loses all digits;
#: above, :math:`e^{\omega dT}` overflows a double.
MIN_OMEGA_DT = 1e-10
MAX_OMEGA_DT = 700.0
#: Smallest non-zero :math:`\omega T`: a shorter lag makes :math:`|A| \sim 1/T` so large that
#: the other poles drown in the eigenvalue round-off :math:`\varepsilon |A|`.
MIN_OMEGA_LAG = 1e-9


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------


def _check_loop_params(omega: Any, dT: Any, zmp_lag: Any) -> tuple[float, float, float]:
    w = check_positive(omega, "omega", "1/s")
    d = check_positive(dT, "dT", "s")
    t = check_nonnegative(zmp_lag, "zmp_lag", "s")
    wd = w * d
    if not (MIN_OMEGA_DT <= wd <= MAX_OMEGA_DT):
        raise InvalidParameterError(
            "dT",
            dT,
            f"in [{MIN_OMEGA_DT / w:.3g}, {MAX_OMEGA_DT / w:.3g}] s for omega = {w:g} 1/s",
            f"omega*dT = {wd:.3g} must lie in [{MIN_OMEGA_DT:g}, {MAX_OMEGA_DT:g}]: below, "
            "1 - exp(omega*dT) has no significant digits; above, exp(omega*dT) overflows",
        )
    if 0.0 < w * t < MIN_OMEGA_LAG:
        raise InvalidParameterError(
            "zmp_lag",
            zmp_lag,
            f"0 or >= {MIN_OMEGA_LAG / w:.3g} s for omega = {w:g} 1/s",
            f"omega*T = {w * t:.3g} < {MIN_OMEGA_LAG:g}: the lag pole -1/T would dwarf the "
            "others below round-off; use zmp_lag = 0 for an ideal ZMP",
        )
    return w, d, t


def _require_finite(arrays: tuple[np.ndarray, ...], omega: float, dT: float, T: float) -> None:
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise InvalidParameterError(
            "(omega, dT, zmp_lag)",
            (omega, dT, T),
            "values for which the closed-loop matrices are finite",
            "the combination over- or underflows a double (e.g. zmp_lag far below 1/omega)",
        )


# --------------------------------------------------------------------------------------------
# symbolic model (CasADi), built once
# --------------------------------------------------------------------------------------------


def _axis(e: ca.SX) -> ca.SX:
    """Embed a scalar into the 2-D functions of cpmodel (the y axis is zero and unused)."""
    return ca.vertcat(e, 0)


def _measured_cp(x: ca.SX, dx_c: ca.SX, w: ca.SX) -> ca.SX:
    """Eqs. (16)-(18): CP from the biased COM position and the true COM velocity (8)."""
    com_vel = build_com_dynamics()(com=_axis(x[0]), cp=_axis(x[1]), omega=w)["com_vel"][0]
    return build_capture_point()(com=_axis(x[0] + dx_c), com_vel=_axis(com_vel), omega=w)[
        "cp"
    ][0]


def _law(cp: ca.SX, cp_desired: ca.SX, w: ca.SX, dT: ca.SX) -> ca.SX:
    """Eq. (12) on one axis, through the 2-D Function of :mod:`cpmodel.cp_control`."""
    return build_cp_control_law()(cp=_axis(cp), cp_desired=_axis(cp_desired), omega=w, dT=dT)[
        "zmp_desired"
    ][0]


def _plant(x: ca.SX, p_d: ca.SX, w: ca.SX, T: ca.SX, with_lag: bool) -> tuple[ca.SX, ca.SX]:
    """Eq. (10) with, if ``with_lag``, the first-order ZMP lag (24). Returns (x_dot, p)."""
    if with_lag:
        p = x[2]
        p_dot = build_zmp_lag_dynamics()(zmp=_axis(p), zmp_cmd=_axis(p_d), zmp_lag=T)["zmp_dot"][0]
        theta_dot = build_theta_dynamics()(theta=x[0:2], zmp=p, omega=w)["theta_dot"]
        return ca.vertcat(theta_dot, p_dot), p
    theta_dot = build_theta_dynamics()(theta=x[0:2], zmp=p_d, omega=w)["theta_dot"]
    return theta_dot, p_d


def _symbols(with_lag: bool) -> tuple[ca.SX, ...]:
    n = 3 if with_lag else 2
    return (
        ca.SX.sym("x", n),
        ca.SX.sym("u", 2),
        ca.SX.sym("omega"),
        ca.SX.sym("dT"),
        ca.SX.sym("zmp_lag"),
    )


@cache
def build_closed_loop_rhs(with_lag: bool) -> ca.Function:
    """Closed-loop right-hand side and outputs, 1-D.

    ``closed_loop_rhs(x, u=[xi_d, dx_c], omega, dT, zmp_lag) -> (x_dot, y=[x_c, xi, p])``.
    ``x`` is ``[x_c, xi]`` (``with_lag=False``; ``zmp_lag`` is then ignored) or
    ``[x_c, xi, p]`` (``with_lag=True``, needs ``zmp_lag > 0``).
    """
    x, u, w, dT, T = _symbols(with_lag)
    xi_m = _measured_cp(x, u[1], w)
    p_d = _law(xi_m, u[0], w, dT)
    x_dot, p = _plant(x, p_d, w, T, with_lag)
    y = ca.vertcat(x[0], x[1], p)
    name = "closed_loop_rhs_lag" if with_lag else "closed_loop_rhs"
    return ca.Function(
        name, [x, u, w, dT, T], [x_dot, y], ["x", "u", "omega", "dT", "zmp_lag"], ["x_dot", "y"]
    )


@cache
def build_closed_loop_linearization(with_lag: bool) -> ca.Function:
    """Jacobians of :func:`build_closed_loop_rhs` at an arbitrary operating point.

    ``(x, u, omega, dT, zmp_lag) -> (A, B, C, D)`` with ``A = d x_dot/d x``,
    ``B = d x_dot/d u``, ``C = d y/d x``, ``D = d y/d u`` (``casadi.jacobian``).
    """
    x, u, w, dT, T = _symbols(with_lag)
    x_dot, y = build_closed_loop_rhs(with_lag)(x, u, w, dT, T)
    mats = [
        ca.densify(ca.jacobian(x_dot, x)),
        ca.densify(ca.jacobian(x_dot, u)),
        ca.densify(ca.jacobian(y, x)),
        ca.densify(ca.jacobian(y, u)),
    ]
    name = "closed_loop_linearization_lag" if with_lag else "closed_loop_linearization"
    return ca.Function(
        name, [x, u, w, dT, T], mats, ["x", "u", "omega", "dT", "zmp_lag"], ["A", "B", "C", "D"]
    )


@cache
def build_closed_loop_matrices(with_lag: bool) -> ca.Function:
    """``closed_loop_matrices(omega, dT, zmp_lag) -> (A, B, C, D)`` (the loop is linear, so the
    Jacobians of :func:`build_closed_loop_linearization` are taken at ``x = 0, u = 0``)."""
    x, _, w, dT, T = _symbols(with_lag)
    lin = build_closed_loop_linearization(with_lag)
    mats = lin(ca.DM.zeros(x.shape), ca.DM.zeros(2), w, dT, T)
    name = "closed_loop_matrices_lag" if with_lag else "closed_loop_matrices"
    return ca.Function(
        name,
        [w, dT, T],
        [ca.densify(m) for m in mats],
        ["omega", "dT", "zmp_lag"],
        ["A", "B", "C", "D"],
    )


@cache
def build_open_loop_matrices(with_lag: bool) -> ca.Function:
    """Open-loop pieces of the loop, for the sampled-data analysis and the margins.

    ``open_loop_matrices(omega, dT, zmp_lag) -> (A_p, B_p, C_m, D_m, k_cp, k_cpd)``:
    plant (10)(+(24)) ``x_dot = A_p x + B_p p_d``; measured CP (18)
    ``xi_m = C_m x + D_m dx_c``; law (12) ``p_d = k_cp xi_m + k_cpd xi_d``.
    """
    x, u, w, dT, T = _symbols(with_lag)
    p_d, xi_m_sym, xi_d = ca.SX.sym("p_d"), ca.SX.sym("xi_m"), ca.SX.sym("xi_d")
    x_dot, _ = _plant(x, p_d, w, T, with_lag)
    xi_m = _measured_cp(x, u[1], w)
    law = _law(xi_m_sym, xi_d, w, dT)
    exprs = [
        ca.jacobian(x_dot, x),
        ca.jacobian(x_dot, p_d),
        ca.jacobian(xi_m, x),
        ca.jacobian(xi_m, u[1]),
        ca.jacobian(law, xi_m_sym),
        ca.jacobian(law, xi_d),
    ]
    zero = [ca.DM.zeros(x.shape), ca.DM.zeros(2), 0, 0, 0]
    exprs = [ca.densify(e) for e in ca.substitute(exprs, [x, u, p_d, xi_m_sym, xi_d], zero)]
    name = "open_loop_matrices_lag" if with_lag else "open_loop_matrices"
    return ca.Function(
        name,
        [w, dT, T],
        exprs,
        ["omega", "dT", "zmp_lag"],
        ["A_p", "B_p", "C_m", "D_m", "k_cp", "k_cpd"],
    )


@cache
def _evaluator(kind: str, with_lag: bool) -> BufferedFunction:
    # single-threaded use only (BufferedFunction owns its buffers)
    builder = build_closed_loop_matrices if kind == "closed" else build_open_loop_matrices
    return BufferedFunction(builder(with_lag))


def _evaluate(kind: str, w: float, d: float, t: float) -> list[np.ndarray]:
    ev = _evaluator(kind, t > 0.0)
    mats = ev(w, d, t)
    f = ev.function
    out = [
        np.asarray(m, dtype=float).reshape((f.size1_out(i), f.size2_out(i)), order="F")
        for i, m in enumerate(mats)
    ]
    _require_finite(tuple(out), w, d, t)
    return out


# --------------------------------------------------------------------------------------------
# continuous closed loop
# --------------------------------------------------------------------------------------------


def sort_poles(poles: np.ndarray) -> np.ndarray:
    """Sort poles deterministically: ascending real part, then ascending imaginary part."""
    p = np.asarray(poles, dtype=complex).ravel()
    return p[np.lexsort((p.imag, p.real))]


def _readonly(a: np.ndarray) -> np.ndarray:
    b = np.array(a, dtype=float)
    b.setflags(write=False)
    return b


@dataclass(frozen=True, eq=False)
class ClosedLoopModel:
    """Linear closed loop (15)/(20) (``zmp_lag == 0``) or (26) (``zmp_lag > 0``).

    Attributes
    ----------
    A, B, C, D : ndarray
        State-space matrices from the CasADi Jacobians; states ``x_c, xi[, p]``, inputs
        :data:`INPUT_NAMES`, outputs :data:`OUTPUT_NAMES`.
    omega : float
        LIP natural frequency [1/s].
    dT : float
        CP arrival time of the law (12) [s].
    zmp_lag : float
        ZMP lag time constant T of (24) [s]; 0 = ideal ZMP tracking.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    omega: float
    dT: float
    zmp_lag: float
    _ss: list[Any] = field(default_factory=list, repr=False, compare=False)

    @property
    def n_states(self) -> int:
        """Number of states (2 without lag, 3 with lag)."""
        return int(self.A.shape[0])

    @property
    def state_names(self) -> tuple[str, ...]:
        """``("x_c", "xi")`` or ``("x_c", "xi", "p")``."""
        return OUTPUT_NAMES[: self.n_states]

    @property
    def ss(self) -> control.StateSpace:
        """The model as a :class:`control.StateSpace` (built once, then cached)."""
        if not self._ss:
            self._ss.append(
                control.ss(
                    self.A,
                    self.B,
                    self.C,
                    self.D,
                    states=list(self.state_names),
                    inputs=list(INPUT_NAMES),
                    outputs=list(OUTPUT_NAMES),
                    name="cp_loop_lag" if self.zmp_lag > 0.0 else "cp_loop",
                )
            )
        return self._ss[0]

    def poles(self) -> np.ndarray:
        """Closed-loop poles [1/s] from python-control, sorted by :func:`sort_poles`."""
        return sort_poles(self.ss.poles())

    def dc_gain(self) -> np.ndarray:
        """DC gain, shape (3, 2): outputs ``x_c, xi, p`` per input ``xi_d, dx_c`` [m/m]."""
        return np.asarray(control.dcgain(self.ss), dtype=float).reshape(3, 2)

    def is_stable(self) -> bool:
        """True if every pole has a negative real part."""
        return bool(np.max(self.poles().real) < 0.0)


def closed_loop_model(omega: float, dT: float, zmp_lag: float = 0.0) -> ClosedLoopModel:
    """State-space model of the CP loop derived from the CasADi expressions.

    Parameters
    ----------
    omega : float
        LIP natural frequency :math:`\\omega` [1/s], > 0.
    dT : float
        CP arrival time of the law (12) [s], > 0, with
        :math:`10^{-10} \\le \\omega\\,dT \\le 700`.
    zmp_lag : float, optional
        ZMP lag T of (24) [s], >= 0 (0: no lag state); if > 0, :math:`\\omega T \\ge 10^{-9}`.

    Returns
    -------
    ClosedLoopModel
    """
    w, d, t = _check_loop_params(omega, dT, zmp_lag)
    A, B, C, D = _evaluate("closed", w, d, t)
    return ClosedLoopModel(_readonly(A), _readonly(B), _readonly(C), _readonly(D), w, d, t)


def closed_loop_poles(omega: float, dT: float, zmp_lag: float = 0.0) -> np.ndarray:
    """Poles of the CP loop (15) or (26), computed by python-control on the CasADi model.

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    dT : float
        CP arrival time of the law (12) [s], > 0.
    zmp_lag : float, optional
        ZMP lag T [s], >= 0.

    Returns
    -------
    ndarray of complex, shape (2,) if ``zmp_lag == 0`` else (3,)
        Poles [1/s], ascending real part, then ascending imaginary part.
    """
    return closed_loop_model(omega, dT, zmp_lag).poles()


def is_stable(omega: float, dT: float, zmp_lag: float = 0.0) -> bool:
    """True if the continuous CP loop is asymptotically stable (all poles in Re < 0).

    The verdict is numerically meaningful while the slow pole
    :math:`\\approx -\\omega e^{-\\omega dT}/(1-\\omega T)` (it tends to 0, eq. 31) stays well
    above the eigenvalue round-off :math:`\\varepsilon |A|`, i.e. for
    :math:`\\omega\\,dT \\lesssim 25`.
    """
    return closed_loop_model(omega, dT, zmp_lag).is_stable()


def _check_lag_below_limit(w: float, t: float, zmp_lag: Any, what: str) -> None:
    if w * t >= 1.0:
        raise InvalidParameterError(
            "zmp_lag",
            zmp_lag,
            f"< 1/omega = {1.0 / w:.6g} s",
            f"with omega*T = {w * t:.6g} >= 1 the loop with ZMP lag is unstable for every dT "
            f"(trace of (26) = omega - 1/T >= 0), so {what}",
        )


def critical_dT(omega: float, zmp_lag: float) -> float:
    """Critical CP arrival time of eq. (28).

    .. math:: dT_{crit} = \\frac{2}{\\omega}\\ln\\frac{1+\\omega T}{1-\\omega T}
                        = \\frac{4}{\\omega}\\operatorname{artanh}(\\omega T)

    For :math:`dT < dT_{crit}` the poles :math:`\\lambda_{1,2}` of (26) are complex, for
    :math:`dT > dT_{crit}` real. For small T, :math:`dT_{crit} \\approx 4T`.

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    zmp_lag : float
        ZMP lag T [s], in :math:`[0, 1/\\omega)`. ``zmp_lag == 0`` gives 0.

    Returns
    -------
    float
        :math:`dT_{crit}` [s].

    Raises
    ------
    InvalidParameterError
        If :math:`\\omega T \\ge 1`: the loop is then unstable for every dT and there is no
        critical dT in the paper's sense (see :func:`real_pole_transition_dT`).
    """
    w = check_positive(omega, "omega", "1/s")
    t = check_nonnegative(zmp_lag, "zmp_lag", "s")
    _check_lag_below_limit(w, t, zmp_lag, "there is no critical dT")
    return float(4.0 * math.atanh(w * t) / w)


def real_pole_transition_dT(omega: float, zmp_lag: float) -> float:
    """dT where :math:`\\lambda_{1,2}` of (26) turn from complex to real, :math:`\\omega T \\ne 1`.

    Generalises (28) to :math:`\\omega T > 1` (unstable loop):
    :math:`\\frac{2}{\\omega}\\ln\\left|\\frac{1+\\omega T}{1-\\omega T}\\right|`, from
    :math:`\\rho^2 = (1-\\omega T)^2 + 4\\omega T/(1-b) = 0`.

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    zmp_lag : float
        ZMP lag T [s], >= 0 and :math:`\\omega T \\ne 1`.

    Returns
    -------
    float
        Transition dT [s] (0 for ``zmp_lag == 0``).

    Raises
    ------
    InvalidParameterError
        If :math:`\\omega T = 1`: then :math:`\\rho^2 = 4/(1-b) < 0` for all dT, the poles are
        complex for every dT and there is no transition.
    """
    w = check_positive(omega, "omega", "1/s")
    t = check_nonnegative(zmp_lag, "zmp_lag", "s")
    wt = w * t
    if wt == 1.0:
        raise InvalidParameterError(
            "zmp_lag", zmp_lag, f"!= 1/omega = {1.0 / w:.6g} s",
            "at omega*T = 1 the poles are complex for every dT",
        )
    return float(2.0 / w * abs(math.log1p(wt) - math.log(abs(1.0 - wt))))


def critical_dT_from_poles(
    omega: float, zmp_lag: float, *, rel_tol: float = 1e-12, im_tol: float = 1e-6
) -> float:
    """dT where the poles of the CasADi/python-control model (26) turn from complex to real.

    An independent computation of (28) (and of :func:`real_pole_transition_dT` for
    :math:`\\omega T > 1`): bisection in :math:`\\log dT` between
    :math:`dT = 10^{-6}/\\omega` (complex poles) and :math:`dT = 60/\\omega` (real poles),
    calling the poles complex when :math:`\\max|\\operatorname{Im}\\lambda| >`
    ``im_tol`` :math:`\\cdot \\max|A_{ij}|`. A double eigenvalue splits by about
    :math:`\\sqrt{\\varepsilon}\\|A\\| \\approx 1.5\\cdot10^{-8}\\|A\\|` in floating point, so
    the default ``im_tol`` leaves a factor ~70 of head room; the boundary it finds lies where
    :math:`\\rho^2 = -(2T\\,\\mathrm{im\\_tol}\\|A\\|)^2`, which moves dT by a relative
    :math:`\\lesssim 10^{-7}` for :math:`T \\ge 1` ms (:math:`\\lesssim 10^{-10}` for
    :math:`T \\ge 10` ms).

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    zmp_lag : float
        ZMP lag T [s], with :math:`\\omega T \\ge 10^{-5}` and :math:`\\omega T \\ne 1`.
    rel_tol : float, optional
        Relative width of the final bracket.
    im_tol : float, optional
        Relative threshold on the imaginary part (see above).

    Returns
    -------
    float
        The transition dT [s].
    """
    w = check_positive(omega, "omega", "1/s")
    t = check_positive(zmp_lag, "zmp_lag", "s")
    tol = check_positive(rel_tol, "rel_tol")
    itol = check_positive(im_tol, "im_tol")
    if w * t < 1e-5 or w * t == 1.0:
        raise InvalidParameterError(
            "zmp_lag", zmp_lag, f">= {1e-5 / w:.3g} s and != 1/omega = {1.0 / w:.6g} s",
            "the bisection bracket [1e-6, 60]/omega needs complex poles at its lower end",
        )

    def complex_at(d: float) -> bool:
        m = closed_loop_model(w, d, t)
        return bool(np.max(np.abs(m.poles().imag)) > itol * float(np.max(np.abs(m.A))))

    lo, hi = 1e-6 / w, 60.0 / w
    if not complex_at(lo) or complex_at(hi):
        raise InvalidParameterError(
            "zmp_lag", zmp_lag, "a value with complex poles at small dT and real at large dT",
            f"omega*T = {w * t:.6g}",
        )
    return float(_bisect(complex_at, lo, hi, log=True, rel_tol=tol))


def _check_array(value: Any, name: str) -> tuple[np.ndarray, bool]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "a finite real number or array") from None
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, "finite (no NaN or inf), non-empty")
    return arr, arr.ndim == 0


def steady_state_com(
    cp_desired: float | np.ndarray,
    com_bias: float | np.ndarray,
    omega: float,
    dT: float,
    *,
    zmp_lag: float = 0.0,
) -> float | np.ndarray:
    """Steady-state (true) COM position under a constant COM measurement bias, from the DC gain.

    Computed as ``control.dcgain`` of the closed-loop model with inputs ``xi_d`` and
    ``dx_c`` (not from the closed form; eq. (23) predicts
    :math:`x_c = \\xi_d - e^{\\omega dT}\\Delta x_c`, see
    :func:`closed_form_steady_state_com`).

    Parameters
    ----------
    cp_desired : float or array_like
        Constant desired CP :math:`\\xi_d` [m].
    com_bias : float or array_like
        Constant COM measurement error :math:`\\Delta x_c = x_{c,m} - x_c` (16) [m];
        broadcast against ``cp_desired``.
    omega : float
        LIP natural frequency [1/s], > 0.
    dT : float
        CP arrival time [s], > 0.
    zmp_lag : float, optional
        ZMP lag T [s], in :math:`[0, 1/\\omega)` (the loop must be stable for a steady state).

    Returns
    -------
    float or ndarray
        Steady-state COM position [m] (float for scalar inputs).
    """
    xd, s1 = _check_array(cp_desired, "cp_desired")
    bias, s2 = _check_array(com_bias, "com_bias")
    model = closed_loop_model(omega, dT, zmp_lag)
    _check_lag_below_limit(model.omega, model.zmp_lag, zmp_lag, "there is no steady state")
    g = model.dc_gain()
    try:
        xd_b, bias_b = np.broadcast_arrays(xd, bias)
    except ValueError:
        raise InvalidParameterError(
            "com_bias", com_bias, f"broadcastable to the shape of cp_desired {xd.shape}"
        ) from None
    out = g[0, 0] * xd_b + g[0, 1] * bias_b
    return float(out) if (s1 and s2) else np.array(out)


# --------------------------------------------------------------------------------------------
# closed forms of the paper (plain NumPy, independent of CasADi and python-control)
# --------------------------------------------------------------------------------------------


def closed_form_poles(omega: float, dT: float, zmp_lag: float = 0.0) -> np.ndarray:
    """Poles from the paper's closed forms: (15) for ``zmp_lag == 0``, (27) otherwise.

    Returns
    -------
    ndarray of complex
        Without lag ``[-omega, omega/(1-b)]``; with lag ``[lambda_+, lambda_-, -omega]``
        (the "+" and "−" roots of (27), in this order; not sorted).
    """
    w, d, t = _check_loop_params(omega, dT, zmp_lag)
    b = math.exp(w * d)
    if t == 0.0:
        return np.array([-w, w / (1.0 - b)], dtype=complex)
    rho = np.sqrt(complex((1.0 + w * t) ** 2 + 4.0 * w * t * b / (1.0 - b)))
    return np.array(
        [(w * t - 1.0 + rho) / (2.0 * t), (w * t - 1.0 - rho) / (2.0 * t), -w], dtype=complex
    )


def closed_form_steady_state_com(
    cp_desired: float | np.ndarray, com_bias: float | np.ndarray, omega: float, dT: float
) -> float | np.ndarray:
    """Eq. (23): :math:`x_c = \\xi_d - e^{\\omega dT}\\Delta x_c` [m]."""
    xd, s1 = _check_array(cp_desired, "cp_desired")
    bias, s2 = _check_array(com_bias, "com_bias")
    w, d, _ = _check_loop_params(omega, dT, 0.0)
    out = xd - math.exp(w * d) * bias
    return float(out) if (s1 and s2) else np.array(out)


def closed_form_discrete_dT_limit(omega: float, Ts: float, *, delay: bool = False) -> float:
    """Smallest dT for which the sampled loop without ZMP lag is stable (own derivation).

    With :math:`a = e^{\\omega T_s}`, :math:`K = b/(b-1)`, the ZOH loop has the CP pole
    :math:`z = a - (a-1)K = (b-a)/(b-1)`; :math:`|z| < 1` iff :math:`b > (1+a)/2`. With one
    sample of computation delay the characteristic polynomial is
    :math:`z^2 - a z + (a-1)K` and Jury's test gives :math:`b(2-a) > 1`.

    .. math::

        dT_{min} = \\frac{1}{\\omega}\\ln\\frac{1+e^{\\omega T_s}}{2} \\approx \\frac{T_s}{2},
        \\qquad
        dT_{min}^{delay} = -\\frac{1}{\\omega}\\ln\\left(2-e^{\\omega T_s}\\right)
        \\approx T_s

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    Ts : float
        Control period [s], > 0 (with ``delay``: :math:`\\omega T_s < \\ln 2`).
    delay : bool, optional
        One sample of computation delay.

    Returns
    -------
    float
        :math:`dT_{min}` [s]: the loop is stable iff :math:`dT > dT_{min}`.
    """
    w = check_positive(omega, "omega", "1/s")
    ts = check_positive(Ts, "Ts", "s")
    a = math.exp(w * ts)
    if not delay:
        return float(math.log1p(0.5 * math.expm1(w * ts)) / w)
    if a >= 2.0:
        raise InvalidParameterError(
            "Ts", Ts, f"< ln(2)/omega = {math.log(2.0) / w:.6g} s",
            "with one sample of delay the loop is unstable for every dT",
        )
    return float(-math.log(2.0 - a) / w)


# --------------------------------------------------------------------------------------------
# sampled-data loop
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DiscreteClosedLoop:
    """Sampled-data CP loop: ZOH plant (10)(+(24)) at ``Ts``, law (12) at the samples.

    States ``x_c, xi[, p][, p_d_held]`` (the last one with ``delay``: the ZMP command computed
    at the previous sample), inputs :data:`INPUT_NAMES`, outputs ``x_c, xi[, p]`` and
    ``zmp_desired`` (the command computed at this sample).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    omega: float
    dT: float
    zmp_lag: float
    Ts: float
    delay: bool

    @property
    def ss(self) -> control.StateSpace:
        """Discrete-time :class:`control.StateSpace` with ``dt = Ts``."""
        return control.ss(self.A, self.B, self.C, self.D, self.Ts)

    def poles(self) -> np.ndarray:
        """Discrete closed-loop poles (eigenvalues of ``A``), sorted by :func:`sort_poles`."""
        return sort_poles(np.linalg.eigvals(self.A))

    def spectral_radius(self) -> float:
        """Largest pole magnitude; the loop is stable iff it is < 1."""
        return float(np.max(np.abs(np.linalg.eigvals(self.A))))

    def is_stable(self) -> bool:
        """True if every pole lies strictly inside the unit circle."""
        return self.spectral_radius() < 1.0


def discrete_closed_loop(
    omega: float, dT: float, zmp_lag: float, Ts: float, *, delay: bool = False
) -> DiscreteClosedLoop:
    """Sampled-data CP loop at the control period ``Ts``.

    The open-loop plant from :func:`build_open_loop_matrices` is discretised by
    ``control.c2d(..., method="zoh")``: :math:`x_{k+1} = \\Phi x_k + \\Gamma p_{d,k}`. The law
    acts on the sampled measured CP, :math:`p_{d,k} = k_{cp}(C_m x_k + D_m \\Delta x_c)
    + k_{cpd}\\xi_d`, applied at once (``delay=False``) or one sample later (``delay=True``).

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    dT : float
        CP arrival time [s], > 0.
    zmp_lag : float
        ZMP lag T [s], >= 0.
    Ts : float
        Control period [s], > 0.
    delay : bool, optional
        One sample of computation delay.

    Returns
    -------
    DiscreteClosedLoop
    """
    w, d, t = _check_loop_params(omega, dT, zmp_lag)
    ts = check_positive(Ts, "Ts", "s")
    A_p, B_p, C_m, D_m, k_cp, k_cpd = _evaluate("open", w, d, t)
    n = A_p.shape[0]
    plant = control.ss(A_p, B_p, np.eye(n), np.zeros((n, 1)))
    disc = control.c2d(plant, ts, method="zoh")
    Phi, Gam = np.asarray(disc.A), np.asarray(disc.B)
    _require_finite((Phi, Gam), w, d, t)
    K_x = float(k_cp[0, 0]) * C_m  # (1, n): p_d from the state
    K_u = np.array([[float(k_cpd[0, 0]), float(k_cp[0, 0] * D_m[0, 0])]])  # (1, 2)
    C_x = np.eye(n)
    if not delay:
        A = Phi + Gam @ K_x
        B = Gam @ K_u
        C = np.vstack([C_x, K_x])
        D = np.vstack([np.zeros((n, 2)), K_u])
    else:
        A = np.block([[Phi, Gam], [K_x, np.zeros((1, 1))]])
        B = np.vstack([np.zeros((n, 2)), K_u])
        C = np.vstack([np.hstack([C_x, np.zeros((n, 1))]), np.hstack([K_x, np.zeros((1, 1))])])
        D = np.vstack([np.zeros((n, 2)), K_u])
    return DiscreteClosedLoop(
        _readonly(A), _readonly(B), _readonly(C), _readonly(D), w, d, t, ts, bool(delay)
    )


def discrete_closed_loop_poles(
    omega: float, dT: float, zmp_lag: float, Ts: float, *, delay: bool = False
) -> np.ndarray:
    """Poles of :func:`discrete_closed_loop` (complex, sorted by :func:`sort_poles`)."""
    return discrete_closed_loop(omega, dT, zmp_lag, Ts, delay=delay).poles()


def _bisect(stable_at: Any, lo: float, hi: float, *, log: bool, rel_tol: float) -> float:
    """Boundary between ``stable_at(lo) != stable_at(hi)``; returns the midpoint estimate."""
    s_lo = stable_at(lo)
    for _ in range(200):
        if (hi - lo) <= rel_tol * hi:
            break
        mid = math.sqrt(lo * hi) if (log and lo > 0.0) else 0.5 * (lo + hi)
        if stable_at(mid) == s_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def discrete_lag_limit(
    omega: float, dT: float, Ts: float, *, delay: bool = False, rel_tol: float = 1e-10
) -> float:
    """Largest ZMP lag T for which the sampled loop is stable (numerical).

    Scans T over :math:`(0, 2/\\omega]` on 64 points and bisects the first change from stable
    to unstable (spectral radius crossing 1). The continuous loop's limit is
    :math:`T < 1/\\omega` for every dT; to first order in the delay, a ZOH (:math:`T_s/2`)
    plus ``delay`` (:math:`T_s`) lowers it to :math:`1/\\omega - K\\tau` with
    :math:`K = b/(b-1)`.

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    dT : float
        CP arrival time [s], > 0.
    Ts : float
        Control period [s], > 0.
    delay : bool, optional
        One sample of computation delay.
    rel_tol : float, optional
        Relative width of the final bisection bracket.

    Returns
    -------
    float
        :math:`T_{max}` [s]: stable for :math:`0 \\le T < T_{max}`. 0.0 if the loop is
        unstable already without lag; ``inf`` if no instability was found up to
        :math:`2/\\omega`.
    """
    w, d, _ = _check_loop_params(omega, dT, 0.0)
    ts = check_positive(Ts, "Ts", "s")
    tol = check_positive(rel_tol, "rel_tol")

    def stable_at(t: float) -> bool:
        return discrete_closed_loop(w, d, t, ts, delay=delay).is_stable()

    if not stable_at(0.0):
        return 0.0
    grid = np.linspace(0.0, 2.0 / w, 65)[1:]
    prev = 0.0
    for t in grid:
        if not stable_at(float(t)):
            return float(_bisect(stable_at, prev, float(t), log=False, rel_tol=tol))
        prev = float(t)
    return math.inf


def discrete_dT_limit(
    omega: float,
    zmp_lag: float,
    Ts: float,
    *,
    delay: bool = False,
    dT_max: float | None = None,
    rel_tol: float = 1e-10,
) -> float:
    """Smallest dT above which the sampled loop is stable (numerical).

    Scans dT downwards on a log grid from ``dT_max`` (default :math:`5/\\omega`) to
    :math:`10^{-3} T_s` and bisects the first change from stable to unstable. The continuous
    loop with :math:`\\omega T < 1` is stable for every dT > 0 (limit 0); without lag the
    sampled limit is :func:`closed_form_discrete_dT_limit`.

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    zmp_lag : float
        ZMP lag T [s], >= 0.
    Ts : float
        Control period [s], > 0.
    delay : bool, optional
        One sample of computation delay.
    dT_max : float, optional
        Upper end of the search [s], default ``5/omega``.
    rel_tol : float, optional
        Relative width of the final bisection bracket.

    Returns
    -------
    float
        :math:`dT_{min}` [s]: stable for :math:`dT_{min} < dT \\le dT_{max}`. ``inf`` if the
        loop is unstable at ``dT_max``; 0.0 if it is stable down to :math:`10^{-3} T_s`.
    """
    w = check_positive(omega, "omega", "1/s")
    t = check_nonnegative(zmp_lag, "zmp_lag", "s")
    ts = check_positive(Ts, "Ts", "s")
    tol = check_positive(rel_tol, "rel_tol")
    hi = 5.0 / w if dT_max is None else check_positive(dT_max, "dT_max", "s")
    lo = max(1e-3 * ts, 2.0 * MIN_OMEGA_DT / w)

    def stable_at(d: float) -> bool:
        return discrete_closed_loop(w, d, t, ts, delay=delay).is_stable()

    if not stable_at(hi):
        return math.inf
    grid = np.geomspace(hi, lo, 97)[1:]
    prev = hi
    for d in grid:
        if not stable_at(float(d)):
            return float(_bisect(stable_at, float(d), prev, log=True, rel_tol=tol))
        prev = float(d)
    return 0.0


# --------------------------------------------------------------------------------------------
# loop margins
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LoopMargins:
    """Classical margins of the CP loop broken at the ZMP command.

    :math:`L(s) = -k_{cp} G_{\\xi_m p_d}(s)` in the negative-feedback convention of
    python-control (closed loop stable iff ``1 + L`` has no RHP zeros);
    analytically :math:`L(s) = K\\omega/((s-\\omega)(1+sT))`, :math:`K = b/(b-1)`. ``L`` has
    the open-loop RHP pole :math:`s = \\omega`, so the loop needs a minimum gain: the gain
    margin is a *lower* one (the gain may be scaled down by ``gain_margin_lower`` < 1).

    Attributes
    ----------
    omega, dT, zmp_lag : float
        Operating point [1/s], [s], [s].
    gain_margin_lower : float
        Largest phase-crossover gain margin below 1 (the loop goes unstable if the gain is
        multiplied by less than this) [-]. Analytically :math:`1/K = 1 - e^{-\\omega dT}` at
        :math:`w = 0`.
    gain_margin_upper : float
        Smallest phase-crossover gain margin above 1 [-]; ``math.inf`` if there is none (the
        phase of L never reaches -180 deg at a finite frequency > 0).
    phase_margin : float
        Phase margin [deg] (smallest over the gain crossovers); ``math.inf`` if |L| never
        crosses 1.
    phase_crossover : float or None
        Frequency of ``gain_margin_lower`` [rad/s] (0 for this loop); None if none.
    gain_crossover : float or None
        Frequency of ``phase_margin`` [rad/s]; None if |L| never crosses 1.
    stability_margin : float or None
        :math:`\\min_w |1 + L(jw)| = 1/\\|S\\|_\\infty` [-], from the H-infinity norm of the
        sensitivity :math:`S = 1/(1+L)`, capped by :math:`|1 + L|` on a frequency grid as a
        guard (None only in :func:`closed_form_margins` with lag).
    delay_margin : float
        Extra input delay the loop tolerates, ``phase_margin [rad] / gain_crossover`` [s];
        ``math.inf`` without a gain crossover.
    """

    omega: float
    dT: float
    zmp_lag: float
    gain_margin_lower: float
    gain_margin_upper: float
    phase_margin: float
    phase_crossover: float | None
    gain_crossover: float | None
    stability_margin: float | None
    delay_margin: float

    def to_dict(self) -> dict[str, float | str | None]:
        """JSON-safe dict (``inf`` encoded as the string ``"inf"``)."""
        out: dict[str, float | str | None] = {}
        for k, v in self.__dict__.items():
            out[k] = v if (v is None or math.isfinite(v)) else ("inf" if v > 0 else "-inf")
        return out


def _loop_transfer(w: float, d: float, t: float) -> control.StateSpace:
    A_p, B_p, C_m, _, k_cp, _ = _evaluate("open", w, d, t)
    return control.ss(A_p, B_p, -float(k_cp[0, 0]) * C_m, np.zeros((1, 1)))


def loop_margins(omega: float, dT: float, zmp_lag: float = 0.0) -> LoopMargins:
    """Gain, phase, stability and delay margins of the CP loop (python-control).

    The loop is broken at the ZMP command :math:`p_d`; :math:`L(s)` is built from the CasADi
    Jacobians (:func:`build_open_loop_matrices`) and analysed with
    ``control.stability_margins(L, returnall=True)``; the stability margin is
    :math:`1/\\|S\\|_\\infty` from ``control.system_norm``. No field is NaN: a missing
    crossover is ``None`` (frequency) or ``math.inf`` (margin); see :class:`LoopMargins`.

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    dT : float
        CP arrival time [s], > 0.
    zmp_lag : float, optional
        ZMP lag T [s], in :math:`[0, 1/\\omega)` (closed loop stable).

    Returns
    -------
    LoopMargins
    """
    w, d, t = _check_loop_params(omega, dT, zmp_lag)
    _check_lag_below_limit(w, t, zmp_lag, "the margins are undefined")
    L = _loop_transfer(w, d, t)
    gms, pms, _, wpcs, wgcs, _ = control.stability_margins(L, returnall=True)
    gms, pms = np.atleast_1d(gms).astype(float), np.atleast_1d(pms).astype(float)
    wpcs, wgcs = np.atleast_1d(wpcs).astype(float), np.atleast_1d(wgcs).astype(float)
    ok_g = np.isfinite(gms) & np.isfinite(wpcs)
    gms, wpcs = gms[ok_g], wpcs[ok_g]
    lower = gms < 1.0
    if np.any(lower):
        i = int(np.argmax(np.where(lower, gms, -np.inf)))
        gm_lower, w_pc = float(gms[i]), float(wpcs[i])
    else:
        gm_lower, w_pc = 0.0, None
    upper = gms > 1.0
    gm_upper = float(np.min(gms[upper])) if np.any(upper) else math.inf
    ok_p = np.isfinite(pms) & np.isfinite(wgcs)
    pms, wgcs = pms[ok_p], wgcs[ok_p]
    if pms.size:
        j = int(np.argmin(pms))
        pm, w_gc = float(pms[j]), float(wgcs[j])
        delay = math.radians(pm) / w_gc if w_gc > 0.0 else math.inf
    else:
        pm, w_gc, delay = math.inf, None, math.inf
    S = control.feedback(control.ss([], [], [], [[1.0]]), L)
    # tol 1e-8: with tol 1e-10 slycot's ab13dd returned ||S|| = 1 (wrong) at some points here
    s_norm = float(control.system_norm(S, p="inf", tol=1e-8))
    sm = 1.0 / s_norm if (math.isfinite(s_norm) and s_norm > 0.0) else 0.0
    # guard against such failures: |1 + L| on a frequency grid (incl. w = 0) bounds sm above
    freqs = np.concatenate([[0.0], np.geomspace(1e-3 * w, 1e4 * max(w, 1.0 / t if t else w), 2001)])
    resp = np.asarray(L(1j * freqs)).ravel()
    sm = min(sm, float(np.min(np.abs(1.0 + resp))), 1.0)
    return LoopMargins(w, d, t, gm_lower, gm_upper, pm, w_pc, w_gc, sm, delay)


def closed_form_margins(omega: float, dT: float, zmp_lag: float = 0.0) -> LoopMargins:
    """Margins of :math:`L(s) = K\\omega/((s-\\omega)(1+sT))` in closed form (own derivation).

    The phase :math:`-\\pi + \\arctan(w/\\omega) - \\arctan(wT)` lies above :math:`-\\pi` for
    all :math:`w > 0` when :math:`\\omega T < 1`, so the only phase crossover is :math:`w = 0`
    with :math:`|L| = K`: lower gain margin :math:`1/K`, no upper one. The gain crossover
    solves :math:`(w^2+\\omega^2)(1+w^2T^2) = K^2\\omega^2`:

    .. math::

        w_c^2 = \\frac{-(1+\\omega^2T^2) + \\sqrt{(1+\\omega^2T^2)^2 + 4T^2\\omega^2(K^2-1)}}
                      {2T^2}\\ (T>0), \\quad w_c^2 = \\omega^2(K^2-1)\\ (T=0), \\\\
        PM = \\arctan(w_c/\\omega) - \\arctan(w_c T).

    Without lag :math:`S = (s-\\omega)/(s+\\omega(K-1))`, so the stability margin is
    :math:`\\min(1, K-1)`; with lag it has no short closed form (``None``).
    """
    w, d, t = _check_loop_params(omega, dT, zmp_lag)
    _check_lag_below_limit(w, t, zmp_lag, "the margins are undefined")
    K = cp_gain(w, d)
    if t == 0.0:
        wc2 = w * w * (K * K - 1.0)
        sm: float | None = min(1.0, K - 1.0)
    else:
        q = 1.0 + (w * t) ** 2
        wc2 = (-q + math.sqrt(q * q + 4.0 * t * t * w * w * (K * K - 1.0))) / (2.0 * t * t)
        sm = None
    wc = math.sqrt(wc2)
    pm = math.degrees(math.atan(wc / w) - math.atan(wc * t))
    return LoopMargins(w, d, t, 1.0 / K, math.inf, pm, 0.0, wc, sm, math.radians(pm) / wc)

