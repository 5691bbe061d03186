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
from cpmodel.parameters import check_parameters, parameters_of
from cpmodel.preview import PATTERN_DT, compute_preview_gains
from fmu._slave_common import ControllerSlave, controller_plan

__all__ = ["PreviewController"]


class PreviewController(ControllerSlave):
    """Preview-control walking controller on the gait plan of its parameters."""

    MODEL = "PreviewController"
    description = ("Kajita 2003 preview-control walking controller with COM/ZMP stabiliser "
                   "(baseline for the Capture Point controllers); cpwalk")  # fmt: skip

    # ---------------------------------------------------------------- model
    def _build(self) -> None:
        par = self._par
        check_parameters({p.name: par(p.name) for p in parameters_of(self.MODEL)}, self.MODEL)
        horizon = par("preview_horizon")
        plan = controller_plan(par, self.MODEL)
        gait = plan.params
        gains = compute_preview_gains(gait.com_height, gait.gravity, dt=PATTERN_DT,
                                      horizon=horizon)  # fmt: skip
        self._ctrl = _controllers.PreviewController(plan, gains=gains)

    def _publish_initial(self) -> bool:
        self._ctrl.reset()
        self._ctrl.seek(self._start_time)  # a start time past the first phase
        return self._compute(self._start_time)

    def _save_model(self) -> Any:
        return self._ctrl.get_state().tolist()

    def _restore_model(self, state: Any) -> None:
        self._ctrl.set_state(np.asarray(state, dtype=float))
