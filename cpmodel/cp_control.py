r"""The Capture Point control law and its two schedules, CPS and CPT (paper Sec. III-A, III-C).

Control law (12), with :math:`b = e^{\omega\,dT}`:

.. math::

    p_d = \frac{\xi_d - e^{\omega dT}\xi}{1 - e^{\omega dT}}
        = \frac{1}{1-b}\,\xi_d - \frac{b}{1-b}\,\xi

It is the constant ZMP that moves the CP from :math:`\xi` to :math:`\xi_d` in exactly
:math:`dT` under the LIP dynamics (13). The same expression with :math:`\xi = \xi_o`,
:math:`\xi_d = \xi_{eos}` and :math:`dT = t_{step}` gives the ideal constant ZMP of a step
(:func:`build_ideal_zmp`).

CP end-of-step control (CPS, III-C.1): :math:`\xi_d = \xi_{eos}` of the current phase and
:math:`dT(\tau) = \max(t_{phase} - \tau,\ dT_{min})`, a saw tooth that restarts at every phase
(:func:`build_cps_dT`).

CP tracking control (CPT, III-C.2): constant :math:`dT` and
:math:`\xi_d(t) = \xi_{ref}(t + dT)`; the reference itself comes from the gait plan
(:mod:`cpmodel.gait`).
"""

from __future__ import annotations

from enum import IntEnum
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from cpmodel._validation import check_points, check_positive
from cpmodel.errors import InvalidParameterError

__all__ = [
    "ControlMode",
    "CptReference",
    "build_cp_control_law",
    "build_cps_dT",
    "build_ideal_zmp",
    "control_mode",
    "cp_control_law",
    "cp_gain",
    "cpt_reference_option",
    "ideal_zmp",
]


class ControlMode(IntEnum):
    """Which CP controller runs (the FMU parameter ``mode``)."""

    CPT = 0  #: CP tracking control, constant dT, xi_d = xi_ref(t + dT)
    CPS = 1  #: CP end-of-step control, saw-tooth dT, xi_d = xi_eos


class CptReference(IntEnum):
    """How CPT picks :math:`\\xi_{ref}(t + dT)` when ``t + dT`` lies past the current phase.

    ``NEXT_PHASE`` (default) takes the ideal CP of the plan at ``t + dT`` (in the next phase):
    the CP is steered towards where the reference really will be, so the ZMP leaves the ideal
    constant value in the last ``dT`` of each phase and starts moving towards the next one.
    ``EXTRAPOLATE`` continues the current phase's exponential (13) past its end: with the
    ideal LIP the commanded ZMP then equals the plan's ideal ZMP exactly (piecewise constant),
    which is the paper's claim for eq. (12).
    """

    NEXT_PHASE = 0
    EXTRAPOLATE = 1


def _enum_option(value: object, enum: type[IntEnum], name: str, allowed: str) -> int:
    """``value`` as an ``enum`` value: a member, an int or an integral float, else raise."""
    if isinstance(value, enum):
        return int(value)
    integral = isinstance(value, int | np.integer) or (
        isinstance(value, float | np.floating) and float(value).is_integer()
    )
    if isinstance(value, bool) or not integral:
        raise InvalidParameterError(name, value, allowed)
    if int(value) not in {int(m) for m in enum}:
        raise InvalidParameterError(name, value, allowed)
    return int(value)


def control_mode(value: object) -> ControlMode:
    """Validate the ``mode`` option: a :class:`ControlMode`, 0 (CPT) or 1 (CPS)."""
    return ControlMode(_enum_option(value, ControlMode, "mode", "0 (CPT) or 1 (CPS)"))


def cpt_reference_option(value: object) -> CptReference:
    """Validate the ``cpt_reference`` option: a :class:`CptReference`, 0 or 1."""
    allowed = "0 (next phase) or 1 (extrapolate)"
    return CptReference(_enum_option(value, CptReference, "cpt_reference", allowed))


def _sym(name: str, n: int = 1) -> ca.SX:
    return ca.SX.sym(name, n)


def _law(cp: ca.SX, cp_desired: ca.SX, w: ca.SX, dT: ca.SX) -> ca.SX:
    # (xi_d - b xi) / (1 - b) = xi + (xi_d - xi) / (1 - b) with 1 - b = -expm1(w dT): no
    # inf/inf = NaN when b overflows (w dT > 709.78), no cancellation in 1 - b for small dT
    return cp - (cp_desired - cp) / ca.expm1(w * dT)


@cache
def build_cp_control_law() -> ca.Function:
    """Eq. (12), 2-D: ``(cp, cp_desired, omega, dT) -> (zmp_desired)``."""
    cp, cpd, w, dT = _sym("cp", 2), _sym("cp_desired", 2), _sym("omega"), _sym("dT")
    return ca.Function(
        "cp_control_law",
        [cp, cpd, w, dT],
        [_law(cp, cpd, w, dT)],
        ["cp", "cp_desired", "omega", "dT"],
        ["zmp_desired"],
    )


@cache
def build_ideal_zmp() -> ca.Function:
    """Ideal constant ZMP of a phase: eq. (12) with ``(cp_start, cp_end, duration)``."""
    c0, c1, w, T = _sym("cp_start", 2), _sym("cp_end", 2), _sym("omega"), _sym("duration")
    return ca.Function(
        "ideal_zmp",
        [c0, c1, w, T],
        [_law(c0, c1, w, T)],
        ["cp_start", "cp_end", "omega", "duration"],
        ["zmp"],
    )


@cache
def build_cps_dT() -> ca.Function:
    """CPS schedule: ``(time_in_phase, phase_duration, dT_min) -> (dT)``.

    :math:`dT = \\max(t_{phase} - \\tau, dT_{min})` (slope -1, saturated below).
    """
    tau, T, dT_min = _sym("time_in_phase"), _sym("phase_duration"), _sym("dT_min")
    return ca.Function(
        "cps_dT",
        [tau, T, dT_min],
        [ca.fmax(T - tau, dT_min)],
        ["time_in_phase", "phase_duration", "dT_min"],
        ["dT"],
    )


def cp_gain(omega: float, dT: float) -> float:
    r"""Feedback gain of eq. (12) written as :math:`p = \xi_d' + K(\xi - \xi_d')` form.

    :math:`K = b/(b-1) = 1/(1 - e^{-\omega dT})`.
    """
    w = check_positive(omega, "omega", "1/s")
    d = check_positive(dT, "dT", "s")
    return float(1.0 / -np.expm1(-w * d))


def cp_control_law(
    cp: np.ndarray, cp_desired: np.ndarray, omega: float, dT: float
) -> np.ndarray:
    """Desired ZMP from the CP control law (eq. 12).

    Parameters
    ----------
    cp : array_like, shape (2,) or (N, 2)
        Current (measured) capture point :math:`\\xi` [m].
    cp_desired : array_like, same shape
        Desired capture point :math:`\\xi_d` [m].
    omega : float
        LIP natural frequency [1/s], > 0.
    dT : float
        Desired time until the CP arrives at ``cp_desired`` [s], > 0.

    Returns
    -------
    ndarray, same shape as ``cp``
        Desired ZMP :math:`p_d` [m].
    """
    return _evaluate_law(
        build_cp_control_law(), (cp, cp_desired, omega, dT), ("cp", "cp_desired", "omega", "dT")
    )


def ideal_zmp(
    cp_start: np.ndarray, cp_end: np.ndarray, omega: float, duration: float
) -> np.ndarray:
    """Constant ZMP that moves the CP from ``cp_start`` to ``cp_end`` in ``duration`` (eq. 12)."""
    return _evaluate_law(
        build_ideal_zmp(),
        (cp_start, cp_end, omega, duration),
        ("cp_start", "cp_end", "omega", "duration"),
    )


def _evaluate_law(
    f: ca.Function, args: tuple[Any, Any, Any, Any], names: tuple[str, str, str, str]
) -> np.ndarray:
    """Validate ``(cp, cp_desired, omega, dT)``-like arguments under their own names; evaluate."""
    c, single = check_points(args[0], names[0])
    d, _ = check_points(args[1], names[1])
    if d.shape != c.shape:
        if d.shape[0] != 1:
            raise InvalidParameterError(names[1], args[1], f"an array of shape (2,) or {c.shape}")
        d = np.broadcast_to(d, c.shape)
    w = check_positive(args[2], names[2], "1/s")
    t = check_positive(args[3], names[3], "s")
    out = np.array(f(ca.DM(c.T), ca.DM(np.ascontiguousarray(d).T), w, t)).T
    return out[0] if single else out
