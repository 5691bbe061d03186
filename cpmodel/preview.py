r"""Preview-control baseline of the paper's benchmark (Sec. V): Kajita 2003 + a ZMP/COM stabiliser.

The paper compares its CP controllers with "a conventional preview controller [2] as pattern
generator, and the underlying ZMP controller is the same as in [5]". This module provides both
parts: the pattern generator of Kajita et al. 2003 ("Biped walking pattern generation by using
preview control of zero-moment point", ref. [2]) and a ZMP/COM state-feedback stabiliser in the
role of the ZMP controller of Choi et al. (ref. [5]).

1. Pattern generator (Kajita 2003)
----------------------------------
Cart-table model per axis, state :math:`x = [c, \dot c, \ddot c]^T` (COM position, velocity,
acceleration), input the COM jerk :math:`u`, held constant over each sample :math:`dt`
(5 ms by default), output the cart-table ZMP:

.. math::

    x_{k+1} &= A x_k + B u_k,\quad
    A = \begin{bmatrix}1 & dt & dt^2/2\\ 0 & 1 & dt\\ 0 & 0 & 1\end{bmatrix},\quad
    B = \begin{bmatrix}dt^3/6\\ dt^2/2\\ dt\end{bmatrix}                          \\
    p_k &= C x_k,\quad C = [1,\ 0,\ -z_c/g]

(the continuous form :math:`p = c - (z_c/g)\,\ddot c` is the LIP eq. (2) solved for the ZMP).
With the tracking error :math:`e_k = p_k - p^{ref}_k` and the increments
:math:`\Delta x_k = x_k - x_{k-1}`, :math:`\Delta u_k = u_k - u_{k-1}`, the cost

.. math::

    J = \sum_k Q_e e_k^2 + \Delta x_k^T Q_x \Delta x_k + R\,\Delta u_k^2

is minimised on the integral-augmented (Katayama) system with state
:math:`\tilde x_k = [e_k;\ \Delta x_k]`:

.. math::

    \tilde x_{k+1} = \tilde A \tilde x_k + \tilde B \Delta u_k - \tilde I\,\Delta p^{ref}_{k+1},
    \quad \tilde A = \begin{bmatrix}1 & CA\\ 0 & A\end{bmatrix},\
    \tilde B = \begin{bmatrix}CB\\ B\end{bmatrix},\
    \tilde I = \begin{bmatrix}1\\ 0\end{bmatrix}.

The generated SDA doubling of :func:`cpmodel.preview_system.build_preview_gains` (the
solver of every preview path, the native FMU's too; checked against python-control's
``control.dlqr`` in ``tests/test_native_preview.py``) gives the Riccati solution
:math:`\tilde P` and :math:`K = (R + \tilde B^T\tilde P\tilde B)^{-1}\tilde B^T\tilde P\tilde A
= [G_i,\ G_x]` (the first column of :math:`\tilde A` is :math:`\tilde I`, the others
:math:`\tilde F = [CA; A]`). The preview gains follow Kajita's recursion with the closed-loop
matrix :math:`\tilde A_c = \tilde A - \tilde B K`:

.. math::

    G_d(1) &= -G_i,\qquad \tilde X(1) = -\tilde A_c^T \tilde P \tilde I,            \\
    G_d(j) &= (R + \tilde B^T\tilde P\tilde B)^{-1}\tilde B^T \tilde X(j-1),\quad
    \tilde X(j) = \tilde A_c^T \tilde X(j-1),\qquad j = 2..N.

**Sign convention (used everywhere in this module).** All of :math:`G_d` is negative
(:math:`G_d(1) = -G_i < 0`) and the law *subtracts* every term:

.. math::

    u_k = u_{off} - G_i \sum_{i=0}^{k} e_i - G_x x_k - \sum_{j=1}^{N} G_d(j)\, p^{ref}_{k+j}.

Flipping only :math:`G_d(1)` to :math:`+G_i` (a mix of the two conventions found in open
implementations) overshoots a 0.1 m ZMP step by 38 %; this convention gives 3.2 %.

This absolute law is the running sum of the optimal incremental law
:math:`\Delta u_k = -K\tilde x_k - \sum_j G_d(j)\,\Delta p^{ref}_{k+j}` (so :math:`G_d(j)` is
exactly the gain of the previewed reference *increment* :math:`j` samples ahead). Summing from
a start at rest (:math:`u_{-1} = 0`, :math:`x_{-1} = x_0 = [c_0, 0, 0]^T`) leaves the constant

.. math::

    u_{off} = G_x x_0 + \sum_{j=1}^{N} G_d(j)\, p^{ref}_{j-1},

which makes the pattern the LQ-optimal motion *from rest* even when a ZMP step already lies
inside the first preview window, and makes the law translation invariant (a robot at rest on
a constant reference stays at rest wherever it stands). With :math:`p^{ref} \equiv 0` in the
first window and :math:`c_0 = 0` it is zero, the usual textbook start.

Between the 5 ms samples the COM pattern is the exact cart-table solution for the held jerk
(piecewise cubic in time, :math:`C^2`-continuous), evaluated at any instant
:math:`t = t_k + \tau`, :math:`0 \le \tau < dt`:

.. math::

    c(t) = c_k + \dot c_k\tau + \ddot c_k\tau^2/2 + u_k\tau^3/6,\quad
    \dot c(t) = \dot c_k + \ddot c_k\tau + u_k\tau^2/2,\quad
    p(t) = c(t) - (z_c/g)(\ddot c_k + u_k\tau),

so a 1 ms control loop (:math:`T_s = 0.001` s) reads a continuous pattern that equals the
5 ms samples exactly at the sample instants.

These equations (the cart-table model, the augmented system, one sample, the solution between
samples, the stabiliser below) are written once, as CasADi Functions, in
:mod:`cpmodel.preview_system`; this module evaluates them through buffers, the native FMU
runs the C generated from them. Only the DARE has two solvers: python-control here, a
generated fixed-iteration doubling algorithm in the FMU (compared in the tests).

2. ZMP/COM stabiliser (role of Choi et al. [5])
-----------------------------------------------
The plant's input is the ZMP (LIP eq. (2), :math:`\ddot c = \omega^2 (c - p)`, optionally
with the first-order ZMP lag of eq. (24), :math:`T\dot p = p_{cmd} - p`). Around the pattern
:math:`(c_{ref}, \dot c_{ref}, p_{ref})` -- which satisfies
:math:`\ddot c_{ref} = \omega^2 (c_{ref} - p_{ref})` because :math:`p_{ref}` is the
cart-table ZMP of the pattern -- the stabiliser commands

.. math::

    p_{cmd} = p_{ref} + K_x\,(c_m - c_{ref}) + K_v\,(\dot c_m - \dot c_{ref})

with the measured COM state :math:`(c_m, \dot c_m)`. The COM error :math:`\tilde c` then obeys
:math:`\ddot{\tilde c} = -\omega^2 K_v \dot{\tilde c} - \omega^2 (K_x - 1)\tilde c`, so poles
:math:`\lambda_{1,2}` (real and negative, or a conjugate pair) are placed by

.. math::

    K_v = -(\lambda_1 + \lambda_2)/\omega^2,\qquad K_x = 1 + \lambda_1\lambda_2/\omega^2.

The default places both at :math:`-2\omega` (:math:`K_x = 5`, :math:`K_v = 4/\omega`). With the
ZMP lag the characteristic polynomial is
:math:`T s^3 + s^2 + \omega^2 (K_v - T) s + \omega^2 (K_x - 1)`, stable (Routh) iff
:math:`K_x > 1` and :math:`T < K_v / K_x` (0.8/ω ≈ 0.23 s for the default at
:math:`z_c = 0.8` m, far above the 0.05 s of the benchmark).

*Two competing goals.* As in [5], the ZMP error and the COM error compete: the deviation of
the commanded ZMP from the pattern, :math:`p_{cmd} - p_{ref}`, is the price paid to remove COM
error (:math:`K_x` metres of ZMP per metre of COM error, :math:`K_v` seconds per m/s). Faster
poles remove COM errors and pushes faster but move the ZMP further from the pattern (and into
the support-polygon clipping the simulation applies); :meth:`ZmpComStabilizer.from_lqr` makes
the trade explicit by minimising
:math:`\int q_c \tilde c^2 + q_v \dot{\tilde c}^2 + (p_{cmd} - p_{ref})^2\,dt`.
The CP law (12) with a constant reference is the special case with poles
:math:`\{-\omega,\ -(K-1)\omega\}`, :math:`K = 1/(1 - e^{-\omega dT})`: its COM error
converges at the natural rate :math:`\omega` while this law acts on both modes. A constant
COM measurement bias :math:`\Delta c` (eq. (16)) leaves a true COM offset
:math:`-K_x \Delta c / (K_x - 1)`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

import casadi as ca
import control
import numpy as np

from cpmodel._validation import (
    check_finite,
    check_in_range,
    check_positive,
    check_positive_int,
)
from cpmodel.errors import InvalidParameterError
from cpmodel.fast import BufferedFunction
from cpmodel.lip import GRAVITY, build_lip_dynamics
from cpmodel.plant import build_zmp_lag_dynamics
from cpmodel.preview_system import (
    DEFAULT_POLE_FACTOR,
    DEFAULT_WEIGHTS,
    GRID_TOL,
    PATTERN_DT,
    RICCATI_RESIDUAL_MAX,
    build_augmented_system,
    build_cart_table,
    build_pattern_point,
    build_pole_placement,
    build_preview_control,
    build_preview_gains,
    build_preview_pattern_advance,
    build_preview_pattern_init,
    build_preview_reference,
    build_preview_sample,
    build_preview_stabilizer,
)

__all__ = [
    "DEFAULT_POLE_FACTOR",
    "DEFAULT_WEIGHTS",
    "PATTERN_DT",
    "PatternResult",
    "PreviewGains",
    "PreviewPatternGenerator",
    "PreviewState",
    "ZmpComStabilizer",
    "build_cart_table",
    "build_pole_placement",
    "build_preview_control",
    "build_preview_stabilizer",
    "cart_table_matrices",
    "compute_preview_gains",
]

#: Tolerance [in samples] when mapping a time onto the 5 ms sample grid, so that e.g.
#: ``0.8 / 0.005 = 159.99999999999997`` counts as sample 160.
_GRID_TOL = GRID_TOL


def _readonly(arr: np.ndarray, dtype: type = float) -> np.ndarray:
    out = np.array(arr, dtype=dtype)
    out.setflags(write=False)
    return out


# ---------------------------------------------------------------------------------------------
# Gains
# ---------------------------------------------------------------------------------------------


def cart_table_matrices(
    com_height: float, gravity: float = GRAVITY, dt: float = PATTERN_DT
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete cart-table model (Kajita 2003) with the jerk held over ``dt``.

    :func:`build_cart_table`, evaluated.

    Parameters
    ----------
    com_height : float
        Constant COM height :math:`z_c` [m], > 0.
    gravity : float, optional
        Gravitational acceleration [m/s^2], > 0.
    dt : float, optional
        Sample time of the cart-table model [s], > 0.

    Returns
    -------
    A : ndarray, shape (3, 3)
        State transition of ``[c, c_dot, c_ddot]``.
    B : ndarray, shape (3,)
        Jerk input vector ``[dt^3/6, dt^2/2, dt]``.
    C : ndarray, shape (3,)
        ZMP output row ``[1, 0, -z_c/g]``.
    """
    z_c = check_positive(com_height, "com_height", "m")
    g = check_positive(gravity, "gravity", "m/s^2")
    h = check_positive(dt, "dt", "s")
    A, B, C = (np.array(m) for m in build_cart_table()(z_c, g, h))
    return A, B.ravel(), C.ravel()


@dataclass(frozen=True, eq=False)
class PreviewGains:
    r"""Gains of Kajita's preview controller (integral-augmented LQR with preview).

    Sign convention: :math:`u_k = u_{off} - G_i\sum_{i\le k} e_i - G_x x_k -
    \sum_{j=1}^{N} G_d(j)\,p^{ref}_{k+j}` with all of ``Gd`` negative (``Gd[0] == -Gi``).
    Arrays are read-only.

    Attributes
    ----------
    com_height, gravity : float
        :math:`z_c` [m] and :math:`g` [m/s^2] of the cart-table model.
    dt : float
        Sample time [s].
    horizon : float
        Preview horizon as requested [s]; ``n_preview = round(horizon / dt)`` samples are used.
    Qe, Qx, R : float
        Weights of the error, of the state increments (``Qx * I_3``) and of the jerk increment.
    Gi : float
        Integral gain [m/s^3 per m·sample].
    Gx : ndarray, shape (3,)
        State gains on ``[c, c_dot, c_ddot]``.
    Gd : ndarray, shape (N,)
        Preview gains; ``Gd[j-1]`` multiplies :math:`p^{ref}_{k+j}`.
    A, B, C : ndarray
        Discrete cart-table matrices (see :func:`cart_table_matrices`).
    riccati : ndarray, shape (4, 4)
        Stabilising DARE solution :math:`\tilde P` of the augmented system.
    closed_loop_poles : ndarray, shape (4,)
        Eigenvalues of :math:`\tilde A - \tilde B K` (complex; all inside the unit circle).
    """

    com_height: float
    gravity: float
    dt: float
    horizon: float
    Qe: float
    Qx: float
    R: float
    Gi: float
    Gx: np.ndarray
    Gd: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    riccati: np.ndarray
    closed_loop_poles: np.ndarray

    @property
    def n_preview(self) -> int:
        """Number of preview samples N."""
        return int(self.Gd.shape[0])

    def augmented_system(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""The integral-augmented system :math:`(\tilde A, \tilde B, \tilde Q)` the DARE solves."""
        return _augmented(self.com_height, self.gravity, self.dt, self.Qe, self.Qx)


def _augmented(
    com_height: float, gravity: float, dt: float, Qe: float, Qx: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    At, Bt, Qt = build_augmented_system()(com_height, gravity, dt, Qe, Qx)
    return np.array(At), np.array(Bt), np.array(Qt)


def compute_preview_gains(
    com_height: float,
    gravity: float = GRAVITY,
    dt: float = PATTERN_DT,
    horizon: float = 1.6,
    Qe: float = DEFAULT_WEIGHTS[0],
    Qx: float = DEFAULT_WEIGHTS[1],
    R: float = DEFAULT_WEIGHTS[2],
) -> PreviewGains:
    r"""Kajita 2003 preview gains: the generated DARE solution (SDA) and Kajita's recursion.

    Parameters
    ----------
    com_height : float
        COM height :math:`z_c` [m], > 0.
    gravity : float, optional
        Gravitational acceleration [m/s^2], > 0.
    dt : float, optional
        Sample time of the cart-table model [s], > 0 (Kajita: 5 ms).
    horizon : float, optional
        Preview horizon [s], >= ``dt`` (paper: 1.6 s); ``N = round(horizon / dt)``.
    Qe : float, optional
        Weight of the ZMP tracking error, > 0 (the integral mode must be detectable).
    Qx : float, optional
        Weight of the state increments (times the identity), >= 0.
    R : float, optional
        Weight of the jerk increment, > 0.

    Returns
    -------
    PreviewGains
        With the defaults and :math:`z_c = 0.814` m: ``Gi ≈ 618.7``,
        ``Gx ≈ [72719, 21550, 177]``.

    Raises
    ------
    InvalidParameterError
        If a parameter is out of range or the DARE has no stabilising solution.
    """
    z_c = check_positive(com_height, "com_height", "m")
    g = check_positive(gravity, "gravity", "m/s^2")
    h = check_positive(dt, "dt", "s")
    hor = check_finite(horizon, "horizon")
    if not hor >= h:
        raise InvalidParameterError("horizon", horizon, f">= dt = {h:g} s")
    n = round(hor / h)
    if n > 100_000:
        raise InvalidParameterError("horizon", horizon, "at most 100000 samples of dt")
    qe = check_positive(Qe, "Qe")
    qx = check_in_range(Qx, "Qx", 0.0, math.inf)
    r = check_positive(R, "R")
    return _compute_gains(z_c, g, h, hor, n, qe, qx, r)


@cache
def _compute_gains(
    z_c: float, g: float, dt: float, horizon: float, n: int, Qe: float, Qx: float, R: float
) -> PreviewGains:
    A, B, C = cart_table_matrices(z_c, g, dt)
    At, Bt, _ = _augmented(z_c, g, dt, Qe, Qx)
    # the one gain computation of every preview path: the generated SDA solution of the DARE
    # and Kajita's recursion (build_preview_gains; the native FMU runs its C), so in process,
    # pythonfmu and native share the gains to round-off on any machine (no LAPACK in them);
    # python-control's dlqr is the independent check (tests/test_native_preview.py)
    Gi_dm, Gx_dm, Gd_dm, P_dm, res_dm = build_preview_gains(n)(z_c, g, dt, n, Qe, Qx, R)
    P = np.array(P_dm, dtype=float)
    residual = float(res_dm)
    Gi = float(Gi_dm)
    Gx = np.array(Gx_dm, dtype=float).ravel()
    Gd = np.array(Gd_dm, dtype=float).ravel()
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Gd)) and np.isfinite(Gi)
            and residual <= RICCATI_RESIDUAL_MAX):  # fmt: skip
        raise InvalidParameterError(
            "R", R, "a weight for which the DARE has a stabilising solution",
            f"the relative Riccati residual of the solution is {residual:.3g} "
            f"(at most {RICCATI_RESIDUAL_MAX:g})",
        )
    K = np.concatenate([[Gi], Gx]).reshape(1, 4)
    poles = np.linalg.eigvals(At - Bt @ K)
    if not np.max(np.abs(poles)) < 1.0:
        raise InvalidParameterError(
            "R", R, "a weight for which the DARE has a stabilising solution"
        )
    return PreviewGains(
        com_height=z_c,
        gravity=g,
        dt=dt,
        horizon=horizon,
        Qe=Qe,
        Qx=Qx,
        R=R,
        Gi=Gi,
        Gx=_readonly(Gx),
        Gd=_readonly(Gd),
        A=_readonly(A),
        B=_readonly(B),
        C=_readonly(C),
        riccati=_readonly(P),
        closed_loop_poles=_readonly(poles, complex),
    )


# ---------------------------------------------------------------------------------------------
# Pattern generator
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PreviewState:
    r"""Internal state of a :class:`PreviewPatternGenerator` (for save/restore, FMU rollback).

    Attributes
    ----------
    sample : int
        Index k of the current 5 ms sample (time ``k * dt``).
    com_state : ndarray, shape (3, 2)
        Rows ``[c, c_dot, c_ddot]`` at sample k, columns x and y [m, m/s, m/s^2].
    error_sum : ndarray, shape (2,)
        :math:`\sum_{i\le k} e_i` [m].
    jerk : ndarray, shape (2,)
        Jerk :math:`u_k` held over ``[k dt, (k+1) dt)`` [m/s^3].
    jerk_offset : ndarray, shape (2,)
        :math:`u_{off}` [m/s^3] (constant of the start at rest).
    """

    sample: int
    com_state: np.ndarray
    error_sum: np.ndarray
    jerk: np.ndarray
    jerk_offset: np.ndarray

    #: Length of :meth:`to_array`.
    SIZE = 13

    def to_array(self) -> np.ndarray:
        """Flat float vector ``[sample, com_state (column-major 6), error_sum, jerk, offset]``."""
        return np.concatenate(
            [
                [float(self.sample)],
                self.com_state.ravel(order="F"),
                self.error_sum,
                self.jerk,
                self.jerk_offset,
            ]
        )

    @classmethod
    def from_array(cls, values: Sequence[float] | np.ndarray) -> PreviewState:
        """Inverse of :meth:`to_array`."""
        arr = np.asarray(values, dtype=float)
        if arr.shape != (cls.SIZE,) or not np.all(np.isfinite(arr)):
            raise InvalidParameterError(
                "values", values, f"a finite array of shape ({cls.SIZE},)", f"shape {arr.shape}"
            )
        k = arr[0]
        if k < 0 or k != round(k):
            raise InvalidParameterError("values[0]", k, "a non-negative integer sample index")
        return cls(
            sample=round(k),
            com_state=_readonly(arr[1:7].reshape((3, 2), order="F")),
            error_sum=_readonly(arr[7:9]),
            jerk=_readonly(arr[9:11]),
            jerk_offset=_readonly(arr[11:13]),
        )


@dataclass(frozen=True, eq=False)
class PatternResult:
    """COM/ZMP pattern on a time grid (from :meth:`PreviewPatternGenerator.generate`).

    Attributes
    ----------
    time : ndarray, shape (T,)
        Evaluation instants [s].
    com, com_vel, com_acc : ndarray, shape (T, 2)
        COM reference position [m], velocity [m/s], acceleration [m/s^2].
    zmp : ndarray, shape (T, 2)
        Cart-table ZMP of the pattern :math:`c - (z_c/g)\\ddot c` [m] (feed it to the
        stabiliser as ``zmp_ref``).
    zmp_ref : ndarray, shape (T, 2)
        Planned piecewise-constant reference ZMP [m].
    """

    time: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    zmp: np.ndarray
    zmp_ref: np.ndarray

    def zmp_error(self) -> np.ndarray:
        """Pattern ZMP minus planned ZMP, shape (T, 2) [m]."""
        return self.zmp - self.zmp_ref

    def max_zmp_error(self) -> np.ndarray:
        """Largest absolute ZMP tracking error per axis, shape (2,) [m]."""
        return np.max(np.abs(self.zmp_error()), axis=0)

    def rms_zmp_error(self) -> np.ndarray:
        """RMS ZMP tracking error per axis, shape (2,) [m]."""
        return np.sqrt(np.mean(self.zmp_error() ** 2, axis=0))


def _check_reference(times: Any, values: Any) -> tuple[np.ndarray, np.ndarray]:
    try:
        t = np.array(times, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError("zmp_ref_times", times, "a 1-D array of times [s]") from None
    if t.ndim != 1 or t.shape[0] < 1:
        raise InvalidParameterError(
            "zmp_ref_times", times, "a non-empty 1-D array of times [s]", f"shape {t.shape}"
        )
    if not np.all(np.isfinite(t)):
        raise InvalidParameterError("zmp_ref_times", times, "finite (no NaN or inf)")
    if np.any(np.diff(t) <= 0.0):
        raise InvalidParameterError("zmp_ref_times", times, "strictly increasing")
    try:
        v = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            "zmp_ref_values", values, f"an array of shape ({t.shape[0]}, 2)"
        ) from None
    if v.shape != (t.shape[0], 2):
        raise InvalidParameterError(
            "zmp_ref_values", values, f"an array of shape ({t.shape[0]}, 2)", f"shape {v.shape}"
        )
    if not np.all(np.isfinite(v)):
        raise InvalidParameterError("zmp_ref_values", values, "finite (no NaN or inf)")
    return t, v


def _check_vec2(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "an array of shape (2,)") from None
    if arr.shape != (2,):
        raise InvalidParameterError(name, value, "an array of shape (2,)", f"shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, "finite (no NaN or inf)")
    return arr


class PreviewPatternGenerator:
    r"""Kajita 2003 COM/ZMP pattern for a piecewise-constant reference ZMP, x and y independent.

    Parameters
    ----------
    gains : PreviewGains
        From :func:`compute_preview_gains` (same gains for x and y).
    zmp_ref_times : array_like, shape (M,)
        Strictly increasing start times of the reference segments [s]. Segment ``i`` holds
        ``zmp_ref_values[i]`` from ``zmp_ref_times[i]`` until ``zmp_ref_times[i+1]``; the last
        holds forever; before ``zmp_ref_times[0]`` the first value holds.
    zmp_ref_values : array_like, shape (M, 2)
        Reference ZMP of each segment [m] (world x, y).
    com0 : array_like, shape (2,), optional
        Initial COM position [m], at rest. Default: the reference ZMP at t = 0.

    Notes
    -----
    The cart-table runs on its own grid :math:`t_k = k\,dt`, k = 0, 1, ...; a segment starting
    at :math:`t_i` is seen by sample k iff :math:`k\,dt \ge t_i` (with a 1e-9 sample tolerance
    against round-off). :meth:`pattern` serves any instant (e.g. a 1 ms loop) by advancing the
    5 ms model when ``t`` crosses its sample instants and interpolating with the exact jerk
    polynomial in between; :meth:`generate` computes a whole grid at once (vectorised preview
    sum) and does not touch the generator's state.
    """

    def __init__(
        self,
        gains: PreviewGains,
        zmp_ref_times: Sequence[float] | np.ndarray,
        zmp_ref_values: Sequence[Sequence[float]] | np.ndarray,
        com0: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        if not isinstance(gains, PreviewGains):
            raise InvalidParameterError("gains", gains, "a PreviewGains (compute_preview_gains)")
        self._gains = gains
        self._dt = gains.dt
        self._N = gains.n_preview
        # the symbolic pattern (cpmodel.preview_system) through buffers, gains set once
        consts = (gains.Gd, gains.Gi, gains.Gx, gains.com_height, gains.gravity, gains.dt)
        self._init_fn = BufferedFunction(build_preview_pattern_init(self._N))
        self._adv_fn = BufferedFunction(build_preview_pattern_advance(self._N))
        for fn, first in ((self._init_fn, 3), (self._adv_fn, 6)):
            for i, value in enumerate(consts):
                fn.set(first + i, value)
        self._point_fn = BufferedFunction(build_pattern_point())
        self._point_fn.set(3, gains.com_height)
        self._point_fn.set(4, gains.gravity)
        self._sample_fn = BufferedFunction(build_preview_sample())
        self._sample_fn.set(1, gains.dt)
        self._set_reference(zmp_ref_times, zmp_ref_values)
        self.reset(com0)

    # -- reference -------------------------------------------------------------------------

    def _set_reference(self, times: Any, values: Any) -> None:
        t, v = _check_reference(times, values)
        self._ref_times = _readonly(t)
        self._ref_values = _readonly(v)
        # first sample index of each segment (build_preview_reference)
        kb = build_preview_reference().map(t.shape[0])(t.reshape(1, -1), self._dt)
        self._k_breaks = np.array(kb).ravel().astype(np.int64)
        length = int(max(self._k_breaks[-1], 0)) + self._N + 2
        self._r_grid = self._ref_at_samples(np.arange(length))

    def _ref_at_samples(self, k: np.ndarray) -> np.ndarray:
        seg = np.searchsorted(self._k_breaks, k, side="right") - 1
        return self._ref_values[np.clip(seg, 0, None)]

    def _ref_grid(self, stop: int) -> np.ndarray:
        """Reference at samples 0..stop-1, shape (stop, 2)."""
        if stop <= self._r_grid.shape[0]:
            return self._r_grid[:stop]
        tail = np.broadcast_to(self._ref_values[-1], (stop - self._r_grid.shape[0], 2))
        return np.concatenate([self._r_grid, tail])

    def _window(self, k: int) -> np.ndarray:
        """Reference at samples k+1..k+N, shape (N, 2)."""
        lo, hi = k + 1, k + 1 + self._N
        if hi <= self._r_grid.shape[0]:
            return self._r_grid[lo:hi]
        # past the grid: lo > last break, and the grid's last N + 2 entries are the final value
        return self._r_grid[-self._N :]

    def zmp_reference(self, times: float | Sequence[float] | np.ndarray) -> np.ndarray:
        """Planned piecewise-constant reference ZMP at ``times``, shape (2,) or (T, 2) [m]."""
        t = np.asarray(times, dtype=float)
        seg = np.searchsorted(self._ref_times, t + _GRID_TOL * self._dt, side="right") - 1
        return self._ref_values[np.clip(seg, 0, None)].copy()

    # -- properties ------------------------------------------------------------------------

    @property
    def gains(self) -> PreviewGains:
        """The preview gains."""
        return self._gains

    @property
    def dt(self) -> float:
        """Sample time of the internal cart-table model [s]."""
        return self._dt

    @property
    def com0(self) -> np.ndarray:
        """Initial COM position [m]."""
        return self._com0.copy()

    @property
    def sample(self) -> int:
        """Index of the current internal sample."""
        return self._k

    # -- state -----------------------------------------------------------------------------

    def _initial(self, com0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        f = self._init_fn
        f.inputs[0][:] = com0
        f.inputs[1][:] = self._ref_grid(self._N).ravel(order="F")
        f.inputs[2][:] = self._window(0).ravel(order="F")
        f.evaluate()
        x, s, u, offset = f.outputs
        return x.reshape((3, 2), order="F").copy(), s.copy(), u.copy(), offset.copy()

    def reset(
        self,
        com0: Sequence[float] | np.ndarray | None = None,
        zmp_ref_times: Sequence[float] | np.ndarray | None = None,
        zmp_ref_values: Sequence[Sequence[float]] | np.ndarray | None = None,
    ) -> None:
        """Restart at t = 0 at rest, optionally with a new initial COM and/or reference.

        Parameters
        ----------
        com0 : array_like, shape (2,), optional
            Initial COM [m]; default: the reference ZMP at t = 0.
        zmp_ref_times, zmp_ref_values : array_like, optional
            A new reference (both or neither), as in the constructor.
        """
        if (zmp_ref_times is None) != (zmp_ref_values is None):
            raise InvalidParameterError(
                "zmp_ref_times/zmp_ref_values", (zmp_ref_times, zmp_ref_values), "both or neither"
            )
        if zmp_ref_times is not None:
            self._set_reference(zmp_ref_times, zmp_ref_values)
        c0 = self._r_grid[0].copy() if com0 is None else _check_vec2(com0, "com0")
        self._com0 = c0
        self._k = 0
        self._x, self._s, self._u, self._offset = self._initial(c0)

    def get_state(self) -> PreviewState:
        """Copy of the internal state."""
        return PreviewState(
            sample=self._k,
            com_state=_readonly(self._x),
            error_sum=_readonly(self._s),
            jerk=_readonly(self._u),
            jerk_offset=_readonly(self._offset),
        )

    def state_array(self, *tail: np.ndarray) -> np.ndarray:
        """:meth:`get_state` as :meth:`PreviewState.to_array` gives it, followed by ``tail``,
        without building the :class:`PreviewState` (cheap enough to save the state before
        every control period).

        Parameters
        ----------
        *tail : ndarray
            1-D arrays appended in order (e.g. a controller's own state).
        """
        return np.concatenate(([float(self._k)], self._x.ravel(order="F"), self._s, self._u,
                               self._offset, *tail))  # fmt: skip

    def set_state(self, state: PreviewState) -> None:
        """Restore a state from :meth:`get_state` (same reference and gains assumed)."""
        if not isinstance(state, PreviewState):
            raise InvalidParameterError("state", state, "a PreviewState (get_state)")
        x = np.array(state.com_state, dtype=float)
        parts = (state.error_sum, state.jerk, state.jerk_offset)
        arrs = [np.array(p, dtype=float) for p in parts]
        if x.shape != (3, 2) or any(a.shape != (2,) for a in arrs):
            raise InvalidParameterError("state", state, "arrays of shapes (3, 2) and (2,)")
        if not (np.all(np.isfinite(x)) and all(np.all(np.isfinite(a)) for a in arrs)):
            raise InvalidParameterError("state", state, "finite (no NaN or inf)")
        self._k = check_positive_int(state.sample, "state.sample", allow_zero=True)
        self._x = x
        self._s, self._u, self._offset = arrs

    # -- evaluation ------------------------------------------------------------------------

    def _step(self, x: np.ndarray, s: np.ndarray, u: np.ndarray, offset: np.ndarray,
              r_next: np.ndarray, window: np.ndarray) -> tuple[np.ndarray, ...]:
        """One sample :math:`k \\to k+1` (``preview_pattern_advance``): ``r_next`` is the
        reference of sample k + 1, ``window`` those of k + 2 .. k + 1 + N."""
        f = self._adv_fn
        ins = f.inputs
        ins[0][:] = x.ravel(order="F")
        ins[1][:], ins[2][:], ins[3][:], ins[4][:] = s, u, offset, r_next
        ins[5][:] = window.ravel(order="F")
        f.evaluate()
        xn, sn, un = f.outputs
        return xn.reshape((3, 2), order="F").copy(), sn.copy(), un.copy()

    def _advance(self) -> None:
        k = self._k + 1
        r_k = self._r_grid[k] if k < self._r_grid.shape[0] else self._ref_values[-1]
        self._x, self._s, self._u = self._step(self._x, self._s, self._u, self._offset, r_k,
                                               self._window(k))  # fmt: skip
        self._k = k

    def _split(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sample index and time since it (``preview_sample``), for one or many times."""
        if t.ndim == 0:
            f = self._sample_fn
            f.inputs[0][0] = t
            f.evaluate()
            return np.array(int(f.outputs[0][0])), np.array(f.outputs[1][0])
        n, tau = build_preview_sample().map(t.shape[0])(t.reshape(1, -1), self._dt)
        return np.array(n).ravel().astype(np.int64), np.array(tau).ravel()

    def _interp(
        self, x: np.ndarray, u: np.ndarray, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``pattern_point`` at ``tau``: x (3, 2) or (T, 3, 2), u (2,) or (T, 2)."""
        if x.ndim == 2:
            f = self._point_fn
            f.inputs[0][:] = x.ravel(order="F")
            f.inputs[1][:] = u
            f.inputs[2][0] = tau
            f.evaluate()
            return tuple(o.copy() for o in f.outputs)  # type: ignore[return-value]
        T = x.shape[0]
        xs = x.transpose(1, 0, 2).reshape(3, 2 * T)  # blocks [x_0 | x_1 | ...]
        g = self._gains
        outs = build_pattern_point().map(T)(xs, u.reshape(1, 2 * T), tau.reshape(1, T),
                                            g.com_height, g.gravity)  # fmt: skip
        return tuple(np.array(o).T for o in outs)  # type: ignore[return-value]

    def pattern(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """COM reference and cart-table ZMP at instant ``t`` (advances the internal model).

        Parameters
        ----------
        t : float
            Time [s], >= the current internal sample time (use :meth:`set_state` to go back).

        Returns
        -------
        com_ref : ndarray, shape (2,)
            COM position [m].
        com_vel_ref : ndarray, shape (2,)
            COM velocity [m/s].
        zmp_pattern : ndarray, shape (2,)
            Cart-table ZMP of the pattern [m].
        """
        tt = check_finite(t, "t")
        if tt < 0.0:
            raise InvalidParameterError("t", t, ">= 0 s")
        n, tau = self._split(np.array(tt))
        n_int = int(n)
        if n_int < self._k:
            raise InvalidParameterError(
                "t",
                t,
                f">= {self._k * self._dt:g} s (the current sample)",
                "the pattern only runs forward; use set_state to roll back",
            )
        while self._k < n_int:
            self._advance()
        pos, vel, _, zmp = self._interp(self._x, self._u, tau)
        return pos, vel, zmp

    def generate(self, times: Sequence[float] | np.ndarray) -> PatternResult:
        """The whole pattern on a time grid, from the initial state (the state is untouched).

        Runs the same recursion as :meth:`pattern` with the preview sums of all samples
        computed at once (a sliding-window matrix product), then interpolates all instants in
        one vectorised evaluation.

        Parameters
        ----------
        times : array_like, shape (T,)
            Evaluation instants [s], finite and >= 0 (any order).

        Returns
        -------
        PatternResult
        """
        try:
            t = np.array(times, dtype=float)
        except (TypeError, ValueError):
            raise InvalidParameterError("times", times, "a 1-D array of times [s]") from None
        if t.ndim != 1 or t.shape[0] < 1:
            raise InvalidParameterError("times", times, "a non-empty 1-D array of times [s]")
        if not np.all(np.isfinite(t)) or np.any(t < 0.0):
            raise InvalidParameterError("times", times, "finite and >= 0 s")
        n, tau = self._split(t)
        n_samples = int(n.max()) + 1
        N = self._N
        r_ext = self._ref_grid(n_samples + N + 1)
        xs = np.empty((n_samples, 3, 2))
        us = np.empty((n_samples, 2))
        x, s, u, offset = self._initial(self._com0)
        xs[0], us[0] = x, u
        for k in range(1, n_samples):
            x, s, u = self._step(x, s, u, offset, r_ext[k], r_ext[k + 1 : k + 1 + N])
            xs[k], us[k] = x, u
        pos, vel, acc, zmp = self._interp(xs[n], us[n], tau)
        return PatternResult(
            time=_readonly(t),
            com=_readonly(pos),
            com_vel=_readonly(vel),
            com_acc=_readonly(acc),
            zmp=_readonly(zmp),
            zmp_ref=_readonly(self.zmp_reference(t)),
        )


# ---------------------------------------------------------------------------------------------
# Stabiliser
# ---------------------------------------------------------------------------------------------


def _check_array2(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "an array of shape (2,) or (N, 2)") from None
    if arr.ndim not in (1, 2) or arr.shape[-1] != 2:
        raise InvalidParameterError(
            name, value, "an array of shape (2,) or (N, 2)", f"shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, "finite (no NaN or inf)")
    return arr


@dataclass(frozen=True)
class ZmpComStabilizer:
    r"""ZMP/COM state feedback around the preview pattern (role of the ZMP controller of [5]).

    :math:`p_{cmd} = p_{ref} + K_x (c_m - c_{ref}) + K_v (\dot c_m - \dot c_{ref})`, per axis;
    see the module docstring for the pole placement, the lag bound and the trade-off.

    Parameters
    ----------
    omega : float
        LIP natural frequency :math:`\sqrt{g/z_c}` [1/s], > 0 (used for the analysis).
    gain_position : float
        :math:`K_x` [m/m], > 1 (otherwise the loop is unstable).
    gain_velocity : float
        :math:`K_v` [s], > 0.
    """

    omega: float
    gain_position: float
    gain_velocity: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "omega", check_positive(self.omega, "omega", "1/s"))
        kx = check_finite(self.gain_position, "gain_position")
        if not kx > 1.0:
            raise InvalidParameterError(
                "gain_position", self.gain_position, "> 1", "K_x <= 1 cannot stabilise the LIP"
            )
        object.__setattr__(self, "gain_position", kx)
        object.__setattr__(
            self, "gain_velocity", check_positive(self.gain_velocity, "gain_velocity", "s")
        )

    @classmethod
    def from_poles(
        cls, omega: float, poles: Sequence[complex] | np.ndarray | None = None
    ) -> ZmpComStabilizer:
        r"""Gains placing the COM-error poles (no lag) at ``poles``.

        Parameters
        ----------
        omega : float
            LIP natural frequency [1/s], > 0.
        poles : sequence of 2 complex, optional
            Two poles with negative real part, both real or a conjugate pair [1/s].
            Default :math:`(-2\omega, -2\omega)`.
        """
        w = check_positive(omega, "omega", "1/s")
        if poles is None:
            poles = (DEFAULT_POLE_FACTOR * w, DEFAULT_POLE_FACTOR * w)
        try:
            lam = np.array(poles, dtype=complex)
        except (TypeError, ValueError):
            raise InvalidParameterError("poles", poles, "two complex numbers") from None
        if lam.shape != (2,) or not np.all(np.isfinite(lam)):
            raise InvalidParameterError("poles", poles, "two finite complex numbers")
        if not np.all(lam.real < 0.0):
            raise InvalidParameterError("poles", poles, "in the open left half plane")
        real_pair = np.all(np.abs(lam.imag) <= 1e-12 * np.abs(lam))
        conj_pair = np.isclose(lam[0], np.conj(lam[1]), rtol=1e-12, atol=0.0)
        if not (real_pair or conj_pair):
            raise InvalidParameterError("poles", poles, "both real or a complex-conjugate pair")
        kx, kv = build_pole_placement()(w, float((lam[0] + lam[1]).real),
                                        float((lam[0] * lam[1]).real))  # fmt: skip
        return cls(w, float(kx), float(kv))

    @classmethod
    def from_lqr(
        cls, omega: float, com_weight: float, com_vel_weight: float = 0.0
    ) -> ZmpComStabilizer:
        r"""LQR gains trading COM error against ZMP deviation from the pattern.

        Minimises :math:`\int q_c\tilde c^2 + q_v\dot{\tilde c}^2 + (p_{cmd}-p_{ref})^2\,dt`.

        Parameters
        ----------
        omega : float
            LIP natural frequency [1/s], > 0.
        com_weight : float
            :math:`q_c` [1/m^2 per 1/m^2 of ZMP deviation], > 0: COM error vs ZMP deviation.
        com_vel_weight : float, optional
            :math:`q_v` [s^2], >= 0.
        """
        w = check_positive(omega, "omega", "1/s")
        qc = check_positive(com_weight, "com_weight")
        qv = check_in_range(com_vel_weight, "com_vel_weight", 0.0, math.inf)
        A = np.array([[0.0, 1.0], [w * w, 0.0]])
        B = np.array([[0.0], [-w * w]])
        K, _, _ = control.lqr(A, B, np.diag([qc, qv]), np.array([[1.0]]))
        # p~ = -K e  ->  Kx = -K[0], Kv = -K[1]
        return cls(w, float(-K[0, 0]), float(-K[0, 1]))

    @property
    def max_stable_zmp_lag(self) -> float:
        """Largest first-order ZMP lag T [s] for which the loop stays stable: ``Kv / Kx``."""
        return self.gain_velocity / self.gain_position

    def closed_loop_matrix(self, zmp_lag: float = 0.0) -> np.ndarray:
        r"""Closed-loop matrix of the COM error per axis.

        Parameters
        ----------
        zmp_lag : float, optional
            First-order ZMP lag T [s], >= 0 (eq. 24); 0 = ideal ZMP tracking.

        Returns
        -------
        ndarray, shape (2, 2) for T = 0 (state :math:`[\tilde c, \dot{\tilde c}]`) or (3, 3)
        (state :math:`[\tilde c, \dot{\tilde c}, \tilde p]`).
        """
        T = check_in_range(zmp_lag, "zmp_lag", 0.0, math.inf, "s")
        # the Jacobian of the error dynamics, composed of the model's Functions: LIP (2) with
        # the pattern subtracted, the stabiliser (its references 0) and, if T > 0, the lag (24)
        err, zero = ca.SX.sym("error", 3), ca.SX(0.0)

        def axis(e: ca.SX) -> ca.SX:
            return ca.vertcat(e, zero)

        cmd = build_preview_stabilizer()(axis(err[0]), axis(err[1]), 0.0, 0.0, 0.0,
                                         self.gain_position, self.gain_velocity)  # fmt: skip
        zmp = cmd if T == 0.0 else axis(err[2])
        vel, acc = build_lip_dynamics()(axis(err[0]), axis(err[1]), zmp, self.omega)
        if T == 0.0:
            rhs, x = ca.vertcat(vel[0], acc[0]), err[:2]
        else:
            p_dot = build_zmp_lag_dynamics()(axis(err[2]), cmd, T)
            rhs, x = ca.vertcat(vel[0], acc[0], p_dot[0]), err
        return np.array(ca.evalf(ca.jacobian(rhs, x)))

    def evaluator(self, omega: float) -> BufferedFunction:
        """:func:`build_preview_control` through a buffer, with these gains and ``omega`` set.

        For control loops: write inputs 0-4 (com, com_vel, com_ref, com_vel_ref, zmp_ref)
        into ``inputs``, call ``evaluate()``, read ``outputs`` (zmp_des, cp, cp_des). Each
        loop owns its own (not thread-safe).

        Parameters
        ----------
        omega : float
            LIP natural frequency of the CP outputs [1/s], > 0.
        """
        law = BufferedFunction(build_preview_control())
        law.set(5, self.gain_position)
        law.set(6, self.gain_velocity)
        law.set(7, check_positive(omega, "omega", "1/s"))
        return law

    def poles(self, zmp_lag: float = 0.0) -> np.ndarray:
        """Eigenvalues of :meth:`closed_loop_matrix` [1/s]."""
        return np.linalg.eigvals(self.closed_loop_matrix(zmp_lag))

    def command(
        self,
        com: Sequence[float] | np.ndarray,
        com_vel: Sequence[float] | np.ndarray,
        com_ref: Sequence[float] | np.ndarray,
        com_vel_ref: Sequence[float] | np.ndarray,
        zmp_ref: Sequence[float] | np.ndarray,
    ) -> np.ndarray:
        """Commanded ZMP (before any support-polygon clipping).

        Parameters
        ----------
        com, com_vel : array_like, shape (2,) or (N, 2)
            Measured COM position [m] and velocity [m/s].
        com_ref, com_vel_ref : array_like, shape (2,) or (N, 2)
            Pattern COM position [m] and velocity [m/s].
        zmp_ref : array_like, shape (2,) or (N, 2)
            Pattern (cart-table) ZMP [m].

        Returns
        -------
        ndarray, broadcast shape of the inputs
            :math:`p_{cmd}` [m].
        """
        try:  # fast path: all five of the same shape
            stack = np.array((com, com_vel, com_ref, com_vel_ref, zmp_ref), dtype=float)
        except (TypeError, ValueError):
            stack = None
        if (
            stack is None
            or stack.ndim not in (2, 3)
            or stack.shape[-1] != 2
            or not np.isfinite(stack).all()
        ):
            c = _check_array2(com, "com")
            v = _check_array2(com_vel, "com_vel")
            cr = _check_array2(com_ref, "com_ref")
            vr = _check_array2(com_vel_ref, "com_vel_ref")
            pr = _check_array2(zmp_ref, "zmp_ref")
            try:
                np.broadcast_shapes(c.shape, v.shape, cr.shape, vr.shape, pr.shape)
            except ValueError:
                raise InvalidParameterError(
                    "com", com, "arrays of broadcast-compatible shapes (2,) or (N, 2)"
                ) from None
        else:
            c, v, cr, vr, pr = stack
        c, v, cr, vr, pr = np.broadcast_arrays(c, v, cr, vr, pr)
        rows = [a.reshape(-1, 2).T for a in (c, v, cr, vr, pr)]  # (2, N) columns
        n = rows[0].shape[1]
        if n == 0:
            return np.empty(c.shape)
        law = build_preview_stabilizer()
        if n > 1:
            law = law.map(n)
        out = law(*rows, self.gain_position, self.gain_velocity)
        return np.array(out).T.reshape(c.shape)
