r"""The CP controllers as sampled-data controllers (CPT and CPS), FMI-free.

One control period at :math:`t_k` (paper Fig. 10, Sec. III-E): from the measured COM state
compute the CP (7), the desired ZMP (12) for the plan's target :math:`(\xi_d, dT)` at
:math:`t_k`, and project it onto the current support polygon (Sec. III-D). The whole period,
plan included, is one discrete-time system :math:`(x^+, y) = F(x, u, p)`, the named CasADi
Function ``cp_controller`` of :mod:`cpmodel.cp_system`;
:class:`CapturePointController` evaluates it step by step through a buffer (for FMU slaves and
other step-wise hosts), :mod:`cpmodel.simulation` evaluates it mapped over the whole horizon
and the native FMU runs the C generated from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from cpmodel.cp_control import ControlMode, CptReference, control_mode, cpt_reference_option
from cpmodel.cp_system import (
    STATE_SIZE,
    build_cp_advance_due,
    build_cp_controller,
    build_cp_controller_step,
    build_cp_plan_advance,
    build_cp_plan_init,
    build_cp_touchdown,
    plan_row_index,
)
from cpmodel.errors import InvalidParameterError, SimulationError
from cpmodel.fast import BufferedFunction
from cpmodel.gait import GaitPlan, controller_parameter_values, initial_window, parameter_vector
from cpmodel.polygon import closest_point_unchecked
from cpmodel.preview import (
    PreviewGains,
    PreviewPatternGenerator,
    PreviewState,
    ZmpComStabilizer,
    compute_preview_gains,
)

__all__ = [
    "CapturePointController",
    "ControllerOutput",
    "PreviewController",
    "build_cp_controller_step",
]


@dataclass(frozen=True)
class ControllerOutput:
    """Outputs of one control period (DESIGN.md names)."""

    cp: np.ndarray
    zmp_des: np.ndarray
    zmp_cmd: np.ndarray
    cp_des: np.ndarray
    cp_ref: np.ndarray
    dT_now: float
    foot_left: np.ndarray
    foot_right: np.ndarray
    support: int
    step_index: int
    walking_done: bool
    projection_case: int
    foot_left_yaw: float = 0.0
    foot_right_yaw: float = 0.0
    #: Landing (x, y) [m] and duration [s] of the step being swung (in double support: of
    #: the next step), as adjusted online (``next_foot_x/y``, ``step_duration``); None for
    #: a controller without them.
    next_foot: np.ndarray | None = None
    step_duration: float | None = None


@cache
def _init_function() -> BufferedFunction:
    return BufferedFunction(build_cp_plan_init())


class CapturePointController:
    """Step-wise CP controller (CPT or CPS) on a gait plan: ``cp_controller`` through a buffer.

    Parameters
    ----------
    plan : GaitPlan
    mode : ControlMode
        CPT (0) or CPS (1).
    dT : float, optional
        CPT's constant dT [s] (default: the plan's).
    dT_min : float, optional
        CPS's lower saturation of dT [s] (default: the plan's).
    cpt_reference : CptReference
        What CPT aims at in the last dT of a phase.

    Notes
    -----
    The controller has a state (:attr:`state`, the plan window of
    :mod:`cpmodel.cp_system`): :meth:`step` must be called at non-decreasing times, at most
    one phase change per call (a control period shorter than the shortest phase): a call
    whose time is past the end of the next phase too raises SimulationError and changes
    nothing.
    :meth:`get_state` / :meth:`set_state` save and restore it (FMU rollback).
    """

    def __init__(
        self,
        plan: GaitPlan,
        mode: ControlMode | int = ControlMode.CPT,
        *,
        dT: float | None = None,
        dT_min: float | None = None,
        cpt_reference: CptReference | int = CptReference.NEXT_PHASE,
    ) -> None:
        self.mode = control_mode(mode)
        self.cpt_reference = cpt_reference_option(cpt_reference)
        self.plan = plan
        values = controller_parameter_values(plan.params, mode=self.mode, dT=dT, dT_min=dT_min,
                                             cpt_reference=self.cpt_reference)  # fmt: skip
        self.dT = values["dT"]
        self.dT_min = values["dT_min"]
        self.omega = plan.omega
        self.parameters = parameter_vector(values)
        self._f = BufferedFunction(build_cp_controller())
        self._due = BufferedFunction(build_cp_advance_due())
        self._advance = BufferedFunction(build_cp_plan_advance())
        self._x = self._f.inputs[0]
        self._t = self._f.inputs[1]
        self._com = self._f.inputs[2]
        self._vel = self._f.inputs[3]
        self._f.inputs[4][:] = self.parameters
        self._next = self._f.inputs[5]  # the plan table's row that enters at a phase change
        self.contact_timing = values["contact_timing"] > 0.5
        self._touchdown = BufferedFunction(build_cp_touchdown()) if self.contact_timing else None
        if self._touchdown is not None:
            self._touchdown.inputs[3][:] = self.parameters
        self._records = plan.records
        self._window = initial_window(self._records)
        self.reset()

    def reset(self) -> None:
        """Back to the start of the plan (phase 0)."""
        init = _init_function()
        init.inputs[0][:] = self._window
        init.inputs[1][:] = self.parameters
        init.evaluate()
        self._x[:] = init.outputs[0]
        self._sync_next()

    def seek(self, t: float) -> None:
        """Advance the plan state to the phase of time ``t`` [s] (a start time past the first
        phase: the plan advances one phase per :meth:`step`), by the controller's own rule
        (``cp_advance_due`` / ``cp_plan_advance``)."""
        due, adv = self._due, self._advance
        adv.inputs[2][:] = self.parameters
        for _ in range(len(self._records)):
            due.inputs[0][:] = self._x
            due.inputs[1][0] = t
            due.evaluate()
            if due.outputs[0][0] <= 0.5:
                return
            adv.inputs[0][:] = self._x
            adv.inputs[1][:] = self._next
            adv.evaluate()
            self._x[:] = adv.outputs[0]
            self._sync_next()

    def _sync_next(self) -> None:
        """Point ``next_record`` at the row of the current phase (:func:`plan_row_index`)."""
        self._phase = int(self._x[0])
        self._next[:] = self._records[plan_row_index(self._phase, len(self._records))]

    @property
    def state(self) -> np.ndarray:
        """The controller state :math:`x` (a copy), length :data:`~cpmodel.cp_system.STATE_SIZE`."""
        return self._x.copy()

    def get_state(self) -> np.ndarray:
        """The controller state as a flat array (for FMU rollback)."""
        return self._x.copy()

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state`."""
        arr = np.asarray(state, dtype=float).ravel()
        if arr.shape != (STATE_SIZE,) or not np.all(np.isfinite(arr)):
            raise InvalidParameterError("state", state, f"a finite array of {STATE_SIZE} values")
        n = len(self._records)
        if not (0.0 <= arr[0] < n and arr[0] == np.floor(arr[0])):
            raise InvalidParameterError("state[0] (phase index)", arr[0],
                                        f"an integer in [0, {n - 1}] (the plan's phases)")
        self._x[:] = arr
        self._sync_next()

    def step(
        self, t: float, com: np.ndarray, com_vel: np.ndarray,
        contact: tuple[bool, bool] | None = None,
    ) -> ControllerOutput:  # fmt: skip
        """One control period at time ``t`` [s] from the measured COM state.

        Parameters
        ----------
        t : float
            [s].
        com, com_vel : ndarray, shape (2,)
            Measured COM position [m] and velocity [m/s].
        contact : pair of bool, optional
            Touchdown of the (left, right) sole (e.g. :attr:`BipedOutputs.contact_left`):
            with the plan's ``contact_timing`` on it ends or holds the step
            (:func:`~cpmodel.cp_system.build_cp_touchdown`) before the period; None (the
            default) is "no touchdown", like the FMU's unconnected inputs.
        """
        if self._touchdown is not None:
            td = self._touchdown
            td.inputs[0][:] = self._x
            td.inputs[1][0] = t
            td.inputs[2][:] = (0.0, 0.0) if contact is None else (float(contact[0]),
                                                                   float(contact[1]))
            td.evaluate()
            before = self._x.copy()  # a refused step changes nothing
            self._x[:] = td.outputs[0]
        else:
            before = None
        f = self._f
        self._t[0] = t
        self._com[:] = com
        self._vel[:] = com_vel
        f.evaluate()
        out = f.outputs
        if out[0][0] != self._phase:  # advanced: is t past the next phase too (a skip)?
            due = self._due
            due.inputs[0][:] = out[0]
            due.inputs[1][0] = t
            due.evaluate()
            if due.outputs[0][0] > 0.5:
                if before is not None:
                    self._x[:] = before
                raise SimulationError(
                    f"the controller was stepped at t = {t!r} s, past the end of phase "
                    f"{int(out[0][0])}: the plan advances one phase per control period, so "
                    "the period (the communication step) must not exceed a phase; step "
                    "refused")
            self._x[:] = out[0]
            self._sync_next()
        else:
            self._x[:] = out[0]
        fl, fr = out[8], out[9]
        return ControllerOutput(
            cp=out[1].copy(),
            zmp_des=out[2].copy(),
            zmp_cmd=out[3].copy(),
            cp_des=out[5].copy(),
            cp_ref=out[6].copy(),
            dT_now=float(out[7][0]),
            foot_left=fl[:3].copy(),
            foot_right=fr[:3].copy(),
            support=round(float(out[10][0])),
            step_index=round(float(out[11][0])),
            walking_done=bool(out[12][0] > 0.5),
            projection_case=round(float(out[4][0])),
            foot_left_yaw=float(fl[3]),
            foot_right_yaw=float(fr[3]),
            next_foot=out[13].copy(),
            step_duration=float(out[14][0]),
        )


class PreviewController:
    """Step-wise preview controller: Kajita 2003 pattern + ZMP/COM stabiliser + clamp.

    The same law as :func:`cpmodel.simulation.simulate_preview` (which evaluates the pattern
    for the whole grid at once), one control period at a time, for FMU slaves. Outputs use
    the names of :class:`ControllerOutput`; ``cp_des`` is the pattern's CP
    :math:`c_{ref} + \\dot c_{ref}/\\omega`, ``dT_now`` is 0 and ``projection_case`` is 1
    (clamp inactive) or 3 (clamped to the support polygon).

    Parameters
    ----------
    plan : GaitPlan
    gains : PreviewGains, optional
        Default :func:`~cpmodel.preview.compute_preview_gains` at the plan's COM height.
    stabilizer : ZmpComStabilizer, optional
        Default poles at :math:`-2\\omega`.
    reference : {"footsteps", "plan"}
        ZMP reference of the pattern generator (see ``simulate_preview``).
    """

    def __init__(
        self,
        plan: GaitPlan,
        *,
        gains: PreviewGains | None = None,
        stabilizer: ZmpComStabilizer | None = None,
        reference: str = "footsteps",
    ) -> None:
        if reference not in ("footsteps", "plan"):
            raise InvalidParameterError("reference", reference, "'footsteps' or 'plan'")
        self.plan = plan
        self.omega = plan.omega
        p = plan.params
        self.gains = gains if gains is not None else compute_preview_gains(p.com_height, p.gravity)
        self.stabilizer = (
            stabilizer if stabilizer is not None else ZmpComStabilizer.from_poles(self.omega)
        )
        zmp_ref = plan.footstep_zmp if reference == "footsteps" else plan.zmp_ideal
        self.generator = PreviewPatternGenerator(
            self.gains, plan.phase_starts, zmp_ref, com0=plan.com_start
        )
        self._lookup = CapturePointController(plan, ControlMode.CPT)
        self._verts, self._n_verts = plan.padded_polygons  # per phase, padded
        # the stabiliser law and eq. (7), cpmodel.preview.build_preview_control, buffered
        self._law = self.stabilizer.evaluator(self.omega)

    def reset(self) -> None:
        """Back to the initial state (pattern at rest at the plan's start)."""
        self.generator.reset(self.plan.com_start)
        self._lookup.reset()

    def seek(self, t: float) -> None:
        """Advance the plan state to the phase of time ``t`` [s] (see
        :meth:`CapturePointController.seek`)."""
        self._lookup.seek(t)

    def get_state(self) -> np.ndarray:
        """Internal state (the pattern generator's, then the plan window's) as a flat array,
        for FMU rollback."""
        return self.generator.state_array(self._lookup.get_state())

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state`."""
        arr = np.asarray(state, dtype=float).ravel()
        if arr.size < STATE_SIZE:
            raise InvalidParameterError("state", state, f"more than {STATE_SIZE} values")
        self.generator.set_state(PreviewState.from_array(arr[:-STATE_SIZE]))
        self._lookup.set_state(arr[-STATE_SIZE:])

    def step(self, t: float, com: np.ndarray, com_vel: np.ndarray) -> ControllerOutput:
        """One control period at ``t`` [s] (times must not decrease between calls)."""
        c_ref, v_ref, p_ref = self.generator.pattern(t)
        law = self._law
        ins = law.inputs
        ins[0][:], ins[1][:], ins[2][:], ins[3][:], ins[4][:] = com, com_vel, c_ref, v_ref, p_ref
        law.evaluate()
        p_d, cp, cp_des = (out.copy() for out in law.outputs)
        plan_out = self._lookup.step(t, com, com_vel)  # the plan: phase, reference, feet
        k = plan_out.step_index
        p_c = closest_point_unchecked(p_d, self._verts[k, : self._n_verts[k]])
        return ControllerOutput(
            cp=cp,
            zmp_des=p_d,
            zmp_cmd=p_c,
            cp_des=cp_des,
            cp_ref=plan_out.cp_ref,
            dT_now=0.0,
            foot_left=plan_out.foot_left,
            foot_right=plan_out.foot_right,
            support=plan_out.support,
            step_index=k,
            walking_done=plan_out.walking_done,
            projection_case=1 if np.array_equal(p_c, p_d) else 3,
            foot_left_yaw=plan_out.foot_left_yaw,
            foot_right_yaw=plan_out.foot_right_yaw,
        )
