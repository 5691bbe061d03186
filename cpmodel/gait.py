r"""The gait plan of the paper's benchmark: footholds, phases, end-of-step CPs and references.

The plan is a sequence of phases (DESIGN.md defaults: 5 steps of 0.10 m, 0.8 s each):

=========  ===========================  =============================================
phase      support                      CP motion
=========  ===========================  =============================================
0          double (initial)             :math:`\xi_o = x_o` (at rest, centred) to
                                        :math:`\xi_{eos,0}`, duration ``initial_ds_time``
1 … n      single, stance foot of step  :math:`\xi_{eos,i-1}` to :math:`\xi_{eos,i}`,
                                        duration ``step_time``
n + 1      double (final)               stays at the rest point :math:`r`, the midpoint
                                        of the final feet, for ``final_ds_time``
=========  ===========================  =============================================

The robot starts at rest with the COM centred between the feet (left foot at
:math:`y = +w/2`, right at :math:`-w/2`); the right foot swings first by default. Step
:math:`i` puts the swing foot at :math:`x = i\,L` on its own side. The last step ends with the
CP at the rest point (:math:`\xi_{eos,n} = r`); in the final double support the ZMP and CP
stay at :math:`r` and the COM converges to it with time constant :math:`1/\omega` (eq. 8), so
the robot ends at rest centred between the final feet.

In every phase the ideal ZMP is the constant point that moves the CP from the phase's start to
its end in the phase duration, eq. (12) with :math:`dT = t_{phase}`; the ideal CP is then
(13), :math:`\xi_{ref}(t) = p_k + e^{\omega (t - t_k)} (\xi_{start,k} - p_k)`.

End-of-step CPs :math:`\xi_{eos}` (Sec. III-B), two methods:

``"offset"``
    The paper's method: :math:`\xi_{eos,i}` is a constant offset from the ankle of the
    stance foot of the next step, expressed in that foot's frame as (forward, inward)
    ``cp_offset``. The ideal ZMPs follow from (12).
``"recursion"``
    Backward recursion from the rest point so that the ideal ZMP of every single-support
    phase sits exactly at an anchor point (the ankle plus ``zmp_anchor_offset``, forward and
    inward): :math:`\xi_{start,i} = p_i + e^{-\omega t_{step}} (\xi_{eos,i} - p_i)`,
    :math:`\xi_{eos,i-1} = \xi_{start,i}`, starting from :math:`\xi_{eos,n} = r`. The ZMP
    of the initial double support then follows from (12).

Support polygons: the stance foot's rectangle in single support, the convex hull of both feet
in double support. The plan reports the margin of the ideal ZMP to the polygon edges
(:attr:`GaitPlan.zmp_margin`) and refuses plans where it is negative.

Swing feet: the horizontal position follows the quintic blend
:math:`h(s) = 10 s^3 - 15 s^4 + 6 s^5` of :math:`s = \tau / t_{step}` (zero velocity and
acceleration at lift-off and touch-down), the height
:math:`z = h_{swing}\, 64\, s^3 (1 - s)^3` (peak ``swing_height`` at mid-step).

Phase membership: phase :math:`k` holds on :math:`[t_k, t_{k+1})`; a time within
``TIME_EPS`` = 1e-9 s before a boundary counts as the later phase, so sampled grids such as
``k * 0.001`` are assigned robustly despite floating-point round-off.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from functools import cache, cached_property
from typing import Literal

import numpy as np

from cpmodel._validation import check_in_range, check_positive
from cpmodel.cp_control import (
    ControlMode,
    CptReference,
    control_mode,
    cpt_reference_option,
)
from cpmodel.cp_system import (
    DERIVED_FIELDS,
    OUTPUT_NAMES,
    PARAMETER_NAMES,
    RECORD_FIELDS,
    TIME_EPS,
    WINDOW,
    StateLayout,
    build_cp_control_output,
    build_cp_plan_advance,
    build_cp_plan_init,
    build_footstep_zmp,
    build_straight_plan_phase,
    layout,
    plan_row_index,
)
from cpmodel.errors import InvalidParameterError, InvalidPlanError
from cpmodel.fast import BufferedFunction, chunked
from cpmodel.footsteps import FootstepPlan, PlanDefaults, check_plan
from cpmodel.lip import GRAVITY
from cpmodel.lip import omega as lip_omega
from cpmodel.parameters import check_parameters, dataclass_values, fmu_values, parameters_of
from cpmodel.polygon import MAX_VERTICES

__all__ = [
    "TIME_EPS",
    "ControllerTargets",
    "GaitParameters",
    "GaitPlan",
    "Phase",
    "PlanSamples",
    "Support",
    "controller_parameter_values",
    "default_gait",
    "initial_window",
    "parameter_vector",
    "straight_plan_records",
]

#: Upper limit of dT and dT_min [s]: beyond, eq. (12) has no gain left (K = 1 + 2e-15 at
#: omega = 3.5 1/s) and exp(omega dT) soon overflows.
MAX_DT = 10.0


class Support(IntEnum):
    """Support state, the FMU output ``support``."""

    DOUBLE = 0
    LEFT = 1
    RIGHT = 2


@dataclass(frozen=True)
class GaitParameters:
    """Parameters of the walking plan (defaults: the paper's benchmark, DESIGN.md).

    Parameters
    ----------
    n_steps : int
        Number of steps (>= 0).
    step_length : float
        Forward advance of each foothold [m].
    step_width : float
        Lateral distance between the feet centres [m] (> foot_width: feet must not overlap).
    step_time : float
        Duration of each single-support step :math:`t_{step}` [s] (> dT_min).
    foot_length, foot_width : float
        Rectangular sole centred under the ankle [m].
    com_height : float
        Constant COM height :math:`z_c` [m].
    gravity : float
        [m/s^2].
    initial_ds_time, final_ds_time : float
        Durations of the initial and final double-support phases [s] (> dT_min).
    dT : float
        Constant dT of CP tracking control (CPT) [s].
    dT_min : float
        Lower saturation of dT in CP end-of-step control (CPS) [s].
    swing_height : float
        Peak foot lift during a swing [m] (>= 0).
    first_swing : {"right", "left"}
        Which foot swings first.
    eos_method : {"offset", "recursion"}
        How the end-of-step CPs are placed (see module docstring).
    cp_offset : tuple of float
        (forward, inward) offset of :math:`\\xi_{eos}` from the next stance ankle [m]
        (method ``"offset"``).
    zmp_anchor_offset : tuple of float
        (forward, inward) offset of the anchored ideal ZMP from the stance ankle [m]
        (method ``"recursion"``).
    max_step_length, min_step_width, max_step_width : float
        Reach of a step in the stance foot's frame [m]: footstep-plan limits and the box of
        the step adjuster.
    min_step_time, max_step_time : float
        Step-time limits [s] (plans and the adjuster's timing).
    max_step_yaw : float
        Largest foot yaw relative to the stance foot [rad] (footstep plans).
    step_adjustment : {"fixed", "location", "timing"}
        Online step adjustment (:mod:`cpmodel.step_adjust`): fixed footholds (the paper),
        location, or location and timing.
    adjust_weight_step, adjust_weight_offset, adjust_weight_time : float
        The adjuster's weights :math:`w_u, w_b, w_\\sigma`.
    adjust_deadband : float
        Predicted CP error below which nothing moves [m].
    adjust_lock_time : float
        Last part of a swing with the foothold frozen [s].
    adjust_zmp_margin : float
        The ankle's ZMP assumed this far inside the stance sole's edges [m].
    adjust_max_foot_speed, adjust_max_foot_accel, adjust_max_time_rate : float
        Bounds on the re-targeted landing's speed [m/s] and acceleration [m/s^2] per axis
        and on the step duration's rate of change [1] (defaults: unbounded for a LIP;
        the biped's legs: :data:`cpmodel.biped.BIPED_ADJUST_PARAMETERS`).
    adjust_retarget_bandwidth : float
        Bandwidth of the critically damped filter of the re-targeted landing [1/s] (0: none).
    contact_timing : {"plan", "contact"}
        Step timing: the plan's (and the adjuster's) durations, or closed by the swing foot's
        measured touchdown (:func:`cpmodel.cp_system.build_cp_touchdown`; a plant with
        touchdown outputs, e.g. the biped's ``contact_left/right``).
    contact_early_window : float
        A touchdown this long before a step's end ends it [s].
    contact_max_delay : float
        Longest hold of a step past its planned duration without touchdown [s].
    """

    n_steps: int = 5
    step_length: float = 0.10
    step_width: float = 0.20
    step_time: float = 0.8
    foot_length: float = 0.22
    foot_width: float = 0.12
    com_height: float = 0.80
    gravity: float = GRAVITY
    initial_ds_time: float = 0.8
    final_ds_time: float = 2.0
    dT: float = 0.05
    dT_min: float = 0.05
    swing_height: float = 0.05
    first_swing: Literal["right", "left"] = "right"
    eos_method: Literal["offset", "recursion"] = "offset"
    cp_offset: tuple[float, float] = (0.01, 0.01)
    zmp_anchor_offset: tuple[float, float] = (0.0, 0.0)
    max_step_length: float = 0.40
    min_step_width: float = 0.14
    max_step_width: float = 0.40
    min_step_time: float = 0.4
    max_step_time: float = 5.0
    max_step_yaw: float = 0.4
    step_adjustment: Literal["fixed", "location", "timing"] = "fixed"
    adjust_weight_step: float = 1.0
    adjust_weight_offset: float = 10.0
    adjust_weight_time: float = 0.1
    adjust_deadband: float = 0.005
    adjust_lock_time: float = 0.1
    adjust_zmp_margin: float = 0.0
    adjust_max_foot_speed: float = 1000.0
    adjust_max_foot_accel: float = 1e6
    adjust_max_time_rate: float = 1000.0
    adjust_retarget_bandwidth: float = 0.0
    contact_timing: Literal["plan", "contact"] = "plan"
    contact_early_window: float = 0.02
    contact_max_delay: float = 0.1

    def __post_init__(self) -> None:
        # every range and cross rule: the one parameter table (cpmodel.parameters)
        check_parameters(dataclass_values(self), "GaitParameters")

    @property
    def omega(self) -> float:
        """LIP natural frequency [1/s]."""
        return lip_omega(self.com_height, self.gravity)


@dataclass(frozen=True)
class Phase:
    """One phase of the plan (all arrays in the world frame [m])."""

    index: int
    support: Support
    t_start: float  # [s]
    duration: float  # [s]
    cp_start: np.ndarray  # (2,)
    cp_end: np.ndarray  # (2,) xi_eos of this phase
    zmp: np.ndarray  # (2,) ideal constant ZMP
    polygon: np.ndarray  # (K, 2) CCW support polygon
    foot_left_start: np.ndarray  # (2,) left foot at phase start
    foot_left_end: np.ndarray  # (2,)
    foot_right_start: np.ndarray  # (2,)
    foot_right_end: np.ndarray  # (2,)
    margin: float = float("nan")  # [m] ideal ZMP to polygon edge (cp_system's polygon_margin)

    @property
    def t_end(self) -> float:
        """End time of the phase [s]."""
        return self.t_start + self.duration

    @property
    def zmp_margin(self) -> float:
        """Distance of the ideal ZMP to the nearest polygon edge [m] (> 0 inside)."""
        return self.margin


@dataclass(frozen=True)
class ControllerTargets:
    """Time-only inputs of the CP control law over a time grid (from the plan)."""

    time: np.ndarray  # (N,) [s]
    cp_desired: np.ndarray  # (N, 2) xi_d [m]
    dT: np.ndarray  # (N,) [s]
    cp_ref: np.ndarray  # (N, 2) xi_ref(t) [m]


@dataclass(frozen=True)
class PlanSamples:
    """The plan sampled on a time grid."""

    time: np.ndarray  # (N,)
    phase: np.ndarray  # (N,) int
    support: np.ndarray  # (N,) int (Support)
    step_index: np.ndarray  # (N,) int
    walking_done: np.ndarray  # (N,) bool
    zmp_ideal: np.ndarray  # (N, 2)
    cp_ref: np.ndarray  # (N, 2)
    polygon_vertices: np.ndarray  # (N, MAX_VERTICES, 2) padded CCW polygons
    polygon_n: np.ndarray  # (N,) int
    foot_left: np.ndarray  # (N, 3)
    foot_right: np.ndarray  # (N, 3)
    foot_left_yaw: np.ndarray  # (N,) [rad]
    foot_right_yaw: np.ndarray  # (N,) [rad]


_EOS_CODES = {"offset": 0, "recursion": 1}
_ADJUST_CODES = {"fixed": 0, "location": 1, "timing": 2}
_SWING_CODES = {"right": 0, "left": 1}
_CONTACT_CODES = {"plan": 0, "contact": 1}
_ADJUST_FIELDS = ("max_step_length", "min_step_width", "max_step_width", "min_step_time",
                  "max_step_time", "adjust_weight_step", "adjust_weight_offset",
                  "adjust_weight_time", "adjust_deadband", "adjust_lock_time",
                  "adjust_zmp_margin", "adjust_max_foot_speed",
                  "adjust_max_foot_accel", "adjust_max_time_rate",
                  "adjust_retarget_bandwidth", "contact_early_window",
                  "contact_max_delay")  # fmt: skip


def controller_parameter_values(
    params: GaitParameters,
    *,
    mode: ControlMode | int = ControlMode.CPT,
    cpt_reference: CptReference | int = CptReference.NEXT_PHASE,
    dT: float | None = None,
    dT_min: float | None = None,
) -> dict[str, float]:
    """The controller parameters (FMU names, :data:`cpmodel.cp_system.PARAMETER_NAMES`) of a
    plan, with the mode and optional overrides of ``dT`` / ``dT_min`` [s].

    Parameters
    ----------
    params : GaitParameters
    mode : ControlMode
        CPT (0) or CPS (1).
    cpt_reference : CptReference
    dT, dT_min : float, optional
        Override the plan's values [s].
    """
    d_T = check_in_range(params.dT if dT is None else dT, "dT", 0.0, MAX_DT, "s",
                         low_inclusive=False)  # fmt: skip
    d_min = check_in_range(params.dT_min if dT_min is None else dT_min, "dT_min", 0.0, MAX_DT,
                           "s", low_inclusive=False)  # fmt: skip
    return {
        "com_height": params.com_height, "gravity": params.gravity,
        "mode": float(control_mode(mode)), "cpt_reference": float(cpt_reference_option(
            cpt_reference)), "dT": d_T, "dT_min": d_min, "step_length": params.step_length,
        "step_width": params.step_width, "step_time": params.step_time,
        "n_steps": float(params.n_steps), "foot_length": params.foot_length,
        "foot_width": params.foot_width, "initial_ds_time": params.initial_ds_time,
        "final_ds_time": params.final_ds_time, "swing_height": params.swing_height,
        "eos_method": float(_EOS_CODES[params.eos_method]),
        "first_swing": float(_SWING_CODES[params.first_swing]),
        "cp_offset_forward": float(params.cp_offset[0]),
        "cp_offset_inward": float(params.cp_offset[1]),
        "step_adjustment": float(_ADJUST_CODES[params.step_adjustment]),
        "contact_timing": float(_CONTACT_CODES[params.contact_timing]),
        **{name: float(getattr(params, name)) for name in _ADJUST_FIELDS},
        "zmp_anchor_forward": float(params.zmp_anchor_offset[0]),
        "zmp_anchor_inward": float(params.zmp_anchor_offset[1]),
    }  # fmt: skip


def parameter_vector(values: dict[str, float]) -> np.ndarray:
    """The vector ``p`` of :func:`cpmodel.cp_system.build_cp_controller` from named values."""
    return np.array([float(values[name]) for name in PARAMETER_NAMES])


@dataclass(frozen=True)
class GaitPlan:
    """The walking plan: phases, references and support polygons.

    The plan is what the CP controller's own plan state holds (:mod:`cpmodel.cp_system`):
    the controller state at the start of each phase is computed by the same CasADi Functions
    the controller runs (``cp_plan_init``, then ``cp_plan_advance`` per phase), and every
    time function of the plan (references, targets, feet, polygons) evaluates
    ``cp_control_output`` on those states.

    Build it with :func:`default_gait` or ``GaitPlan.from_parameters(GaitParameters(...))``.
    """

    params: GaitParameters
    _states: np.ndarray = field(repr=False)  # (n_phases, STATE_SIZE) controller state per phase
    _records: np.ndarray = field(repr=False)  # (n_phases, len(RECORD_FIELDS)) the plan table
    #: Where the phases come from: "" the straight plan of ``params``; the JSON text of a
    #: footstep plan (:meth:`from_footsteps`, what an FMU's ``footsteps`` parameter takes);
    #: None a table given directly (:meth:`from_records`, no FMU can take it).
    footsteps: str | None = field(default="", repr=False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_parameters(
        cls, params: GaitParameters | None = None, *, require_feasible: bool = True
    ) -> GaitPlan:
        """Build the straight plan of ``params`` (defaults: the paper's benchmark).

        Raises
        ------
        InvalidPlanError
            If ``require_feasible`` and an ideal ZMP leaves its support polygon.
        """
        p = params if params is not None else GaitParameters()
        pvec = parameter_vector(controller_parameter_values(p))
        return cls._build(p, straight_plan_records(pvec), "", require_feasible)

    @classmethod
    def from_records(
        cls, params: GaitParameters, records: np.ndarray, *, require_feasible: bool = True
    ) -> GaitPlan:
        """Build the plan of a plan table (one row per phase, :data:`RECORD_FIELDS`).

        ``params`` supplies everything but the phases (COM height, feet, the end-of-step CP
        placement, dT); the table's rows are the phases in order: a double support first,
        the final (standing) phase last (flag ``final``), and none before it.

        Parameters
        ----------
        params : GaitParameters
        records : ndarray, shape (n_phases, len(RECORD_FIELDS))
        require_feasible : bool
            Refuse a plan whose ideal ZMP leaves a support polygon.

        Raises
        ------
        InvalidPlanError
            If the table is malformed, or ``require_feasible`` and an ideal ZMP leaves its
            support polygon (the message names the phase).
        """
        return cls._build(params, _check_records(records), None, require_feasible)

    @classmethod
    def from_footsteps(
        cls,
        footsteps: str | FootstepPlan,
        params: GaitParameters | None = None,
        *,
        require_feasible: bool = True,
    ) -> GaitPlan:
        """Build the plan of a footstep plan (:mod:`cpmodel.footsteps`, docs/footsteps.md).

        Parameters
        ----------
        footsteps : str or FootstepPlan
            The plan, or its JSON text (what the controller FMUs' ``footsteps`` parameter
            takes).
        params : GaitParameters, optional
            Everything but the steps (COM height, feet, end-of-step CP placement, dT) and the
            defaults of the steps' optional keys (``step_time``, ``swing_height``,
            ``initial_ds_time``, ``final_ds_time``, the start stance from ``step_width``);
            ``n_steps``, ``step_length`` and ``first_swing`` are not used; the plan limits
            (``max_step_length``, ``min_step_width``, ``max_step_width``, ``min_step_time``,
            ``max_step_time``, ``max_step_yaw``) are checked by
            :func:`cpmodel.footsteps.check_plan`.
        require_feasible : bool
            Refuse a plan whose ideal ZMP leaves a support polygon.

        Raises
        ------
        InvalidPlanError
            A malformed or infeasible plan (the message names the step and the rule).
        """
        p = params if params is not None else GaitParameters()
        fp = footsteps if isinstance(footsteps, FootstepPlan) else FootstepPlan.from_json(
            footsteps)  # fmt: skip
        text = footsteps if isinstance(footsteps, str) else fp.to_json()
        values = {k: v for k, v in fmu_values(p).items() if k in _CONTROLLER_PARAMETERS}
        check_plan(fp, values)
        table = fp.records(PlanDefaults.from_parameters(values))
        return cls._build(p, table, text, require_feasible)

    @classmethod
    def _build(
        cls, params: GaitParameters, table: np.ndarray, footsteps: str | None,
        require_feasible: bool,
    ) -> GaitPlan:  # fmt: skip
        pvec = parameter_vector(controller_parameter_values(params))
        lay = layout()
        n_phases = len(table)
        init = _plan_init()
        init.inputs[0][:] = initial_window(table)
        init.inputs[1][:] = pvec
        init.evaluate()
        states = np.empty((n_phases, lay.size))
        states[0] = init.outputs[0]
        if n_phases > 1:  # cp_plan_advance, phase after phase (compiled mapaccum)
            rows = [plan_row_index(k, n_phases, lay.window) for k in range(n_phases - 1)]
            (after,) = chunked(build_cp_plan_advance(), _PLAN_CHUNK, accumulate=True)(
                n_phases - 1, states[0], table[rows], pvec
            )
            states[1:] = after
        plan = cls(params=params, _states=states, _records=table, footsteps=footsteps)
        if require_feasible and plan.zmp_margin < 0.0:
            worst = plan.phases[int(np.argmin(states[:, lay.zmp_margin]))]
            raise InvalidPlanError(
                "params",
                params,
                "a plan whose ideal ZMP stays inside the support polygons",
                f"phase {worst.index} ideal ZMP {worst.zmp} is {-worst.zmp_margin:.4f} m outside",
            )
        return plan

    @property
    def records(self) -> np.ndarray:
        """The plan table: one row per phase (:data:`~cpmodel.cp_system.RECORD_FIELDS`), a copy.

        The controller's host feeds its rows to the controller (``next_record``,
        :func:`~cpmodel.cp_system.plan_row_index`).
        """
        return self._records.copy()

    def next_record(self, k: int) -> np.ndarray:
        """The row of the table that enters the controller's window when phase ``k`` ends."""
        return self._records[plan_row_index(k, len(self._records))]

    # ------------------------------------------------------------------ summary
    @cached_property
    def phases(self) -> tuple[Phase, ...]:
        """The phases (views of the controller state at the start of each phase)."""
        return _phases_of_states(self._states, layout())

    @cached_property
    def _t_starts(self) -> np.ndarray:
        return self._states[:, layout().derived.start + DERIVED_FIELDS.index("t_start")].copy()

    @property
    def com_start(self) -> np.ndarray:
        """COM (and CP) at the start, the midpoint of the initial feet [m], (2,)."""
        return self.phases[0].cp_start.copy()

    @property
    def rest_point(self) -> np.ndarray:
        """Where the walk ends at rest, the midpoint of the final feet [m], (2,)."""
        return self.phases[-1].cp_end.copy()

    @property
    def omega(self) -> float:
        """LIP natural frequency [1/s]."""
        return self.params.omega

    @property
    def duration(self) -> float:
        """Total duration of the plan [s]."""
        return float(self._t_starts[-1]) + float(self._records[-1, 1])

    @property
    def walk_end(self) -> float:
        """Start of the final double support (all steps done) [s]."""
        return float(self._t_starts[-1])

    @property
    def n_steps(self) -> int:
        """Number of steps (single-support phases) of the plan."""
        return int(np.count_nonzero(self._records[:, _SUPPORT] > 0.5))

    @property
    def n_phases(self) -> int:
        """Number of phases (n_steps + 2 for the straight plan)."""
        return len(self._states)

    @cached_property
    def zmp_margin(self) -> float:
        """Smallest margin of the ideal ZMP to its support polygon edge over all phases [m]."""
        return float(np.min(self._states[:, layout().zmp_margin]))

    @property
    def cp_eos(self) -> np.ndarray:
        """End-of-phase CPs :math:`\\xi_{eos}`, shape (n_phases, 2)."""
        return np.array([ph.cp_end for ph in self.phases])

    @property
    def zmp_ideal(self) -> np.ndarray:
        """Ideal constant ZMP of each phase, shape (n_phases, 2)."""
        return np.array([ph.zmp for ph in self.phases])

    @cached_property
    def footstep_zmp(self) -> np.ndarray:
        """Conventional footstep ZMP reference per phase, shape (n_phases, 2) [m].

        The stance ankle (plus ``zmp_anchor_offset``) in single support, the midpoint of both
        feet in double support: the reference a ZMP-based pattern generator is usually
        given (used by the preview controller; the CP plan's own ideal ZMP is
        :attr:`zmp_ideal`). The anchor rule is the controller's
        (:func:`cpmodel.cp_system.build_footstep_zmp`).
        """
        n = self.n_phases
        lay = layout()
        supports = self._records[:, _SUPPORT].reshape(n, 1).copy()
        feet = self._states[:, lay.feet_start].copy()  # left x, y, yaw, right x, y, yaw
        pvec = parameter_vector(controller_parameter_values(self.params))
        (out,) = chunked(build_footstep_zmp())(n, supports, feet, pvec)
        return out

    @property
    def phase_starts(self) -> np.ndarray:
        """Start time of every phase [s], shape (n_phases,)."""
        return self._t_starts.copy()

    @property
    def phase_states(self) -> np.ndarray:
        """The CP controller's state at the start of every phase, (n_phases, STATE_SIZE)."""
        return self._states.copy()

    @property
    def footholds(self) -> list[tuple[Support, np.ndarray]]:
        """Footprints in order: the two initial feet, then each landing: (side, (x, y, yaw))."""
        rec = self._records
        out = [(Support.LEFT, rec[0, 2:5].copy()), (Support.RIGHT, rec[0, 5:8].copy())]
        for row in rec[1:-1]:  # in single support the foot not in support swings and lands
            if row[_SUPPORT] == Support.LEFT:
                out.append((Support.RIGHT, row[5:8].copy()))
            elif row[_SUPPORT] == Support.RIGHT:
                out.append((Support.LEFT, row[2:5].copy()))
        return out

    # ------------------------------------------------------------------ time functions
    def phase_index(self, t: np.ndarray | float) -> np.ndarray:
        """Index of the phase active at ``t`` (times before 0 -> 0, after the end -> last).

        The controller's rule (``cp_advance_due``): phase :math:`k + 1` starts once
        :math:`t + \\epsilon \\ge t_{start,k+1}`, :math:`\\epsilon` =
        :data:`~cpmodel.cp_system.TIME_EPS`.
        """
        tt = np.asarray(t, dtype=float)
        k = np.searchsorted(self._t_starts, tt + TIME_EPS, side="right") - 1
        return np.clip(k, 0, self.n_phases - 1)

    def evaluate(
        self,
        t: np.ndarray | float,
        mode: ControlMode | int = ControlMode.CPT,
        *,
        dT: float | None = None,
        dT_min: float | None = None,
        cpt_reference: CptReference | int = CptReference.NEXT_PHASE,
    ) -> dict[str, np.ndarray]:
        """The controller's plan-dependent outputs at times ``t`` (``cp_control_output``).

        Returns the outputs of :func:`cpmodel.cp_system.build_cp_control_output` evaluated
        on the state of the phase of each ``t`` (with the COM at rest on the reference CP),
        each an array with one row per time: ``cp_desired`` (N, 2), ``cp_ref`` (N, 2),
        ``dT`` (N,), ``foot_left`` / ``foot_right`` (N, 4: x, y, z, yaw), ``support`` (N,).
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        n = len(tt)
        k = self.phase_index(tt)
        values = controller_parameter_values(self.params, mode=mode, dT=dT, dT_min=dT_min,
                                             cpt_reference=cpt_reference)  # fmt: skip
        pvec = parameter_vector(values)
        zeros = np.zeros((n, 2))
        outs = chunked(build_cp_control_output())(n, self._states[k], tt.reshape(n, 1), zeros,
                                                   zeros, pvec)  # fmt: skip
        names = OUTPUT_NAMES
        res = {name: outs[i] for i, name in enumerate(names)}
        for name in ("dT", "support", "step_index", "walking_done", "projection_case"):
            res[name] = res[name].ravel()
        return res

    def cp_reference(self, t: np.ndarray | float) -> np.ndarray:
        """Ideal CP :math:`\\xi_{ref}(t)` (eq. 13 per phase); constant past the end.

        Returns shape (2,) for scalar ``t``, (N, 2) otherwise.
        """
        out = self.evaluate(t)["cp_ref"]
        return out[0] if np.ndim(t) == 0 else out

    def controller_targets(
        self,
        t: np.ndarray | float,
        mode: ControlMode | int = ControlMode.CPT,
        *,
        dT: float | None = None,
        dT_min: float | None = None,
        cpt_reference: CptReference | int = CptReference.NEXT_PHASE,
        cp_ref: np.ndarray | None = None,
    ) -> ControllerTargets:
        """Desired CP :math:`\\xi_d` and :math:`dT` of the CP law at times ``t``.

        Parameters
        ----------
        t : array_like
            Times [s].
        mode : ControlMode
            ``CPT``: :math:`dT` constant, :math:`\\xi_d = \\xi_{ref}(t + dT)` (with
            ``cpt_reference`` deciding what happens past the phase end, see
            :class:`~cpmodel.cp_control.CptReference`). ``CPS``:
            :math:`\\xi_d = \\xi_{eos}` of the phase,
            :math:`dT = \\max(t_{phase} - \\tau, dT_{min})`; in the final (standing)
            phase, which has no deadline, :math:`dT = dT_{min}` (the value the last step
            ended with), so the CP is held at the rest point with the stiffest gain.
        dT, dT_min : float, optional
            Override the plan's parameters [s].
        cp_ref : ndarray, optional
            Ignored (kept for compatibility: the reference comes with the targets).
        """
        del cp_ref
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        res = self.evaluate(tt, mode, dT=dT, dT_min=dT_min, cpt_reference=cpt_reference)
        return ControllerTargets(time=tt, cp_desired=res["cp_desired"], dT=res["dT"],
                                 cp_ref=res["cp_ref"])  # fmt: skip

    def feet(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Planned left and right foot positions (x, y, z) incl. swing, shapes (N, 3)."""
        res = self.evaluate(t)
        return res["foot_left"][:, :3].copy(), res["foot_right"][:, :3].copy()

    def feet_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`feet` for one instant: the left and right foot (x, y, z), each shape (3,)."""
        fl, fr = self.feet(float(t))
        return fl[0], fr[0]

    @cached_property
    def padded_polygons(self) -> tuple[np.ndarray, np.ndarray]:
        """Support polygons padded to ``MAX_VERTICES``: (n_phases, MAX_VERTICES, 2), (n,)."""
        lay = layout()
        verts = self._states[:, lay.vertices].reshape(self.n_phases, 2, MAX_VERTICES,
                                                      order="F").transpose(0, 2, 1)
        counts = np.round(self._states[:, lay.n_vertices]).astype(int)
        return np.ascontiguousarray(verts), counts

    def sample(self, t: np.ndarray) -> PlanSamples:
        """Sample everything time-dependent of the plan on the grid ``t``."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        k = self.phase_index(tt)
        verts, counts = self.padded_polygons
        res = self.evaluate(tt)
        return PlanSamples(
            time=tt,
            phase=k,
            support=np.round(res["support"]).astype(int),
            step_index=k.copy(),
            walking_done=k == self.n_phases - 1,
            zmp_ideal=self.zmp_ideal[k],
            cp_ref=res["cp_ref"],
            polygon_vertices=verts[k],
            polygon_n=counts[k],
            foot_left=res["foot_left"][:, :3].copy(),
            foot_right=res["foot_right"][:, :3].copy(),
            foot_left_yaw=res["foot_left"][:, 3].copy(),
            foot_right_yaw=res["foot_right"][:, 3].copy(),
        )

    def time_grid(self, Ts: float = 0.001, extra_time: float = 0.0) -> np.ndarray:
        """Sample instants ``k * Ts`` covering the plan (plus ``extra_time``) [s]."""
        dt = check_positive(Ts, "Ts", "s")
        n = round((self.duration + extra_time) / dt)
        return np.arange(n + 1) * dt


_CONTROLLER_PARAMETERS = frozenset(p.name for p in parameters_of("CapturePointController"))

#: Phases per call of the compiled plan advance.
_PLAN_CHUNK = 64


@cache
def _plan_init() -> BufferedFunction:
    """Buffered ``cp_plan_init`` (plan construction, not thread-safe)."""
    return BufferedFunction(build_cp_plan_init())


def initial_window(records: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """Rows 0 … ``window`` - 1 of a plan table, flat (the ``records`` input of
    ``cp_plan_init``); rows past the end repeat the last one (:func:`plan_row_index`)."""
    n = len(records)
    return np.concatenate([records[plan_row_index(j - window, n, window)]
                           for j in range(window)])  # fmt: skip


def straight_plan_records(p: np.ndarray) -> np.ndarray:
    """The plan table of the straight plan (:func:`~cpmodel.cp_system.build_straight_plan_phase`)
    of the controller parameter vector ``p``: rows 0 … n_steps + 1.

    Parameters
    ----------
    p : ndarray
        The vector ``p`` (:func:`parameter_vector`).
    """
    pvec = np.asarray(p, dtype=float).ravel()
    n_rows = round(pvec[PARAMETER_NAMES.index("n_steps")]) + 2
    phases = np.arange(n_rows, dtype=float).reshape(n_rows, 1)
    (rows,) = chunked(build_straight_plan_phase(), _PLAN_CHUNK)(n_rows, phases, pvec)
    return np.ascontiguousarray(rows)


_FINAL, _SUPPORT = RECORD_FIELDS.index("final"), RECORD_FIELDS.index("support")


def _check_records(records: np.ndarray) -> np.ndarray:
    """A finite plan table of :data:`RECORD_FIELDS` rows: a double support first, the final
    phase last and only there, supports in {0, 1, 2}, durations > 0."""
    table = np.array(records, dtype=float, copy=True)
    nf = len(RECORD_FIELDS)
    if table.ndim != 2 or table.shape[1] != nf or len(table) < 2:
        raise InvalidPlanError("records", table.shape, f"a table of at least 2 rows of {nf}")
    if not np.all(np.isfinite(table)):
        raise InvalidPlanError("records", "non-finite values", "finite values")
    bad = np.flatnonzero(~np.isin(table[:, _SUPPORT], (0.0, 1.0, 2.0)))
    if bad.size:
        raise InvalidPlanError(f"records[{bad[0]}].support", table[bad[0], _SUPPORT],
                               "0 (double), 1 (left) or 2 (right)")  # fmt: skip
    bad = np.flatnonzero(table[:, 1] <= 0.0)
    if bad.size:
        raise InvalidPlanError(f"records[{bad[0]}].duration", table[bad[0], 1], "> 0 s")
    if table[0, _SUPPORT] != 0.0:
        raise InvalidPlanError("records[0].support", table[0, _SUPPORT], "0 (double support)")
    final = table[:, _FINAL] > 0.5
    if not final[-1] or final[:-1].any():
        k = int(np.flatnonzero(final[:-1])[0]) if final[:-1].any() else len(table) - 1
        raise InvalidPlanError(f"records[{k}].final", table[k, _FINAL],
                               "1 in the last row only")  # fmt: skip
    return table


def _phases_of_states(states: np.ndarray, lay: StateLayout) -> tuple[Phase, ...]:
    """The :class:`Phase` views of the controller states at the start of every phase."""
    n = len(states)
    rec = states[:, lay.records][:, : len(RECORD_FIELDS)].copy()
    der = states[:, lay.derived][:, : len(DERIVED_FIELDS)].copy()
    fs = states[:, lay.feet_start].copy()
    nv = np.round(states[:, lay.n_vertices]).astype(int)
    verts = states[:, lay.vertices].reshape(n, 2, MAX_VERTICES, order="F").transpose(0, 2, 1)
    margin = states[:, lay.zmp_margin]
    supports = [Support(int(v)) for v in np.round(rec[:, 0])]
    return tuple(
        Phase(
            index=k,
            support=supports[k],
            t_start=float(der[k, 0]),
            duration=float(rec[k, 1]),
            cp_start=der[k, 1:3],
            cp_end=der[k, 3:5],
            zmp=der[k, 5:7],
            polygon=verts[k, : nv[k]].copy(),
            foot_left_start=fs[k, 0:2],
            foot_left_end=rec[k, 2:4],
            foot_right_start=fs[k, 3:5],
            foot_right_end=rec[k, 5:7],
            margin=float(margin[k]),
        )
        for k in range(n)
    )


def default_gait(**overrides: object) -> GaitPlan:
    """The paper's benchmark plan (DESIGN.md defaults), optionally with overrides.

    Example: ``default_gait(eos_method="recursion", n_steps=3)``.
    """
    try:
        params = GaitParameters(**overrides)  # type: ignore[arg-type]
    except TypeError as exc:
        raise InvalidParameterError(
            "overrides", sorted(overrides), "names of GaitParameters fields", str(exc)
        ) from None
    return GaitPlan.from_parameters(params)
