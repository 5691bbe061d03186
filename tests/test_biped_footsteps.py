"""Footstep plans on the multibody biped (issue 15): turning, arcs, side and backward steps.

All three controllers walk each plan on the MuJoCo biped (in process): no fall, the final
sole yaws (measured from MuJoCo's sole frames) within 1° of the plan, at rest at the end
(|v| < 0.01 m/s, the CP within 5 mm of the midpoint of the final feet): the issue's bounds.
Measured on this machine: yaw errors below 0.2°, |v| < 1e-4 m/s, CP error < 0.1 mm.
One turning walk also runs through the FMUs (native controller, pythonfmu BipedPlant).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cpmodel import footsteps as F
from cpmodel.gait import GaitPlan

pytest.importorskip("mujoco")

PLANS = {
    "turn_in_place_90deg": lambda: F.turn_in_place(math.pi / 2),
    "arc_r1.0_left": lambda: F.arc(1.0, 6),
    "arc_r0.6_right": lambda: F.arc(0.6, 5, 0.08, "right"),
    "side_steps": lambda: F.side_steps(3, 0.1),
    "backward": lambda: F.backward(3),
}


def _check_walk(columns: dict, plan: GaitPlan) -> None:
    feet = plan.records[-1, 2:8]
    assert not np.any(columns["fallen"])
    for side, yaw in (("left", feet[2]), ("right", feet[5])):
        err = math.remainder(columns[f"sole_{side}_yaw"][-1] - yaw, 2 * math.pi)
        assert abs(err) < math.radians(1.0), side
    mid = 0.5 * (feet[0:2] + feet[3:5])
    assert math.hypot(columns["com_vx"][-1], columns["com_vy"][-1]) < 0.01
    assert math.hypot(columns["cp_x"][-1] - mid[0], columns["cp_y"][-1] - mid[1]) < 0.005


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["cpt", "cps", "preview"])
@pytest.mark.parametrize("name", sorted(PLANS))
def test_biped_walks_the_plan(name: str, controller: str) -> None:
    from cpmodel.biped.simulation import simulate_biped

    plan = GaitPlan.from_footsteps(PLANS[name]())
    res = simulate_biped(plan, controller, extra_time=1.0, record_qpos=False)
    _check_walk(res.columns, plan)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["cpt", "cps", "preview"])
@pytest.mark.parametrize("name", sorted(PLANS))
def test_biped_walks_the_plan_with_torque_control(name: str, controller: str) -> None:
    """The same plans and bounds with the torque-controlled whole-body layer
    (``BipedParameters.torque_control``): the torso's yaw PD and the swing leg's IK follow
    the planned yaws."""
    from cpmodel.biped import BipedParameters
    from cpmodel.biped.simulation import simulate_biped

    plan = GaitPlan.from_footsteps(PLANS[name]())
    res = simulate_biped(plan, controller, extra_time=1.0, record_qpos=False,  # type: ignore[arg-type]
                         params=BipedParameters.for_plan(plan, torque_control=True))
    _check_walk(res.columns, plan)


@pytest.mark.fmu
@pytest.mark.slow
def test_biped_fmu_turns_with_the_native_controller(
    fmu_dir: Path, native_fmu_dir: Path, tmp_path: Path
) -> None:
    """The plan reaches the native controller as its `footsteps` text; the pythonfmu
    BipedPlant turns its legs and torso with the commanded foot yaws."""
    from cpmodel.biped import BipedParameters
    from fmu.cosim import run_cosim

    (tmp_path / "CapturePointController.fmu").symlink_to(
        native_fmu_dir / "CapturePointController.fmu")
    (tmp_path / "BipedPlant.fmu").symlink_to(fmu_dir / "BipedPlant.fmu")
    plan = GaitPlan.from_footsteps(F.turn_in_place(1.0))
    res = run_cosim("cps", tmp_path, plan=plan, plant=BipedParameters.for_plan(plan),
                    plant_name="biped", extra_time=1.0)  # fmt: skip
    cols = res.columns
    assert not np.any(cols["fallen"])
    assert abs(cols["foot_left_yaw"][-1] - 1.0) < 1e-12  # the commanded (planned) yaw
    mid = 0.5 * (plan.records[-1, 2:4] + plan.records[-1, 5:7])
    assert math.hypot(cols["cp_x"][-1] - mid[0], cols["cp_y"][-1] - mid[1]) < 0.005


def test_biped_refuses_another_start_stance() -> None:
    """The biped starts standing at (0, +-step_width/2), yaw 0: a plan with another `start`
    is refused, naming it."""
    from cpmodel.biped import BipedParameters
    from cpmodel.errors import InvalidParameterError

    data = {"start": {"left": [0.5, 0.1, 0.0], "right": [0.5, -0.1, 0.0]},
            "steps": [{"side": "right", "x": 0.5, "y": -0.1, "yaw": 0.0},
                      {"side": "left", "x": 0.5, "y": 0.1, "yaw": 0.0}]}  # steps in place
    plan = GaitPlan.from_footsteps(F.FootstepPlan.from_dict(data))
    with pytest.raises(InvalidParameterError, match=r"`plan\.start`"):
        BipedParameters.for_plan(plan)
