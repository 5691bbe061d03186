r"""Figures of the verification: the paper's Figs. 11 and 12 and the sampled-data limits.

* Fig. 11: real and imaginary parts of :math:`\lambda_{1,2}` of (26) over dT for
  :math:`T = 0.05` s, :math:`\omega = 3.1421` 1/s. Lines: closed form (27); markers: poles of
  the CasADi-derived model from python-control. Marked: :math:`dT_{crit}` (28), the real part
  (29) below it and the limits (30), (31).
* Fig. 12: :math:`dT_{crit}(T)` (28) for several :math:`\omega`, with the values found by
  bisection on the model's poles (:func:`verification.analysis.critical_dT_from_poles`) and
  the small-T asymptote :math:`4T`.
* Sampled-data limits (beyond the paper): largest stable ZMP lag T and smallest stable dT of
  the ZOH loop over the control period :math:`T_s`, without and with one sample of delay,
  against the continuous limits :math:`T < 1/\omega` and :math:`dT > 0`.

Each figure has a ``*_data`` function (the numbers, a frozen dataclass the verification also
turns into claims) and a ``plot_*`` function (Matplotlib, object-oriented API with the Agg
canvas: no pyplot state, no display needed).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy.optimize import linear_sum_assignment

from cpmodel.cp_control import cp_gain
from verification.analysis import (
    closed_form_discrete_dT_limit,
    closed_form_poles,
    closed_loop_poles,
    critical_dT,
    critical_dT_from_poles,
    discrete_dT_limit,
    discrete_lag_limit,
)

__all__ = [
    "DiscreteLimitsData",
    "Fig11Data",
    "Fig12Data",
    "discrete_limits_data",
    "fig11_data",
    "fig12_data",
    "match_poles",
    "plot_discrete_limits",
    "plot_fig11",
    "plot_fig12",
]

FIG11_OMEGA = 3.1421  # [1/s], paper Fig. 11
FIG11_ZMP_LAG = 0.05  # [s], paper Fig. 11


def match_poles(reference: np.ndarray, computed: np.ndarray) -> np.ndarray:
    """Reorder ``computed`` to match ``reference`` one-to-one (minimum total distance).

    Both are 1-D complex arrays of equal length; returns ``computed`` permuted so that
    ``computed[i]`` is the pole assigned to ``reference[i]``.
    """
    ref = np.asarray(reference, dtype=complex).ravel()
    comp = np.asarray(computed, dtype=complex).ravel()
    cost = np.abs(ref[:, None] - comp[None, :])
    rows, cols = linear_sum_assignment(cost)
    out = np.empty_like(ref)
    out[rows] = comp[cols]
    return out


def _save(fig: Figure, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=120)
    return path


# --------------------------------------------------------------------------------------------
# Fig. 11
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Fig11Data:
    """Poles :math:`\\lambda_{+}, \\lambda_{-}` of (26) over dT.

    Attributes
    ----------
    omega, zmp_lag : float
        [1/s], [s].
    dT : ndarray, shape (N,)
        [s].
    closed_form : ndarray of complex, shape (N, 2)
        ``[lambda_+, lambda_-]`` of (27) [1/s].
    computed : ndarray of complex, shape (N, 2)
        Poles of the model, matched to ``closed_form`` (the third pole, matched to
        :math:`-\\omega`, is in ``computed_lambda3``) [1/s].
    computed_lambda3 : ndarray of complex, shape (N,)
        [1/s].
    dT_crit : float
        Eq. (28) [s].
    """

    omega: float
    zmp_lag: float
    dT: np.ndarray
    closed_form: np.ndarray
    computed: np.ndarray
    computed_lambda3: np.ndarray
    dT_crit: float


def fig11_data(
    omega: float = FIG11_OMEGA,
    zmp_lag: float = FIG11_ZMP_LAG,
    dT_values: Sequence[float] | np.ndarray | None = None,
) -> Fig11Data:
    """Compute the data of Fig. 11 (default: 200 values of dT in [0.005, 1.0] s)."""
    dT = np.linspace(0.005, 1.0, 200) if dT_values is None else np.asarray(dT_values, float)
    cf = np.empty((dT.size, 2), dtype=complex)
    comp = np.empty((dT.size, 2), dtype=complex)
    lam3 = np.empty(dT.size, dtype=complex)
    for i, d in enumerate(dT):
        ref = closed_form_poles(omega, float(d), zmp_lag)
        got = match_poles(ref, closed_loop_poles(omega, float(d), zmp_lag))
        cf[i], comp[i], lam3[i] = ref[:2], got[:2], got[2]
    return Fig11Data(
        float(omega), float(zmp_lag), dT, cf, comp, lam3, critical_dT(omega, zmp_lag)
    )


def plot_fig11(data: Fig11Data, path: Path) -> Path:
    """Plot Fig. 11 (Re and Im of :math:`\\lambda_{1,2}` over dT) to ``path`` (PNG)."""
    fig = Figure(figsize=(7.0, 6.0))
    ax_re, ax_im = fig.subplots(2, 1, sharex=True)
    w, T, dc = data.omega, data.zmp_lag, data.dT_crit
    every = max(1, data.dT.size // 40)
    for k, (label, color) in enumerate([("+", "C0"), ("−", "C1")]):
        ax_re.plot(data.dT, data.closed_form[:, k].real, color=color,
                   label=f"eq. (27), '{label}' root")
        ax_im.plot(data.dT, data.closed_form[:, k].imag, color=color,
                   label=f"eq. (27), '{label}' root")
        ax_re.plot(data.dT[::every], data.computed[::every, k].real, "o", color=color, ms=3,
                   mfc="none", label=f"python-control on CasADi model ('{label}')")
        ax_im.plot(data.dT[::every], data.computed[::every, k].imag, "o", color=color, ms=3,
                   mfc="none")
    below = data.dT[data.dT < dc]
    ax_re.plot(below, np.full(below.size, 0.5 * (w - 1.0 / T)), "k:", lw=2,
               label=r"eq. (29): $(\omega - 1/T)/2$")
    ax_re.axhline(w - 1.0 / T, color="gray", ls="--", lw=1,
                  label=r"eq. (30)/(31) limits: $\omega - 1/T$ and $0$")
    ax_re.axhline(0.0, color="gray", ls="--", lw=1)
    for ax in (ax_re, ax_im):
        ax.axvline(dc, color="r", lw=1)
        ax.grid(True, alpha=0.3)
    ax_re.text(dc, 0.6, f"  dT_crit = {dc:.4f} s (eq. 28)", color="r", va="center",
               transform=ax_re.get_xaxis_transform())
    ax_re.set_ylabel(r"Re $\lambda_{1,2}$ [1/s]")
    ax_im.set_ylabel(r"Im $\lambda_{1,2}$ [1/s]")
    ax_im.set_xlabel("dT [s]")
    ax_re.set_title(f"Fig. 11: eigenvalues of (26), T = {T:g} s, ω = {w:g} 1/s")
    ax_re.legend(fontsize=7, loc="lower right")
    ax_im.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return _save(fig, path)


# --------------------------------------------------------------------------------------------
# Fig. 12
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Fig12Data:
    """:math:`dT_{crit}` over T for several :math:`\\omega`.

    Attributes
    ----------
    omegas : tuple of float
        [1/s].
    T_lines : tuple of ndarray
        Dense T values per omega, in :math:`[0, 0.95/\\omega]` [s].
    dT_crit_lines : tuple of ndarray
        Eq. (28) on ``T_lines`` [s].
    T_points : ndarray
        T values of the bisection markers [s] (those with :math:`\\omega T < 0.95`).
    dT_crit_formula : ndarray, shape (n_omega, n_points)
        Eq. (28) at ``T_points`` [s] (NaN-free: points with :math:`\\omega T \\ge 0.95` are
        left out of ``mask`` and hold 0).
    dT_crit_bisection : ndarray, shape (n_omega, n_points)
        :func:`critical_dT_from_poles` at ``T_points`` [s] (0 where not ``mask``).
    mask : ndarray of bool, shape (n_omega, n_points)
        Where the point is evaluated.
    """

    omegas: tuple[float, ...]
    T_lines: tuple[np.ndarray, ...]
    dT_crit_lines: tuple[np.ndarray, ...]
    T_points: np.ndarray
    dT_crit_formula: np.ndarray
    dT_crit_bisection: np.ndarray
    mask: np.ndarray


def fig12_data(
    omegas: Sequence[float] = (2.5, 3.1421, 3.5018, 4.5),
    T_points: Sequence[float] = (0.01, 0.03, 0.05, 0.1, 0.15, 0.2, 0.25),
) -> Fig12Data:
    """Compute the data of Fig. 12."""
    tp = np.asarray(T_points, dtype=float)
    lines_T, lines_d = [], []
    formula = np.zeros((len(omegas), tp.size))
    bis = np.zeros_like(formula)
    mask = np.zeros(formula.shape, dtype=bool)
    for i, w in enumerate(omegas):
        t = np.linspace(0.0, 0.95 / w, 200)
        lines_T.append(t)
        lines_d.append(np.array([critical_dT(w, float(x)) for x in t]))
        for j, x in enumerate(tp):
            if w * x < 0.95:
                mask[i, j] = True
                formula[i, j] = critical_dT(w, float(x))
                bis[i, j] = critical_dT_from_poles(w, float(x))
    return Fig12Data(
        tuple(float(w) for w in omegas), tuple(lines_T), tuple(lines_d), tp, formula, bis, mask
    )


def plot_fig12(data: Fig12Data, path: Path) -> Path:
    """Plot Fig. 12 (:math:`dT_{crit}` over T for several :math:`\\omega`) to ``path``."""
    fig = Figure(figsize=(7.0, 4.8))
    ax = fig.subplots()
    for i, w in enumerate(data.omegas):
        color = f"C{i}"
        ax.plot(data.T_lines[i], data.dT_crit_lines[i], color=color,
                label=f"eq. (28), ω = {w:g} 1/s")
        m = data.mask[i]
        ax.plot(data.T_points[m], data.dT_crit_bisection[i, m], "o", color=color, mfc="none",
                ms=5)
        ax.axvline(1.0 / w, color=color, ls=":", lw=0.8)
    t = np.linspace(0.0, max(x[-1] for x in data.T_lines), 50)
    ax.plot(t, 4.0 * t, "k--", lw=1, label="slope 4 (small-T asymptote)")
    ax.plot([], [], "ko", mfc="none", label="bisection on poles of the CasADi model")
    ax.set_ylim(0.0, 2.0)
    ax.set_xlim(0.0, t[-1] * 1.02)
    ax.set_xlabel("T [s]")
    ax.set_ylabel(r"$dT_{crit}$ [s]")
    ax.set_title(r"Fig. 12: $dT_{crit}$ over T (dotted: $T = 1/\omega$)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return _save(fig, path)


# --------------------------------------------------------------------------------------------
# sampled-data limits
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DiscreteLimitsData:
    """Stability limits of the sampled loop over the control period.

    Attributes
    ----------
    omega, dT, zmp_lag : float
        Operating point of the T-limit (``dT``) and of the dT-limit with lag (``zmp_lag``).
    Ts : ndarray
        Control periods [s].
    T_limit, T_limit_delay : ndarray
        :func:`discrete_lag_limit` without / with one sample of delay [s].
    dT_limit_T0, dT_limit_T0_delay : ndarray
        :func:`discrete_dT_limit` with T = 0 [s].
    dT_limit_T0_closed_form, dT_limit_T0_delay_closed_form : ndarray
        :func:`closed_form_discrete_dT_limit` [s].
    dT_limit_lag, dT_limit_lag_delay : ndarray
        :func:`discrete_dT_limit` with ``zmp_lag`` [s].
    """

    omega: float
    dT: float
    zmp_lag: float
    Ts: np.ndarray
    T_limit: np.ndarray
    T_limit_delay: np.ndarray
    dT_limit_T0: np.ndarray
    dT_limit_T0_delay: np.ndarray
    dT_limit_T0_closed_form: np.ndarray
    dT_limit_T0_delay_closed_form: np.ndarray
    dT_limit_lag: np.ndarray
    dT_limit_lag_delay: np.ndarray


def discrete_limits_data(
    omega: float = 3.5018,
    dT: float = 0.05,
    zmp_lag: float = 0.05,
    Ts_values: Sequence[float] = (2.5e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2),
) -> DiscreteLimitsData:
    """Compute the sampled-data stability limits over ``Ts_values``."""
    ts = np.asarray(Ts_values, dtype=float)

    def each(f: Callable[[float], float]) -> np.ndarray:
        return np.array([f(float(x)) for x in ts])

    return DiscreteLimitsData(
        float(omega), float(dT), float(zmp_lag), ts,
        each(lambda x: discrete_lag_limit(omega, dT, x)),
        each(lambda x: discrete_lag_limit(omega, dT, x, delay=True)),
        each(lambda x: discrete_dT_limit(omega, 0.0, x)),
        each(lambda x: discrete_dT_limit(omega, 0.0, x, delay=True)),
        each(lambda x: closed_form_discrete_dT_limit(omega, x)),
        each(lambda x: closed_form_discrete_dT_limit(omega, x, delay=True)),
        each(lambda x: discrete_dT_limit(omega, zmp_lag, x)),
        each(lambda x: discrete_dT_limit(omega, zmp_lag, x, delay=True)),
    )


def plot_discrete_limits(data: DiscreteLimitsData, path: Path) -> Path:
    """Plot the sampled-data stability limits (T-limit and dT-limit over Ts) to ``path``."""
    fig = Figure(figsize=(10.0, 4.2))
    ax_t, ax_d = fig.subplots(1, 2)
    w, d = data.omega, data.dT
    ts_ms = data.Ts * 1e3
    K = cp_gain(w, d)
    ax_t.axhline(1.0 / w, color="k", lw=1, label=r"continuous: $T < 1/\omega$")
    ax_t.plot(ts_ms, data.T_limit, "o-", color="C0", label="ZOH, no delay")
    ax_t.plot(ts_ms, data.T_limit_delay, "s-", color="C1", label="ZOH + 1 sample delay")
    ax_t.plot(ts_ms, 1.0 / w - K * 0.5 * data.Ts, "k--", lw=0.8, zorder=3,
              label=r"first order: $1/\omega - K T_s/2$, $1/\omega - 3K T_s/2$")
    ax_t.plot(ts_ms, 1.0 / w - K * 1.5 * data.Ts, "k--", lw=0.8, zorder=3)
    ax_t.set_xscale("log")
    ax_t.set_xlabel("control period Ts [ms]")
    ax_t.set_ylabel("largest stable ZMP lag T [s]")
    ax_t.set_title(f"ω = {w:g} 1/s, dT = {d:g} s")
    ax_d.plot(ts_ms, data.dT_limit_T0_closed_form * 1e3, "-", color="C0",
              label=r"T = 0: $\ln((1+e^{\omega T_s})/2)/\omega$")
    ax_d.plot(ts_ms, data.dT_limit_T0 * 1e3, "o", color="C0", mfc="none",
              label="T = 0, bisection")
    ax_d.plot(ts_ms, data.dT_limit_T0_delay_closed_form * 1e3, "-", color="C1",
              label=r"T = 0, delay: $-\ln(2-e^{\omega T_s})/\omega$")
    ax_d.plot(ts_ms, data.dT_limit_T0_delay * 1e3, "s", color="C1", mfc="none",
              label="T = 0, delay, bisection")
    ax_d.plot(ts_ms, data.dT_limit_lag * 1e3, "^-", color="C2",
              label=f"T = {data.zmp_lag:g} s")
    ax_d.plot(ts_ms, data.dT_limit_lag_delay * 1e3, "v-", color="C3",
              label=f"T = {data.zmp_lag:g} s, delay")
    ax_d.set_xscale("log")
    ax_d.set_yscale("log")
    ax_d.set_xlabel("control period Ts [ms]")
    ax_d.set_ylabel("smallest stable dT [ms] (continuous: 0)")
    ax_d.set_title(f"ω = {w:g} 1/s")
    for ax in (ax_t, ax_d):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Sampled-data CP loop: stability limits vs. the continuous analysis")
    fig.tight_layout()
    return _save(fig, path)
