r"""FMI 2.0 co-simulation slave ``PreviewController``: Kajita 2003 preview control baseline.

The controller is :class:`cpmodel.controllers.PreviewController`: the cart-table pattern
generator (jerk input, output :math:`p = c - (z_c/g)\,\ddot c`, integral-augmented LQR with
a ``preview_horizon`` of future reference ZMPs on its own 5 ms grid) gives
:math:`(c_{ref}, \dot c_{ref}, p_{ref})`; a COM/ZMP stabiliser commands

.. math:: p_d = p_{ref} + K_x (c - c_{ref}) + K_v (\dot c - \dot c_{ref}),

clamped to the support polygon (``zmp_cmd``). Outputs use the controller interface of
DESIGN.md; ``cp_des`` is the pattern's CP, ``dT_now`` is 0.

FMI semantics: ``doStep(t_k, h)`` computes the outputs from the inputs at :math:`t_k` and holds
them over the step. The internal state is the pattern generator's (sample index, cart-table
state, integral of the ZMP error, held jerk); it only runs forward in time, and
``fmi2GetFMUstate``/``fmi2SetFMUstate`` save and restore it for rollback. Parameters are read
when initialization ends; invalid ones give fmi2Error with a logged message naming the
parameter; non-finite inputs are refused with fmi2Error (see :mod:`fmu._slave_common`).

This script is copied into the FMU by pythonfmu; ``cpmodel`` and ``fmu`` are imported from the
host's Python environment (cpwalk installed), not bundled.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cpmodel import controllers as _controllers
from cpmodel._validation import check_in_range
from cpmodel.gait import GaitPlan
from cpmodel.preview import compute_preview_gains
from fmu._slave_common import (
    CONTROLLER_OUTPUT_NAMES,
    CPWalkSlave,
    controller_output_values,
    gait_parameters,
    output_writer,
    value_references,
)

__all__ = ["PreviewController"]

_VR = value_references("PreviewController")
_COM_X, _COM_Y = _VR["com_x"], _VR["com_y"]
_COM_VX, _COM_VY = _VR["com_vx"], _VR["com_vy"]
_ZMP_X, _ZMP_Y = _VR["zmp_x"], _VR["zmp_y"]
_INPUTS = (_COM_X, _COM_Y, _COM_VX, _COM_VY, _ZMP_X, _ZMP_Y)
_write_outputs = output_writer(_VR, CONTROLLER_OUTPUT_NAMES)

#: Sample time of the pattern generator's cart-table model [s] (Kajita 2003).
PATTERN_DT = 0.005
#: Longest accepted preview horizon [s] (the gains cost O(N^2) with N = horizon / dt).
MAX_PREVIEW_HORIZON = 10.0


class PreviewController(CPWalkSlave):
    """Preview-control walking controller on the gait plan of its parameters."""

    MODEL = "PreviewController"
    description = ("Kajita 2003 preview-control walking controller with COM/ZMP stabiliser "
                   "(baseline for the Capture Point controllers); cpwalk")  # fmt: skip

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._ctrl: _controllers.PreviewController | None = None
        self._com = np.zeros(2)
        self._vel = np.zeros(2)

    # ---------------------------------------------------------------- model
    def _build(self) -> None:
        par = self._par
        horizon = check_in_range(par("preview_horizon"), "preview_horizon", PATTERN_DT,
                                 MAX_PREVIEW_HORIZON, "s")  # fmt: skip
        gait = gait_parameters(par)
        plan = GaitPlan.from_parameters(gait)
        gains = compute_preview_gains(gait.com_height, gait.gravity, dt=PATTERN_DT,
                                      horizon=horizon)  # fmt: skip
        self._ctrl = _controllers.PreviewController(plan, gains=gains)

    def _publish_initial(self) -> bool:
        self._ctrl.reset()
        return self._compute(self._start_time)

    def _save_model(self) -> Any:
        return self._ctrl.get_state().tolist()

    def _restore_model(self, state: Any) -> None:
        self._ctrl.set_state(np.asarray(state, dtype=float))

    # ---------------------------------------------------------------- stepping
    def _compute(self, t: float) -> bool:
        """Outputs at ``t`` from the current inputs; False (logged) if refused."""
        v = self._v
        cx, cy, vx, vy = v[_COM_X], v[_COM_Y], v[_COM_VX], v[_COM_VY]
        s = cx + cy + vx + vy + v[_ZMP_X] + v[_ZMP_Y]
        if s - s != 0.0 and self._reject_nonfinite(t, _INPUTS):
            return False
        com, vel = self._com, self._vel
        com[0], com[1], vel[0], vel[1] = cx, cy, vx, vy
        out = controller_output_values(self._ctrl.step(t, com, vel))
        s = sum(out)
        if s - s != 0.0:
            return self._reject_nonfinite_outputs(t)
        _write_outputs(v, out)
        self._time = t
        return True

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failed is not None or not self._initialized:
            return self._refuse_step(current_time)
        try:
            return self._compute(current_time)
        except Exception as exc:  # the FMI boundary: log as fmi2Error, never raise
            return self._step_error(current_time, exc)
