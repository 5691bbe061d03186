"""Footstep plans (cpmodel.footsteps): the format, the record table, the rules, generators."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from cpmodel import footsteps as fs
from cpmodel.cp_system import PARAMETER_NAMES, RECORD_FIELDS, build_straight_plan_phase
from cpmodel.errors import InvalidParameterError, InvalidPlanError
from cpmodel.parameters import check_parameters, default_values
from cpmodel.polygon import point_in_polygon, polygon_margin, rectangle

CP = "CapturePointController"
_R = {name: i for i, name in enumerate(RECORD_FIELDS)}


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float).view(np.int64)


# --------------------------------------------------------------------- straight, bit for bit
STRAIGHT_CASES = {
    "default": {},
    "left_first_backward": {"first_swing": 1, "step_length": -0.13, "n_steps": 7},
    "odd_values": {"step_length": 1.0 / 3.0, "step_width": 0.2345678, "step_time": 0.7,
                   "swing_height": 0.031, "initial_ds_time": 0.61, "final_ds_time": 1.3,
                   "n_steps": 4},
    "no_steps": {"n_steps": 0},
    "one_step": {"n_steps": 1, "step_length": 0.4},
    "many_steps": {"n_steps": 40, "step_length": 0.07},
}  # fmt: skip


@pytest.mark.parametrize("case", list(STRAIGHT_CASES), ids=list(STRAIGHT_CASES))
def test_straight_reproduces_the_straight_plan_phase_bit_for_bit(case: str) -> None:
    values = {**default_values(CP), **STRAIGHT_CASES[case]}
    check_parameters(values, CP)
    p = np.array([float(values[n]) for n in PARAMETER_NAMES])
    plan = fs.straight(values["n_steps"], values["step_length"], values["step_width"],
                       "left" if values["first_swing"] else "right",
                       step_time=values["step_time"], swing_height=values["swing_height"],
                       initial_ds_time=values["initial_ds_time"],
                       final_ds_time=values["final_ds_time"])  # fmt: skip
    table = plan.records(fs.PlanDefaults.from_parameters(values))
    n = values["n_steps"]
    source = build_straight_plan_phase()
    ref = np.array([np.array(source(float(j), p)).ravel() for j in range(n + 2)])
    assert table.shape == (n + 2, len(RECORD_FIELDS))
    np.testing.assert_array_equal(_bits(table), _bits(ref))
    # past the end the plan source repeats the final row (the host does the same)
    np.testing.assert_array_equal(_bits(np.array(source(float(n + 5), p)).ravel()),
                                  _bits(table[-1]))  # fmt: skip
    # and the JSON text carries it exactly (-0.0 included)
    again = fs.FootstepPlan.from_json(plan.to_json()).records(
        fs.PlanDefaults.from_parameters(values))
    np.testing.assert_array_equal(_bits(again), _bits(table))


# ------------------------------------------------------------------------- the record table
def test_records_follow_the_contract() -> None:
    text = """{"initial_ds_time": 0.5, "final_ds_time": 1.5,
      "start": {"left": [0.01, 0.11, 0.02], "right": [0.0, -0.09, -0.01]},
      "steps": [{"side": "left", "x": 0.15, "y": 0.1, "yaw": 0.1, "ds_time": 0.3},
                {"side": "right", "x": 0.3, "y": -0.1, "yaw": 0.2, "step_time": 0.6,
                 "swing_height": 0.02, "ds_time": 0.0}]}"""
    d = fs.PlanDefaults(step_width=0.25, step_time=0.9, swing_height=0.04)
    t = fs.FootstepPlan.from_json(text).records(d)
    expected = np.array([
        [0, 0.5, 0.01, 0.11, 0.02, 0.0, -0.09, -0.01, 0.04, 0],   # initial double support
        [0, 0.3, 0.01, 0.11, 0.02, 0.0, -0.09, -0.01, 0.04, 0],   # ds_time before step 0
        [2, 0.9, 0.15, 0.1, 0.1, 0.0, -0.09, -0.01, 0.04, 0],     # left swings: right stance
        [1, 0.6, 0.15, 0.1, 0.1, 0.3, -0.1, 0.2, 0.02, 0],        # ds_time 0: no row
        [0, 1.5, 0.15, 0.1, 0.1, 0.3, -0.1, 0.2, 0.04, 1],        # final
    ])  # fmt: skip
    np.testing.assert_array_equal(t, expected)


def test_defaults_fill_the_missing_keys() -> None:
    plan = fs.FootstepPlan.from_json('{"steps": [{"side": "right", "x": 0.1, "y": -0.1, '
                                     '"yaw": 0}]}')  # fmt: skip
    t = plan.records(fs.PlanDefaults(step_width=0.3, step_time=0.7, swing_height=0.06,
                                     initial_ds_time=0.4, final_ds_time=1.1))  # fmt: skip
    np.testing.assert_array_equal(t[:, _R["duration"]], [0.4, 0.7, 1.1])
    np.testing.assert_array_equal(t[0, 2:8], [0.0, 0.15, 0.0, 0.0, -0.15, 0.0])
    np.testing.assert_array_equal(t[:, _R["swing_height"]], [0.06] * 3)
    assert t[1, _R["support"]] == 1.0  # the right foot swings: left stance


def test_toml_and_json_give_the_same_plan(tmp_path) -> None:
    toml = """initial_ds_time = 0.8
final_ds_time = 2.0
[start]
left = [0.0, 0.1, 0.0]
right = [0.0, -0.1, 0.0]
[[steps]]
side = "right"
x = 0.1
y = -0.1
yaw = 0.05
step_time = 1
[[steps]]
side = "left"
x = 0.2
y = 0.1
yaw = 0.1
"""
    path = tmp_path / "plan.toml"
    path.write_text(toml)
    plan = fs.FootstepPlan.from_file(path)
    (tmp_path / "plan.json").write_text(plan.to_json(indent=2))
    assert fs.FootstepPlan.from_file(tmp_path / "plan.json") == plan
    assert plan.steps[0].step_time == 1.0 and plan.steps[1].yaw == 0.1


@pytest.mark.parametrize("plan", [
    fs.arc(1.0, 6), fs.turn_in_place(2.0), fs.side_steps(2, 0.1, "right"), fs.backward(3),
], ids=["arc", "turn", "side", "backward"])  # fmt: skip
def test_json_round_trip_is_exact(plan: fs.FootstepPlan) -> None:
    again = fs.FootstepPlan.from_json(plan.to_json())
    assert again == plan
    np.testing.assert_array_equal(_bits(again.records()), _bits(plan.records()))


# ------------------------------------------------------------------------------ bad plans
_STEP = '{"side": "right", "x": 0.1, "y": -0.1, "yaw": 0.0}'
_LEFT = '{"side": "left", "x": 0.2, "y": 0.1, "yaw": 0.0}'
BAD_JSON = {
    "not_json": ('{"steps": [', r"must be valid JSON"),
    "not_an_object": ("[]", r"`plan` must be an object"),
    "missing_steps": ('{"final_ds_time": 1.0}', r"`steps` must be given"),
    "unknown_top_key": ('{"steps": [], "speed": 1}', r"`speed` must be a key of a footstep"),
    "unknown_step_key": ('{"steps": [{"side": "left", "x": 0, "y": 0.1, "yaw": 0, "z": 1}]}',
                         r"`steps\[0\]\.z` must be a key of a step"),
    "missing_yaw": ('{"steps": [{"side": "left", "x": 0, "y": 0.1}]}',
                    r"`steps\[0\]\.yaw` must be given"),
    "string_number": ('{"steps": [{"side": "left", "x": "0", "y": 0.1, "yaw": 0}]}',
                      r"`steps\[0\]\.x` must be a number"),
    "bool_number": ('{"steps": [{"side": "left", "x": true, "y": 0.1, "yaw": 0}]}',
                    r"`steps\[0\]\.x` must be a number"),
    "null_optional": ('{"steps": [{"side": "left", "x": 0, "y": 0.1, "yaw": 0, '
                      '"step_time": null}]}', r"`steps\[0\]\.step_time` must be a number"),
    "nan": ('{"steps": [{"side": "left", "x": NaN, "y": 0.1, "yaw": 0}]}', r"finite JSON"),
    "infinity": ('{"steps": [], "final_ds_time": -Infinity}', r"finite JSON"),
    "overflow": ('{"steps": [], "final_ds_time": 1e400}', r"`final_ds_time` must be a finite"),
    "bad_side": ('{"steps": [{"side": "Left", "x": 0, "y": 0.1, "yaw": 0}]}',
                 r"`steps\[0\]\.side` must be 'left' or 'right'"),
    "not_alternating": (f'{{"steps": [{_STEP}, {_LEFT}, {_LEFT}]}}',
                        r"`steps\[2\]\.side` must be 'right'.*alternate"),
    "far_away": ('{"steps": [{"side": "left", "x": 1e4, "y": 10000.5, "yaw": 0}]}',
                 r"`steps\[0\]\.y` must be in \[-10000, 10000\] m"),
    "yaw_bound": ('{"steps": [{"side": "left", "x": 0, "y": 0.1, "yaw": 1000.1}]}',
                  r"`steps\[0\]\.yaw` must be in \[-1000, 1000\] rad"),
    "zero_step_time": (f'{{"steps": [{_STEP[:-1]}, "step_time": 0}}]}}',
                       r"`steps\[0\]\.step_time` must be in \(0, 60\] s"),
    "negative_ds": (f'{{"steps": [{_STEP[:-1]}, "ds_time": -0.1}}]}}',
                    r"`steps\[0\]\.ds_time` must be in \[0, 60\] s"),
    "negative_lift": (f'{{"steps": [{_STEP[:-1]}, "swing_height": -1e-9}}]}}',
                      r"`steps\[0\]\.swing_height` must be in \[0, 10000\] m"),
    "long_ds": ('{"steps": [], "initial_ds_time": 60.000000000001}',
                r"`initial_ds_time` must be in \(0, 60\] s"),
    "short_pose": ('{"start": {"left": [0, 0.1], "right": [0, -0.1, 0]}, "steps": []}',
                   r"`start\.left` must be a list \[x, y, yaw\]"),
    "start_key": ('{"start": {"left": [0, 0.1, 0], "middle": [0, 0, 0]}, "steps": []}',
                  r"`start\.middle` must be 'left' or 'right'"),
    "start_missing": ('{"start": {"left": [0, 0.1, 0]}, "steps": []}',
                      r"`start\.right` must be given"),
    "duplicate_key": ('{"steps": [], "steps": []}', r"`steps` must be given once"),
    "duplicate_step_key": ('{"steps": [{"side": "left", "side": "left", "x": 0, "y": 0.1, '
                           '"yaw": 0}]}', r"`side` must be given once"),
    "long_number": ('{"steps": [], "final_ds_time": 1.' + "0" * 70 + "}",
                    r"a number of at most 64 characters"),
    "deep_nesting": ('{"steps": ' + "[" * 100000 + "]" * 100000 + "}", r"nesting too deep"),
    "too_many_steps": ('{"steps": [' + ", ".join([_STEP, _LEFT] * 5001) + "]}",
                       r"`steps` must be at most 10000 steps"),
    "too_long": ('{"steps": [], "x": "' + "a" * (1 << 22) + '"}', r"at most 4194304 bytes"),
    "bom": ('\ufeff{"steps": []}', r"must be valid JSON"),
    "trailing_comma": ('{"steps": [],}', r"must be valid JSON"),
    "control_char": ('{"steps": [{"side": "le\nft", "x": 0, "y": 0.1, "yaw": 0}]}',
                     r"must be valid JSON"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BAD_JSON), ids=list(BAD_JSON))
def test_bad_plans_are_refused_naming_the_step_and_rule(case: str) -> None:
    text, message = BAD_JSON[case]
    with pytest.raises(InvalidPlanError, match=message):
        fs.FootstepPlan.from_json(text)


def test_invalid_plan_error_is_a_parameter_error() -> None:
    with pytest.raises(InvalidParameterError):  # callers catching the parameter error
        fs.FootstepPlan.from_json("{")
    assert issubclass(InvalidPlanError, ValueError)


def test_programmatic_plans_are_validated_too() -> None:
    with pytest.raises(InvalidPlanError, match=r"`steps\[1\]\.side` must be 'left'"):
        fs.FootstepPlan((fs.Footstep("right", 0.1, -0.1, 0.0),
                         fs.Footstep("right", 0.2, -0.1, 0.0)))  # fmt: skip
    with pytest.raises(InvalidPlanError, match=r"`steps\[0\]\.x` must be a finite number"):
        fs.FootstepPlan((fs.Footstep("right", math.nan, -0.1, 0.0),))
    with pytest.raises(InvalidPlanError, match=r"`start\.right\[2\]` must be in"):
        fs.FootstepPlan((), start=((0.0, 0.1, 0.0), (0.0, -0.1, 2e3)))


# -------------------------------------------------------------------------------- the rules
def _polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Independent test: a vertex of one inside the other, or two edges crossing."""
    if any(point_in_polygon(v, b, 0.0) for v in a) or any(point_in_polygon(v, a, 0.0)
                                                            for v in b):  # fmt: skip
        return True

    def cross(o: np.ndarray, p: np.ndarray, q: np.ndarray) -> float:
        return float((p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0]))

    for i in range(4):
        p1, p2 = a[i], a[(i + 1) % 4]
        for j in range(4):
            q1, q2 = b[j], b[(j + 1) % 4]
            if (cross(p1, p2, q1) * cross(p1, p2, q2) < 0
                    and cross(q1, q2, p1) * cross(q1, q2, p2) < 0):  # fmt: skip
                return True
    return False


def test_overlap_gap_agrees_with_an_independent_intersection_test() -> None:
    rng = np.random.default_rng(15)
    rules = fs.build_footstep_rules()
    length, width = 0.22, 0.12
    lim = np.array([0.4, 0.14, 0.4, 0.4, 5.0, 0.4])
    agree = 0
    for _ in range(400):
        a = np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)])
        b = np.array([*rng.uniform(-0.3, 0.3, 2), rng.uniform(-np.pi, np.pi)])
        gap = float(rules(a, a, b, 1.0, 0.8, lim, length, width)[4])
        pa = rectangle(a[:2], length, width, a[2])
        pb = rectangle(b[:2], length, width, b[2])
        if abs(gap) < 1e-9:
            continue  # touching within round-off: either answer is right
        assert (gap < 0) == _polygons_overlap(pa, pb), (a, b, gap)
        if gap > 0:  # a lower bound of the distance (vertex to polygon)
            dist = min(-float(fs_margin) for fs_margin in
                       [*(_margin(v, pb) for v in pa), *(_margin(v, pa) for v in pb)])
            assert gap <= dist + 1e-12
        agree += 1
    assert agree > 350


def _margin(point: np.ndarray, poly: np.ndarray) -> float:
    return float(polygon_margin(point, poly))


def test_rule_measures_in_the_stance_frame() -> None:
    rules = fs.build_footstep_rules()
    lim = np.array([0.4, 0.14, 0.4, 0.4, 5.0, 0.4])
    # stance right foot at (1, 2) heading 90 deg; left lands 0.1 ahead, 0.2 to its left
    stance = np.array([1.0, 2.0, np.pi / 2])
    after = np.array([1.0 - 0.2, 2.0 + 0.1, np.pi / 2 + 0.3])
    out = rules(stance, stance, after, 1.0, 0.8, lim, 0.22, 0.12)
    assert float(out[0]) == pytest.approx(0.1, abs=1e-15)  # forward (round-off of pi/2)
    assert float(out[1]) == pytest.approx(0.2, abs=1e-15)  # lateral, to the left
    assert float(out[2]) == pytest.approx(0.3, abs=1e-15)  # relative yaw
    # same feet, side by side, same yaw: the gap is the clearance of the soles
    out = rules(stance, stance, np.array([1.0 - 0.2, 2.0, np.pi / 2]), 1.0, 0.8, lim, 0.22,
                0.12)  # fmt: skip
    assert float(out[4]) == pytest.approx(0.2 - 0.12, abs=1e-15)
    # the right foot landing on the left side of a left stance foot crosses the legs
    out = rules(np.array([0.0, 0.1, 0.0]), np.zeros(3), np.array([0.0, 0.3, 0.0]), 0.0,
                0.8, lim, 0.22, 0.12)  # fmt: skip
    assert float(out[1]) == pytest.approx(-0.2)
    margins = np.array(out[6]).ravel()
    assert margins[fs.RULE_NAMES.index("min_step_width")] < 0


GENERATED = {
    "straight": fs.straight(),
    "straight_left_back": fs.straight(6, -0.12, first_swing="left"),
    "arc_r1_left": fs.arc(1.0, 10),
    "arc_r0.5_right": fs.arc(0.5, 8, 0.08, "right"),
    "arc_r3": fs.arc(3.0, 6, 0.2),
    "turn_left_90": fs.turn_in_place(np.pi / 2),
    "turn_right_180": fs.turn_in_place(-np.pi, 0.35),
    "turn_two_turns": fs.turn_in_place(4 * np.pi),
    "side_left": fs.side_steps(3, 0.1),
    "side_right": fs.side_steps(2, 0.2, "right"),
    "backward": fs.backward(4, 0.1),
    "backward_left": fs.backward(3, 0.15, first_swing="left"),
}  # fmt: skip


@pytest.mark.parametrize("name", list(GENERATED), ids=list(GENERATED))
def test_generated_plans_are_feasible(name: str) -> None:
    fs.check_plan(GENERATED[name])


@pytest.mark.parametrize("name", [n for n in GENERATED if not n.startswith("straight")])
def test_generated_walks_end_side_by_side_and_parallel(name: str) -> None:
    plan = GENERATED[name]
    final = plan.records()[-1]
    left, right = final[2:5], final[5:8]
    assert left[2] == right[2]  # parallel
    c, s = math.cos(left[2]), math.sin(left[2])
    rel = np.array([c * (left[0] - right[0]) + s * (left[1] - right[1]),
                    -s * (left[0] - right[0]) + c * (left[1] - right[1])])  # fmt: skip
    # side by side at the stance width, to round-off of sin/cos of the yaw (|.| < 1e-15)
    np.testing.assert_allclose(rel, [0.0, 0.2], atol=1e-15)


def test_generators_reach_their_goal() -> None:
    assert GENERATED["turn_left_90"].steps[-1].yaw == np.pi / 2
    assert GENERATED["turn_right_180"].steps[-1].yaw == -np.pi
    steps = GENERATED["turn_right_180"].steps
    yaws = [0.0] + [s.yaw for s in steps[::2]]
    assert max(abs(b - a) for a, b in itertools.pairwise(yaws)) <= 0.35
    arc = GENERATED["arc_r1_left"].records()[-1]
    # heading after 10 steps of 0.1 m on radius 1 m: 1 rad, midpoint on the circle
    assert arc[4] == pytest.approx(1.0, abs=1e-15)
    mid = 0.5 * (arc[2:4] + arc[5:7])
    assert math.hypot(mid[0], mid[1] - 1.0) == pytest.approx(1.0, abs=1e-15)
    side = GENERATED["side_left"].records()[-1]
    assert 0.5 * (side[3] + side[6]) == pytest.approx(0.3, abs=1e-15)
    back = GENERATED["backward"].records()[-1]
    assert back[2] == back[5] == pytest.approx(-0.4, abs=1e-15)


INFEASIBLE = {
    "too_long": (fs.straight(2, 0.5), {}, r"`steps\[0\]` must be <= max_step_length = 0\.4 m"
                 r".*rule max_step_length"),
    "crossing": (fs.FootstepPlan((fs.Footstep("right", 0.0, 0.25, 0.0),)), {},
                 r"`steps\[0\]` must be >= min_step_width = 0\.14 m, got -0\.15"),
    "too_wide": (fs.side_steps(1, 0.3), {}, r"`steps\[0\]` must be <= max_step_width"),
    "yaw": (fs.turn_in_place(1.0, 0.5), {}, r"`steps\[0\]` must be <= max_step_yaw = 0\.4 "
            r"rad, got 0\.5"),
    "yaw_at_liftoff": (fs.FootstepPlan((fs.Footstep("right", 0.0, -0.2, 0.0),),
                                       start=((0.0, 0.1, 0.0), (0.0, -0.1, 0.5))), {},
                       r"rule max_step_yaw_before"),
    "overlap": (fs.FootstepPlan((fs.Footstep("right", 0.08, -0.05, 0.8),)),
                {"max_step_yaw": 1.0}, r"`steps\[0\]` must be >= 0 m \(the soles overlap\)"),
    "short_step": (fs.straight(3, step_time=0.3), {},
                   r"`steps\[0\]` must be >= min_step_time = 0\.4 s, got 0\.3"),
    "slow_step": (fs.straight(3, step_time=6.0), {}, r"must be <= max_step_time = 5 s"),
    "ds_below_dT_min": (
        fs.FootstepPlan((fs.Footstep("right", 0.1, -0.1, 0.0, ds_time=0.04),)), {},
        r"`steps\[0\]\.ds_time duration` must be > dT_min = 0\.05 s, got 0\.04"),
    "omega_time": (
        fs.straight(1, final_ds_time=59.0), {"gravity": 100.0, "com_height": 0.11},
        r"`final_ds_time duration` must be <= 600 / omega = 19\.8997 s, got 59\.0 \(omega = "
        r"sqrt\(gravity / com_height\) = 30\.1511 1/s; e\^\(omega t\) must stay finite\)$"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(INFEASIBLE), ids=list(INFEASIBLE))
def test_infeasible_plans_name_the_step_rule_value_and_limit(case: str) -> None:
    plan, params, message = INFEASIBLE[case]
    with pytest.raises(InvalidPlanError, match=message):
        fs.check_plan(plan, params)


def test_limits_are_parameters_of_the_table() -> None:
    with pytest.raises(InvalidParameterError, match=r"`max_step_yaw` must be in \(0, 1\.5\]"):
        fs.check_plan(fs.straight(), {"max_step_yaw": 2.0})
    with pytest.raises(InvalidPlanError, match=r"`max_step_width` must be > min_step_width"):
        fs.check_plan(fs.straight(), {"min_step_width": 0.3, "max_step_width": 0.2})
    # a limit the plan reaches exactly is allowed (inclusive)
    fs.check_plan(fs.straight(2, 0.4))
    # the same plan passes with looser limits
    fs.check_plan(INFEASIBLE["too_long"][0], {"max_step_length": 1.0})


def test_generator_arguments_are_validated() -> None:
    with pytest.raises(InvalidParameterError, match=r"`radius` must be > step_width / 2"):
        fs.arc(0.05, 3)
    with pytest.raises(InvalidParameterError, match=r"`turn` must be"):
        fs.arc(1.0, 3, turn="up")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match=r"`max_yaw_step` must be > 0"):
        fs.turn_in_place(1.0, 0.0)
    with pytest.raises(InvalidPlanError, match=r"`step_length` must be in \(-1\.5, 1\.5\)"):
        fs.straight(3, 2.0)
    with pytest.raises(InvalidParameterError, match=r"`n` must be in \[1, 5000\]"):
        fs.side_steps(0, 0.1)


def test_to_json_is_the_documented_format() -> None:
    doc = json.loads(fs.straight(1).to_json())
    assert doc == {"initial_ds_time": 0.8, "final_ds_time": 2.0,
                   "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
                   "steps": [{"side": "right", "x": 0.1, "y": -0.1, "yaw": 0.0,
                              "step_time": 0.8, "swing_height": 0.05}]}  # fmt: skip


def test_generated_c_of_the_rules_is_the_function() -> None:
    codegen = pytest.importorskip("cpmodel.codegen")
    if not codegen.have_compiler():
        pytest.skip("needs a C compiler")
    rules = fs.build_footstep_rules()
    compiled = codegen.compile_function(rules)
    rng = np.random.default_rng(3)
    lim = np.array([0.4, 0.14, 0.4, 0.4, 5.0, 0.4])
    for _ in range(50):
        args = [rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3),
                float(rng.integers(0, 2)), rng.uniform(0.2, 2.0), lim, 0.22, 0.12]
        for a, b in zip(rules(*args), compiled(*args), strict=True):
            # the same operations in the same order, libm's sin/cos in both (measured: equal)
            np.testing.assert_array_equal(np.array(a), np.array(b))
