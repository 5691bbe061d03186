"""Tests of the biped's stabilizer (foot flattening, :mod:`cpmodel.biped.plant` "Stabilizer").

Checks: parameter validation; an undisturbed walk is bit for bit the one without the
stabilizer (the soles never tip beyond the dead zone); a forward push that the plant without
it cannot take (its stance foot rocks heel to toe and the robot falls) is survived with it,
the ankle offsets acting during the push and leaking back to zero; the offsets are part of
the restorable state.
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

#: Offsets of the stabilizer's part of BipedPlant.get_state from its end: ankle offsets (4),
#: sole tilts (4), then the estimate (10), com_z, fallen, hold, contact (2).
_TAIL = 10 + 5
_OFFSETS = slice(-(_TAIL + 8), -(_TAIL + 4))


def _plan() -> GaitPlan:
    return GaitPlan.from_parameters(biped_gait(GaitParameters()))


def _push(plan: GaitPlan, force: float) -> PushProfile:
    """A 0.1 s forward push on the torso centred in the middle of step 2 (right support)."""
    ph = plan.phases[2]
    return PushProfile((force, 0.0), ph.t_start + 0.5 * ph.duration - 0.05, 0.1)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("stabilizer", 1, "stabilizer"),
        ("foot_flattening", -1.0, "foot_flattening"),
        ("foot_flattening", float("nan"), "foot_flattening"),
        ("foot_tilt_deadband", 0.2, "foot_tilt_deadband"),
        ("ankle_leak_time", 0.0, "ankle_leak_time"),
        ("ankle_max_offset", 0.6, "ankle_max_offset"),
        ("ankle_max_offset", -0.1, "ankle_max_offset"),
    ],
)
def test_bad_stabilizer_parameters(field: str, value: object, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        BipedParameters(**{field: value})  # type: ignore[arg-type]


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["cpt", "cps", "preview"])
def test_undisturbed_walk_unchanged(controller: str) -> None:
    """Without a push no sole tips beyond the dead zone: every column is bit for bit the
    plant's without the stabilizer (the plant docstring's claim)."""
    plan = _plan()
    on, off = (simulate_biped(plan, controller,  # type: ignore[arg-type]
                              params=BipedParameters.for_plan(plan, stabilizer=s),
                              extra_time=0.5, record_qpos=False)
               for s in (True, False))  # fmt: skip
    assert not on.meta["fallen"]
    for name in on.column_names():
        np.testing.assert_array_equal(on.columns[name], off.columns[name], err_msg=name)


@pytest.mark.slow
def test_push_survived_only_with_the_stabilizer() -> None:
    """CPT, fixed footholds, 100 N forward for 0.1 s mid step 2. Without the stabilizer the
    stance foot rocks heel to toe and the robot falls (its limit is 62-69 N, measured); with
    it the robot walks on and ends at rest (measured: every force of the grid 60-120 N
    survives). Removing the flattening, or flipping its sign, fails this test."""
    plan = _plan()
    push = _push(plan, 100.0)
    res = {s: simulate_biped(plan, "cpt", params=BipedParameters.for_plan(plan, stabilizer=s),
                             push=push, extra_time=1.0, record_qpos=False)
           for s in (False, True)}  # fmt: skip
    assert res[False].meta["fallen"]
    on = res[True]
    assert not on.meta["fallen"]
    assert np.hypot(on.columns["com_vx"][-1], on.columns["com_vy"][-1]) < 0.01
    # the torso stayed upright: the tilt remained far below the fall limit of 30 degrees
    assert np.max(on.columns["torso_tilt"]) < 0.2


@pytest.mark.slow
def test_offsets_act_during_the_push_leak_back_and_restore() -> None:
    """The same walk as above, stepped here as :func:`simulate_biped` does: the ankle offsets
    are zero before the push, act while the stance sole tips, are zero again at rest (the
    leak), and are part of the state: a state saved 0.2 s after the push's start continues
    bit for bit when restored."""
    plan = _plan()
    push = _push(plan, 100.0)
    params = BipedParameters.for_plan(plan)
    plant = BipedPlant(params)
    ctrl = CapturePointController(plan, ControlMode.CPT)
    t = plan.time_grid(params.control_period, 1.0)
    forces = push.sample(t)
    k_save = int(np.searchsorted(t, push.t_start + 0.2))
    peak, saved, replay = 0.0, None, []
    u = np.zeros(13)
    for k in range(len(t)):
        y = plant.outputs()
        o = ctrl.step(float(t[k]), y.com, y.com_vel, (y.contact_left, y.contact_right))
        controller_inputs(o, forces[k], u)
        offsets = plant.get_state()[_OFFSETS]
        if t[k] < push.t_start:
            assert np.all(offsets == 0.0)
        peak = max(peak, float(np.max(np.abs(offsets))))
        if k == k_save:
            saved = plant.get_state()
        plant.step_array(1, u)
        if saved is not None and len(replay) < 200:
            replay.append((u.copy(), plant.get_state()))
    assert not plant.outputs().fallen
    assert peak > 0.01  # the flattening acted [rad]
    assert np.max(np.abs(plant.get_state()[_OFFSETS])) < 1e-6  # and leaked back at rest
    assert saved is not None
    assert_replays(plant, saved, replay)


@pytest.mark.slow
@pytest.mark.fmu
@pytest.mark.parametrize("kind", ["pythonfmu", "native"])
def test_fmu_parameter_switches_the_stabilizer(
    fmu_dir: Path, native_fmu_dir: Path, kind: str
) -> None:
    """The ``BipedPlant`` FMU's Boolean parameter ``stabilizer`` (default true) is the
    in-process ``BipedParameters.stabilizer``: CPT against the FMU under the 100 N forward
    push equals the in-process walk with the same setting, to round-off (measured: 0 m apart
    for the native plant), and the robot survives with it and falls without it."""
    from fmu.cosim import run_cosim

    plan = _plan()
    push = _push(plan, 100.0)
    plant_dir = fmu_dir if kind == "pythonfmu" else native_fmu_dir
    for stabilizer in (True, False):
        params = BipedParameters.for_plan(plan, stabilizer=stabilizer)
        ref = simulate_biped(plan, "cpt", params=params, push=push, extra_time=0.5,
                             record_qpos=False, stop_on_fall=False)  # fmt: skip
        run = run_cosim("cpt", plant_dir, plan=plan, plant=params, push=push,
                        plant_name="biped", extra_time=0.5)  # fmt: skip
        assert bool(ref.meta["fallen"]) is (not stabilizer)
        assert bool(np.any(run["fallen"])) is (not stabilizer)
        for name in ("com_x", "com_y", "zmp_x", "zmp_y", "cp_x", "cp_y"):
            np.testing.assert_allclose(run[name], ref.columns[name], rtol=0, atol=1e-9,
                                       err_msg=f"{name}, stabilizer={stabilizer}")
