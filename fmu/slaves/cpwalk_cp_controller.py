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
values set before the call) and holds them over the step (a sampled-data controller); the plan
phase is derived from :math:`t_k`, so the controller has no other internal state. Right after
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
from cpmodel.gait import GaitPlan
from fmu._slave_common import (
    CONTROLLER_OUTPUT_NAMES,
    CPWalkSlave,
    controller_output_values,
    gait_parameters,
    output_writer,
    value_references,
)

__all__ = ["CapturePointController"]

_VR = value_references("CapturePointController")
_COM_X, _COM_Y = _VR["com_x"], _VR["com_y"]
_COM_VX, _COM_VY = _VR["com_vx"], _VR["com_vy"]
_ZMP_X, _ZMP_Y = _VR["zmp_x"], _VR["zmp_y"]
_INPUTS = (_COM_X, _COM_Y, _COM_VX, _COM_VY, _ZMP_X, _ZMP_Y)
_write_outputs = output_writer(_VR, CONTROLLER_OUTPUT_NAMES)


class CapturePointController(CPWalkSlave):
    """CP controller (CPT or CPS, parameter ``mode``) on the gait plan of its parameters."""

    MODEL = "CapturePointController"
    description = ("Capture Point walking controller (Englsberger et al. IROS 2011): CP "
                   "tracking (mode 0, CPT) or end-of-step (mode 1, CPS) control, eq. 12, with "
                   "tilting avoidance; cpwalk")  # fmt: skip

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._ctrl: _controllers.CapturePointController | None = None
        self._com = np.zeros(2)
        self._vel = np.zeros(2)

    # ---------------------------------------------------------------- model
    def _build(self) -> None:
        par = self._par
        plan = GaitPlan.from_parameters(
            gait_parameters(par, dT=par("dT"), dT_min=par("dT_min"))
        )
        self._ctrl = _controllers.CapturePointController(
            plan, par("mode"), dT=par("dT"), dT_min=par("dT_min"),
            cpt_reference=par("cpt_reference"),
        )  # fmt: skip

    def _publish_initial(self) -> bool:
        return self._compute(self._start_time)

    def _save_model(self) -> Any:
        return None  # stateless: the plan phase follows from the communication time

    def _restore_model(self, state: Any) -> None:
        pass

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
