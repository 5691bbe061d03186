"""N-step capturability of the LIP: closed form (verification.capturability) against LIP
simulations of CPT/CPS (recovery boundary by grid + bisection), and the push search."""

from __future__ import annotations

import numpy as np
import pytest

from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import default_gait
from verification.capturability import (
    build_capture_offset,
    capture_offsets,
    closed_form_push_limit,
    simulated_offset_boundary,
    simulated_push_boundary,
    step_sequence,
)
from verification.push_map import adjusted_plan
from verification.push_search import largest_survivable

MODES = [pytest.param(ControlMode.CPT, id="cpt"), pytest.param(ControlMode.CPS, id="cps")]
MASS = 50.0  # [kg] the LIP plant's default mass (LipPlantParameters)


def test_recursion_equals_unrolled_closed_form() -> None:
    # the Function composes eq. (13) backwards; the unrolled d_1, d_2 of the docstring are
    # written out independently here (round-off only: 1e-12 relative)
    rng = np.random.default_rng(10)
    for _ in range(20):
        w, r = rng.uniform(2.0, 5.0), rng.uniform(0.02, 0.15)
        u1, u2 = rng.uniform(-0.2, 0.5, 2)
        t1, t2 = rng.uniform(0.1, 0.9, 2)
        d0, d1, d2 = capture_offsets(w, r, (u1, u2), (t1, t2))
        assert d0 == pytest.approx(r, rel=1e-12)
        assert d1 == pytest.approx(r + u1 * np.exp(-w * t1), rel=1e-12)
        assert d2 == pytest.approx(r + (u1 + u2 * np.exp(-w * t2)) * np.exp(-w * t1), rel=1e-12)
    f = build_capture_offset(2)
    assert f.name() == "capture_offset_2" and f.name_out() == ["capture_offset"]


def test_outward_push_needs_two_steps() -> None:
    w = default_gait().omega
    seq = step_sequence("outward", elapsed=0.4, adjustment=2)
    d0, d1, d2 = capture_offsets(w, seq.zmp_margin, seq.step_reach, seq.step_times)
    assert d1 < d0  # the first step must go inward, by at least min_step_width
    # the second step helps only if w_max e^{-omega dt_2} > w_min, i.e. dt_2 < ln(0.40/0.14)
    # / omega = 0.30 s < min_step_time = 0.4 s: with the table's limits two steps do not beat
    # the ankle outward either (0.031 m < 0.06 m, first touchdown after the 0.1 s lock time)
    assert d2 == pytest.approx(0.0308, abs=1e-4) and d2 < d0
    fwd = step_sequence("forward", elapsed=0.4, adjustment=2)
    f0, f1, f2 = capture_offsets(w, fwd.zmp_margin, fwd.step_reach, fwd.step_times)
    assert f0 < f1 < f2
    assert f0 == pytest.approx(0.11, abs=1e-15)  # half the 0.22 m sole


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(("axis", "edge"), [("x", 0.11), ("y", 0.16)])
def test_zero_step_boundary_is_the_sole_edge(mode: ControlMode, axis: str, edge: float) -> None:
    # standing in double support, fixed feet: the closed form d_0 = r (x: half the sole
    # length; y: the double-support hull, step_width/2 + foot_width/2). The saturated CP law
    # is the optimal strategy for an offset at rest, so the boundary is the edge itself,
    # within the bisection tolerance of 1e-4 m.
    b = simulated_offset_boundary(mode, axis, tolerance=1e-4)  # type: ignore[arg-type]
    assert b.failed is not None
    assert b.survived <= edge + 1e-9 < b.failed + 1e-9
    assert b.failed - b.survived <= 1e-4


@pytest.mark.parametrize(("mode", "low_ratio"), [(ControlMode.CPT, 0.96), (ControlMode.CPS, 0.87)])
def test_standing_push_below_closed_form(mode: ControlMode, low_ratio: float) -> None:
    # 0.1 s forward push while standing: closed form (ZMP at the toe from the push onset)
    # 228.3 N; measured CPT 222.1 N (97.3 %), CPS 202.0 N (88.5 %): the controllers move the
    # ZMP to the toe only once the CP error has grown (CPS's dT is long while standing)
    plan = default_gait(n_steps=0)
    f0 = closed_form_push_limit(0.0, 0.11, zmp_margin=0.11, omega=plan.omega, mass=MASS,
                                duration=0.1)  # fmt: skip
    assert f0 == pytest.approx(228.28, abs=0.01)
    b = simulated_push_boundary(plan, mode, (1.0, 0.0), 0.4, tolerance=0.5)
    assert b.failed is not None
    assert low_ratio * f0 < b.survived <= f0


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("onset", [0.25, 0.75])
def test_walking_fixed_footholds_below_closed_form(mode: ControlMode, onset: float) -> None:
    # forward push in the right-support step 2 of the benchmark, fixed footholds: the
    # closed form with the plan's steps (u_k = 0.1 m, dt = remaining time, then 0.8 s) is an
    # upper bound (220.9 N); measured ratios 0.80 / 0.75 (CPT / CPS, onset 0.25) and 0.91 /
    # 0.92 (onset 0.75), hence the lower bound 0.7 (the tracking controller is not the optimal
    # capture strategy: it reaches the toe late; at mid step, onset 0.5, the ratio is 0.67 /
    # 0.62 and survival is not monotone in the force)
    plan = default_gait()
    ph = plan.phases[2]
    t0 = ph.t_start + onset * ph.duration
    xi0 = float(plan.cp_reference(t0)[0]) - 0.1  # stance (right) ankle at x = 0.1 m
    d = capture_offsets(plan.omega, 0.11, (0.1,) * 4, (ph.t_end - t0 - 0.1, 0.8, 0.8, 0.8))
    f = closed_form_push_limit(xi0, d[-1], zmp_margin=0.11, omega=plan.omega, mass=MASS,
                               duration=0.1)  # fmt: skip
    b = simulated_push_boundary(plan, mode, (1.0, 0.0), t0, tolerance=2.0)
    assert 0.7 * f < b.survived <= f


@pytest.mark.parametrize(("mode", "adjustment", "low_ratio"), [
    (ControlMode.CPT, 1, 0.94), (ControlMode.CPS, 1, 0.96),
    (ControlMode.CPT, 2, 0.96), (ControlMode.CPS, 2, 0.89),
], ids=["cpt-location", "cps-location", "cpt-timing", "cps-timing"])  # fmt: skip
def test_adjusted_steps_below_closed_form(mode: ControlMode, adjustment: int,
                                          low_ratio: float) -> None:  # fmt: skip
    # forward push at mid step 2 with the step adjuster: the simulated limit may not exceed
    # the optimum of 4 steps of bounded length and time (location: 384.3 N, timing: 711.3 N;
    # 2 steps give 383.5 / 680.1 N, so the adjuster uses the later steps with timing), and it
    # must beat the fixed footholds (CPT 196.6, CPS 136.7 N). Measured: location CPT 365.9,
    # CPS 373.7 N (0.952, 0.972 of the bound); timing CPT 695.3, CPS 647.1 N (0.978, 0.910)
    plan0 = default_gait()
    plan = adjusted_plan(plan0, adjustment)
    ph = plan.phases[2]
    t0 = ph.t_start + 0.5 * ph.duration
    seq = step_sequence("forward", elapsed=0.5 * ph.duration + 0.1, adjustment=adjustment)
    d = capture_offsets(plan.omega, seq.zmp_margin, seq.step_reach * 2,
                        seq.step_times + (seq.step_times[1],) * 2)  # fmt: skip
    xi0 = float(plan.cp_reference(t0)[0]) - 0.1
    f = closed_form_push_limit(xi0, d[-1], zmp_margin=0.11, omega=plan.omega, mass=MASS,
                               duration=0.1)  # fmt: skip
    fixed = simulated_push_boundary(plan0, mode, (1.0, 0.0), t0, high=2000.0, tolerance=2.0)
    b = simulated_push_boundary(plan, mode, (1.0, 0.0), t0, high=2000.0, tolerance=2.0)
    assert fixed.survived < b.survived <= f
    assert b.survived > low_ratio * f


def test_search_reports_grid_limit_not_a_lucky_bisection() -> None:
    # survival fails on (33, 45) only (not monotone: 50 and above survive again): the grid
    # 10, 20, ..., 100 stops at 40, bisection in (30, 40) brackets 33; 50 never counts
    ok = lambda v: not (33.0 < v < 45.0)  # noqa: E731
    b = largest_survivable(ok, 100.0, n_grid=10, tolerance=0.5)
    assert b.survived == pytest.approx(33.0, abs=0.5) and b.failed is not None
    assert b.survived <= 33.0 < b.failed
    always = largest_survivable(lambda v: True, 50.0, n_grid=5)
    assert always.survived == 50.0 and always.failed is None and len(always.trials) == 6


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"direction": "up"}, "direction"),
    ({"direction": "forward", "adjustment": 0}, "adjustment"),
    ({"direction": "forward", "elapsed": 2.0}, "elapsed"),
])  # fmt: skip
def test_step_sequence_bad_input(kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        step_sequence(**kwargs)


def test_capture_offsets_bad_input() -> None:
    with pytest.raises(InvalidParameterError, match="omega"):
        capture_offsets(-1.0, 0.1, (), ())
    with pytest.raises(InvalidParameterError, match="step_times"):
        capture_offsets(3.0, 0.1, (0.1,), ())
    with pytest.raises(InvalidParameterError, match="high"):
        largest_survivable(lambda v: True, 0.0)
