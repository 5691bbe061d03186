r"""Tests of :mod:`cpmodel.gait`: the benchmark plan, its end-of-step CPs and its references.

Each property is checked against a second, independent computation written here:

* footholds and support polygons against the plan's rules restated in the test (literal
  values for the DESIGN.md defaults) and :class:`scipy.spatial.ConvexHull`;
* the end-of-step CPs of both methods ("offset", "recursion"): the ideal ZMP of every phase
  moves the CP from ``cp_start`` to ``cp_end`` in the phase duration, verified by
  ``solve_ivp`` of :math:`\dot\xi = \omega(\xi - p)` (9) and by
  :func:`cpmodel.lip.cp_solution` (13);
* the ZMP margin against brute-force point-to-segment distances;
* the whole plan against a ``solve_ivp`` simulation of the ideal LIP (2) driven by the
  plan's piecewise-constant ideal ZMP;
* ``cp_reference`` / ``controller_targets`` against eq. (13) and the CPS schedule written in
  NumPy; swing trajectories against finite differences.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial import ConvexHull

from cpmodel.cp_control import ControlMode, CptReference, cp_control_law
from cpmodel.errors import InvalidParameterError, InvalidPlanError
from cpmodel.gait import TIME_EPS, GaitParameters, GaitPlan, Support, default_gait
from cpmodel.lip import cp_solution
from cpmodel.polygon import MAX_VERTICES

#: solve_ivp settings: DOP853 at rtol 1e-13 is close to the double-precision floor
IVP = {"method": "DOP853", "rtol": 1e-13, "atol": 1e-16}

#: plans exercised by the parametrised tests (readable ids)
PLANS = {
    "default-offset": {},
    "default-recursion": {"eos_method": "recursion"},
    "left-first": {"first_swing": "left"},
    "backwards-offset": {"step_length": -0.10},
    "backwards-recursion": {"step_length": -0.10, "eos_method": "recursion"},
    "n0": {"n_steps": 0},
    "n1-offset": {"n_steps": 1},
    "n1-recursion": {"n_steps": 1, "eos_method": "recursion"},
    "n7-recursion-anchor": {
        "n_steps": 7,
        "eos_method": "recursion",
        "zmp_anchor_offset": (0.02, 0.01),
    },
    "offset-custom": {"cp_offset": (0.02, -0.005), "step_length": 0.15},
}


@pytest.fixture(scope="module")
def plans() -> dict[str, GaitPlan]:
    return {name: default_gait(**kw) for name, kw in PLANS.items()}


# --------------------------------------------------------------------------------------------
# independent restatements of the plan's rules
# --------------------------------------------------------------------------------------------


def _expected_feet(p: GaitParameters) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[str]]:
    """Feet (left, right) before step 1, after step 1, ..., after step n, and stance sides.

    DESIGN.md: start at rest with the feet at y = +-w/2, x = 0; step j puts the swing foot at
    x = j L on its own side; the feet alternate, ``first_swing`` swings first.
    """
    half = p.step_width / 2
    left, right = np.array([0.0, half]), np.array([0.0, -half])
    feet = [(left, right)]
    stance = []
    for j in range(1, p.n_steps + 1):
        swing = p.first_swing if j % 2 == 1 else {"right": "left", "left": "right"}[p.first_swing]
        if swing == "right":
            right = np.array([j * p.step_length, -half])
            stance.append("left")
        else:
            left = np.array([j * p.step_length, half])
            stance.append("right")
        feet.append((left, right))
    return feet, stance


def _stance_ankle(p: GaitParameters, j: int) -> tuple[np.ndarray, float]:
    """Stance ankle of step j (1-based) and the sign of its inward (towards the centre) y."""
    feet, stance = _expected_feet(p)
    lf, rf = feet[j - 1]
    return (lf, -1.0) if stance[j - 1] == "left" else (rf, 1.0)


def _corners(center: np.ndarray, p: GaitParameters) -> np.ndarray:
    hx, hy = p.foot_length / 2, p.foot_width / 2
    return center + np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])


def _segment_distance(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Euclidean distance of point q to segment [a, b] (brute force, clamped projection)."""
    e = b - a
    s = min(max(float(np.dot(q - a, e) / np.dot(e, e)), 0.0), 1.0)
    return float(np.hypot(*(q - (a + s * e))))


def _brute_margin(q: np.ndarray, polygon: np.ndarray) -> float:
    """Signed margin: + distance to the boundary inside, - distance outside.

    Inside a convex polygon the distance to the boundary is the smallest distance to an edge
    segment; the sign comes from the same-side test of all edges (either orientation).
    """
    k = len(polygon)
    d = min(_segment_distance(q, polygon[i], polygon[(i + 1) % k]) for i in range(k))
    crosses = [
        (polygon[(i + 1) % k][0] - polygon[i][0]) * (q[1] - polygon[i][1])
        - (polygon[(i + 1) % k][1] - polygon[i][1]) * (q[0] - polygon[i][0])
        for i in range(k)
    ]
    inside = all(c >= 0 for c in crosses) or all(c <= 0 for c in crosses)
    return d if inside else -d


def _same_vertex_set(a: np.ndarray, b: np.ndarray, atol: float = 1e-15) -> bool:
    if a.shape != b.shape:
        return False
    key = lambda v: np.lexsort((v[:, 1], v[:, 0]))  # noqa: E731
    return bool(np.allclose(a[key(a)], b[key(b)], rtol=0, atol=atol))


# --------------------------------------------------------------------------------------------
# parameters and footholds
# --------------------------------------------------------------------------------------------


def test_default_parameters_are_the_design_benchmark() -> None:
    p = GaitParameters()
    assert (p.n_steps, p.step_length, p.step_time, p.step_width) == (5, 0.10, 0.8, 0.20)
    assert (p.foot_length, p.foot_width, p.com_height, p.gravity) == (0.22, 0.12, 0.80, 9.81)
    assert (p.dT, p.dT_min) == (0.05, 0.05)
    assert (p.initial_ds_time, p.final_ds_time) == (0.8, 2.0)
    assert p.first_swing == "right"
    assert p.omega == pytest.approx(math.sqrt(9.81 / 0.80), rel=1e-15)
    assert default_gait().params == p


def test_default_footholds_literal() -> None:
    """DESIGN.md benchmark: right foot swings first, 5 steps of 0.10 m, rest at (0.45, 0)."""
    plan = default_gait()
    expected = [
        (Support.LEFT, (0.0, 0.1)),
        (Support.RIGHT, (0.0, -0.1)),
        (Support.RIGHT, (0.1, -0.1)),
        (Support.LEFT, (0.2, 0.1)),
        (Support.RIGHT, (0.3, -0.1)),
        (Support.LEFT, (0.4, 0.1)),
        (Support.RIGHT, (0.5, -0.1)),
    ]
    got = plan.footholds
    assert [side for side, _ in got] == [side for side, _ in expected]
    for (_, pos), (_, want) in zip(got, expected, strict=True):
        np.testing.assert_allclose(pos[:2], want, rtol=0, atol=1e-15)  # exact multiples of 0.1
        assert pos[2] == 0.0  # straight plan: yaw 0
    np.testing.assert_allclose(plan.com_start, [0.0, 0.0], rtol=0, atol=0)
    np.testing.assert_allclose(plan.rest_point, [0.45, 0.0], rtol=0, atol=1e-15)
    assert [ph.support for ph in plan.phases] == [
        Support.DOUBLE, Support.LEFT, Support.RIGHT, Support.LEFT, Support.RIGHT, Support.LEFT,
        Support.DOUBLE,
    ]  # fmt: skip
    assert plan.duration == pytest.approx(0.8 + 5 * 0.8 + 2.0, abs=1e-12)
    assert plan.walk_end == pytest.approx(0.8 + 5 * 0.8, abs=1e-12)


@pytest.mark.parametrize("name", list(PLANS))
def test_footholds_alternate_and_phases_are_consistent(name: str, plans) -> None:
    plan = plans[name]
    p = plan.params
    feet, stance = _expected_feet(p)
    n = p.n_steps
    assert plan.n_phases == n + 2
    np.testing.assert_allclose(plan.com_start, 0.5 * (feet[0][0] + feet[0][1]), atol=1e-15)
    np.testing.assert_allclose(plan.rest_point, 0.5 * (feet[-1][0] + feet[-1][1]), atol=1e-15)
    t = 0.0
    for ph in plan.phases:
        i = ph.index
        assert ph.t_start == pytest.approx(t, abs=1e-12)
        if i == 0:
            assert ph.support == Support.DOUBLE and ph.duration == p.initial_ds_time
            before, after = feet[0], feet[0]
        elif i <= n:
            side = Support.LEFT if stance[i - 1] == "left" else Support.RIGHT
            assert ph.support == side and ph.duration == p.step_time
            before, after = feet[i - 1], feet[i]
        else:
            assert ph.support == Support.DOUBLE and ph.duration == p.final_ds_time
            before, after = feet[n], feet[n]
        for got, want in (
            (ph.foot_left_start, before[0]),
            (ph.foot_right_start, before[1]),
            (ph.foot_left_end, after[0]),
            (ph.foot_right_end, after[1]),
        ):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
        t += ph.duration
    # alternation: consecutive single-support phases stand on different feet
    singles = [ph.support for ph in plan.phases[1:-1]]
    assert all(a != b for a, b in itertools.pairwise(singles))
    if n:
        first_stance = Support.LEFT if p.first_swing == "right" else Support.RIGHT
        assert singles[0] == first_stance
    # landings listed by footholds(): one per step, at x = j L
    landings = plan.footholds[2:]
    assert len(landings) == n
    for j, (_, pos) in enumerate(landings, start=1):
        assert pos[0] == pytest.approx(j * p.step_length, abs=1e-15)


def test_walking_backwards_mirrors_forwards_in_x() -> None:
    """Negative step_length: footholds at x = -j L; recursion plan mirrors the forward one."""
    fwd = default_gait(eos_method="recursion")
    bwd = default_gait(eos_method="recursion", step_length=-0.10)
    mirror = np.array([-1.0, 1.0])
    np.testing.assert_allclose(bwd.rest_point, fwd.rest_point * mirror, atol=1e-15)
    # recursion with a zero anchor offset is symmetric under x -> -x (anchors are the ankles)
    np.testing.assert_allclose(bwd.cp_eos, fwd.cp_eos * mirror, rtol=0, atol=1e-15)
    np.testing.assert_allclose(bwd.zmp_ideal, fwd.zmp_ideal * mirror, rtol=0, atol=1e-15)
    assert bwd.zmp_margin == pytest.approx(fwd.zmp_margin, abs=1e-15)
    assert bwd.zmp_margin > 0


# --------------------------------------------------------------------------------------------
# support polygons and margin
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(PLANS))
def test_support_polygons(name: str, plans) -> None:
    """Foot rectangle in single support, convex hull of both feet in double support (CCW)."""
    plan = plans[name]
    p = plan.params
    for ph in plan.phases:
        poly = ph.polygon
        x, y = poly[:, 0], poly[:, 1]
        area = 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        assert area > 0  # counter-clockwise
        if ph.support == Support.DOUBLE:
            pts = np.vstack([_corners(ph.foot_left_start, p), _corners(ph.foot_right_start, p)])
            hull = ConvexHull(pts)
            assert _same_vertex_set(poly, pts[hull.vertices])
            assert area == pytest.approx(hull.volume, rel=1e-12)  # 2-D "volume" is the area
            assert 4 <= len(poly) <= MAX_VERTICES
        else:
            ankle = ph.foot_left_start if ph.support == Support.LEFT else ph.foot_right_start
            assert _same_vertex_set(poly, _corners(ankle, p))
            assert area == pytest.approx(p.foot_length * p.foot_width, rel=1e-12)


@pytest.mark.parametrize("name", list(PLANS))
def test_margin_equals_brute_force_and_is_positive(name: str, plans) -> None:
    plan = plans[name]
    brute = [_brute_margin(ph.zmp, ph.polygon) for ph in plan.phases]
    for ph, b in zip(plan.phases, brute, strict=True):
        # two round-off-level computations of a distance of ~0.05 m
        assert ph.zmp_margin == pytest.approx(b, abs=1e-14)
    assert plan.zmp_margin == pytest.approx(min(brute), abs=1e-14)
    assert plan.zmp_margin > 0  # both methods keep the ideal ZMP inside


def test_default_margins_value() -> None:
    """Recursion with zero anchor offset puts the ZMP at the ankle: margin = foot_width / 2."""
    rec = default_gait(eos_method="recursion")
    ss = [ph.zmp_margin for ph in rec.phases[1:-1]]
    np.testing.assert_allclose(ss, 0.06, rtol=0, atol=1e-12)
    assert rec.zmp_margin == pytest.approx(0.06, abs=1e-12)
    off = default_gait()
    assert 0.0 < off.zmp_margin < 0.06


@pytest.mark.parametrize(
    "overrides",
    [
        pytest.param({"cp_offset": (0.3, 0.0)}, id="huge-forward-offset"),
        pytest.param({"cp_offset": (0.0, 0.25)}, id="huge-inward-offset"),
        pytest.param(
            {"eos_method": "recursion", "zmp_anchor_offset": (0.2, 0.0)}, id="anchor-off-foot"
        ),
    ],
)
def test_infeasible_plan_raises_unless_not_required(overrides: dict) -> None:
    with pytest.raises(InvalidPlanError, match="ideal ZMP") as info:
        default_gait(**overrides)
    assert isinstance(info.value, ValueError)
    plan = GaitPlan.from_parameters(GaitParameters(**overrides), require_feasible=False)
    worst = min(_brute_margin(ph.zmp, ph.polygon) for ph in plan.phases)
    assert worst < 0
    assert plan.zmp_margin == pytest.approx(worst, abs=1e-14)


# --------------------------------------------------------------------------------------------
# end-of-step CPs
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "overrides",
    [
        pytest.param({}, id="default"),
        pytest.param({"cp_offset": (0.02, -0.005)}, id="custom-offset"),
        pytest.param({"first_swing": "left"}, id="left-first"),
        pytest.param({"step_length": -0.1}, id="backwards"),
        pytest.param({"n_steps": 7}, id="n7"),
    ],
)
def test_offset_eos_is_next_stance_ankle_plus_offset(overrides: dict) -> None:
    """III-B: xi_eos of phase i = stance ankle of step i+1 + (forward, inward) offset."""
    plan = default_gait(**overrides)
    p = plan.params
    fwd, inw = p.cp_offset
    n = p.n_steps
    for i in range(n):
        ankle, inward = _stance_ankle(p, i + 1)
        want = ankle + np.array([fwd, inward * inw])
        np.testing.assert_allclose(plan.phases[i].cp_end, want, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(plan.phases[n].cp_end, plan.rest_point)


@pytest.mark.parametrize("anchor", [(0.0, 0.0), (0.02, 0.01), (-0.015, -0.02)])
@pytest.mark.parametrize("first_swing", ["right", "left"])
def test_recursion_ideal_zmp_sits_at_anchor(anchor: tuple, first_swing: str) -> None:
    plan = default_gait(eos_method="recursion", zmp_anchor_offset=anchor, first_swing=first_swing)
    p = plan.params
    fwd, inw = anchor
    for j in range(1, p.n_steps + 1):
        ankle, inward = _stance_ankle(p, j)
        want = ankle + np.array([fwd, inward * inw])
        # eq. (12) undoes the recursion: (xi_eos - b xi_0)/(1 - b) with b = e^{2.8}; the
        # cancellation amplifies eps * 0.5 m by b/(b-1) ~ 1.07: ~1e-16, well below 1e-12
        np.testing.assert_allclose(plan.phases[j].zmp, want, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(plan.phases[p.n_steps].cp_end, plan.rest_point)


@pytest.mark.parametrize("name", list(PLANS))
def test_ideal_zmp_moves_cp_from_start_to_end(name: str, plans) -> None:
    plan = plans[name]
    w = plan.omega
    np.testing.assert_array_equal(plan.phases[0].cp_start, plan.com_start)  # starts at rest
    for ph in plan.phases:
        # eq. (13) through the public wrapper: round-off of e^{omega T} (<= e^{7}) times
        # |xi_0 - p| <= 0.2 m: ~1e-13 worst case (final phase is exactly constant)
        np.testing.assert_allclose(
            cp_solution(ph.cp_start, ph.zmp, w, ph.duration), ph.cp_end, rtol=0, atol=1e-12
        )
        sol = solve_ivp(
            lambda _t, xi, z=ph.zmp: w * (xi - z), (0.0, ph.duration), ph.cp_start, **IVP
        )
        assert sol.success
        # DOP853 at rtol 1e-13 on values <= 0.5 m with growth e^{2.8}: ~1e-13; allow 1e-11
        np.testing.assert_allclose(sol.y[:, -1], ph.cp_end, rtol=0, atol=1e-11)
    for a, b in itertools.pairwise(plan.phases):
        np.testing.assert_array_equal(a.cp_end, b.cp_start)
    last = plan.phases[-1]
    for v in (last.cp_start, last.cp_end, last.zmp):
        np.testing.assert_array_equal(v, plan.rest_point)


def _simulate_ideal_lip(plan: GaitPlan, samples_per_phase: int = 81):
    """solve_ivp of x'' = omega^2 (x - p) with the plan's ideal ZMP, from rest at com_start."""
    w = plan.omega
    y = np.concatenate([plan.com_start, [0.0, 0.0]])
    phase_of, states = [], []
    for ph in plan.phases:
        z = ph.zmp

        def rhs(_t: float, s: np.ndarray, z: np.ndarray = z) -> np.ndarray:
            return np.array([s[2], s[3], w * w * (s[0] - z[0]), w * w * (s[1] - z[1])])

        t_eval = np.linspace(ph.t_start, ph.t_end, samples_per_phase)
        sol = solve_ivp(rhs, (ph.t_start, ph.t_end), y, t_eval=t_eval, **IVP)
        assert sol.success
        phase_of.append(np.full(samples_per_phase, ph.index))
        states.append(sol.y.T)
        y = sol.y[:, -1]
    return np.concatenate(phase_of), np.vstack(states), np.concatenate(
        [np.linspace(ph.t_start, ph.t_end, samples_per_phase) for ph in plan.phases]
    )


@pytest.mark.parametrize("name", ["default-offset", "default-recursion", "backwards-offset"])
def test_ideal_lip_follows_the_plan_and_ends_at_rest(name: str, plans) -> None:
    plan = plans[name]
    w = plan.omega
    phase_of, states, t = _simulate_ideal_lip(plan)
    cp_sim = states[:, :2] + states[:, 2:] / w
    # at a phase's last sample t_end, cp_reference already reads the next phase's start,
    # which equals this phase's end (continuity, tested below)
    ref = plan.cp_reference(t)
    err = np.linalg.norm(cp_sim - ref, axis=1)
    walking = t <= plan.walk_end
    # The CP mode is unstable (9): integrator error (~1e-15 per phase) grows like
    # e^{omega t}, e^{3.5 * 4.8} ~ 2e7 by the end of the walk -> measured ~1.5e-9.
    assert err[walking].max() < 1e-8
    # in the final DS it grows by another e^{omega (t - t_walk)} (e^7 ~ 1100 at the end)
    final = ~walking
    bound = 1e-8 * np.exp(w * (t[final] - plan.walk_end))
    assert np.all(err[final] <= bound)
    # COM convergence in the final DS: x' = -omega (x - xi), xi = r + e(t), so
    # |x(T) - r| <= e^{-omega T_f} |x(t_walk) - r| + max |e|   (T_f = final_ds_time)
    r = plan.rest_point
    i_walk = np.flatnonzero(phase_of == plan.n_phases - 1)[0]
    gap0 = np.linalg.norm(states[i_walk, :2] - r)
    gap_end = np.linalg.norm(states[-1, :2] - r)
    decay = math.exp(-w * plan.params.final_ds_time)  # e^{-7} ~ 9.1e-4
    assert gap_end <= decay * gap0 + err[final].max() + 1e-12
    assert gap_end < 2e-3 * gap0  # the bound is meaningful: the COM did converge
    # and the velocity is omega times the remaining gap (eq. 8): nearly at rest
    assert np.linalg.norm(states[-1, 2:]) <= w * (gap_end + err[-1]) + 1e-12


# --------------------------------------------------------------------------------------------
# time functions: cp_reference, phase_index, controller_targets
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["default-offset", "default-recursion", "left-first"])
def test_cp_reference_is_eq13_per_phase(name: str, plans) -> None:
    plan = plans[name]
    w = plan.omega
    t = plan.time_grid(0.001, extra_time=0.3)
    t = np.concatenate([[-0.5], t])
    ref = plan.cp_reference(t)
    assert ref.shape == (len(t), 2)
    starts = np.array([ph.t_start for ph in plan.phases])
    for tt, got in zip(t, ref, strict=True):
        k = max(int(np.sum(starts <= tt + TIME_EPS)) - 1, 0)
        ph = plan.phases[k]
        tau = min(max(tt - ph.t_start, 0.0), ph.duration)
        want = ph.zmp + np.exp(w * tau) * (ph.cp_start - ph.zmp)
        # NumPy vs. compiled/VM CasADi exp: a few ulp of values <= 0.5 m
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(plan.cp_reference(-0.5), plan.com_start)
    np.testing.assert_array_equal(plan.cp_reference(plan.duration + 1.0), plan.rest_point)
    assert plan.cp_reference(1.0).shape == (2,)


@pytest.mark.parametrize("name", ["default-offset", "default-recursion"])
def test_cp_reference_continuous_at_phase_boundaries(name: str, plans) -> None:
    plan = plans[name]
    w = plan.omega
    delta = 1e-6  # [s], well beyond TIME_EPS: the left side is really the previous phase
    # |xi'| = omega |xi - p| <= omega * 0.3 m bounds the change over delta
    speed = w * max(np.linalg.norm(ph.cp_start - ph.zmp) * math.exp(w * ph.duration)
                    for ph in plan.phases)  # fmt: skip
    for prev, ph in itertools.pairwise(plan.phases):
        left_limit = cp_solution(prev.cp_start, prev.zmp, w, prev.duration)
        at = plan.cp_reference(ph.t_start)
        np.testing.assert_allclose(at, left_limit, rtol=0, atol=1e-12)
        before = plan.cp_reference(ph.t_start - delta)
        assert np.linalg.norm(at - before) <= speed * delta * 1.01


def test_phase_index_on_floating_grids() -> None:
    plan = default_gait()
    Ts = 0.001
    starts = plan.phase_starts
    # boundary sample indices are exact integers: t_k / Ts rounds to m_k
    m_k = np.round(starts / Ts).astype(int)
    grid_mult = np.arange(round(plan.duration / Ts) + 1) * Ts  # k * 0.001
    grid_sum = np.cumsum(np.r_[0.0, np.full(len(grid_mult) - 1, Ts)])  # accumulated sum
    grid_lin = np.linspace(0.0, plan.duration, len(grid_mult))
    expected = np.searchsorted(m_k, np.arange(len(grid_mult)), side="right") - 1  # integers
    for grid in (grid_mult, grid_sum, grid_lin, plan.time_grid(Ts)):
        assert np.max(np.abs(grid - grid_mult)) < 1e-11  # all the same instants, round-off apart
        np.testing.assert_array_equal(plan.phase_index(grid), expected)
    for k, t_k in enumerate(starts[1:], start=1):
        assert plan.phase_index(m_k[k] * Ts) == k
        assert plan.phase_index((m_k[k] - 1) * Ts) == k - 1
        assert plan.phase_index(t_k - 0.5 * TIME_EPS) == k  # within TIME_EPS: later phase
        assert plan.phase_index(t_k - 2.0 * TIME_EPS) == k - 1
        assert plan.phase_index(t_k + 0.5 * TIME_EPS) == k
    assert plan.phase_index(-1.0) == 0
    assert plan.phase_index(plan.duration + 10.0) == plan.n_phases - 1
    np.testing.assert_allclose(plan.time_grid(Ts)[-1], plan.duration, rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def grid() -> np.ndarray:
    return default_gait().time_grid(0.001, extra_time=0.2)


@pytest.mark.parametrize("dT", [None, 0.1])
def test_cpt_next_phase_targets(dT: float | None, grid: np.ndarray) -> None:
    plan = default_gait()
    d = plan.params.dT if dT is None else dT
    tg = plan.controller_targets(grid, ControlMode.CPT, dT=dT)
    np.testing.assert_array_equal(tg.time, grid)
    np.testing.assert_array_equal(tg.dT, np.full(len(grid), d))
    np.testing.assert_array_equal(tg.cp_desired, plan.cp_reference(grid + d))
    np.testing.assert_array_equal(tg.cp_ref, plan.cp_reference(grid))


def test_cpt_extrapolate_targets_are_eq13_past_the_phase(grid: np.ndarray) -> None:
    plan = default_gait()
    w, d = plan.omega, plan.params.dT
    tg = plan.controller_targets(grid, ControlMode.CPT, cpt_reference=CptReference.EXTRAPOLATE)
    k = plan.phase_index(grid)
    for i, tt in enumerate(grid):
        ph = plan.phases[k[i]]
        tau = max(tt - ph.t_start, 0.0) + d
        want = ph.zmp + np.exp(w * tau) * (ph.cp_start - ph.zmp)
        # NumPy vs. CasADi exp(omega (tau + dT)) <= e^{2.98}: a few ulp of <= 0.5 m
        np.testing.assert_allclose(tg.cp_desired[i], want, rtol=0, atol=1e-14)
    # the paper's claim: with the ideal CP, eq. (12) then commands exactly the ideal ZMP
    p = cp_control_law(tg.cp_ref, tg.cp_desired, w, d)
    # K = 1/(1 - e^{-omega dT}) ~ 6.2 amplifies ulp-level differences: <= 1e-14 * 6 * 2
    np.testing.assert_allclose(p, plan.zmp_ideal[k], rtol=0, atol=1e-13)


def test_cps_targets_saw_tooth(grid: np.ndarray) -> None:
    plan = default_gait()
    Ts, d_min = 0.001, plan.params.dT_min
    tg = plan.controller_targets(grid, ControlMode.CPS)
    k = plan.phase_index(grid)
    last = plan.n_phases - 1
    np.testing.assert_array_equal(tg.cp_desired, plan.cp_eos[k])
    t0 = plan.phase_starts[k]
    T = np.array([ph.duration for ph in plan.phases])[k]
    want = np.maximum(T - np.maximum(grid - t0, 0.0), d_min)
    want[k == last] = d_min  # the standing phase has no deadline
    np.testing.assert_allclose(tg.dT, want, rtol=0, atol=1e-15)
    assert np.all(tg.dT >= d_min)
    # slope -1 inside a phase while unsaturated, reset to the phase duration at each start
    same = (k[1:] == k[:-1]) & (tg.dT[1:] > d_min) & (k[1:] != last)
    # differences of k*0.001 grid values: round-off ~1e-15 s
    np.testing.assert_allclose(np.diff(tg.dT)[same], -Ts, rtol=0, atol=1e-12)
    for j, ph in enumerate(plan.phases[:-1]):
        first = np.flatnonzero(k == j)[0]
        assert tg.dT[first] == pytest.approx(ph.duration, abs=1e-12)
    assert np.all(tg.dT[k == last] == d_min)
    # dT_min override
    tg2 = plan.controller_targets(grid, ControlMode.CPS, dT_min=0.1)
    assert np.all(tg2.dT >= 0.1) and np.all(tg2.dT[k == last] == 0.1)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        pytest.param({"dT": 0.0}, "dT", id="dT-zero"),
        pytest.param({"dT": float("nan")}, "dT", id="dT-nan"),
        pytest.param({"dT_min": -0.01}, "dT_min", id="dT_min-negative"),
    ],
)
def test_controller_targets_bad_overrides(kwargs: dict, name: str) -> None:
    with pytest.raises(InvalidParameterError, match=f"`{name}`"):
        default_gait().controller_targets(1.0, **kwargs)


def test_controller_targets_bad_mode_names_the_parameter() -> None:
    try:
        default_gait().controller_targets(1.0, mode=5)
    except InvalidParameterError as exc:
        assert exc.name == "mode"
    except ValueError as exc:
        raise AssertionError(f"plain ValueError: {exc}") from exc


# --------------------------------------------------------------------------------------------
# feet and swing trajectories
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["default-offset", "left-first", "backwards-offset"])
def test_feet_stance_fixed_swing_smooth(name: str, plans) -> None:
    plan = plans[name]
    p = plan.params
    h = 1e-4  # [s] finite-difference step
    for ph in plan.phases:
        t = np.linspace(ph.t_start, ph.t_end - 2 * TIME_EPS, 401)
        fl, fr = plan.feet(t)
        for f, start, end in ((fl, ph.foot_left_start, ph.foot_left_end),
                              (fr, ph.foot_right_start, ph.foot_right_end)):  # fmt: skip
            moving = not np.array_equal(start, end)
            if ph.support == Support.DOUBLE or not moving:
                # double support or stance foot: fixed, on the ground
                np.testing.assert_array_equal(f[:, :2], np.tile(start, (len(t), 1)))
                np.testing.assert_array_equal(f[:, 2], 0.0)
                continue
            assert ph.support != Support.DOUBLE
            # lift-off at the start, touch-down at the end (position)
            np.testing.assert_allclose(f[0], [*start, 0.0], rtol=0, atol=1e-15)
            np.testing.assert_allclose(f[-1], [*end, 0.0], rtol=0, atol=1e-9)
            # monotone progress along the step, lateral position constant
            dx = np.diff(f[:, 0]) * np.sign(end[0] - start[0])
            assert np.all(dx >= -1e-15)
            np.testing.assert_allclose(f[:, 1], start[1], rtol=0, atol=1e-15)
            # peak height swing_height at mid-step, never higher, never below ground
            mid = plan.feet(ph.t_start + ph.duration / 2)
            z_mid = (mid[0] if f is fl else mid[1])[0, 2]
            assert z_mid == pytest.approx(p.swing_height, rel=1e-14)
            assert f[:, 2].max() <= p.swing_height * (1 + 1e-14) and f[:, 2].min() >= 0.0
            # zero velocity at lift-off and touch-down (one-sided differences): the quintic's
            # displacement over h is 10 (h/T)^3 D ~ 4e-12 m -> FD speed ~4e-8 m/s
            side = 0 if f is fl else 1
            a, b = plan.feet(np.array([ph.t_start, ph.t_start + h]))[side]
            c, e = plan.feet(np.array([ph.t_end - h, ph.t_end - 2 * TIME_EPS]))[side]
            assert np.all(np.abs((b - a) / h) < 1e-6)
            assert np.all(np.abs((e - c) / (h - 2 * TIME_EPS)) < 1e-6)
            # the same differences at mid-step see the analytic peak speed 15/8 D/T
            m0, m1 = plan.feet(ph.t_start + ph.duration / 2 + np.array([-h, h]))[side]
            v_mid = (m1[0] - m0[0]) / (2 * h)
            d = end[0] - start[0]
            assert v_mid == pytest.approx(15 / 8 * d / ph.duration, rel=1e-6)
    # feet are continuous across boundaries (touch-down = next phase's start)
    for ph in plan.phases[1:]:
        before = plan.feet(ph.t_start - 2 * TIME_EPS)
        at = plan.feet(ph.t_start)
        for b, a in zip(before, at, strict=True):
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-9)


def test_stepping_in_place_lifts_the_swing_foot() -> None:
    plan = default_gait(step_length=0.0)
    ph = plan.phases[1]  # left stance, right foot swings
    assert ph.support == Support.LEFT
    _, fr = plan.feet(ph.t_start + ph.duration / 2)
    assert fr[0, 2] == pytest.approx(plan.params.swing_height)


def test_sample_shapes_and_contents() -> None:
    plan = default_gait()
    t = plan.time_grid(0.001, extra_time=0.1)
    s = plan.sample(t)
    n = len(t)
    assert s.time.shape == s.phase.shape == s.support.shape == s.step_index.shape == (n,)
    assert s.walking_done.shape == s.polygon_n.shape == (n,)
    assert s.zmp_ideal.shape == s.cp_ref.shape == (n, 2)
    assert s.polygon_vertices.shape == (n, MAX_VERTICES, 2)
    assert s.foot_left.shape == s.foot_right.shape == (n, 3)
    k = plan.phase_index(t)
    np.testing.assert_array_equal(s.phase, k)
    np.testing.assert_array_equal(s.step_index, k)
    assert set(np.unique(s.support)) == {0, 1, 2}
    np.testing.assert_array_equal(s.support, [int(plan.phases[j].support) for j in k])
    np.testing.assert_array_equal(s.walking_done, k == plan.n_phases - 1)
    assert s.walking_done[-1] and not s.walking_done[t < plan.walk_end - 1e-6].any()
    np.testing.assert_array_equal(s.zmp_ideal, plan.zmp_ideal[k])
    np.testing.assert_array_equal(s.cp_ref, plan.cp_reference(t))
    fl, fr = plan.feet(t)
    np.testing.assert_array_equal(s.foot_left, fl)
    np.testing.assert_array_equal(s.foot_right, fr)
    for j, ph in enumerate(plan.phases):
        sel = np.flatnonzero(k == j)
        nv = len(ph.polygon)
        assert np.all(s.polygon_n[sel] == nv)
        if ph.support == Support.DOUBLE:
            assert 4 <= nv <= MAX_VERTICES
        else:
            assert nv == 4
        verts = s.polygon_vertices[sel[0]]
        np.testing.assert_array_equal(verts[:nv], ph.polygon)
        np.testing.assert_array_equal(verts[nv:], np.tile(ph.polygon[-1], (MAX_VERTICES - nv, 1)))
    # the default plan: initial feet side by side (rectangle hull), final feet staggered
    assert s.polygon_n[0] == 4 and s.polygon_n[-1] == 6


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------

BAD_PARAMETERS = [
    ("n_steps", -1, InvalidParameterError),
    ("n_steps", 2.5, InvalidParameterError),
    ("n_steps", True, InvalidParameterError),
    ("n_steps", "5", InvalidParameterError),
    ("step_time", 0.05, InvalidPlanError),  # == dT_min
    ("step_time", 0.01, InvalidPlanError),
    ("step_time", 0.0, InvalidParameterError),
    ("initial_ds_time", 0.05, InvalidPlanError),
    ("final_ds_time", 0.02, InvalidPlanError),
    ("initial_ds_time", -0.8, InvalidParameterError),
    ("step_width", 0.12, InvalidPlanError),  # == foot_width: the feet touch
    ("step_width", 0.05, InvalidPlanError),
    ("step_width", 0.0, InvalidParameterError),
    ("foot_length", 0.0, InvalidParameterError),
    ("foot_width", -0.12, InvalidParameterError),
    ("com_height", 0.0, InvalidParameterError),
    ("com_height", -0.8, InvalidParameterError),
    ("gravity", 0.0, InvalidParameterError),
    ("gravity", -9.81, InvalidParameterError),
    ("dT", 0.0, InvalidParameterError),
    ("dT", -0.05, InvalidParameterError),
    ("dT_min", 0.0, InvalidParameterError),
    ("dT_min", -0.05, InvalidParameterError),
    ("swing_height", -0.01, InvalidParameterError),
    ("step_length", 2.0, InvalidPlanError),
    ("step_length", float("nan"), InvalidParameterError),
    ("step_length", float("inf"), InvalidParameterError),
    ("com_height", float("nan"), InvalidParameterError),
    ("step_time", float("inf"), InvalidParameterError),
    ("swing_height", float("nan"), InvalidParameterError),
    ("cp_offset", (float("nan"), 0.0), InvalidParameterError),
    ("cp_offset", (0.01,), InvalidParameterError),
    ("zmp_anchor_offset", (0.0, float("inf")), InvalidParameterError),
    ("zmp_anchor_offset", (0.0, 0.0, 0.0), InvalidParameterError),
    ("eos_method", "paper", InvalidParameterError),
    ("first_swing", "both", InvalidParameterError),
]


@pytest.mark.parametrize(
    ("name", "value", "error"),
    [pytest.param(n, v, e, id=f"{n}={v!r}") for n, v, e in BAD_PARAMETERS],
)
def test_gait_parameters_bad_input(name: str, value: object, error: type) -> None:
    with pytest.raises(error, match=f"`{name}`") as info:
        GaitParameters(**{name: value})
    assert isinstance(info.value, ValueError)
    assert info.value.name == name
    # the factory reports the same error before anything is built
    with pytest.raises(error, match=f"`{name}`"):
        default_gait(**{name: value})


def test_dT_min_above_step_time_names_the_phase_time() -> None:
    with pytest.raises(InvalidPlanError, match=r"`step_time`.*dT_min"):
        GaitParameters(dT_min=0.9)


def test_default_gait_unknown_field() -> None:
    with pytest.raises(InvalidParameterError, match="bogus") as info:
        default_gait(bogus=1)
    assert isinstance(info.value, ValueError)
    assert info.value.name == "overrides"


def test_scalar_cp_offset_names_the_field() -> None:
    with pytest.raises(InvalidParameterError, match="`cp_offset`"):
        GaitParameters(cp_offset=0.01)  # type: ignore[arg-type]
