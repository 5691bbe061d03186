r"""The CP controller (CPT and CPS) as one discrete-time system :math:`(x^+, y) = F(x, u, p)`.

Everything the controller computes in a control period, and everything it derives from the
gait plan, is one named CasADi ``Function``, ``cp_controller`` (:func:`build_cp_controller`).
The in-process simulation (:mod:`cpmodel.simulation`), the step-wise controller
(:class:`cpmodel.controllers.CapturePointController`, used by the pythonfmu FMU) and the
native FMU (C generated from the same Function) evaluate it, so there is one definition of the
plan, the targets, the control law (12) and the projection (Sec. III-D).

Signals
-------
``u``: the time :math:`t_k` [s] and the measured COM state (``com``, ``com_vel``) [m, m/s].
``p``: the parameter vector, in the order of :data:`PARAMETER_NAMES` (the controller
parameters of the FMU interface; Integer choices as doubles). ``y``: the DESIGN.md outputs.

The state :math:`x` (:data:`STATE_SIZE` numbers, layout :class:`StateLayout`) holds the whole
plan state, so that footholds can be changed online:

* the phase index :math:`k` and the feet at the start of the current phase
  (``x, y, yaw`` of each foot);
* a **window** of the :data:`WINDOW` phases :math:`k, \dots, k + W - 1`, each a *phase
  record* (support, duration, feet at the end of the phase, swing height, final flag;
  :data:`RECORD_FIELDS`) and its *derived* quantities (start time, CP at the start, end-of-step
  CP :math:`\xi_{eos}`, ideal ZMP; :data:`DERIVED_FIELDS`);
* the support polygon of phase :math:`k` (padded to ``MAX_VERTICES``) and the margin of the
  phase's ideal ZMP to it;
* the step adjustment's part (:attr:`StateLayout.adjust`);
* the polygon's edge directions and the projection's tolerance
  (:func:`cpmodel.projection.build_polygon_edges`): per-phase constants of the projection's
  inside test, computed with the polygon so that the control period does not.

Phase records are the rows of a *plan table* held by the controller's host (the plan is
data, not state: it does not change during a walk): the straight plan of the paper's
benchmark (:func:`build_straight_plan_phase`, a closed-form function of the phase index and
the parameters) or a footstep plan (:mod:`cpmodel.footsteps`). When
:math:`t_k + \epsilon \ge t_{start,k+1}` (``TIME_EPS``) the window shifts by one phase (at
most one phase change per control period, so the control period must not exceed the
shortest phase): the host's next record (row :func:`plan_row_index`) enters at the end, the
derived quantities and the polygon are recomputed (:func:`build_cp_plan_advance`). This part
is a short-circuit branch of the generated code: it runs only at phase changes.

End-of-step CPs (Sec. III-B) per window slot :math:`j` (the phase after it is :math:`j + 1`):
the final (standing) phase ends at its rest point, the midpoint of the feet; a phase followed
by a double support ends at that phase's midpoint of the feet; otherwise, for ``eos_method``
0 ("offset"), at the stance ankle of the next phase plus ``cp_offset`` (forward, inward) in
that foot's frame; for 1 ("recursion"), by the backward recursion
:math:`\xi_{eos,j} = a_{j+1} + e^{-\omega t_{j+1}}(\xi_{eos,j+1} - a_{j+1})` (eq. 13 run
backwards, anchor :math:`a` the stance ankle plus ``zmp_anchor_offset``). The last slot's
successor is not in the window: it is taken to be a single-support phase on the foot that
has just landed, whose end-of-step CP is its anchor (recursion) — exact whenever the window
reaches the final phase, i.e. for plans of at most ``WINDOW - 2`` steps, and otherwise a
relative truncation error of order :math:`e^{-\omega\, t_{step} (W - 1)}` (about
:math:`3\cdot10^{-9}` for the benchmark's :math:`\omega t_{step} = 2.8`; measured in the tests).

Per control period (:func:`build_cp_control_output`): :math:`\tau = \max(t - t_{start}, 0)`;
the reference CP (13) :math:`\xi_{ref} = p + e^{\omega \min(\tau, t_{phase})}(\xi_{start} - p)`;
CPT (``mode`` 0): :math:`dT` = ``dT`` and :math:`\xi_d = \xi_{ref}(t + dT)` in the window
phase that contains :math:`t + dT` (``cpt_reference`` 0), or the current phase's (13)
extrapolated (1); CPS (``mode`` 1): :math:`\xi_d = \xi_{eos}` and
:math:`dT = \max(t_{phase} - \tau, dT_{min})`, :math:`dT_{min}` in the final phase; then eq.
(7), the law (12) and the projection (:func:`cpmodel.controllers.build_cp_controller_step`;
its outside cases, Fig. 9 cases 2 and 3, are a short-circuit branch of the generated code that
runs only when the desired ZMP leaves the polygon);
the swing feet follow the quintic blend :math:`h(s) = 10s^3 - 15s^4 + 6s^5` of
:math:`s = \tau / t_{phase}` in position and yaw, lifted by
:math:`z = h_{swing}\,64\,(s(1-s))^3` (:func:`build_swing_feet`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca

from cpmodel.branch import first_argument, short_circuit
from cpmodel.cp_control import build_cp_control_law, build_cps_dT, build_ideal_zmp
from cpmodel.lip import build_capture_point, build_cp_solution
from cpmodel.polygon import MAX_VERTICES
from cpmodel.projection import (
    build_polygon_edges,
    build_projection_inside,
    projection_branch,
)
from cpmodel.step_adjust import build_step_adjuster

__all__ = [
    "DERIVED_FIELDS",
    "N_LOOP_OUTPUTS",
    "OUTPUT_NAMES",
    "PARAMETER_NAMES",
    "RECORD_FIELDS",
    "STATE_SIZE",
    "TIME_EPS",
    "WINDOW",
    "StateLayout",
    "build_cp_adjust_due",
    "build_cp_advance_due",
    "build_cp_control_output",
    "build_cp_controller",
    "build_cp_controller_step",
    "build_cp_period_targets",
    "build_cp_plan_advance",
    "build_cp_plan_init",
    "build_cp_retime",
    "build_cp_state_hold",
    "build_cp_step_adjust",
    "build_cp_touchdown",
    "build_cp_touchdown_due",
    "build_footstep_zmp",
    "build_polygon_margin",
    "build_straight_plan_phase",
    "build_support_polygon",
    "build_swing_feet",
    "layout",
    "plan_row_index",
]

TIME_EPS = 1e-9  # [s] a time within this of a phase start belongs to the new phase
#: The hold of a step without touchdown ends this long after the current time [s]: the next
#: period (any period longer than it) either holds again or, at touchdown, ends the step
#: (:func:`build_cp_touchdown_due`).
_HOLD_STEP = 10.0 * TIME_EPS
#: Longest time step [s] of the re-targeted landing's filter (a longer gap since its last
#: update is cut to it).
_MAX_FILTER_STEP = 0.01
#: Number of phases held in the controller state (the current one and W - 1 upcoming).
WINDOW = 8
#: Relative tolerance of repeated / collinear hull vertices (as cpmodel.polygon).
_POLY_EPS = 1e-12

#: Controller parameters, the order of the vector ``p`` (FMU names; choices as doubles).
PARAMETER_NAMES: tuple[str, ...] = (
    "com_height", "gravity", "mode", "cpt_reference", "dT", "dT_min", "step_length",
    "step_width", "step_time", "n_steps", "foot_length", "foot_width", "initial_ds_time",
    "final_ds_time", "swing_height", "eos_method", "first_swing", "cp_offset_forward",
    "cp_offset_inward", "zmp_anchor_forward", "zmp_anchor_inward",
    # step adjustment (cpmodel.step_adjust)
    "step_adjustment", "max_step_length", "min_step_width", "max_step_width", "min_step_time",
    "max_step_time", "adjust_weight_step", "adjust_weight_offset", "adjust_weight_time",
    "adjust_deadband", "adjust_lock_time", "adjust_zmp_margin", "adjust_max_foot_speed",
    "adjust_max_foot_accel", "adjust_max_time_rate", "adjust_retarget_bandwidth",
    # contact timing (build_cp_touchdown)
    "contact_timing", "contact_early_window", "contact_max_delay",
)  # fmt: skip

#: Fields of a phase record (what a plan source provides per phase).
RECORD_FIELDS: tuple[str, ...] = (
    "support", "duration", "left_x", "left_y", "left_yaw", "right_x", "right_y", "right_yaw",
    "swing_height", "final",
)  # fmt: skip
#: Fields derived from the records of the window (recomputed when it shifts).
DERIVED_FIELDS: tuple[str, ...] = (
    "t_start", "cp_start_x", "cp_start_y", "eos_x", "eos_y", "zmp_x", "zmp_y",
)  # fmt: skip

#: Outputs of ``cp_controller`` after ``x_next``, in order.
OUTPUT_NAMES: tuple[str, ...] = (
    "cp", "zmp_desired", "zmp_cmd", "projection_case", "cp_desired", "cp_ref", "dT",
    "foot_left", "foot_right", "support", "step_index", "walking_done", "next_foot",
    "step_duration",
)  # fmt: skip
#: The outputs the LIP closed loops record (``cp`` .. ``walking_done``, the paper's signals;
#: the adjusted step ``next_foot``, ``step_duration`` follows them).
N_LOOP_OUTPUTS: int = OUTPUT_NAMES.index("walking_done") + 1

_NR, _ND = len(RECORD_FIELDS), len(DERIVED_FIELDS)
_R = {name: i for i, name in enumerate(RECORD_FIELDS)}
_D = {name: i for i, name in enumerate(DERIVED_FIELDS)}
_P = {name: i for i, name in enumerate(PARAMETER_NAMES)}


@dataclass(frozen=True)
class StateLayout:
    """Offsets of the parts of the controller state ``x`` (one flat vector)."""

    window: int
    max_vertices: int

    @property
    def phase(self) -> int:
        """Phase index :math:`k`."""
        return 0

    @property
    def feet_start(self) -> slice:
        """Feet at the start of phase :math:`k`: left x, y, yaw, right x, y, yaw."""
        return slice(1, 7)

    @property
    def records(self) -> slice:
        """Window records, ``window`` rows of :data:`RECORD_FIELDS` (row-major)."""
        return slice(7, 7 + self.window * _NR)

    @property
    def derived(self) -> slice:
        """Window derived quantities, ``window`` rows of :data:`DERIVED_FIELDS`."""
        start = self.records.stop
        return slice(start, start + self.window * _ND)

    @property
    def vertices(self) -> slice:
        """Support polygon of phase :math:`k`, 2 x max_vertices, column-major."""
        start = self.derived.stop
        return slice(start, start + 2 * self.max_vertices)

    @property
    def n_vertices(self) -> int:
        """Number of real polygon vertices."""
        return self.vertices.stop

    @property
    def zmp_margin(self) -> int:
        """Margin of phase k's ideal ZMP to its polygon [m] (> 0 inside)."""
        return self.vertices.stop + 1

    @property
    def adjust(self) -> slice:
        """Step adjustment (:func:`build_cp_step_adjust`): the shift of the plan's later
        footholds (2), and the current phase's planned landing of the swing foot (2),
        duration (1) and end-of-step CP (2), as the phase started, and the velocity of the
        re-targeted landing (2, zero at the phase start) and the time of its last update (1,
        the phase's start time at its start)."""
        start = self.vertices.stop + 2
        return slice(start, start + 10)

    @property
    def edges(self) -> slice:
        """The support polygon's edge unit directions (2 x max_vertices, column-major) and
        the projection's tolerance, :func:`cpmodel.projection.build_polygon_edges` of the
        polygon: per-phase constants of the projection's inside test (recomputed with the
        polygon, by :func:`build_cp_plan_init` and :func:`build_cp_plan_advance`)."""
        start = self.adjust.stop
        return slice(start, start + 2 * self.max_vertices + 1)

    @property
    def size(self) -> int:
        """Length of ``x``."""
        return self.edges.stop


def layout(window: int = WINDOW, max_vertices: int = MAX_VERTICES) -> StateLayout:
    """The state layout of a window of ``window`` phases."""
    return StateLayout(window, max_vertices)


STATE_SIZE = layout().size


# ----------------------------------------------------------------------------------- helpers
def _sel(cond: ca.SX, a: ca.SX, b: ca.SX) -> ca.SX:
    """Exact ``cond ? a : b`` for finite values."""
    return ca.if_else(cond, a, b)


def _midpoint(feet: ca.SX) -> ca.SX:
    """The midpoint of the feet (left x, y, yaw, right x, y, yaw)."""
    return 0.5 * (feet[0:2] + feet[3:5])


def _pick(index: ca.SX, values: list[ca.SX]) -> ca.SX:
    """``values[index]`` for a symbolic integer-valued index (exact: one term is non-zero)."""
    out = values[0]
    for j in range(1, len(values)):
        out = ca.if_else(index == j, values[j], out)
    return out


def _rot(yaw: ca.SX, v: ca.SX) -> ca.SX:
    """Rotate the 2-vector ``v`` by ``yaw`` (exact for yaw = 0)."""
    c, s = ca.cos(yaw), ca.sin(yaw)
    return ca.vertcat(v[0] * c - v[1] * s, v[0] * s + v[1] * c)


def _rectangle(center: ca.SX, yaw: ca.SX, length: ca.SX, width: ca.SX) -> list[ca.SX]:
    """CCW corners from the rear right one (as :func:`cpmodel.polygon.rectangle`)."""
    hx, hy = 0.5 * length, 0.5 * width
    c, s = ca.cos(yaw), ca.sin(yaw)
    out = []
    for lx, ly in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)):
        out.append(ca.vertcat(lx * c + ly * (-s) + center[0], lx * s + ly * c + center[1]))
    return out


def _cross(o: ca.SX, a: ca.SX, b: ca.SX) -> ca.SX:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


# ------------------------------------------------------------------------------ the law
@cache
def _build_cp_controller_law(max_vertices: int) -> ca.Function:
    """SX part of :func:`build_cp_controller_step`: eq. (7), the law (12) and the inside
    test of the projection (case 1) against the polygon's edges."""
    m = max_vertices
    com, vel = ca.SX.sym("com", 2), ca.SX.sym("com_vel", 2)
    cpd, dT, w = ca.SX.sym("cp_desired", 2), ca.SX.sym("dT"), ca.SX.sym("omega")
    verts, dirs = ca.SX.sym("vertices", 2, m), ca.SX.sym("edge_directions", 2, m)
    tol = ca.SX.sym("tolerance")
    cp = build_capture_point()(com, vel, w)
    p_d = build_cp_control_law()(cp, cpd, w, dT)
    inside = build_projection_inside(m)(p_d, verts, dirs, tol)
    return ca.Function(
        "cp_controller_law", [com, vel, cpd, dT, w, verts, dirs, tol], [cp, p_d, inside],
        ["com", "com_vel", "cp_desired", "dT", "omega", "vertices", "edge_directions",
         "tolerance"], ["cp", "zmp_desired", "inside"], {"cse": True},
    )  # fmt: skip


def _law_and_projection(
    com: ca.MX, vel: ca.MX, cpd: ca.MX, dT: ca.MX, w: ca.MX, verts: ca.MX, nv: ca.MX,
    dirs: ca.MX, tol: ca.MX,
) -> tuple[ca.MX, ca.MX, ca.MX, ca.MX]:  # fmt: skip
    """``(cp, zmp_desired, zmp_cmd, projection_case)``: eqs. (7), (12) and Sec. III-D, the
    projection's outside cases in a short-circuit branch; ``dirs``, ``tol`` are
    :func:`cpmodel.projection.build_polygon_edges` of the polygon."""
    cp, p_d, inside = _build_cp_controller_law(verts.size2())(com, vel, cpd, dT, w, verts,
                                                              dirs, tol)  # fmt: skip
    p_p, case = projection_branch(p_d, cp, cpd, verts, nv, inside)
    return cp, p_d, p_p, case


@cache
def build_cp_controller_step(max_vertices: int = MAX_VERTICES) -> ca.Function:
    """``(com, com_vel, cp_desired, dT, omega, vertices, n_vertices) ->
    (cp, zmp_desired, zmp_cmd, projection_case)``: eqs. (7), (12) and Sec. III-D.

    An MX Function: the projection's outside cases are a short-circuit branch
    (:func:`cpmodel.projection.projection_branch`) that runs only when the desired ZMP is
    outside the support polygon; the numbers are those of
    :func:`cpmodel.projection.build_projection` bit for bit.
    """
    com, vel = ca.MX.sym("com", 2), ca.MX.sym("com_vel", 2)
    cpd, dT, w = ca.MX.sym("cp_desired", 2), ca.MX.sym("dT"), ca.MX.sym("omega")
    verts, nv = ca.MX.sym("vertices", 2, max_vertices), ca.MX.sym("n_vertices")
    dirs, tol = build_polygon_edges(max_vertices)(verts, nv)
    cp, p_d, p_p, case = _law_and_projection(com, vel, cpd, dT, w, verts, nv, dirs, tol)
    return ca.Function(
        "cp_controller_step",
        [com, vel, cpd, dT, w, verts, nv],
        [cp, p_d, p_p, case],
        ["com", "com_vel", "cp_desired", "dT", "omega", "vertices", "n_vertices"],
        ["cp", "zmp_desired", "zmp_cmd", "projection_case"],
    )


# ------------------------------------------------------------------------------- geometry
def _hull_tolerances(X: list[ca.SX], Y: list[ca.SX]) -> tuple[ca.SX, ca.SX]:
    """``(tol, dup_tol2)`` of the hull of the corners ``X``, ``Y``: the collinearity
    tolerance of a cross product and the squared distance under which corners coincide
    (:func:`build_support_polygon`)."""
    scale = ca.fmax(1.0, ca.mmax(ca.fabs(ca.vertcat(*X, *Y))))
    return _POLY_EPS * scale * scale, (_POLY_EPS * scale) ** 2


def _dist2(ax: ca.SX, ay: ca.SX, bx: ca.SX, by: ca.SX) -> ca.SX:
    dx, dy = bx - ax, by - ay
    return dx * dx + dy * dy


def _hull_wrap(
    X: list[ca.SX], Y: list[ca.SX], cx: ca.SX, cy: ca.SX, tol: ca.SX, dup_tol2: ca.SX
) -> tuple[ca.SX, ca.SX]:
    """The next vertex b of the wrap from c: no corner strictly right of c -> b, the
    farthest of those collinear with it (b starts at c itself, which the first corner apart
    from c replaces: collinear with c -> c and farther)."""
    bx, by = cx, cy
    for j in range(len(X)):
        dx, dy = X[j] - cx, Y[j] - cy
        dj = dx * dx + dy * dy
        ex, ey = bx - cx, by - cy
        cross = ex * dy - ey * dx  # < 0: corner j right of c -> b
        farther = ca.logic_and(dj > ex * ex + ey * ey,
                               _dist2(bx, by, X[j], Y[j]) > dup_tol2)  # fmt: skip
        better = ca.logic_or(cross < -tol, ca.logic_and(ca.fabs(cross) <= tol, farther))
        take = ca.logic_and(dj > dup_tol2, better)
        bx, by = _sel(take, X[j], bx), _sel(take, Y[j], by)
    return bx, by


def _hull_smallest(X: list[ca.SX], Y: list[ca.SX], dup_tol2: ca.SX) -> tuple[ca.SX, ca.SX]:
    """The lexicographically smallest corner (the lowest-index corner coinciding with it: a
    duplicate counts once, by its lowest index)."""
    sx, sy = X[0], Y[0]
    for j in range(1, len(X)):
        less = ca.logic_or(X[j] < sx, ca.logic_and(X[j] == sx, Y[j] < sy))
        sx, sy = _sel(less, X[j], sx), _sel(less, Y[j], sy)
    for j in range(len(X) - 1, -1, -1):
        same = _dist2(sx, sy, X[j], Y[j]) <= dup_tol2
        sx, sy = _sel(same, X[j], sx), _sel(same, Y[j], sy)
    return sx, sy


def _hull_first(
    X: list[ca.SX], Y: list[ca.SX], tol: ca.SX, dup_tol2: ca.SX
) -> tuple[ca.SX, ca.SX]:
    """The wrap's first vertex: the one after the smallest corner (:func:`_hull_smallest`).
    That corner is on the hull, but within the tolerance it may lie on an edge (feet side by
    side, x apart by rounding), so the wrap starts at the vertex after it, which is one, and
    closes there."""
    return _hull_wrap(X, Y, *_hull_smallest(X, Y, dup_tol2), tol, dup_tol2)


def _hull_step(
    X: list[ca.SX], Y: list[ca.SX], first: tuple[ca.SX, ca.SX], tol: ca.SX, dup_tol2: ca.SX,
    walk: tuple[ca.SX, ca.SX, ca.SX, ca.SX],
) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:  # fmt: skip
    """One wrapping step: ``walk`` = (current vertex x, y, vertices so far, closed) ->
    the next; once the wrap is back at the ``first`` vertex it stays (closed)."""
    cx, cy, count, done = walk
    bx, by = _hull_wrap(X, Y, cx, cy, tol, dup_tol2)
    closed = ca.logic_or(done, ca.logic_and(bx == first[0], by == first[1]))
    return (_sel(closed, cx, bx), _sel(closed, cy, by), count + ca.if_else(closed, 0.0, 1.0),
            closed)  # fmt: skip


def _hull_rotation(walk: list[tuple[ca.SX, ca.SX]], count: ca.SX) -> ca.SX:
    """Position ``r`` of the lexicographically smallest of the ``count`` walk vertices."""
    r, rx, ry = ca.SX(0.0), walk[0][0], walk[0][1]
    for j in range(1, len(walk)):
        wx, wy = walk[j]
        less = ca.logic_and(j < count, ca.logic_or(wx < rx, ca.logic_and(wx == rx, wy < ry)))
        r, rx, ry = _sel(less, float(j), r), _sel(less, wx, rx), _sel(less, wy, ry)
    return r


def _hull_slot(
    k: ca.SX | float, walk: list[tuple[ca.SX, ca.SX]], count: ca.SX, r: ca.SX
) -> ca.SX:  # fmt: skip
    """Slot ``k`` of the hull from its smallest vertex, padded with the last one: walk
    vertex (min(k, count - 1) + r) mod count (a copy)."""
    m = len(walk)
    i = ca.fmin(k, count - 1.0) + r
    i = _sel(i >= count, i - count, i)
    ox, oy = walk[m - 1]
    for j in range(m - 2, -1, -1):
        ox, oy = _sel(i == j, walk[j][0], ox), _sel(i == j, walk[j][1], oy)
    return ca.vertcat(ox, oy)


def _double_support_polygon(pts: list[ca.SX], m: int) -> tuple[ca.SX, ca.SX]:
    """``(vertices (2, m), n_vertices)`` of the hull of the soles' corners ``pts`` by gift
    wrapping (:func:`build_support_polygon`), as one SX expression (the controller's state
    runs the same steps as loops: :func:`_build_double_support_polygon`)."""
    X = [q[0] for q in pts]
    Y = [q[1] for q in pts]
    tol, dup_tol2 = _hull_tolerances(X, Y)
    first = _hull_first(X, Y, tol, dup_tol2)
    state = (first[0], first[1], ca.SX(1.0), ca.SX(0.0))
    walk = [first]
    for _step in range(1, m):
        state = _hull_step(X, Y, first, tol, dup_tol2, state)
        walk.append(state[:2])
    count = state[2]
    r = _hull_rotation(walk, count)
    return ca.horzcat(*[_hull_slot(float(k), walk, count, r) for k in range(m)]), count


@cache
def _build_double_support_polygon(max_vertices: int) -> ca.Function:
    """The double-support branch of :func:`_build_phase_polygon`: the steps of
    :func:`_double_support_polygon` as generated loops (the wrapping steps a ``mapaccum``,
    the slots of the result a ``map``; the first vertex by the same wrapping step, started
    at the smallest corner before a first vertex exists), so that its code, which runs once
    per double support, is a fraction of the unrolled expression's (the same operations, the
    same numbers; the step's selections may turn a -0.0 into 0.0)."""
    m = max_vertices
    left, right = ca.SX.sym("left", 3), ca.SX.sym("right", 3)
    length, width = ca.SX.sym("foot_length"), ca.SX.sym("foot_width")
    rect_l, rect_r = _sole_corners(left, right, length, width)
    n = len(rect_l + rect_r)  # corners of the two soles
    # the wrapping step: (walk; corners, first vertex, tolerances) -> (walk, its vertex)
    walk_in, const = ca.SX.sym("walk", 4), ca.SX.sym("corners", 2 * n + 4)
    X, Y = [const[j] for j in range(n)], [const[n + j] for j in range(n)]
    first, tols = (const[2 * n], const[2 * n + 1]), (const[2 * n + 2], const[2 * n + 3])
    nxt = _hull_step(X, Y, first, *tols, tuple(walk_in[i] for i in range(4)))
    step = ca.Function("hull_wrap_step", [walk_in, const],
                       [ca.vertcat(*nxt), ca.vertcat(*nxt[:2])], ["walk", "corners"],
                       ["walk_next", "vertex"], {"cse": True})  # fmt: skip
    # a slot of the result: (k; walk vertices, count, rotation) -> vertex
    k, walk_sym = ca.SX.sym("k"), ca.SX.sym("walk", 2 * m)
    cnt, rot = ca.SX.sym("count"), ca.SX.sym("r")
    walk = [(walk_sym[2 * j], walk_sym[2 * j + 1]) for j in range(m)]
    slot = ca.Function("hull_slot", [k, walk_sym, cnt, rot], [_hull_slot(k, walk, cnt, rot)],
                       ["k", "walk", "count", "r"], ["vertex"], {"cse": True})  # fmt: skip
    order = ca.Function("hull_rotation", [walk_sym, cnt], [_hull_rotation(walk, cnt)],
                        ["walk", "count"], ["r"], {"cse": True})  # fmt: skip
    # the corners and the wrap's start, the smallest corner (_hull_first without its wrap)
    Xs, Ys = [q[0] for q in rect_l + rect_r], [q[1] for q in rect_l + rect_r]
    tol, dup_tol2 = _hull_tolerances(Xs, Ys)
    smallest = _hull_smallest(Xs, Ys, dup_tol2)
    start = ca.Function("hull_start", [left, right, length, width],
                        [ca.vertcat(*Xs, *Ys, *smallest, tol, dup_tol2)],
                        ["left", "right", "foot_length", "foot_width"], ["corners"],
                        {"cse": True})  # fmt: skip
    # the loops, in MX
    support = ca.MX.sym("support")
    left_m, right_m = ca.MX.sym("left", 3), ca.MX.sym("right", 3)
    length_m, width_m = ca.MX.sym("foot_length"), ca.MX.sym("foot_width")
    zmp = ca.MX.sym("zmp", 2)
    corners = start(left_m, right_m, length_m, width_m)
    # the first vertex: the wrapping step from the smallest corner, with no first vertex
    # yet (inf: no corner equals it, so the step does not close)
    xy, tols = corners[: 2 * n], corners[2 * n + 2 :]
    walk0, first_m = step(ca.vertcat(corners[2 * n : 2 * n + 2], 0.0, 0.0),
                          ca.vertcat(xy, ca.inf, ca.inf, tols))  # fmt: skip
    corners = ca.vertcat(xy, first_m, tols)
    states, vertices = step.mapaccum("hull_wrap", m - 1)(walk0, ca.repmat(corners, 1, m - 1))
    walk_all = ca.vec(ca.horzcat(first_m, vertices))  # x0, y0, x1, y1, ...
    count = states[2, m - 2]
    r = order(walk_all, count)
    slots = slot.map("hull_slots", "serial", m, [1, 2, 3], [])(
        ca.DM(list(range(m))).T, walk_all, count, r)
    margin = build_polygon_margin(m)(zmp, slots, count)
    return ca.Function("double_support_polygon",
                       [support, left_m, right_m, length_m, width_m, zmp],
                       [ca.vertcat(ca.vec(slots), count, margin)],
                       ["support", "left", "right", "foot_length", "foot_width", "zmp"],
                       ["polygon"])  # fmt: skip


def _sole_corners(
    left: ca.SX, right: ca.SX, length: ca.SX, width: ca.SX
) -> tuple[list[ca.SX], list[ca.SX]]:
    """The corners of the left and the right sole (CCW from the rear right one)."""
    return (_rectangle(left[:2], left[2], length, width),
            _rectangle(right[:2], right[2], length, width))  # fmt: skip


def _single_support_polygon(
    support: ca.SX, rect_l: list[ca.SX], rect_r: list[ca.SX], m: int
) -> ca.SX:
    """The stance sole's corners padded to ``m`` columns (:func:`build_support_polygon`)."""

    def padded(rect: list[ca.SX]) -> ca.SX:
        return ca.horzcat(*rect, *([rect[-1]] * (m - 4)))

    return _sel(support == 1, padded(rect_l), padded(rect_r))


@cache
def build_support_polygon(max_vertices: int = MAX_VERTICES) -> ca.Function:
    r"""Support polygon: the stance sole, or the convex hull of both soles in double support.

    ``(support, left, right, foot_length, foot_width) -> (vertices, n_vertices)``; ``left``
    and ``right`` are the feet ``(x, y, yaw)``. The polygon is CCW, padded to
    ``max_vertices`` columns by repeating its last vertex (:func:`cpmodel.polygon.pad_polygon`).
    Single support: the stance sole's corners from its rear right one. Double support: the
    hull of the 8 corners without repeated or collinear vertices, from the lexicographically
    smallest vertex, as Andrew's monotone chain (:func:`cpmodel.polygon.convex_hull`) gives
    it, by gift wrapping: from the current vertex :math:`c` the next one is the corner
    :math:`b` with no corner strictly right of :math:`c \to b` (cross product below
    :math:`-10^{-12} s^2`, :math:`s = \max(1, \max |coordinate|)`, the tolerance of
    :func:`cpmodel.polygon.normalize_polygon`), of those collinear with it (within the
    tolerance) the farthest, so that no collinear vertex is kept. Corners within
    :math:`10^{-12} s` of each other count once, by their lowest index. The vertices are
    copies of the corners' coordinates (no arithmetic on them): ``max_vertices - 1``
    wrapping steps over the 8 corners (a hull of 8 corners has at most 8 vertices).

    The controller's state uses the two cases as separate branches
    (:func:`build_cp_plan_advance`): a single-support phase does not compute the hull, and
    a double-support phase runs the same steps as generated loops
    (:func:`_build_double_support_polygon`), the same numbers.
    """
    m = max_vertices
    support = ca.SX.sym("support")
    left, right = ca.SX.sym("left", 3), ca.SX.sym("right", 3)
    length, width = ca.SX.sym("foot_length"), ca.SX.sym("foot_width")
    rect_l, rect_r = _sole_corners(left, right, length, width)
    double, count = _double_support_polygon(rect_l + rect_r, m)
    is_double = support == 0
    vertices = ca.if_else(is_double, double, _single_support_polygon(support, rect_l, rect_r, m))
    n_vertices = ca.if_else(is_double, count, 4.0)
    return ca.Function(
        "support_polygon",
        [support, left, right, length, width],
        [vertices, n_vertices],
        ["support", "left", "right", "foot_length", "foot_width"],
        ["vertices", "n_vertices"],
        {"cse": True},
    )


@cache
def _build_phase_polygon(max_vertices: int, double: bool) -> ca.Function:
    """``(support, left, right, foot_length, foot_width, zmp) -> ([vec(vertices);
    n_vertices; margin])``: one branch of the phase's polygon in the state
    (:func:`_with_polygon`), the double-support hull or the stance sole, and the margin of
    the phase's ideal ZMP ``zmp`` to it (:func:`build_polygon_margin`)."""
    m = max_vertices
    if double:
        return _build_double_support_polygon(m)
    support = ca.SX.sym("support")
    left, right = ca.SX.sym("left", 3), ca.SX.sym("right", 3)
    length, width = ca.SX.sym("foot_length"), ca.SX.sym("foot_width")
    zmp = ca.SX.sym("zmp", 2)
    rect_l, rect_r = _sole_corners(left, right, length, width)
    verts, nv = _single_support_polygon(support, rect_l, rect_r, m), ca.SX(4.0)
    margin = build_polygon_margin(m)(zmp, verts, nv)
    name = "single_support_polygon"
    return ca.Function(name, [support, left, right, length, width, zmp],
                       [ca.vertcat(ca.vec(verts), nv, margin)],
                       ["support", "left", "right", "foot_length", "foot_width", "zmp"],
                       ["polygon"], {"cse": True})  # fmt: skip


@cache
def _build_margin_edge() -> ca.Function:
    """Edge i of :func:`build_polygon_margin`: ``(point, a, b_next, b_first, i, n_vertices)
    -> (valid, outward, dist)``, the edge from vertex ``a`` to the next real vertex
    (``b_next``, or ``b_first`` after the last real one), the outward distance of ``point``
    to its line and its distance to the segment; ``valid`` 1 for a real edge."""
    point, a = ca.SX.sym("point", 2), ca.SX.sym("a", 2)
    b_next, b_first = ca.SX.sym("b_next", 2), ca.SX.sym("b_first", 2)
    i, nv = ca.SX.sym("i"), ca.SX.sym("n_vertices")
    b = ca.if_else((i + 1.5) < nv, b_next, b_first)
    e = b - a
    length2 = e[0] * e[0] + e[1] * e[1]
    length = ca.sqrt(length2)
    pa = point - a
    outward = (e[1] * pa[0] - e[0] * pa[1]) / ca.fmax(length, 1e-300)
    t = ca.fmin(ca.fmax((pa[0] * e[0] + pa[1] * e[1]) / ca.fmax(length2, 1e-300), 0.0), 1.0)
    q = pa - t * e
    dist = ca.sqrt(q[0] * q[0] + q[1] * q[1])
    return ca.Function("polygon_margin_edge", [point, a, b_next, b_first, i, nv],
                       [(i + 0.5) < nv, outward, dist],
                       ["point", "a", "b_next", "b_first", "i", "n_vertices"],
                       ["valid", "outward", "dist"], {"cse": True})  # fmt: skip


@cache
def build_polygon_margin(max_vertices: int = MAX_VERTICES) -> ca.Function:
    """``(point, vertices, n_vertices) -> (margin)``: signed distance to a padded CCW polygon.

    Inside: the distance to the nearest edge line (> 0); outside: minus the Euclidean
    distance to the polygon (as :func:`cpmodel.polygon.polygon_margin`). The edges are a
    generated loop (a ``map`` of :func:`_build_margin_edge`), their maximum and minimum an
    SX fold in edge order; called with SX arguments it inlines to the same operations.

    Parameters
    ----------
    max_vertices : int, optional
        Number of columns of ``vertices``.
    """
    m = max_vertices
    valid, outward = ca.SX.sym("valid", 1, m), ca.SX.sym("outward", 1, m)
    dist = ca.SX.sym("dist", 1, m)
    d_line = ca.SX(-1e30)  # max over edges of the outward distance to the edge line
    d_seg = ca.SX(1e30)  # min over edges of the distance to the segment
    for i in range(m):
        d_line = ca.if_else(valid[i], ca.fmax(d_line, outward[i]), d_line)
        d_seg = ca.if_else(valid[i], ca.fmin(d_seg, dist[i]), d_seg)
    fold = ca.Function("polygon_margin_fold", [valid, outward, dist],
                       [ca.if_else(d_line <= 0.0, -d_line, -d_seg)],
                       ["valid", "outward", "dist"], ["margin"], {"cse": True})  # fmt: skip
    point = ca.MX.sym("point", 2)
    verts, nv = ca.MX.sym("vertices", 2, m), ca.MX.sym("n_vertices")
    edges = _build_margin_edge().map("polygon_margin_edges", "serial", m, [0, 3, 5], [])
    nxt = ca.horzcat(verts[:, 1:], verts[:, 0])
    per_edge = edges(point, verts, nxt, verts[:, 0], ca.DM(list(range(m))).T, nv)
    return ca.Function(
        "polygon_margin", [point, verts, nv], [fold(*per_edge)],
        ["point", "vertices", "n_vertices"], ["margin"],
    )  # fmt: skip


@cache
def build_swing_feet() -> ca.Function:
    r"""Planned feet during a phase: ``(support, time_in_phase, duration, start, end,
    swing_height) -> (foot_left, foot_right)``.

    ``start`` and ``end`` are the feet (left x, y, yaw, right x, y, yaw) at the phase's start
    and end; outputs are (x, y, z, yaw). Position and yaw follow the quintic blend
    :math:`h(s) = s^3 (10 - 15 s + 6 s^2)` of :math:`s = \mathrm{clip}(\tau / t_{phase}, 0, 1)`
    (zero velocity and acceleration at lift-off and touch-down); the swinging foot (the one not
    in support) is lifted by :math:`z = h_{swing}\, 64\, (s (1 - s))^3`.
    """
    support, tau, T = ca.SX.sym("support"), ca.SX.sym("time_in_phase"), ca.SX.sym("duration")
    start, end, lift = ca.SX.sym("start", 6), ca.SX.sym("end", 6), ca.SX.sym("swing_height")
    s = ca.fmin(ca.fmax(tau / T, 0.0), 1.0)
    h = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
    u = s * (1.0 - s)
    z = lift * 64.0 * (u * u * u)
    feet = []
    for side, swinging in ((0, support == 2), (3, support == 1)):
        a, b = start[side : side + 3], end[side : side + 3]
        xy = a[:2] + h * (b[:2] - a[:2])
        yaw = a[2] + h * (b[2] - a[2])
        feet.append(ca.vertcat(xy, ca.if_else(swinging, z, 0.0), yaw))
    return ca.Function(
        "swing_feet",
        [support, tau, T, start, end, lift],
        feet,
        ["support", "time_in_phase", "duration", "start", "end", "swing_height"],
        ["foot_left", "foot_right"],
    )


# ----------------------------------------------------------------------------------- plan
def _omega(p: ca.SX) -> ca.SX:
    return ca.sqrt(p[_P["gravity"]] / p[_P["com_height"]])


@cache
def build_straight_plan_phase() -> ca.Function:
    r"""The paper's benchmark plan as a plan source: ``(phase, p) -> (record)``.

    Phase 0 is the initial double support (``initial_ds_time``), phases
    :math:`1 \dots n` the steps (``step_time``), phase :math:`n + 1` the final standing
    phase (``final_ds_time``, flag ``final``); later indices repeat the final phase. The feet
    start at :math:`y = \pm w/2`, :math:`x = 0`; step :math:`i` puts the swing foot
    (``first_swing`` 0: right first, 1: left first; then alternating) at
    :math:`x = i L` on its own side.
    """
    i, p = ca.SX.sym("phase"), ca.SX.sym("p", len(PARAMETER_NAMES))
    n = p[_P["n_steps"]]
    length = p[_P["step_length"]]
    half = 0.5 * p[_P["step_width"]]
    right_first = p[_P["first_swing"]] < 0.5
    m = ca.fmin(i, n)  # steps done by the end of phase i
    even = 2.0 * ca.floor(m / 2.0)  # last even step <= m (0 if none)
    odd = ca.fmax(2.0 * ca.floor((m + 1.0) / 2.0) - 1.0, 0.0)  # last odd step <= m
    left_step = _sel(right_first, even, odd)
    right_step = _sel(right_first, odd, even)
    step_no = ca.fmin(i, n + 1.0)
    is_initial = step_no < 0.5
    is_final = step_no > n + 0.5
    # in step i the right foot swings if (i odd) == right_first
    i_odd = ca.fmod(step_no, 2.0) > 0.5
    right_swings = i_odd == right_first
    support = _sel(ca.logic_or(is_initial, is_final), 0.0, _sel(right_swings, 1.0, 2.0))
    duration = _sel(
        is_initial, p[_P["initial_ds_time"]], _sel(is_final, p[_P["final_ds_time"]],
                                                   p[_P["step_time"]])
    )  # fmt: skip
    record = ca.vertcat(
        support, duration, left_step * length, half, 0.0, right_step * length, -half, 0.0,
        p[_P["swing_height"]], _sel(is_final, 1.0, 0.0),
    )  # fmt: skip
    return ca.Function("straight_plan_phase", [i, p], [record], ["phase", "p"], ["record"])


def _offset_point(foot: ca.SX, side_left: ca.SX, forward: ca.SX, inward: ca.SX) -> ca.SX:
    """The point (forward, inward) in the frame of ``foot`` (x, y, yaw); inward = -y on the
    left foot."""
    sign = _sel(side_left, -1.0, 1.0)
    return foot[:2] + _rot(foot[2], ca.vertcat(forward, sign * inward))


@cache
def build_footstep_zmp() -> ca.Function:
    """``(support, feet, p) -> (zmp)``: the conventional footstep ZMP reference of a phase.

    The stance ankle plus ``zmp_anchor_offset`` (forward, inward, in the foot's frame) in
    single support (the anchor of the end-of-step recursion), the midpoint of the feet in
    double support; ``feet`` = left x, y, yaw, right x, y, yaw.
    """
    support, feet = ca.SX.sym("support"), ca.SX.sym("feet", 6)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    is_left = support < 1.5
    foot = _sel(is_left, feet[0:3], feet[3:6])
    anchor = _offset_point(foot, is_left, p[_P["zmp_anchor_forward"]], p[_P["zmp_anchor_inward"]])
    zmp = _sel(support < 0.5, _midpoint(feet), anchor)
    return ca.Function("footstep_zmp", [support, feet, p], [zmp], ["support", "feet", "p"],
                       ["zmp"])  # fmt: skip


def _eos_rule(records: list[ca.SX], j: int, nxt_eos: ca.SX | None, p: ca.SX) -> ca.SX:
    """The end-of-step CP of phase ``j`` of a window of ``records``, given that of phase
    ``j + 1`` (``nxt_eos``; None for the window's last phase): the offset point or the
    recursion (``eos_method``), the midpoint of the feet before a double support or at the
    end. It depends on records ``j`` and ``j + 1`` only (and, by the recursion, on
    ``nxt_eos``)."""
    w = _omega(p)
    n = len(records)
    recursion = p[_P["eos_method"]] > 0.5
    rec = records[j]
    feet_end = rec[2:8]
    final = rec[_R["final"]] > 0.5
    rest = _midpoint(feet_end)
    if j + 1 < n:
        # phase j + 1 starts on the feet phase j ends on
        nrec = records[j + 1]
        next_double = nrec[_R["support"]] < 0.5
        is_left = nrec[_R["support"]] < 1.5
        foot = _sel(is_left, feet_end[0:3], feet_end[3:6])
        next_T = nrec[_R["duration"]]
        next_mid = _midpoint(nrec[2:8])
    else:
        # successor outside the window: a single support on the foot that just landed
        # (the one not in support during phase j), its end-of-step CP at its anchor
        lands_left = rec[_R["support"]] > 1.5
        foot = _sel(lands_left, feet_end[0:3], feet_end[3:6])
        is_left = lands_left
        next_double = ca.SX(0.0)
        next_T = ca.SX(0.0)
        next_mid = rest
    offset_pt = _offset_point(foot, is_left, p[_P["cp_offset_forward"]],
                              p[_P["cp_offset_inward"]])  # fmt: skip
    anchor = _offset_point(foot, is_left, p[_P["zmp_anchor_forward"]],
                           p[_P["zmp_anchor_inward"]])  # fmt: skip
    backward = anchor if nxt_eos is None else build_cp_solution()(nxt_eos, anchor, w, -next_T)
    e_j = _sel(recursion, backward, offset_pt)
    e_j = _sel(next_double, next_mid, e_j)
    return _sel(final, rest, e_j)


def _row_rule(rec: ca.SX, t: ca.SX, c0: ca.SX, eos: ca.SX, p: ca.SX) -> ca.SX:
    """The derived row (t_start, cp_start, eos, zmp) of a phase ``rec`` that starts at ``t``
    with the CP ``c0`` and ends with ``eos``: the ideal ZMP of eq. (13); a final phase
    rests at the midpoint of its feet."""
    final = rec[_R["final"]] > 0.5
    mid = _midpoint(rec[2:8])
    c0 = _sel(final, mid, c0)
    zmp = _sel(final, mid, build_ideal_zmp()(c0, eos, _omega(p), rec[_R["duration"]]))
    return ca.vertcat(t, c0, eos, zmp)


def _derive(
    records: list[ca.SX], t_start0: ca.SX, cp_start0: ca.SX, p: ca.SX
) -> list[ca.SX]:
    """Derived rows (t_start, cp_start, eos, zmp) of a window of records: the end-of-step
    CPs backwards (:func:`_eos_rule`), then the rows forwards (:func:`_row_rule`), each
    phase starting with the CP its predecessor ends with."""
    n = len(records)
    eos: list[ca.SX] = [ca.SX.zeros(2)] * n
    nxt_eos = None
    for j in range(n - 1, -1, -1):
        eos[j] = nxt_eos = _eos_rule(records, j, nxt_eos, p)
    rows = []
    t = t_start0
    for j in range(n):
        rows.append(_row_rule(records[j], t, cp_start0 if j == 0 else eos[j - 1], eos[j], p))
        t = t + records[j][_R["duration"]]
    return rows


def _derive_shifted(records: list[ca.SX], old_rows: list[ca.SX], p: ca.SX) -> list[ca.SX]:
    """:func:`_derive` of the window shifted by one phase (``records``: the new window,
    ``old_rows``: the rows of the old one) for ``eos_method`` "offset": the end-of-step CP
    of a phase then depends on its record and its successor's only (:func:`_eos_rule`), so
    the new rows 0 .. W - 3 are the old rows 1 .. W - 2 (the same records, the same start
    times by the same sums, the same start CPs) and only the last two are computed. The
    same numbers as :func:`_derive` (tested bit for bit); not for the recursion, whose
    end-of-step CPs all depend on the phase that enters."""
    n = len(records)
    e_last = _eos_rule(records, n - 1, None, p)
    e_prev = _eos_rule(records, n - 2, e_last, p)
    t_prev = old_rows[n - 1][_D["t_start"]]
    c_prev = old_rows[n - 2][_D["eos_x"] : _D["eos_y"] + 1]
    row_prev = _row_rule(records[n - 2], t_prev, c_prev, e_prev, p)
    t_last = t_prev + records[n - 2][_R["duration"]]
    return [*old_rows[1 : n - 1], row_prev, _row_rule(records[n - 1], t_last, e_prev, e_last, p)]


def _landing(record: ca.SX) -> ca.SX:
    """The swing foot's landing (x, y) of a single-support record (support 1: the right
    foot swings; double support: the left foot's position, unused)."""
    return _sel(record[_R["support"]] < 1.5, record[5:7], record[2:4])


def _pack(
    lay: StateLayout, k: ca.SX, feet_start: ca.SX, records: list[ca.SX], rows: list[ca.SX],
    shift: ca.SX,
) -> tuple[ca.SX, ca.SX]:  # fmt: skip
    """The state's parts before and after its polygon (:func:`_with_polygon` adds it)."""
    rec0 = records[0]
    nominal = ca.vertcat(shift, _landing(rec0), rec0[_R["duration"]], rows[0][3:5],
                         ca.SX.zeros(2), rows[0][_D["t_start"]])  # fmt: skip
    return ca.vertcat(k, feet_start, *records, *rows), nominal


def _unpack_records(lay: StateLayout, x: ca.SX) -> list[ca.SX]:
    rec = x[lay.records]
    return [rec[j * _NR : (j + 1) * _NR] for j in range(lay.window)]


def _unpack_derived(lay: StateLayout, x: ca.SX) -> list[ca.SX]:
    der = x[lay.derived]
    return [der[j * _ND : (j + 1) * _ND] for j in range(lay.window)]


def plan_row_index(k: int, n_rows: int, window: int = WINDOW) -> int:
    """Row of the plan table that enters the window when phase ``k`` ends: ``k + window``,
    the last row (the final phase) past the end of the table.

    The host of the controller (a buffer, the compiled loop, the native FMU) supplies this
    row as ``next_record`` (:func:`build_cp_plan_advance`, :func:`build_cp_controller`).
    """
    return min(int(k) + window, n_rows - 1)


def _with_polygon(lay: StateLayout, head: ca.MX, nominal: ca.MX, p: ca.MX) -> ca.MX:
    """The state from its parts before (``head``: phase, feet, records, derived rows) and
    after (``nominal``) its polygon: the phase's support polygon and ideal-ZMP margin in a
    short-circuit branch (the hull only in double support, :func:`_build_phase_polygon`),
    then the polygon's edges (a Function call on the polygon's numbers, as the period would
    compute them)."""
    m = lay.max_vertices
    support = head[lay.records.start + _R["support"]]
    feet = head[lay.feet_start]
    zmp0 = head[lay.derived.start + _D["zmp_x"] : lay.derived.start + _D["zmp_y"] + 1]
    args = (support, feet[0:3], feet[3:6], p[_P["foot_length"]], p[_P["foot_width"]], zmp0)
    polygon = short_circuit("phase_polygon", support < 0.5, _build_phase_polygon(m, True),
                            _build_phase_polygon(m, False), args)  # fmt: skip
    # polygon = [vec(vertices); n_vertices; margin], the state's rows after the head
    assert lay.vertices.start == lay.derived.stop and lay.n_vertices == lay.vertices.stop
    directions, tolerance = build_polygon_edges(m)(ca.reshape(polygon[: 2 * m], 2, m),
                                                   polygon[2 * m])  # fmt: skip
    return ca.vertcat(head, polygon, nominal, ca.vec(directions), tolerance)


@cache
def _build_cp_plan_init_core(window: int) -> ca.Function:
    """SX part of :func:`build_cp_plan_init`: the state's parts before and after its polygon
    (:func:`_with_polygon` adds it)."""
    lay = layout(window)
    rec_in = ca.SX.sym("records", window * _NR)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    records = [rec_in[j * _NR : (j + 1) * _NR] for j in range(window)]
    feet_start = records[0][2:8]
    cp0 = _midpoint(feet_start)
    rows = _derive(records, ca.SX(0.0), cp0, p)
    head, nominal = _pack(lay, ca.SX(0.0), feet_start, records, rows, ca.SX.zeros(2))
    return ca.Function("cp_plan_init_core", [rec_in, p], [head, nominal], ["records", "p"],
                       ["head", "nominal"], {"cse": True})  # fmt: skip


@cache
def build_cp_plan_init(window: int = WINDOW) -> ca.Function:
    r"""``(records, p) -> (x0)``: the controller state at the start of a plan (phase 0).

    ``records`` are the plan table's rows :math:`0 \dots W - 1` (:data:`RECORD_FIELDS`,
    row-major; rows past the table's end repeat its last row, :func:`plan_row_index`). The
    feet at the start are those of row 0 (a double support: the feet do not move in it), the
    CP at the start their midpoint.
    """
    lay = layout(window)
    rec_in = ca.MX.sym("records", window * _NR)
    p = ca.MX.sym("p", len(PARAMETER_NAMES))
    x0 = _with_polygon(lay, *_build_cp_plan_init_core(window)(rec_in, p), p)
    return ca.Function("cp_plan_init", [rec_in, p], [x0], ["records", "p"], ["x0"])


@cache
def _build_cp_plan_advance_core(window: int, shifted: bool) -> ca.Function:
    """SX part of :func:`build_cp_plan_advance`: the next state's parts before and after its
    polygon (:func:`_with_polygon` adds it); ``shifted``: the derived rows by
    :func:`_derive_shifted` (``eos_method`` "offset" only), else by :func:`_derive`."""
    lay = layout(window)
    x, p = ca.SX.sym("x", lay.size), ca.SX.sym("p", len(PARAMETER_NAMES))
    incoming = ca.SX.sym("next_record", _NR)
    k = x[lay.phase]
    records = _unpack_records(lay, x)
    rows = _unpack_derived(lay, x)
    # step adjustment: the plan's later footholds move with the adjusted ones
    shift = x[lay.adjust][0:2]
    adjusting = p[_P["step_adjustment"]] > 0.5
    moved = ca.vertcat(incoming[0:2], incoming[2:4] + shift, incoming[4], incoming[5:7] + shift,
                       incoming[7:])  # fmt: skip
    new_records = [*records[1:], _sel(adjusting, moved, incoming)]
    feet_start = records[0][2:8]
    if shifted:
        new_rows = _derive_shifted(new_records, rows, p)
    else:
        t_next = rows[0][_D["t_start"]] + records[0][_R["duration"]]
        new_rows = _derive(new_records, t_next, rows[0][3:5], p)
    head, nominal = _pack(lay, k + 1.0, feet_start, new_records, new_rows, shift)
    name = "cp_plan_advance_shifted" if shifted else "cp_plan_advance_core"
    return ca.Function(name, [x, incoming, p], [head, nominal], ["x", "next_record", "p"],
                       ["head", "nominal"], {"cse": True})  # fmt: skip


@cache
def build_cp_plan_advance(window: int = WINDOW) -> ca.Function:
    """``(x, next_record, p) -> (x_next)``: shift the window to the next phase.

    ``next_record`` (row :func:`plan_row_index` of the plan table) enters at the end; the
    start time of the new phase is the old one plus its duration, its start CP the old
    end-of-step CP; the derived rows, the polygon, the ZMP margin and the polygon's edges
    are recomputed. With ``eos_method`` "offset" (the default) the rows of the phases that
    stay in the window are those of the old state and only the last two are computed
    (:func:`_derive_shifted`, a short-circuit branch): the same numbers.
    """
    lay = layout(window)
    x, p = ca.MX.sym("x", lay.size), ca.MX.sym("p", len(PARAMETER_NAMES))
    incoming = ca.MX.sym("next_record", _NR)
    head, nominal = short_circuit("plan_rows", p[_P["eos_method"]] > 0.5,
                                  _build_cp_plan_advance_core(window, False),
                                  _build_cp_plan_advance_core(window, True), (x, incoming, p))
    x_next = _with_polygon(lay, head, nominal, p)
    return ca.Function("cp_plan_advance", [x, incoming, p], [x_next],
                       ["x", "next_record", "p"], ["x_next"])  # fmt: skip


# ----------------------------------------------------------------------------- one period
@cache
def build_cp_period_targets(window: int = WINDOW) -> ca.Function:
    """SX part of :func:`build_cp_control_output`: ``(x, t, p) -> (cp_desired, dT, omega,
    cp_ref, foot_left, foot_right, support, step_index, walking_done)``, the targets and
    the feet of the period (everything but the law and the projection).

    Parameters
    ----------
    window : int, optional
        Plan window of the controller state.
    """
    lay = layout(window)
    x, t = ca.SX.sym("x", lay.size), ca.SX.sym("t")
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    w = _omega(p)
    records = _unpack_records(lay, x)
    rows = _unpack_derived(lay, x)
    rec0, row0 = records[0], rows[0]
    t0, T0 = row0[_D["t_start"]], rec0[_R["duration"]]
    final0 = rec0[_R["final"]] > 0.5
    tau = ca.fmax(t - t0, 0.0)
    sol = build_cp_solution()
    cp_ref = sol(row0[1:3], row0[5:7], w, ca.fmin(tau, T0))
    # CPT target: the window phase containing t + dT (no phase past the final one)
    dT_c = p[_P["dT"]]
    td = t + dT_c
    j_d = ca.SX(0.0)
    open_ = ca.logic_not(final0)  # no final phase before slot j
    for j in range(1, window):
        reached = ca.logic_and(open_, rows[j][_D["t_start"]] <= td + TIME_EPS)
        j_d = j_d + ca.if_else(reached, 1.0, 0.0)
        open_ = ca.logic_and(open_, records[j][_R["final"]] < 0.5)
    d_t0 = _pick(j_d, [r[_D["t_start"]] for r in rows])
    d_T = _pick(j_d, [r[_R["duration"]] for r in records])
    d_c0 = ca.vertcat(_pick(j_d, [r[1] for r in rows]), _pick(j_d, [r[2] for r in rows]))
    d_z = ca.vertcat(_pick(j_d, [r[5] for r in rows]), _pick(j_d, [r[6] for r in rows]))
    next_phase = sol(d_c0, d_z, w, ca.fmin(ca.fmax(td - d_t0, 0.0), d_T))
    extrapolate = sol(row0[1:3], row0[5:7], w, tau + dT_c)
    cpt_des = _sel(p[_P["cpt_reference"]] > 0.5, extrapolate, next_phase)
    cps = p[_P["mode"]] > 0.5
    dT_min = p[_P["dT_min"]]
    cps_dT = _sel(final0, dT_min, build_cps_dT()(tau, T0, dT_min))
    cp_des = _sel(cps, row0[3:5], cpt_des)
    dT = _sel(cps, cps_dT, dT_c)
    feet_start = x[lay.feet_start]
    fl, fr = build_swing_feet()(rec0[_R["support"]], tau, T0, feet_start, rec0[2:8],
                                rec0[_R["swing_height"]])  # fmt: skip
    # the step of the swing: this phase's in single support, else the next phase's
    double0 = rec0[_R["support"]] < 0.5
    rec1 = records[1]
    next_foot = _sel(double0, _landing(rec1), _landing(rec0))
    step_duration = _sel(double0, rec1[_R["duration"]], T0)
    outs = [cp_des, dT, w, cp_ref, fl, fr, rec0[_R["support"]], x[lay.phase],
            _sel(final0, 1.0, 0.0), next_foot, step_duration]  # fmt: skip
    return ca.Function(
        "cp_period_targets", [x, t, p], outs, ["x", "t", "p"],
        ["cp_desired", "dT", "omega", "cp_ref", "foot_left", "foot_right", "support",
         "step_index", "walking_done", "next_foot", "step_duration"], {"cse": True},
    )  # fmt: skip


@cache
def build_cp_control_output(window: int = WINDOW) -> ca.Function:
    """``(x, t, com, com_vel, p) -> outputs``: targets, law (12), projection, feet of one
    period for the state ``x`` of the current phase (:data:`OUTPUT_NAMES`).

    An MX Function of the SX targets part (:func:`build_cp_period_targets`) and the law and
    projection of :func:`build_cp_controller_step`, with the polygon's edges of the phase
    taken from ``x`` (:attr:`StateLayout.edges`) and the projection's outside cases in a
    short-circuit branch."""
    lay = layout(window)
    m = lay.max_vertices
    x, t = ca.MX.sym("x", lay.size), ca.MX.sym("t")
    com, vel = ca.MX.sym("com", 2), ca.MX.sym("com_vel", 2)
    p = ca.MX.sym("p", len(PARAMETER_NAMES))
    cp_des, dT, w, cp_ref, fl, fr, support, k, done, foot_next, t_step = (
        build_cp_period_targets(window)(x, t, p))
    verts = ca.reshape(x[lay.vertices], 2, m)
    edges = x[lay.edges]  # the polygon's per-phase constants
    cp, p_d, p_p, case = _law_and_projection(com, vel, cp_des, dT, w, verts, x[lay.n_vertices],
                                             ca.reshape(edges[: 2 * m], 2, m), edges[2 * m])
    outs = [cp, p_d, p_p, case, cp_des, cp_ref, dT, fl, fr, support, k, done, foot_next,
            t_step]
    return ca.Function(
        "cp_control_output", [x, t, com, vel, p], outs, ["x", "t", "com", "com_vel", "p"],
        list(OUTPUT_NAMES),
    )  # fmt: skip


@cache
def build_cp_advance_due(window: int = WINDOW) -> ca.Function:
    """``(x, t) -> (due)``: 1 if ``t`` has reached the next phase (never in the final one)."""
    lay = layout(window)
    x, t = ca.SX.sym("x", lay.size), ca.SX.sym("t")
    rec0 = _unpack_records(lay, x)[0]
    row1 = _unpack_derived(lay, x)[1]
    due = ca.logic_and(rec0[_R["final"]] < 0.5, t + TIME_EPS >= row1[_D["t_start"]])
    return ca.Function("cp_advance_due", [x, t], [due], ["x", "t"], ["due"])


@cache
def build_cp_adjust_due(window: int = WINDOW) -> ca.Function:
    """``(x, t, p) -> (due)``: 1 if the step adjuster runs this period: ``step_adjustment``
    on, a single-support phase that is not the last one, and more than ``adjust_lock_time``
    (at least 2e-8 s, so never in a step held for its touchdown,
    :func:`build_cp_touchdown_due`) of the (adjusted) step left."""
    lay = layout(window)
    x, t = ca.SX.sym("x", lay.size), ca.SX.sym("t")
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    rec0, row0 = _unpack_records(lay, x)[0], _unpack_derived(lay, x)[0]
    tau = t - row0[_D["t_start"]]
    # at least 2 * _HOLD_STEP: a step held for its touchdown (build_cp_touchdown_due) ends
    # _HOLD_STEP after the current time, so the adjuster never runs in it
    lock = ca.fmax(p[_P["adjust_lock_time"]], 2.0 * _HOLD_STEP)
    due = ca.logic_and(
        ca.logic_and(p[_P["step_adjustment"]] > 0.5, rec0[_R["support"]] > 0.5),
        ca.logic_and(rec0[_R["final"]] < 0.5, tau < rec0[_R["duration"]] - lock),
    )  # fmt: skip
    return ca.Function("cp_adjust_due", [x, t, p], [due], ["x", "t", "p"], ["due"])


@cache
def build_cp_state_hold(window: int = WINDOW) -> ca.Function:
    """``(x, t, p) -> (hold)``: 1 if :func:`build_cp_controller` keeps its state this period,
    i.e. neither the plan advance (:func:`build_cp_advance_due`) nor the step adjuster
    (:func:`build_cp_adjust_due`) is due.

    Both branches of ``cp_controller`` then pass ``x`` through unchanged, so its
    ``x_next`` is ``x`` and its outputs are :func:`build_cp_control_output`'s for ``x``: a
    host may call that Function alone (the native controller does, and so skips copying
    the state three times in a plain period; checked bit for bit in the tests).
    """
    lay = layout(window)
    x, t = ca.SX.sym("x", lay.size), ca.SX.sym("t")
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    due = build_cp_advance_due(window)(x, t)
    adjust = build_cp_adjust_due(window)(x, t, p)
    hold = ca.logic_and(ca.logic_not(due), ca.logic_not(adjust))
    return ca.Function("cp_state_hold", [x, t, p], [hold], ["x", "t", "p"], ["hold"])


@cache
def build_cp_step_adjust(window: int = WINDOW) -> ca.Function:
    r"""``(x, t, com, com_vel, p) -> (x_next)``: one period of online step adjustment.

    The adjuster (:func:`cpmodel.step_adjust.build_step_adjuster`) moves the current step's
    landing (and with ``step_adjustment`` 2 its duration) from the measured CP, against the
    phase's plan as it started (``x``'s adjust part), for the part of the end-of-step CP error
    that the ankle cannot correct: the ZMP it assumes held is CPS's ZMP (12) towards the
    planned end-of-step CP, projected onto the support polygon (Sec. III-D), so an error the
    ankle can correct moves no foothold. The landing foot keeps its planned yaw.
    The move :math:`\delta` of the landing since the last period shifts every later foothold
    of the window that has swung by then (the landed foot, and the stance foot once it has
    swung again), and the plan's rows still to come (``shift``); the derived rows (start
    times, end-of-step CPs, ideal ZMPs) and the ideal ZMP's margin are recomputed. The
    support polygon of the single-support phase (the stance sole) does not change.

    An MX Function: the projection's outside cases are a short-circuit branch, its inside
    test uses the phase's edges (:attr:`StateLayout.edges`), as in the control period.
    """
    lay = layout(window)
    m = lay.max_vertices
    x, t = ca.MX.sym("x", lay.size), ca.MX.sym("t")
    com, vel = ca.MX.sym("com", 2), ca.MX.sym("com_vel", 2)
    p = ca.MX.sym("p", len(PARAMETER_NAMES))
    p_d, cp, eos_n, inside = _build_cp_step_adjust_zmp(window)(x, t, com, vel, p)
    # the projection as the controller's period: its outside cases in a short-circuit branch
    p_c, _case = projection_branch(p_d, cp, eos_n, ca.reshape(x[lay.vertices], 2, m),
                                   x[lay.n_vertices], inside)  # fmt: skip
    x_next = _build_cp_step_adjust_core(window)(x, t, com, vel, p, p_c)
    return ca.Function("cp_step_adjust", [x, t, com, vel, p], [x_next],
                       ["x", "t", "com", "com_vel", "p"], ["x_next"])


def _step_adjust_zmp_expr(
    lay: StateLayout, x: ca.SX, t: ca.SX, com: ca.SX, vel: ca.SX, p: ca.SX
) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """``(omega, cp, tau, zmp_desired)`` of :func:`build_cp_step_adjust`: the ZMP the ankle
    can hold is CPS's ZMP (12) for the planned end-of-step CP (before its projection), with
    the remaining time of the step as adjusted so far."""
    w = _omega(p)
    eos_n = x[lay.adjust][5:7]
    t_now = _unpack_records(lay, x)[0][_R["duration"]]
    cp = build_capture_point()(com, vel, w)
    tau = t - _unpack_derived(lay, x)[0][_D["t_start"]]
    dT = ca.fmax(t_now - tau, p[_P["dT_min"]])
    return w, cp, tau, build_cp_control_law()(cp, eos_n, w, dT)


@cache
def _build_cp_step_adjust_zmp(window: int) -> ca.Function:
    """SX part of :func:`build_cp_step_adjust` before the projection: ``(x, t, com, com_vel,
    p) -> (zmp_desired, cp, cp_desired, inside)``, the inside test on the phase's edges."""
    lay = layout(window)
    m = lay.max_vertices
    x, t = ca.SX.sym("x", lay.size), ca.SX.sym("t")
    com, vel = ca.SX.sym("com", 2), ca.SX.sym("com_vel", 2)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    _w, cp, _tau, p_d = _step_adjust_zmp_expr(lay, x, t, com, vel, p)
    edges = x[lay.edges]
    inside = build_projection_inside(m)(p_d, ca.reshape(x[lay.vertices], 2, m),
                                        ca.reshape(edges[: 2 * m], 2, m), edges[2 * m])
    return ca.Function("cp_step_adjust_zmp", [x, t, com, vel, p],
                       [p_d, cp, x[lay.adjust][5:7], inside],
                       ["x", "t", "com", "com_vel", "p"],
                       ["zmp_desired", "cp", "cp_desired", "inside"], {"cse": True})  # fmt: skip


def _with_records(
    lay: StateLayout, x: ca.SX, records: list[ca.SX], adjust: ca.SX, p: ca.SX
) -> ca.SX:  # fmt: skip
    """The state ``x`` of the same phase with new ``records`` (footholds or durations) and
    ``adjust`` part: the derived rows and the ideal ZMP's margin recomputed, the phase's
    polygon and edges kept (:func:`build_cp_step_adjust`, :func:`build_cp_touchdown`)."""
    m = lay.max_vertices
    row0 = _unpack_derived(lay, x)[0]
    feet_start = x[lay.feet_start]
    rows = _derive(records, row0[_D["t_start"]], row0[1:3], p)
    verts, nv = x[lay.vertices], x[lay.n_vertices]
    margin = build_polygon_margin(m)(rows[0][5:7], ca.reshape(verts, 2, m), nv)
    return ca.vertcat(x[lay.phase], feet_start, *records, *rows, verts, nv, margin, adjust,
                      x[lay.edges])  # fmt: skip


@cache
def _build_cp_step_adjust_core(window: int) -> ca.Function:
    """SX part of :func:`build_cp_step_adjust` after the projection: ``(x, t, com,
    com_vel, p, zmp_ankle) -> (x_next)`` for the projected ZMP ``zmp_ankle``."""
    lay = layout(window)
    x, t = ca.SX.sym("x", lay.size), ca.SX.sym("t")
    com, vel = ca.SX.sym("com", 2), ca.SX.sym("com_vel", 2)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    p_c = ca.SX.sym("zmp_ankle", 2)
    w, cp, tau, _p_d = _step_adjust_zmp_expr(lay, x, t, com, vel, p)
    records = _unpack_records(lay, x)
    adj = x[lay.adjust]
    shift, landing_n, t_n, eos_n = adj[0:2], adj[2:4], adj[4], adj[5:7]
    rec0 = records[0]
    feet_start = x[lay.feet_start]
    stance_left = rec0[_R["support"]] < 1.5
    stance = _sel(stance_left, feet_start[0:3], feet_start[3:6])
    swing_left = _sel(stance_left, 0.0, 1.0)
    limits = ca.vertcat(*(p[_P[n]] for n in ("max_step_length", "min_step_width",
                                              "max_step_width", "min_step_time",
                                              "max_step_time")))  # fmt: skip
    weights = ca.vertcat(*(p[_P[n]] for n in ("adjust_weight_step", "adjust_weight_offset",
                                               "adjust_weight_time")))  # fmt: skip
    # the ankle's ZMP: within the stance sole shrunk by adjust_zmp_margin (its frame)
    rel = _rot(-stance[2], p_c - stance[:2])
    margin = p[_P["adjust_zmp_margin"]]
    half = ca.vertcat(ca.fmax(0.5 * p[_P["foot_length"]] - margin, 0.0),
                      ca.fmax(0.5 * p[_P["foot_width"]] - margin, 0.0))  # fmt: skip
    p_a = stance[:2] + _rot(stance[2], ca.fmin(ca.fmax(rel, -half), half))
    target, duration_q, _ = build_step_adjuster()(
        stance, swing_left, landing_n, eos_n, p_a, cp, tau, t_n, w,
        _sel(p[_P["step_adjustment"]] > 1.5, 1.0, 0.0), limits, weights,
        p[_P["adjust_deadband"]], p[_P["adjust_lock_time"]],
    )  # fmt: skip
    # the landing follows the adjuster's target critically damped (adjust_retarget_bandwidth;
    # its acceleration and speed bounded), or is the target itself (bandwidth 0)
    landing0, v0 = _landing(rec0), adj[7:9]
    ts = ca.fmin(ca.fmax(t - adj[9], 0.0), _MAX_FILTER_STEP)  # time since the last update
    wf = p[_P["adjust_retarget_bandwidth"]]
    acc = wf * wf * (target - landing0) - 2.0 * wf * v0
    acc = acc * ca.fmin(1.0, p[_P["adjust_max_foot_accel"]] / ca.fmax(ca.norm_2(acc), 1e-300))
    v1 = v0 + ts * acc
    v1 = v1 * ca.fmin(1.0, p[_P["adjust_max_foot_speed"]] / ca.fmax(ca.norm_2(v1), 1e-300))
    filtered = wf > 0.0
    landing = _sel(filtered, landing0 + ts * v1, target)
    v1 = _sel(filtered, v1, ca.SX.zeros(2))
    # the step's end moves at most adjust_max_time_rate times as fast as time (1: the
    # swing's phase tau / T never goes back while the step grows, d(tau/T)/dt >= 0)
    t_cur = rec0[_R["duration"]]
    rate = p[_P["adjust_max_time_rate"]] * ts
    duration = t_cur + ca.fmin(ca.fmax(duration_q - t_cur, -rate), rate)
    delta = landing - landing0
    # the landing foot: x/y of the right foot (stance left) or of the left foot
    new0 = ca.vertcat(rec0[0], duration,
                      _sel(stance_left, rec0[2:4], landing), rec0[4],
                      _sel(stance_left, landing, rec0[5:7]), rec0[7:])  # fmt: skip
    new_records = [new0]
    stance_swung = ca.SX(0.0)  # has the phase-0 stance foot swung by record j?
    for j in range(1, window):
        rec = records[j]
        # in record j the stance foot of phase 0 swings if the other foot supports
        swings = _sel(stance_left, rec[_R["support"]] > 1.5,
                      ca.logic_and(rec[_R["support"]] > 0.5, rec[_R["support"]] < 1.5))
        stance_swung = ca.logic_or(stance_swung, swings)
        d_stance = _sel(stance_swung, delta, ca.SX.zeros(2))
        d_left = _sel(stance_left, d_stance, delta)  # the left foot is the stance foot?
        d_right = _sel(stance_left, delta, d_stance)
        new_records.append(ca.vertcat(rec[0:2], rec[2:4] + d_left, rec[4],
                                      rec[5:7] + d_right, rec[7:]))  # fmt: skip
    x_next = _with_records(lay, x, new_records, ca.vertcat(shift + delta, adj[2:7], v1, t), p)
    return ca.Function("cp_step_adjust_core", [x, t, com, vel, p, p_c], [x_next],
                       ["x", "t", "com", "com_vel", "p", "zmp_ankle"], ["x_next"],
                       {"cse": True})  # fmt: skip


@cache
def build_cp_touchdown_due(window: int = WINDOW) -> ca.Function:
    r"""``(x, t, contact, p) -> (due, duration)``: the contact rule of the step timing.

    With ``contact_timing`` on, in a single-support phase that is not the final one, with
    ``contact`` = (left, right) touchdown flags (1 = the sole is loaded) and :math:`\tau` the
    time in the phase, :math:`T` its duration:

    * **early (or on time) touchdown**: the swing foot is down and
      :math:`\tau \ge T - \min(` ``contact_early_window`` :math:`, T/2)` (never in the
      first half of the step, where the foot that just lifted may still read loaded), or
      the step is being held, and :math:`\tau` is not past the latest end
      :math:`\max(T, T_n +` ``contact_max_delay``:math:`)` (a later time is a skipped
      phase, which the host refuses): the step ends now, :math:`T := \tau` (the plan
      advances in this period);
    * **late touchdown**: the swing foot is not down at the step's end and :math:`T` is
      below :math:`T_n +` ``contact_max_delay`` (:math:`T_n` the duration as the phase
      started): the step is held, :math:`T := \min(\tau + 10^{-8}\,s, T_n +`
      ``contact_max_delay``), so the next period looks again.

    ``due`` is 1 if :math:`T` changes, ``duration`` the new :math:`T`. Times compare with
    the plan's tolerance (:data:`TIME_EPS`). The swing foot is then at its landing (the swing
    trajectory at its end), and the adjuster is not due in a held step
    (:func:`build_cp_adjust_due`: :math:`\tau < T - \max(` ``adjust_lock_time``
    :math:`, 2 \cdot 10^{-8}\,s)` is false).

    Parameters
    ----------
    window : int, optional
        Plan window of the controller state.
    """
    lay = layout(window)
    x, t = ca.SX.sym("x", lay.size), ca.SX.sym("t")
    contact, p = ca.SX.sym("contact", 2), ca.SX.sym("p", len(PARAMETER_NAMES))
    rec0, row0 = _unpack_records(lay, x)[0], _unpack_derived(lay, x)[0]
    support = rec0[_R["support"]]
    single = ca.logic_and(support > 0.5, rec0[_R["final"]] < 0.5)
    on = ca.logic_and(p[_P["contact_timing"]] > 0.5, single)
    down = _sel(support < 1.5, contact[1], contact[0]) > 0.5  # the swing foot's touchdown
    tau = t - row0[_D["t_start"]]
    T = rec0[_R["duration"]]
    latest = x[lay.adjust][4] + p[_P["contact_max_delay"]]
    early = ca.fmin(p[_P["contact_early_window"]], 0.5 * T)  # never in the first half
    # ... and never past the latest end: a time beyond it is a skipped phase, not a hold
    ends = ca.logic_and(ca.logic_and(down, tau != T),
                        ca.logic_and(tau + TIME_EPS >= T - early,
                                     tau <= ca.fmax(T, latest) + TIME_EPS))  # fmt: skip
    holds = ca.logic_and(ca.logic_not(down),
                         ca.logic_and(tau + TIME_EPS >= T, T < latest))  # fmt: skip
    duration = _sel(ends, tau, _sel(holds, ca.fmin(tau + _HOLD_STEP, latest), T))
    due = ca.logic_and(on, ca.logic_or(ends, holds))
    return ca.Function("cp_touchdown_due", [x, t, contact, p], [due, _sel(due, duration, T)],
                       ["x", "t", "contact", "p"], ["due", "duration"])  # fmt: skip


@cache
def build_cp_retime(window: int = WINDOW) -> ca.Function:
    """``(x, duration, p) -> (x_next)``: the current phase with a new duration, its derived
    rows (later start times, end-of-step CPs, ideal ZMPs) and its ideal ZMP's margin
    recomputed; the polygon does not change. The due branch of :func:`build_cp_touchdown`
    (the native FMU calls it with :func:`build_cp_touchdown_due`'s duration).

    Parameters
    ----------
    window : int, optional
        Plan window of the controller state.
    """
    lay = layout(window)
    x, duration = ca.SX.sym("x", lay.size), ca.SX.sym("duration")
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    records = _unpack_records(lay, x)
    rec0 = records[0]
    new_records = [ca.vertcat(rec0[0], duration, rec0[2:]), *records[1:]]
    x_next = _with_records(lay, x, new_records, x[lay.adjust], p)
    return ca.Function("cp_retime", [x, duration, p], [x_next], ["x", "duration", "p"],
                       ["x_next"], {"cse": True})  # fmt: skip


@cache
def build_cp_touchdown(window: int = WINDOW) -> ca.Function:
    """``(x, t, contact, p) -> (x_next)``: the contact rule of the step timing
    (:func:`build_cp_touchdown_due`) applied to the state: the phase's duration changed and
    its derived rows recomputed (a short-circuit branch that runs only when it is due), or
    ``x`` itself. A host with touchdown inputs calls it before :func:`build_cp_controller`
    in every period (the native and pythonfmu ``CapturePointController`` and
    :class:`cpmodel.controllers.CapturePointController` do, with ``contact_timing`` on).

    Parameters
    ----------
    window : int, optional
        Plan window of the controller state.
    """
    lay = layout(window)
    x, t = ca.MX.sym("x", lay.size), ca.MX.sym("t")
    contact, p = ca.MX.sym("contact", 2), ca.MX.sym("p", len(PARAMETER_NAMES))
    due, duration = build_cp_touchdown_due(window)(x, t, contact, p)
    x_next = short_circuit("retime_if_due", due, build_cp_retime(window), first_argument,
                           (x, duration, p))  # fmt: skip
    return ca.Function("cp_touchdown", [x, t, contact, p], [x_next],
                       ["x", "t", "contact", "p"], ["x_next"])  # fmt: skip


@cache
def build_cp_controller(window: int = WINDOW) -> ca.Function:
    r"""The CP controller's control period, :math:`(x^+, y) = F(x, u, p)`.

    ``cp_controller(x, t, com, com_vel, p, next_record) -> (x_next, cp, zmp_desired,
    zmp_cmd, projection_case, cp_desired, cp_ref, dT, foot_left, foot_right, support,
    step_index, walking_done)``. If :math:`t` has reached the next phase the plan window
    advances first (a short-circuit branch: :func:`build_cp_plan_advance` runs only then,
    taking ``next_record``, the plan table's row :func:`plan_row_index` of the phase
    :math:`k` in ``x``); the outputs are those of :func:`build_cp_control_output` for the
    (advanced) state, which is ``x_next``. ``foot_left``/``foot_right`` are (x, y, z, yaw).
    """
    lay = layout(window)
    x, t = ca.MX.sym("x", lay.size), ca.MX.sym("t")
    com, vel = ca.MX.sym("com", 2), ca.MX.sym("com_vel", 2)
    p = ca.MX.sym("p", len(PARAMETER_NAMES))
    incoming = ca.MX.sym("next_record", _NR)
    due = build_cp_advance_due(window)(x, t)
    x1 = short_circuit("advance_if_due", due, build_cp_plan_advance(window), first_argument,
                       (x, incoming, p))  # fmt: skip
    adjust = build_cp_adjust_due(window)(x1, t, p)
    x2 = short_circuit("adjust_if_due", adjust, build_cp_step_adjust(window), first_argument,
                       (x1, t, com, vel, p))  # fmt: skip
    outs = build_cp_control_output(window)(x2, t, com, vel, p)
    return ca.Function(
        "cp_controller", [x, t, com, vel, p, incoming], [x2, *outs],
        ["x", "t", "com", "com_vel", "p", "next_record"], ["x_next", *OUTPUT_NAMES],
    )  # fmt: skip
