"""Figures of the multibody biped benchmark: Fig. 14 analogue next to Fig. 13, ZMP at the
swing-leg impact, ZMP-lag fit, LIP prediction, push recovery, ZMP-feedback sweep.

Every function takes recorded runs (:class:`~cpmodel.simulation.SimulationResult`) or the
:class:`~verification.biped.results.BipedBenchResult` and writes one PNG (Agg backend).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cpmodel.biped import BipedParameters
from cpmodel.gait import Support
from cpmodel.simulation import SimulationResult
from verification.bench_figures import controller_label, plot_fig13, plot_top_view
from verification.biped.identification import LagIdentification, first_order_zmp
from verification.biped.push import PushRecovery
from verification.biped.results import BipedBenchResult

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    "plot_fig13_vs_fig14",
    "plot_fig14",
    "plot_lip_prediction",
    "plot_push_recovery",
    "plot_zmp_feedback_sweep",
    "plot_zmp_impact",
    "plot_zmp_lag_fit",
    "write_biped_figures",
]


def _subplots(*grid: int, figsize: tuple[float, float], **kw: object) -> tuple[Figure, Any]:
    """A figure with an Agg canvas (no pyplot, no global backend) and its axes."""
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(*grid, **kw)  # type: ignore[arg-type]



def _phase_lines(ax: Axes, run: SimulationResult) -> None:
    for ph in run.plan.phases[1:]:
        ax.axvline(ph.t_start, color="0.85", lw=0.6, zorder=0)


def _xi_p_axes(ax: Axes, r: SimulationResult, axis: str, *, measured: bool) -> None:
    ax.plot(r.time, r[f"cp_ref_{axis}"], color="0.6", lw=2.5, label=r"$\xi_{ref}$")
    ax.plot(r.time, r[f"com_{axis}"], color="C0", lw=1.2, label="COM $x$")
    ax.plot(r.time, r[f"cp_{axis}"], color="C3", lw=1.2, label=r"CP $\xi$")
    ax.plot(r.time, r[f"zmp_cmd_{axis}"], color="C2", lw=0.9, label="ZMP $p$ commanded")
    if measured:
        ax.plot(r.time, r[f"zmp_{axis}"], color="C1", lw=0.7, alpha=0.9, label="ZMP measured")
    _phase_lines(ax, r)
    ax.grid(alpha=0.3)


def plot_fig14(runs: dict[str, SimulationResult], path: Path, title: str | None = None) -> Path:
    """x, ξ, p over time on the biped (rows x, y; one column per controller), with the
    measured and the commanded ZMP: the analogue of the paper's Fig. 14."""
    names = list(runs)
    fig, axes = _subplots(2, len(names), figsize=(4.4 * len(names), 6.2), sharex=True,
                             squeeze=False)  # fmt: skip
    for j, name in enumerate(names):
        for i, a in enumerate("xy"):
            ax = axes[i, j]
            _xi_p_axes(ax, runs[name], a, measured=True)
            if j == 0:
                ax.set_ylabel(f"{a} [m]")
            if i == 0:
                ax.set_title(controller_label(name, runs[name].plan))
            else:
                ax.set_xlabel("time [s]")
    axes[0, 0].legend(loc="upper left", fontsize=7)
    fig.suptitle(title or "Multibody biped (MuJoCo): COM, CP and ZMP (cf. paper Fig. 14)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def plot_fig13_vs_fig14(
    lip: dict[str, SimulationResult], biped: dict[str, SimulationResult], path: Path
) -> Path:
    """Rows: x on the LIP, x on the biped, y on the LIP, y on the biped; one column per
    controller (the paper's Fig. 13 next to Fig. 14), same axis limits per row pair."""
    names = [n for n in biped if n in lip]
    fig, axes = _subplots(4, len(names), figsize=(4.4 * len(names), 10.5), sharex=True,
                             squeeze=False)  # fmt: skip
    rows = (("x", lip, "LIP"), ("x", biped, "biped"), ("y", lip, "LIP"), ("y", biped, "biped"))
    for j, name in enumerate(names):
        for i, (a, runs, plant) in enumerate(rows):
            ax = axes[i, j]
            _xi_p_axes(ax, runs[name], a, measured=plant == "biped")
            if j == 0:
                ax.set_ylabel(f"{plant}: {a} [m]")
            if i == 0:
                ax.set_title(controller_label(name, runs[name].plan))
        axes[-1, j].set_xlabel("time [s]")
    for i in (0, 2):
        for j in range(len(names)):
            lo = min(axes[i, j].get_ylim()[0], axes[i + 1, j].get_ylim()[0])
            hi = max(axes[i, j].get_ylim()[1], axes[i + 1, j].get_ylim()[1])
            axes[i, j].set_ylim(lo, hi)
            axes[i + 1, j].set_ylim(lo, hi)
    axes[1, 0].legend(loc="upper left", fontsize=7)
    fig.suptitle("Ideal LIP (cf. Fig. 13) vs. multibody biped (cf. Fig. 14)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return path


def _contact_time(run: SimulationResult, phase_index: int) -> float | None:
    ph = run.plan.phases[phase_index]
    if ph.support == Support.DOUBLE:
        return None
    swing = "right" if ph.support == Support.LEFT else "left"
    t, z = run.time, run[f"sole_{swing}_z"]
    near = (t > ph.t_end - 0.3) & (t < ph.t_end + 0.1) & (z < 0.0)
    return float(t[np.argmax(near)]) if np.any(near) else None


def plot_zmp_impact(runs: dict[str, SimulationResult], path: Path, phase_index: int = 2) -> Path:
    """Measured vs. commanded ZMP (y top, x bottom) around the touchdown that ends phase
    ``phase_index``, with the swing sole's first floor contact and the planned touchdown
    (the encircled details of Fig. 14)."""
    names = list(runs)
    fig, axes = _subplots(2, len(names), figsize=(4.4 * len(names), 5.6), sharex=True,
                             squeeze=False)  # fmt: skip
    for j, name in enumerate(names):
        r = runs[name]
        ph = r.plan.phases[min(phase_index, r.plan.n_phases - 2)]
        sel = (r.time >= ph.t_end - 0.35) & (r.time <= ph.t_end + 0.35)
        tc = _contact_time(r, ph.index)
        for i, a in enumerate("yx"):
            ax = axes[i, j]
            ax.plot(r.time[sel], r[f"zmp_cmd_{a}"][sel], color="C2", lw=1.2, label="commanded")
            ax.plot(r.time[sel], r[f"zmp_{a}"][sel], color="C1", lw=1.0, label="measured")
            ax.plot(r.time[sel], r[f"cp_{a}"][sel], color="C3", lw=0.8, ls="--", label="CP")
            ax.axvline(ph.t_end, color="k", lw=0.8, ls=":", label="planned touchdown")
            if tc is not None:
                ax.axvline(tc, color="C4", lw=0.8, ls="-.", label="sole contact")
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel(f"ZMP {a} [m]")
            if i == 0:
                ax.set_title(controller_label(name, r.plan))
            else:
                ax.set_xlabel("time [s]")
    axes[0, 0].legend(loc="best", fontsize=7)
    fig.suptitle("Swing-leg impact: measured vs. commanded ZMP at a touchdown (biped)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def plot_zmp_lag_fit(
    fits: list[tuple[SimulationResult, LagIdentification]],
    path: Path,
    show: tuple[float, float] = (1.3, 2.5),
) -> Path:
    """Measured ZMP y vs. the first-order response (24) of the command with the identified T
    (simulated over the identification window), shown over ``show`` [s], one row per fit."""
    n = max(1, len(fits))
    fig, axes = _subplots(n, 1, figsize=(9, 2.8 * n), squeeze=False)
    for i, (r, x) in enumerate(fits):
        ax = axes[i, 0]
        sel = (r.time >= x.t_min) & (r.time <= x.t_max)
        t = r.time[sel]
        model = first_order_zmp(r["zmp_cmd_y"][sel], r["zmp_y"][sel][0], x.fit.T, r.Ts)
        z = (t >= show[0]) & (t <= show[1])
        if not np.any(z):
            z = np.ones(len(t), dtype=bool)
        ax.plot(t[z], r["zmp_cmd_y"][sel][z], color="C2", lw=0.9, label="commanded")
        ax.plot(t[z], r["zmp_y"][sel][z], color="C1", lw=1.0, label="measured")
        ax.plot(t[z], model[z], color="k", lw=0.9, ls="--",
                label=f"first order, T = {1e3 * x.fit.T:.2f} ms")  # fmt: skip
        ax.set_title(f"{x.controller}, k_z = {x.zmp_feedback:g}: r² = {x.fit.r_squared:.4f} "
                     f"on {x.t_min:.1f}–{x.t_max:.1f} s", fontsize=9)  # fmt: skip
        ax.set_ylabel("ZMP y [m]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def plot_lip_prediction(
    biped: dict[str, SimulationResult], lip: dict[str, SimulationResult], path: Path
) -> Path:
    """Biped minus LIP (identified lag) over time: COM and CP, x and y, per controller."""
    names = [n for n in biped if n in lip]
    fig, axes = _subplots(2, len(names), figsize=(4.4 * len(names), 5.4), sharex=True,
                             squeeze=False)  # fmt: skip
    for j, name in enumerate(names):
        b, m = biped[name], lip[name]
        n = min(len(b.time), len(m.time))
        t = b.time[:n]
        for i, a in enumerate("xy"):
            ax = axes[i, j]
            ax.plot(t, 1e3 * (b[f"com_{a}"][:n] - m[f"com_{a}"][:n]), color="C0", lw=1,
                    label="COM")  # fmt: skip
            ax.plot(t, 1e3 * (b[f"cp_{a}"][:n] - m[f"cp_{a}"][:n]), color="C3", lw=0.8,
                    label="CP")  # fmt: skip
            _phase_lines(ax, b)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel(f"biped − LIP, {a} [mm]")
            if i == 0:
                ax.set_title(controller_label(name, b.plan))
            else:
                ax.set_xlabel("time [s]")
    axes[0, 0].legend(loc="best", fontsize=7)
    fig.suptitle("How well the LIP (LipPlant FMU, identified lag) predicts the biped")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def plot_push_recovery(pushes: list[PushRecovery], path: Path) -> Path:
    """Largest survivable push force per controller (bars) and case (groups)."""
    cases = list(dict.fromkeys(x.case for x in pushes))
    ctrls = list(dict.fromkeys(x.controller for x in pushes))
    fig, ax = _subplots(figsize=(max(5.0, 2.6 * len(cases)), 3.8))
    width = 0.8 / max(1, len(ctrls))
    for j, c in enumerate(ctrls):
        xs, fs, errs = [], [], []
        for i, k in enumerate(cases):
            hit = [x for x in pushes if x.controller == c and x.case == k]
            if hit:
                xs.append(i + (j - 0.5 * (len(ctrls) - 1)) * width)
                fs.append(hit[0].force)
                hi = hit[0].first_failing
                errs.append(0.0 if hi is None else hi - hit[0].force)
        ax.bar(xs, fs, width, label=controller_label(c), yerr=[np.zeros(len(errs)), errs],
               capsize=3)  # fmt: skip
    ax.set_xticks(range(len(cases)))
    ax.set_xticklabels([k.replace("_", " ") for k in cases])
    ax.set_ylabel("largest survived force [N] (0.1 s)")
    ax.set_title("Push recovery while walking (bar: survives; whisker: first fall)")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def plot_zmp_feedback_sweep(res: BipedBenchResult, path: Path) -> Path:
    """Identified lag T and fit quality r² over the ZMP-feedback gain k_z, per controller
    (crosses: the robot fell; identified on the first seconds)."""
    fig, axes = _subplots(1, 2, figsize=(10, 3.8))
    for c in dict.fromkeys(x.controller for x in res.lags):
        pts = sorted((x for x in res.lags if x.controller == c), key=lambda x: x.zmp_feedback)
        k = [x.zmp_feedback for x in pts]
        (line,) = axes[0].semilogy(k, [max(1e3 * x.fit.T, 1e-3) for x in pts], "o-",
                                   label=controller_label(c, res.plan))  # fmt: skip
        axes[1].plot(k, [x.fit.r_squared for x in pts], "o-", color=line.get_color())
        fell = [x for x in pts if x.fall_time is not None]
        axes[0].semilogy([x.zmp_feedback for x in fell], [max(1e3 * x.fit.T, 1e-3) for x in fell],
                         "x", color=line.get_color(), ms=11, mew=2)  # fmt: skip
        axes[1].plot([x.zmp_feedback for x in fell], [x.fit.r_squared for x in fell], "x",
                     color=line.get_color(), ms=11, mew=2)  # fmt: skip
    axes[0].set_ylabel("identified ZMP lag T [ms]")
    axes[1].set_ylabel("r² of the first-order fit")
    for ax in axes:
        ax.set_xlabel("ZMP feedback gain k_z")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=8)
    fig.suptitle("Inner ZMP loop of the biped: identified lag vs. ZMP feedback (x = fell)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def write_biped_figures(res: BipedBenchResult, out: Path) -> list[Path]:
    """All figures of a biped benchmark into ``out``; returns the paths."""
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    lip0 = {c: res.lip_runs[(c, "T0")] for c in res.runs if (c, "T0") in res.lip_runs}
    lip_id = {c: res.lip_runs[(c, "Tid")] for c in res.runs if (c, "Tid") in res.lip_runs}
    files.append(plot_fig14(res.runs, out / "fig14_biped.png"))
    if lip0:
        files.append(plot_fig13(lip0, "Ideal LIP (LipPlant FMU, T = 0): cf. paper Fig. 13",
                                out / "fig13_lip.png"))  # fmt: skip
        files.append(plot_fig13_vs_fig14(lip0, res.runs, out / "fig13_vs_fig14.png"))
    files.append(plot_top_view(res.runs, "Biped: top view", out / "top_biped.png"))
    files.append(plot_zmp_impact(res.runs, out / "zmp_impact.png"))
    kz0 = BipedParameters().zmp_feedback
    fits = []
    for x in res.lags:
        if x.controller == "cpt" and (x.zmp_feedback == kz0 or x.zmp_feedback == 0.0):
            fits.append((res.sweep_runs[(x.controller, x.zmp_feedback)], x))
    if fits:
        files.append(plot_zmp_lag_fit(fits, out / "zmp_lag_fit.png"))
    if lip_id:
        files.append(plot_lip_prediction(res.runs, lip_id, out / "lip_prediction.png"))
    if res.pushes:
        files.append(plot_push_recovery(res.pushes, out / "push_recovery.png"))
    if len({x.zmp_feedback for x in res.lags}) > 1:
        files.append(plot_zmp_feedback_sweep(res, out / "zmp_feedback_sweep.png"))
    return files
