r"""Push-recovery maps: the largest survivable push over direction x onset (``cpwalk push-map``).

A map is a list of independent :class:`PushMapCase` (plant, controller, step adjustment,
push direction, push onset), each evaluated by :func:`evaluate_push_case` into a
:class:`PushMapPoint`. :func:`push_map` applies a pluggable ``map``-like function to the
cases (default the builtin :func:`map`, in this process), so the same list can go through a
campaign engine (e.g. a Dask ``Client.map`` whose results are gathered in order) without
change: every case and the settings are frozen, picklable dataclasses and
:func:`evaluate_push_case` is a module-level function.

The push is a constant force over ``duration`` (0.1 s) on the COM (LIP) or the torso (biped,
``biped-torque``: the biped with torque control,
:attr:`cpmodel.biped.BipedParameters.torque_control`), in the world direction ``angle`` (0°
= +x forward, 90° = +y left) during the single-support phase ``phase`` of the plan (default
2: right-foot support of the benchmark, so 90° pushes towards the swing foot and 270°
outwards over the stance foot), starting at the fraction ``onset`` of that phase. The
reported limit is the largest force such that every force of a grid below it survives,
refined by bisection, with its bracket
(:func:`verification.push_search.largest_survivable`).

Survival: on the LIP :func:`lip_recovered` (the benchmark's divergence rule of
:func:`verification.metrics.compute_metrics` and at rest at the end, ``SWEEP_EXTRA_TIME``
after the plan); on the biped
:func:`verification.biped.push.biped_push_survives` (no ``fallen`` up to 1 s after the plan).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Literal

import numpy as np
from tqdm import tqdm

from cpmodel._validation import check_in_range, check_positive, check_positive_int
from cpmodel.biped import BipedParameters, biped_gait
from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitParameters, GaitPlan, Support
from cpmodel.parameters import parameter
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import PushProfile, SimulationResult, simulate_cp
from verification.benchmark import SWEEP_EXTRA_TIME
from verification.biped.push import PUSH_DURATION, biped_push_survives
from verification.metrics import compute_metrics
from verification.push_search import largest_survivable

__all__ = [
    "BIPED_PLANTS",
    "DIRECTIONS",
    "ONSETS",
    "PushMap",
    "PushMapCase",
    "PushMapPoint",
    "PushMapSettings",
    "adjusted_plan",
    "evaluate_push_case",
    "lip_push_survives",
    "lip_recovered",
    "push_map",
    "push_map_cases",
    "push_map_table",
    "write_push_map",
]

#: Push directions [deg], world frame (0 = forward, 90 = left).
DIRECTIONS: tuple[float, ...] = (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)
#: Push onsets as fractions of the pushed single-support phase.
ONSETS: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75)

PlantName = Literal["lip", "biped", "biped-torque"]
#: The multibody plants: position-controlled (the default plant) and torque-controlled.
BIPED_PLANTS: tuple[str, ...] = ("biped", "biped-torque")
MapFunction = Callable[..., Iterable["PushMapPoint"]]


def adjusted_plan(plan: GaitPlan, adjustment: int) -> GaitPlan:
    """``plan`` with ``step_adjustment = adjustment`` (0 fixed footholds, 1 location,
    2 location and timing).

    Raises
    ------
    InvalidParameterError
        ``adjustment`` not a code of the table's ``step_adjustment`` choices.
    """
    choices = dict(parameter("step_adjustment").choices or ())
    if adjustment not in choices:
        raise InvalidParameterError("step_adjustment", adjustment,
                                    ", ".join(f"{c} ({n})" for c, n in choices.items()))
    name = choices[adjustment]
    if plan.params.step_adjustment == name:
        return plan
    return GaitPlan.from_parameters(replace(plan.params, step_adjustment=name))  # type: ignore[arg-type]


def _unit(direction: Sequence[float]) -> np.ndarray:
    d = np.asarray(direction, dtype=float).reshape(2)
    n = float(np.linalg.norm(d))
    if not np.isfinite(n) or n == 0.0:
        raise InvalidParameterError("direction", tuple(direction), "a finite non-zero 2-vector")
    return d / n


def lip_push_survives(
    plan: GaitPlan,
    mode: ControlMode | int,
    force: float,
    direction: Sequence[float],
    t_start: float,
    duration: float = PUSH_DURATION,
    *,
    plant: LipPlantParameters | None = None,
) -> bool:
    """True if the LIP under CPT/CPS survives the push (the benchmark's rule, module docstring).

    Parameters
    ----------
    plan : GaitPlan
    mode : ControlMode
    force : float
        Push magnitude [N].
    direction : sequence of float
        World direction of the push (normalised here).
    t_start, duration : float
        [s].
    plant : LipPlantParameters, optional
        Default: the ideal LIP of the plan.
    """
    f = tuple(float(force) * _unit(direction))
    res = simulate_cp(plan, mode, plant=plant, push=PushProfile(f, t_start, duration),
                      extra_time=SWEEP_EXTRA_TIME)  # fmt: skip
    return lip_recovered(res)


def lip_recovered(result: SimulationResult) -> bool:
    """The LIP survival rule: the benchmark's divergence rule (``stable`` of
    :func:`~verification.metrics.compute_metrics`) and at rest at the end (the speed bound of
    :attr:`~verification.metrics.RunMetrics.ends_at_rest`). The rest *position* is not
    checked: with step adjustment the footholds, and with them the rest point, move with
    the push (with fixed footholds a diverged run fails both anyway).

    Parameters
    ----------
    result : SimulationResult
        A LIP run with ``SWEEP_EXTRA_TIME`` after the plan.
    """
    m = compute_metrics(result)
    return m.stable and replace(m, final_com_error=0.0).ends_at_rest


@dataclass(frozen=True)
class PushMapSettings:
    """What every case of a map shares.

    Parameters
    ----------
    gait : GaitParameters
        The walk (default: the benchmark).
    phase : int
        Index of the pushed single-support phase of the plan.
    duration : float
        Push length [s].
    high : dict-like pairs
        Upper end of the force grid per plant [N], ``(("lip", 1000.0), ("biped", 400.0),
        ("biped-torque", 400.0))``.
    n_grid : int
        Grid points per search.
    tolerance : float
        Bisection tolerance [N].
    """

    gait: GaitParameters = field(default_factory=GaitParameters)
    phase: int = 2
    duration: float = PUSH_DURATION
    high: tuple[tuple[str, float], ...] = (("lip", 1000.0), ("biped", 400.0),
                                           ("biped-torque", 400.0))
    n_grid: int = 10
    tolerance: float = 2.0

    def __post_init__(self) -> None:
        check_positive(self.duration, "duration", "s")
        check_positive_int(self.n_grid, "n_grid")
        check_positive(self.tolerance, "tolerance", "N")
        for _, v in self.high:
            check_positive(v, "high", "N")

    def high_for(self, plant: str) -> float:
        """Upper end of the grid for ``plant`` [N]."""
        high = dict(self.high)
        if plant not in high:
            raise InvalidParameterError("high", self.high, f"an upper force for {plant!r}")
        return high[plant]


@dataclass(frozen=True)
class PushMapCase:
    """One search of a map: ``angle`` [deg], ``onset`` (fraction of the pushed phase)."""

    plant: PlantName
    controller: Literal["cpt", "cps"]
    adjustment: int
    angle: float
    onset: float

    def __post_init__(self) -> None:
        if self.plant not in ("lip", *BIPED_PLANTS):
            raise InvalidParameterError("plant", self.plant, "'lip', 'biped' or 'biped-torque'")
        if self.controller not in ("cpt", "cps"):
            raise InvalidParameterError("controller", self.controller, "'cpt' or 'cps'")
        if self.adjustment not in (0, 1, 2):
            raise InvalidParameterError("step_adjustment", self.adjustment, "0, 1 or 2")
        check_in_range(self.onset, "onset", 0.0, 1.0, high_inclusive=False)


@dataclass(frozen=True)
class PushMapPoint:
    """Result of one case: the limit ``force`` [N] (every grid force below it survived), the
    smallest failing force found above it ``failed`` (None: none up to the grid's top),
    ``impulse = force * duration`` [N s], the push start ``t_start`` [s], ``n_runs``
    simulations, ``wall_time`` [s]."""

    case: PushMapCase
    t_start: float
    force: float
    failed: float | None
    impulse: float
    n_runs: int
    wall_time: float


def _check_phase(plan: GaitPlan, phase: int) -> None:
    if not 0 <= phase < plan.n_phases or plan.phases[phase].support == Support.DOUBLE:
        raise InvalidParameterError("phase", phase,
                                    "the index of a single-support phase of the plan")  # fmt: skip


def evaluate_push_case(case: PushMapCase, settings: PushMapSettings) -> PushMapPoint:
    """Search the largest survivable push of one case (module docstring)."""
    wall = time.perf_counter()
    gait = biped_gait(settings.gait) if case.plant in BIPED_PLANTS else settings.gait
    plan = adjusted_plan(GaitPlan.from_parameters(gait), case.adjustment)
    _check_phase(plan, settings.phase)
    ph = plan.phases[settings.phase]
    t0 = ph.t_start + case.onset * ph.duration
    a = math.radians(case.angle)
    direction = (math.cos(a), math.sin(a))
    mode = ControlMode.CPT if case.controller == "cpt" else ControlMode.CPS

    def survives(force: float) -> bool:
        if case.plant == "lip":
            return lip_push_survives(plan, mode, force, direction, t0, settings.duration)
        params = BipedParameters.for_plan(plan, torque_control=case.plant == "biped-torque")
        return biped_push_survives(plan, case.controller, force, direction, t0,
                                   settings.duration, params=params)  # fmt: skip

    b = largest_survivable(survives, settings.high_for(case.plant), n_grid=settings.n_grid,
                           tolerance=settings.tolerance)  # fmt: skip
    return PushMapPoint(case=case, t_start=t0, force=b.survived, failed=b.failed,
                        impulse=b.survived * settings.duration, n_runs=len(b.trials),
                        wall_time=time.perf_counter() - wall)  # fmt: skip


def push_map_cases(
    plants: Sequence[str] = ("lip",),
    controllers: Sequence[str] = ("cpt", "cps"),
    adjustments: Sequence[int] = (0,),
    angles: Sequence[float] = DIRECTIONS,
    onsets: Sequence[float] = ONSETS,
) -> list[PushMapCase]:
    """Every (plant, controller, adjustment, angle, onset) combination, in that order."""
    return [PushMapCase(p, c, a, float(g), float(o))  # type: ignore[arg-type]
            for p in plants for c in controllers for a in adjustments
            for o in onsets for g in angles]  # fmt: skip


@dataclass(frozen=True)
class PushMap:
    """A computed map: ``settings`` and one :class:`PushMapPoint` per case, in case order."""

    settings: PushMapSettings
    points: tuple[PushMapPoint, ...]

    def limit(self, plant: str, controller: str, adjustment: int, angle: float,
              onset: float) -> PushMapPoint:  # fmt: skip
        """The point of one case."""
        for p in self.points:
            c = p.case
            if (c.plant, c.controller, c.adjustment, c.angle, c.onset) == (
                    plant, controller, adjustment, angle, onset):  # fmt: skip
                return p
        raise InvalidParameterError("case", (plant, controller, adjustment, angle, onset),
                                    "a case of the map")  # fmt: skip

    def groups(self) -> list[tuple[str, str, int]]:
        """The (plant, controller, adjustment) groups in case order."""
        out: list[tuple[str, str, int]] = []
        for p in self.points:
            g = (p.case.plant, p.case.controller, p.case.adjustment)
            if g not in out:
                out.append(g)
        return out

    def grid(self, group: tuple[str, str, int]) -> tuple[list[float], list[float], np.ndarray]:
        """``(angles, onsets, force[onset, angle])`` of one group [deg], [-], [N]."""
        pts = [p for p in self.points if (p.case.plant, p.case.controller,
                                          p.case.adjustment) == group]  # fmt: skip
        angles = sorted({p.case.angle for p in pts})
        onsets = sorted({p.case.onset for p in pts})
        f = np.full((len(onsets), len(angles)), np.nan)
        for p in pts:
            f[onsets.index(p.case.onset), angles.index(p.case.angle)] = p.force
        return angles, onsets, f

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dict."""
        return {"settings": asdict(self.settings), "points": [asdict(p) for p in self.points]}


def push_map(
    cases: Sequence[PushMapCase],
    settings: PushMapSettings | None = None,
    *,
    map_fn: MapFunction = map,
    progress: bool = False,
) -> PushMap:
    """Evaluate every case with ``map_fn(evaluate, cases)`` (results in case order).

    Parameters
    ----------
    cases : sequence of PushMapCase
    settings : PushMapSettings, optional
    map_fn : callable
        A ``map``-like function: ``map_fn(func, iterable)`` returning the results in order
        (builtin ``map``; a campaign engine's map plugs in here).
    progress : bool
        tqdm progress bar over the cases.
    """
    s = settings if settings is not None else PushMapSettings()
    func = partial(evaluate_push_case, settings=s)
    results: Iterator[PushMapPoint] = iter(map_fn(func, list(cases)))
    bar = tqdm(results, total=len(cases), desc="push map", unit="case", disable=not progress)
    return PushMap(settings=s, points=tuple(bar))


def _fmt(p: PushMapPoint) -> str:
    hi = "–" if p.failed is None else f"{p.failed:.0f}"
    return f"{p.force:.0f} ({hi})"


def push_map_table(pm: PushMap) -> list[str]:
    """Markdown lines: one table per (plant, controller, adjustment), onsets x directions."""
    lines = []
    for g in pm.groups():
        angles, onsets, _ = pm.grid(g)
        lines += ["", f"**{g[0]}, {g[1].upper()}, step_adjustment = {g[2]}** — largest "
                  "survivable force [N] (first failing force found above it)", "",
                  "| onset | " + " | ".join(f"{a:.0f}°" for a in angles) + " |",
                  "|---|" + "---|" * len(angles)]  # fmt: skip
        for o in onsets:
            row = [_fmt(pm.limit(*g, a, o)) for a in angles]
            lines.append(f"| {o:.2f} | " + " | ".join(row) + " |")
    return lines


def _figures(pm: PushMap, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = pm.groups()
    # one force scale per plant, so that a plant's groups compare at a glance
    top: dict[str, float] = {}
    for g in groups:
        top[g[0]] = max(top.get(g[0], 0.0), float(np.nanmax(pm.grid(g)[2])))
    paths = []
    fig = plt.figure(figsize=(4.2 * len(groups), 4.4))
    for i, g in enumerate(groups):
        angles, onsets, f = pm.grid(g)
        ax = fig.add_subplot(1, len(groups), i + 1, projection="polar")
        th = np.radians(np.r_[angles, angles[:1]])
        for j, o in enumerate(onsets):
            ax.plot(th, np.r_[f[j], f[j, :1]], marker="o", label=f"onset {o:.2f}")
        ax.set_title(f"{g[0]} {g[1].upper()} adj={g[2]} [N]", fontsize=9)
        ax.set_ylim(0.0, 1.05 * top[g[0]])
        ax.tick_params(labelsize=7)
        ax.set_rlabel_position(112.5)
    fig.axes[0].legend(loc="lower left", fontsize=7, bbox_to_anchor=(-0.3, -0.25))
    fig.tight_layout()
    paths.append(out / "push_map_polar.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    fig, axs = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.4), squeeze=False)
    for ax, g in zip(axs[0], groups, strict=True):
        angles, onsets, f = pm.grid(g)
        im = ax.imshow(f, origin="lower", aspect="auto", cmap="viridis", vmin=0.0,
                       vmax=top[g[0]])
        ax.set_xticks(range(len(angles)), [f"{a:.0f}" for a in angles], fontsize=7)
        ax.set_yticks(range(len(onsets)), [f"{o:.2f}" for o in onsets], fontsize=7)
        ax.set_xlabel("direction [deg]")
        ax.set_ylabel("onset [phase fraction]")
        ax.set_title(f"{g[0]} {g[1].upper()} adj={g[2]}", fontsize=9)
        fig.colorbar(im, ax=ax, label="force [N]")
    fig.tight_layout()
    paths.append(out / "push_map_heat.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def write_push_map(pm: PushMap, out: Path, *, figures: bool = True) -> Path:
    """Write ``push_map.md`` (table and findings), ``push_map.json`` and the figures.

    Parameters
    ----------
    pm : PushMap
    out : Path
        Output directory (created).
    figures : bool
        Also the polar plots and heat maps (matplotlib, Agg).
    """
    out.mkdir(parents=True, exist_ok=True)
    (out / "push_map.json").write_text(json.dumps(pm.to_dict(), indent=1))
    s = pm.settings
    lines = ["# Push-recovery map", "",
             f"Pushes of {s.duration:g} s in phase {s.phase} of the plan (angles in the world "
             "frame, 0° forward, 90° left), from the onset fraction of that phase; limit = the "
             "largest force with every grid force below it surviving "
             f"(grid of {s.n_grid}, bisection to {s.tolerance:g} N)."]  # fmt: skip
    for g in pm.groups():
        angles, onsets, f = pm.grid(g)
        j, k = np.unravel_index(int(np.nanargmin(f)), f.shape)
        jj, kk = np.unravel_index(int(np.nanargmax(f)), f.shape)
        lines.append(f"- {g[0]} {g[1].upper()} (step_adjustment = {g[2]}): weakest "
                     f"{f[j, k]:.0f} N ({f[j, k] * s.duration:.1f} N·s) at {angles[k]:.0f}°, "
                     f"onset {onsets[j]:.2f}; strongest {f[jj, kk]:.0f} N at "
                     f"{angles[kk]:.0f}°, onset {onsets[jj]:.2f}.")  # fmt: skip
    lines += push_map_table(pm)
    if figures:
        lines += ["", *[f"![{p.stem}]({p.name})" for p in _figures(pm, out)]]
    total = sum(p.wall_time for p in pm.points)
    lines += ["", f"{len(pm.points)} cases, {sum(p.n_runs for p in pm.points)} simulations, "
              f"{total:.1f} s of evaluation."]  # fmt: skip
    path = out / "push_map.md"
    path.write_text("\n".join(lines) + "\n")
    return path
