"""Convex support polygons: validation, construction and distances (numeric, NumPy).

Polygons are ``(K, 2)`` arrays of vertices in counter-clockwise (CCW) order, world frame [m].
:func:`normalize_polygon` is the door every public polygon argument goes through: it accepts
clockwise input (and reverses it), drops repeated and collinear vertices, and rejects
polygons with fewer than 3 vertices, zero area or a non-convex shape.
The symbolic tilting-avoidance projection (:mod:`cpmodel.projection`) takes polygons padded to
a fixed number of vertices (:func:`pad_polygon`).
"""

from __future__ import annotations

import math

import numpy as np

from cpmodel._validation import check_finite, check_points, check_positive
from cpmodel.errors import InvalidParameterError, InvalidPolygonError

__all__ = [
    "MAX_VERTICES",
    "EdgeTable",
    "closest_point",
    "convex_hull",
    "normalize_polygon",
    "pad_polygon",
    "padded_margins",
    "point_in_polygon",
    "polygon_margin",
    "rectangle",
]

#: Vertices of the padded polygon the symbolic projection takes (hull of two rectangles <= 8).
MAX_VERTICES = 8

_EPS = 1e-12


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def normalize_polygon(polygon: np.ndarray, name: str = "polygon") -> np.ndarray:
    """Validate a convex polygon and return it CCW without repeated/collinear vertices.

    Parameters
    ----------
    polygon : array_like, shape (K, 2)
        Vertices in order (CW or CCW) [m], K >= 3.
    name : str
        Argument name used in error messages.

    Returns
    -------
    ndarray, shape (K', 2)
        CCW vertices, K' >= 3.

    Raises
    ------
    InvalidPolygonError
        Fewer than 3 vertices, non-finite values, zero area, or not convex.
    """
    try:
        arr = np.array(polygon, dtype=float)
    except (TypeError, ValueError):
        raise InvalidPolygonError(name, polygon, "an array of shape (K, 2) with K >= 3") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 3:
        raise InvalidPolygonError(
            name, polygon, "an array of shape (K, 2) with K >= 3", f"shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidPolygonError(name, polygon, "finite (no NaN or inf)")
    scale = max(1.0, float(np.max(np.abs(arr))))
    tol = _EPS * scale * scale
    # drop repeated consecutive vertices (cyclically)
    keep = [p for i, p in enumerate(arr) if np.linalg.norm(p - arr[i - 1]) > 1e-12 * scale]
    pts = np.array(keep) if keep else arr[:1]
    if len(pts) < 3:
        raise InvalidPolygonError(name, polygon, "a polygon with >= 3 distinct vertices")
    x, y = pts[:, 0], pts[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    if abs(area2) <= tol:
        raise InvalidPolygonError(name, polygon, "a polygon with non-zero area")
    if area2 < 0:
        pts = pts[::-1]
    # drop collinear vertices, then check convexity
    changed = True
    while changed and len(pts) >= 3:
        changed = False
        for i in range(len(pts)):
            if abs(_cross(pts[i - 1], pts[i], pts[(i + 1) % len(pts)])) <= tol:
                pts = np.delete(pts, i, axis=0)
                changed = True
                break
    if len(pts) < 3:
        raise InvalidPolygonError(name, polygon, "a polygon with non-zero area")
    n = len(pts)
    for i in range(n):
        if _cross(pts[i - 1], pts[i], pts[(i + 1) % n]) < -tol:
            raise InvalidPolygonError(name, polygon, "a convex polygon", f"reflex vertex {i}")
    # a convex polygon turns once: the sum of exterior angles is 2*pi (rules out stars)
    edges = np.roll(pts, -1, axis=0) - pts
    ang = np.arctan2(edges[:, 1], edges[:, 0])
    turn = np.mod(np.diff(np.append(ang, ang[0])), 2 * np.pi)
    if abs(float(np.sum(turn)) - 2 * np.pi) > 1e-6:
        raise InvalidPolygonError(name, polygon, "a convex polygon", "self-intersecting")
    return np.ascontiguousarray(pts)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (Andrew's monotone chain), CCW, without collinear vertices.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Points [m], N >= 3, not all collinear.
    """
    arr, _ = check_points(points, "points")
    pts = np.unique(arr, axis=0)
    if len(pts) < 3:
        raise InvalidPolygonError("points", points, ">= 3 distinct points")
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def half(seq: np.ndarray) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= _EPS:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    hull = np.array(lower[:-1] + upper[:-1])
    return normalize_polygon(hull, "points")


def rectangle(center: np.ndarray, length: float, width: float, yaw: float = 0.0) -> np.ndarray:
    """CCW vertices of a rectangle (a foot sole) centred at ``center``.

    Parameters
    ----------
    center : array_like, shape (2,)
        Centre (ankle projection) [m].
    length, width : float
        Extent along the foot's x and y axes [m].
    yaw : float
        Foot orientation about z [rad].
    """
    try:
        c = np.array(center, dtype=float)
    except (TypeError, ValueError):
        c = np.empty(0)
    if c.shape not in ((2,), (3,)) or not np.all(np.isfinite(c)):
        raise InvalidParameterError("center", center, "a finite array of shape (2,) or (3,)")
    c = c[:2]
    hx = 0.5 * check_positive(length, "length", "m")
    hy = 0.5 * check_positive(width, "width", "m")
    yaw = check_finite(yaw, "yaw")
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    cy, sy = np.cos(yaw), np.sin(yaw)
    rot = np.array([[cy, -sy], [sy, cy]])
    return local @ rot.T + c


def polygon_margin(point: np.ndarray, polygon: np.ndarray) -> np.ndarray | float:
    """Signed distance of points to the polygon boundary: > 0 inside, < 0 outside [m].

    Inside, this is the distance to the nearest edge line; outside, minus the Euclidean
    distance to the polygon.

    Parameters
    ----------
    point : array_like, shape (2,) or (N, 2)
    polygon : array_like, shape (K, 2), convex, CW or CCW (see :func:`normalize_polygon`)
    """
    p, single = check_points(point, "point")
    margin = _margin(p, normalize_polygon(polygon, "polygon"))
    return float(margin[0]) if single else margin


def _margin(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """:func:`polygon_margin` of validated points ``(N, 2)`` and a normalised CCW polygon."""
    k = len(poly)
    return padded_margins(p, poly[None], np.array([k]), np.zeros(len(p), dtype=int))


def padded_margins(
    points: np.ndarray, vertices: np.ndarray, n_vertices: np.ndarray, index: np.ndarray
) -> np.ndarray:
    """Signed distances of points to padded CCW polygons, vectorised [m].

    The NumPy form of :func:`cpmodel.cp_system.build_polygon_margin` (the same definition):
    inside, the distance to the nearest edge line (> 0); outside, minus the Euclidean distance
    to the polygon. Not validated (for metrics over long runs): ``vertices[k, :n_vertices[k]]``
    must be a normalised CCW polygon (:func:`normalize_polygon`), the rest padding.
    ``padded_margins(p, v, n, k)`` is ``EdgeTable(v, n, k).margins(p)``; keep the
    :class:`EdgeTable` to measure many point sets with the same polygons and ``index``.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        Points [m].
    vertices : ndarray, shape (P, M, 2)
        P polygons, padded to M vertices [m].
    n_vertices : ndarray, shape (P,)
        Real vertices of each polygon (3..M).
    index : ndarray of int, shape (N,)
        The polygon of each point.
    """
    return EdgeTable(vertices, n_vertices, index).margins(points)


class EdgeTable:
    """The edges of the polygon of each of N points, laid out for :meth:`margins`.

    The distance to an edge line is taken in its normal form u.x - c (u the unit outward
    normal, c = u.a for the edge's start a): per edge slot, the coefficients of each point's
    polygon, repeated along the runs of equal ``index`` (a walk's points come phase by
    phase) once, so that :meth:`margins` is a few passes of arithmetic over the points; slots
    past a polygon's last edge repeat its first edge (no effect on the maximum). Points
    outside get the distance to the nearest segment.

    Parameters
    ----------
    vertices, n_vertices, index
        As :func:`padded_margins`.
    """

    def __init__(self, vertices: np.ndarray, n_vertices: np.ndarray, index: np.ndarray) -> None:
        n_poly, m = vertices.shape[0], vertices.shape[1]
        nv = np.asarray(n_vertices).reshape(n_poly, 1)
        j = np.arange(m)[None, :]
        self._valid = j < nv  # (P, M): edge j is real
        rows = np.arange(n_poly)[:, None]
        nxt = np.where(j + 1 < nv, j + 1, 0)  # the last real edge closes to vertex 0
        self._a = a = vertices
        self._e = e = vertices[rows, nxt] - a
        self._length2 = length2 = e[..., 0] * e[..., 0] + e[..., 1] * e[..., 1]
        inv_len = 1.0 / np.fmax(np.sqrt(length2), 1e-300)
        slot = np.where(self._valid, j, 0)  # past the last edge: the first edge again
        ux, uy = (e[..., 1] * inv_len)[rows, slot], (-e[..., 0] * inv_len)[rows, slot]
        c = ux * a[rows, slot, 0] + uy * a[rows, slot, 1]
        self._k = k = np.asarray(index)
        self.n_points = n_pts = len(k)
        if not n_pts:
            self._coef = np.empty((0, 3, 0))
            return
        cuts = np.flatnonzero(k[1:] != k[:-1]) + 1
        starts = np.r_[0, cuts]
        counts = np.diff(np.r_[starts, n_pts])
        run_poly = k[starts]
        n_slots = int(np.max(nv[run_poly]))
        # (slots, 3, N): ux, uy, c of each point's polygon per edge slot
        self._coef = np.empty((n_slots, 3, n_pts))
        for i in range(n_slots):
            for row, f in enumerate((ux, uy, c)):
                self._coef[i, row] = np.repeat(f[run_poly, i], counts)

    def margins(self, points: np.ndarray) -> np.ndarray:
        """Signed distances [m] of ``points`` (shape (N, 2), N = :attr:`n_points`) to their
        polygons (:func:`padded_margins`).

        Parameters
        ----------
        points : ndarray, shape (N, 2)
            Points [m].
        """
        n_pts = self.n_points
        if len(points) != n_pts:
            raise InvalidParameterError("points", f"{len(points)} points",
                                        f"{n_pts} points (one per index of the table)")
        if not n_pts:
            return np.empty(0)
        x, y = np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1])
        d_line = np.full(n_pts, -np.inf)
        tmp = np.empty(n_pts)
        for ux, uy, c in self._coef:
            np.multiply(ux, x, out=tmp)
            tmp += uy * y
            tmp -= c
            np.maximum(d_line, tmp, out=d_line)
        margin = -d_line
        out = np.flatnonzero(d_line > 0.0)  # outside: the distance to the nearest segment
        if out.size:
            a, e = self._a, self._e
            ko = self._k[out]
            px = x[out, None] - a[ko, :, 0]  # (n_out, M)
            py = y[out, None] - a[ko, :, 1]
            ex, ey = e[ko, :, 0], e[ko, :, 1]
            t = np.fmin(np.fmax((px * ex + py * ey) / np.fmax(self._length2[ko], 1e-300), 0.0),
                        1.0)  # fmt: skip
            qx, qy = px - t * ex, py - t * ey
            dist = np.where(self._valid[ko], np.sqrt(qx * qx + qy * qy), np.inf)
            margin[out] = -np.min(dist, axis=1)
        return margin


def point_in_polygon(point: np.ndarray, polygon: np.ndarray, tol: float = 1e-12) -> bool:
    """True if ``point`` lies inside the CCW convex polygon or on its boundary (within tol)."""
    return bool(polygon_margin(np.asarray(point, dtype=float)[:2], polygon) >= -tol)


def pad_polygon(polygon: np.ndarray, max_vertices: int = MAX_VERTICES) -> tuple[np.ndarray, int]:
    """Pad a CCW polygon to ``max_vertices`` rows by repeating its last vertex.

    Returns
    -------
    vertices : ndarray, shape (max_vertices, 2)
    n_vertices : int
        Number of real vertices (the symbolic projection ignores rows beyond it).
    """
    poly = np.asarray(polygon, dtype=float)
    k = poly.shape[0]
    if k > max_vertices:
        raise InvalidPolygonError("polygon", polygon, f"at most {max_vertices} vertices")
    out = np.empty((max_vertices, 2))
    out[:k] = poly
    out[k:] = poly[-1]
    return out, k


def closest_point(point: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Euclidean projection of a point onto a CCW convex polygon (the point if inside).

    Used to clamp commands that have no CP line (the preview controller's ZMP command).
    """
    pts, single = check_points(point, "point")
    if not single:
        raise InvalidParameterError("point", point, "an array of shape (2,)")
    return closest_point_unchecked(pts[0], normalize_polygon(polygon, "polygon"))


def closest_point_unchecked(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """:func:`closest_point` without validation, for hot loops.

    ``p`` must be a finite (2,) array and ``poly`` a normalised CCW polygon
    (:func:`normalize_polygon`, e.g. a :class:`~cpmodel.gait.Phase` polygon).
    """
    # scalar arithmetic: one point against <= 8 edges runs once per 1 ms control period, where
    # the vectorised margin (numpy roll/einsum/norm) costs ~40-60 us and this ~3 us
    px, py = float(p[0]), float(p[1])
    pts = poly.tolist()
    k = len(pts)
    inside = True
    best_x, best_y, best_d = px, py, math.inf
    for i in range(k):
        ax, ay = pts[i]
        bx, by = pts[(i + 1) % k]
        ex, ey = bx - ax, by - ay
        dx, dy = px - ax, py - ay
        if ex * dy - ey * dx < 0.0:  # right of a CCW edge: outside
            inside = False
        t = min(1.0, max(0.0, (dx * ex + dy * ey) / (ex * ex + ey * ey)))
        cx, cy = ax + t * ex, ay + t * ey
        d = (cx - px) * (cx - px) + (cy - py) * (cy - py)
        if d < best_d:
            best_x, best_y, best_d = cx, cy, d
    return np.array([px, py]) if inside else np.array([best_x, best_y])
