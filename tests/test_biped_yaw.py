"""Foot yaw on the multibody biped (issue 15): inputs, IK, ZMP, fall test, limits, a turn.

Second computations: sole and torso yaws are measured from MuJoCo's frames (``site_xmat``,
``xquat``) with ``arctan2`` here, not with the code under test; the hip yaw joints against
the documented rule (hip yaw = foot yaw - torso yaw); the FT-sensor ZMP against a hand-made
static wrench and against MuJoCo's contact forces; the step limits against a model whose MJCF
was edited; the FMU against the in-process plant.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cpmodel.biped import (
    BIPED_INPUT_NAMES,
    JOINT_MARGIN,
    BipedInputs,
    BipedPlant,
    WholeBodyIK,
    biped_xml,
    foot_cop,
    load_biped_model,
    reachable_step_box,
    sole_poses,
    stance_reach,
    step_limits,
    support_polygon,
    torso_yaw,
    yaw_difference,
)
from cpmodel.errors import InvalidParameterError
from cpmodel.polygon import polygon_margin, rectangle
from tests.biped_commands import drive_rows, quasi_static_step

pytestmark = pytest.mark.mujoco

STANCE = np.array([[0.0, 0.10, 0.0, 0.0], [0.0, -0.10, 0.0, 0.0]])  # x, y, z, yaw per foot


def _yaw_of(xmat: np.ndarray) -> float:
    """Heading of a frame's x axis in the floor plane (independent of cpmodel.biped.soles)."""
    r = np.reshape(xmat, (3, 3))
    return float(np.arctan2(r[1, 0], r[0, 0]))


def _torso_yaw_of(quat: np.ndarray) -> float:
    w, x, y, z = quat
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _cold_ik(model: mujoco.MjModel) -> WholeBodyIK:
    ik = WholeBodyIK(model)
    q0 = model.qpos0.copy()
    q0[2] = 0.85
    q0[[9, 10, 11, 15, 16, 17]] = (-0.5, 1.0, -0.5, -0.5, 1.0, -0.5)
    ik.set_qpos(q0)
    return ik


# ------------------------------------------------------------------------------ interface
def test_yaw_inputs_are_appended() -> None:
    """The two yaw inputs come last (value references of the older inputs unchanged) and
    default to 0 in the record and in a mapping without them."""
    assert BIPED_INPUT_NAMES[-2:] == ("foot_left_yaw", "foot_right_yaw")
    assert BIPED_INPUT_NAMES[:11] == (
        "zmp_cmd_x", "zmp_cmd_y", "foot_left_x", "foot_left_y", "foot_left_z",
        "foot_right_x", "foot_right_y", "foot_right_z", "support", "push_force_x",
        "push_force_y")  # fmt: skip
    u = BipedInputs(np.zeros(2), np.zeros(3), np.zeros(3))
    assert u.to_array().shape == (13,) and np.all(u.to_array()[11:] == 0.0)
    values = dict.fromkeys(BIPED_INPUT_NAMES[:9], 0.0) | {"foot_left_yaw": 0.25}
    arr = BipedInputs.from_mapping(values).to_array()
    assert arr[11] == 0.25 and arr[12] == 0.0
    with pytest.raises(InvalidParameterError, match="foot_right_yaw"):
        BipedInputs(np.zeros(2), np.zeros(3), np.zeros(3), foot_right_yaw="x").to_array()  # type: ignore[arg-type]


def test_fmu_value_references_stable() -> None:
    """In the FMU the yaw inputs come after every older variable of BipedPlant and only the
    contact outputs (issue 10, later still), the stabilizer switch and the torque-control
    switch (last) after them: every older variable keeps its value reference (its position
    in the table)."""
    from fmu._slave_common import value_references
    from fmu.interface import variables_of

    vrs = value_references("BipedPlant")
    names = [v.name for v, _ in variables_of("BipedPlant")]
    assert names[-6:] == ["foot_left_yaw", "foot_right_yaw", "contact_left", "contact_right",
                          "stabilizer", "torque_control"]  # fmt: skip
    assert (vrs["foot_left_yaw"], vrs["foot_right_yaw"]) == (len(names) - 6, len(names) - 5)
    by_name = {v.name: (v, c) for v, c in variables_of("BipedPlant")}
    assert by_name["foot_left_yaw"][0].unit == "rad" and by_name["foot_left_yaw"][1] == "input"


# ------------------------------------------------------------------------------ yaw rules
def test_torso_yaw_is_the_mean_on_the_circle() -> None:
    assert torso_yaw(0.0, 0.0) == 0.0  # exactly: the yaw-0 plant is unchanged
    assert torso_yaw(0.3, 0.0) == pytest.approx(0.15, abs=1e-15)
    assert torso_yaw(0.3, -0.3) == pytest.approx(0.0, abs=1e-15)
    # feet at +-(pi - 0.1) both point backwards: the torso too (a raw mean would give 0)
    t = torso_yaw(math.pi - 0.1, -math.pi + 0.1)
    assert abs(yaw_difference(t, math.pi)) < 1e-12
    # plans that have turned several times: only the angles modulo 2 pi matter
    assert abs(yaw_difference(torso_yaw(0.3 + 4 * math.pi, 0.0), 0.15)) < 1e-12
    assert yaw_difference(0.1, 0.1 + 2 * math.pi) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize(
    ("yaw_left", "yaw_right"),
    [(0.3, 0.0), (0.0, -0.3), (0.5, 0.5), (-0.4, 0.2), (math.pi - 0.2, -math.pi + 0.2)],
    ids=["left+0.3", "right-0.3", "both+0.5", "toe-in", "around-pi"],
)  # fmt: skip
def test_ik_tracks_sole_yaw(yaw_left: float, yaw_right: float) -> None:
    """IK at a turning stance from a cold start: converges, the soles' yaws (from their
    site frames) are the targets, flat, the torso upright at the feet's mean yaw, and each
    hip yaw joint is the foot's yaw relative to the torso."""
    model = load_biped_model()
    ik = _cold_ik(model)
    c, s = math.cos(torso_yaw(yaw_left, yaw_right)), math.sin(torso_yaw(yaw_left, yaw_right))
    # feet at +-0.1 m across the torso's heading
    fl, fr = np.array([-0.1 * s, 0.1 * c, 0.0]), np.array([0.1 * s, -0.1 * c, 0.0])
    com = np.array([0.0, 0.0, 0.79])
    res = ik.solve(com, fl, fr, foot_left_yaw=yaw_left, foot_right_yaw=yaw_right,
                   max_iterations=60, tolerance=1e-11)  # fmt: skip
    assert res.converged, res
    check = mujoco.MjData(model)
    check.qpos[:] = res.qpos
    mujoco.mj_kinematics(model, check)
    for site, pos, yaw in (("l_sole", fl, yaw_left), ("r_sole", fr, yaw_right)):
        sid = model.site(site).id
        assert abs(yaw_difference(_yaw_of(check.site_xmat[sid]), yaw)) < 1e-9  # converged 1e-11
        assert check.site_xmat[sid][8] > 1.0 - 1e-12  # flat
        assert np.linalg.norm(check.site_xpos[sid] - pos) < 1e-9
    tq = check.xquat[model.body("torso").id]
    assert abs(yaw_difference(_torso_yaw_of(tq), torso_yaw(yaw_left, yaw_right))) < 1e-12
    assert math.hypot(tq[1], tq[2]) < 1e-15  # upright: no roll/pitch component
    half = 0.5 * yaw_difference(yaw_left, yaw_right)
    hip = {n: res.qpos[7 + model.joint(n).id - 1] for n in ("l_hip_yaw", "r_hip_yaw")}
    assert hip["l_hip_yaw"] == pytest.approx(half, abs=1e-9)
    assert hip["r_hip_yaw"] == pytest.approx(-half, abs=1e-9)


# ------------------------------------------------------------------------------ limits
def test_step_limits_come_from_the_mjcf() -> None:
    """Edit the hip yaw ranges in the MJCF text: the limits follow (they are read, not
    retyped); the reference model's ±0.6 rad hips allow ±1.2 rad between the feet."""
    lim = step_limits()
    assert lim.hip_yaw_left == (-0.6, 0.6) and lim.hip_yaw_right == (-0.6, 0.6)
    assert lim.relative_yaw == (-1.2, 1.2)
    assert (lim.hip_offset, lim.leg_length, lim.sole_height) == pytest.approx((0.10, 0.88, 0.08))
    xml = biped_xml()
    xml = xml.replace('name="l_hip_yaw" axis="0 0 1" range="-0.6 0.6"',
                      'name="l_hip_yaw" axis="0 0 1" range="-0.3 0.8"')  # fmt: skip
    edited = step_limits(mujoco.MjModel.from_xml_string(xml))
    assert edited.hip_yaw_left == (-0.3, 0.8)
    # left hip q_L = d/2 in [-0.3, 0.8], right hip -d/2 in [-0.6, 0.6]
    assert edited.relative_yaw == pytest.approx((-0.6, 1.2))
    assert lim.relative_yaw_ok(1.0, 0.0) and not lim.relative_yaw_ok(1.15, 0.0)
    assert lim.relative_yaw_ok(math.pi - 0.4, -math.pi + 0.4)  # wrapped: 0.8 rad apart


def test_stance_reach_at_the_hip_yaw_limit() -> None:
    """The IK reaches relative yaws up to the hip range minus the joint margin and not
    beyond: the bound of BipedStepLimits is the IK's."""
    hi = step_limits().relative_yaw[1]
    inside = stance_reach((0.0, 0.10, hi - 2 * JOINT_MARGIN - 0.01), (0.0, -0.10, 0.0))
    assert inside.reachable and inside.joint == "l_hip_yaw"
    assert inside.margin == pytest.approx(JOINT_MARGIN + 0.005, abs=1e-9)
    beyond = stance_reach((0.0, 0.10, hi + 0.05), (0.0, -0.10, 0.0))
    assert not beyond.reachable and beyond.joint == "l_hip_yaw" and beyond.margin == 0.0
    assert beyond.residual > 1e-3  # the clamped hip cannot turn the sole: 0.025 rad left
    with pytest.raises(InvalidParameterError, match="foot_left"):
        stance_reach((0.0, np.nan, 0.0), (0.0, -0.1, 0.0))


def test_reachable_step_box() -> None:
    """Bisection bounds: reachable at the bound, not one resolution beyond; a lower COM
    bends the knees more and reaches further forward."""
    box = reachable_step_box(0.80)
    h = 0.5 * box.max_step_length
    w = 0.5 * box.step_width
    assert stance_reach((h, w, 0.0), (-h, -w, 0.0)).reachable
    h2 = h + box.resolution
    assert not stance_reach((h2, w, 0.0), (-h2, -w, 0.0)).reachable
    wide = 0.5 * (box.max_step_width + box.resolution)
    assert not stance_reach((0.0, wide, 0.0), (0.0, -wide, 0.0)).reachable
    # the benchmark's 0.10 m steps at 0.20 m width are well inside (measured 0.81 m); two
    # straight legs (0.88 m hip to ankle each) cannot span more than 1.76 m
    assert 0.10 < box.max_step_length < 2 * step_limits().leg_length
    assert reachable_step_box(0.72).max_step_length > box.max_step_length


# ------------------------------------------------------------------------------ ZMP
@pytest.mark.parametrize("yaw", [0.3, -1.0, 2.5])
def test_foot_cop_of_a_rotated_foot(yaw: float) -> None:
    """A known ground force at a known point of a rotated sole, transported to the sensor by
    hand (rigid foot, static, with its weight): foot_cop returns the point in the world."""
    rng = np.random.default_rng(15)
    d, m_f, g = 0.08, 1.5, 9.81
    r_f = np.array([0.0, 0.0, -0.06])
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    pos = np.array([0.4, -0.2, d])
    for _ in range(10):
        p_local = np.array([rng.uniform(-0.11, 0.11), rng.uniform(-0.06, 0.06), -d])
        f_world = np.array([rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(50, 500)])
        f_ground = rot.T @ f_world  # in the sensor (foot) frame
        weight = rot.T @ np.array([0.0, 0.0, -m_f * g])
        f_s = -f_ground - weight  # leg on foot, sensor frame (static equilibrium)
        tau_s = -np.cross(p_local, f_ground) - np.cross(r_f, weight)
        cop, fz = foot_cop(f_s, tau_s, rot, pos, sensor_height=d, foot_mass=m_f, foot_com=r_f,
                           gravity=g)  # fmt: skip
        expected = pos + rot @ p_local
        np.testing.assert_allclose(cop, expected, atol=1e-12)
        assert fz == pytest.approx(f_world[2], abs=1e-9)
        # and the point lies in the rotated footprint (polygon of cpmodel.polygon)
        assert polygon_margin(cop[:2], rectangle(pos[:2], 0.22, 0.12, yaw)) >= -1e-12


def test_support_polygon_of_rotated_soles() -> None:
    """One foot: its rotated rectangle; two feet: their hull, with the corners of both
    rectangles inside or on it."""
    one = support_polygon([[0.1, 0.2, 0.0, 0.4]])
    np.testing.assert_allclose(np.sort(one, axis=0),
                               np.sort(rectangle([0.1, 0.2], 0.22, 0.12, 0.4), axis=0),
                               atol=1e-15)  # fmt: skip
    feet = [[0.0, 0.1, 0.0, 0.5], [0.05, -0.1, 0.0, -0.3]]
    hull = support_polygon(feet)
    for x, y, _z, yaw in feet:
        assert np.all(polygon_margin(rectangle([x, y], 0.22, 0.12, yaw), hull) >= -1e-12)
    assert 4 <= len(hull) <= 8
    with pytest.raises(InvalidParameterError, match="poses"):
        support_polygon([[0.0, 0.0]])


def test_drive_rows_from_a_table() -> None:
    """Rows given as columns (e.g. a controller's recorded outputs) step the plant exactly as
    the same inputs through BipedPlant.step; missing yaw/push columns are 0."""
    n = 120
    table = {"zmp_cmd_x": np.linspace(0.0, 0.004, n), "zmp_cmd_y": np.zeros(n),
             "support": np.zeros(n), "foot_left_x": np.zeros(n), "foot_left_y": np.full(n, 0.1),
             "foot_left_z": np.zeros(n), "foot_right_x": np.zeros(n),
             "foot_right_y": np.full(n, -0.1), "foot_right_z": np.zeros(n),
             "foot_left_yaw": np.linspace(0.0, 0.01, n)}  # fmt: skip
    a, b = BipedPlant(), BipedPlant()
    run = drive_rows(a, table)
    for k in range(n):
        b.step(0.001, BipedInputs(np.array([table["zmp_cmd_x"][k], 0.0]), np.array([0, 0.1, 0]),
                                  np.array([0, -0.1, 0]), foot_left_yaw=table["foot_left_yaw"][k]))
    assert np.array_equal(a.get_state(), b.get_state())
    assert run.inputs.shape == (n, 13) and np.all(run.inputs[:, 12] == 0.0)
    np.testing.assert_allclose(run.time[-1], n * 0.001, rtol=1e-12)
    assert run.soles.shape == (n, 2, 4) and not run.fallen


# ------------------------------------------------------------------------------ a turn
@pytest.fixture(scope="module")
def turned() -> tuple[BipedPlant, object, object]:
    """The biped turned in place by 0.3 rad: two quasi-static steps (left foot, then right
    foot to yaw 0.3), each under the CP law with the ZMP clamped into the rotated soles."""
    plant = BipedPlant()
    yaw = 0.3
    src, n = quasi_static_step("right", STANCE, [0.0, 0.10, 0.0, yaw])
    first = drive_rows(plant, src, n)
    feet = STANCE.copy()
    feet[0, 3] = yaw
    src, n = quasi_static_step("left", feet, [0.0, -0.10, 0.0, yaw], final_hold=2.0)
    second = drive_rows(plant, src, n)
    return plant, first, second


@pytest.mark.slow
def test_turn_in_place(turned: tuple[BipedPlant, object, object]) -> None:
    """No fall; each sole reaches its commanded yaw within 1° (measured: 0.040° after the
    first step, 0.007° at the end), the torso turns with the feet, upright (0.023°)."""
    plant, first, second = turned
    assert not first.fallen and not second.fallen  # type: ignore[attr-defined]
    model_site = plant.model.site("l_sole").id
    # after the first step: left sole at 0.3, right still at 0, torso at the mean 0.15
    end1 = first.soles[-1]  # type: ignore[attr-defined]
    assert abs(math.degrees(end1[0, 3] - 0.3)) < 1.0
    assert abs(math.degrees(end1[1, 3])) < 1.0
    d = plant.data
    assert abs(math.degrees(_yaw_of(d.site_xmat[model_site]) - 0.3)) < 1.0
    assert abs(math.degrees(_yaw_of(d.site_xmat[plant.model.site("r_sole").id]) - 0.3)) < 1.0
    assert abs(math.degrees(_torso_yaw_of(d.xquat[plant.torso_body]) - 0.3)) < 1.0
    assert plant.torso_tilt() < math.radians(0.5)  # the yaw is not read as tilt


@pytest.mark.slow
def test_turn_zmp_and_rest(turned: tuple[BipedPlant, object, object]) -> None:
    """FT-sensor ZMP with rotated feet: at rest it is the analytic CoP of the static robot
    (the COM's ground projection) and MuJoCo's contact-force CoP, inside the rotated support
    polygon; during the steps the measured ZMP stays in the polygon of the actual soles."""
    plant, first, second = turned
    y, truth = plant.outputs(), plant.truth()
    # at rest in the final double support: measured |v| = 0.12 mm/s after 2 s of hold
    assert np.linalg.norm(y.com_vel) < 5e-4
    # static: the ZMP is the COM's ground projection. In the robot's frame (the estimate is
    # anchored at the commanded soles): measured 0.064 mm apart (residual |xddot| z / g)
    np.testing.assert_allclose(y.zmp, plant.estimate()["com"][:2], atol=2e-4)
    # in the simulator's frame: the contact-force CoP and the true COM, measured 0.089 mm
    # apart; the FT ZMP is 0.32 mm from the CoP, the landing error of the soles (the
    # estimator places them at their commanded positions)
    np.testing.assert_allclose(truth.cop, truth.com[:2], atol=2e-4)
    np.testing.assert_allclose(y.zmp, truth.cop, atol=1e-3)
    poly = support_polygon(sole_poses(plant.model, plant.data))
    assert polygon_margin(y.zmp, poly) > 0.1  # well inside the rotated hull: measured 0.123 m
    for run in (first, second):
        for k in range(0, len(run.time), 50):  # type: ignore[attr-defined]
            u, soles = run.inputs[k], run.soles[k]  # type: ignore[attr-defined]
            loaded = [soles[i] for i in (0, 1) if u[8] == 0 or u[8] == i + 1]
            zmp = run.outputs[k].zmp  # type: ignore[attr-defined]
            # quasi-static: the ZMP stays well inside (smallest margin measured 36 mm)
            assert polygon_margin(zmp, support_polygon(loaded)) > 0.02, (k, zmp)


@pytest.mark.slow
def test_fall_test_with_rotated_soles(turned: tuple[BipedPlant, object, object]) -> None:
    """Standing on the rotated soles the fall test stays quiet; a large lateral push in the
    turned frame topples the robot and latches ``fallen`` (the test is the torso tilt and the
    COM height, which do not depend on the yaw)."""
    plant = turned[0]
    state = plant.get_state()
    feet = sole_poses(plant.model, plant.data)
    row = {"zmp_cmd_x": 0.0, "zmp_cmd_y": 0.0, "support": 0.0,
           "foot_left_x": feet[0, 0], "foot_left_y": feet[0, 1], "foot_left_z": 0.0,
           "foot_left_yaw": 0.3, "foot_right_x": feet[1, 0], "foot_right_y": feet[1, 1],
           "foot_right_z": 0.0, "foot_right_yaw": 0.3}  # fmt: skip
    ys = [plant.step(0.001, row) for _ in range(100)]
    assert not any(y.fallen for y in ys)
    # 2000 N for 0.1 s across the turned feet (200 N s: far beyond recovery), then 1 s
    push = {**row, "push_force_x": -2000.0 * math.sin(0.3),
            "push_force_y": 2000.0 * math.cos(0.3)}  # fmt: skip
    ys = [plant.step(0.001, push) for _ in range(100)] + [plant.step(0.001, row)
                                                          for _ in range(1000)]  # fmt: skip
    assert any(y.fallen for y in ys) and plant.fallen
    assert all(np.all(np.isfinite(y.com)) for y in ys)
    plant.set_state(state)  # the module fixture stays as it was


@pytest.mark.slow
def test_state_round_trip_while_turning() -> None:
    """The saved state covers the yaw (the IK's torso yaw comes from the inputs): a run
    restored mid-swing continues bitwise."""
    plant = BipedPlant()
    src, n = quasi_static_step("right", STANCE, [0.0, 0.10, 0.0, 0.3])
    drive_rows(plant, src, 2200)  # into the swing (it starts at 1.8 s)
    row = src(plant.time, plant.outputs(), plant)
    assert row["support"] == 2 and row["foot_left_yaw"] > 0.0
    state = plant.get_state()
    a = [plant.step(0.001, row).com.copy() for _ in range(50)]
    s_a = plant.get_state()
    plant.set_state(state)
    b = [plant.step(0.001, row).com.copy() for _ in range(50)]
    assert np.array_equal(np.array(a), np.array(b))
    assert np.array_equal(s_a, plant.get_state())
    assert n > 2200


@pytest.mark.fmu
def test_biped_fmu_yaw_input(fmu_dir: Path) -> None:
    """The BipedPlant FMU takes foot_left_yaw: a slow yaw command of the standing robot's
    left sole gives bitwise the in-process plant's outputs, and not those of yaw 0."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    directory = extract(str(fmu_dir / "BipedPlant.fmu"))
    md = read_model_description(directory)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=directory, modelIdentifier="BipedPlant",
                    instanceName="yaw")  # fmt: skip
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        ref, flat = BipedPlant(), BipedPlant()
        outs = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
        stance = {"zmp_cmd_x": 0.0, "zmp_cmd_y": 0.0, "support": 0, "foot_left_x": 0.0,
                  "foot_left_y": 0.10, "foot_left_z": 0.0, "foot_right_x": 0.0,
                  "foot_right_y": -0.10, "foot_right_z": 0.0}  # fmt: skip
        diff = 0.0
        for k in range(200):
            yaw = 1e-4 * k  # 0.02 rad after 0.2 s: the loaded sole twists slightly
            fmu.setReal([vr["foot_left_yaw"]], [yaw])
            fmu.doStep(k * 0.001, 0.001)
            y_ref = ref.step(0.001, {**stance, "foot_left_yaw": yaw}).as_dict()
            y_flat = flat.step(0.001, stance).as_dict()
            got = fmu.getReal([vr[n] for n in outs])
            assert got == [y_ref[n] for n in outs], k
            diff = max(diff, max(abs(y_ref[n] - y_flat[n]) for n in outs))
        # the yaw reached the plant: twisting the loaded sole by 0.02 rad against the floor's
        # friction moves the ZMP by 7.8 mm (measured in process)
        assert diff > 1e-3
        fmu.terminate()
    finally:
        fmu.freeInstance()


# ------------------------------------------------------------------------------ figures
def test_top_view_draws_rotated_soles() -> None:
    """The top view draws a biped run's true soles rotated by their recorded yaw (and the
    plan's footholds as before): the patch vertices are the rotated rectangles."""
    from dataclasses import replace

    from cpmodel.cp_control import ControlMode
    from cpmodel.gait import default_gait
    from cpmodel.simulation import simulate_cp
    from verification.bench_figures import top_view_figure

    plan = default_gait()
    run = simulate_cp(plan, ControlMode.CPT)
    n = len(run.time)
    cols = dict(run.columns)
    yaw_l, yaw_r = 0.3, -0.2
    for side, y, yaw in (("left", 0.1, yaw_l), ("right", -0.1, yaw_r)):
        cols[f"sole_{side}_x"] = np.zeros(n)
        cols[f"sole_{side}_y"] = np.full(n, y)
        cols[f"sole_{side}_yaw"] = np.full(n, yaw)
    fig = top_view_figure({"cpt": replace(run, columns=cols)}, "test")
    verts = [np.asarray(p.get_xy())[:4] for p in fig.axes[0].patches]

    def drawn(rect: np.ndarray) -> bool:
        return any(v.shape == rect.shape and np.allclose(v, rect, atol=1e-12) for v in verts)

    assert drawn(rectangle([0.0, 0.1], 0.22, 0.12, yaw_l))
    assert drawn(rectangle([0.0, -0.1], 0.22, 0.12, yaw_r))
    for side, centre in plan.footholds:
        assert drawn(rectangle(centre[:2], 0.22, 0.12, 0.0)), (side, centre)


def test_landing_yaw_errors_wrap() -> None:
    """One error per landed foot: true minus commanded yaw at mid-stance, wrapped (a sole at
    pi - 0.01 commanded at -pi + 0.01 is 0.02 rad off, not 2 pi - 0.02)."""
    from dataclasses import replace

    from cpmodel.cp_control import ControlMode
    from cpmodel.gait import default_gait
    from cpmodel.simulation import simulate_cp
    from verification.biped.landing import landing_errors, landing_yaw_errors

    plan = default_gait()
    run = simulate_cp(plan, ControlMode.CPT)
    n = len(run.time)
    cols = dict(run.columns)
    for side in ("left", "right"):
        cols[f"sole_{side}_x"] = run[f"foot_{side}_x"].copy()
        cols[f"sole_{side}_y"] = run[f"foot_{side}_y"].copy()
        cols[f"foot_{side}_yaw"] = np.full(n, -math.pi + 0.01)
        cols[f"sole_{side}_yaw"] = np.full(n, math.pi - 0.01)
    errors = landing_yaw_errors(replace(run, columns=cols))
    assert len(errors) == plan.params.n_steps == len(landing_errors(replace(run, columns=cols)))
    np.testing.assert_allclose(errors, -0.02, atol=1e-12)
