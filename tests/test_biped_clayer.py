"""The biped's whole-body layer in C (cpmodel/biped/csrc/cpw_biped.c), checked against MuJoCo.

The plant, the IK, the estimator and the ZMP layer run one C implementation through ctypes
(:mod:`cpmodel.biped.native`); the golden walks (tests/test_golden.py) check the whole chain
against the former NumPy implementation. Here: the shortcuts the C takes are checked against
MuJoCo's own quantities (the tilt from the quaternion vs. ``xmat``, the fall check's COM height
vs. ``subtree_com``, the kinematics refreshed once per step), and the profile adds up.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

pytest.importorskip("mujoco")

from cpmodel.biped import BipedInputs, BipedPlant, native

pytestmark = pytest.mark.mujoco


@pytest.fixture(scope="module")
def pushed_plant() -> BipedPlant:
    """A plant driven off its stance (a constant ZMP command 2 cm ahead) and pushed, so the
    torso tilts and the COM moves."""
    plant = BipedPlant()
    u = BipedInputs.start().to_array()
    u[0] = 0.02
    u[9], u[10] = 40.0, -25.0
    plant.step_array(300, u)
    return plant


def test_struct_sizes_match_the_python_views() -> None:
    """ZmpController views the C struct cpw_zmp as 10 doubles; the other structs are opaque
    buffers of the C sizes."""
    zmp, ik, est, plant = native.struct_sizes()
    assert zmp == 80
    assert min(ik, est, plant) > 0


def test_torso_tilt_from_the_quaternion_equals_mujocos_xmat(pushed_plant: BipedPlant) -> None:
    """The C tilt (2 atan2(|(x, y)|, |(w, z)|) of the free joint's quaternion) equals acos of
    MuJoCo's xmat[8] (computed by mj_kinematics) to 1e-11 rad on a torso tilted by 9e-4 rad
    (acos near 1 amplifies xmat's round-off 1e-16 by 1 / sin(tilt) ~ 1e3)."""
    d = pushed_plant.data
    mujoco.mj_kinematics(pushed_plant.model, d)
    from_xmat = math.acos(min(1.0, max(-1.0, float(d.xmat[pushed_plant.torso_body][8]))))
    assert from_xmat > 1e-4  # really tilted (9e-4 rad)
    assert abs(pushed_plant.torso_tilt() - from_xmat) < 1e-11


def test_fall_height_equals_the_true_subtree_com(pushed_plant: BipedPlant) -> None:
    """The fall check's COM height (base height + the estimator's COM above the base) is the
    simulation's subtree COM height to 1e-12 m."""
    p = pushed_plant
    truth = float(p.data.subtree_com[p.torso_body][2])
    est = float(p.data.qpos[2] + p._est_data.subtree_com[p.torso_body][2])
    assert abs(truth - est) < 1e-12


def test_kinematics_refreshed_after_every_step(pushed_plant: BipedPlant) -> None:
    """``plant.data`` holds the kinematics of its current state after a step (the C skips the
    per-period pass and refreshes once at the end of the call)."""
    p = pushed_plant
    u = BipedInputs.start().to_array()
    u[0] = 0.02
    p.step_array(3, u)
    fresh = mujoco.MjData(p.model)
    fresh.qpos[:] = p.data.qpos
    mujoco.mj_kinematics(p.model, fresh)
    mujoco.mj_comPos(p.model, fresh)
    np.testing.assert_array_equal(p.data.site_xpos, fresh.site_xpos)
    np.testing.assert_array_equal(p.data.subtree_com, fresh.subtree_com)


def test_profile_counts_periods_and_its_parts_add_up() -> None:
    plant = BipedPlant()
    u = BipedInputs.start().to_array()
    assert plant.profile(True)[4] == 0
    plant.step_array(50, u)
    plant.step_array(25, u)
    prof = plant.profile(False)
    assert prof[4] == 75
    mj, ik, est, total = prof[:4]
    assert min(mj, ik, est) > 0.0
    assert mj + ik + est < total
    plant.step_array(10, u)  # off: nothing accumulates
    assert np.all(plant.profile(False) == 0.0)


def test_state_round_trip_continues_bitwise() -> None:
    """get_state / set_state through the C layer continue bit for bit (with a push)."""
    plant = BipedPlant()
    u = BipedInputs.start().to_array()
    u[0], u[9] = 0.01, 30.0
    plant.step_array(100, u)
    s = plant.get_state()
    plant.step_array(50, u)
    a = plant.get_state()
    plant.set_state(s)
    plant.step_array(50, u)
    np.testing.assert_array_equal(plant.get_state(), a)


def test_mujoco_reset_of_a_huge_velocity_is_an_error(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """A restored state with a finite but huge joint velocity (1e300 rad/s): MuJoCo resets the
    data to its default pose with a bad-qvel warning (a finite state); the step must raise,
    not continue silently from the reset pose."""
    from cpmodel.errors import SimulationError

    monkeypatch.chdir(tmp_path)  # MuJoCo's warning handler writes MUJOCO_LOG.TXT into the cwd
    plant = BipedPlant()
    s = plant.get_state()
    nv = plant.model.nv
    # mjSTATE_INTEGRATION starts with time (1), qpos (nq), qvel (nv)
    s[1 + plant.model.nq + nv - 1] = 1e300
    plant.set_state(s)
    with pytest.raises(SimulationError, match="unstable"):
        plant.step_array(1, BipedInputs.start().to_array())


def test_fall_check_compares_the_true_com_height() -> None:
    """The C fall check itself (not a re-derivation of its height): with ``fall_height_ratio``
    2e-5 below the standing robot's true COM height over ``com_height`` it stands, 2e-5 above
    it falls (the COM moves by ~1e-13 m over the 5 periods)."""
    from dataclasses import replace

    from cpmodel.biped import BipedParameters

    base = BipedParameters()
    ref = BipedPlant(base)
    ratio = float(ref.data.subtree_com[ref.torso_body][2]) / base.com_height
    u = BipedInputs.start().to_array()
    for offset, falls in ((-2e-5, False), (2e-5, True)):
        plant = BipedPlant(replace(base, fall_height_ratio=ratio + offset))
        plant.step_array(5, u)
        assert plant.fallen is falls, (offset, ratio)
