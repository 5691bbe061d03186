"""Tests of the tilting-avoidance projection (paper Sec. III-D, Fig. 9).

Two independent computations are compared throughout: the symbolic CasADi Function
(:func:`build_projection`, called plainly with ``casadi.DM`` and through
``BufferedFunction``) and the plain-Python reference (:func:`reference_project_zmp`).
Geometric properties (on the boundary, on the line, minimum angle) are checked against
brute-force sampling of the polygon boundary.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from cpmodel.cp_control import cp_control_law
from cpmodel.errors import InvalidParameterError, InvalidPolygonError
from cpmodel.fast import BufferedFunction
from cpmodel.polygon import (
    MAX_VERTICES,
    convex_hull,
    normalize_polygon,
    pad_polygon,
    polygon_margin,
    rectangle,
)
from cpmodel.projection import (
    ProjectionCase,
    build_projection,
    project_zmp,
    reference_project_zmp,
)

# Round-off of O(1 m) coordinates through a few dozen flops is ~1e-15 m; 1e-12 m is the
# projection's own boundary tolerance, so agreement and containment are checked to it.
TOL = 1e-12

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
TRIANGLE = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
FOOT_L, FOOT_W = 0.22, 0.12  # [m]
SINGLE_FOOT = rectangle([0.0, 0.10], FOOT_L, FOOT_W)
DOUBLE_SUPPORT = convex_hull(
    np.vstack([rectangle([0.0, 0.10], FOOT_L, FOOT_W), rectangle([0.0, -0.10], FOOT_L, FOOT_W)])
)
STAGGERED = convex_hull(
    np.vstack([rectangle([0.4, 0.10], FOOT_L, FOOT_W), rectangle([0.5, -0.10], FOOT_L, FOOT_W)])
)
OMEGA = 3.5  # [1/s]


def consistent_zmp(cp: list[float], cp_desired: list[float], dT: float = 0.05) -> np.ndarray:
    """p_d of eq. (12) for the given CP and target (so p_d lies on their line)."""
    return cp_control_law(np.array(cp), np.array(cp_desired), OMEGA, dT)


def boundary_samples(polygon: np.ndarray, per_edge: int = 2000) -> np.ndarray:
    """Dense samples of the polygon boundary, vertices included."""
    s = np.linspace(0.0, 1.0, per_edge, endpoint=False)[:, None]
    nxt = np.roll(polygon, -1, axis=0)
    return np.vstack([a + s * (b - a) for a, b in zip(polygon, nxt, strict=True)])


def ray_angle(points: np.ndarray, cp: np.ndarray, zmp_desired: np.ndarray, cp_desired):
    """Angle at the CP between (points - cp) and the line's ray towards p_d [rad]."""
    d = np.asarray(cp_desired, float) - cp
    if np.linalg.norm(d) <= 1e-12:
        d = zmp_desired - cp
    r = d / np.linalg.norm(d)
    if np.dot(r, zmp_desired - cp) < 0:
        r = -r
    w = np.atleast_2d(points) - cp
    return np.arctan2(np.abs(w[:, 0] * r[1] - w[:, 1] * r[0]), w @ r)


def line_distance(point: np.ndarray, cp: np.ndarray, cp_desired: np.ndarray) -> float:
    d = (cp_desired - cp) / np.linalg.norm(cp_desired - cp)
    w = point - cp
    return abs(w[0] * d[1] - w[1] * d[0])


def line_boundary_hits(polygon, cp, cp_desired, n=400001) -> np.ndarray:
    """Brute force: points of the line (sampled) that lie on the polygon boundary."""
    d = (cp_desired - cp) / np.linalg.norm(cp_desired - cp)
    t = np.linspace(-5.0, 5.0, n)
    pts = cp + t[:, None] * d
    m = polygon_margin(pts, polygon)
    inside = m >= 0
    change = np.flatnonzero(np.diff(inside.astype(int)) != 0)
    # a line that only touches a vertex never enters: add the vertices on the line
    touching = [v for v in polygon if line_distance(v, cp, cp_desired) <= TOL]
    return np.vstack([pts[change], *touching])


def symbolic(zmp_desired, cp, cp_desired, polygon) -> tuple[np.ndarray, int]:
    """Plain CasADi call of the symbolic Function with DM arguments."""
    poly = normalize_polygon(polygon)
    vertices, k = pad_polygon(poly)
    out = build_projection()(
        zmp_desired=ca.DM(zmp_desired),
        cp=ca.DM(cp),
        cp_desired=ca.DM(cp_desired),
        vertices=ca.DM(vertices.T),
        n_vertices=k,
    )
    return np.array(out["zmp"]).ravel(), round(float(out["case"]))


# ------------------------------------------------------------------------------------------
# the table of cases
# ------------------------------------------------------------------------------------------

# (polygon, zmp_desired, cp, cp_desired, expected zmp, expected case)
CASES = {
    "inside": (SQUARE, [0.5, 0.5], [0.4, 0.5], [0.3, 0.5], [0.5, 0.5], 1),
    "on-edge": (SQUARE, [1.0, 0.5], [0.8, 0.5], [0.6, 0.5], [1.0, 0.5], 1),
    "on-vertex": (SQUARE, [1.0, 1.0], [0.8, 0.8], [0.6, 0.6], [1.0, 1.0], 1),
    "line-cp-inside": (SQUARE, [2.0, 0.5], [0.5, 0.5], [0.4, 0.5], [1.0, 0.5], 2),
    # CP outside, p_d beyond the polygon: the far intersection is the closer one to p_d
    "line-far-end": (SQUARE, [3.0, 0.5], [-1.0, 0.5], [-1.5, 0.5], [1.0, 0.5], 2),
    # CP outside, p_d between CP and polygon: the near intersection is the closer one
    "line-near-end": (SQUARE, [-0.5, 0.5], [-1.0, 0.5], [-1.5, 0.5], [0.0, 0.5], 2),
    "line-diagonal-vertices": (SQUARE, [2.0, 2.0], [0.5, 0.5], [0.4, 0.4], [1.0, 1.0], 2),
    # the line only touches the square at the vertex (1, 1)
    "line-tangent-vertex": (SQUARE, [0.5, 1.5], [1.5, 0.5], [2.0, 0.0], [1.0, 1.0], 2),
    "line-collinear-edge": (SQUARE, [-1.0, 0.0], [1.5, 0.0], [2.0, 0.0], [0.0, 0.0], 2),
    "angle-misses": (SQUARE, [0.5, 2.0], [1.0, 2.5], [1.5, 3.0], [0.0, 1.0], 3),
    # the edge (0,1)-(1,1) points at the CP: tie in angle, the vertex closer to p_d wins
    "angle-tie-edge-at-cp": (SQUARE, [2.6, 1.8], [2.0, 1.0], [1.7, 0.6], [1.0, 1.0], 3),
    # xi_d == xi: the line direction is p_d - xi (inconsistent inputs)
    "degenerate-line-hits": (SQUARE, [2.0, 0.5], [0.5, 0.5], [0.5, 0.5], [1.0, 0.5], 2),
    "degenerate-line-misses": (SQUARE, [3.0, 2.0], [2.0, 2.0], [2.0, 2.0], [1.0, 0.0], 3),
    # xi_d == xi == p_d outside: Euclidean closest point, reported as case 3
    "degenerate-point-edge": (SQUARE, [2.0, 0.5], [2.0, 0.5], [2.0, 0.5], [1.0, 0.5], 3),
    "degenerate-point-vertex": (SQUARE, [2.0, 2.0], [2.0, 2.0], [2.0, 2.0], [1.0, 1.0], 3),
    "double-support-forward": (
        DOUBLE_SUPPORT,
        consistent_zmp([0.05, 0.0], [0.0, 0.0]),
        [0.05, 0.0],
        [0.0, 0.0],
        [0.11, 0.0],
        2,
    ),
    "double-support-inside": (
        DOUBLE_SUPPORT,
        consistent_zmp([0.0, 0.001], [0.0, 0.0], dT=0.5),
        [0.0, 0.001],
        [0.0, 0.0],
        consistent_zmp([0.0, 0.001], [0.0, 0.0], dT=0.5),
        1,
    ),
    # slanted hull edge (0.61, -0.04)-(0.51, 0.16) crosses y = 0 at x = 0.59
    "staggered-slanted-edge": (
        STAGGERED,
        consistent_zmp([0.45, 0.0], [0.40, 0.0]),
        [0.45, 0.0],
        [0.40, 0.0],
        [0.59, 0.0],
        2,
    ),
    "staggered-angle": (
        STAGGERED,
        consistent_zmp([0.8, 0.3], [0.9, 0.3]),
        [0.8, 0.3],
        [0.9, 0.3],
        [0.29, 0.16],
        3,
    ),
    "single-foot": (
        SINGLE_FOOT,
        consistent_zmp([0.0, 0.10], [-0.03, 0.10]),
        [0.0, 0.10],
        [-0.03, 0.10],
        [0.11, 0.10],
        2,
    ),
    "single-foot-lateral-angle": (
        SINGLE_FOOT,
        consistent_zmp([0.0, -0.2], [0.05, -0.2]),
        [0.0, -0.2],
        [0.05, -0.2],
        [-0.11, 0.04],
        3,
    ),
    "triangle-hypotenuse": (TRIANGLE, [1.0, 1.0], [0.2, 0.2], [0.1, 0.1], [0.5, 0.5], 2),
}
CASE_IDS = list(CASES)


@pytest.mark.parametrize("name", CASE_IDS)
def test_table_expected_point_and_case(name: str) -> None:
    polygon, p_d, cp, cp_d, expected, case = CASES[name]
    zmp, got_case = project_zmp(p_d, cp, cp_d, polygon)
    # hand-computed expectations are exact decimals; round-off ~1e-16 m
    np.testing.assert_allclose(zmp, expected, atol=TOL, rtol=0)
    assert got_case == ProjectionCase(case)
    assert isinstance(got_case, ProjectionCase)


@pytest.mark.parametrize("name", CASE_IDS)
def test_table_three_implementations_agree(name: str) -> None:
    polygon, p_d, cp, cp_d, _, _ = CASES[name]
    buffered, case_b = project_zmp(p_d, cp, cp_d, polygon)
    sym, case_s = symbolic(p_d, cp, cp_d, polygon)
    ref, case_r = reference_project_zmp(p_d, cp, cp_d, polygon)
    # same double arithmetic in buffer and plain call: agree to round-off
    np.testing.assert_allclose(buffered, sym, atol=TOL, rtol=0)
    np.testing.assert_allclose(buffered, ref, atol=TOL, rtol=0)
    assert int(case_b) == case_s == case_r


@pytest.mark.parametrize("name", CASE_IDS)
def test_table_clockwise_input_same_result(name: str) -> None:
    polygon, p_d, cp, cp_d, _, _ = CASES[name]
    ccw = project_zmp(p_d, cp, cp_d, polygon)
    cw = project_zmp(p_d, cp, cp_d, polygon[::-1])
    # normalisation reverses the order; vertex order (start vertex) may differ: round-off
    np.testing.assert_allclose(cw[0], ccw[0], atol=TOL, rtol=0)
    assert cw[1] == ccw[1]


@pytest.mark.parametrize("name", [n for n in CASE_IDS if CASES[n][5] == 1])
def test_case1_unchanged(name: str) -> None:
    polygon, p_d, cp, cp_d, _, _ = CASES[name]
    zmp, _ = project_zmp(p_d, cp, cp_d, polygon)
    # inside or on the boundary: p_p is p_d itself, bit for bit
    np.testing.assert_array_equal(zmp, np.asarray(p_d, float))


@pytest.mark.parametrize(
    "name", [n for n in CASE_IDS if CASES[n][5] == 2 and not n.startswith("degenerate")]
)
def test_case2_on_boundary_on_line_closest(name: str) -> None:
    polygon, p_d, cp, cp_d, _, _ = CASES[name]
    p_d, cp, cp_d = (np.asarray(v, float) for v in (p_d, cp, cp_d))
    zmp, _ = project_zmp(p_d, cp, cp_d, polygon)
    poly = normalize_polygon(polygon)
    assert abs(polygon_margin(zmp, poly)) <= TOL  # on the boundary
    assert line_distance(zmp, cp, cp_d) <= TOL  # on the line through xi and xi_d
    # brute force: boundary crossings of the sampled line (step 2.5e-5 m)
    hits = line_boundary_hits(poly, cp, cp_d)
    dist = np.linalg.norm(hits - p_d, axis=1)
    # sampling step 2.5e-5 m bounds how well the sampled crossings locate the true ones
    assert np.linalg.norm(zmp - p_d) <= dist.min() + 5e-5
    assert np.linalg.norm(hits[np.argmin(dist)] - zmp) <= 5e-5


@pytest.mark.parametrize("name", [n for n in CASE_IDS if CASES[n][5] == 3])
def test_case3_minimum_angle_brute_force(name: str) -> None:
    polygon, p_d, cp, cp_d, _, _ = CASES[name]
    p_d, cp, cp_d = (np.asarray(v, float) for v in (p_d, cp, cp_d))
    zmp, _ = project_zmp(p_d, cp, cp_d, polygon)
    poly = normalize_polygon(polygon)
    assert abs(polygon_margin(zmp, poly)) <= TOL  # on the boundary
    if np.allclose(p_d, cp) and np.allclose(cp_d, cp):
        # no line: Euclidean closest point (samples are 0.5 mm apart at most)
        samples = boundary_samples(poly)
        assert np.linalg.norm(zmp - p_d) <= np.linalg.norm(samples - p_d, axis=1).min() + 1e-15
        return
    alpha_min = ray_angle(boundary_samples(poly), cp, p_d, cp_d).min()
    # the vertex is among the samples, so no sample may beat it beyond round-off
    assert ray_angle(zmp, cp, p_d, cp_d)[0] <= alpha_min + 1e-12
    # ... and it is a vertex
    assert np.min(np.linalg.norm(poly - zmp, axis=1)) <= TOL


# ------------------------------------------------------------------------------------------
# padding and masking
# ------------------------------------------------------------------------------------------


def regular_polygon(k: int, radius: float = 0.2, center=(0.3, -0.1)) -> np.ndarray:
    ang = 2 * np.pi * np.arange(k) / k + 0.1
    return np.column_stack([np.cos(ang), np.sin(ang)]) * radius + np.asarray(center)


PAD_QUERIES = {
    "inside": ([0.3, -0.1], [0.29, -0.1], [0.28, -0.1]),
    "line": ([0.9, 0.1], [0.35, -0.05], [0.3, -0.08]),
    "angle": ([-0.2, 0.6], [0.1, 0.5], [0.3, 0.45]),
    "degenerate": ([0.9, 0.3], [0.9, 0.3], [0.9, 0.3]),
}


@pytest.mark.parametrize("query", list(PAD_QUERIES))
@pytest.mark.parametrize("k", range(3, MAX_VERTICES + 1), ids=lambda k: f"n{k}")
def test_padded_equals_unpadded(k: int, query: str) -> None:
    poly = regular_polygon(k)
    p_d, cp, cp_d = (np.array(v) for v in PAD_QUERIES[query])
    exact = BufferedFunction(build_projection(k))(p_d, cp, cp_d, poly.T, float(k))
    padded_v, n = pad_polygon(poly)
    padded = BufferedFunction(build_projection())(p_d, cp, cp_d, padded_v.T, float(n))
    garbage_v = padded_v.copy()
    garbage_v[k:] = [[50.0, -70.0]]  # arbitrary finite padding must be masked as well
    garbage = BufferedFunction(build_projection())(p_d, cp, cp_d, garbage_v.T, float(n))
    # masked edges contribute exact zeros / exact selections: identical up to round-off
    for other in (padded, garbage):
        np.testing.assert_allclose(other[0], exact[0], atol=1e-15, rtol=0)
        assert other[1][0] == exact[1][0]
    ref, case = reference_project_zmp(p_d, cp, cp_d, poly)
    np.testing.assert_allclose(exact[0], ref, atol=TOL, rtol=0)
    assert exact[1][0] == case


# ------------------------------------------------------------------------------------------
# seeded random comparison
# ------------------------------------------------------------------------------------------


def random_convex_polygon(rng: np.random.Generator) -> np.ndarray:
    """A random convex polygon with 3..8 vertices (points on a random ellipse), ~0.1-0.5 m."""
    k = int(rng.integers(3, MAX_VERTICES + 1))
    while True:
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        gaps = np.diff(np.append(ang, ang[0] + 2 * np.pi))
        if gaps.min() > 0.15 and gaps.max() < np.pi - 0.05:
            break
    ax, ay = rng.uniform(0.05, 0.3, 2)
    rot = rng.uniform(0, np.pi)
    c, s = np.cos(rot), np.sin(rot)
    pts = np.column_stack([ax * np.cos(ang), ay * np.sin(ang)]) @ np.array([[c, s], [-s, c]])
    return pts + rng.uniform(-0.3, 0.3, 2)


@pytest.fixture(scope="module")
def random_results() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(20110925)
    f = build_projection()
    buf = BufferedFunction(f)
    out: dict[str, list] = {k: [] for k in ("buf", "sym", "ref", "cb", "cs", "cr", "margin")}
    out["inputs"] = []
    for _ in range(2000):
        poly = normalize_polygon(random_convex_polygon(rng))
        # CP around the polygon, target nearby: all three cases occur often
        cp = poly.mean(axis=0) + rng.uniform(-0.4, 0.4, 2)
        cp_d = cp + rng.uniform(-0.1, 0.1, 2)
        dT = rng.uniform(0.01, 1.0)
        p_d = cp_control_law(cp, cp_d, OMEGA, dT)  # eq. (12): consistent inputs
        vertices, k = pad_polygon(poly)
        zb, cb = buf(p_d, cp, cp_d, vertices.T, float(k))
        res = f(ca.DM(p_d), ca.DM(cp), ca.DM(cp_d), ca.DM(vertices.T), k)
        zr, cr = reference_project_zmp(p_d, cp, cp_d, poly)
        out["buf"].append(zb)
        out["sym"].append(np.array(res[0]).ravel())
        out["ref"].append(zr)
        out["cb"].append(cb[0])
        out["cs"].append(float(res[1]))
        out["cr"].append(cr)
        out["margin"].append(polygon_margin(zb, poly))
        out["inputs"].append((poly, p_d, cp, cp_d))
    return {k: (v if k == "inputs" else np.array(v)) for k, v in out.items()}


def test_random_all_cases_exercised(random_results) -> None:
    counts = {c: int(np.sum(random_results["cb"] == c)) for c in (1, 2, 3)}
    # the sampling must really exercise every case (otherwise the comparisons prove little)
    assert all(n >= 100 for n in counts.values()), counts


def test_random_symbolic_buffer_reference_agree(random_results) -> None:
    r = random_results
    # buffer vs plain call: identical SX evaluation, round-off only
    np.testing.assert_allclose(r["buf"], r["sym"], atol=TOL, rtol=0)
    np.testing.assert_array_equal(r["cb"], r["cs"])
    # independent reference (segment intersection / direction angles): agree to 1e-12 m
    np.testing.assert_allclose(r["buf"], r["ref"], atol=TOL, rtol=0)
    np.testing.assert_array_equal(r["cb"], r["cr"])


def test_random_result_in_polygon_and_finite(random_results) -> None:
    assert np.all(np.isfinite(random_results["buf"]))
    # the projected ZMP is in the polygon up to the projection's 1e-12 m tolerance
    assert random_results["margin"].min() >= -TOL


def test_random_case3_is_minimum_angle_vertex(random_results) -> None:
    r = random_results
    idx = np.flatnonzero(r["cb"] == 3)[:200]
    for i in idx:
        poly, p_d, cp, cp_d = r["inputs"][i]
        zmp = r["buf"][i]
        alpha_min = ray_angle(boundary_samples(poly, 200), cp, p_d, cp_d).min()
        # vertices are among the samples: nothing sampled may beat the result (round-off)
        assert ray_angle(zmp, cp, p_d, cp_d)[0] <= alpha_min + 1e-12
        assert np.min(np.linalg.norm(poly - zmp, axis=1)) <= TOL


def test_random_case2_on_line_and_boundary(random_results) -> None:
    r = random_results
    for i in np.flatnonzero(r["cb"] == 2):
        poly, p_d, cp, cp_d = r["inputs"][i]
        zmp = r["buf"][i]
        # on the boundary and on the line through xi, xi_d (p_d is on it too, eq. 12)
        assert abs(r["margin"][i]) <= TOL
        assert line_distance(zmp, cp, cp_d) <= TOL
        # p_p is the chord end facing p_d: stepping from it towards p_d leaves the polygon
        # (by convexity the chord is one interval, so no closer intersection exists)
        step = p_d - zmp
        if np.linalg.norm(step) > 1e-9:
            probe = zmp + 1e-7 * step / np.linalg.norm(step)
            assert polygon_margin(probe, poly) < 0.0


# ------------------------------------------------------------------------------------------
# the symbolic Function itself
# ------------------------------------------------------------------------------------------


def test_function_signature() -> None:
    f = build_projection()
    assert f.name() == "project_zmp"
    assert f.name_in() == ["zmp_desired", "cp", "cp_desired", "vertices", "n_vertices"]
    assert f.name_out() == ["zmp", "case"]
    assert (f.size1_in(3), f.size2_in(3)) == (2, MAX_VERTICES)
    assert f.is_a("SXFunction")
    assert build_projection() is f  # cached
    # a regression guard: the closed loop evaluates this every 1 ms
    assert f.n_instructions() < 1500


def test_function_maps_over_time() -> None:
    f = build_projection()
    n = 5
    rng = np.random.default_rng(7)
    vertices, k = pad_polygon(DOUBLE_SUPPORT)
    cp = rng.uniform(-0.3, 0.3, (2, n))
    cp_d = rng.uniform(-0.3, 0.3, (2, n))
    p_d = cp_control_law(cp.T, cp_d.T, OMEGA, 0.05).T
    mapped = f.map(n)(p_d, cp, cp_d, np.tile(vertices.T, (1, n)), np.full((1, n), k))
    for i in range(n):
        single = f(p_d[:, i], cp[:, i], cp_d[:, i], vertices.T, k)
        # same expression graph evaluated column by column
        np.testing.assert_allclose(np.array(mapped[0])[:, i], np.array(single[0]).ravel(), atol=0)
        assert float(mapped[1][i]) == float(single[1])


EXTREME = {
    "huge-zmp": ([1e6, -3e5], [0.5, 0.5], [0.4, 0.5]),
    "cp-on-vertex": ([-1.0, -1.0], [0.0, 0.0], [0.1, 0.1]),
    "cp-on-edge-parallel": ([-3.0, 1.0], [0.5, 1.0], [1.5, 1.0]),
    "all-equal-outside": ([5.0, 5.0], [5.0, 5.0], [5.0, 5.0]),
    "all-equal-inside": ([0.5, 0.5], [0.5, 0.5], [0.5, 0.5]),
    "tiny-line": ([3.0, 0.5], [2.0, 0.5], [2.0 + 1e-13, 0.5]),
}


@pytest.mark.parametrize("name", list(EXTREME))
def test_extreme_inputs_finite_and_in_polygon(name: str) -> None:
    p_d, cp, cp_d = EXTREME[name]
    zmp, case = project_zmp(p_d, cp, cp_d, SQUARE)
    ref, case_r = reference_project_zmp(p_d, cp, cp_d, SQUARE)
    assert np.all(np.isfinite(zmp))
    assert polygon_margin(zmp, SQUARE) >= -TOL
    # relative round-off for |p_d| up to 1e6 m
    np.testing.assert_allclose(zmp, ref, atol=TOL * max(1.0, np.abs(p_d).max()), rtol=0)
    assert int(case) == case_r


# ------------------------------------------------------------------------------------------
# bad input
# ------------------------------------------------------------------------------------------

GOOD = ([0.5, 0.5], [0.4, 0.5], [0.3, 0.5], SQUARE)
BAD = {
    "two-vertices": (3, [[0.0, 0.0], [1.0, 0.0]], InvalidPolygonError, "`polygon`"),
    "arrow-nonconvex": (
        3,
        [[0.0, 0.0], [2.0, 1.0], [0.0, 2.0], [0.5, 1.0]],
        InvalidPolygonError,
        "`polygon` must be a convex polygon",
    ),
    "collinear-zero-area": (
        3,
        [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]],
        InvalidPolygonError,
        "`polygon` must be a polygon with non-zero area",
    ),
    "nan-polygon": (
        3,
        [[0.0, 0.0], [1.0, np.nan], [0.0, 1.0]],
        InvalidPolygonError,
        "`polygon` must be finite",
    ),
    "polygon-3-columns": (3, np.zeros((4, 3)), InvalidPolygonError, "`polygon`"),
    "nine-vertices": (
        3,
        regular_polygon(9),
        InvalidPolygonError,
        "`polygon` .*at most MAX_VERTICES = 8",
    ),
    "nan-zmp": (0, [np.nan, 0.0], InvalidParameterError, "`zmp_desired` must be finite"),
    "inf-cp": (1, [np.inf, 0.0], InvalidParameterError, "`cp` must be finite"),
    "cp-desired-3d": (2, [0.0, 0.0, 0.0], InvalidParameterError, "`cp_desired`"),
    "zmp-two-points": (0, [[0.0, 0.0], [1.0, 1.0]], InvalidParameterError, "`zmp_desired`"),
    "cp-string": (1, "abc", InvalidParameterError, "`cp`"),
}


@pytest.mark.parametrize("func", [project_zmp, reference_project_zmp], ids=["buffer", "ref"])
@pytest.mark.parametrize("name", list(BAD))
def test_bad_input(func, name: str) -> None:
    index, value, error, match = BAD[name]
    args = list(GOOD)
    args[index] = value
    with pytest.raises(error, match=match):
        func(*args)


@pytest.mark.parametrize("value", [2, 0, 3.0, True])
def test_bad_max_vertices(value) -> None:
    with pytest.raises(InvalidParameterError, match="`max_vertices`"):
        build_projection(value)


def test_consistent_inputs_put_zmp_on_line() -> None:
    # sanity of the premise of case 2 (eq. 12): p_d - xi = (xi_d - xi) / (1 - b)
    cp, cp_d = np.array([0.1, 0.2]), np.array([0.3, -0.1])
    for dT in (0.01, 0.1, 1.0):
        p_d = consistent_zmp(list(cp), list(cp_d), dT)
        b = math.exp(OMEGA * dT)
        # closed form vs. the CasADi law, round-off relative to the gain b/(b-1) <= 30
        np.testing.assert_allclose(p_d - cp, (cp_d - cp) / (1 - b), atol=1e-14, rtol=0)
