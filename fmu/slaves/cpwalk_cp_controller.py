r"""FMI 2.0 co-simulation slave ``CapturePointController``: the CP controller, CPT or CPS.

The control law is :class:`cpmodel.controllers.CapturePointController` (the symbolic CasADi
Functions evaluated through buffers): from the measured COM state the capture point (eq. 7)

.. math:: \xi = x + \dot x / \omega,

the desired ZMP of the CP control law (eq. 12)

.. math:: p_d = \frac{1}{1 - b}\,\xi_d - \frac{b}{1 - b}\,\xi, \qquad b = e^{\omega\,dT},

with the target :math:`(\xi_d, dT)` of the gait plan at :math:`t_k` (``mode`` 0 = CPT:
constant ``dT`` and :math:`\xi_d = \xi_{ref}(t_k + dT)`; ``mode`` 1 = CPS:
:math:`\xi_d = \xi_{eos}` and the saw-tooth :math:`dT`), projected onto the support polygon
(tilting avoidance, Sec. III-D) to the commanded ZMP ``zmp_cmd``.

FMI semantics: ``doStep(t_k, h)`` computes all outputs from the inputs at :math:`t_k` (the
values set before the call) and holds them over the step (a sampled-data controller); its
state is the plan window of :mod:`cpmodel.cp_system` (phase, footholds, end-of-step CPs,
support polygon), saved and restored with the FMU state. Right after
initialization the outputs are those of :math:`t` = start time and the current inputs.
Parameters (``mode``, ``dT``, gait, ...) are read when initialization ends; invalid ones make
``fmi2ExitInitializationMode`` return fmi2Error with a logged message naming the parameter;
non-finite inputs make ``fmi2DoStep`` return fmi2Error and leave the outputs unchanged. See
:mod:`fmu._slave_common` for how pythonfmu 0.7.0 statuses are mapped (exceptions would be
fmi2Fatal there; the slave never raises).

This script is copied into the FMU by pythonfmu; ``cpmodel`` and ``fmu`` are imported from the
host's Python environment (cpwalk installed), not bundled.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cpmodel import controllers as _controllers
from cpmodel.parameters import check_parameters, parameters_of
from fmu._slave_common import ControllerSlave, controller_plan

__all__ = ["CapturePointController"]



class CapturePointController(ControllerSlave):
    """CP controller (CPT or CPS, parameter ``mode``) on the gait plan of its parameters."""

    MODEL = "CapturePointController"
    description = ("Capture Point walking controller (Englsberger et al. IROS 2011): CP "
                   "tracking (mode 0, CPT) or end-of-step (mode 1, CPS) control, eq. 12, with "
                   "tilting avoidance; cpwalk")  # fmt: skip

    # ---------------------------------------------------------------- model
    def _build(self) -> None:
        par = self._par
        check_parameters({p.name: par(p.name) for p in parameters_of(self.MODEL)}, self.MODEL)
        plan = controller_plan(par, self.MODEL)
        self._ctrl = _controllers.CapturePointController(
            plan, par("mode"), dT=par("dT"), dT_min=par("dT_min"),
            cpt_reference=par("cpt_reference"),
        )  # fmt: skip

    def _publish_initial(self) -> bool:
        self._ctrl.seek(self._start_time)  # a start time past the first phase
        return self._compute(self._start_time)

    def _save_model(self) -> Any:
        return self._ctrl.get_state().tolist()  # the plan window of cpmodel.cp_system

    def _restore_model(self, state: Any) -> None:
        self._ctrl.set_state(np.asarray(state, dtype=float))
