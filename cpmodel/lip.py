r"""The Linear Inverted Pendulum (LIP) and its Capture Point dynamics (paper Sec. II).

All builders return named CasADi ``Function`` objects (named inputs and outputs, callable by
keyword). The 2-D forms apply the 1-D equations to x and y independently (Sec. III-B).

.. math::

    \omega &= \sqrt{g / z_c}                                                   \\
    \ddot x_c &= \omega^2 (x_c - p_x)                                   && (2)  \\
    \dot\sigma &= \begin{bmatrix}0&1\\ \omega^2&0\end{bmatrix}\sigma
                 + \begin{bmatrix}0\\ -\omega^2\end{bmatrix} p_x          && (3)  \\
    \sigma(t) &= \begin{bmatrix}\cosh\omega t & \sinh(\omega t)/\omega \\
                 \omega\sinh\omega t & \cosh\omega t\end{bmatrix}\sigma_o
                 + \begin{bmatrix}1-\cosh\omega t\\ -\omega\sinh\omega t\end{bmatrix}p_x && (4)\\
    \xi &= x_c + \dot x_c / \omega                                       && (7)  \\
    \dot x_c &= -\omega (x_c - \xi)                                      && (8), (14) \\
    \dot \xi &= \omega (\xi - p)                                         && (9)  \\
    \dot\theta &= \begin{bmatrix}-\omega&\omega\\0&\omega\end{bmatrix}\theta
                 + \begin{bmatrix}0\\-\omega\end{bmatrix}p,\ \theta=[x_c,\xi]^T && (10) \\
    \xi(t) &= p + e^{\omega t}(\xi_o - p)                                && (11), (13)
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np

from cpmodel._validation import check_finite, check_points, check_positive
from cpmodel.errors import InvalidParameterError

__all__ = [
    "GRAVITY",
    "build_capture_point",
    "build_com_dynamics",
    "build_cp_dynamics",
    "build_cp_solution",
    "build_lip_dynamics",
    "build_lip_solution",
    "build_theta_dynamics",
    "capture_point",
    "cp_solution",
    "lip_solution",
    "omega",
]

GRAVITY = 9.81  # [m/s^2]


def omega(com_height: float, gravity: float = GRAVITY) -> float:
    r"""LIP natural frequency :math:`\omega = \sqrt{g / z_c}`.

    Parameters
    ----------
    com_height : float
        Constant COM height :math:`z_c` [m], > 0.
    gravity : float, optional
        Gravitational acceleration [m/s^2], > 0.

    Returns
    -------
    float
        :math:`\omega` [1/s].
    """
    z_c = check_positive(com_height, "com_height", "m")
    g = check_positive(gravity, "gravity", "m/s^2")
    return float(np.sqrt(g / z_c))


def _sym(name: str, n: int = 1) -> ca.SX:
    return ca.SX.sym(name, n)


@cache
def build_lip_dynamics() -> ca.Function:
    """Eq. (2)/(3), 2-D: ``(com, com_vel, zmp, omega) -> (com_acc)``."""
    com, vel, zmp, w = _sym("com", 2), _sym("com_vel", 2), _sym("zmp", 2), _sym("omega")
    acc = w**2 * (com - zmp)
    return ca.Function(
        "lip_dynamics",
        [com, vel, zmp, w],
        [vel, acc],
        ["com", "com_vel", "zmp", "omega"],
        ["com_vel_dot", "com_acc"],
    )


@cache
def build_lip_solution() -> ca.Function:
    """Eq. (4), 2-D: ``(com0, com_vel0, zmp, omega, t) -> (com, com_vel)`` for constant ZMP."""
    com0, vel0, zmp = _sym("com0", 2), _sym("com_vel0", 2), _sym("zmp", 2)
    w, t = _sym("omega"), _sym("t")
    ch, sh = ca.cosh(w * t), ca.sinh(w * t)
    # eq. (4) regrouped around the ZMP: exact at the equilibrium com0 = zmp, vel0 = 0 (the
    # printed form cancels (1 - cosh) zmp against cosh com0 for large omega t)
    com = zmp + ch * (com0 - zmp) + sh / w * vel0
    vel = w * sh * (com0 - zmp) + ch * vel0
    return ca.Function(
        "lip_solution",
        [com0, vel0, zmp, w, t],
        [com, vel],
        ["com0", "com_vel0", "zmp", "omega", "t"],
        ["com", "com_vel"],
    )


@cache
def build_capture_point() -> ca.Function:
    """Eq. (7), 2-D: ``(com, com_vel, omega) -> (cp)``."""
    com, vel, w = _sym("com", 2), _sym("com_vel", 2), _sym("omega")
    return ca.Function(
        "capture_point", [com, vel, w], [com + vel / w], ["com", "com_vel", "omega"], ["cp"]
    )


@cache
def build_com_dynamics() -> ca.Function:
    """Eq. (8)/(14), 2-D: ``(com, cp, omega) -> (com_vel)``."""
    com, cp, w = _sym("com", 2), _sym("cp", 2), _sym("omega")
    return ca.Function(
        "com_dynamics", [com, cp, w], [-w * (com - cp)], ["com", "cp", "omega"], ["com_vel"]
    )


@cache
def build_cp_dynamics() -> ca.Function:
    """Eq. (9), 2-D: ``(cp, zmp, omega) -> (cp_vel)``."""
    cp, zmp, w = _sym("cp", 2), _sym("zmp", 2), _sym("omega")
    return ca.Function(
        "cp_dynamics", [cp, zmp, w], [w * (cp - zmp)], ["cp", "zmp", "omega"], ["cp_vel"]
    )


@cache
def build_theta_dynamics() -> ca.Function:
    r"""Eq. (10), 1-D: ``(theta=[x_c, xi], zmp, omega) -> (theta_dot)``."""
    theta, zmp, w = _sym("theta", 2), _sym("zmp"), _sym("omega")
    a = ca.vertcat(ca.horzcat(-w, w), ca.horzcat(0, w))
    bvec = ca.vertcat(0, -w)
    return ca.Function(
        "theta_dynamics",
        [theta, zmp, w],
        [ca.mtimes(a, theta) + bvec * zmp],
        ["theta", "zmp", "omega"],
        ["theta_dot"],
    )


@cache
def build_cp_solution() -> ca.Function:
    """Eq. (11)/(13), 2-D: ``(cp0, zmp, omega, t) -> (cp)`` for constant ZMP."""
    cp0, zmp, w, t = _sym("cp0", 2), _sym("zmp", 2), _sym("omega"), _sym("t")
    return ca.Function(
        "cp_solution",
        [cp0, zmp, w, t],
        [zmp + ca.exp(w * t) * (cp0 - zmp)],
        ["cp0", "zmp", "omega", "t"],
        ["cp"],
    )


_MAX_EXP_ARG = 700.0  # exp, cosh and sinh overflow float64 beyond 709.78


def _as_columns(points: np.ndarray) -> ca.DM:
    return ca.DM(points.T)


def _like(arr: np.ndarray, shape: tuple[int, ...], name: str, value: object) -> np.ndarray:
    """``arr`` of shape (N', 2) matched to ``shape`` (N, 2): equal, or one row broadcast."""
    if arr.shape == shape:
        return arr
    if arr.shape[0] == 1:
        return np.broadcast_to(arr, shape)
    raise InvalidParameterError(name, value, f"an array of shape (2,) or {shape}")


def _check_time(t: float, w: float) -> float:
    tt = check_finite(t, "t")
    if w * abs(tt) > _MAX_EXP_ARG:
        raise InvalidParameterError(
            "t", t, f"|t| <= {_MAX_EXP_ARG / w:.6g} s", f"omega * |t| <= {_MAX_EXP_ARG:g}"
        )
    return tt


def capture_point(com: np.ndarray, com_vel: np.ndarray, omega: float) -> np.ndarray:
    """Capture point (eq. 7) of one or many COM states.

    Parameters
    ----------
    com : array_like, shape (2,) or (N, 2)
        COM position [m].
    com_vel : array_like, same shape as ``com``
        COM velocity [m/s].
    omega : float
        LIP natural frequency [1/s], > 0.

    Returns
    -------
    ndarray, same shape as ``com``
        Capture point [m].
    """
    c, single = check_points(com, "com")
    v, _ = check_points(com_vel, "com_vel")
    if c.shape != v.shape:
        raise InvalidParameterError("com_vel", com_vel, f"an array of the shape of com {c.shape}")
    w = check_positive(omega, "omega", "1/s")
    out = np.array(build_capture_point()(_as_columns(c), _as_columns(v), w)).T
    return out[0] if single else out


def cp_solution(cp0: np.ndarray, zmp: np.ndarray, omega: float, t: float) -> np.ndarray:
    """CP after time ``t`` under a constant ZMP (eq. 13). Shapes as :func:`capture_point`."""
    c, single = check_points(cp0, "cp0")
    p, _ = check_points(zmp, "zmp")
    p = _like(p, c.shape, "zmp", zmp)
    w = check_positive(omega, "omega", "1/s")
    tt = _check_time(t, w)
    out = np.array(build_cp_solution()(_as_columns(c), _as_columns(p), w, tt)).T
    return out[0] if single else out


def lip_solution(
    com0: np.ndarray, com_vel0: np.ndarray, zmp: np.ndarray, omega: float, t: float
) -> tuple[np.ndarray, np.ndarray]:
    """COM position and velocity after time ``t`` under a constant ZMP (eq. 4), 2-D."""
    c, single = check_points(com0, "com0")
    v, _ = check_points(com_vel0, "com_vel0")
    p, _ = check_points(zmp, "zmp")
    v = _like(v, c.shape, "com_vel0", com_vel0)
    p = _like(p, c.shape, "zmp", zmp)
    w = check_positive(omega, "omega", "1/s")
    tt = _check_time(t, w)
    com, vel = build_lip_solution()(_as_columns(c), _as_columns(v), _as_columns(p), w, tt)
    com, vel = np.array(com).T, np.array(vel).T
    return (com[0], vel[0]) if single else (com, vel)
