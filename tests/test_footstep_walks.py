"""Footstep plans on every path (issue 15): in-process = pythonfmu FMU = native FMU.

The plan is a table of phase records held by the controller's host (:mod:`cpmodel.cp_system`);
a footstep plan reaches the FMUs as the JSON text of their String parameter ``footsteps``.
Every path evaluates the same generated controller on the same table, so the walks agree to
the last bit (asserted to 1e-12 m, the issue's bound; measured: 0.0). The walks themselves are
checked against the plan: final foot yaw, rest at the midpoint of the final feet, commanded
ZMP inside the (rotated) support polygons.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from cpmodel import footsteps as F
from cpmodel.cp_control import ControlMode
from cpmodel.errors import FMUCallError, InvalidPlanError
from cpmodel.gait import GaitPlan, default_gait
from cpmodel.plant import LipPlantParameters
from cpmodel.polygon import polygon_margin
from cpmodel.simulation import simulate_cp, simulate_preview, simulate_stepwise

#: The plans of the issue: curved, turning, side-stepping, backward.
PLANS = {
    "arc_r1": lambda: F.arc(1.0, 6),
    "arc_r0.6_right": lambda: F.arc(0.6, 5, 0.08, "right"),
    "turn_90deg": lambda: F.turn_in_place(math.pi / 2),
    "side_left": lambda: F.side_steps(3, 0.1),
    "backward": lambda: F.backward(3),
}
#: Signals compared between paths.
SIGNALS = ("com_x", "com_y", "com_vx", "com_vy", "zmp_cmd_x", "zmp_cmd_y", "cp_des_x",
           "cp_des_y", "foot_left_x", "foot_left_y", "foot_right_x", "foot_right_y",
           "foot_left_yaw", "foot_right_yaw", "support")  # fmt: skip
EXACT = 1e-12  # [m] the bound; the paths run the same generated code (measured 0)


def _plan(name: str) -> GaitPlan:
    return GaitPlan.from_footsteps(PLANS[name]())


def _max_diff(a: dict, b: dict) -> float:
    return max(float(np.max(np.abs(np.asarray(a[k], float) - np.asarray(b[k], float))))
               for k in SIGNALS)  # fmt: skip


def _final_feet(plan: GaitPlan) -> np.ndarray:
    """Left x, y, yaw, right x, y, yaw at the end of the plan (its table's last row)."""
    return plan.records[-1, 2:8]


def test_straight_footsteps_is_the_straight_plan() -> None:
    """The straight generator through the footstep path is today's plan, bit for bit."""
    a, b = GaitPlan.from_footsteps(F.straight()), default_gait()
    assert np.array_equal(a.records, b.records)
    assert np.array_equal(a.phase_states, b.phase_states)
    ra, rb = simulate_cp(a, ControlMode.CPS), simulate_cp(b, ControlMode.CPS)
    assert all(np.array_equal(ra.columns[k], rb.columns[k]) for k in SIGNALS)


@pytest.mark.parametrize("name", sorted(PLANS))
@pytest.mark.parametrize("mode", [ControlMode.CPT, ControlMode.CPS])
def test_walks_the_plan_in_process(name: str, mode: ControlMode) -> None:
    plan = _plan(name)
    res = simulate_cp(plan, mode, extra_time=1.0)
    c = res.columns
    # the compiled loop, CasADi's VM and the step-wise controller agree exactly
    assert _max_diff(c, simulate_cp(plan, mode, extra_time=1.0, evaluator="vm").columns) == 0.0
    assert _max_diff(c, simulate_stepwise(plan, mode, extra_time=1.0).columns) <= EXACT
    feet = _final_feet(plan)
    # final feet yaw as planned (1 degree: the bound; the swing blend ends exactly)
    assert abs(c["foot_left_yaw"][-1] - feet[2]) < math.radians(1.0)
    assert abs(c["foot_right_yaw"][-1] - feet[5]) < math.radians(1.0)
    # at rest at the midpoint of the final feet (0.01 m/s, 5 mm: the bounds)
    mid = 0.5 * (feet[0:2] + feet[3:5])
    assert math.hypot(c["com_vx"][-1], c["com_vy"][-1]) < 0.01
    assert math.hypot(c["cp_x"][-1] - mid[0], c["cp_y"][-1] - mid[1]) < 0.005
    # the commanded ZMP stays inside the rotated support polygon of its phase (the
    # projection's contract; 1e-9 m for the round-off of the projection onto an edge)
    k = plan.phase_index(c["time"])
    polys = [ph.polygon for ph in plan.phases]
    worst = min(polygon_margin(np.array([x, y]), polys[j])
                for x, y, j in zip(c["zmp_cmd_x"][::10], c["zmp_cmd_y"][::10], k[::10],
                                   strict=True))  # fmt: skip
    assert worst > -1e-9


@pytest.mark.parametrize("name", ["arc_r1", "turn_90deg", "side_left"])
def test_preview_walks_the_plan(name: str) -> None:
    plan = _plan(name)
    c = simulate_preview(plan, extra_time=1.0).columns
    feet = _final_feet(plan)
    mid = 0.5 * (feet[0:2] + feet[3:5])
    assert abs(c["foot_left_yaw"][-1] - feet[2]) < math.radians(1.0)
    # preview tracks its pattern, which ends at rest at the final midpoint (same bounds)
    assert math.hypot(c["com_vx"][-1], c["com_vy"][-1]) < 0.01
    assert math.hypot(c["com_x"][-1] - mid[0], c["com_y"][-1] - mid[1]) < 0.005


@pytest.mark.fmu
@pytest.mark.parametrize("name", ["arc_r0.6_right", "turn_90deg", "side_left"])
@pytest.mark.parametrize("controller", ["cpt", "cps"])
def test_fmus_equal_in_process(name: str, controller: str, fmu_dir: Path,
                               native_fmu_dir: Path) -> None:  # fmt: skip
    from fmu.cosim import run_cosim

    plan = _plan(name)
    mode = ControlMode.CPT if controller == "cpt" else ControlMode.CPS
    ref = simulate_cp(plan, mode).columns
    lip = LipPlantParameters(com_height=plan.params.com_height)
    for where in (fmu_dir, native_fmu_dir):
        res = run_cosim(controller, where, plan=plan, plant=lip)
        assert _max_diff(ref, res.columns) <= EXACT, where


def _bad_plans() -> dict[str, tuple[str, str]]:
    """name -> (JSON text, the text every refusal must contain)."""
    crossing = F.straight(3).to_dict()
    crossing["steps"][1]["y"] = -0.3  # the left foot lands right of the right foot
    short = F.straight(3).to_dict()
    short["steps"][2]["step_time"] = 0.03  # below dT_min = 0.05 s: CPS has no time left
    return {"crossing": (F.FootstepPlan.from_dict(crossing).to_json(), "steps[1]"),
            "too_short": (F.FootstepPlan.from_dict(short).to_json(), "steps[2]"),
            "not_json": ('{"steps": [', "footsteps")}  # fmt: skip


@pytest.mark.parametrize("bad", ["crossing", "too_short"])
def test_python_refuses_an_infeasible_plan(bad: str) -> None:
    text, where = _bad_plans()[bad]
    with pytest.raises(InvalidPlanError, match=re.escape(where)):
        GaitPlan.from_footsteps(text)


@pytest.mark.fmu
def test_fmus_refuse_an_infeasible_plan(fmu_dir: Path, native_fmu_dir: Path) -> None:
    """Infeasible or malformed plans: fmi2Error naming the step in both FMU kinds."""
    from fmu.cosim import build_system

    plan = default_gait(n_steps=3)
    for text, where in _bad_plans().values():
        for folder in (fmu_dir, native_fmu_dir):
            sim = build_system("cps", folder, plan=plan, plant=LipPlantParameters())
            sim.instances["controller"].start_values["footsteps"] = text
            with pytest.raises(FMUCallError, match=re.escape(where)):
                sim.run(0.01)


def test_a_step_longer_than_a_phase_is_refused() -> None:
    """The control period is the communication step; one phase per period: a call at a time
    past the next phase too raises and changes nothing (the FMUs return fmi2Error)."""
    from cpmodel.controllers import CapturePointController
    from cpmodel.errors import SimulationError

    plan = default_gait()
    ctrl = CapturePointController(plan, ControlMode.CPS)
    com, vel = plan.com_start, np.zeros(2)
    ctrl.step(0.0, com, vel)
    before = ctrl.get_state()
    with pytest.raises(SimulationError, match="past the end of phase 1"):
        ctrl.step(plan.phases[2].t_start + 0.01, com, vel)  # skips phase 1
    assert np.array_equal(ctrl.get_state(), before)
    ctrl.step(plan.phases[1].t_start, com, vel)  # one phase further: fine


@pytest.mark.fmu
def test_fmus_refuse_a_step_longer_than_a_phase(fmu_dir: Path, native_fmu_dir: Path) -> None:
    from fmu.cosim import build_system

    plan = default_gait()
    for folder in (fmu_dir, native_fmu_dir):
        sim = build_system("cps", folder, plan=plan, plant=LipPlantParameters())
        sim.step_size = 1.0  # longer than a step (0.8 s)
        with pytest.raises(FMUCallError, match="past the end of phase"):
            sim.run(5.0)
