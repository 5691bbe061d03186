r"""Figures of the CPS Floquet analysis (beyond the paper), in the style of Figs. 11 and 12.

* ``fig_cps_multipliers.png`` (Fig. 11 style): modulus and argument of the Floquet
  multipliers of the CPS step map over the ZMP lag T on the benchmark plan (continuous loop,
  sampled at 1 ms, and with one sample of delay), with the CPS limits and CPT's limit
  :math:`1/\omega` (and CPT's sampled limit) drawn.
* ``fig_cps_lag_maps.png`` (Fig. 12 style): the spectral radius over (T, step_time) and over
  (T, dT_min), the boundary :math:`\rho = 1`, the first limit per row marked by the kind of
  the crossing multiplier, and :math:`T = 1/\omega`.
* ``fig_cps_walk.png``: the long walk's per-step deviation (simulation) against
  :math:`M^j d_0` (map), and the benchmark's CPS lag sweep with and without the support
  polygon next to the limit.

``*_data`` functions compute the numbers (frozen dataclasses), ``plot_*`` draw them with the
object-oriented Matplotlib API on the Agg canvas.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from verification.cps_stability import CpsStableLags, cps_multipliers, cps_stable_lags
from verification.cps_walk import BenchmarkGap, CpsWalk

__all__ = [
    "CpsLagMapData",
    "CpsMultiplierData",
    "cps_lag_map_data",
    "cps_multiplier_data",
    "plot_cps_lag_maps",
    "plot_cps_multipliers",
    "plot_cps_walk",
]

_KIND_STYLE = {"-1": ("v", "C3", "crossing at −1"), "+1": ("^", "C2", "crossing at +1"),
               "complex": ("o", "C0", "complex pair crossing"), "none": ("x", "k", "none")}


def _save(fig: Figure, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=120)
    return path


@dataclass(frozen=True, eq=False)
class CpsMultiplierData:
    """Floquet multipliers over T at one (omega, step_time, dT_min).

    Attributes
    ----------
    lags : ndarray, shape (N,)
        [s].
    continuous, sampled, sampled_delay : ndarray of complex
        Multipliers per T, shapes (N, 3), (N, 3), (N, 4) (descending modulus).
    limits : dict
        ``"continuous"``, ``"sampled"``, ``"delay"`` CPS limits and ``"cpt"`` (1/omega),
        ``"cpt_sampled"`` [s].
    omega, step_time, dT_min, Ts : float
    """

    lags: np.ndarray
    continuous: np.ndarray
    sampled: np.ndarray
    sampled_delay: np.ndarray
    limits: dict[str, float]
    omega: float
    step_time: float
    dT_min: float
    Ts: float


def cps_multiplier_data(
    omega: float, step_time: float, dT_min: float, lags: Sequence[float], Ts: float,
    limits: dict[str, float],
) -> CpsMultiplierData:
    """Multipliers of the continuous, sampled and delayed maps at ``lags`` (each > 0)."""
    lg = np.asarray(lags, dtype=float)
    c = np.array([cps_multipliers(omega, step_time, dT_min, t) for t in lg])
    s = np.array([cps_multipliers(omega, step_time, dT_min, t, Ts) for t in lg])
    d = np.array([cps_multipliers(omega, step_time, dT_min, t, Ts, delay=True) for t in lg])
    return CpsMultiplierData(lg, c, s, d, dict(limits), float(omega), float(step_time),
                             float(dT_min), float(Ts))  # fmt: skip


def plot_cps_multipliers(data: CpsMultiplierData, path: Path) -> Path:
    """Plot |mu| and arg(mu) over T (Fig. 11 style) to ``path``."""
    fig = Figure(figsize=(7.5, 6.2))
    ax_m, ax_a = fig.subplots(2, 1, sharex=True)
    for arr, mk, col, lab in ((data.continuous, "-", "C0", "continuous (Magnus, CasADi A(τ))"),
                              (data.sampled, "o", "C1", f"sampled Ts = {data.Ts * 1e3:g} ms"),
                              (data.sampled_delay, "x", "C2", "sampled + 1 sample delay")):
        for j in range(arr.shape[1]):
            kw = {"label": lab} if j == 0 else {}
            if mk == "-":
                ax_m.plot(data.lags, np.abs(arr[:, j]), ".", color=col, ms=4, **kw)
                ax_a.plot(data.lags, np.angle(arr[:, j]) / math.pi, ".", color=col, ms=4)
            else:
                every = max(1, data.lags.size // 30)
                ax_m.plot(data.lags[::every], np.abs(arr[::every, j]), mk, color=col, ms=3.5,
                          mfc="none", **kw)  # fmt: skip
                ax_a.plot(data.lags[::every], np.angle(arr[::every, j]) / math.pi, mk,
                          color=col, ms=3.5, mfc="none")  # fmt: skip
    ax_m.axhline(1.0, color="k", lw=1)
    lim = data.limits
    for key, col, ls, lab in (("continuous", "C0", "-", "CPS limit, continuous"),
                              ("sampled", "C1", "--", "CPS limit, sampled"),
                              ("delay", "C2", ":", "CPS limit, sampled + delay"),
                              ("cpt", "k", "-", "CPT: T < 1/ω"),
                              ("cpt_sampled", "gray", "--", "CPT sampled (dT = dT_min)")):
        if key in lim and math.isfinite(lim[key]):
            for ax in (ax_m, ax_a):
                ax.axvline(lim[key], color=col, ls=ls, lw=1,
                           label=f"{lab}: {lim[key]:.4f} s" if ax is ax_m else None)
    ax_m.set_yscale("log")
    ax_m.set_ylim(1e-4, 10.0)  # the held command's multiplier is ~0 (below the axis)
    ax_m.set_ylabel("|μ| of the step map")
    ax_a.set_ylabel("arg μ / π")
    ax_a.set_xlabel("ZMP lag T [s]")
    ax_m.set_title(f"CPS Floquet multipliers: ω = {data.omega:.4f} 1/s, step {data.step_time:g}"
                   f" s, dT_min = {data.dT_min:g} s")
    ax_m.legend(fontsize=6.5, loc="lower right")
    for ax in (ax_m, ax_a):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


@dataclass(frozen=True, eq=False)
class CpsLagMapData:
    """Stable sets over a second parameter (step time or dT_min).

    Attributes
    ----------
    parameter : str
        ``"step_time"`` or ``"dT_min"``.
    values : ndarray
        Its values [s].
    sets : tuple of CpsStableLags
        One per value (their scans are the figure's rows).
    """

    parameter: str
    values: np.ndarray
    sets: tuple[CpsStableLags, ...]


def cps_lag_map_data(
    omega: float, parameter: str, values: Sequence[float], *, step_time: float = 0.8,
    dT_min: float = 0.05, T_max: float | None = None, n_grid: int = 120,
) -> CpsLagMapData:
    """Continuous stable sets over ``values`` of ``parameter`` ("step_time" or "dT_min")."""
    sets = []
    for v in values:
        ts, dm = (v, dT_min) if parameter == "step_time" else (step_time, v)
        sets.append(cps_stable_lags(omega, ts, dm, T_max=T_max, n_grid=n_grid))
    return CpsLagMapData(parameter, np.asarray(values, dtype=float), tuple(sets))


def _panel(ax: object, data: CpsLagMapData, fig: Figure) -> None:
    lags = data.sets[0].scan_lags
    rad = np.array([s.scan_radius for s in data.sets])
    lr = np.log10(np.maximum(rad, 1e-300))
    vmax = float(np.max(np.abs(lr[np.isfinite(lr)]))) if lr.size else 1.0
    vmax = min(vmax, 2.0)
    mesh = ax.pcolormesh(lags, data.values, lr, cmap="RdBu_r", vmin=-vmax, vmax=vmax,  # type: ignore[attr-defined]
                         shading="nearest")  # fmt: skip
    ax.contour(lags, data.values, lr, levels=[0.0], colors="k", linewidths=1.2)  # type: ignore[attr-defined]
    seen = set()
    for v, s in zip(data.values, data.sets, strict=True):
        for c in s.crossings:
            mk, col, lab = _KIND_STYLE[c.kind]
            ax.plot(c.zmp_lag, v, mk, color=col, ms=4, mfc=col if c.loses_stability else "none",  # type: ignore[attr-defined]
                    label=lab if c.kind not in seen else None)  # fmt: skip
            seen.add(c.kind)
    w = data.sets[0].omega
    ax.axvline(1.0 / w, color="k", ls="--", lw=1, label=f"CPT limit 1/ω = {1 / w:.4f} s")  # type: ignore[attr-defined]
    ax.set_xlabel("ZMP lag T [s]")  # type: ignore[attr-defined]
    ax.set_ylabel(f"{data.parameter} [s]")  # type: ignore[attr-defined]
    ax.legend(fontsize=6.5, loc="upper right")  # type: ignore[attr-defined]
    fig.colorbar(mesh, ax=ax, label="log10 spectral radius (black: ρ = 1)")


def plot_cps_lag_maps(by_step_time: CpsLagMapData, by_dT_min: CpsLagMapData, path: Path) -> Path:
    """Spectral radius over (T, step_time) and (T, dT_min) with the boundaries (Fig. 12 style)."""
    fig = Figure(figsize=(12.0, 4.8))
    a1, a2 = fig.subplots(1, 2)
    _panel(a1, by_step_time, fig)
    _panel(a2, by_dT_min, fig)
    s2 = by_dT_min.sets[0]
    a1.set_title(f"continuous CPS, dT_min = {by_step_time.sets[0].dT_min:g} s (filled: loss, "
                 "open: regain)")
    a2.set_title(f"continuous CPS, step time = {s2.step_time:g} s")
    fig.tight_layout()
    return _save(fig, path)


def plot_cps_walk(inside: CpsWalk, outside: CpsWalk, gap: BenchmarkGap, path: Path) -> Path:
    """Per-step deviation of the long walk vs the map, and the benchmark sweep vs the limit."""
    fig = Figure(figsize=(12.0, 4.6))
    a1, a2 = fig.subplots(1, 2)
    for wk, col in ((inside, "C0"), (outside, "C3")):
        j = np.arange(len(wk.deviation))
        a1.semilogy(j, np.linalg.norm(wk.deviation, axis=1), "o", color=col, ms=4, mfc="none",
                    label=f"T = {wk.zmp_lag:g} s: simulation (no polygon)")
        a1.semilogy(j, np.linalg.norm(wk.predicted, axis=1), "-", color=col, lw=1,
                    label=f"T = {wk.zmp_lag:g} s: M^j d₀ (|μ| = {wk.spectral_radius:.4f})")
        a1.semilogy(j, wk.cp_error, ":", color=col, lw=1, label=f"T = {wk.zmp_lag:g} s: "
                    "|ξ − ξ_ref| of the perturbed run")  # fmt: skip
    a1.set_xlabel("step j")
    a1.set_ylabel("state deviation at step start [m]")
    a1.set_title("long CPS walk on the LIP: deviation per step vs the Floquet map")
    a1.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=6.5)
    for pts, mk, col, lab in ((gap.with_polygon, "s", "C1", "benchmark (support polygon)"),
                              (gap.without_polygon, "o", "C0", "same plan, no polygon")):
        v = np.array([p.value for p in pts])
        e = np.array([min(p.max_cp_error, 10.0) for p in pts])
        ok = np.array([p.stable for p in pts])
        a2.semilogy(v, e, "-", color=col, lw=0.8)
        a2.semilogy(v[ok], e[ok], mk, color=col, mfc="none", label=f"{lab}: stable")
        a2.semilogy(v[~ok], e[~ok], mk, color=col, label=f"{lab}: failed")
    a2.axvline(gap.limit, color="C3", lw=1.2, label=f"CPS Floquet limit (1 ms) {gap.limit:.4f} s")
    a2.axvline(gap.cpt_limit, color="k", ls="--", lw=1, label=f"CPT 1/ω = {gap.cpt_limit:.4f} s")
    a2.set_xlabel("ZMP lag T [s]")
    a2.set_ylabel("max CP error [m] (capped at 10 m)")
    a2.set_title("benchmark CPS lag sweep vs the Floquet limit")
    a2.grid(True, which="both", alpha=0.3)
    a2.legend(fontsize=6.5)
    fig.tight_layout()
    return _save(fig, path)
