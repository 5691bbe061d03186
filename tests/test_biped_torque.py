"""Tests of the biped's torque control (:mod:`cpmodel.biped.plant` "Torque control").

Checks: parameter validation; with torque control every benchmark controller walks the
benchmark and ends at rest; under a forward push that puts the commanded ZMP on the stance
sole's toe, the measured centre of pressure (FT sensors) stays inside the sole and the sole
stays flat, where the position-controlled plant tips it about its toe; with step adjustment
the biped survives the issue's forward target (250 N for 0.1 s) that it cannot take with
fixed footholds; the FMU parameter is the in-process one (pythonfmu and native); the state
restores bit for bit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cpmodel.biped import BipedParameters, BipedPlant, simulate_biped
from cpmodel.biped.model import biped_gait
from cpmodel.controllers import CapturePointController
from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitParameters, GaitPlan
from cpmodel.simulation import PushProfile
from tests.biped_commands import assert_replays, controller_inputs

pytestmark = pytest.mark.mujoco


def _plan(adjustment: str = "fixed") -> GaitPlan:
    from dataclasses import replace

    return GaitPlan.from_parameters(replace(biped_gait(GaitParameters()),
                                            step_adjustment=adjustment))  # fmt: skip


def _push(plan: GaitPlan, force: float, direction: tuple[float, float] = (1.0, 0.0)
          ) -> PushProfile:
    """A 0.1 s push on the torso centred in the middle of step 2 (right support)."""
    ph = plan.phases[2]
    return PushProfile((force * direction[0], force * direction[1]),
                       ph.t_start + 0.5 * ph.duration - 0.05, 0.1)  # fmt: skip


def _torque(plan: GaitPlan, on: bool = True) -> BipedParameters:
    return BipedParameters.for_plan(plan, torque_control=on)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("torque_control", 1),
        ("balance_height_stiffness", -1.0),
        ("balance_height_damping", float("nan")),
        ("balance_torso_stiffness", 2e4),
        ("balance_torso_damping", -0.1),
        ("swing_servo_share", 0.0),
        ("swing_servo_share", 1.5),
        ("cop_margin", 0.06),
        ("cop_margin", -0.01),
    ],
)
def test_bad_torque_control_parameters(field: str, value: object) -> None:
    with pytest.raises(InvalidParameterError, match=field):
        BipedParameters(**{field: value})  # type: ignore[arg-type]


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["cpt", "cps", "preview"])
def test_undisturbed_walk_with_torque_control(controller: str) -> None:
    """The benchmark walk: no fall, the torso upright (measured tilt below 0.008 rad), the
    CP error below 1.5 cm at every sample (measured 0.9-1.2 cm; 1.1-1.6 cm with position
    control), at rest at the end with the CP within 1 mm of the final feet's midpoint
    (measured < 1e-4 m)."""
    plan = _plan()
    res = simulate_biped(plan, controller, params=_torque(plan),  # type: ignore[arg-type]
                         extra_time=1.0, record_qpos=False)  # fmt: skip
    c = res.columns
    assert not res.meta["fallen"]
    assert np.max(c["torso_tilt"]) < 0.02
    assert res.max_cp_error() < 0.015
    feet = plan.records[-1, 2:8]
    mid = 0.5 * (feet[0:2] + feet[3:5])
    assert np.hypot(c["com_vx"][-1], c["com_vy"][-1]) < 0.01
    assert np.hypot(c["cp_x"][-1] - mid[0], c["cp_y"][-1] - mid[1]) < 0.001


@pytest.mark.slow
def test_centre_of_pressure_stays_in_the_sole() -> None:
    """CPT, fixed footholds, 200 N forward: during the push CPT commands the ZMP at the
    stance sole's toe (x = 0.21 m). With torque control the measured ZMP (FT sensors) stays
    behind the toe by about the margin (measured: at most 0.198 m, the clipped command
    being 0.19 m), the stance sole stays on the floor (its centre at most 0.1 mm up) and the
    torso upright (0.010 rad). The position-controlled plant (stabilizer on) tips the sole
    about its toe: measured ZMP on the edge (0.2105 m), sole centre 8 mm up, torso 0.16 rad."""
    plan = _plan()
    push = _push(plan, 200.0)
    toe = plan.phases[2].foot_right_start[0] + 0.11
    t_push = (push.t_start, push.t_start + push.duration)
    out = {}
    for on in (True, False):
        res = simulate_biped(plan, "cpt", params=_torque(plan, on), push=push,
                             extra_time=0.5, record_qpos=False,
                             stop_on_fall=False)  # fmt: skip
        c, t = res.columns, res.time
        during = (t >= t_push[0]) & (t <= t_push[1])
        after = (t >= t_push[0]) & (t <= t_push[0] + 0.3)
        assert np.max(c["zmp_cmd_x"][during]) == pytest.approx(toe, abs=1e-9)
        out[on] = (np.max(c["zmp_x"][during]), np.max(c["sole_right_z"][after]),
                   np.max(c["torso_tilt"][after]))  # fmt: skip
    zmp, lift, tilt = out[True]
    assert zmp < toe - 0.01
    assert lift < 1e-3
    assert tilt < 0.05
    zmp, lift, tilt = out[False]
    assert zmp > toe - 0.002
    assert lift > 5e-3
    assert tilt > 0.1


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["cpt", "cps"])
def test_step_adjustment_takes_the_forward_target(controller: str) -> None:
    """Issue 10's forward target, 250 N for 0.1 s mid step 2: with torque control and
    location + timing adjustment the biped survives and ends at rest; with fixed footholds
    it falls (its limit is 112.5 N for CPT, 125 N for CPS on a 12.5 N grid, measured)."""
    fixed = _plan("fixed")
    adjusted = _plan("timing")
    res_f = simulate_biped(fixed, controller, params=_torque(fixed),  # type: ignore[arg-type]
                           push=_push(fixed, 250.0), extra_time=1.0,
                           record_qpos=False)  # fmt: skip
    res_a = simulate_biped(adjusted, controller,  # type: ignore[arg-type]
                           params=_torque(adjusted), push=_push(adjusted, 250.0),
                           extra_time=1.0, record_qpos=False)  # fmt: skip
    assert res_f.meta["fallen"]
    assert not res_a.meta["fallen"]
    c = res_a.columns
    assert np.hypot(c["com_vx"][-1], c["com_vy"][-1]) < 0.01


@pytest.mark.slow
def test_torque_control_state_restores() -> None:
    """A state saved mid push continues bit for bit when restored (the servo gains and the
    applied torques are set anew in every period and reset after it)."""
    plan = _plan("timing")
    push = _push(plan, 200.0)
    params = _torque(plan)
    plant = BipedPlant(params)
    ctrl = CapturePointController(plan, ControlMode.CPS)
    t = plan.time_grid(params.control_period, 0.0)
    forces = push.sample(t)
    k_save = int(np.searchsorted(t, push.t_start + 0.05))
    saved, replay = None, []
    u = np.zeros(13)
    for k in range(k_save + 300):
        y = plant.outputs()
        o = ctrl.step(float(t[k]), y.com, y.com_vel, (y.contact_left, y.contact_right))
        controller_inputs(o, forces[k], u)
        if k == k_save:
            saved = plant.get_state()
        plant.step_array(1, u)
        if saved is not None:
            replay.append((u.copy(), plant.get_state()))
    assert not plant.outputs().fallen
    assert saved is not None
    assert_replays(plant, saved, replay)


@pytest.mark.slow
@pytest.mark.fmu
@pytest.mark.parametrize("kind", ["pythonfmu", "native"])
def test_fmu_parameter_switches_torque_control(
    fmu_dir: Path, native_fmu_dir: Path, kind: str
) -> None:
    """The ``BipedPlant`` FMU's Boolean parameter ``torque_control`` (default false) is the
    in-process ``BipedParameters.torque_control``: CPS with location + timing adjustment
    against the FMU under a 250 N forward push equals the in-process walk with the same
    setting to 1e-9 m, and the robot survives with torque control and falls without it
    (position control: 200 N survives, 225 N falls, measured)."""
    from fmu.cosim import run_cosim

    plan = _plan("timing")
    push = _push(plan, 250.0)
    plant_dir = fmu_dir if kind == "pythonfmu" else native_fmu_dir
    for on in (True, False):
        params = _torque(plan, on)
        ref = simulate_biped(plan, "cps", params=params, push=push, extra_time=0.5,
                             record_qpos=False, stop_on_fall=False)  # fmt: skip
        run = run_cosim("cps", plant_dir, plan=plan, plant=params, push=push,
                        plant_name="biped", extra_time=0.5)  # fmt: skip
        assert bool(ref.meta["fallen"]) is (not on)
        assert bool(np.any(run["fallen"])) is (not on)
        for name in ("com_x", "com_y", "zmp_x", "zmp_y", "cp_x", "cp_y"):
            np.testing.assert_allclose(run[name], ref.columns[name], rtol=0, atol=1e-9,
                                       err_msg=f"{name}, torque_control={on}")


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["cpt", "cps"])
@pytest.mark.parametrize(("direction", "force"), [((0.0, 1.0), 150.0), ((-1.0, 0.0), 150.0)],
                         ids=["toward-the-swing-side", "backward"])  # fmt: skip
def test_step_adjustment_takes_the_sideways_and_backward_targets(
    controller: str, direction: tuple[float, float], force: float
) -> None:
    """Issue 10's targets toward the swing side and backward, 150 N for 0.1 s mid step 2
    (step 2 is right support, so +y pushes toward the swinging left foot): survived with
    torque control and location + timing adjustment (the limits on a 12.5 N grid: 187.5 /
    162.5 N toward the swing side and 212.5 / 187.5 N backward for CPT / CPS, measured),
    ending at rest; with fixed footholds both fall (limits 62.5-75 and 112.5 N)."""
    for adjustment, falls in (("fixed", True), ("timing", False)):
        plan = _plan(adjustment)
        res = simulate_biped(plan, controller, params=_torque(plan),  # type: ignore[arg-type]
                             push=_push(plan, force, direction), extra_time=1.0,
                             record_qpos=False)  # fmt: skip
        assert bool(res.meta["fallen"]) is falls, adjustment
    c = res.columns
    assert np.hypot(c["com_vx"][-1], c["com_vy"][-1]) < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["cpt", "cps"])
def test_step_adjustment_doubles_the_outward_limit(controller: str) -> None:
    """Issue 10's outward target (away from the swing foot: -y in step 2, two steps needed),
    twice the fixed-foothold figure, by the issue's rule: with fixed footholds every force of
    the 12.5 N grid up to 50 N survives and 62.5 N falls; with location + timing every force
    up to 100 N survives (measured: up to 100 N for CPT, 112.5 N for CPS)."""
    outward = (0.0, -1.0)

    def falls(adjustment: str, force: float) -> bool:
        plan = _plan(adjustment)
        res = simulate_biped(plan, controller, params=_torque(plan),  # type: ignore[arg-type]
                             push=_push(plan, force, outward), extra_time=1.0,
                             record_qpos=False)  # fmt: skip
        return bool(res.meta["fallen"])

    grid = np.arange(12.5, 100.0 + 1e-9, 12.5)
    assert not any(falls("fixed", f) for f in grid[grid <= 50.0])
    assert falls("fixed", 62.5)
    assert not any(falls("timing", f) for f in grid)
