"""Tests of :mod:`cpmodel.polygon`: validation/normalisation, hulls of two feet, signed margins.

Independent references: ``scipy.spatial.ConvexHull`` for hulls, ``matplotlib.path.Path`` for
inside/outside, and a brute-force distance to a densely sampled boundary for the margins.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.path import Path  # geometry only, no backend involved
from scipy.spatial import ConvexHull

from cpmodel.errors import InvalidParameterError, InvalidPolygonError
from cpmodel.polygon import (
    MAX_VERTICES,
    closest_point,
    convex_hull,
    normalize_polygon,
    pad_polygon,
    point_in_polygon,
    polygon_margin,
    rectangle,
)

FOOT_LENGTH, FOOT_WIDTH = 0.22, 0.12  # [m] default foot sole (DESIGN.md)
UNIT_SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _assert_same_cycle(got: np.ndarray, expected: np.ndarray, atol: float = 1e-15) -> None:
    """Same vertices in the same cyclic order (any starting vertex)."""
    got, expected = np.asarray(got), np.asarray(expected)
    assert got.shape == expected.shape, f"{got} vs {expected}"
    start = int(np.argmin(np.linalg.norm(expected - got[0], axis=1)))
    np.testing.assert_allclose(got, np.roll(expected, -start, axis=0), rtol=0, atol=atol)


def _feet(left: tuple, right: tuple, yaw_left: float = 0.0, yaw_right: float = 0.0) -> np.ndarray:
    return np.vstack([
        rectangle(left, FOOT_LENGTH, FOOT_WIDTH, yaw_left),
        rectangle(right, FOOT_LENGTH, FOOT_WIDTH, yaw_right),
    ])


# --------------------------------------------------------------------------------------------
# normalize_polygon
# --------------------------------------------------------------------------------------------


def test_ccw_input_is_returned_unchanged() -> None:
    got = normalize_polygon(UNIT_SQUARE)
    np.testing.assert_array_equal(got, UNIT_SQUARE)
    assert got is not UNIT_SQUARE and got.flags.c_contiguous


def test_clockwise_input_is_accepted_and_reversed() -> None:
    cw = UNIT_SQUARE[::-1]
    assert _signed_area(cw) < 0
    got = normalize_polygon(cw)
    assert _signed_area(got) == pytest.approx(1.0, abs=1e-15)
    _assert_same_cycle(got, UNIT_SQUARE, atol=0)


@pytest.mark.parametrize(
    "polygon",
    [
        pytest.param([[0, 0], [0, 0], [1, 0], [1, 1], [0, 1]], id="repeated-vertex"),
        pytest.param([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], id="closed-ring"),
        pytest.param([[0, 0], [0.5, 0], [1, 0], [1, 1], [0, 1]], id="collinear-midpoint"),
        pytest.param([[0, 0], [0.25, 0], [0.5, 0], [1, 0], [1, 1], [0, 1], [0, 0.5]],
                     id="several-collinear"),
        pytest.param([[0, 1], [1, 1], [1, 0], [0.5, 0], [0, 0], [0, 0]], id="cw-collinear-repeat"),
    ],
)
def test_duplicates_and_collinear_vertices_are_dropped(polygon: list) -> None:
    got = normalize_polygon(polygon)
    _assert_same_cycle(got, UNIT_SQUARE, atol=0)


def test_foot_rectangles_pass_through(rng: np.random.Generator) -> None:
    for _ in range(10):
        c, yaw = rng.uniform(-1.0, 1.0, 2), float(rng.uniform(-math.pi, math.pi))
        rect = rectangle(c, FOOT_LENGTH, FOOT_WIDTH, yaw)
        np.testing.assert_array_equal(normalize_polygon(rect), rect)


def test_input_array_not_modified() -> None:
    cw = np.array(UNIT_SQUARE[::-1])
    before = cw.copy()
    normalize_polygon(cw)
    np.testing.assert_array_equal(cw, before)


def _star(points: int = 5, step: int = 2) -> list[list[float]]:
    """Regular star polygon {points/step}: convex turns at every vertex, winding number 2."""
    ang = [math.pi / 2 + k * step * 2 * math.pi / points for k in range(points)]
    return [[math.cos(a), math.sin(a)] for a in ang]


_BAD_POLYGONS = [
    pytest.param([[0, 0], [1, 0]], "shape", id="2-vertices"),
    pytest.param([[0, 0]], "shape", id="1-vertex"),
    pytest.param(np.zeros((0, 2)), "shape", id="empty"),
    pytest.param(np.zeros((4, 3)), "shape", id="shape(4,3)"),
    pytest.param([0.0, 1.0, 2.0, 3.0], "shape", id="1-D"),
    pytest.param(np.zeros((2, 4, 2)), "shape", id="3-D"),
    pytest.param("square", "shape", id="string"),
    pytest.param([[0, 0], [1, 0], [1]], "shape", id="ragged"),
    pytest.param(None, "shape", id="None"),
    pytest.param([[0, 0], [1, 0], [float("nan"), 1]], "finite", id="nan"),
    pytest.param([[0, 0], [float("inf"), 0], [1, 1]], "finite", id="inf"),
    pytest.param([[0.3, 0.3]] * 4, "distinct", id="one-point-repeated"),
    pytest.param([[0, 0], [1, 0], [1, 0], [0, 0]], "distinct", id="two-points-repeated"),
    pytest.param([[0, 0], [1, 1], [2, 2], [3, 3]], "area", id="collinear"),
    pytest.param([[0, 0], [1, 1], [1, 0], [0, 1]], "area", id="bow-tie-symmetric"),
    pytest.param([[0, 0], [2, 2], [2, 0], [0, 1]], "convex", id="bow-tie-asymmetric"),
    pytest.param([[0, 0], [2, 0], [2, 2], [1, 0.5], [0, 2]], "convex", id="arrow-ccw"),
    pytest.param([[0, 2], [1, 0.5], [2, 2], [2, 0], [0, 0]], "convex", id="arrow-cw"),
    pytest.param([[0, 0], [2, 0], [1, 1], [2, 2], [0, 2]], "convex", id="notch"),
    pytest.param(_star(), "convex", id="pentagram"),
    pytest.param(np.vstack([UNIT_SQUARE, 0.05 + 0.9 * UNIT_SQUARE]), "convex",
                 id="square-spiral-wound-twice"),
]


@pytest.mark.parametrize(("polygon", "reason"), _BAD_POLYGONS)
def test_bad_polygons(polygon: object, reason: str) -> None:
    allowed = {
        "shape": r"an array of shape \(K, 2\) with K >= 3",
        "finite": r"finite \(no NaN or inf\)",
        "distinct": "a polygon with >= 3 distinct vertices",
        "area": "a polygon with non-zero area",
        "convex": "a convex polygon",
    }[reason]
    pattern = f"^`support_polygon` must be {allowed}, got "
    with pytest.raises(InvalidPolygonError, match=pattern) as exc:
        normalize_polygon(polygon, "support_polygon")
    assert isinstance(exc.value, InvalidParameterError)
    assert isinstance(exc.value, ValueError)
    assert exc.value.name == "support_polygon"


def test_bad_polygon_default_name() -> None:
    with pytest.raises(InvalidPolygonError, match=r"^`polygon` must be"):
        normalize_polygon([[0, 0], [1, 0]])


def test_tiny_but_valid_polygon_is_kept() -> None:
    # a 1 mm x 1 mm square is far above the 1e-12 m^2 area tolerance
    tiny = 1e-3 * UNIT_SQUARE
    np.testing.assert_array_equal(normalize_polygon(tiny), tiny)
    # and large coordinates (tolerance scales with |x|^2) still work
    far = UNIT_SQUARE + 1e3
    np.testing.assert_array_equal(normalize_polygon(far), far)


# --------------------------------------------------------------------------------------------
# convex_hull of two feet
# --------------------------------------------------------------------------------------------

_HULL_CASES = [
    pytest.param(
        _feet((0.0, 0.1), (0.0, -0.1)),
        np.array([[-0.11, -0.16], [0.11, -0.16], [0.11, 0.16], [-0.11, 0.16]]),
        id="side-by-side-4",
    ),
    pytest.param(
        _feet((0.0, 0.1), (0.1, -0.1)),
        np.array([[-0.01, -0.16], [0.21, -0.16], [0.21, -0.04], [0.11, 0.16], [-0.11, 0.16],
                  [-0.11, 0.04]]),
        id="right-ahead-6",
    ),
    pytest.param(
        _feet((0.1, 0.1), (0.0, -0.1)),
        np.array([[-0.11, -0.16], [0.11, -0.16], [0.21, 0.04], [0.21, 0.16], [-0.01, 0.16],
                  [-0.11, -0.04]]),
        id="left-ahead-6",
    ),
]


@pytest.mark.parametrize(("points", "expected"), _HULL_CASES)
def test_hull_of_two_feet_expected_vertices(points: np.ndarray, expected: np.ndarray) -> None:
    hull = convex_hull(points)
    # corners are sums/differences of decimal numbers: exact to a few ulp of 0.2
    _assert_same_cycle(hull, expected, atol=1e-15)
    assert _signed_area(hull) > 0


@pytest.mark.parametrize(
    ("left", "right", "yaw_left", "yaw_right", "n_expected"),
    [
        ((0.0, 0.1), (0.1, -0.1), 0.3, -0.3, 6),
        ((0.0, 0.1), (0.1, -0.1), 0.2, 0.2, 6),
        ((0.0, 0.1), (0.0, -0.1), 0.6, 0.0, 5),
        ((0.0, 0.0), (0.0, 0.0), 0.0, math.pi / 2, 8),
        ((0.0, 0.03), (0.0, -0.03), math.pi / 4, -math.pi / 4, 8),
    ],
    ids=["toe-out-6", "parallel-yaw-6", "one-foot-turned-5", "crossed-plus-8", "crossed-x-8"],
)
def test_hull_of_rotated_feet_vs_scipy(left, right, yaw_left, yaw_right, n_expected) -> None:
    """Separate feet give <= 6 hull vertices; 8 (= MAX_VERTICES) needs overlapping soles."""
    points = _feet(left, right, yaw_left, yaw_right)
    hull = convex_hull(points)
    ref = points[ConvexHull(points).vertices]  # CCW for 2-D input (Qhull)
    assert len(hull) == n_expected <= MAX_VERTICES
    # both pick vertices out of the same input array: identical numbers
    _assert_same_cycle(hull, ref, atol=0)


def test_hull_of_random_clouds_vs_scipy(rng: np.random.Generator) -> None:
    for _ in range(10):
        points = rng.normal(size=(40, 2))
        hull = convex_hull(points)
        ref = points[ConvexHull(points).vertices]
        _assert_same_cycle(hull, ref, atol=0)
        assert _signed_area(hull) == pytest.approx(ConvexHull(points).volume, rel=1e-14)


def test_hull_drops_collinear_and_interior_points() -> None:
    grid = np.array([[x, y] for x in (0.0, 0.5, 1.0) for y in (0.0, 0.5, 1.0)])
    _assert_same_cycle(convex_hull(grid), UNIT_SQUARE, atol=0)


def _symbolic_polygons(feet: np.ndarray, length: float, width: float) -> tuple:
    """The controller system's polygon (double support) of ``feet`` = (left, right) poses and
    the corners it starts from (its single-support polygons: the soles)."""
    from cpmodel.cp_system import build_support_polygon

    f = build_support_polygon(MAX_VERTICES)
    left, right = feet
    verts, nv = (np.asarray(v) for v in f(0, left, right, length, width))
    corners = np.vstack([np.asarray(f(s, left, right, length, width)[0]).T[:4] for s in (1, 2)])
    return verts.T, int(nv.item()), corners


def _random_feet(rng: np.random.Generator, kind: int) -> tuple[np.ndarray, float, float]:
    length, width = rng.uniform(0.05, 0.3), rng.uniform(0.02, 0.15)
    if kind == 0:  # anywhere, any yaws
        feet = rng.uniform([-1, -1, -np.pi], [1, 1, np.pi], (2, 3))
    elif kind == 1:  # walking: parallel soles side by side or staggered (collinear edges)
        x, y = rng.choice([0.0, 0.1, 0.25]), rng.choice([0.1, 0.12, 0.2])
        feet = np.array([[x, y / 2, 0.0], [x + rng.choice([0.0, 0.1, -0.1, 0.2]), -y / 2, 0.0]])
    elif kind == 2:  # overlapping soles, crossed or of one yaw (up to 8 hull vertices)
        yaw = rng.uniform(-np.pi, np.pi)
        c = rng.uniform(-0.1, 0.1, 2)
        turn = rng.choice([0.0, rng.uniform(0.3, 1.3)])
        feet = np.array([[*c, yaw], [*(c + rng.uniform(-0.01, 0.01, 2)), yaw + turn]])
    elif kind == 3:  # the same pose twice (every corner repeated)
        pose = [*rng.uniform(-1, 1, 2), rng.choice([0.0, np.pi / 2, rng.uniform(-3, 3)])]
        feet = np.array([pose, pose])
    elif kind == 4:  # far from the origin (the tolerances scale), yaws of exact quarter turns
        pose = [*rng.uniform(-50, 50, 2), rng.choice([0.0, np.pi / 2, np.pi])]
        feet = np.array([pose, [pose[0] + rng.choice([0.0, 0.2]), pose[1] + 0.2, pose[2]]])
    else:  # side by side or staggered, apart by a few rounding steps (edges within tolerance)
        x, y = rng.choice([0.0, 0.3, 1.0, 0.1 + 0.2, -3.3]), rng.choice([0.1, 0.2])
        right = [x + rng.choice([0.0, 0.0, length, 0.1]), -y / 2, rng.choice([0.0, 1e-17])]
        for i in range(2):
            for _ in range(int(rng.integers(0, 4))):
                right[i] = np.nextafter(right[i], rng.choice([-np.inf, np.inf]))
        feet = np.array([[x, y / 2, right[2] if rng.random() < 0.5 else 0.0], right])
    return feet, float(length), float(width)


def _edge_test_hull(corners: np.ndarray) -> np.ndarray:
    """The hull by its definition, in NumPy: edge i -> j if every other corner lies strictly
    left of it or on it (cross product within 1e-12 s^2) strictly between i and j, corners
    within 1e-12 s counting once by their lowest index; from the lexicographically smallest
    vertex (the controller system's definition, computed another way)."""
    P = np.asarray(corners, dtype=float)
    n = len(P)
    scale = max(1.0, float(np.max(np.abs(P))))
    tol, dup = 1e-12 * scale * scale, 1e-12 * scale
    same = np.linalg.norm(P[:, None] - P[None], axis=2) <= dup
    nxt = {}
    for i in range(n):
        for j in range(n):
            if i == j or same[i, j]:
                continue
            d = P[j] - P[i]
            ok = True
            for k in range(n):
                if k in (i, j):
                    continue
                q = P[k] - P[i]
                c = d[0] * q[1] - d[1] * q[0]
                e = q @ d
                between = 0 < e < d @ d and not (same[i, k] or same[j, k])
                duplicate = (same[i, k] and i < k) or (same[j, k] and j < k)
                if not (c > tol or (abs(c) <= tol and (between or duplicate))):
                    ok = False
                    break
            if ok:
                nxt[i] = j
    start = min(nxt, key=lambda i: (P[i, 0], P[i, 1]))
    cycle, i = [start], nxt[start]
    while i != start:
        cycle.append(i)
        i = nxt[i]
    return P[cycle]


def test_symbolic_hull_equals_the_monotone_chain(rng: np.random.Generator) -> None:
    """The controller system's double-support polygon (gift wrapping in CasADi,
    ``cp_system.build_support_polygon``) is the NumPy monotone chain's hull of the same
    corners bit for bit (the vertices are copies of corners), padded by repeating its last
    vertex; scipy's Qhull gives the same vertex set. 5 kinds of configurations, among them
    collinear edges, 8-vertex hulls and every corner repeated."""
    n_by_size = {}
    for i in range(500):
        feet, length, width = _random_feet(rng, i % 5)
        verts, nv, corners = _symbolic_polygons(feet, length, width)
        ref = convex_hull(corners)
        assert nv == len(ref) <= MAX_VERTICES, (feet, length, width)
        _assert_same_cycle(verts[:nv], ref, atol=0)
        np.testing.assert_array_equal(verts[:nv], _edge_test_hull(corners))
        # starts at the lexicographically smallest vertex, padded with the last one
        assert min(range(nv), key=lambda k: (verts[k, 0], verts[k, 1])) == 0
        np.testing.assert_array_equal(verts[nv:], np.repeat(verts[nv - 1 : nv], MAX_VERTICES - nv,
                                                            axis=0))  # fmt: skip
        unique = np.unique(corners, axis=0)
        assert {tuple(v) for v in unique[ConvexHull(unique).vertices]} == {
            tuple(v) for v in verts[:nv]}
        n_by_size[nv] = n_by_size.get(nv, 0) + 1
    assert set(n_by_size) >= {4, 6, 8}, n_by_size  # rectangles, staggered feet, overlaps


def test_symbolic_hull_of_feet_apart_by_rounding(rng: np.random.Generator) -> None:
    """Feet side by side or staggered whose coordinates differ from exact alignment by a
    few rounding steps: corners within the tolerance of an edge are not vertices, the
    lexicographically smallest corner among them (then the wrap must not start there).
    The controller system's polygon equals the definition (edge tests in NumPy) bit for
    bit, e.g. 4 vertices for feet at x = 1 and 1 + 2^-52."""
    verts, nv, corners = _symbolic_polygons(np.array([[1.0, 0.1, 0.0],
                                                      [1.0 + 2.0**-52, -0.1, 0.0]]), 0.22, 0.1)
    assert nv == 4  # the outer corners: rear left (the smallest), rear right, front right, ...
    np.testing.assert_array_equal(verts[:4], corners[[3, 4, 5, 2]])
    np.testing.assert_array_equal(verts[:4], _edge_test_hull(corners))
    for _ in range(300):
        feet, length, width = _random_feet(rng, 5)
        verts, nv, corners = _symbolic_polygons(feet, length, width)
        ref = _edge_test_hull(corners)
        assert nv == len(ref), (feet, length, width)
        np.testing.assert_array_equal(verts[:nv], ref)


@pytest.mark.parametrize(
    "points",
    [
        pytest.param([[0, 0], [1, 1]], id="2-points"),
        pytest.param([[0, 0], [1, 1], [2, 2], [3, 3]], id="collinear"),
        pytest.param([[0.5, 0.5]] * 5, id="one-point"),
        pytest.param([[0, 0], [1, 0], [float("nan"), 1], [0, 1]], id="nan"),
        pytest.param([0.0, 1.0, 2.0, 3.0], id="1-D"),
        pytest.param("abc", id="string"),
        pytest.param(np.zeros((4, 3)) + np.arange(12).reshape(4, 3) ** 2, id="shape(4,3)"),
    ],
)
def test_hull_bad_points(points: object) -> None:
    with pytest.raises(InvalidParameterError, match=r"^`points` must be "):
        convex_hull(points)


# --------------------------------------------------------------------------------------------
# rectangle
# --------------------------------------------------------------------------------------------


def test_rectangle_geometry(rng: np.random.Generator) -> None:
    for _ in range(10):
        c, yaw = rng.uniform(-1, 1, 2), float(rng.uniform(-math.pi, math.pi))
        r = rectangle(c, FOOT_LENGTH, FOOT_WIDTH, yaw)
        assert r.shape == (4, 2)
        assert _signed_area(r) == pytest.approx(FOOT_LENGTH * FOOT_WIDTH, rel=1e-13)  # CCW
        np.testing.assert_allclose(r.mean(axis=0), c, rtol=0, atol=1e-15)
        edges = np.linalg.norm(np.roll(r, -1, axis=0) - r, axis=1)
        np.testing.assert_allclose(edges, [FOOT_LENGTH, FOOT_WIDTH] * 2, rtol=1e-14)
        # the first edge (the sole's right side) points along the foot's x axis
        d = (r[1] - r[0]) / FOOT_LENGTH
        np.testing.assert_allclose(d, [math.cos(yaw), math.sin(yaw)], rtol=0, atol=1e-14)


@pytest.mark.parametrize(
    ("argument", "value"),
    [
        pytest.param("length", 0.0, id="length-zero"),
        pytest.param("length", -0.22, id="length-negative"),
        pytest.param("width", float("nan"), id="width-nan"),
        pytest.param("width", -0.12, id="width-negative"),
        pytest.param("yaw", float("inf"), id="yaw-inf"),
        pytest.param("center", [float("nan"), 0.0], id="center-nan"),
        pytest.param("center", [0.0], id="center-shape"),
    ],
)
def test_rectangle_bad_input(argument: str, value: object) -> None:
    """A negative length silently gives a clockwise 'rectangle' (a zero length a segment)."""
    kwargs = {"center": [0.0, 0.1], "length": FOOT_LENGTH, "width": FOOT_WIDTH, "yaw": 0.0}
    kwargs[argument] = value
    with pytest.raises(InvalidParameterError, match=f"^`{argument}` must be "):
        rectangle(**kwargs)


# --------------------------------------------------------------------------------------------
# polygon_margin, point_in_polygon, closest_point
# --------------------------------------------------------------------------------------------


def _dense_boundary(poly: np.ndarray, spacing: float) -> np.ndarray:
    pts = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        n = max(2, math.ceil(np.linalg.norm(b - a) / spacing) + 1)
        pts.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    return np.vstack(pts)


def _brute_force_distance(points: np.ndarray, boundary: np.ndarray) -> np.ndarray:
    return np.array([np.min(np.linalg.norm(boundary - p, axis=1)) for p in points])


_MARGIN_POLYGONS = [
    pytest.param(_feet((0.0, 0.1), (0.1, -0.1)), id="double-support-6"),
    pytest.param(rectangle((0.05, -0.1), FOOT_LENGTH, FOOT_WIDTH, 0.4), id="single-foot"),
    pytest.param(np.array([[0.0, 0.0], [0.3, 0.05], [0.1, 0.25]]), id="triangle"),
]


@pytest.mark.parametrize("points_or_polygon", _MARGIN_POLYGONS)
def test_polygon_margin_vs_brute_force(points_or_polygon: np.ndarray, rng) -> None:
    poly = convex_hull(points_or_polygon)
    spacing = 2e-4  # [m] boundary sample spacing
    boundary = _dense_boundary(poly, spacing)
    lo, hi = poly.min(axis=0) - 0.1, poly.max(axis=0) + 0.1
    points = rng.uniform(lo, hi, size=(300, 2))
    margin = polygon_margin(points, poly)
    assert margin.shape == (300,)
    d_sampled = _brute_force_distance(points, boundary)
    inside = Path(poly).contains_points(points)
    # sign: > 0 exactly for the points matplotlib finds inside (none lie within 1e-9 of an edge)
    assert np.all(np.abs(margin) > 1e-9)
    np.testing.assert_array_equal(margin > 0, inside)
    # the nearest boundary sample is at most spacing/2 farther than the nearest boundary point
    # (it lies on the same edge within spacing/2 of the foot point); never nearer
    assert np.all(d_sampled >= np.abs(margin) - 1e-15)
    assert np.all(d_sampled - np.abs(margin) <= spacing / 2 + 1e-15)
    # single point in, float out, same value
    assert isinstance(polygon_margin(points[0], poly), float)
    assert polygon_margin(points[0], poly) == margin[0]


def test_polygon_margin_exact_values() -> None:
    sq = UNIT_SQUARE
    assert polygon_margin([0.5, 0.5], sq) == 0.5
    assert polygon_margin([0.25, 0.5], sq) == 0.25
    assert polygon_margin([1.0, 0.5], sq) == 0.0
    assert polygon_margin([2.0, 0.5], sq) == -1.0
    assert polygon_margin([2.0, 2.0], sq) == pytest.approx(-math.sqrt(2), rel=1e-15)


def test_point_in_polygon_vs_matplotlib(rng: np.random.Generator) -> None:
    poly = convex_hull(_feet((0.0, 0.1), (0.1, -0.1)))
    path = Path(poly)
    for p in rng.uniform(-0.3, 0.35, size=(200, 2)):
        assert point_in_polygon(p, poly) == bool(path.contains_point(p))
    for v in poly:  # vertices and edge midpoints are on the boundary: inside within tol
        assert point_in_polygon(v, poly)
    for v, w in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        assert point_in_polygon(0.5 * (v + w), poly)
        # 1 um outside the edge midpoint (outward normal of a CCW edge) is outside
        e = (w - v) / np.linalg.norm(w - v)
        assert not point_in_polygon(0.5 * (v + w) + 1e-6 * np.array([e[1], -e[0]]), poly)


def test_closest_point_vs_brute_force(rng: np.random.Generator) -> None:
    poly = convex_hull(_feet((0.0, 0.1), (0.1, -0.1)))
    spacing = 2e-4
    boundary = _dense_boundary(poly, spacing)
    for p in rng.uniform(-0.4, 0.45, size=(100, 2)):
        q = closest_point(p, poly)
        if point_in_polygon(p, poly):
            np.testing.assert_array_equal(q, p)
            continue
        near = boundary[np.argmin(np.linalg.norm(boundary - p, axis=1))]
        # q lies on the boundary and is the nearest boundary point: the best sample is within
        # spacing/2 of it and never nearer to p
        assert abs(polygon_margin(q, poly)) < 1e-12
        assert np.linalg.norm(near - q) <= spacing / 2 + 1e-6
        assert np.linalg.norm(p - q) <= np.linalg.norm(p - near) + 1e-15
        assert np.linalg.norm(p - q) == pytest.approx(-polygon_margin(p, poly), rel=1e-12)


def test_polygon_margin_accepts_clockwise_polygon(rng: np.random.Generator) -> None:
    """The module promise: every public polygon argument goes through normalize_polygon."""
    poly = convex_hull(_feet((0.0, 0.1), (0.1, -0.1)))
    points = rng.uniform(-0.3, 0.35, size=(50, 2))
    np.testing.assert_array_equal(polygon_margin(points, poly[::-1]), polygon_margin(points, poly))


@pytest.mark.parametrize(
    ("point", "polygon", "argument"),
    [
        pytest.param([float("nan"), 0.0], UNIT_SQUARE, "point", id="point-nan"),
        pytest.param([0.1, 0.2, 0.3], UNIT_SQUARE, "point", id="point-shape(3,)"),
        pytest.param([0.5, 0.5], UNIT_SQUARE[:2], "polygon", id="polygon-2-vertices"),
        pytest.param([0.5, 0.5], [[0, 0], [2, 0], [2, 2], [1, 0.5], [0, 2]], "polygon",
                     id="polygon-non-convex"),
    ],
)
def test_polygon_margin_bad_input(point: object, polygon: object, argument: str) -> None:
    """No NaN out of a public function: NaN in, a clear error out."""
    with pytest.raises(InvalidParameterError, match=f"^`{argument}` must be "):
        polygon_margin(point, polygon)


# --------------------------------------------------------------------------------------------
# pad_polygon
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [3, 4, 6, 8])
def test_pad_polygon_round_trip(k: int) -> None:
    ang = np.linspace(0.0, 2 * np.pi, k, endpoint=False)
    poly = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    padded, n = pad_polygon(poly)
    assert padded.shape == (MAX_VERTICES, 2)
    assert n == k
    np.testing.assert_array_equal(padded[:k], poly)
    np.testing.assert_array_equal(padded[k:], np.broadcast_to(poly[-1], (MAX_VERTICES - k, 2)))
    # the padding is repeated vertices only: normalising gives back the polygon
    np.testing.assert_array_equal(normalize_polygon(padded), poly)


def test_pad_polygon_limits() -> None:
    ang = np.linspace(0.0, 2 * np.pi, 9, endpoint=False)
    nine = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    with pytest.raises(InvalidPolygonError, match=r"^`polygon` must be at most 8 vertices"):
        pad_polygon(nine)
    padded, n = pad_polygon(nine, max_vertices=12)
    assert padded.shape == (12, 2) and n == 9
    with pytest.raises(InvalidPolygonError, match=r"at most 3 vertices"):
        pad_polygon(UNIT_SQUARE, max_vertices=3)


def test_padded_margins_of_many_polygons_vs_casadi(rng: np.random.Generator) -> None:
    """Per-point polygons (the metrics' path over a run): the NumPy form equals the symbolic
    margin of the controller system (cp_system.build_polygon_margin) evaluated point by point;
    the two round differently (multiply by 1/length vs divide), so 1e-15 m (a few ulp of
    0.1 m distances) is allowed."""
    from cpmodel.cp_system import build_polygon_margin
    from cpmodel.polygon import padded_margins

    polys = [convex_hull(_feet((0.0, 0.1), (0.1, -0.1), 0.2, -0.1)),
             rectangle((0.05, -0.1), FOOT_LENGTH, FOOT_WIDTH, 0.4),
             np.array([[0.0, 0.0], [0.3, 0.05], [0.1, 0.25]])]  # fmt: skip
    padded = [pad_polygon(p) for p in polys]
    verts = np.stack([v for v, _ in padded])
    nv = np.array([k for _, k in padded])
    index = rng.integers(0, len(polys), 400)
    points = rng.uniform(-0.3, 0.4, size=(400, 2))
    got = padded_margins(points, verts, nv, index)
    f = build_polygon_margin()
    want = np.array([float(f(p, verts[k].T, nv[k])) for p, k in zip(points, index, strict=True)])
    assert np.any(got > 0) and np.any(got < 0)  # both branches exercised
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    # and the single-polygon front end agrees with it
    for k, poly in enumerate(polys):
        sel = index == k
        np.testing.assert_array_equal(polygon_margin(points[sel], poly), got[sel])


def test_edge_table_reused_for_many_point_sets(rng: np.random.Generator) -> None:
    """One EdgeTable measures many point sets (a campaign's walks on one plan and time grid):
    each as the controller system's symbolic margin (cp_system.build_polygon_margin) point by
    point, to 1e-15 m as above, and a set measured again after others gives the same numbers
    (the table keeps nothing of a call); a wrong number of points is refused."""
    from cpmodel.cp_system import build_polygon_margin
    from cpmodel.polygon import EdgeTable

    polys = [convex_hull(_feet((0.0, 0.1), (0.1, -0.1), 0.2, -0.1)),
             rectangle((0.05, -0.1), FOOT_LENGTH, FOOT_WIDTH, 0.4)]  # fmt: skip
    padded = [pad_polygon(p) for p in polys]
    verts = np.stack([v for v, _ in padded])
    nv = np.array([k for _, k in padded])
    index = np.repeat([0, 1, 0], [100, 150, 50])  # runs of phases, as a walk's samples come
    table = EdgeTable(verts, nv, index)
    f = build_polygon_margin()
    sets = [rng.uniform(-0.3, 0.4, size=(300, 2)) for _ in range(3)]
    first = table.margins(sets[0])
    for points in sets:
        got = table.margins(points)
        assert np.any(got > 0) and np.any(got < 0)
        want = [float(f(q, verts[k].T, nv[k])) for q, k in zip(points, index, strict=True)]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(table.margins(sets[0]), first)
    with pytest.raises(InvalidParameterError, match="points"):
        table.margins(np.zeros((299, 2)))


def test_phase_margins_reuse_the_table_only_for_the_same_plan_and_times() -> None:
    from cpmodel.cp_system import build_polygon_margin
    from cpmodel.gait import default_gait
    from verification import metrics

    plan, other = default_gait(), default_gait(step_length=0.15)
    t = np.arange(0.0, plan.duration, 1e-3)
    first = metrics._edge_table(plan, t)
    assert metrics._edge_table(plan, t.copy()) is first  # equal times, same plan
    assert metrics._edge_table(plan, t + 1e-3) is not first  # other times
    assert metrics._edge_table(other, t) is not first  # another plan
    # the margins (through the cached tables) are the symbolic margin's, every 7th sample
    f = build_polygon_margin()
    zmp = plan.zmp_ideal[plan.phase_index(t)][:, :2] + 0.15 * np.c_[np.sin(7 * t), np.cos(5 * t)]
    for p in (plan, other):
        verts, nv = p.padded_polygons
        got = metrics.phase_polygon_margins(p, t, zmp)
        ph = p.phase_index(t)
        assert np.any(got > 0) and np.any(got < 0)
        for j in range(0, len(t), 7):
            assert abs(got[j] - float(f(zmp[j], verts[ph[j]].T, nv[ph[j]]))) <= 1e-15


def test_state_hull_loops_equal_the_unrolled_hull(rng: np.random.Generator) -> None:
    """The controller state's double-support polygon runs the wrap as generated loops
    (``cp_system._build_phase_polygon``: a mapaccum of wrapping steps, a map of result
    slots); it is the unrolled ``build_support_polygon`` bit for bit, and its ZMP margin is
    ``build_polygon_margin``'s, on every kind of configuration of the tests above."""
    from cpmodel.cp_system import _build_phase_polygon, build_polygon_margin, build_support_polygon

    looped = _build_phase_polygon(MAX_VERTICES, True)
    unrolled = build_support_polygon(MAX_VERTICES)
    margin = build_polygon_margin(MAX_VERTICES)
    for i in range(600):
        (left, right), length, width = _random_feet(rng, i % 6)
        zmp = 0.5 * (left[:2] + right[:2]) + rng.normal(0.0, 0.05, 2)
        out = np.asarray(looped(0, left, right, length, width, zmp)).ravel()
        verts, nv = unrolled(0, left, right, length, width)
        np.testing.assert_array_equal(out[: 2 * MAX_VERTICES],
                                      np.asarray(verts).ravel(order="F"))  # fmt: skip
        assert out[2 * MAX_VERTICES] == float(nv)
        assert out[2 * MAX_VERTICES + 1] == float(margin(zmp, verts, nv))


def test_looped_margin_equals_its_inlined_and_generated_forms(rng: np.random.Generator) -> None:
    """``build_polygon_margin`` is a generated loop over the edges (the double-support
    branch calls it); the single-support polygon and the step adjuster inline it into their
    SX. The forms agree with each other bit for bit (the generated C too), inside and
    outside, on random padded polygons of 3 to 8 vertices and on rectangles (the stance
    sole); that the margin is right is the NumPy comparisons' job above."""
    import casadi as ca

    from cpmodel.codegen import compile_function, have_compiler
    from cpmodel.cp_system import build_polygon_margin

    looped = build_polygon_margin(MAX_VERTICES)
    p, v, n = ca.SX.sym("p", 2), ca.SX.sym("v", 2, MAX_VERTICES), ca.SX.sym("n")
    inlined = ca.Function("inlined", [p, v, n], [looped(p, v, n)])
    assert inlined.class_name() == "SXFunction"
    polys = [rectangle(rng.normal(0, 0.2, 2), FOOT_LENGTH, FOOT_WIDTH, rng.uniform(-3, 3))
             for _ in range(50)]  # fmt: skip
    while len(polys) < 400:
        hull = convex_hull(rng.normal(size=(30, 2)) * rng.uniform(0.01, 2.0))
        if 3 <= len(hull) <= MAX_VERTICES:
            polys.append(hull)
    padded = [pad_polygon(q) for q in polys]
    V = np.hstack([np.asarray(q).T for q, _ in padded])
    N = np.array([[k for _, k in padded]], dtype=float)
    P = rng.normal(0.0, 0.3, (2, len(polys)))
    want = np.asarray(looped.map(len(polys))(P, V, N)).ravel()
    assert np.any(want > 0) and np.any(want < 0)
    np.testing.assert_array_equal(np.asarray(inlined.map(len(polys))(P, V, N)).ravel(), want)
    if have_compiler():
        compiled = compile_function(looped)
        np.testing.assert_array_equal(np.asarray(compiled.map(len(polys))(P, V, N)).ravel(),
                                      want)  # fmt: skip
