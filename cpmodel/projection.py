r"""Tilting avoidance: projection of the desired ZMP onto the support polygon (Sec. III-D, Fig. 9).

The desired ZMP :math:`p_d` of the control law (12),

.. math::

    p_d = \frac{\xi_d - b\,\xi}{1 - b}, \qquad b = e^{\omega\,dT} > 1
    \quad\Longrightarrow\quad p_d - \xi = \frac{\xi_d - \xi}{1 - b},

lies on the line through the capture point :math:`\xi` and its target :math:`\xi_d`, on the
far side of :math:`\xi` from :math:`\xi_d`. The paper: "*The desired ZMP p_d produced by the
control law (12) is not necessarily located within the support polygon. In order to avoid
tilting of the foot, we project p_d to the support polygon.*" The projected (commanded) ZMP
:math:`p_p` follows the three cases of Fig. 9:

Case 1 (:attr:`ProjectionCase.INSIDE`)
    "*If p_d is within the support polygon (case 1) the projected ZMP p_p is equivalent to
    p_d.*" Points on the boundary count as inside: :math:`p_d` is kept if its signed distance
    to every edge line is :math:`\ge -\varepsilon`, with
    :math:`\varepsilon = 10^{-12}\,\max(1, \max_j \|v_j\|_\infty)` m (the polygon's scale).

Case 2 (:attr:`ProjectionCase.LINE_INTERSECTION`)
    "*If p_d is outside the support polygon and the line defined by (ξ − ξ_d) intersects the
    support polygon (case 2) p_p is chosen as the closest possible intersection point.*"
    The line is :math:`\{\xi + t\,\hat r\}`; its intersection with the convex polygon is the
    chord :math:`[t_{lo}, t_{hi}]` (half-plane clipping, Cyrus-Beck). :math:`p_p` is the end
    of the chord, i.e. the intersection with the polygon *boundary*, closest to :math:`p_d`
    (ties: the end further along :math:`\hat r`). A line that only touches the polygon
    (through a vertex, or along an edge) intersects it, within :math:`\varepsilon`.

Case 3 (:attr:`ProjectionCase.MIN_ANGLE`)
    "*Otherwise (case 3) p_p is chosen as the point on the support polygon which spans the
    smallest possible angle α with the desired projection line.*" The paper does not say
    where the apex of α is. Here the apex is the CP :math:`\xi` and α is measured against the
    ray from :math:`\xi` towards :math:`p_d`:

    .. math::

        \alpha(q) = \angle\big(q - \xi,\ \hat r\big) \in [0, \pi], \qquad
        p_p = \arg\min_{q \in \text{polygon}} \alpha(q).

    Rationale: the CP moves away from the ZMP, :math:`\dot\xi = \omega(\xi - p)` (9), so the
    desired CP velocity points along :math:`\xi - p_d = -\|\cdot\|\hat r` and the achieved one
    along :math:`\xi - p_p`; minimising α keeps the CP's direction of motion closest to the
    desired one (towards :math:`\xi_d`).

    *The minimum is attained at a vertex.* In case 3 the line misses the convex polygon, so
    :math:`\xi` is outside and the polygon lies strictly on one side of the line. Seen from
    :math:`\xi` the polygon covers a cone of directions :math:`[\theta_1, \theta_2]` of
    opening < π that contains neither :math:`\hat r` nor :math:`-\hat r`. As a function of
    the direction θ, α(θ) is piecewise linear with kinks only at the directions of
    :math:`\pm\hat r`, hence monotone on the cone, and its minimum is at one of the cone's
    two bounding directions. Each bounding ray is a supporting line of the polygon through
    :math:`\xi`, which touches the polygon at a vertex (or along an edge, whose end points are
    vertices). So it suffices to minimise α over the vertices. Ties (an edge collinear with
    :math:`\xi`) go to the vertex closest to :math:`p_d`; α ties are resolved within
    :math:`10^{-12}` rad.

Choices for inputs the paper does not cover (all documented, all NaN-free):

* **Inconsistent inputs** (:math:`p_d` not on the line through :math:`\xi` and
  :math:`\xi_d`, e.g. a clipped or externally supplied :math:`p_d`): the line is still
  defined by :math:`\xi` and :math:`\xi_d`; it is oriented, :math:`\hat r = \pm(\xi_d -
  \xi)/\|\xi_d - \xi\|`, with the sign that makes :math:`\hat r \cdot (p_d - \xi) \ge 0`
  (for consistent inputs this is exactly the ray from :math:`\xi` through :math:`p_d`).
  "Closest" in case 2 is the Euclidean distance to :math:`p_d`.
* **Degenerate line** :math:`\xi_d = \xi` (within :math:`\varepsilon`): the line direction is
  :math:`p_d - \xi` instead.
* **Both degenerate** (:math:`\xi_d = \xi = p_d` within :math:`\varepsilon`, with
  :math:`p_d` outside the polygon): no line and no angle exist; :math:`p_p` is the Euclidean
  closest point of the polygon to :math:`p_d` and the case reported is 3.

The projection is discontinuous (as the paper notes) and is meant to be *evaluated*, never
differentiated: no code in cpwalk takes derivatives of it (the linear analyses of Sec. IV use
the unprojected law (12)). Its CasADi graph contains ``sqrt``, ``atan2``, ``fabs``,
``fmin``/``fmax`` and ``if_else``; derivatives would be meaningless at the switching
surfaces.

Implementations
---------------
:func:`build_projection`
    The symbolic single source of truth: a pure SX CasADi Function (no Python branching on
    values, every division guarded), padded to a fixed number of vertices so it can be
    embedded in a closed-loop step Function, mapped over time and code-generated to C.
:func:`project_zmp`
    Validating numeric front end; evaluates the Function through
    :class:`~cpmodel.fast.BufferedFunction`.
:func:`reference_project_zmp`
    An independent plain-Python implementation of the same rule (explicit loops over edges
    with segment/line intersection, direction-angle differences), used by the tests as the
    second computation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from functools import cache

import casadi as ca
import numpy as np

from cpmodel._validation import check_points, check_positive_int
from cpmodel.branch import short_circuit
from cpmodel.errors import InvalidParameterError, InvalidPolygonError
from cpmodel.fast import BufferedFunction
from cpmodel.polygon import MAX_VERTICES, normalize_polygon, pad_polygon, point_in_polygon

__all__ = [
    "ProjectionCase",
    "build_polygon_edges",
    "build_projection",
    "build_projection_branch",
    "build_projection_combine",
    "build_projection_inside",
    "build_projection_outside",
    "project_zmp",
    "projection_branch",
    "reference_project_zmp",
]

#: Relative tolerance: ``eps = REL_TOL * max(1, max |vertex coordinate|)`` [m].
REL_TOL = 1e-12
#: Lines with ``|sin(angle to an edge)|`` below this are treated as parallel to it [-].
_PARALLEL_TOL = 1e-12
#: Two angles closer than this are a tie in case 3 [rad].
_ANGLE_TOL = 1e-12
#: Finite stand-in for infinity in the clipping bounds [m] (keeps the graph free of inf).
_BIG = 1e30
#: Floor of guarded denominators [m] (1/_TINY is still finite).
_TINY = 1e-300


class ProjectionCase(IntEnum):
    """Which case of Fig. 9 produced the projected ZMP (the Function output ``case``)."""

    INSIDE = 1  #: p_d in the polygon (or on its boundary): p_p = p_d
    LINE_INTERSECTION = 2  #: the line through xi and xi_d hits the polygon: closest end
    MIN_ANGLE = 3  #: otherwise: vertex of smallest angle at xi (or closest point, degenerate)


# ---------------------------------------------------------------------------------------------
# symbolic (CasADi SX) implementation
# ---------------------------------------------------------------------------------------------


def _cross(a: ca.SX, b: ca.SX) -> ca.SX:
    return a[0] * b[1] - a[1] * b[0]


def _dot(a: ca.SX, b: ca.SX) -> ca.SX:
    return a[0] * b[0] + a[1] * b[1]


def _sel(cond: ca.SX, not_cond: ca.SX, x: ca.SX, y: ca.SX) -> ca.SX:
    """Exact ``cond ? x : y`` from two ``if_else_zero`` (``not_cond`` shared by the caller)."""
    return ca.if_else(cond, x, 0.0) + ca.if_else(not_cond, y, 0.0)


@dataclass(frozen=True)
class _Edges:
    """The padded polygon's per-edge quantities (they depend on the vertices only)."""

    valid: list[ca.SX]  # vertex j and edge j are real
    invalid: list[ca.SX]
    col: list[ca.SX]  # vertex j
    eps: ca.SX  # tolerance [m]
    a: list[ca.SX]  # start of edge i
    u: list[ca.SX]  # unit direction of edge i (exactly 0 if masked)
    length: list[ca.SX]  # length of edge i [m]


def _edges_expr(V: ca.SX, n: ca.SX, m: int) -> _Edges:
    """Scale, tolerance and edges of the padded polygon ``V`` with ``n`` real vertices.

    Masking: the unit direction ``u_i`` of a masked edge (index >= n) is exactly 0, which
    makes the edge neutral in the inside test (its signed distance 0 cannot change the sign
    test ``min >= -eps``) and in the clipping (parallel, no bound); the closest-point fallback
    and the vertex search mask explicitly.
    """
    valid = [(j + 0.5) < n for j in range(m)]
    invalid = [ca.logic_not(v) for v in valid]
    col = [V[:, j] for j in range(m)]

    # polygon scale and tolerance [m]
    scale = ca.SX(1.0)
    for j in range(m):
        vmax = ca.fmax(ca.fabs(col[j][0]), ca.fabs(col[j][1]))
        scale = ca.fmax(scale, ca.if_else(valid[j], vmax, 0.0))
    eps = REL_TOL * scale

    # edges i: v_i -> v_{i+1}, the last real one closes to v_0; masked edges get u_i = 0
    a_list, u_list, len_list = [], [], []
    for i in range(m):
        a = col[i]
        b = _sel(valid[i + 1], invalid[i + 1], col[i + 1], col[0]) if i + 1 < m else col[0]
        e = b - a
        length = ca.sqrt(_dot(e, e))
        u = e * ca.if_else(valid[i], 1.0 / ca.fmax(length, _TINY), 0.0)
        a_list.append(a)
        u_list.append(u)
        len_list.append(length)
    return _Edges(valid, invalid, col, eps, a_list, u_list, len_list)


def _inside_expr(
    p_d: ca.SX, a_list: list[ca.SX], u_list: list[ca.SX], eps: ca.SX
) -> tuple[ca.SX, list[ca.SX]]:
    """Case 1: ``(inside, pa)``, the inside test of ``p_d`` against the edges (start
    ``a_i``, unit direction ``u_i``, tolerance ``eps``) and the vectors ``p_d - a_i``."""
    # signed distance of p_d to every edge line (> 0 inside, CCW)
    pa_list = [p_d - a for a in a_list]
    min_dist = _cross(u_list[0], pa_list[0])
    for u, pa in zip(u_list[1:], pa_list[1:], strict=True):
        min_dist = ca.fmin(min_dist, _cross(u, pa))
    return min_dist >= -eps, pa_list


def _outside_expr(
    p_d: ca.SX, xi: ca.SX, xi_d: ca.SX, g: _Edges, pa_list: list[ca.SX]
) -> tuple[ca.SX, ca.SX]:
    """Cases 2 and 3 (and the degenerate fallback): ``(zmp, case)`` for ``p_d`` outside."""
    eps, col, valid, invalid = g.eps, g.col, g.valid, g.invalid
    m = len(col)
    # the line through xi and xi_d, oriented towards p_d (fallback direction p_d - xi)
    d1 = xi_d - xi
    d2 = p_d - xi
    n1 = ca.sqrt(_dot(d1, d1))
    n2 = ca.sqrt(_dot(d2, d2))
    use1 = n1 > eps
    not_use1 = ca.logic_not(use1)
    d = _sel(use1, not_use1, d1, d2)
    nd = _sel(use1, not_use1, n1, n2)
    has_line = nd > eps
    dhat = d * ca.if_else(has_line, 1.0 / ca.fmax(nd, _TINY), 0.0)
    r = dhat * ca.if_else(_dot(dhat, d2) >= 0.0, 1.0, -1.0)
    t_d = _dot(d2, r)  # parameter of p_d's projection on the line [m], >= 0

    # case 2: clip the line xi + t r against the half-planes cross(u_i, x - a_i) >= 0
    t_lo = ca.SX(-_BIG)
    t_hi = ca.SX(_BIG)
    missed = ca.SX(0.0)  # line parallel to an edge and outside it
    for a, u in zip(g.a, g.u, strict=True):
        c = _cross(u, xi - a)  # signed distance of xi to the edge line [m]
        k = _cross(u, r)  # its rate along the line [-]
        pos = k > _PARALLEL_TOL
        neg = k < -_PARALLEL_TOL
        par = ca.logic_not(ca.logic_or(pos, neg))
        q = -c / (k + ca.if_else(par, 1.0, 0.0))
        t_lo = ca.fmax(t_lo, q - ca.if_else(ca.logic_not(pos), _BIG, 0.0))
        t_hi = ca.fmin(t_hi, q + ca.if_else(ca.logic_not(neg), _BIG, 0.0))
        missed = ca.logic_or(missed, ca.logic_and(par, c < -eps))
    hits = ca.logic_and(ca.logic_and(has_line, ca.logic_not(missed)), t_lo <= t_hi + eps)
    take_hi = ca.fabs(t_d - t_hi) <= ca.fabs(t_d - t_lo)
    t_p = _sel(take_hi, ca.logic_not(take_hi), t_hi, t_lo)
    p_line = xi + t_p * r

    # case 3: vertex of smallest angle between (v_j - xi) and the ray r, ties -> closest to p_d
    def angle(v: ca.SX) -> ca.SX:
        w = v - xi
        return ca.atan2(ca.fabs(_cross(r, w)), _dot(r, w))

    best_alpha = angle(col[0])
    best_dist = _dot(pa_list[0], pa_list[0])  # |v_0 - p_d|^2
    p_angle = col[0]
    for j in range(1, m):
        alpha = angle(col[j])
        dist = _dot(pa_list[j], pa_list[j])
        better = ca.logic_or(
            alpha < best_alpha - _ANGLE_TOL,
            ca.logic_and(alpha <= best_alpha + _ANGLE_TOL, dist < best_dist),
        )
        better = ca.logic_and(valid[j], better)
        worse = ca.logic_not(better)
        best_alpha = _sel(better, worse, alpha, best_alpha)
        best_dist = _sel(better, worse, dist, best_dist)
        p_angle = _sel(better, worse, col[j], p_angle)

    # degenerate (no line): Euclidean closest point of the boundary to p_d
    best_dist = ca.SX(_BIG)
    p_close = col[0]
    for j, (a, u, length, pa) in enumerate(zip(g.a, g.u, g.length, pa_list, strict=True)):
        s = ca.fmin(ca.fmax(_dot(pa, u), 0.0), length)
        su = s * u
        q = a + su
        qp = su - pa  # q - p_d
        dist = _dot(qp, qp) + ca.if_else(invalid[j], _BIG, 0.0)
        better = dist < best_dist
        worse = ca.logic_not(better)
        best_dist = _sel(better, worse, dist, best_dist)
        p_close = _sel(better, worse, q, p_close)

    no_line = ca.logic_not(has_line)
    p3 = _sel(has_line, no_line, p_angle, p_close)
    missed_line = ca.logic_not(hits)
    return _sel(hits, missed_line, p_line, p3), _sel(hits, missed_line, 2.0, 3.0)


def _combine_expr(
    inside: ca.SX, p_d: ca.SX, p_out: ca.SX, case_out: ca.SX
) -> tuple[ca.SX, ca.SX]:
    """``(zmp, case)``: case 1 keeps ``p_d``, otherwise the outside result."""
    outside = ca.logic_not(inside)
    return _sel(inside, outside, p_d, p_out), _sel(inside, outside, 1.0, case_out)


def _projection_expr(
    p_d: ca.SX, xi: ca.SX, xi_d: ca.SX, V: ca.SX, n: ca.SX, m: int
) -> tuple[ca.SX, ca.SX]:
    """Expressions ``(zmp, case)`` of the projection, all cases; see the module docstring."""
    g = _edges_expr(V, n, m)
    inside, pa_list = _inside_expr(p_d, g.a, g.u, g.eps)
    p_out, case_out = _outside_expr(p_d, xi, xi_d, g, pa_list)
    return _combine_expr(inside, p_d, p_out, case_out)


@cache
def build_projection(max_vertices: int = MAX_VERTICES) -> ca.Function:
    """Symbolic tilting-avoidance projection (Sec. III-D, Fig. 9).

    ``(zmp_desired, cp, cp_desired, vertices, n_vertices) -> (zmp, case)``

    Parameters
    ----------
    max_vertices : int, optional
        Number of columns of ``vertices`` (the padded polygon size), >= 3.

    Returns
    -------
    casadi.Function
        ``"project_zmp"`` with inputs

        * ``zmp_desired`` (2x1): desired ZMP :math:`p_d` of eq. (12) [m],
        * ``cp`` (2x1): capture point :math:`\\xi` [m],
        * ``cp_desired`` (2x1): CP target :math:`\\xi_d` [m],
        * ``vertices`` (2 x max_vertices): column j = vertex j of a CCW convex polygon [m];
          columns j >= ``n_vertices`` are padding (:func:`~cpmodel.polygon.pad_polygon`
          repeats the last vertex; any finite values work, they are masked),
        * ``n_vertices`` (1x1): number of real vertices (3..max_vertices, as a double),

        and outputs ``zmp`` (2x1), the projected ZMP :math:`p_p` [m], and ``case`` (1x1),
        1.0 / 2.0 / 3.0 as in :class:`ProjectionCase`. Pure SX, no NaN for finite inputs.
    """
    m = _check_max_vertices(max_vertices)
    p_d = ca.SX.sym("zmp_desired", 2)
    xi = ca.SX.sym("cp", 2)
    xi_d = ca.SX.sym("cp_desired", 2)
    V = ca.SX.sym("vertices", 2, m)
    n = ca.SX.sym("n_vertices")
    zmp, case = _projection_expr(p_d, xi, xi_d, V, n, m)
    return ca.Function(
        "project_zmp",
        [p_d, xi, xi_d, V, n],
        [zmp, case],
        ["zmp_desired", "cp", "cp_desired", "vertices", "n_vertices"],
        ["zmp", "case"],
        {"cse": True},
    )


def _check_max_vertices(max_vertices: int) -> int:
    m = check_positive_int(max_vertices, "max_vertices")
    if m < 3:
        raise InvalidParameterError("max_vertices", max_vertices, ">= 3")
    return m


@cache
def build_polygon_edges(max_vertices: int = MAX_VERTICES) -> ca.Function:
    """The padded polygon's quantities the inside test needs: ``(vertices, n_vertices) ->
    (edge_directions, tolerance)``, the unit direction of edge :math:`v_i \to v_{i+1}` in
    column i (exactly 0 for a masked edge) and :math:`\varepsilon` [m] (module docstring).

    They depend on the polygon only, so a controller computes them once per phase
    (:mod:`cpmodel.cp_system`).

    Parameters
    ----------
    max_vertices : int, optional
        Number of columns of ``vertices``, >= 3.
    """
    m = _check_max_vertices(max_vertices)
    V, n = ca.SX.sym("vertices", 2, m), ca.SX.sym("n_vertices")
    g = _edges_expr(V, n, m)
    return ca.Function("polygon_edges", [V, n], [ca.horzcat(*g.u), g.eps],
                       ["vertices", "n_vertices"], ["edge_directions", "tolerance"],
                       {"cse": True})  # fmt: skip


@cache
def build_projection_inside(max_vertices: int = MAX_VERTICES) -> ca.Function:
    """Case 1 of :func:`build_projection` alone: ``(zmp_desired, vertices,
    edge_directions, tolerance) -> (inside)``, 1.0 if :math:`p_d` is in the polygon (within
    the tolerance), else 0.0; ``edge_directions`` and ``tolerance`` are
    :func:`build_polygon_edges` of the polygon.

    Parameters
    ----------
    max_vertices : int, optional
        Number of columns of ``vertices``, >= 3.
    """
    m = _check_max_vertices(max_vertices)
    p_d = ca.SX.sym("zmp_desired", 2)
    V, U = ca.SX.sym("vertices", 2, m), ca.SX.sym("edge_directions", 2, m)
    eps = ca.SX.sym("tolerance")
    inside, _pa = _inside_expr(p_d, [V[:, j] for j in range(m)], [U[:, j] for j in range(m)],
                               eps)  # fmt: skip
    return ca.Function("project_zmp_inside", [p_d, V, U, eps], [inside],
                       ["zmp_desired", "vertices", "edge_directions", "tolerance"], ["inside"],
                       {"cse": True})  # fmt: skip


@cache
def build_projection_outside(max_vertices: int = MAX_VERTICES) -> ca.Function:
    """Cases 2 and 3 of :func:`build_projection` alone: the inputs of ``project_zmp`` ->
    ``(zmp, case)``, the projection of a :math:`p_d` outside the polygon (meaningless, but
    finite, for one inside).

    Parameters
    ----------
    max_vertices : int, optional
        Number of columns of ``vertices``, >= 3.
    """
    m = _check_max_vertices(max_vertices)
    p_d, xi, xi_d = ca.SX.sym("zmp_desired", 2), ca.SX.sym("cp", 2), ca.SX.sym("cp_desired", 2)
    V, n = ca.SX.sym("vertices", 2, m), ca.SX.sym("n_vertices")
    g = _edges_expr(V, n, m)
    _inside, pa_list = _inside_expr(p_d, g.a, g.u, g.eps)
    zmp, case = _outside_expr(p_d, xi, xi_d, g, pa_list)
    return ca.Function("project_zmp_outside", [p_d, xi, xi_d, V, n], [zmp, case],
                       ["zmp_desired", "cp", "cp_desired", "vertices", "n_vertices"],
                       ["zmp", "case"], {"cse": True})  # fmt: skip


@cache
def build_projection_combine() -> ca.Function:
    """``(inside, zmp_desired, zmp_outside, case_outside) -> (zmp, case)``: the last
    operation of :func:`build_projection` (case 1 keeps :math:`p_d`)."""
    inside, p_d = ca.SX.sym("inside"), ca.SX.sym("zmp_desired", 2)
    p_out, case_out = ca.SX.sym("zmp_outside", 2), ca.SX.sym("case_outside")
    zmp, case = _combine_expr(inside, p_d, p_out, case_out)
    return ca.Function("project_zmp_combine", [inside, p_d, p_out, case_out], [zmp, case],
                       ["inside", "zmp_desired", "zmp_outside", "case_outside"],
                       ["zmp", "case"])  # fmt: skip


def projection_branch(
    p_d: ca.MX, xi: ca.MX, xi_d: ca.MX, vertices: ca.MX, n_vertices: ca.MX,
    inside: ca.MX | None = None,
) -> tuple[ca.MX, ca.MX]:  # fmt: skip
    """MX expressions ``(zmp, case)`` of :func:`build_projection` with cases 2 and 3 in a
    short-circuit branch (a ``Switch`` of the generated code): they run only when
    :math:`p_d` is outside. Bit for bit the values of ``project_zmp``.

    Parameters
    ----------
    p_d, xi, xi_d, vertices, n_vertices : casadi.MX
        The inputs of :func:`build_projection`.
    inside : casadi.MX, optional
        :func:`build_projection_inside` of ``p_d`` if the caller computed it already (e.g.
        from the polygon's edges of the phase, in its own SX part).
    """
    m = vertices.size2()
    if inside is None:
        directions, tolerance = build_polygon_edges(m)(vertices, n_vertices)
        inside = build_projection_inside(m)(p_d, vertices, directions, tolerance)
    out = _outside_branch(m)(inside, p_d, xi, xi_d, vertices, n_vertices)
    zmp, case = build_projection_combine()(inside, p_d, out[0:2], out[2])
    return zmp, case


@cache
def _outside_branch(m: int) -> ca.Function:
    """``(inside, zmp_desired, cp, cp_desired, vertices, n_vertices) -> ([zmp; case])``:
    zeros when inside, else the outside cases (:func:`build_projection_outside`); one
    ``Switch`` per polygon size, so that every projection in a generated file shares its
    code."""
    args = (ca.MX.sym("zmp_desired", 2), ca.MX.sym("cp", 2), ca.MX.sym("cp_desired", 2),
            ca.MX.sym("vertices", 2, m), ca.MX.sym("n_vertices"))  # fmt: skip
    inside = ca.MX.sym("inside")
    out = short_circuit("projection_if_outside", inside, lambda *_a: ca.MX.zeros(3),
                        lambda *a: ca.vertcat(*build_projection_outside(m)(*a)), args)
    return ca.Function("projection_outside_branch", [inside, *args], [out],
                       ["inside", "zmp_desired", "cp", "cp_desired", "vertices",
                        "n_vertices"], ["zmp_case"])  # fmt: skip


@cache
def build_projection_branch(max_vertices: int = MAX_VERTICES) -> ca.Function:
    """:func:`build_projection` with its outside cases in a short-circuit branch.

    ``"project_zmp_branch"``: the inputs and outputs of ``project_zmp``, the same numbers
    bit for bit (:func:`projection_branch`); an MX Function, so that the branch survives
    into the generated C (called with SX arguments it inlines both branches).

    Parameters
    ----------
    max_vertices : int, optional
        Number of columns of ``vertices``, >= 3.
    """
    m = _check_max_vertices(max_vertices)
    p_d, xi, xi_d = ca.MX.sym("zmp_desired", 2), ca.MX.sym("cp", 2), ca.MX.sym("cp_desired", 2)
    V, n = ca.MX.sym("vertices", 2, m), ca.MX.sym("n_vertices")
    zmp, case = projection_branch(p_d, xi, xi_d, V, n)
    return ca.Function("project_zmp_branch", [p_d, xi, xi_d, V, n], [zmp, case],
                       ["zmp_desired", "cp", "cp_desired", "vertices", "n_vertices"],
                       ["zmp", "case"])  # fmt: skip


# ---------------------------------------------------------------------------------------------
# numeric front end
# ---------------------------------------------------------------------------------------------


@cache
def _buffered() -> BufferedFunction:
    """The process-wide buffered evaluator of :func:`build_projection` (not thread-safe)."""
    return BufferedFunction(build_projection(MAX_VERTICES))


def _point(value: object, name: str) -> np.ndarray:
    arr, single = check_points(value, name)
    if not single:
        raise InvalidParameterError(name, value, "an array of shape (2,)", f"shape {arr.shape}")
    return arr[0]


def _prepare(
    zmp_desired: np.ndarray, cp: np.ndarray, cp_desired: np.ndarray, polygon: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    p_d = _point(zmp_desired, "zmp_desired")
    xi = _point(cp, "cp")
    xi_d = _point(cp_desired, "cp_desired")
    poly = normalize_polygon(polygon, "polygon")
    if poly.shape[0] > MAX_VERTICES:
        raise InvalidPolygonError(
            "polygon",
            polygon,
            f"a convex polygon with at most MAX_VERTICES = {MAX_VERTICES} vertices",
            f"{poly.shape[0]} vertices after normalisation",
        )
    return p_d, xi, xi_d, poly


def project_zmp(
    zmp_desired: np.ndarray, cp: np.ndarray, cp_desired: np.ndarray, polygon: np.ndarray
) -> tuple[np.ndarray, ProjectionCase]:
    """Project the desired ZMP onto the support polygon (Sec. III-D, Fig. 9).

    Evaluates :func:`build_projection` through a process-wide
    :class:`~cpmodel.fast.BufferedFunction` (not thread-safe).

    Parameters
    ----------
    zmp_desired : array_like, shape (2,)
        Desired ZMP :math:`p_d` from the control law (12) [m].
    cp : array_like, shape (2,)
        Current capture point :math:`\\xi` [m].
    cp_desired : array_like, shape (2,)
        CP target :math:`\\xi_d` used in (12) [m].
    polygon : array_like, shape (K, 2)
        Convex support polygon [m], CW or CCW, at most :data:`~cpmodel.polygon.MAX_VERTICES`
        vertices after removing repeated/collinear ones.

    Returns
    -------
    zmp : ndarray, shape (2,)
        Projected ZMP :math:`p_p` [m].
    case : ProjectionCase
        Which case of Fig. 9 applied.

    Raises
    ------
    InvalidParameterError
        A point is not finite or not of shape (2,); the message names the argument.
    InvalidPolygonError
        The polygon has < 3 vertices, zero area, is not convex, not finite, or has more than
        ``MAX_VERTICES`` vertices.
    """
    p_d, xi, xi_d, poly = _prepare(zmp_desired, cp, cp_desired, polygon)
    vertices, k = pad_polygon(poly, MAX_VERTICES)
    zmp, case = _buffered()(p_d, xi, xi_d, vertices.T, float(k))
    return zmp, ProjectionCase(round(float(case[0])))


# ---------------------------------------------------------------------------------------------
# reference implementation (plain Python; the second computation of the tests)
# ---------------------------------------------------------------------------------------------


def _cross2(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def reference_project_zmp(
    zmp_desired: np.ndarray, cp: np.ndarray, cp_desired: np.ndarray, polygon: np.ndarray
) -> tuple[np.ndarray, int]:
    """Reference implementation of the projection, written independently of the CasADi one.

    Same rule and tolerances as :func:`build_projection` (see the module docstring), computed
    differently: the inside test uses :func:`~cpmodel.polygon.point_in_polygon` (Euclidean
    margin); case 2 loops over the edges, intersects each *segment* with the line by solving
    the 2x2 system :math:`a + s\\,e = \\xi + t\\,\\hat r` (collinear edges contribute both end
    points) and keeps the intersection point closest to :math:`p_d`; case 3 compares
    direction angles ``atan2`` of :math:`v_j - \\xi` and :math:`\\hat r` wrapped to
    :math:`[-\\pi, \\pi]`; the degenerate fallback is a loop of point-segment distances.
    Slow (pure Python); for tests and checks.

    Parameters
    ----------
    zmp_desired, cp, cp_desired : array_like, shape (2,)
        :math:`p_d`, :math:`\\xi`, :math:`\\xi_d` [m].
    polygon : array_like, shape (K, 2)
        Convex support polygon [m] (CW or CCW; validated like :func:`project_zmp`).

    Returns
    -------
    zmp : ndarray, shape (2,)
        Projected ZMP [m].
    case : int
        1, 2 or 3 (:class:`ProjectionCase` values).
    """
    p_d, xi, xi_d, poly = _prepare(zmp_desired, cp, cp_desired, polygon)
    k = poly.shape[0]
    eps = REL_TOL * max(1.0, float(np.max(np.abs(poly))))
    edges = [(poly[i], poly[(i + 1) % k]) for i in range(k)]

    # case 1
    if point_in_polygon(p_d, poly, tol=eps):
        return p_d.copy(), 1

    # the line, oriented towards p_d
    direction = xi_d - xi
    if math.hypot(*direction) <= eps:
        direction = p_d - xi
    if math.hypot(*direction) <= eps:
        # no line: Euclidean closest point of the boundary
        best, best_d = poly[0].copy(), math.inf
        for a, b in edges:
            e = b - a
            s = min(max(float(np.dot(p_d - a, e)) / float(np.dot(e, e)), 0.0), 1.0)
            q = a + s * e
            if math.hypot(*(q - p_d)) < best_d:
                best, best_d = q, math.hypot(*(q - p_d))
        return best, 3
    r = direction / math.hypot(*direction)
    if float(np.dot(r, p_d - xi)) < 0.0:
        r = -r

    # case 2: segment/line intersections, parameters t along xi + t r
    ts: list[float] = []
    for a, b in edges:
        e = b - a
        length = math.hypot(*e)
        den = _cross2(e, r)  # a + s e = xi + t r  <=>  s e - t r = xi - a
        w = xi - a
        if abs(den) < _PARALLEL_TOL * length:
            if abs(_cross2(r, a - xi)) <= eps:  # collinear edge: both end points
                ts += [float(np.dot(a - xi, r)), float(np.dot(b - xi, r))]
            continue
        s = _cross2(w, r) / den
        if -eps / length <= s <= 1.0 + eps / length:
            ts.append(-_cross2(e, w) / den)
    if ts:
        # closest to p_d (Euclidean); exact ties go to the larger t (further along r)
        best_t = min(ts, key=lambda t: (math.hypot(*(xi + t * r - p_d)), -t))
        return xi + best_t * r, 2

    # case 3: vertex of minimum angle at xi against the ray r; ties -> closest to p_d
    theta_r = math.atan2(r[1], r[0])
    alphas = []
    for v in poly:
        w = v - xi
        alphas.append(abs(math.remainder(math.atan2(w[1], w[0]) - theta_r, 2.0 * math.pi)))
    a_min = min(alphas)
    candidates = [j for j in range(k) if alphas[j] <= a_min + _ANGLE_TOL]
    j_best = min(candidates, key=lambda j: math.hypot(*(poly[j] - p_d)))
    return poly[j_best].copy(), 3
