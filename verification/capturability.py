r"""N-step capturability of the LIP (Koolen et al. 2012, Part 1), closed form and simulated.

Closed form (derivation)
------------------------
One axis of the LIP with a finite sole: the ZMP :math:`p` may lie anywhere within
:math:`r` of the stance ankle (``zmp_margin``: half the foot length forward, half the foot
width sideways; the ankle strategy). Let :math:`d` be the CP's offset from the stance ankle
in the push direction. Under a constant ZMP the CP moves as eq. (13),
:math:`\xi(t) = p + e^{\omega t}(\xi_0 - p)` (:func:`cpmodel.lip.build_cp_solution`).

*0 steps.* The ZMP farthest in the push direction is :math:`p = r`; the CP stops or returns
iff :math:`d \le r`, so :math:`d_0 = r`. Beyond the sole edge nothing recovers it: the CP
diverges from every admissible ZMP.

*N steps.* Until the next touchdown, :math:`\Delta t_1` later, the best the stance foot can do
is :math:`p = r`, which leaves :math:`\xi = r + e^{\omega \Delta t_1}(d - r)`. The step then
moves the ankle by at most :math:`u_1` in the push direction (``step_reach``: the largest
step length forward, the largest step width towards the swing side; a forced step against
the push, e.g. the minimum width of a step away from an outward push, is a negative
:math:`u_1`). The offset from the new ankle is :math:`\xi - u_1`, which must be
:math:`(N-1)`-step capturable:

.. math::

    r + e^{\omega \Delta t_1}(d_N - r) - u_1 = d_{N-1}
    \quad\Longrightarrow\quad
    d_N = r + e^{-\omega \Delta t_1}\,(d_{N-1} + u_1 - r),

i.e. eq. (13) run backwards for :math:`\Delta t_1` from :math:`d_{N-1} + u_1` with the ZMP at
the edge — exactly how :func:`build_capture_offset` composes ``cp_solution`` at
:math:`t = -\Delta t`. Unrolled:

.. math::

    d_0 = r,\qquad d_1 = r + u_1 e^{-\omega \Delta t_1},\qquad
    d_2 = r + \bigl(u_1 + u_2 e^{-\omega \Delta t_2}\bigr) e^{-\omega \Delta t_1}.

*Bounded step time.* :math:`\Delta t_1` is the time to the first touchdown: the remaining
planned step time when only the location adapts (``step_adjustment = 1``), and
:math:`\max(t_{step,min} - t_{elapsed},\ t_{swing,min})` when the timing adapts too (2): the
step lasts at least ``min_step_time`` and the re-targeted leg needs a minimum swing time (the
step adjuster's ``adjust_lock_time``: the shortest remaining swing, in the parameter table).
Later steps last the planned step time (1) or ``min_step_time`` (2).
:func:`step_sequence` gives :math:`(u_k, \Delta t_k)` for each push direction.
"Capturable in at most N steps" is :math:`\max_{n \le N} d_n` (an outward push gets nothing
from one step: :math:`u_1 = -w_{min}` makes :math:`d_1 < d_0`).

*A push.* A force :math:`F` on the COM is a ZMP shift of :math:`-F / (m \omega^2)` (eq. 2 with
the push: :math:`\ddot x = \omega^2 (x - p) + F/m`), so with the ZMP at the edge during a
push of length :math:`D` the CP at its end is ``cp_solution``
:math:`(\xi_0,\ r - F/(m\omega^2),\ \omega,\ D)`, affine in :math:`F`; the largest capturable
force makes it equal to :math:`d_N` (counted from the push's end):
:func:`closed_form_push_limit`.

Numeric check
-------------
:func:`simulated_offset_boundary` and :func:`simulated_push_boundary` simulate the LIP
(:func:`cpmodel.simulation.simulate_cp`, CPT or CPS) with an initial CP offset or a push and
find the recovery boundary with :func:`verification.push_search.largest_survivable` (grid,
then bisection; the bracket is reported); survival is the benchmark's divergence rule and
rest at the end (:func:`verification.push_map.lip_recovered`).

Why the two differ: the closed form is the *optimal* capture strategy (ZMP at the sole edge
from the first instant, steps of full reach at the earliest time). CPT/CPS track a reference
and push the ZMP to the edge only after the CP error has grown (the gain
:math:`1/(1-e^{-\omega dT})` and the tilting-avoidance projection clip it), their ZMP is held
over each 1 ms period (discrete time), and with fixed footholds they step where the plan says.
For an initial CP offset at rest (no push) the saturated law is the optimal strategy and the
0-step boundary equals the sole edge to the bisection tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Literal

import casadi as ca
import numpy as np

from cpmodel._validation import check_nonnegative, check_positive, check_positive_int
from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitPlan, default_gait
from cpmodel.lip import build_cp_solution
from cpmodel.parameters import parameter
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import simulate_cp
from verification.benchmark import SWEEP_EXTRA_TIME
from verification.push_map import lip_push_survives, lip_recovered
from verification.push_search import Bracket, largest_survivable

__all__ = [
    "PushDirection",
    "StepSequence",
    "build_capture_offset",
    "capture_offsets",
    "closed_form_push_limit",
    "simulated_offset_boundary",
    "simulated_push_boundary",
    "step_sequence",
]

PushDirection = Literal["forward", "backward", "toward_swing", "outward"]


@cache
def build_capture_offset(n_steps: int) -> ca.Function:
    r"""Largest N-step capturable CP offset, 2-D (per axis): the recursion of the module
    docstring, composed from ``cp_solution`` (eq. 13) at negative times.

    ``(zmp_margin (2), step_reach (2 x n), step_times (n), omega) -> (capture_offset (2))``;
    column k of ``step_reach`` is :math:`u_{k+1}` [m] per axis, ``step_times[k]`` is
    :math:`\Delta t_{k+1}` [s]. With ``n_steps = 0`` the inputs ``step_reach``/``step_times``
    are empty.

    Parameters
    ----------
    n_steps : int
        Number of steps N (>= 0).
    """
    n = check_positive_int(n_steps, "n_steps", allow_zero=True)
    cp_solution = build_cp_solution()
    r = ca.SX.sym("zmp_margin", 2)
    u = ca.SX.sym("step_reach", 2, n)
    dt = ca.SX.sym("step_times", n)
    w = ca.SX.sym("omega")
    d = r
    for k in reversed(range(n)):
        d = cp_solution(d + u[:, k], r, w, -dt[k])
    return ca.Function(f"capture_offset_{n}", [r, u, dt, w], [d],
                       ["zmp_margin", "step_reach", "step_times", "omega"],
                       ["capture_offset"])  # fmt: skip


def capture_offsets(
    omega: float, zmp_margin: float, step_reach: tuple[float, ...], step_times: tuple[float, ...]
) -> tuple[float, ...]:
    r""":math:`(d_0, d_1, \dots, d_N)` [m] of one axis (module docstring).

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s], > 0.
    zmp_margin : float
        :math:`r`, reach of the ZMP from the ankle in the push direction [m], >= 0.
    step_reach : tuple of float
        :math:`u_k` [m], the largest ankle displacement of step k in the push direction.
    step_times : tuple of float
        :math:`\Delta t_k` [s] (>= 0), same length.
    """
    w = check_positive(omega, "omega", "1/s")
    r = check_nonnegative(zmp_margin, "zmp_margin", "m")
    if len(step_reach) != len(step_times):
        raise InvalidParameterError("step_times", step_times,
                                    f"{len(step_reach)} values, one per step_reach")  # fmt: skip
    times = [check_nonnegative(t, "step_times", "s") for t in step_times]
    out = []
    for n in range(len(step_reach) + 1):
        reach = np.array([[float(u) for u in step_reach[:n]], [0.0] * n]).reshape(2, n)
        d = build_capture_offset(n)(ca.DM([r, 0.0]), ca.DM(reach), ca.DM(times[:n]), w)
        out.append(float(np.array(d)[0, 0]))
    return tuple(out)


@dataclass(frozen=True)
class StepSequence:
    """Step reaches :math:`u_k` [m] and times :math:`\\Delta t_k` [s] of a capture, with the
    ZMP margin :math:`r` [m] of the axis (see :func:`step_sequence`)."""

    direction: str
    zmp_margin: float
    step_reach: tuple[float, float]
    step_times: tuple[float, float]


def step_sequence(
    direction: PushDirection,
    *,
    elapsed: float = 0.0,
    step_time: float = 0.8,
    adjustment: int = 2,
    foot_length: float | None = None,
    foot_width: float | None = None,
    max_step_length: float | None = None,
    min_step_width: float | None = None,
    max_step_width: float | None = None,
    min_step_time: float | None = None,
    min_swing_time: float | None = None,
) -> StepSequence:
    """Two capture steps for a push during single support (module docstring).

    Defaults of the limits: the parameter table (:mod:`cpmodel.parameters`).

    Parameters
    ----------
    direction : {"forward", "backward", "toward_swing", "outward"}
        Push direction relative to the stance foot (``outward``: away from the swing foot).
    elapsed : float
        Time since the step began when the capture starts [s].
    step_time : float
        Planned single-support duration [s].
    adjustment : {1, 2}
        1: location only (planned timing); 2: location and timing.
    foot_length, foot_width, max_step_length, min_step_width, max_step_width, min_step_time
        Limits [m], [s]; ``None``: the table's default.
    min_swing_time : float, optional
        Shortest swing of a re-targeted leg [s]; ``None``: the table's ``adjust_lock_time``.
    """
    if direction not in ("forward", "backward", "toward_swing", "outward"):
        raise InvalidParameterError("direction", direction,
                                    "forward, backward, toward_swing or outward")  # fmt: skip
    if adjustment not in (1, 2):
        raise InvalidParameterError("adjustment", adjustment, "1 or 2")

    def table(value: float | None, name: str) -> float:
        return float(parameter(name).default if value is None else value)

    t_el = check_nonnegative(elapsed, "elapsed", "s")
    t_step = check_positive(step_time, "step_time", "s")
    if t_el > t_step:
        raise InvalidParameterError("elapsed", elapsed, f"<= step_time = {t_step:g} s")
    t_min = table(min_step_time, "min_step_time")
    t_swing = check_nonnegative(table(min_swing_time, "adjust_lock_time"), "min_swing_time", "s")
    if adjustment == 1:
        times = (t_step - t_el, t_step)
    else:
        times = (max(t_min - t_el, t_swing), t_min)
    length = table(max_step_length, "max_step_length")
    w_min, w_max = table(min_step_width, "min_step_width"), table(max_step_width, "max_step_width")
    if direction in ("forward", "backward"):
        r, reach = 0.5 * table(foot_length, "foot_length"), (length, length)
    elif direction == "toward_swing":
        r, reach = 0.5 * table(foot_width, "foot_width"), (w_max, -w_min)
    else:
        r, reach = 0.5 * table(foot_width, "foot_width"), (-w_min, w_max)
    return StepSequence(direction, r, reach, times)


def closed_form_push_limit(
    cp_offset0: float,
    capture_offset: float,
    *,
    zmp_margin: float,
    omega: float,
    mass: float,
    duration: float,
) -> float:
    r"""Largest force [N] of a push of ``duration`` with the ZMP at the edge throughout, after
    which the CP is still capturable (module docstring, "A push").

    Parameters
    ----------
    cp_offset0 : float
        CP offset from the stance ankle in the push direction at the push onset [m].
    capture_offset : float
        :math:`d_N` counted from the push's end [m].
    zmp_margin : float
        :math:`r` [m].
    omega : float
        [1/s].
    mass : float
        [kg].
    duration : float
        Push length D [s].
    """
    w = check_positive(omega, "omega", "1/s")
    m = check_positive(mass, "mass", "kg")
    dur = check_positive(duration, "duration", "s")
    f = build_cp_solution()
    shift = 1.0 / (m * w * w)  # ZMP shift per newton of push (eq. 2 with the push)

    def cp_end(force: float) -> float:
        zmp = zmp_margin - force * shift
        return float(np.array(f(ca.DM([cp_offset0, 0.0]), ca.DM([zmp, 0.0]), w, dur))[0, 0])

    c0, slope = cp_end(0.0), cp_end(1.0) - cp_end(0.0)
    return max(0.0, (capture_offset - c0) / slope)


def simulated_offset_boundary(
    mode: ControlMode | int,
    axis: Literal["x", "y"] = "x",
    *,
    plan: GaitPlan | None = None,
    high: float = 0.3,
    n_grid: int = 12,
    tolerance: float = 1e-4,
) -> Bracket:
    """Largest initial CP offset [m] (COM at the plan's start, velocity ``offset * omega``)
    from which the LIP under CPT/CPS recovers, standing in double support with fixed feet.

    Parameters
    ----------
    mode : ControlMode
        CPT (0) or CPS (1).
    axis : {"x", "y"}
        Direction of the offset (+x forward, +y left).
    plan : GaitPlan, optional
        Default: the benchmark gait without steps (``n_steps = 0``).
    high, n_grid, tolerance
        Search range [m], grid points, bisection tolerance [m]
        (:func:`~verification.push_search.largest_survivable`).
    """
    if axis not in ("x", "y"):
        raise InvalidParameterError("axis", axis, "'x' or 'y'")
    pl = plan if plan is not None else default_gait(n_steps=0)
    e = np.array([1.0, 0.0]) if axis == "x" else np.array([0.0, 1.0])
    w = pl.omega

    def survives(offset: float) -> bool:
        res = simulate_cp(pl, mode, com_vel0=tuple(offset * w * e), extra_time=SWEEP_EXTRA_TIME)
        return lip_recovered(res)

    return largest_survivable(survives, high, n_grid=n_grid, tolerance=tolerance)


def simulated_push_boundary(
    plan: GaitPlan,
    mode: ControlMode | int,
    direction: tuple[float, float],
    t_start: float,
    *,
    duration: float = 0.1,
    plant: LipPlantParameters | None = None,
    high: float = 600.0,
    n_grid: int = 12,
    tolerance: float = 1.0,
) -> Bracket:
    """Largest force [N] of a push along ``direction`` (unit vector, world frame) from
    ``t_start`` [s] for ``duration`` [s] that the LIP under CPT/CPS survives (grid, bisection).

    Parameters
    ----------
    plan : GaitPlan
    mode : ControlMode
    direction : tuple of float
        Push direction (normalised here).
    t_start, duration : float
        [s].
    plant : LipPlantParameters, optional
        Default: the ideal LIP of the plan (50 kg).
    high, n_grid, tolerance
        Search range [N], grid points, bisection tolerance [N].
    """

    def survives(force: float) -> bool:
        return lip_push_survives(plan, mode, force, direction, t_start, duration, plant=plant)

    return largest_survivable(survives, high, n_grid=n_grid, tolerance=tolerance)
