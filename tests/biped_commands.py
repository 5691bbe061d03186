"""Test helper: drive :class:`~cpmodel.biped.BipedPlant` with controller-output rows.

A *row* is what a walking controller sends the biped each 1 ms period (DESIGN.md names):
``zmp_cmd_x/y``, ``foot_left_x/y/z/yaw``, ``foot_right_x/y/z/yaw``, ``support`` (and
optionally ``push_force_x/y``). :func:`drive_rows` plays rows given either as a table (a
mapping of equal-length columns, e.g. a controller FMU's recorded outputs: open loop) or as a
callable ``row(t, outputs, plant)`` (closed loop, e.g. a controller connected later), and
records the plant's outputs and the true sole poses (:func:`cpmodel.biped.soles.sole_poses`).

:func:`quasi_static_step` is a hand-made closed-loop command source for stepping in place: the
CP law (eq. 12, :func:`cpmodel.cp_control.cp_control_law`) drives the capture point to a slowly
moving target (midpoint of the feet -> stance sole -> midpoint), the commanded ZMP is clamped
into the support polygon of the commanded, rotated soles
(:func:`cpmodel.biped.soles.support_polygon`, :func:`cpmodel.polygon.closest_point_unchecked`),
and the swing foot lifts, turns to its new
yaw and lands while the CP rests over the stance sole.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from cpmodel.biped import BIPED_INPUT_NAMES, BipedOutputs, BipedPlant
from cpmodel.biped.soles import sole_poses, support_polygon
from cpmodel.cp_control import build_cp_control_law
from cpmodel.errors import InvalidParameterError
from cpmodel.fast import BufferedFunction
from cpmodel.polygon import closest_point_unchecked

__all__ = ["BipedRowsRun", "Row", "assert_replays", "controller_inputs", "drive_rows",
           "quasi_static_step"]

Row = Mapping[str, float]
RowSource = Callable[[float, BipedOutputs, BipedPlant], Row]


@dataclass(frozen=True)
class BipedRowsRun:
    """Recorded run of :func:`drive_rows`: one entry per control period.

    ``inputs`` (N, 13) in :data:`~cpmodel.biped.BIPED_INPUT_NAMES` order; ``outputs`` the
    plant's :class:`~cpmodel.biped.BipedOutputs` after each period; ``soles`` (N, 2, 4) the
    true sole poses (x, y, z, yaw) after each period; ``time`` (N,) the period ends [s].
    """

    time: np.ndarray
    inputs: np.ndarray
    outputs: list[BipedOutputs]
    soles: np.ndarray

    @property
    def fallen(self) -> bool:
        """The plant reported a fall."""
        return any(y.fallen for y in self.outputs)


def drive_rows(plant: BipedPlant, rows: Mapping[str, np.ndarray] | RowSource,
               n_periods: int | None = None) -> BipedRowsRun:  # fmt: skip
    """Step ``plant`` one control period per row.

    Parameters
    ----------
    plant : BipedPlant
        Stepped from its current state.
    rows : mapping of columns or callable
        Columns named by :data:`~cpmodel.biped.BIPED_INPUT_NAMES` (``push_force_*`` and
        ``foot_*_yaw`` may be missing: 0), or ``row(t, outputs, plant) -> mapping`` called at
        each period start with the plant's current outputs.
    n_periods : int, optional
        Number of periods (default: the table's length; required for a callable).
    """
    ts = plant.params.control_period
    if callable(rows):
        if n_periods is None:
            raise InvalidParameterError("n_periods", None, "a count for a callable row source")
        source = rows
    else:
        table = {k: np.asarray(v, dtype=float) for k, v in rows.items()}
        n_periods = len(next(iter(table.values()))) if n_periods is None else n_periods
        counter = iter(range(n_periods))

        def source(_t: float, _y: BipedOutputs, _p: BipedPlant) -> Row:
            k = next(counter)
            return {name: float(col[k]) for name, col in table.items()}

    optional = {"push_force_x": 0.0, "push_force_y": 0.0, "foot_left_yaw": 0.0,
                "foot_right_yaw": 0.0}  # fmt: skip
    u = np.zeros((n_periods, len(BIPED_INPUT_NAMES)))
    outs: list[BipedOutputs] = []
    soles = np.zeros((n_periods, 2, 4))
    t0 = plant.time
    for k in range(n_periods):
        row = {**optional, **source(plant.time, plant.outputs(), plant)}
        u[k] = [row[name] for name in BIPED_INPUT_NAMES]
        outs.append(plant.step(ts, dict(zip(BIPED_INPUT_NAMES, u[k], strict=True))))
        soles[k] = sole_poses(plant.model, plant.data)
    time = t0 + ts * np.arange(1, n_periods + 1)
    return BipedRowsRun(time=time, inputs=u, outputs=outs, soles=soles)


def _smooth(s: float) -> float:
    """Quintic smooth step on [0, 1] (zero velocity and acceleration at both ends)."""
    s = min(1.0, max(0.0, s))
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def quasi_static_step(
    stance: str,
    feet_start: np.ndarray,
    swing_end: np.ndarray,
    *,
    shift_time: float = 1.5,
    swing_time: float = 1.0,
    swing_height: float = 0.03,
    final_hold: float = 1.0,
    dT: float = 0.2,
) -> tuple[RowSource, int]:
    """A closed-loop row source for one quasi-static step in place, and its period count.

    Phases: shift the CP target from the feet's midpoint onto the stance sole
    (``shift_time``), hold it there ``0.3 s``, swing (``swing_time``: the swing sole lifts by
    ``swing_height`` with a :math:`\\sin^2` profile while its position and yaw blend with
    :func:`_smooth`), hold ``0.3 s``, shift back to the new midpoint (``shift_time``), hold
    ``final_hold`` (the COM settles on the CP with the time constant 1/ω ≈ 0.29 s). ZMP:
    eq. (12) with ``dT`` [s], clamped into the support polygon of the commanded feet (both
    soles in double support, the stance sole in single support).

    Parameters
    ----------
    stance : {"left", "right"}
        The foot that stays on the ground.
    feet_start : array_like, shape (2, 4)
        Commanded feet (x, y, z, yaw) at the start, rows left, right.
    swing_end : array_like, shape (4,)
        Where the swing sole lands (x, y, z, yaw).
    """
    feet0 = np.array(feet_start, dtype=float)
    i_st, i_sw = (0, 1) if stance == "left" else (1, 0)
    end = np.array(swing_end, dtype=float)
    feet1 = feet0.copy()
    feet1[i_sw] = end
    hold, final = 0.3, final_hold
    t_sw0 = shift_time + hold
    t_sw1 = t_sw0 + swing_time
    t_back = t_sw1 + hold
    total = t_back + shift_time + final
    mid0, mid1 = 0.5 * (feet0[0, :2] + feet0[1, :2]), 0.5 * (feet1[0, :2] + feet1[1, :2])
    st_xy = feet0[i_st, :2]
    support_code = 1 if stance == "left" else 2
    t_start: list[float] = []
    polygons = (support_polygon(feet0[:, [0, 1, 3]]), support_polygon(feet0[[i_st]][:, [0, 1, 3]]),
                support_polygon(feet1[:, [0, 1, 3]]))  # fmt: skip
    law = BufferedFunction(build_cp_control_law())  # eq. (12)

    def row(t: float, y: BipedOutputs, plant: BipedPlant) -> Row:
        if not t_start:
            t_start.append(t)
        tau = t - t_start[0]
        feet = feet0.copy()
        support = 0
        if tau < t_sw0:
            target = mid0 + _smooth(tau / shift_time) * (st_xy - mid0)
            poly = polygons[0]
        elif tau < t_sw1:
            s = (tau - t_sw0) / swing_time
            b = _smooth(s)
            feet[i_sw] = feet0[i_sw] + b * (end - feet0[i_sw])
            feet[i_sw, 2] = swing_height * math.sin(math.pi * s) ** 2
            target, support, poly = st_xy, support_code, polygons[1]
        else:
            feet = feet1
            target = st_xy + _smooth((tau - t_back) / shift_time) * (mid1 - st_xy)
            poly = polygons[2]
        law.inputs[0][:] = y.cp
        law.inputs[1][:] = target
        law.inputs[2][0] = plant.omega
        law.inputs[3][0] = dT
        law.evaluate()
        zmp = closest_point_unchecked(law.outputs[0], poly)
        return {"zmp_cmd_x": zmp[0], "zmp_cmd_y": zmp[1], "support": support,
                "foot_left_x": feet[0, 0], "foot_left_y": feet[0, 1], "foot_left_z": feet[0, 2],
                "foot_left_yaw": feet[0, 3], "foot_right_x": feet[1, 0],
                "foot_right_y": feet[1, 1], "foot_right_z": feet[1, 2],
                "foot_right_yaw": feet[1, 3]}  # fmt: skip

    return row, round(total / 0.001)


def controller_inputs(out: object, push: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``u`` (:data:`BIPED_INPUT_NAMES` order) filled from a CP controller's output ``out``
    (:class:`~cpmodel.controllers.ControllerOutput`) and the push force ``push`` [N]."""
    o: Any = out
    u[0:2], u[2:5], u[5:8], u[8] = o.zmp_cmd, o.foot_left, o.foot_right, o.support
    u[9:11], u[11], u[12] = push, o.foot_left_yaw, o.foot_right_yaw
    return u


def assert_replays(plant: BipedPlant, saved: np.ndarray,
                   replay: list[tuple[np.ndarray, np.ndarray]]) -> None:
    """Restore ``saved`` and step the recorded inputs again: every state bit for bit as
    recorded."""
    plant.set_state(saved)
    for ui, state in replay:
        plant.step_array(1, ui)
        np.testing.assert_array_equal(plant.get_state(), state)
