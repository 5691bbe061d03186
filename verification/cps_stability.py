r"""CPS as a linear periodic system: Floquet multipliers of its step-to-step map (beyond the paper).

The paper (Sec. VI) leaves the stability of CP end-of-step control (CPS) open: its
:math:`dT(\tau) = \max(t_{step} - \tau, dT_{min})` (:func:`cpmodel.build_cps_dT`) is a saw
tooth reset at every step, so the closed loop (15)/(26) is linear and **periodic**, and its
stability is decided exactly by the eigenvalues (Floquet multipliers) of the monodromy
matrix :math:`M` over one step (the homogeneous part, :math:`\xi_d = 0`):
stable iff every multiplier lies strictly inside the unit circle.

Model (from the CasADi expressions, never typed in here)
--------------------------------------------------------
The closed-loop matrix :math:`A(\tau)` is the CasADi Jacobian of the loop of
:mod:`verification.analysis` (:func:`~verification.analysis.build_closed_loop_matrices`,
laws (7), (8), (12), plant (10) and lag (24)) with :math:`dT = ` ``cps_dT(tau, step_time,
dT_min)`` substituted symbolically (:func:`build_cps_closed_loop_matrix`). States
:math:`[x_c, \xi]` (``zmp_lag = 0``) or :math:`[x_c, \xi, p]` (eq. 25's order).

* Continuous loop (``Ts=None``): :math:`M = e^{A(dT_{min})\,dT_{min}}\,\Phi_{saw}`. On the
  saturated segment :math:`[t_{step} - dT_{min}, t_{step})` the system is LTI and its
  transition matrix is an exact matrix exponential; on the saw tooth
  :math:`[0, t_{step} - dT_{min})` :math:`\Phi_{saw}` is integrated with the sixth-order
  Magnus integrator (3-point Gauss-Legendre nodes, Blanes-Casas-Ros) on a mesh geometric in
  the remaining time :math:`s = t_{step} - \tau` (the gain grows like :math:`1/(\omega s)`),
  doubling the mesh until the Richardson estimate :math:`\|M_{2N} - M_N\|_\infty/63` is below
  :data:`MAGNUS_TOL` (relative to :math:`\max(1, \|M\|_\infty)`). Measured against the exact
  solution below: :math:`\le 2\cdot10^{-13}` on the report's grid.
* Sampled-data loop (``Ts``): as the controller runs it, at :math:`t_k = k T_s`,
  :math:`dT_k = \max(t_{step} - k T_s, dT_{min})`, eq. (12) on the state at :math:`t_k`, held
  over :math:`[t_k, t_k + T_s)`; the open-loop plant of
  :func:`~verification.analysis.build_open_loop_matrices` discretised exactly (ZOH, matrix
  exponential), optionally one sample of computation delay (the state then carries the held
  command). :math:`M = \prod_{k=N-1}^{0} (\Phi + \Gamma k_{cp}(dT_k) C_m)`,
  :math:`N = t_{step}/T_s`.

Closed forms (own derivation; the ``closed_form_*`` functions, plain NumPy/SciPy)
----------------------------------------------------------------------------------
:math:`A(\tau)` is block upper triangular (:math:`x_c` feeds nothing back), so one multiplier
is always :math:`e^{-\omega t_{step}}` and the others are those of the :math:`(\xi[, p])` block.

*No lag.* :math:`\dot\xi = \frac{\omega}{1 - e^{\omega dT(\tau)}}\xi`, so

.. math::

    \mu_\xi = \exp\!\int_0^{t_{step}}\!\frac{\omega\,d\tau}{1 - e^{\omega dT(\tau)}}
            = \frac{1 - e^{-\omega dT_{min}}}{1 - e^{-\omega t_{step}}}\,
              \exp\!\Big(-\frac{\omega dT_{min}}{e^{\omega dT_{min}} - 1}\Big)

(on the saw tooth :math:`\xi \propto 1 - e^{-\omega s}`). Both factors lie in (0, 1) for
:math:`0 < dT_{min} < t_{step}`: **CPS without lag is stable for every dT_min > 0** (and
dead-beat as :math:`dT_{min} \to 0`). Sampled: :math:`\mu_\xi = \prod_k
\frac{b_k - a}{b_k - 1}`, :math:`b_k = e^{\omega dT_k}`, :math:`a = e^{\omega T_s}`; since
:math:`dT_k \ge T_s` every factor lies in [0, 1), and it is 0 (dead-beat in the last
sample) when :math:`dT_{min} \le T_s`.

*With lag* (Liouville): :math:`\operatorname{tr} A = -1/T`, so
:math:`\det M = e^{-t_{step}/T}`, and the :math:`(\xi, p)` block has
:math:`\det M_{\xi p} = e^{(\omega - 1/T)t_{step}}`: for :math:`T > 1/\omega` one multiplier
has modulus > 1, **CPS is unstable for every T > 1/ω** (as CPT). (The issue states
:math:`\det M = e^{(\omega - 1/T) t_{step}}`; that is the determinant of the
:math:`(\xi, p)` block, the full determinant carries the factor :math:`e^{-\omega t_{step}}`.)

*Exact saw-tooth solution with lag.* With :math:`u = e^{-\omega s}` and :math:`c = 1/(\omega
T)`, eliminating :math:`p = \xi - \dot\xi/\omega` gives
:math:`u(1-u)\xi'' + c(1-u)\xi' + c\,\xi = 0`, Gauss' hypergeometric equation with
:math:`(\alpha, \beta, \gamma) = (c, -1, c)`: the terminating solution
:math:`\xi_1 = 1 - u,\ p_1 = 1` (the ZMP constant, so the lag is idle) and by reduction of
order :math:`\xi_2 = (1-u) I(u)`, :math:`p_2 = I(u) - u (u/u_0)^{-c}/(1-u)`,
:math:`I(u) = \int_{u_0}^{u} (v/u_0)^{-c} (1-v)^{-2} dv`; the COM row follows from
:math:`x_c(\tau_1) = \frac{u_0}{u_1} x_c(0) + \frac{1}{u_1}\int_{u_0}^{u_1}\xi\,du`.
The two integrals are evaluated by adaptive quadrature (``scipy.integrate.quad``, relative
1e-14) in :func:`closed_form_cps_step_map`.

Stable set in T
---------------
:func:`cps_stable_lags` scans :math:`T \in (0, T_{max}]` (default :math:`2/\omega`) on a grid
and refines every change of stability (batched regula falsi, to ``xtol``);
:func:`cps_lag_limit` is the first loss. The set need not be an interval (CPS can lose and
regain stability below :math:`1/\omega`); each boundary records which multiplier crosses the
unit circle: at +1, at -1 (period doubling: the error flips sign from step to step) or as a
complex pair.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import Any, Literal

import casadi as ca
import numpy as np
from scipy.integrate import quad
from scipy.linalg import expm

from cpmodel._validation import check_nonnegative, check_positive
from cpmodel.cp_control import build_cps_dT
from cpmodel.errors import InvalidParameterError
from cpmodel.fast import chunked
from verification.analysis import (
    MAX_OMEGA_DT,
    MIN_OMEGA_DT,
    MIN_OMEGA_LAG,
    build_closed_loop_matrices,
    build_open_loop_matrices,
)

__all__ = [
    "MAGNUS_TOL",
    "CpsStableLags",
    "CpsStepMap",
    "LagCrossing",
    "build_cps_closed_loop_matrix",
    "build_cps_sample_gain",
    "closed_form_cps_block_det",
    "closed_form_cps_det",
    "closed_form_cps_sampled_xi_multiplier",
    "closed_form_cps_step_map",
    "closed_form_cps_xi_multiplier",
    "cps_floquet",
    "cps_lag_limit",
    "cps_multipliers",
    "cps_spectral_radius",
    "cps_stable_lags",
    "cps_step_map",
]

#: Target accuracy of the continuous map (Richardson estimate of the Magnus integrator,
#: relative to max(1, ||M||_inf)).
MAGNUS_TOL = 1e-12
#: Accuracy of the continuous maps of the stability scan (before the refinement).
_SCAN_TOL = 1e-8
#: Mesh of the Magnus integrator: first and largest number of saw-tooth steps.
_N0, _N_MAX = 32, 2**15
#: Samples per call of the compiled evaluation of A and of the gain.
_CHUNK = 4096
#: Largest number of samples per step of the sampled map.
_MAX_SAMPLES = 10**6
#: |Im mu| below this (relative to |mu|) counts as a real multiplier at a crossing.
_REAL_TOL = 1e-6

CrossingKind = Literal["+1", "-1", "complex"]

# 3-point Gauss-Legendre nodes on [0, 1]
_GL3 = (0.5 - math.sqrt(15.0) / 10.0, 0.5, 0.5 + math.sqrt(15.0) / 10.0)


# --------------------------------------------------------------------------------------------
# symbolic pieces (CasADi)
# --------------------------------------------------------------------------------------------


@cache
def build_cps_closed_loop_matrix(with_lag: bool) -> ca.Function:
    """``cps_closed_loop_A(time_in_phase, omega, step_time, dT_min, zmp_lag) -> A``.

    The closed-loop matrix of :func:`~verification.analysis.build_closed_loop_matrices` with
    the CPS schedule :func:`cpmodel.build_cps_dT` substituted for dT: the loop (15)
    (``with_lag=False``, 2x2) or (26) (``with_lag=True``, 3x3) at time ``time_in_phase``
    of a step of ``step_time``.
    """
    tau, w, ts, dm, T = (ca.SX.sym(n) for n in ("time_in_phase", "omega", "step_time",
                                                 "dT_min", "zmp_lag"))  # fmt: skip
    dT = build_cps_dT()(time_in_phase=tau, phase_duration=ts, dT_min=dm)["dT"]
    A = build_closed_loop_matrices(with_lag)(omega=w, dT=dT, zmp_lag=T)["A"]
    return ca.Function(
        "cps_closed_loop_A_lag" if with_lag else "cps_closed_loop_A",
        [tau, w, ts, dm, T],
        [ca.densify(A)],
        ["time_in_phase", "omega", "step_time", "dT_min", "zmp_lag"],
        ["A"],
    )


@cache
def build_cps_sample_gain() -> ca.Function:
    """``cps_sample_gain(time_in_phase, omega, step_time, dT_min) -> k_cp``.

    The feedback gain :math:`\\partial p_d/\\partial \\xi_m` of eq. (12)
    (``k_cp`` of :func:`~verification.analysis.build_open_loop_matrices`) at the CPS
    :math:`dT` of ``time_in_phase``.
    """
    tau, w, ts, dm = (ca.SX.sym(n) for n in ("time_in_phase", "omega", "step_time", "dT_min"))
    dT = build_cps_dT()(time_in_phase=tau, phase_duration=ts, dT_min=dm)["dT"]
    k = build_open_loop_matrices(False)(omega=w, dT=dT, zmp_lag=0.0)["k_cp"]
    return ca.Function(
        "cps_sample_gain", [tau, w, ts, dm], [k],
        ["time_in_phase", "omega", "step_time", "dT_min"], ["k_cp"],
    )  # fmt: skip


@cache
def _open_loop(with_lag: bool) -> ca.Function:
    return build_open_loop_matrices(with_lag)


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Args:
    omega: float
    step_time: float
    dT_min: float
    Ts: float | None
    n_samples: int
    delay: bool


def _check_common(
    omega: Any, step_time: Any, dT_min: Any, Ts: Any, delay: Any
) -> _Args:
    w = check_positive(omega, "omega", "1/s")
    ts = check_positive(step_time, "step_time", "s")
    dm = check_positive(dT_min, "dT_min", "s")
    if not ts > dm:
        raise InvalidParameterError(
            "step_time", step_time, f"> dT_min = {dm:g} s",
            "the saw tooth dT = max(step_time - tau, dT_min) needs step_time > dT_min",
        )  # fmt: skip
    if w * dm < MIN_OMEGA_DT:
        raise InvalidParameterError(
            "dT_min", dT_min, f">= {MIN_OMEGA_DT / w:.3g} s for omega = {w:g} 1/s",
            f"omega*dT_min must be >= {MIN_OMEGA_DT:g}: below, 1 - exp(omega*dT) has no "
            "significant digits",
        )  # fmt: skip
    if w * ts > MAX_OMEGA_DT:
        raise InvalidParameterError(
            "step_time", step_time, f"<= {MAX_OMEGA_DT / w:.3g} s for omega = {w:g} 1/s",
            f"omega*step_time must be <= {MAX_OMEGA_DT:g}: beyond, exp(omega*dT) overflows",
        )  # fmt: skip
    if not isinstance(delay, bool | np.bool_):
        raise InvalidParameterError("delay", delay, "True or False")
    if Ts is None:
        if delay:
            raise InvalidParameterError(
                "delay", delay, "False when Ts is None",
                "a computation delay of one sample needs a control period Ts",
            )  # fmt: skip
        return _Args(w, ts, dm, None, 0, False)
    h = check_positive(Ts, "Ts", "s")
    ratio = ts / h
    n = round(ratio)
    if n < 1 or abs(n * h - ts) > 1e-9 * ts:
        raise InvalidParameterError(
            "Ts", Ts, f"a divisor of step_time = {ts:g} s (step_time/Ts an integer >= 1)",
            f"step_time/Ts = {ratio:.9g}",
        )  # fmt: skip
    if n > _MAX_SAMPLES:
        raise InvalidParameterError(
            "Ts", Ts, f">= step_time/{_MAX_SAMPLES:g} = {ts / _MAX_SAMPLES:.3g} s",
            f"step_time/Ts = {n} samples per step is more than the map evaluates",
        )  # fmt: skip
    return _Args(w, ts, dm, h, n, bool(delay))


def _check_lag(zmp_lag: Any, omega: float) -> float:
    t = check_nonnegative(zmp_lag, "zmp_lag", "s")
    if 0.0 < omega * t < MIN_OMEGA_LAG:
        raise InvalidParameterError(
            "zmp_lag", zmp_lag, f"0 or >= {MIN_OMEGA_LAG / omega:.3g} s for omega = {omega:g} 1/s",
            f"omega*T = {omega * t:.3g} < {MIN_OMEGA_LAG:g}: the lag pole -1/T would dwarf the "
            "others below round-off; use zmp_lag = 0 for an ideal ZMP",
        )  # fmt: skip
    return t


# --------------------------------------------------------------------------------------------
# batched numerics
# --------------------------------------------------------------------------------------------


def _expm_batch(X: np.ndarray) -> np.ndarray:
    """Matrix exponential of a stack ``(..., n, n)``: scaling and squaring, Taylor degree 18.

    After scaling :math:`\\|X/2^s\\|_1 \\le 1/2`, the truncation error of the degree-18 Taylor
    polynomial is below :math:`0.5^{19}/19! \\approx 2\\cdot10^{-23}` relative.
    """
    norms = np.max(np.sum(np.abs(X), axis=-2), axis=-1)
    s = np.maximum(0, np.ceil(np.log2(np.maximum(norms, 1e-300) / 0.5))).astype(int)
    Y = X / (2.0 ** s)[..., None, None]
    n = X.shape[-1]
    eye = np.broadcast_to(np.eye(n), X.shape)
    E = eye + Y / 18.0
    for k in range(17, 0, -1):
        E = eye + (Y @ E) / k
    for i in range(int(s.max(initial=0))):
        sq = E @ E
        E = np.where((s > i)[..., None, None], sq, E)
    return E


def _ordered_product(E: np.ndarray) -> np.ndarray:
    """``E[..., N-1, :, :] @ ... @ E[..., 0, :, :]`` by pairwise (tree) reduction."""
    while E.shape[-3] > 1:
        if E.shape[-3] % 2:
            eye = np.broadcast_to(np.eye(E.shape[-1]), (*E.shape[:-3], 1, *E.shape[-2:]))
            E = np.concatenate([E, eye], axis=-3)
        E = E[..., 1::2, :, :] @ E[..., 0::2, :, :]
    return E[..., 0, :, :]


def _eval_A(with_lag: bool, tau: np.ndarray, w: float, ts: float, dm: float,
            lag: np.ndarray) -> np.ndarray:
    """A(tau_i; T_i) for paired 1-D arrays ``tau``, ``lag`` -> (len, n, n).

    Evaluated through :func:`cpmodel.chunked` (generated C when a compiler is available).
    """
    n = 3 if with_lag else 2
    m = tau.size
    (out,) = chunked(build_cps_closed_loop_matrix(with_lag), _CHUNK)(
        m, tau.reshape(m, 1), w, ts, dm, lag.reshape(m, 1)
    )
    return out.reshape(m, n, n).transpose(0, 2, 1)  # column-major entries


def _magnus_sawtooth(with_lag: bool, w: float, ts: float, dm: float, lags: np.ndarray,
                     N: int) -> np.ndarray:
    """Sixth-order Magnus transition matrices of the saw tooth, one per lag -> (B, n, n)."""
    B = lags.size
    s = np.geomspace(ts, dm, N + 1)
    tau = ts - s
    tau[0] = 0.0
    h = np.diff(tau)
    nodes = np.concatenate([tau[:-1] + c * h for c in _GL3])  # (3N,)
    A = _eval_A(with_lag, np.tile(nodes, B), w, ts, dm, np.repeat(lags, 3 * N))
    n = A.shape[-1]
    A = A.reshape(B, 3, N, n, n)
    A1, A2, A3 = A[:, 0], A[:, 1], A[:, 2]
    hh = h[None, :, None, None]
    a1 = hh * A2
    a2 = (math.sqrt(15.0) / 3.0) * hh * (A3 - A1)
    a3 = (10.0 / 3.0) * hh * (A3 - 2.0 * A2 + A1)

    def comm(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return x @ y - y @ x

    c1 = comm(a1, a2)
    c2 = -comm(a1, 2.0 * a3 + c1) / 60.0
    omega_ = a1 + a3 / 12.0 + comm(-20.0 * a1 - a3 + c1, a2 + c2) / 240.0
    return _ordered_product(_expm_batch(omega_))


def _continuous_maps(w: float, ts: float, dm: float, lags: np.ndarray,
                     tol: float = MAGNUS_TOL) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous monodromy matrices for the lags (all > 0, or all == 0).

    Returns ``(M (B, n, n), error_estimate (B,), n_steps (B,))``.
    """
    with_lag = bool(lags[0] > 0.0)
    A_sat = _eval_A(with_lag, np.full(lags.size, ts), w, ts, dm, lags)  # tau = ts: dT = dT_min
    E_sat = _expm_batch(A_sat * dm)
    B = lags.size
    n = A_sat.shape[-1]
    M = np.zeros((B, n, n))
    err = np.full(B, np.inf)
    steps = np.zeros(B, dtype=int)
    todo = np.arange(B)
    N = _N0
    prev = E_sat @ _magnus_sawtooth(with_lag, w, ts, dm, lags, N)
    while todo.size and N < _N_MAX:
        cur = E_sat[todo] @ _magnus_sawtooth(with_lag, w, ts, dm, lags[todo], 2 * N)
        scale = np.maximum(1.0, np.max(np.sum(np.abs(cur), axis=-1), axis=-1))
        est = np.max(np.sum(np.abs(cur - prev), axis=-1), axis=-1) / 63.0
        M[todo], err[todo], steps[todo] = cur, est / scale, 2 * N
        keep = est > tol * scale
        todo, prev = todo[keep], cur[keep]
        N *= 2
    return M, err, steps


def _sampled_maps(a: _Args, lags: np.ndarray) -> np.ndarray:
    """Sampled-data monodromy matrices for the lags (all > 0, or all == 0) -> (B, n, n)."""
    with_lag = bool(lags[0] > 0.0)
    h = float(a.Ts)  # type: ignore[arg-type]
    N = a.n_samples
    tau = np.arange(N) * h
    (k,) = chunked(build_cps_sample_gain(), _CHUNK)(N, tau.reshape(N, 1), a.omega,
                                                     a.step_time, a.dT_min)  # fmt: skip
    k = k.ravel()
    f = _open_loop(with_lag)
    out = []
    for lag in lags:
        mats = f(omega=a.omega, dT=a.step_time, zmp_lag=float(lag))
        A_p, B_p = np.asarray(mats["A_p"]), np.asarray(mats["B_p"])
        C_m = np.asarray(mats["C_m"])
        n = A_p.shape[0]
        big = np.zeros((n + 1, n + 1))
        big[:n, :n], big[:n, n:] = A_p * h, B_p * h
        e = _expm_batch(big)
        Phi, Gam = e[:n, :n], e[:n, n:]
        GK = (Gam @ C_m)[None, :, :] * k[:, None, None]  # (N, n, n): Gamma k_cp(dT_k) C_m
        if not a.delay:
            per = Phi[None, :, :] + GK
        else:
            per = np.zeros((N, n + 1, n + 1))
            per[:, :n, :n] = Phi
            per[:, :n, n:] = Gam
            per[:, n, :n] = k[:, None] * C_m[0][None, :]
        out.append(_ordered_product(per))
    return np.stack(out)


def _maps(a: _Args, lags: np.ndarray, tol: float = MAGNUS_TOL) -> tuple[np.ndarray, np.ndarray]:
    """Maps for an array of lags (mixed zero / positive): list of matrices, error estimates.

    Zero and positive lags have different state dimensions, so the result is an object
    array of matrices when both occur.
    """
    lags = np.asarray(lags, dtype=float)
    out = np.empty(lags.size, dtype=object)
    err = np.zeros(lags.size)
    for sel in (lags == 0.0, lags > 0.0):
        if not np.any(sel):
            continue
        if a.Ts is None:
            M, e, _ = _continuous_maps(a.omega, a.step_time, a.dT_min, lags[sel], tol)
            err[sel] = e
        else:
            M = _sampled_maps(a, lags[sel])
        for i, m in zip(np.flatnonzero(sel), M, strict=True):
            out[i] = m
    return out, err


def _radius(mats: np.ndarray) -> np.ndarray:
    return np.array([float(np.max(np.abs(np.linalg.eigvals(m)))) for m in mats])


def _sort_multipliers(mu: np.ndarray) -> np.ndarray:
    """Descending modulus, then ascending argument (deterministic order)."""
    mu = np.asarray(mu, dtype=complex)
    return mu[np.lexsort((np.angle(mu), -np.abs(mu)))]


# --------------------------------------------------------------------------------------------
# public API: maps
# --------------------------------------------------------------------------------------------


def _readonly(m: np.ndarray) -> np.ndarray:
    out = np.array(m, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class CpsStepMap:
    """Monodromy matrix of the CPS loop over one step and its Floquet multipliers.

    Attributes
    ----------
    matrix : ndarray, shape (n, n)
        :math:`M`: state at the end of a step from the state at its start (:math:`\\xi_d = 0`).
    multipliers : ndarray of complex, shape (n,)
        Eigenvalues of :math:`M`, by descending modulus.
    state_names : tuple of str
        ``("x_c", "xi")``, ``("x_c", "xi", "p")``, plus ``"p_d_held"`` with ``delay``.
    omega, step_time, dT_min, zmp_lag : float
        [1/s], [s], [s], [s].
    Ts : float or None
        Control period [s]; None for the continuous loop.
    delay : bool
        One sample of computation delay (sampled loop only).
    error_estimate : float
        Continuous loop: Richardson estimate of the Magnus integrator's error, relative to
        :math:`\\max(1, \\|M\\|_\\infty)`; sampled loop: 0 (exact product).
    """

    matrix: np.ndarray
    multipliers: np.ndarray
    state_names: tuple[str, ...]
    omega: float
    step_time: float
    dT_min: float
    zmp_lag: float
    Ts: float | None
    delay: bool
    error_estimate: float

    def spectral_radius(self) -> float:
        """Largest multiplier modulus; the periodic loop is stable iff it is < 1."""
        return float(np.max(np.abs(self.multipliers)))

    def is_stable(self) -> bool:
        """True if every multiplier lies strictly inside the unit circle."""
        return self.spectral_radius() < 1.0

    def dominant(self) -> complex:
        """The multiplier of largest modulus."""
        return complex(self.multipliers[0])


def cps_floquet(
    omega: float,
    step_time: float,
    dT_min: float,
    zmp_lag: float = 0.0,
    Ts: float | None = None,
    *,
    delay: bool = False,
) -> CpsStepMap:
    """Step map and Floquet multipliers of the CPS loop (see the module docstring).

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    step_time : float
        Duration of the step (the phase) [s], > ``dT_min``.
    dT_min : float
        Lower saturation of CPS's dT [s], > 0.
    zmp_lag : float, optional
        First-order ZMP lag T of eq. (24) [s], >= 0 (0: ideal ZMP, states ``x_c, xi``).
    Ts : float, optional
        Control period [s] dividing ``step_time``; None (default) for the continuous loop.
    delay : bool, optional
        One sample of computation delay (needs ``Ts``).

    Returns
    -------
    CpsStepMap

    Raises
    ------
    InvalidParameterError
        ``step_time <= dT_min``, ``Ts`` not dividing ``step_time``, a negative or non-finite
        value, ``delay`` without ``Ts``.
    """
    a = _check_common(omega, step_time, dT_min, Ts, delay)
    t = _check_lag(zmp_lag, a.omega)
    mats, err = _maps(a, np.array([t]))
    M = np.asarray(mats[0], dtype=float)
    if not np.all(np.isfinite(M)):
        raise InvalidParameterError(
            "(omega, step_time, dT_min, zmp_lag)", (omega, step_time, dT_min, zmp_lag),
            "values for which the step map is finite",
        )  # fmt: skip
    names: tuple[str, ...] = ("x_c", "xi", "p") if t > 0.0 else ("x_c", "xi")
    if a.delay:
        names = (*names, "p_d_held")
    mu = _sort_multipliers(np.linalg.eigvals(M))
    mu.setflags(write=False)
    return CpsStepMap(_readonly(M), mu, names, a.omega, a.step_time, a.dT_min, t, a.Ts,
                      a.delay, float(err[0]))  # fmt: skip


def cps_step_map(
    omega: float,
    step_time: float,
    dT_min: float,
    zmp_lag: float = 0.0,
    Ts: float | None = None,
    *,
    delay: bool = False,
) -> np.ndarray:
    """Monodromy matrix of the CPS closed loop over one step (read-only array).

    States ``[x_c, xi]`` (``zmp_lag = 0``) or ``[x_c, xi, p]`` (eq. 25), plus the held ZMP
    command with ``delay``; :math:`\\xi_d = 0`. Parameters as :func:`cps_floquet`.
    """
    return cps_floquet(omega, step_time, dT_min, zmp_lag, Ts, delay=delay).matrix


def cps_multipliers(
    omega: float,
    step_time: float,
    dT_min: float,
    zmp_lag: float = 0.0,
    Ts: float | None = None,
    *,
    delay: bool = False,
) -> np.ndarray:
    """Floquet multipliers (eigenvalues of :func:`cps_step_map`), by descending modulus."""
    return cps_floquet(omega, step_time, dT_min, zmp_lag, Ts, delay=delay).multipliers


def cps_spectral_radius(
    omega: float,
    step_time: float,
    dT_min: float,
    zmp_lag: np.ndarray | float,
    Ts: float | None = None,
    *,
    delay: bool = False,
) -> np.ndarray:
    """Spectral radius of the step map for many lags at once (batched) [-].

    Parameters as :func:`cps_floquet`; ``zmp_lag`` may be an array (each >= 0) [s].

    Returns
    -------
    ndarray, shape of ``zmp_lag``
    """
    a = _check_common(omega, step_time, dT_min, Ts, delay)
    lags = np.atleast_1d(np.asarray(zmp_lag, dtype=float))
    for t in lags.ravel():
        _check_lag(t, a.omega)
    mats, _ = _maps(a, lags.ravel())
    return _radius(mats).reshape(np.shape(zmp_lag))


# --------------------------------------------------------------------------------------------
# public API: stable set in T
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LagCrossing:
    """A boundary of the stable set in T: a multiplier crosses the unit circle.

    Attributes
    ----------
    zmp_lag : float
        T at the crossing [s].
    kind : {"+1", "-1", "complex"}
        The crossing multiplier is real positive, real negative (period doubling), or a
        complex pair.
    multiplier : complex
        The crossing multiplier at ``zmp_lag`` (the one with non-negative imaginary part of a
        pair).
    loses_stability : bool
        True if the loop is stable just below ``zmp_lag`` and unstable just above.
    """

    zmp_lag: float
    kind: CrossingKind
    multiplier: complex
    loses_stability: bool

    @property
    def angle_deg(self) -> float:
        """Argument of the crossing multiplier [deg] (0 at +1, 180 at -1)."""
        return math.degrees(abs(math.atan2(self.multiplier.imag, self.multiplier.real)))


@dataclass(frozen=True, eq=False)
class CpsStableLags:
    """The set of ZMP lags T in ``[0, T_max]`` for which the CPS loop is stable.

    Attributes
    ----------
    intervals : tuple of (float, float)
        Disjoint stable intervals ``(lo, hi)`` [s], ascending (``lo = 0`` if stable at T = 0;
        ``hi = T_max`` if still stable there).
    crossings : tuple of LagCrossing
        Every boundary inside ``(0, T_max)``, ascending.
    omega, step_time, dT_min : float
    Ts : float or None
    delay : bool
    T_max : float
        Upper end of the scan [s].
    grid_step : float
        Spacing of the scan [s]: stable or unstable windows narrower than this may be missed.
    scan_lags, scan_radius : ndarray
        The scan: T values [s] and the spectral radius of the step map there [-] (accurate
        to about 1e-8 for the continuous loop; the boundaries are refined at full accuracy).
    """

    intervals: tuple[tuple[float, float], ...]
    crossings: tuple[LagCrossing, ...]
    omega: float
    step_time: float
    dT_min: float
    Ts: float | None
    delay: bool
    T_max: float
    grid_step: float
    scan_lags: np.ndarray
    scan_radius: np.ndarray

    @property
    def first_limit(self) -> float:
        """Smallest T at which the loop loses stability (0 if unstable at T = 0, ``inf`` if
        stable on the whole scan)."""
        if not self.intervals or self.intervals[0][0] > 0.0:
            return 0.0
        hi = self.intervals[0][1]
        return math.inf if hi >= self.T_max else hi

    @property
    def first_crossing(self) -> LagCrossing | None:
        """The crossing at :attr:`first_limit` (None if there is none)."""
        for c in self.crossings:
            if c.loses_stability:
                return c
        return None

    def contains(self, zmp_lag: float) -> bool:
        """True if ``zmp_lag`` lies in a stable interval."""
        return any(lo <= zmp_lag < hi for lo, hi in self.intervals)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "intervals_s": [list(iv) for iv in self.intervals],
            "crossings": [
                {"zmp_lag_s": c.zmp_lag, "kind": c.kind, "multiplier": c.multiplier,
                 "loses_stability": c.loses_stability} for c in self.crossings
            ],
            "first_limit_s": self.first_limit,
            "omega_per_s": self.omega, "step_time_s": self.step_time, "dT_min_s": self.dT_min,
            "Ts_s": self.Ts, "delay": self.delay, "T_max_s": self.T_max,
            "grid_step_s": self.grid_step,
        }  # fmt: skip


def _classify(mu: np.ndarray) -> tuple[CrossingKind, complex]:
    k = int(np.argmin(np.abs(np.abs(mu) - 1.0)))
    m = complex(mu[k])
    if abs(m.imag) <= _REAL_TOL * max(abs(m), 1e-300):
        return ("+1" if m.real > 0.0 else "-1"), complex(m.real, 0.0)
    return "complex", complex(m.real, abs(m.imag))


def _illinois(a: _Args, x0: np.ndarray, x1: np.ndarray, f0: np.ndarray, f1: np.ndarray,
              xtol: float) -> np.ndarray:
    """Roots of rho(T) - 1 in the brackets [x0, x1], all at once (Illinois regula falsi).

    Superlinear, and the bracket is kept: stops when its width is below ``xtol`` or
    :math:`\rho = 1` to round-off; returns the last iterate (the end with the smaller
    :math:`|\rho - 1|`).
    """
    A, FA, B, FB = x0.copy(), f0.copy(), x1.copy(), f1.copy()
    active = np.ones(A.size, dtype=bool)
    for _ in range(200):
        active &= (np.abs(B - A) > xtol) & (FB != 0.0)
        if not np.any(active):
            break
        i = np.flatnonzero(active)
        C = B[i] - FB[i] * (B[i] - A[i]) / (FB[i] - FA[i])
        mats, _ = _maps(a, C)
        FC = _radius(mats) - 1.0
        flip = FC * FB[i] < 0.0
        A[i] = np.where(flip, B[i], A[i])
        FA[i] = np.where(flip, FB[i], 0.5 * FA[i])
        B[i], FB[i] = C, FC
    return np.where(np.abs(FB) <= np.abs(FA), B, A)


def cps_stable_lags(
    omega: float,
    step_time: float,
    dT_min: float,
    Ts: float | None = None,
    *,
    delay: bool = False,
    T_max: float | None = None,
    n_grid: int = 400,
    xtol: float = 1e-12,
) -> CpsStableLags:
    """The stable set of the CPS loop in the ZMP lag T, as intervals, with its crossings.

    Scans T on ``n_grid`` equidistant points of ``(0, T_max]`` (plus T = 0) and refines every
    change of stability (spectral radius crossing 1) to ``xtol`` by regula falsi (Illinois),
    all brackets at once.

    Parameters
    ----------
    omega, step_time, dT_min, Ts, delay
        As :func:`cps_floquet`.
    T_max : float, optional
        Upper end of the scan [s], default :math:`2/\\omega` (the continuous loop is unstable
        for every :math:`T > 1/\\omega`).
    n_grid : int, optional
        Scan points (>= 8).
    xtol : float, optional
        Width of the final brackets [s] (> 0).

    Returns
    -------
    CpsStableLags
    """
    a = _check_common(omega, step_time, dT_min, Ts, delay)
    t_hi = 2.0 / a.omega if T_max is None else check_positive(T_max, "T_max", "s")
    if isinstance(n_grid, bool) or not isinstance(n_grid, int | np.integer) or n_grid < 8:
        raise InvalidParameterError("n_grid", n_grid, "an integer >= 8")
    _check_lag(t_hi / n_grid, a.omega)
    tol = check_positive(xtol, "xtol", "s")
    grid = np.linspace(0.0, t_hi, int(n_grid) + 1)
    # the scan only needs the side of 1 (|rho - 1| >> 1e-8 except next to a boundary, which
    # the refinement then resolves at full accuracy)
    mats, _ = _maps(a, grid, _SCAN_TOL)
    radius = _radius(mats)
    stable = radius < 1.0
    idx = np.flatnonzero(stable[1:] != stable[:-1])
    s_lo = stable[idx]
    roots = _illinois(a, grid[idx], grid[idx + 1], radius[idx] - 1.0, radius[idx + 1] - 1.0,
                      tol)  # fmt: skip
    crossings = []
    if roots.size:
        r_mats, _ = _maps(a, roots)
        for r, m, s in zip(roots, r_mats, s_lo, strict=True):
            kind, mu = _classify(np.linalg.eigvals(m))
            crossings.append(LagCrossing(float(r), kind, mu, bool(s)))
    intervals: list[tuple[float, float]] = []
    start = 0.0 if stable[0] else None
    for c in crossings:
        if c.loses_stability and start is not None:
            intervals.append((start, c.zmp_lag))
            start = None
        elif not c.loses_stability:
            start = c.zmp_lag
    if start is not None:
        intervals.append((start, t_hi))
    grid.setflags(write=False)
    radius.setflags(write=False)
    return CpsStableLags(tuple(intervals), tuple(crossings), a.omega, a.step_time, a.dT_min,
                         a.Ts, a.delay, t_hi, float(grid[1] - grid[0]), grid, radius)  # fmt: skip


def cps_lag_limit(
    omega: float,
    step_time: float,
    dT_min: float,
    Ts: float | None = None,
    *,
    delay: bool = False,
    T_max: float | None = None,
    n_grid: int = 400,
    xtol: float = 1e-12,
) -> float:
    """Smallest ZMP lag T at which a Floquet multiplier of the CPS loop leaves the unit circle.

    Parameters as :func:`cps_stable_lags`. Returns 0.0 if the loop is unstable already at
    T = 0, ``inf`` if it is stable on the whole scan ``(0, T_max]``.
    """
    return cps_stable_lags(omega, step_time, dT_min, Ts, delay=delay, T_max=T_max,
                           n_grid=n_grid, xtol=xtol).first_limit  # fmt: skip


# --------------------------------------------------------------------------------------------
# closed forms (own derivation, plain NumPy / SciPy: what the CasADi-derived maps are checked
# against)
# --------------------------------------------------------------------------------------------


def closed_form_cps_xi_multiplier(omega: float, step_time: float, dT_min: float) -> float:
    """CP multiplier of the continuous CPS loop without lag (module docstring).

    :math:`\\mu_\\xi = \\frac{1 - e^{-\\omega dT_{min}}}{1 - e^{-\\omega t_{step}}}
    \\exp(-\\omega dT_{min}/(e^{\\omega dT_{min}} - 1))`, in (0, 1).
    """
    a = _check_common(omega, step_time, dT_min, None, False)
    w, ts, dm = a.omega, a.step_time, a.dT_min
    return float(math.expm1(-w * dm) / math.expm1(-w * ts) * math.exp(-w * dm / math.expm1(w * dm)))


def closed_form_cps_sampled_xi_multiplier(
    omega: float, step_time: float, dT_min: float, Ts: float
) -> float:
    """CP multiplier of the sampled CPS loop without lag and delay.

    :math:`\\prod_{k=0}^{N-1} (b_k - a)/(b_k - 1) = \\prod_k (1 - (e^{\\omega T_s} - 1) /
    (e^{\\omega dT_k} - 1))` with :math:`dT_k = \\max(t_{step} - k T_s, dT_{min})`.
    """
    a = _check_common(omega, step_time, dT_min, Ts, False)
    k = np.arange(a.n_samples)
    dT = np.maximum(a.step_time - k * float(a.Ts), a.dT_min)  # type: ignore[operator]
    f = 1.0 - math.expm1(a.omega * float(a.Ts)) / np.expm1(a.omega * dT)  # type: ignore[arg-type]
    return float(np.prod(f))


def closed_form_cps_det(omega: float, step_time: float, zmp_lag: float) -> float:
    """Liouville: :math:`\\det M = e^{t_{step} \\operatorname{tr} A} = e^{-t_{step}/T}`
    (continuous loop with lag, states ``x_c, xi, p``)."""
    w = check_positive(omega, "omega", "1/s")
    ts = check_positive(step_time, "step_time", "s")
    t = check_positive(zmp_lag, "zmp_lag", "s")
    _ = w
    return math.exp(-ts / t)


def closed_form_cps_block_det(omega: float, step_time: float, zmp_lag: float) -> float:
    """Determinant of the :math:`(\\xi, p)` block of :math:`M`: :math:`e^{(\\omega - 1/T)
    t_{step}}` (> 1 for :math:`T > 1/\\omega`: unstable)."""
    w = check_positive(omega, "omega", "1/s")
    ts = check_positive(step_time, "step_time", "s")
    t = check_positive(zmp_lag, "zmp_lag", "s")
    return math.exp((w - 1.0 / t) * ts)


def _eq26(w: float, dT: float, t: float) -> np.ndarray:
    """Eq. (26) typed in (closed-form side): A of [x_c, xi, p] with b = e^{omega dT}."""
    K = 1.0 / -math.expm1(-w * dT)  # -b/(1-b)
    return np.array([[-w, w, 0.0], [0.0, w, -w], [0.0, K / t, -1.0 / t]])


def _quad(f: Any, a: float, b: float) -> float:
    val, _ = quad(f, a, b, epsabs=0.0, epsrel=2e-14, limit=400)
    return float(val)


def closed_form_cps_step_map(
    omega: float, step_time: float, dT_min: float, zmp_lag: float = 0.0
) -> np.ndarray:
    """The continuous step map from the exact solution (module docstring), no CasADi.

    Without lag fully in closed form; with lag the saw tooth from the hypergeometric
    solutions (two quadratures, ``scipy.integrate.quad`` to 2e-14 relative) and the
    saturated segment from ``scipy.linalg.expm`` of eq. (26) typed in.

    Parameters
    ----------
    omega, step_time, dT_min, zmp_lag
        As :func:`cps_floquet` [1/s], [s], [s], [s].

    Returns
    -------
    ndarray, shape (2, 2) or (3, 3)
    """
    a = _check_common(omega, step_time, dT_min, None, False)
    t = _check_lag(zmp_lag, a.omega)
    w, ts, dm = a.omega, a.step_time, a.dT_min
    u0, u1 = math.exp(-w * ts), math.exp(-w * dm)
    if t == 0.0:
        # saw tooth: xi = xi0 (1-u)/(1-u0); x_c(tau1) = (u0/u1) x0 + (1/u1) int xi du
        r = -math.expm1(-w * dm) / -math.expm1(-w * ts)  # (1-u1)/(1-u0)
        j = ((u1 - u0) - 0.5 * (u1 * u1 - u0 * u0)) / (u1 * (1.0 - u0))
        lam = w / -math.expm1(w * dm)  # omega/(1-b), b = e^{omega dT_min}
        e_lam, e_w = math.exp(lam * dm), math.exp(-w * dm)
        # saturated (LTI): x_c += xi1 * omega (e^{lam dm} - e^{-w dm})/(lam + w), written
        # with expm1(z)/z so that lam = -omega (dT_min = ln 2/omega) is no 0/0
        z = (lam + w) * dm
        g = w * e_w * dm * (math.expm1(z) / z if z != 0.0 else 1.0)
        return np.array([[e_w * (u0 / u1), e_w * j + g * r], [0.0, e_lam * r]])
    c = 1.0 / (w * t)
    wmax = math.log(u1 / u0)  # = omega (ts - dm)

    # substitute v = u0 e^x, x in [0, wmax]: (v/u0)^{-c} (1-v)^{-2} dv = e^{-c x} v (1-v)^{-2} dx
    def g_of(x: float) -> float:
        v = u0 * math.exp(x)
        return math.exp(-c * x) * v / (1.0 - v) ** 2

    I1 = _quad(g_of, 0.0, wmax)

    def gq(x: float) -> float:
        v = u0 * math.exp(x)
        return g_of(x) * (u1 - v) * (1.0 - 0.5 * (u1 + v))

    J2 = _quad(gq, 0.0, wmax)
    J1 = (u1 - u0) - 0.5 * (u1 * u1 - u0 * u0)

    def Y(u: float, I_u: float) -> np.ndarray:
        return np.array([[1.0 - u, (1.0 - u) * I_u],
                         [1.0, I_u - u * (u / u0) ** (-c) / (1.0 - u)]])  # fmt: skip

    Y0_inv = np.linalg.inv(Y(u0, 0.0))
    phi_xp = Y(u1, I1) @ Y0_inv
    row = np.array([J1, J2]) @ Y0_inv / u1
    saw = np.zeros((3, 3))
    saw[0, 0] = u0 / u1
    saw[0, 1:] = row
    saw[1:, 1:] = phi_xp
    return expm(_eq26(w, dm, t) * dm) @ saw
