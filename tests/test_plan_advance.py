"""The plan advance's shortcut for ``eos_method`` "offset" is the full derivation, bit for bit.

:func:`cpmodel.cp_system.build_cp_plan_advance` shifts the window by one phase. With the
offset method the end-of-step CP of a phase depends on its record and its successor's only,
so the rows of the phases that stay in the window are copied from the old state and only the
last two are computed (``_derive_shifted``); the recursion recomputes every row. These tests
compare the two SX cores on the states of real walks (the plan's phases, and states the step
adjuster moved mid step) for straight plans and footstep plans with yaw, and show that the
shortcut would be wrong for the recursion, so the branch on ``eos_method`` is needed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cpmodel import footsteps as F
from cpmodel.cp_system import (
    DERIVED_FIELDS,
    PARAMETER_NAMES,
    RECORD_FIELDS,
    WINDOW,
    _build_cp_plan_advance_core,
    build_cp_plan_advance,
    build_cp_plan_init,
    build_cp_step_adjust,
    layout,
    plan_row_index,
)
from cpmodel.gait import (
    GaitParameters,
    GaitPlan,
    controller_parameter_values,
    initial_window,
    parameter_vector,
)

ADJUST = GaitParameters(step_adjustment="timing")
PLANS = {
    "benchmark": lambda: GaitPlan.from_parameters(GaitParameters()),
    "offset, left first": lambda: GaitPlan.from_parameters(
        GaitParameters(first_swing="left", cp_offset=(0.025, -0.005), n_steps=7)),
    "arc with yaw": lambda: GaitPlan.from_footsteps(F.arc(0.6, 6, 0.08, "right"), ADJUST),
    "turn in place": lambda: GaitPlan.from_footsteps(F.turn_in_place(math.pi / 2), ADJUST),
    "side steps": lambda: GaitPlan.from_footsteps(F.side_steps(3, 0.1), ADJUST),
    "backward, adjusted": lambda: GaitPlan.from_footsteps(F.backward(3), ADJUST),
    "recursion": lambda: GaitPlan.from_parameters(
        GaitParameters(eos_method="recursion", zmp_anchor_offset=(0.015, 0.01), n_steps=12)),
}  # fmt: skip


def _states(plan: GaitPlan) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """``(states, next_records, p)``: the plan's phase states from the full derivation, each
    followed, in single support with adjustment on, by a state the adjuster moved (a CP
    error of a few cm mid step)."""
    table = plan.records
    p = parameter_vector(controller_parameter_values(plan.params))
    lay = layout()
    full = _build_cp_plan_advance_core(WINDOW, False)
    advance = build_cp_plan_advance()
    adjust = build_cp_step_adjust()
    x = np.array(build_cp_plan_init()(initial_window(table), p)).ravel()
    states, incoming = [], []
    for k in range(len(table) - 1):
        row = table[plan_row_index(k, len(table))]
        states.append(x)
        incoming.append(row)
        support = x[lay.records.start + RECORD_FIELDS.index("support")]
        if p[PARAMETER_NAMES.index("step_adjustment")] > 0.5 and support > 0.5:
            duration = x[lay.records.start + RECORD_FIELDS.index("duration")]
            t_mid = x[lay.derived.start + DERIVED_FIELDS.index("t_start")] + 0.5 * duration
            feet = x[lay.feet_start]
            com = 0.5 * (feet[0:2] + feet[3:5]) + np.array([0.04, -0.03])
            moved = np.array(adjust(x, t_mid, com, [0.3, 0.1], p)).ravel()
            assert not np.array_equal(moved, x)  # the adjuster moved the plan
            states.append(moved)
            incoming.append(row)
        head, _nominal = full(x, row, p)
        x = np.array(advance(x, row, p)).ravel()
        # the advance the controller runs gives the full derivation's rows (either method)
        np.testing.assert_array_equal(x[: lay.derived.stop], np.array(head).ravel())
    return states, incoming, p


@pytest.mark.parametrize("name", [n for n in PLANS if n != "recursion"])
def test_shifted_rows_are_the_full_derivation(name: str) -> None:
    full = _build_cp_plan_advance_core(WINDOW, False)
    shifted = _build_cp_plan_advance_core(WINDOW, True)
    states, incoming, p = _states(PLANS[name]())
    assert len(states) >= 6
    for j, (x, row) in enumerate(zip(states, incoming, strict=True)):
        for a, b in zip(full(x, row, p), shifted(x, row, p), strict=True):
            np.testing.assert_array_equal(np.array(a), np.array(b), err_msg=f"state {j}")


def test_the_recursion_needs_the_full_derivation() -> None:
    """With the recursion every end-of-step CP depends on the phase that enters the window:
    the shortcut's rows differ, which is why the advance branches on ``eos_method``."""
    full = _build_cp_plan_advance_core(WINDOW, False)
    shifted = _build_cp_plan_advance_core(WINDOW, True)
    states, incoming, p = _states(PLANS["recursion"]())
    lay = layout()
    differ = [not np.array_equal(np.array(full(x, r, p)[0]).ravel()[lay.derived],
                                 np.array(shifted(x, r, p)[0]).ravel()[lay.derived])
              for x, r in zip(states, incoming, strict=True)]  # fmt: skip
    assert sum(differ) >= len(states) // 2
