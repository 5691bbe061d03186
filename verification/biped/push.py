"""Push recovery of the walking biped: the largest survivable push (bisection) and the
response of every controller to one common push."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from cpmodel._validation import check_positive
from cpmodel.biped import BipedParameters, simulate_biped
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitParameters, GaitPlan, Support, default_gait
from cpmodel.simulation import PushProfile
from verification.biped.common import CONTROLLERS, ControllerName, check_controllers
from verification.biped.impact import zmp_at_edge
from verification.campaign.dask_map import dask_map

__all__ = [
    "ADJUSTMENT_LABELS",
    "PUSH_CASES",
    "PUSH_DURATION",
    "PushCase",
    "PushRecovery",
    "PushResponse",
    "biped_push_survives",
    "find_max_push",
    "push_case",
    "push_recovery",
    "push_response",
]

#: Length of the push [s] (the issue: "force impulse over 0.1 s").
PUSH_DURATION = 0.1


def biped_push_survives(
    plan: GaitPlan,
    controller: ControllerName,
    force: float,
    direction: Sequence[float],
    t_start: float,
    duration: float = PUSH_DURATION,
    *,
    params: BipedParameters | None = None,
) -> bool:
    """True if the walking biped survives a push of ``force`` [N] along ``direction`` (world
    frame, normalised here) on the torso from ``t_start`` for ``duration`` [s]: no ``fallen``
    over the whole plan plus 1 s. The survival rule of :func:`find_max_push` and of the push
    maps (:mod:`verification.push_map`).

    Parameters
    ----------
    plan : GaitPlan
    controller : {"cpt", "cps", "preview"}
    force : float
        [N].
    direction : sequence of float
        (x, y) direction of the push.
    t_start, duration : float
        [s].
    params : BipedParameters, optional
    """
    d = np.asarray(direction, dtype=float).reshape(2)
    n = float(np.linalg.norm(d))
    if not np.isfinite(n) or n == 0.0:
        raise InvalidParameterError("direction", tuple(direction), "a finite non-zero 2-vector")
    f = tuple(float(force) * d / n)
    res = simulate_biped(plan, controller, params=params, extra_time=1.0,
                         push=PushProfile(f, t_start, duration), record_qpos=False)  # fmt: skip
    return not res.meta["fallen"]


def find_max_push(
    plan: GaitPlan,
    controller: ControllerName = "cpt",
    *,
    direction: Literal["x", "y"] = "x",
    t_start: float | None = None,
    duration: float = 0.1,
    low: float = 0.0,
    high: float = 400.0,
    tolerance: float = 5.0,
    params: BipedParameters | None = None,
) -> tuple[float, list[tuple[float, bool]]]:
    """Largest push force [N] over ``duration`` the walking robot survives (bisection).

    The push acts at the torso COM in +x (forward) or +y (to the left) during single support,
    by default from the middle of the second step (``t_start``). Survival: the whole plan
    (plus 1 s) without ``fallen``. Returns ``(force, trials)`` with ``trials`` the
    ``(force, survived)`` pairs tried; the force impulse is ``force * duration`` [N s].
    """
    if direction not in ("x", "y"):
        raise InvalidParameterError("direction", direction, "'x' or 'y'")
    check_positive(duration, "duration", "s")
    check_positive(tolerance, "tolerance", "N")
    if t_start is None:
        ph = plan.phases[min(2, plan.n_phases - 1)]
        t_start = ph.t_start + 0.5 * ph.duration - 0.5 * duration
    trials: list[tuple[float, bool]] = []

    axis = (1.0, 0.0) if direction == "x" else (0.0, 1.0)

    def survives(force: float) -> bool:
        ok = biped_push_survives(plan, controller, force, axis, t_start, duration,
                                 params=params)  # fmt: skip
        trials.append((force, ok))
        return ok

    lo, hi = float(low), float(high)
    if not survives(lo):
        return lo, trials
    if survives(hi):
        return hi, trials
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        if survives(mid):
            lo = mid
        else:
            hi = mid
    return lo, trials


#: How each ``step_adjustment`` reads in reports and on the console.
ADJUSTMENT_LABELS: dict[str, str] = {"fixed": "fixed footholds", "location": "location",
                                     "timing": "location + timing"}  # fmt: skip


@dataclass(frozen=True)
class PushCase:
    """A push of the search: ``direction`` axis (+x or +y) in the middle of ``phase``."""

    name: str
    direction: Literal["x", "y"]
    phase: int
    description: str


#: The push cases of the report (phase indices of the benchmark plan: 2 = right support of
#: step 2, 3 = left support of step 3).
PUSH_CASES: tuple[PushCase, ...] = (
    PushCase("forward", "x", 2, "+x (forward), right-foot support (step 2)"),
    PushCase("sideways_to_swing", "y", 2,
             "+y (sideways, towards the swing foot), right-foot support (step 2)"),
    PushCase("sideways_outward", "y", 3,
             "+y (sideways, outwards over the stance foot), left-foot support (step 3)"),
)  # fmt: skip


@dataclass(frozen=True)
class PushRecovery:
    """Result of one push search.

    ``force`` [N] is the largest force held over ``duration`` [s] from ``t_start`` [s] that
    the robot survived, ``first_failing`` the smallest force it did not survive (None if
    even ``high`` was survived), ``impulse = force * duration`` [N s]; ``trials`` the
    ``(force, survived)`` pairs in search order; ``wall_time`` [s]; ``step_adjustment`` of
    the plan and ``torque_control`` of the plant.
    """

    controller: str
    case: str
    direction: str
    description: str
    t_start: float
    duration: float
    force: float
    first_failing: float | None
    impulse: float
    tolerance: float
    trials: list[tuple[float, bool]]
    wall_time: float
    step_adjustment: str = "fixed"
    torque_control: bool = False


def push_case(name: str | PushCase) -> PushCase:
    """The :data:`PUSH_CASES` entry called ``name`` (a :class:`PushCase` passes through)."""
    if isinstance(name, PushCase):
        return name
    for c in PUSH_CASES:
        if c.name == name:
            return c
    names = ", ".join(c.name for c in PUSH_CASES)
    raise InvalidParameterError("push case", name, f"one of {names}")


def _push_job(
    params: GaitParameters, controller: str, case: PushCase, tolerance: float, high: float,
    torque_control: bool = False,
) -> PushRecovery:  # fmt: skip
    plan = GaitPlan.from_parameters(params)
    plant = BipedParameters.for_plan(plan, torque_control=torque_control)
    if case.phase >= plan.n_phases - 1 or plan.phases[case.phase].support == Support.DOUBLE:
        raise InvalidParameterError(
            "push case", case.name, f"a single-support phase of the plan (phase {case.phase})"
        )
    ph = plan.phases[case.phase]
    t0 = ph.t_start + 0.5 * ph.duration - 0.5 * PUSH_DURATION
    wall = time.perf_counter()
    force, trials = find_max_push(
        plan, controller, direction=case.direction, t_start=t0,  # type: ignore[arg-type]
        duration=PUSH_DURATION, high=high, tolerance=tolerance, params=plant,
    )  # fmt: skip
    failing = [f for f, ok in trials if not ok and f > force]
    return PushRecovery(
        controller=controller, case=case.name, direction=case.direction,
        description=case.description, t_start=t0, duration=PUSH_DURATION, force=float(force),
        first_failing=min(failing) if failing else None, impulse=float(force) * PUSH_DURATION,
        tolerance=tolerance, trials=[(float(f), bool(ok)) for f, ok in trials],
        wall_time=time.perf_counter() - wall, step_adjustment=params.step_adjustment,
        torque_control=torque_control,
    )  # fmt: skip


def push_recovery(
    plan: GaitPlan | None = None,
    controllers: Sequence[str] = CONTROLLERS,
    cases: Sequence[str | PushCase] = PUSH_CASES,
    *,
    tolerance: float = 2.5,
    high: float = 400.0,
    workers: int | None = None,
    progress: bool = False,
    torque_control: bool = False,
    step_adjustments: Sequence[str] | None = None,
) -> list[PushRecovery]:
    """Largest survivable push for every (step adjustment, case, controller), by bisection,
    all on one set of workers.

    Parameters
    ----------
    plan : GaitPlan, optional
        Default :func:`~cpmodel.gait.default_gait`.
    controllers : sequence of str
    cases : sequence of str or PushCase
        Names of :data:`PUSH_CASES` or custom cases.
    tolerance : float
        Bisection tolerance on the force [N].
    high : float
        Upper end of the search [N] (the lower end is 0 N).
    workers : int, optional
        Dask workers of an embedded cluster (:func:`verification.campaign.dask_map.dask_map`;
        default: the number of CPUs, at most the number of searches); 1 runs in this process.
    progress : bool
        tqdm progress bar.
    torque_control : bool
        The biped with torque control (:attr:`cpmodel.biped.BipedParameters.torque_control`).
    step_adjustments : sequence of str, optional
        ``step_adjustment`` values to search, each on ``plan`` with it replaced (default:
        the plan's own).
    """
    plan = plan if plan is not None else default_gait()
    ctrls = check_controllers(controllers)
    cs = [push_case(c) for c in cases]
    tol = check_positive(tolerance, "tolerance", "N")
    hi = check_positive(high, "high", "N")
    gaits = [plan.params] if step_adjustments is None else [
        replace(plan.params, step_adjustment=a) for a in step_adjustments]
    jobs = [(g, c, k, tol, hi, bool(torque_control)) for g in gaits for k in cs for c in ctrls]
    return dask_map(_push_star, jobs, workers=workers, progress=progress,
                    desc="push recovery")  # fmt: skip


def _push_star(args: tuple[GaitParameters, str, PushCase, float, float, bool]) -> PushRecovery:
    """:func:`_push_job` of one job's arguments (the Dask task)."""
    return _push_job(*args)


@dataclass(frozen=True)
class PushResponse:
    """One controller under one push of a common size (why some controllers fall earlier).

    Over the rest of the pushed phase (push start to phase end, touchdown windows
    excluded): ``cmd_at_edge`` share of samples with the commanded ZMP clipped to the foot's
    edge, ``meas_at_edge`` share with the measured ZMP within 5 mm of the edge;
    ``cp_error_at_step_end`` [m] the CP error at the end of the phase; ``fall_time`` [s].
    """

    controller: str
    case: str
    force: float
    fallen: bool
    fall_time: float | None
    cmd_at_edge: float
    meas_at_edge: float
    cp_error_at_step_end: float


def push_response(
    plan: GaitPlan, controller: ControllerName, case: str | PushCase, force: float
) -> PushResponse:
    """Simulate ``controller`` under the push ``case`` with ``force`` [N] for 0.1 s and measure
    how much of the rest of the step its ZMP spends at the foot's edge (:class:`PushResponse`)."""
    k = push_case(case)
    check_controllers([controller])
    ph = plan.phases[k.phase]
    t0 = ph.t_start + 0.5 * ph.duration - 0.5 * PUSH_DURATION
    f = (force, 0.0) if k.direction == "x" else (0.0, force)
    run = simulate_biped(plan, controller, push=PushProfile(f, t0, PUSH_DURATION),
                         extra_time=1.0, record_qpos=False)  # fmt: skip
    cmd, meas = zmp_at_edge(run, t0, ph.t_end)
    err = np.linalg.norm(run.xy("cp") - run.xy("cp_ref"), axis=1)
    i_end = min(int(np.searchsorted(run.time, ph.t_end - 1e-9)), len(err) - 1)
    fall = run.meta.get("fall_time")
    return PushResponse(
        controller=controller, case=k.name, force=float(force), fallen=bool(run.meta["fallen"]),
        fall_time=None if fall is None else float(fall),  # type: ignore[arg-type]
        cmd_at_edge=cmd, meas_at_edge=meas, cp_error_at_step_end=float(err[i_end]),
    )  # fmt: skip
