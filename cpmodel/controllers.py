r"""The CP controllers as sampled-data controllers (CPT and CPS), FMI-free.

One control period at :math:`t_k` (paper Fig. 10, Sec. III-E): from the measured COM state
compute the CP (7), the desired ZMP (12) for the plan's target :math:`(\xi_d, dT)` at
:math:`t_k`, and project it onto the current support polygon (Sec. III-D). The whole
state-dependent part is one named CasADi Function, ``cp_controller_step``
(:func:`build_cp_controller_step`), composed of the symbolic Functions of
:mod:`cpmodel.lip`, :mod:`cpmodel.cp_control` and :mod:`cpmodel.projection`; the
time-only part (targets, polygons, feet) comes from the :class:`~cpmodel.gait.GaitPlan`.

:class:`CapturePointController` evaluates it step by step, wrapped with the reference and
mode logic in ``cp_controller_sample`` (:func:`build_cp_controller_sample`), through a buffer
(for FMU slaves and other step-wise hosts); :mod:`cpmodel.simulation` evaluates
``cp_controller_step`` mapped over the whole horizon.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from cpmodel._validation import check_positive
from cpmodel.cp_control import (
    ControlMode,
    CptReference,
    build_cp_control_law,
    build_cps_dT,
    control_mode,
    cpt_reference_option,
)
from cpmodel.errors import InvalidParameterError
from cpmodel.fast import BufferedFunction
from cpmodel.gait import TIME_EPS, GaitPlan
from cpmodel.lip import build_capture_point, build_cp_solution
from cpmodel.polygon import MAX_VERTICES, closest_point_unchecked
from cpmodel.preview import (
    PreviewGains,
    PreviewPatternGenerator,
    PreviewState,
    ZmpComStabilizer,
    compute_preview_gains,
)
from cpmodel.projection import build_projection

__all__ = [
    "CapturePointController",
    "ControllerOutput",
    "PreviewController",
    "build_cp_controller_sample",
    "build_cp_controller_step",
]


@cache
def build_cp_controller_step(max_vertices: int = MAX_VERTICES) -> ca.Function:
    """``(com, com_vel, cp_desired, dT, omega, vertices, n_vertices) ->
    (cp, zmp_desired, zmp_cmd, projection_case)``: eqs. (7), (12) and Sec. III-D."""
    com, vel = ca.SX.sym("com", 2), ca.SX.sym("com_vel", 2)
    cpd, dT, w = ca.SX.sym("cp_desired", 2), ca.SX.sym("dT"), ca.SX.sym("omega")
    verts, nv = ca.SX.sym("vertices", 2, max_vertices), ca.SX.sym("n_vertices")
    cp = build_capture_point()(com, vel, w)
    p_d = build_cp_control_law()(cp, cpd, w, dT)
    p_p, case = build_projection(max_vertices)(p_d, cp, cpd, verts, nv)
    return ca.Function(
        "cp_controller_step",
        [com, vel, cpd, dT, w, verts, nv],
        [cp, p_d, p_p, case],
        ["com", "com_vel", "cp_desired", "dT", "omega", "vertices", "n_vertices"],
        ["cp", "zmp_desired", "zmp_cmd", "projection_case"],
    )


@cache
def build_cp_controller_sample(max_vertices: int = MAX_VERTICES) -> ca.Function:
    r"""The whole state- and phase-dependent part of one CPT/CPS control period.

    ``cp_controller_sample`` composes :func:`build_cp_controller_step` with the reference
    (eq. 13, :func:`~cpmodel.lip.build_cp_solution`) and the mode logic: the ideal CP
    :math:`\xi_{ref}(t)` from ``(ref_cp0, ref_zmp, ref_tau)``; for CPT (``mode = 0``) the
    target :math:`\xi_d` from ``(des_cp0, des_zmp, des_tau)`` (the phase and time the plan
    reaches at :math:`t + dT`, or the current phase extrapolated) and ``dT = dT_const``; for
    CPS (``mode = 1``) :math:`\xi_d` = ``eos`` and :math:`dT = \max(T - \tau, dT_{min})`
    (:func:`~cpmodel.cp_control.build_cps_dT`), or ``dT_min`` in the final phase
    (``is_final = 1``). A final (rest) phase has ``cp0 == zmp``, so (13) is constant there.
    One evaluation per control period: the step-wise controllers (FMU slaves, native C)
    only look up the phase and write scalars.
    """
    com, vel, w = ca.SX.sym("com", 2), ca.SX.sym("com_vel", 2), ca.SX.sym("omega")
    r0, rz, rt = ca.SX.sym("ref_cp0", 2), ca.SX.sym("ref_zmp", 2), ca.SX.sym("ref_tau")
    d0, dz, dt = ca.SX.sym("des_cp0", 2), ca.SX.sym("des_zmp", 2), ca.SX.sym("des_tau")
    eos, T, tau = ca.SX.sym("eos", 2), ca.SX.sym("phase_duration"), ca.SX.sym("time_in_phase")
    dT_c, dT_min = ca.SX.sym("dT_const"), ca.SX.sym("dT_min")
    mode, final = ca.SX.sym("mode"), ca.SX.sym("is_final")
    verts, nv = ca.SX.sym("vertices", 2, max_vertices), ca.SX.sym("n_vertices")
    sol = build_cp_solution()
    cp_ref = sol(r0, rz, w, rt)
    cps = mode > 0.5
    cp_des = ca.if_else(cps, eos, sol(d0, dz, w, dt))
    dT = ca.if_else(cps, ca.if_else(final > 0.5, dT_min, build_cps_dT()(tau, T, dT_min)), dT_c)
    cp, p_d, p_p, case = build_cp_controller_step(max_vertices)(com, vel, cp_des, dT, w, verts,
                                                               nv)  # fmt: skip
    names_in = ["com", "com_vel", "omega", "ref_cp0", "ref_zmp", "ref_tau", "des_cp0",
                "des_zmp", "des_tau", "eos", "phase_duration", "time_in_phase", "dT_const",
                "dT_min", "mode", "is_final", "vertices", "n_vertices"]  # fmt: skip
    return ca.Function(
        "cp_controller_sample",
        [com, vel, w, r0, rz, rt, d0, dz, dt, eos, T, tau, dT_c, dT_min, mode, final, verts, nv],
        [cp, p_d, p_p, case, cp_des, cp_ref, dT],
        names_in,
        ["cp", "zmp_desired", "zmp_cmd", "projection_case", "cp_desired", "cp_ref", "dT"],
    )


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


class CapturePointController:
    """Step-wise CP controller (CPT or CPS) on a gait plan.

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
        self.dT = check_positive(plan.params.dT if dT is None else dT, "dT", "s")
        self.dT_min = check_positive(
            plan.params.dT_min if dT_min is None else dT_min, "dT_min", "s"
        )
        self.omega = plan.omega
        ph = plan.phases
        self._t0 = [p.t_start for p in ph]
        self._dur = [p.duration for p in ph]
        self._cp0 = [p.cp_start for p in ph]
        self._zmp = [p.zmp for p in ph]
        self._eos = [p.cp_end for p in ph]
        self._support = [int(p.support) for p in ph]
        verts, counts = plan.padded_polygons
        self._verts = [np.ascontiguousarray(v.T) for v in verts]
        self._nv = [float(c) for c in counts]
        self._cpsol = BufferedFunction(build_cp_solution())
        self._cpsdT = BufferedFunction(build_cps_dT())
        # hot path: write straight into the buffers (no per-call conversions)
        self._cpsol.inputs[2][0] = self.omega
        self._cpsdT.inputs[2][0] = self.dT_min
        self._sample = BufferedFunction(build_cp_controller_sample())
        si = self._sample.inputs
        si[2][0] = self.omega
        si[12][0] = self.dT
        si[13][0] = self.dT_min
        si[14][0] = float(self.mode == ControlMode.CPS)
        self._sample_phase = -1
        self._sample_des_phase = -1
        self._last = len(self._t0) - 1

    def _phase(self, t: float) -> int:
        k = bisect.bisect_right(self._t0, t + TIME_EPS) - 1
        return min(max(k, 0), len(self._t0) - 1)

    def _cp_ref_at(self, t: float, k: int | None = None, tau: float | None = None) -> np.ndarray:
        if k is None:
            k = self._phase(t)
        last = k == len(self._t0) - 1
        if tau is None:
            tau = min(max(t - self._t0[k], 0.0), self._dur[k])
        if last:
            return self._cp0[k].copy()
        f = self._cpsol
        f.inputs[0][:] = self._cp0[k]
        f.inputs[1][:] = self._zmp[k]
        f.inputs[3][0] = tau
        f.evaluate()
        return f.outputs[0].copy()

    def targets(self, t: float) -> tuple[np.ndarray, float, np.ndarray, int]:
        """``(cp_desired, dT, cp_ref, phase)`` at time ``t`` (same rules as the plan)."""
        k = self._phase(t)
        cp_ref = self._cp_ref_at(t, k)
        if self.mode == ControlMode.CPT:
            if self.cpt_reference == CptReference.NEXT_PHASE:
                cp_des = self._cp_ref_at(t + self.dT)
            else:
                tau = max(t - self._t0[k], 0.0) + self.dT
                cp_des = self._cp_ref_at(t, k, tau)
            return cp_des, self.dT, cp_ref, k
        if k == len(self._t0) - 1:  # final standing phase: no deadline, keep dT_min
            return self._eos[k].copy(), self.dT_min, cp_ref, k
        f = self._cpsdT
        f.inputs[0][0] = max(t - self._t0[k], 0.0)
        f.inputs[1][0] = self._dur[k]
        f.evaluate()
        return self._eos[k].copy(), float(f.outputs[0][0]), cp_ref, k

    def step(self, t: float, com: np.ndarray, com_vel: np.ndarray) -> ControllerOutput:
        """One control period at time ``t`` [s] from the measured COM state.

        Looks up the phases of ``t`` (and of ``t + dT`` for CPT) and evaluates
        :func:`build_cp_controller_sample` once through its buffer.
        """
        k = self._phase(t)
        f = self._sample
        ins = f.inputs
        t0 = self._t0[k]
        tau = t - t0 if t > t0 else 0.0
        if k != self._sample_phase:
            ins[3][:] = self._cp0[k]
            ins[4][:] = self._zmp[k]
            ins[9][:] = self._eos[k]
            ins[10][0] = self._dur[k]
            ins[15][0] = float(k == self._last)
            ins[16][:] = self._verts[k].ravel(order="F")
            ins[17][0] = self._nv[k]
            self._sample_phase = k
        dur = self._dur[k]
        ins[5][0] = tau if tau < dur else dur
        ins[11][0] = tau
        if self.mode == ControlMode.CPT:
            if self.cpt_reference == CptReference.NEXT_PHASE:
                td = t + self.dT
                kd = self._phase(td)
                taud = min(max(td - self._t0[kd], 0.0), self._dur[kd])
            else:
                kd, taud = k, tau + self.dT
            if kd != self._sample_des_phase:
                ins[6][:] = self._cp0[kd]
                ins[7][:] = self._zmp[kd]
                self._sample_des_phase = kd
            ins[8][0] = taud
        ins[0][:] = com
        ins[1][:] = com_vel
        f.evaluate()
        out = f.outputs
        fl, fr = self.plan.feet_at(t)
        return ControllerOutput(
            cp=out[0].copy(),
            zmp_des=out[1].copy(),
            zmp_cmd=out[2].copy(),
            cp_des=out[4].copy(),
            cp_ref=out[5].copy(),
            dT_now=float(out[6][0]),
            foot_left=fl,
            foot_right=fr,
            support=self._support[k],
            step_index=k,
            walking_done=k == self._last,
            projection_case=round(float(out[3][0])),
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
        self._polys = [ph.polygon for ph in plan.phases]
        self._support = [int(ph.support) for ph in plan.phases]
        # the stabiliser law and eq. (7), cpmodel.preview.build_preview_control, buffered
        self._law = self.stabilizer.evaluator(self.omega)

    def reset(self) -> None:
        """Back to the initial state (pattern at rest at the plan's start)."""
        self.generator.reset(self.plan.com_start)

    def get_state(self) -> np.ndarray:
        """Internal state (the pattern generator's) as a flat array, for FMU rollback."""
        return self.generator.get_state().to_array()

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state`."""
        self.generator.set_state(PreviewState.from_array(state))

    def step(self, t: float, com: np.ndarray, com_vel: np.ndarray) -> ControllerOutput:
        """One control period at ``t`` [s] (times must not decrease between calls)."""
        c_ref, v_ref, p_ref = self.generator.pattern(t)
        law = self._law
        ins = law.inputs
        ins[0][:], ins[1][:], ins[2][:], ins[3][:], ins[4][:] = com, com_vel, c_ref, v_ref, p_ref
        law.evaluate()
        p_d, cp, cp_des = (out.copy() for out in law.outputs)
        k = self._lookup._phase(t)
        p_c = closest_point_unchecked(p_d, self._polys[k])
        fl, fr = self.plan.feet_at(t)
        return ControllerOutput(
            cp=cp,
            zmp_des=p_d,
            zmp_cmd=p_c,
            cp_des=cp_des,
            cp_ref=self._lookup._cp_ref_at(t, k),
            dT_now=0.0,
            foot_left=fl,
            foot_right=fr,
            support=self._support[k],
            step_index=k,
            walking_done=k == len(self._polys) - 1,
            projection_case=1 if np.array_equal(p_c, p_d) else 3,
        )
