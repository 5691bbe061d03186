"""Tests of the MuJoCo biped plant: model, sensors and estimator, IK, state, walking, falls,
input validation, ZMP-lag identification and offscreen rendering.

Every check compares two independent computations (FT-sensor ZMP vs. contact forces,
kinematic COM estimate vs. the simulator's COM, IK vs. a hand-computed COM, a replayed
continuation vs. the original) or a documented requirement (the benchmark limits).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
import pytest

from cpmodel.biped import (
    BIPED_INPUT_NAMES,
    BIPED_INPUT_START,
    BIPED_OUTPUT_NAMES,
    MODEL_FOOT_LENGTH,
    MODEL_FOOT_WIDTH,
    BipedInputs,
    BipedParameters,
    BipedPlant,
    biped_xml,
    load_biped_model,
    simulate_biped,
)
from cpmodel.biped.ik import WholeBodyIK
from cpmodel.biped.zmp import ZmpController, ZmpControllerGains, combine_cops, foot_cop
from cpmodel.controllers import CapturePointController
from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import default_gait
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import CSV_COLUMNS, PushProfile, simulate_cp
from verification.biped.identification import identify_zmp_lag
from verification.biped.landing import landing_errors
from verification.metrics import compute_metrics

pytestmark = pytest.mark.mujoco


@pytest.fixture(scope="module")
def plant() -> BipedPlant:
    """One settled plant per module (tests that step it call reset() first)."""
    return BipedPlant()


def _inputs_from(o: object, push: tuple[float, float] = (0.0, 0.0)) -> BipedInputs:
    return BipedInputs(
        zmp_cmd=o.zmp_cmd, foot_left=o.foot_left, foot_right=o.foot_right,  # type: ignore[attr-defined]
        support=o.support, push_force=np.asarray(push),  # type: ignore[attr-defined]
    )  # fmt: skip


def _walk(plant: BipedPlant, n: int, t0: float = 0.0) -> list[np.ndarray]:
    """Drive ``plant`` with CPT on the default gait for n periods; outputs per period."""
    ctrl = CapturePointController(default_gait(), ControlMode.CPT)
    rows = []
    for k in range(n):
        y = plant.outputs()
        o = ctrl.step(t0 + k * 0.001, y.com, y.com_vel)
        y = plant.step(0.001, _inputs_from(o))
        rows.append(np.concatenate([y.com, y.com_vel, y.zmp, y.cp, [y.fallen]]))
    return rows


# ------------------------------------------------------------------------------ model
def test_model_from_package_data() -> None:
    m = load_biped_model()
    assert "cpwalk_biped" in biped_xml()
    # total mass of the DLR-Biped-like model: the issue asks for 40-60 kg
    assert 40.0 <= float(np.sum(m.body_mass)) <= 60.0
    hinge = m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
    assert int(np.sum(hinge)) == 12 and m.nu == 12
    assert np.all(m.jnt_limited[hinge]) and np.all(m.jnt_range[hinge, 0] < m.jnt_range[hinge, 1])
    assert np.all(m.actuator_forcelimited) and np.all(m.actuator_forcerange[:, 1] >= 100.0)
    assert set(m.actuator_trnid[:, 0]) == set(np.flatnonzero(hinge))  # one servo per joint
    sole = m.geom("l_sole")
    assert 2 * sole.size[0] == pytest.approx(MODEL_FOOT_LENGTH)
    assert 2 * sole.size[1] == pytest.approx(MODEL_FOOT_WIDTH)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("com_height", 0.5, "com_height"),
        ("com_height", float("nan"), "com_height"),
        ("gravity", -9.81, "gravity"),
        ("foot_length", 0.25, "foot_length"),
        ("foot_width", 0.10, "foot_width"),
        ("physics_timestep", 0.0003, "physics_timestep"),
        ("zmp_feedback", -1.0, "zmp_feedback"),
        ("com_bias", (0.6, 0.0), "com_bias"),
        ("fall_tilt", 2.0, "fall_tilt"),
        ("ik_iterations", 0, "ik_iterations"),
    ],
    ids=lambda v: str(v),
)
def test_bad_parameters(field: str, value: object, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        BipedParameters(**{field: value})  # type: ignore[arg-type]


def test_plan_and_controller_mismatch() -> None:
    with pytest.raises(InvalidParameterError, match="foot_length"):
        BipedParameters.for_plan(default_gait(foot_length=0.25))
    with pytest.raises(InvalidParameterError, match="controller"):
        simulate_biped(default_gait(), "mpc")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="com_height"):
        simulate_biped(default_gait(), "cpt", params=BipedParameters(com_height=0.78))


# ------------------------------------------------------------------------------ standing
def test_initial_state_at_rest(plant: BipedPlant) -> None:
    plant.reset()
    y = plant.outputs()
    est = plant.estimate()
    assert plant.time == 0.0 and not y.fallen
    # the settling corrects the servo deflection: estimated COM at (0, 0, com_height), at rest
    np.testing.assert_allclose(est["com"], [0.0, 0.0, 0.80], atol=1e-5)
    assert np.linalg.norm(est["com_vel"]) < 1e-5
    # both feet carry half the weight: 50.2 kg * 9.81 m/s^2 / 2, to 0.1 N
    np.testing.assert_allclose(est["normal_force"], 0.5 * 50.2 * 9.81, atol=0.1)
    assert set(y.as_dict()) == set(BIPED_OUTPUT_NAMES)


def test_standing_zmp_com_and_contact_forces(plant: BipedPlant) -> None:
    """At rest the ZMP is the COM's ground projection. Three independent computations: the
    FT-sensor ZMP, the kinematic COM estimate (IMU + encoders, stance feet at the plan) and
    the simulator's own COM and contact forces."""
    plant.reset()
    y, truth = plant.outputs(), plant.truth()
    # ZMP (FT sensors) vs COM estimate: static equilibrium, residual speed < 1e-5 m/s gives
    # |x - p| = z |xddot| / g far below 1e-5 m
    np.testing.assert_allclose(y.zmp, y.com, atol=1e-5)
    # FT ZMP vs centre of pressure of MuJoCo's contact forces (mj_contactForce): the soles
    # lie within 2 um of their planned positions, the sensors' world frame; 1 mm required
    np.testing.assert_allclose(y.zmp, truth.cop, atol=1e-5)
    # COM estimate vs MuJoCo's subtree COM: horizontally within 1e-5 m; vertically the soles
    # sink 0.2 mm into the soft contact, which the estimator (sole on z = 0) cannot know
    est = plant.estimate()["com"]
    np.testing.assert_allclose(est[:2], truth.com[:2], atol=1e-5)
    assert abs(est[2] - truth.com[2]) < 5e-4
    assert truth.torso_tilt < math.radians(0.1)


def test_ft_zmp_vs_contact_forces_after_walk() -> None:
    """Same comparison at the final rest pose of a walk (feet 0.1 m apart in x, weight
    shifted between them): the FT ZMP and the contact-force COP agree within 1 mm."""
    plant = BipedPlant()
    plan = default_gait()
    ctrl = CapturePointController(plan, ControlMode.CPT)
    n = round((plan.duration + 1.0) / 0.001)
    for k in range(n):
        y = plant.outputs()
        o = ctrl.step(k * 0.001, y.com, y.com_vel)
        plant.step(0.001, _inputs_from(o))
    y, truth = plant.outputs(), plant.truth()
    assert not y.fallen
    # residual sway < 1e-3 m/s and the soles' landing errors (< 1 mm) bound the difference;
    # measured 0.61 mm
    assert np.linalg.norm(y.zmp - truth.cop) < 1e-3
    # estimated vs true COM: the estimate is anchored at the planned footholds, the true
    # soles landed within 1 mm of them; measured 0.61 mm
    assert np.linalg.norm(plant.estimate()["com"][:2] - truth.com[:2]) < 2e-3


def test_foot_cop_recovers_a_point_force() -> None:
    """Sensor reading of a known ground force at a known sole point, transported by hand
    (rigid foot, static, with its weight): foot_cop returns that point and the normal force."""
    rng = np.random.default_rng(7)
    d, m_f, g = 0.08, 1.5, 9.81
    r_f = np.array([0.0, 0.0, -0.06])
    for _ in range(20):
        p_local = np.array([rng.uniform(-0.11, 0.11), rng.uniform(-0.06, 0.06), -d])
        f_ground = np.array([rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(50, 500)])
        weight = np.array([0.0, 0.0, -m_f * g])  # foot flat: sensor frame = world axes
        # static equilibrium of the foot about the sensor: f_s + f_ground + weight = 0 and
        # tau_s + p x f_ground + r_f x weight = 0 (f_s, tau_s: leg on foot)
        f_s = -f_ground - weight
        tau_s = -np.cross(p_local, f_ground) - np.cross(r_f, weight)
        pos = np.array([0.3, -0.1, d])
        cop, fz = foot_cop(f_s, tau_s, np.eye(3), pos, sensor_height=d, foot_mass=m_f,
                           foot_com=r_f, gravity=g)  # fmt: skip
        np.testing.assert_allclose(cop, pos + p_local, atol=1e-12)
        assert fz == pytest.approx(f_ground[2], abs=1e-9)


def test_combine_cops_weights_by_normal_force() -> None:
    cops = (np.array([0.0, 0.1, 0.0]), np.array([0.1, -0.1, 0.0]))
    zmp, ok = combine_cops(cops, (300.0, 100.0), 10.0)
    np.testing.assert_allclose(zmp, [0.025, 0.05], atol=1e-15)  # (300 p_L + 100 p_R) / 400
    assert ok
    zmp, ok = combine_cops(cops, (300.0, 5.0), 10.0)  # the unloaded right foot is left out
    np.testing.assert_allclose(zmp, [0.0, 0.1], atol=1e-15)
    assert ok
    assert not combine_cops(cops, (1.0, 2.0), 10.0)[1]  # no loaded foot


def test_zmp_controller_integrates_its_law() -> None:
    """One period of the documented law, integrated by hand (constant acceleration)."""
    w, ts, kz, tf = 3.5, 0.001, 3.0, 0.005
    zc = ZmpController(w, ts, ZmpControllerGains(kz, tf))
    zc.reset(np.array([0.01, -0.02]), np.array([0.0, 0.0]))
    zc.com_vel[:] = (0.1, 0.05)
    p_cmd, c_m, p_m = np.array([0.02, 0.0]), np.array([0.012, -0.018]), np.array([0.03, 0.01])
    pbar = (1 - math.exp(-ts / tf)) * p_m
    acc = w**2 * (c_m - p_cmd) + kz * w**2 * (pbar - p_cmd)
    x, v = zc.update(p_cmd, c_m, p_m)
    np.testing.assert_allclose(v, [0.1, 0.05] + acc * ts, rtol=1e-14)
    np.testing.assert_allclose(x, [0.01, -0.02] + np.array([0.1, 0.05]) * ts + 0.5 * acc * ts**2,
                               rtol=1e-14)  # fmt: skip


# ------------------------------------------------------------------------------ IK
def test_ik_reaches_random_targets() -> None:
    """Random feasible targets from a cold start; the reached COM is recomputed by hand from
    the body masses and positions (not MuJoCo's subtree COM the solver used)."""
    model = load_biped_model()
    ik = WholeBodyIK(model)
    rng = np.random.default_rng(2011)
    check = mujoco.MjData(model)
    for _ in range(25):
        fl = np.array([rng.uniform(-0.15, 0.15), rng.uniform(0.08, 0.14), rng.uniform(0, 0.06)])
        fr = np.array([rng.uniform(-0.15, 0.15), rng.uniform(-0.14, -0.08), 0.0])
        mid = 0.5 * (fl + fr)
        com = np.array([mid[0] + rng.uniform(-0.03, 0.03), mid[1] + rng.uniform(-0.03, 0.03),
                        rng.uniform(0.74, 0.82)])  # fmt: skip
        q0 = model.qpos0.copy()
        q0[2] = 0.85
        q0[[9, 10, 11, 15, 16, 17]] = (-0.5, 1.0, -0.5, -0.5, 1.0, -0.5)
        ik.set_qpos(q0)
        res = ik.solve(com, fl, fr, max_iterations=30, tolerance=1e-10)
        assert res.converged, res
        check.qpos[:] = res.qpos
        mujoco.mj_kinematics(model, check)
        c = (model.body_mass[:, None] * check.xipos).sum(0) / model.body_mass.sum()
        assert np.linalg.norm(c - com) < 1e-6  # 1 mm required; Newton converges to 1e-10
        for site, target in (("l_sole", fl), ("r_sole", fr)):
            assert np.linalg.norm(check.site_xpos[model.site(site).id] - target) < 1e-6
            # flat feet: the sole's z axis is vertical
            assert check.site_xmat[model.site(site).id][8] > 1.0 - 1e-12
        assert np.allclose(check.xquat[model.body("torso").id], [1, 0, 0, 0])  # upright
        lo, hi = model.jnt_range[1:, 0], model.jnt_range[1:, 1]
        assert np.all(res.qpos[7:] >= lo) and np.all(res.qpos[7:] <= hi)


def test_ik_unreachable_target_stays_finite() -> None:
    """A COM 0.95 m high is out of reach (straight legs: 0.882 m): the damped fallback keeps
    the configuration finite and within the joint limits and reports non-convergence."""
    model = load_biped_model()
    ik = WholeBodyIK(model)
    q0 = model.qpos0.copy()
    q0[2] = 0.85
    q0[[9, 10, 11, 15, 16, 17]] = (-0.5, 1.0, -0.5, -0.5, 1.0, -0.5)
    ik.set_qpos(q0)
    res = ik.solve(np.array([0.0, 0.0, 0.95]), np.array([0.0, 0.1, 0.0]),
                   np.array([0.0, -0.1, 0.0]), max_iterations=50)  # fmt: skip
    assert not res.converged and np.all(np.isfinite(res.qpos))
    lo, hi = model.jnt_range[1:, 0], model.jnt_range[1:, 1]
    assert np.all(res.qpos[7:] >= lo) and np.all(res.qpos[7:] <= hi)
    with pytest.raises(InvalidParameterError, match="com"):
        ik.solve(np.array([0.0, np.nan, 0.8]), np.zeros(3), np.zeros(3))


# ------------------------------------------------------------------------------ state / I/O
def test_state_round_trip_is_bitwise(plant: BipedPlant) -> None:
    plant.reset()
    _walk(plant, 900)  # into the first single support (swing foot in the air)
    state = plant.get_state()
    assert state.shape == (plant.state_size,)
    first = np.array(_walk(plant, 300, t0=0.9))
    after = plant.get_state()
    plant.set_state(state)
    second = np.array(_walk(plant, 300, t0=0.9))
    assert np.array_equal(first, second)
    assert np.array_equal(after, plant.get_state())
    # a second instance restored from the same state continues identically too
    other = BipedPlant()
    other.set_state(state)
    assert np.array_equal(np.array(_walk(other, 300, t0=0.9)), first)
    # reset() is the initial state
    plant.reset()
    np.testing.assert_array_equal(plant.get_state(), other._initial_state)


def test_step_with_mapping_and_longer_h(plant: BipedPlant) -> None:
    """A mapping of DESIGN names and h = 2 ms give the same as two 1 ms steps."""
    plant.reset()
    names = dict.fromkeys(BIPED_INPUT_NAMES, 0.0)
    names.update(foot_left_y=0.10, foot_right_y=-0.10, zmp_cmd_x=0.001)
    plant.step(0.002, names)
    s2 = plant.get_state()
    plant.reset()
    u = BipedInputs(np.array([0.001, 0.0]), np.array([0.0, 0.1, 0.0]), np.array([0.0, -0.1, 0.0]))
    plant.step(0.001, u)
    plant.step(0.001, u)
    assert np.array_equal(s2, plant.get_state())
    assert plant.time == pytest.approx(0.002, abs=1e-15)


@pytest.mark.parametrize("name", [n for n in BIPED_INPUT_NAMES if n != "support"])
@pytest.mark.parametrize("bad", [float("nan"), float("inf")], ids=["nan", "inf"])
def test_non_finite_input_is_named(plant: BipedPlant, name: str, bad: float) -> None:
    plant.reset()
    values = dict.fromkeys(BIPED_INPUT_NAMES, 0.0)
    values.update(foot_left_y=0.1, foot_right_y=-0.1)
    values[name] = bad
    with pytest.raises(InvalidParameterError, match=name):
        plant.step(0.001, values)
    assert plant.time == 0.0  # nothing was simulated


@pytest.mark.parametrize(
    ("h", "support", "match"),
    [(0.0015, 0, "h"), (-0.001, 0, "h"), (float("nan"), 0, "h"), (0.001, 3, "support"),
     (0.001, float("nan"), "support")],
)  # fmt: skip
def test_bad_step_arguments(plant: BipedPlant, h: float, support: float, match: str) -> None:
    plant.reset()
    values = dict.fromkeys(BIPED_INPUT_NAMES, 0.0)
    values["support"] = support
    with pytest.raises(InvalidParameterError, match=match):
        plant.step(h, values)


def test_bad_state_is_refused(plant: BipedPlant) -> None:
    with pytest.raises(InvalidParameterError, match="state"):
        plant.set_state(np.zeros(3))
    s = plant.get_state()
    s[5] = np.nan
    with pytest.raises(InvalidParameterError, match="state"):
        plant.set_state(s)


# ------------------------------------------------------------------------------ falls
def test_huge_push_is_reported_as_fall() -> None:
    plan = default_gait()
    push = PushProfile((3000.0, 1000.0), t_start=1.2, duration=0.1)  # 300 N s: far beyond
    res = simulate_biped(plan, "cpt", push=push, record_qpos=False)
    assert res.meta["fallen"] and res["fallen"][-1] == 1
    assert 1.2 < res.meta["fall_time"] < 2.0
    for name in ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y"):
        assert np.all(np.isfinite(res[name])), name
    # the run continued for 0.5 s after the fall (stop_on_fall), finite throughout
    assert res.time[-1] == pytest.approx(res.meta["fall_time"] + 0.5, abs=2e-3)


# ------------------------------------------------------------------------------ standing alone
#: Simulated time of the standalone test (issue 13: "tested over 60 s") [s].
STAND_TIME = 60.0


@pytest.mark.slow
def test_stands_alone_with_the_start_inputs() -> None:
    """Stepped with its start inputs (no controller) the plant holds its stance: the true COM
    (the simulator's, not the estimate the stance hold feeds back) stays above the stance
    midpoint, at rest, for 60 s."""
    plant = BipedPlant()
    u = BipedInputs.start()
    np.testing.assert_array_equal(u.to_array(), BIPED_INPUT_START)
    worst_com = worst_vel = 0.0
    for _ in range(round(STAND_TIME)):
        plant.step(1.0, u)
        truth = plant.truth()
        worst_com = max(worst_com, float(np.max(np.abs(truth.com[:2]))))
        worst_vel = max(worst_vel, float(np.max(np.abs(truth.com_vel[:2]))))
        assert not plant.fallen and plant.stance_hold
    assert plant.time == pytest.approx(STAND_TIME, abs=1e-9)
    # measured: |c_xy| <= 8.6e-8 m (the estimator's static offset), |v_xy| ~ 1e-9 m/s;
    # 1e-6 m and 1e-6 m/s: the COM has not moved (the run-away of a fixed ZMP command
    # reaches 1 m within 7 s, test below)
    assert worst_com < 1e-6
    assert worst_vel < 1e-6
    # the soles stayed at the initial stance
    truth = plant.truth()
    np.testing.assert_allclose(truth.sole_left[:2], [0.0, 0.10], rtol=0, atol=1e-4)
    np.testing.assert_allclose(truth.sole_right[:2], [0.0, -0.10], rtol=0, atol=1e-4)


def test_stance_hold_ends_with_the_first_controller_input(plant: BipedPlant) -> None:
    """A fixed commanded ZMP is an inverted pendulum: a command 1 nm off the start value ends
    the stance hold for good, and the plant tracks it until it falls (issue 13: at ~6.8 s)."""
    plant.reset()
    assert plant.stance_hold
    start = BIPED_INPUT_START
    plant.step_array(10, np.array(start))
    held = plant.get_state()
    assert plant.stance_hold
    # pushes are disturbances, not controller inputs: the hold goes on
    pushed = np.array(start)
    pushed[BIPED_INPUT_NAMES.index("push_force_x")] = 5.0
    plant.step_array(10, pushed)
    assert plant.stance_hold
    plant.reset()
    off = np.array(start)
    off[0] = 1e-9  # zmp_cmd_x
    plant.step_array(1, off)
    assert not plant.stance_hold
    plant.step_array(1, np.array(start))  # back at the start values: still tracking
    assert not plant.stance_hold
    for _ in range(10):
        plant.step_array(1000, np.array(start))
        if plant.fallen:
            break
    # measured: falls at 7.0 s (the run-away e^{omega t} of the 1e-7 m initial error)
    assert plant.fallen and 6.0 < plant.time < 8.0
    # the flag is part of the state, and reset() holds again
    plant.set_state(held)
    assert plant.stance_hold
    plant.reset()
    assert plant.stance_hold and plant.time == 0.0


# ------------------------------------------------------------------------------ walking
@pytest.mark.slow
@pytest.mark.parametrize("controller", ["cpt", "cps", "preview"])
def test_benchmark_walk(controller: str, biped_benchmark_walk: Callable[[str], Any]) -> None:
    """The paper's benchmark (5 steps of 10 cm, 0.8 s, rest) on the multibody biped.

    The issue's requirements (no fall, torso tilt < 10 deg, every foot within 2 cm of its
    foothold, final COM within 3 cm of the rest point and at rest) with bounds a few times
    the values measured at k_z = 3 (CPT / CPS / preview, 1 s after the plan): max tilt
    0.28 / 0.21 / 0.09 deg, max landing error 0.91 / 0.89 / 0.79 mm, final true COM
    0.61 / 0.70 / 0.55 mm from the rest point, final estimated COM error 1.0 / 1.0 / 1.3 um,
    final speed 3.7 / 3.6 / 4.4 um/s, COM estimate within 1.10 / 1.18 / 1.03 mm of the true COM.
    """
    plan = default_gait()
    # simulate_biped(plan, controller, extra_time=1.0, record_qpos=False) with the default
    # BipedParameters.for_plan(plan), shared with the golden test (tests/conftest.py)
    res = biped_benchmark_walk(controller)
    assert set(CSV_COLUMNS) <= set(res.columns)
    assert not res.meta["fallen"]
    assert np.max(res["torso_tilt"]) < math.radians(1.0)  # measured <= 0.28 deg
    errors = landing_errors(res)
    assert len(errors) == plan.params.n_steps and np.max(errors) < 3e-3  # measured <= 0.91 mm
    true_final = np.array([res["com_true_x"][-1], res["com_true_y"][-1]])
    assert np.linalg.norm(true_final - plan.rest_point) < 2e-3  # measured <= 0.70 mm
    metrics = compute_metrics(res)  # the LIP benchmark metrics work on biped runs
    # measured <= 1.3e-6 m and <= 4.4e-6 m/s (the estimate is anchored at the footholds)
    assert metrics.final_com_error < 5e-6 and metrics.final_com_speed < 2e-5
    assert metrics.stable
    # the kinematic COM estimate vs the simulator's COM over the walk: measured <= 1.18 mm
    err = np.hypot(res["com_x"] - res["com_true_x"], res["com_y"] - res["com_true_y"])
    assert np.max(err) < 3e-3


# ------------------------------------------------------------------------------ ZMP lag
def test_identify_zmp_lag_on_a_known_lag() -> None:
    """The fit recovers the lag of the LIP plant with eq. (24), T = 30 ms."""
    res = simulate_cp(default_gait(), ControlMode.CPT, plant=LipPlantParameters(zmp_lag=0.03))
    fit = identify_zmp_lag(res)
    assert fit.T == pytest.approx(0.03, abs=1e-4)
    assert fit.r_squared > 0.9999
    with pytest.raises(InvalidParameterError, match="t_min"):
        identify_zmp_lag(res, t_min=100.0)


# ------------------------------------------------------------------------------ rendering
def test_render_gif_and_key_frames(tmp_path: object) -> None:
    from cpmodel.biped.render import available_backend, render_frames, write_gif, write_key_frames

    if available_backend() is None:
        pytest.skip("no headless OpenGL (EGL/OSMesa); apt-get install libegl1 libgl1 libosmesa6")
    plant = BipedPlant()
    q = np.array([plant.data.qpos.copy() for _ in range(3)])
    q[1, 0] += 0.1  # shifted robot: a different picture
    frames = render_frames(q, width=96, height=72)
    assert frames.shape == (3, 72, 96, 3) and frames.dtype == np.uint8
    assert frames[0].std() > 5.0  # not a blank image
    assert np.abs(frames[0].astype(int) - frames[1]).sum() > 0  # the robot moved
    gif = write_gif(frames, tmp_path / "walk.gif", fps=10)  # type: ignore[operator]
    pngs = write_key_frames(frames, np.array([0.0, 0.5, 1.0]), tmp_path)  # type: ignore[arg-type]
    assert gif.stat().st_size > 1000 and gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    assert len(pngs) == 3 and all(p.read_bytes()[:4] == b"\x89PNG" for p in pngs)
    with pytest.raises(InvalidParameterError, match="qpos"):
        render_frames(q[:, :7])
