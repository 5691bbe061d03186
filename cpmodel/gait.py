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

import bisect
from dataclasses import dataclass, field
from enum import IntEnum
from functools import cached_property
from typing import Literal

import numpy as np

from cpmodel._validation import check_in_range, check_positive
from cpmodel.cp_control import (
    ControlMode,
    CptReference,
    build_cps_dT,
    build_ideal_zmp,
    control_mode,
    cpt_reference_option,
)
from cpmodel.errors import InvalidParameterError, InvalidPlanError
from cpmodel.fast import chunked
from cpmodel.lip import GRAVITY, build_cp_solution
from cpmodel.lip import omega as lip_omega
from cpmodel.parameters import check_parameters, dataclass_values
from cpmodel.polygon import MAX_VERTICES, convex_hull, pad_polygon, polygon_margin, rectangle

__all__ = [
    "TIME_EPS",
    "ControllerTargets",
    "GaitParameters",
    "GaitPlan",
    "Phase",
    "PlanSamples",
    "Support",
    "default_gait",
]

TIME_EPS = 1e-9  # [s] tolerance for phase membership at boundaries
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

    @property
    def t_end(self) -> float:
        """End time of the phase [s]."""
        return self.t_start + self.duration

    @property
    def zmp_margin(self) -> float:
        """Distance of the ideal ZMP to the nearest polygon edge [m] (> 0 inside)."""
        return float(polygon_margin(self.zmp, self.polygon))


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


def _blend(s: np.ndarray) -> np.ndarray:
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


@dataclass(frozen=True)
class GaitPlan:
    """The walking plan: phases, references and support polygons.

    Build it with :func:`default_gait` or ``GaitPlan.from_parameters(GaitParameters(...))``.
    """

    params: GaitParameters
    phases: tuple[Phase, ...]
    com_start: np.ndarray  # (2,)
    rest_point: np.ndarray  # (2,)
    _t_starts: np.ndarray = field(repr=False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_parameters(
        cls, params: GaitParameters | None = None, *, require_feasible: bool = True
    ) -> GaitPlan:
        """Build the plan of ``params`` (defaults: the paper's benchmark).

        Raises
        ------
        InvalidPlanError
            If ``require_feasible`` and an ideal ZMP leaves its support polygon.
        """
        p = params if params is not None else GaitParameters()
        w = p.omega
        half = 0.5 * p.step_width
        left = np.array([0.0, half])
        right = np.array([0.0, -half])
        com0 = 0.5 * (left + right)
        # footholds: feet positions before each phase
        feet = [(left.copy(), right.copy())]
        stance_side: list[str] = []
        swing_right = p.first_swing == "right"
        for i in range(1, p.n_steps + 1):
            lf, rf = feet[-1]
            if swing_right:
                rf = np.array([i * p.step_length, -half])
                stance_side.append("left")
            else:
                lf = np.array([i * p.step_length, half])
                stance_side.append("right")
            feet.append((lf, rf))
            swing_right = not swing_right
        lf_end, rf_end = feet[-1]
        rest = 0.5 * (lf_end + rf_end)

        def stance_pos(i: int) -> np.ndarray:  # stance ankle of step i (1-based)
            lf, rf = feet[i - 1]
            return lf if stance_side[i - 1] == "left" else rf

        def inward(i: int) -> float:  # unit of the inward direction (y) of stance foot i
            return -1.0 if stance_side[i - 1] == "left" else 1.0

        n = p.n_steps
        eos = [np.zeros(2) for _ in range(n + 1)]  # eos[i]: CP at end of phase i
        zmps = [np.zeros(2) for _ in range(n + 2)]
        ideal = build_ideal_zmp()
        if n == 0:
            eos[0] = rest.copy()
        elif p.eos_method == "offset":
            fwd, inw = p.cp_offset
            for i in range(n):
                eos[i] = stance_pos(i + 1) + np.array([fwd, inward(i + 1) * inw])
            eos[n] = rest.copy()
        else:  # recursion
            fwd, inw = p.zmp_anchor_offset
            eos[n] = rest.copy()
            decay = np.exp(-w * p.step_time)
            for i in range(n, 0, -1):
                anchor = stance_pos(i) + np.array([fwd, inward(i) * inw])
                eos[i - 1] = anchor + decay * (eos[i] - anchor)
        starts = [com0, *eos[:n]]  # cp_start of phases 0..n
        for i in range(n + 1):
            duration = p.initial_ds_time if i == 0 else p.step_time
            zmps[i] = np.array(ideal(starts[i], eos[i], w, duration)).ravel()
        zmps[n + 1] = rest.copy()

        phases: list[Phase] = []
        t = 0.0
        for i in range(n + 2):
            if i == 0:
                support, duration = Support.DOUBLE, p.initial_ds_time
                fs, fe = feet[0], feet[0]
                poly = _double_hull(fs, p)
                cp0, cp1 = com0, eos[0]
            elif i <= n:
                support = Support.LEFT if stance_side[i - 1] == "left" else Support.RIGHT
                duration = p.step_time
                fs, fe = feet[i - 1], feet[i]
                poly = rectangle(stance_pos(i), p.foot_length, p.foot_width)
                cp0, cp1 = eos[i - 1], eos[i]
            else:
                support, duration = Support.DOUBLE, p.final_ds_time
                fs, fe = feet[n], feet[n]
                poly = _double_hull(fs, p)
                cp0, cp1 = rest, rest
            phases.append(
                Phase(
                    index=i,
                    support=support,
                    t_start=t,
                    duration=duration,
                    cp_start=np.array(cp0, dtype=float),
                    cp_end=np.array(cp1, dtype=float),
                    zmp=np.array(zmps[i], dtype=float),
                    polygon=poly,
                    foot_left_start=fs[0].copy(),
                    foot_left_end=fe[0].copy(),
                    foot_right_start=fs[1].copy(),
                    foot_right_end=fe[1].copy(),
                )
            )
            t += duration
        plan = cls(
            params=p,
            phases=tuple(phases),
            com_start=com0,
            rest_point=rest,
            _t_starts=np.array([ph.t_start for ph in phases]),
        )
        if require_feasible and plan.zmp_margin < 0.0:
            worst = min(plan.phases, key=lambda ph: ph.zmp_margin)
            raise InvalidPlanError(
                "params",
                p,
                "a plan whose ideal ZMP stays inside the support polygons",
                f"phase {worst.index} ideal ZMP {worst.zmp} is {-worst.zmp_margin:.4f} m outside",
            )
        return plan

    # ------------------------------------------------------------------ summary
    @property
    def omega(self) -> float:
        """LIP natural frequency [1/s]."""
        return self.params.omega

    @property
    def duration(self) -> float:
        """Total duration of the plan [s]."""
        return self.phases[-1].t_end

    @property
    def walk_end(self) -> float:
        """Start of the final double support (all steps done) [s]."""
        return self.phases[-1].t_start

    @property
    def n_phases(self) -> int:
        """Number of phases (n_steps + 2)."""
        return len(self.phases)

    @cached_property
    def zmp_margin(self) -> float:
        """Smallest margin of the ideal ZMP to its support polygon edge over all phases [m]."""
        return min(ph.zmp_margin for ph in self.phases)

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
        :attr:`zmp_ideal`).
        """
        fwd, inw = self.params.zmp_anchor_offset
        out = np.empty((self.n_phases, 2))
        for i, ph in enumerate(self.phases):
            if ph.support == Support.DOUBLE:
                out[i] = 0.5 * (ph.foot_left_start + ph.foot_right_start)
            elif ph.support == Support.LEFT:
                out[i] = ph.foot_left_start + np.array([fwd, -inw])
            else:
                out[i] = ph.foot_right_start + np.array([fwd, inw])
        return out

    @property
    def phase_starts(self) -> np.ndarray:
        """Start time of every phase [s], shape (n_phases,)."""
        return self._t_starts.copy()

    @property
    def footholds(self) -> list[tuple[Support, np.ndarray]]:
        """Footprints in order: the two initial feet, then each landing (side, centre)."""
        out = [(Support.LEFT, self.phases[0].foot_left_start),
               (Support.RIGHT, self.phases[0].foot_right_start)]
        for ph in self.phases[1:-1]:  # the foot not in support swings and lands
            if ph.support == Support.LEFT:
                out.append((Support.RIGHT, ph.foot_right_end))
            else:
                out.append((Support.LEFT, ph.foot_left_end))
        return out

    # ------------------------------------------------------------------ time functions
    def phase_index(self, t: np.ndarray | float) -> np.ndarray:
        """Index of the phase active at ``t`` (times before 0 -> 0, after the end -> last)."""
        tt = np.asarray(t, dtype=float)
        k = np.searchsorted(self._t_starts, tt + TIME_EPS, side="right") - 1
        return np.clip(k, 0, self.n_phases - 1)

    def _phase_arrays(self) -> dict[str, np.ndarray]:
        return {
            "t0": self._t_starts,
            "T": np.array([ph.duration for ph in self.phases]),
            "cp0": np.array([ph.cp_start for ph in self.phases]),
            "zmp": self.zmp_ideal,
            "eos": self.cp_eos,
        }

    def cp_reference(self, t: np.ndarray | float) -> np.ndarray:
        """Ideal CP :math:`\\xi_{ref}(t)` (eq. 13 per phase); constant past the end.

        Returns shape (2,) for scalar ``t``, (N, 2) otherwise.
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        k = self.phase_index(tt)
        arr = self._phase_arrays()
        tau = np.clip(tt - arr["t0"][k], 0.0, arr["T"][k])
        out = _eval_cp_solution(arr["cp0"][k], arr["zmp"][k], self.omega, tau)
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
            :meth:`cp_reference` of ``t`` if the caller already has it (saves its evaluation).
        """
        mode = control_mode(mode)
        cpt_reference = cpt_reference_option(cpt_reference)
        d_T = check_in_range(self.params.dT if dT is None else dT, "dT", 0.0, MAX_DT, "s",
                             low_inclusive=False)  # fmt: skip
        d_min = check_in_range(self.params.dT_min if dT_min is None else dT_min, "dT_min", 0.0,
                               MAX_DT, "s", low_inclusive=False)  # fmt: skip
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        k = self.phase_index(tt)
        arr = self._phase_arrays()
        cp_ref = self.cp_reference(tt) if cp_ref is None else cp_ref
        if mode == ControlMode.CPT:
            dts = np.full(tt.shape, d_T)
            if cpt_reference == CptReference.NEXT_PHASE:
                cp_des = self.cp_reference(tt + d_T)
            else:
                last = k == self.n_phases - 1
                tau = np.clip(tt - arr["t0"][k], 0.0, None) + d_T
                cp_des = _eval_cp_solution(arr["cp0"][k], arr["zmp"][k], self.omega, tau)
                # the final phase is a rest point: its reference is constant (zmp == cp)
                cp_des[last] = arr["cp0"][k[last]]
        else:
            tau = np.clip(tt - arr["t0"][k], 0.0, None)
            n = len(tt)
            (dts,) = chunked(build_cps_dT())(
                n, tau.reshape(n, 1), arr["T"][k].reshape(n, 1), d_min
            )
            dts = dts.ravel()
            # the final phase is standing with no deadline: keep the saturated dT_min
            dts[k == self.n_phases - 1] = d_min
            cp_des = arr["eos"][k]
        return ControllerTargets(time=tt, cp_desired=cp_des, dT=dts, cp_ref=cp_ref)

    def feet(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Planned left and right foot positions (x, y, z) incl. swing, shapes (N, 3)."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        k = self.phase_index(tt)
        t0 = self._t_starts[k]
        dur = np.array([ph.duration for ph in self.phases])[k]
        support = np.array([int(ph.support) for ph in self.phases])[k]
        s = np.clip((tt - t0) / dur, 0.0, 1.0)
        h = _blend(s)
        out = []
        for side, other in (("left", Support.RIGHT), ("right", Support.LEFT)):
            start = np.array([getattr(ph, f"foot_{side}_start") for ph in self.phases])[k]
            end = np.array([getattr(ph, f"foot_{side}_end") for ph in self.phases])[k]
            moving = support == int(other)  # standing on the other foot: this one swings
            xy = start + h[:, None] * (end - start)
            z = np.where(moving, self.params.swing_height * 64.0 * s**3 * (1.0 - s) ** 3, 0.0)
            out.append(np.column_stack([xy, z]))
        return out[0], out[1]

    def feet_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`feet` for one instant, in scalar arithmetic (fast path for step-wise hosts).

        Returns the left and right foot positions (x, y, z), each shape (3,).
        """
        k = _bisect_phase(self._t_starts_list, t)
        t0, dur, lift_h, lx0, ly0, lx1, ly1, lm, rx0, ry0, rx1, ry1, rm = self._feet_table[k]
        s = (t - t0) / dur
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        h = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
        lift = lift_h * 64.0 * (s * (1.0 - s)) ** 3
        return (
            np.array([lx0 + h * (lx1 - lx0), ly0 + h * (ly1 - ly0), lift if lm else 0.0]),
            np.array([rx0 + h * (rx1 - rx0), ry0 + h * (ry1 - ry0), lift if rm else 0.0]),
        )

    @cached_property
    def _feet_table(self) -> list[tuple]:  # type: ignore[type-arg]
        """Per phase: start, duration, lift, left/right start/end x, y and 'swinging' flags."""
        rows = []
        for ph in self.phases:
            a, b = ph.foot_left_start, ph.foot_left_end
            c, d = ph.foot_right_start, ph.foot_right_end
            rows.append((ph.t_start, ph.duration, self.params.swing_height,
                         float(a[0]), float(a[1]), float(b[0]), float(b[1]),
                         ph.support == Support.RIGHT,
                         float(c[0]), float(c[1]), float(d[0]), float(d[1]),
                         ph.support == Support.LEFT))  # fmt: skip
        return rows

    @cached_property
    def _t_starts_list(self) -> list[float]:
        return [float(x) for x in self._t_starts]

    @cached_property
    def padded_polygons(self) -> tuple[np.ndarray, np.ndarray]:
        """Support polygons padded to ``MAX_VERTICES``: (n_phases, MAX_VERTICES, 2), (n,)."""
        verts = np.empty((self.n_phases, MAX_VERTICES, 2))
        counts = np.empty(self.n_phases, dtype=int)
        for i, ph in enumerate(self.phases):
            verts[i], counts[i] = pad_polygon(ph.polygon)
        return verts, counts

    def sample(self, t: np.ndarray) -> PlanSamples:
        """Sample everything time-dependent of the plan on the grid ``t``."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        k = self.phase_index(tt)
        verts, counts = self.padded_polygons
        supports = np.array([int(ph.support) for ph in self.phases])
        fl, fr = self.feet(tt)
        return PlanSamples(
            time=tt,
            phase=k,
            support=supports[k],
            step_index=k.copy(),
            walking_done=k == self.n_phases - 1,
            zmp_ideal=self.zmp_ideal[k],
            cp_ref=self.cp_reference(tt),
            polygon_vertices=verts[k],
            polygon_n=counts[k],
            foot_left=fl,
            foot_right=fr,
        )

    def time_grid(self, Ts: float = 0.001, extra_time: float = 0.0) -> np.ndarray:
        """Sample instants ``k * Ts`` covering the plan (plus ``extra_time``) [s]."""
        dt = check_positive(Ts, "Ts", "s")
        n = round((self.duration + extra_time) / dt)
        return np.arange(n + 1) * dt


def _bisect_phase(starts: list[float], t: float) -> int:
    k = bisect.bisect_right(starts, t + TIME_EPS) - 1
    return min(max(k, 0), len(starts) - 1)


def _double_hull(feet: tuple[np.ndarray, np.ndarray], p: GaitParameters) -> np.ndarray:
    pts = np.vstack(
        [rectangle(f, p.foot_length, p.foot_width) for f in feet]
    )
    return convex_hull(pts)


def _eval_cp_solution(
    cp0: np.ndarray, zmp: np.ndarray, omega: float, tau: np.ndarray
) -> np.ndarray:
    """Evaluate eq. (13) row-wise through the symbolic Function (chunked, compiled map)."""
    n = len(tau)
    if n == 0:
        return np.zeros((0, 2))
    (out,) = chunked(build_cp_solution())(n, cp0, zmp, omega, np.reshape(tau, (n, 1)))
    return out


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
