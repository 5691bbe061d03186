"""Non-default plans walk identically in-process, through the pythonfmu and the native FMUs.

Every path evaluates the one controller system ``cp_controller`` (:mod:`cpmodel.cp_system`):
in-process as a compiled ``mapaccum`` horizon, in the pythonfmu FMU through a buffer, in the
native FMU as generated C; the plant is the LIP of :mod:`cpmodel.plant` (in-process) or the
``LipPlant`` FMU. The plans differ from the benchmark in every plan parameter the FMUs have,
all passed by :func:`fmu.cosim.run_cosim`. The equality of the three is the FMI plumbing (the
independent check of the plan itself is ``tests/test_controllers.py`` against
``tests/reference_gait.py``, and ``tests/test_golden.py`` against the traces of the code
before the controller became one system).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cpmodel import ControlMode, GaitParameters, GaitPlan, LipPlantParameters, simulate_cp
from fmu.cosim import run_cosim

pytestmark = pytest.mark.fmu

PLANS = {
    "recursion": GaitParameters(eos_method="recursion", zmp_anchor_offset=(0.015, 0.01)),
    "left-first-offset": GaitParameters(first_swing="left", cp_offset=(0.025, -0.005)),
    "1-step": GaitParameters(n_steps=1),
    "12-steps": GaitParameters(n_steps=12, step_length=0.14, step_width=0.22, step_time=0.7),
    "backward-slow": GaitParameters(n_steps=3, step_length=-0.06, step_time=1.1,
                                    initial_ds_time=0.5, final_ds_time=1.2, swing_height=0.08,
                                    foot_length=0.2, foot_width=0.1, dT=0.08, dT_min=0.03),
}  # fmt: skip

COLUMNS = ("com_x", "com_y", "com_vx", "com_vy", "zmp_cmd_x", "zmp_cmd_y", "zmp_des_x",
           "zmp_des_y", "cp_x", "cp_y", "cp_des_x", "cp_des_y", "cp_ref_x", "cp_ref_y",
           "dT_now", "foot_left_x", "foot_left_y", "foot_left_z", "foot_right_x",
           "foot_right_y", "foot_right_z", "support", "step_index")  # fmt: skip


@pytest.fixture(scope="module")
def fmu_dirs(fmu_dir: Path, native_fmu_dir: Path) -> dict[str, Path]:
    """The session's shared FMU builds (tests/conftest.py)."""
    return {"pythonfmu": fmu_dir, "native": native_fmu_dir}


@pytest.mark.parametrize("controller", ["cpt", "cps"])
@pytest.mark.parametrize("name", list(PLANS))
def test_plan_walks_identically_on_every_path(
    fmu_dirs: dict[str, Path], name: str, controller: str
) -> None:
    plan = GaitPlan.from_parameters(PLANS[name])
    plant = LipPlantParameters(zmp_lag=0.02, com_bias=(0.004, -0.003))
    mode = ControlMode.CPT if controller == "cpt" else ControlMode.CPS
    ref = simulate_cp(plan, mode, plant=plant)
    assert int(ref["step_index"][-1]) == plan.n_phases - 1  # the whole plan was walked
    for kind, directory in fmu_dirs.items():
        run = run_cosim(controller, directory, plan=plan, plant=plant)
        assert len(run["time"]) == len(ref["time"])
        for col in COLUMNS:
            # the same generated arithmetic in the same order: measured 0 to 1e-15 m
            np.testing.assert_allclose(run[col], ref[col], rtol=0, atol=1e-12,
                                       err_msg=f"{kind} {col}")  # fmt: skip
