"""Figures of the LIP benchmark: the Fig. 13 analogue, top views, sweeps, CPT modes."""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as MplPolygon

from cpmodel.gait import GaitPlan, Support
from cpmodel.polygon import rectangle
from cpmodel.preview import compute_preview_gains
from cpmodel.simulation import SimulationResult

if TYPE_CHECKING:
    from verification.benchmark import BenchmarkResult

__all__ = [
    "PREVIEW_HORIZON",
    "controller_label",
    "plot_fig13",
    "plot_sweeps",
    "plot_top_view",
    "top_view_figure",
    "write_benchmark_figures",
]

#: Preview horizon of the benchmark's preview controller [s] (the default of the one
#: definition, :func:`cpmodel.preview.compute_preview_gains`).
PREVIEW_HORIZON: float = inspect.signature(compute_preview_gains).parameters["horizon"].default


def controller_label(name: str, plan: GaitPlan | None = None) -> str:
    """Legend label of a benchmark controller, with the plan's dT / dT_min [ms]."""
    if plan is None:
        return name.upper() if name != "preview" else "preview"
    p = plan.params
    labels = {"cpt": f"CPT (dT = {1e3 * p.dT:g} ms)", "cps": f"CPS (dT ≥ {1e3 * p.dT_min:g} ms)",
              "preview": f"preview ({PREVIEW_HORIZON:g} s)"}
    return labels.get(name, name)

def _subplots(*grid: int, figsize: tuple[float, float], **kw: object) -> tuple[Figure, Any]:
    """A figure with an Agg canvas (no pyplot, no global backend) and its axes."""
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(*grid, **kw)  # type: ignore[arg-type]



def plot_fig13(runs: dict[str, SimulationResult], title: str, path: Path) -> Path:
    """x, ξ, p over time for x and y (rows), one column per controller (paper Fig. 13)."""
    names = list(runs)
    fig, axes = _subplots(2, len(names), figsize=(4.2 * len(names), 6.0), sharex=True,
                             squeeze=False)  # fmt: skip
    for j, name in enumerate(names):
        r = runs[name]
        t = r.time
        for i, ax_name in enumerate("xy"):
            ax = axes[i, j]
            ax.plot(t, r[f"cp_ref_{ax_name}"], color="0.6", lw=2.5, label=r"$\xi_{ref}$")
            ax.plot(t, r[f"com_{ax_name}"], color="C0", lw=1.2, label="COM $x$")
            ax.plot(t, r[f"cp_{ax_name}"], color="C3", lw=1.2, label=r"CP $\xi$")
            ax.plot(t, r[f"zmp_cmd_{ax_name}"], color="C2", lw=0.9, label="ZMP $p$ (cmd)")
            if np.any(r[f"zmp_{ax_name}"][1:] != r[f"zmp_cmd_{ax_name}"][:-1]):
                ax.plot(t, r[f"zmp_{ax_name}"], color="C1", lw=0.8, ls="--", label="ZMP real")
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel(f"{ax_name} [m]")
            if i == 0:
                ax.set_title(controller_label(name, runs[name].plan))
            if i == 1:
                ax.set_xlabel("time [s]")
    axes[0, 0].legend(loc="upper left", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def _foot_patch(centre: np.ndarray, yaw: float, length: float, width: float,
                **style: Any) -> MplPolygon:  # fmt: skip
    """A sole footprint: the rectangle of :func:`cpmodel.polygon.rectangle`, rotated by yaw."""
    return MplPolygon(rectangle(np.asarray(centre)[:2], length, width, yaw), closed=True,
                      **style)  # fmt: skip


#: True-sole columns of a biped run (:func:`cpmodel.biped.simulate_biped`) per side.
_SOLE_COLUMNS = {side: tuple(f"sole_{side}_{c}" for c in ("x", "y", "yaw"))
                 for side in ("left", "right")}  # fmt: skip


def top_view_figure(runs: dict[str, SimulationResult], title: str) -> Figure:
    """The figure of :func:`plot_top_view` (one axes per run).

    Planned footprints: the plan's footholds, rotated by their yaw (``(x, y, yaw)``; a
    foothold without a yaw is drawn at yaw 0). Biped runs (columns ``sole_*_x/y/yaw``) also
    show the true soles at the end of every phase, rotated by their measured yaw (dotted).
    """
    names = list(runs)
    fig, axes = _subplots(1, len(names), figsize=(5.2 * len(names), 3.4), squeeze=False)
    for j, name in enumerate(names):
        r = runs[name]
        ax = axes[0, j]
        plan = r.plan
        pr = plan.params
        for side, centre in plan.footholds:
            yaw = float(centre[2]) if np.size(centre) > 2 else 0.0
            color = "C0" if side == Support.LEFT else "C3"
            ax.add_patch(_foot_patch(centre, yaw, pr.foot_length, pr.foot_width, fc=color,
                                     alpha=0.08, ec=color, lw=0.8))  # fmt: skip
        if all(c in r.columns for cols in _SOLE_COLUMNS.values() for c in cols):
            ends = [ph.t_end for ph in plan.phases[:-1]] + [float(r.time[-1])]
            rows = np.unique(np.clip(np.searchsorted(r.time, ends) - 1, 0, len(r.time) - 1))
            for side, (cx, cy, cyaw) in _SOLE_COLUMNS.items():
                color = "C0" if side == "left" else "C3"
                for k in rows:
                    ax.add_patch(_foot_patch((r[cx][k], r[cy][k]), float(r[cyaw][k]),
                                             pr.foot_length, pr.foot_width, fc="none", ec=color,
                                             lw=0.6, ls=":"))  # fmt: skip
        for ph in (plan.phases[0], plan.phases[-1]):
            ax.add_patch(MplPolygon(ph.polygon, closed=True, fc="none", ec="0.5", lw=0.7,
                                    ls="--"))  # fmt: skip
        ax.plot(r["zmp_cmd_x"], r["zmp_cmd_y"], color="C2", lw=0.8, label="ZMP (cmd)")
        ax.plot(r["cp_x"], r["cp_y"], color="C3", lw=1.2, label="CP")
        ax.plot(r["com_x"], r["com_y"], color="C0", lw=1.2, label="COM")
        ax.plot(plan.cp_eos[:, 0], plan.cp_eos[:, 1], "k+", ms=8, label=r"$\xi_{eos}$")
        ax.set_aspect("equal")
        ax.set_title(controller_label(name, runs[name].plan))
        ax.set_xlabel("x [m]")
        ax.grid(alpha=0.3)
        if j == 0:
            ax.set_ylabel("y [m]")
            ax.legend(loc="lower right", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_top_view(runs: dict[str, SimulationResult], title: str, path: Path) -> Path:
    """Footprints (rotated by their yaw), support polygons, ZMP, CP and COM paths seen from
    above (:func:`top_view_figure`); biped runs add their true, rotated soles."""
    top_view_figure(runs, title).savefig(path, dpi=110)
    return path


def plot_sweeps(res: BenchmarkResult, path: Path) -> Path:
    """Max CP error and stability over the dT sweep (CPT) and the ZMP lag sweep."""
    fig, axes = _subplots(1, 2, figsize=(11, 4))
    ax = axes[0]
    for lag in sorted({p.zmp_lag for p in res.sweeps if p.parameter == "dT"}):
        pts = [p for p in res.sweeps if p.parameter == "dT" and p.zmp_lag == lag]
        (line,) = ax.semilogy([p.value for p in pts], [min(p.max_cp_error, 10.0) for p in pts],
                              "o-", label=f"CPT, T = {lag:g} s")  # fmt: skip
        bad = [p for p in pts if not p.stable]
        ax.semilogy([p.value for p in bad], [min(p.max_cp_error, 10.0) for p in bad], "x",
                    color=line.get_color(), ms=10, mew=2)  # fmt: skip
    ax.set_xlabel("dT [s]")
    ax.set_ylabel("max CP error [m] (x = failed, capped at 10 m)")
    ax.set_title("dT sweep (CPT)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax = axes[1]
    for c in ("cpt", "cps", "preview"):
        pts = [p for p in res.sweeps if p.parameter == "zmp_lag" and p.controller == c]
        if not pts:
            continue
        err = [min(p.max_cp_error, 10.0) for p in pts]
        (line,) = ax.semilogy([p.value for p in pts], err, "o-",
                                label=controller_label(c, res.plan))  # fmt: skip
        bad = [p for p in pts if not p.stable]
        ax.semilogy([p.value for p in bad], [min(p.max_cp_error, 10.0) for p in bad], "x",
                    color=line.get_color(), ms=10, mew=2)  # fmt: skip
    w = res.plan.omega
    ax.axvline(1.0 / w, color="k", ls=":", label=r"$T = 1/\omega$")
    ax.set_xlabel("ZMP lag T [s]")
    ax.set_ylabel("max CP error [m] (x = failed, capped at 10 m)")
    ax.set_title("ZMP lag sweep")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def plot_cpt_modes(default: SimulationResult, extrap: SimulationResult, path: Path) -> Path:
    """Commanded ZMP and CP error of CPT: reference taken in the next phase vs extrapolated."""
    fig, axes = _subplots(2, 1, figsize=(9, 5.5), sharex=True)
    plan = default.plan
    t = default.time
    ideal = plan.zmp_ideal[plan.phase_index(t)]
    for r, lab, c in ((default, "next phase (default)", "C3"), (extrap, "extrapolate", "C0")):
        axes[0].plot(t, r["zmp_cmd_y"], color=c, lw=1, label=lab)
        err = np.linalg.norm(r.xy("cp") - r.xy("cp_ref"), axis=1)
        axes[1].semilogy(t, np.maximum(err, 1e-16), color=c, lw=1, label=lab)
    axes[0].plot(t, ideal[:, 1], "k--", lw=0.8, label="ideal ZMP")
    axes[0].set_ylabel("ZMP y [m]")
    axes[0].legend(fontsize=8)
    axes[1].set_ylabel(r"$|\xi - \xi_{ref}|$ [m]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("CPT on the ideal LIP: what happens in the last dT of a phase")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def write_benchmark_figures(res: BenchmarkResult, out: Path) -> list[Path]:
    """All benchmark figures into ``out``; returns the paths."""
    out.mkdir(parents=True, exist_ok=True)
    files = []
    scenarios = sorted({s for (_c, s) in res.runs}, key=lambda s: (s != "nominal", s))
    for s in scenarios:
        runs = {c: res.runs[(c, s)] for c in ("cpt", "cps", "preview") if (c, s) in res.runs}
        if not runs:
            continue
        files.append(plot_fig13(runs, f"LIP benchmark, scenario '{s}'", out / f"fig13_{s}.png"))
        files.append(plot_top_view(runs, f"top view, scenario '{s}'", out / f"top_{s}.png"))
    if res.sweeps:
        files.append(plot_sweeps(res, out / "sweeps.png"))
    if ("cpt", "nominal") in res.runs and ("cpt_extrapolate", "nominal") in res.runs:
        files.append(plot_cpt_modes(res.runs[("cpt", "nominal")],
                                    res.runs[("cpt_extrapolate", "nominal")],
                                    out / "cpt_modes.png"))  # fmt: skip
    return files
