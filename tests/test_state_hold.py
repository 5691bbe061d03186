"""``cp_state_hold``: in a period it flags, ``cp_controller`` is its output Function alone.

The native controller calls only ``cp_control_output`` in a period for which
``cp_state_hold`` is 1 (no plan advance, no step adjustment due) and ``cp_controller``
otherwise (``fmu/native/cp_controller.c``). That is the same computation only if, in every
held period, ``cp_controller``'s ``x_next`` is its ``x`` and its outputs are
``cp_control_output``'s, bit for bit (``-0.0`` is not ``0.0`` here). Checked period by period
over the benchmark walk and a walk with step adjustment (location and timing) and a push,
on the states and inputs the walk really fed the controller; the native FMU's trajectories
equal the pythonfmu slave's (which calls ``cp_controller`` every period) in
``tests/test_native_fmu.py``, including a walk with step adjustment and a push.
"""

from __future__ import annotations

import numpy as np
import pytest

from cpmodel.cp_control import ControlMode
from cpmodel.cp_system import build_cp_control_output, build_cp_controller, build_cp_state_hold
from cpmodel.gait import default_gait
from cpmodel.simulation import PushProfile
from verification.perf import _walk_inputs

_WALKS = {
    "benchmark CPT": (ControlMode.CPT, {}, None),
    "timing adjustment, push, CPS": (ControlMode.CPS, {"step_adjustment": "timing"},
                                     PushProfile((150.0, 40.0), 2.1, 0.1)),
}  # fmt: skip


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float).view(np.int64)


@pytest.mark.parametrize("walk", list(_WALKS))
def test_held_period_is_the_output_function_alone(walk: str) -> None:
    mode, gait, push = _WALKS[walk]
    inp = _walk_inputs(mode, default_gait(**gait), push)
    x_in, t, com, vel = inp["x_in"], inp["t"], inp["com"], inp["com_vel"]
    n = len(t)
    p = np.tile(np.asarray(inp["p"]).reshape(-1, 1), (1, n))
    hold = np.asarray(build_cp_state_hold().map(n)(x_in.T, t.T, p)).ravel()
    held = hold != 0.0
    ctrl = build_cp_controller().map(n)(x_in.T, t.T, com.T, vel.T, p, inp["next_record"].T)
    outs = build_cp_control_output().map(n)(x_in.T, t.T, com.T, vel.T, p)
    x_next = np.asarray(ctrl[0]).T
    # both kinds of period occur, and every state change is in a period that is not held
    assert 0 < np.count_nonzero(held) < n
    changed = np.any(_bits(x_next) != _bits(x_in), axis=1)
    assert np.count_nonzero(changed) > 0
    assert not np.any(changed & held)
    if gait:  # the adjuster moved a step in periods where no phase began
        assert np.any(changed & (x_next[:, 0] == x_in[:, 0]))
    for j, name in enumerate(build_cp_control_output().name_out()):
        a = np.asarray(ctrl[1 + j]).T[held]
        b = np.asarray(outs[j]).T[held]
        np.testing.assert_array_equal(_bits(a), _bits(b), err_msg=name)
