r"""FMI 2.0 co-simulation slave ``BipedPlant``: the MuJoCo biped with its whole-body layer.

The plant is :class:`cpmodel.biped.BipedPlant` (model, sensors, estimator and whole-body
layer are documented there). Per 1 ms control period :math:`T_s` it runs the position-based
ZMP controller (paper Fig. 10) from the commanded ZMP :math:`p_p` (input ``zmp_cmd``), the
measured COM :math:`c_m` and the low-passed measured ZMP :math:`\bar p_m`,

.. math:: \ddot x_d = \omega^2 (c_m - p_p) + k_z\,\omega^2 (\bar p_m - p_p),
          \qquad \omega = \sqrt{g / z_c} \quad (2),

the whole-body IK (COM at :math:`(x_d, z_c)`, soles at the planned ``foot_left_*`` /
``foot_right_*`` positions and yaws ``foot_left_yaw``/``foot_right_yaw`` [rad], torso upright
at the feet's mean yaw), the joint servo set points and two 0.5 ms MuJoCo
physics steps with the push force (inputs ``push_force_x/y``, at the torso COM), then samples
the FT sensors, IMU and encoders. Outputs (DESIGN.md names): the COM estimate plus the
constant measurement error ``com = c + com_bias`` (eq. 16), ``com_v``, the FT-sensor ZMP
``zmp``, the capture point of the measured state ``cp = com + com_v / omega`` (eq. 7),
``fallen`` (latched: torso tilt above 30° or the COM below half of ``com_height``) and the
extra ``torso_tilt`` (true angle of the torso z axis to the vertical [rad]; like ``fallen``
simulation ground truth, not a sensor).

Parameters (read when initialization ends): ``com_height`` (in [0.70, 0.86] m, the
reachable range), ``gravity``, ``com_bias_x/y`` (|.| <= 0.5 m), ``foot_length`` /
``foot_width`` (must be the model's sole, 0.22 x 0.12 m), ``step_width`` (the lateral
distance of the sole centres in the initial stance, in [0.14, 0.40] m); everything else is
:class:`~cpmodel.biped.BipedParameters`' default. Building the plant settles the robot
standing at rest (about 0.2 s of wall time), so ``fmi2ExitInitializationMode`` takes that
long (once per instance and parameter set: building again with equal parameters, e.g. after
the outputs were read in Initialization Mode, resets the settled plant instead); the outputs
are then those of the settled robot at the start time (estimated COM at ``(0, 0)`` plus the
bias, velocity ~0, ZMP ~``(0, 0)``), also when read in Initialization Mode.

The inputs start at :data:`cpmodel.biped.BIPED_INPUT_START`: ``zmp_cmd`` 0, the feet at the
default initial stance ``(0, +-0.10, 0)`` m (the interface table's start 0 would put both
soles at the origin), ``support`` 0, no push, foot yaws 0 (the yaw inputs are the last two
variables of the interface table, appended so that the older value references stay). Stepped
without a controller (the inputs other than the pushes never set away from these start
values), the plant stands: it holds its
initial double-support stance with its own CP feedback (eq. 12 towards the stance midpoint,
see "Stance hold" in :mod:`cpmodel.biped.plant`) for as long as it is stepped; the first step
with any other ``zmp_cmd``, foot or ``support`` value ends that for good (until reset or a
restored FMU state), and the plant tracks its inputs as given (a controller-driven run is
unchanged). The stance-hold flag is part of the FMU state.

FMI semantics: the outputs at :math:`t_k` are those of the last sensor sample.
``doStep(t_k, h)`` advances the plant by :math:`h` (a positive multiple of the 1 ms control
period of at most :data:`MAX_STEP` = 1 s; any other step size gives fmi2Error at once)
with all inputs held (zero-order hold), i.e. :meth:`cpmodel.biped.BipedPlant.step_array`
over :math:`h / T_s` periods, then publishes the new outputs. ``doStep`` must be called at
the plant's current time (else fmi2Error).
Non-finite inputs, ``support`` not in {0, 1, 2} and push forces above 1e4 N give fmi2Error
with the step refused and the outputs kept; a numerically unstable physics step (MuJoCo's
bad-acceleration check) gives fmi2Error and every later step is refused until an FMU state
is restored or the instance is reset. A fall is **not** an error: ``fallen`` becomes true,
the servo set points freeze and the simulation goes on with finite outputs.
``fmi2GetFMUstate``/``fmi2SetFMUstate`` (and serialisation) save and restore the full plant
state (:meth:`cpmodel.biped.BipedPlant.get_state`: MuJoCo's whole integration state, IK warm
start, ZMP controller, servo set-point history, last sensor sample and estimate, fall flag),
so a restored run continues bitwise identically. Invalid parameters give fmi2Error at the end
of initialization with a logged message naming the parameter (see :mod:`fmu._slave_common`).

This script is copied into the FMU by pythonfmu; ``cpmodel``, ``fmu`` and ``mujoco`` are
imported from the host's Python environment (cpwalk installed), not bundled.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pythonfmu import Fmi2Variability

from cpmodel import biped as _biped
from cpmodel._validation import check_in_range
from cpmodel.errors import InvalidParameterError, SimulationError
from fmu._slave_common import TIME_TOLERANCE, CPWalkSlave, value_references

__all__ = ["BipedPlant"]

_VR = value_references("BipedPlant")
_COM_X, _COM_Y = _VR["com_x"], _VR["com_y"]
_COM_VX, _COM_VY = _VR["com_vx"], _VR["com_vy"]
_ZMP_X, _ZMP_Y = _VR["zmp_x"], _VR["zmp_y"]
_CP_X, _CP_Y = _VR["cp_x"], _VR["cp_y"]
_FALLEN, _TILT = _VR["fallen"], _VR["torso_tilt"]
_CONTACT_L, _CONTACT_R = _VR["contact_left"], _VR["contact_right"]
#: Value references of the inputs in :data:`cpmodel.biped.BIPED_INPUT_NAMES` order.
_INPUTS = tuple(_VR[n] for n in _biped.BIPED_INPUT_NAMES)
_SUPPORT_INDEX = _biped.BIPED_INPUT_NAMES.index("support")
_PUSH_INDEX = tuple((i, n) for i, n in enumerate(_biped.BIPED_INPUT_NAMES) if "push" in n)
#: Value references of the Real inputs (all but ``support``).
_REAL_INPUTS = tuple(vr for i, vr in enumerate(_INPUTS) if i != _SUPPORT_INDEX)
_BIAS_NAMES = ("com_bias_x", "com_bias_y")
#: Largest push force per axis the plant accepts [N] (as cpmodel.biped.BipedPlant.step).
MAX_PUSH = 1e4
#: Largest communication step ``doStep`` accepts [s]: a larger step is refused at once
#: (fmi2Error) instead of running for a very long time (1 s = 1000 control periods, about
#: 0.1 s of wall time).
MAX_STEP = 1.0
#: Start values of the foot inputs that differ from the interface table's 0: the default
#: initial stance (cpmodel.biped.BIPED_INPUT_START) [m].
FOOT_INPUT_START = {n: v for n, v in zip(_biped.BIPED_INPUT_NAMES, _biped.BIPED_INPUT_START,
                                         strict=True) if n.startswith("foot") and v != 0.0}


class BipedPlant(CPWalkSlave):
    """MuJoCo biped (50.2 kg, 12 position-servoed joints) with FT-sensor ZMP, kinematic COM
    estimate, position-based ZMP controller and whole-body IK."""

    MODEL = "BipedPlant"
    REAL_OUTPUT_VARIABILITY = Fmi2Variability.continuous
    description = ("MuJoCo multibody biped (50.2 kg, 12 position-servoed joints): FT-sensor "
                   "ZMP, kinematic COM estimate with COM bias (eq. 16), position-based ZMP "
                   "controller and whole-body IK tracking the commanded ZMP and footholds, "
                   "foot flattening of tipping soles; push force; fall detection; "
                   "cpwalk")  # fmt: skip

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        for name, value in FOOT_INPUT_START.items():
            self._v[self._vr[name]] = value
        self._plant: _biped.BipedPlant | None = None
        self._u = np.zeros(len(_biped.BIPED_INPUT_NAMES))
        self._ts = 0.001
        self._broken: str | None = None

    # ---------------------------------------------------------------- model
    def _build(self) -> None:
        par = self._par
        bias = tuple(check_in_range(par(n), n, -0.5, 0.5, "m") for n in _BIAS_NAMES)
        try:
            params = _biped.BipedParameters(
                com_height=par("com_height"), gravity=par("gravity"), com_bias=bias,
                foot_length=par("foot_length"), foot_width=par("foot_width"),
                stance_width=par("step_width"), stabilizer=bool(par("stabilizer")),
                torque_control=bool(par("torque_control")),
            )  # fmt: skip
        except InvalidParameterError as exc:
            if exc.name != "stance_width":
                raise
            raise InvalidParameterError("step_width", exc.value, exc.allowed,
                                        "the initial stance of the biped") from None  # fmt: skip
        plant = self._plant
        if plant is not None and plant.params == params:
            plant.reset()  # bitwise the settled state of a new plant, without the 0.2 s
        else:
            plant = _biped.BipedPlant(params)
        self._plant = plant
        self._ts = params.control_period
        self._broken = None

    def _publish_initial(self) -> bool:
        self._broken = None
        self._time = self._start_time
        self._write_outputs()
        return True

    def _save_model(self) -> Any:
        if self._broken is not None:
            return {"state": None, "broken": self._broken}
        return {"state": self._plant.get_state().tolist(), "broken": None}

    def _restore_model(self, state: Any) -> None:
        if state["broken"] is not None:
            self._broken = str(state["broken"])
            return
        s = np.asarray(state["state"], dtype=float)
        if s.shape != (self._plant.state_size,):
            raise InvalidParameterError("FMUstate.state", s.shape,
                                        f"({self._plant.state_size},) values")  # fmt: skip
        self._plant.set_state(s)
        self._broken = None

    # ---------------------------------------------------------------- stepping
    def _write_outputs(self) -> None:
        # BipedPlant.outputs() (the documented output map), as Python scalars
        y = self._plant.outputs()
        v = self._v
        v[_COM_X], v[_COM_Y] = y.com.tolist()
        v[_COM_VX], v[_COM_VY] = y.com_vel.tolist()
        v[_ZMP_X], v[_ZMP_Y] = y.zmp.tolist()
        v[_CP_X], v[_CP_Y] = y.cp.tolist()
        v[_FALLEN] = bool(y.fallen)
        v[_CONTACT_L], v[_CONTACT_R] = bool(y.contact_left), bool(y.contact_right)
        v[_TILT] = self._plant.torso_tilt()

    def _periods(self, h: float) -> int:
        """Number of control periods in ``h``; 0 (logged) if ``h`` is not a multiple."""
        ts = self._ts
        if h > MAX_STEP:
            self._log_error(f"BipedPlant: communication step size must be <= {MAX_STEP!r} s "
                            f"(the plant's maximum step), got {h!r}; step refused")  # fmt: skip
            return 0
        n = round(h / ts) if (h > 0.0 and math.isfinite(h)) else 0
        if n < 1 or abs(h - n * ts) > 1e-9 * max(1.0, h):
            self._log_error(f"BipedPlant: communication step size must be a positive multiple "
                            f"of the control period {ts!r} s, got {h!r}; step refused")  # fmt: skip
            return 0
        return n

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failed is not None or not self._initialized:
            return self._refuse_step(current_time)
        if self._broken is not None:
            self._log_error(f"BipedPlant: doStep refused at t = {current_time!r} s: "
                            f"{self._broken}; restore an FMU state or reset")  # fmt: skip
            return False
        try:
            v = self._v
            vals = [v[i] for i in _INPUTS]
            s = sum(vals)
            if s - s != 0.0 and self._reject_nonfinite(current_time, _REAL_INPUTS):
                return False
            support = vals[_SUPPORT_INDEX]
            if support not in (0, 1, 2):
                self._log_error(f"BipedPlant: input `support` must be 0 (double), 1 (left) or "
                                f"2 (right), got {support!r} at t = {current_time!r} s; step "
                                "refused, outputs kept")  # fmt: skip
                return False
            for i, name in _PUSH_INDEX:
                if abs(vals[i]) > MAX_PUSH:
                    self._log_error(f"BipedPlant: input `{name}` must be within +-{MAX_PUSH:g}"
                                    f" N, got {vals[i]!r} at t = {current_time!r} s; step "
                                    "refused, outputs kept")  # fmt: skip
                    return False
            # "not <=": a NaN or infinite time is refused too (the status shim checks the time
            # first, fmu/native/fmi2_states.h; this is the check without the shim)
            if not abs(current_time - self._time) <= TIME_TOLERANCE * (1.0 + abs(current_time)):
                self._log_error(f"BipedPlant: doStep at t = {current_time!r} s but the plant is "
                                f"at t = {self._time!r} s; step refused")  # fmt: skip
                return False
            n = self._periods(step_size)
            if n == 0:
                return False
            u = self._u
            u[:] = vals
            try:
                self._plant.step_array(n, u)
            except SimulationError as exc:
                self._broken = f"the physics became unstable: {exc}"
                self._log_error(f"BipedPlant: doStep failed at t = {current_time!r} s: "
                                f"{self._broken}; outputs kept")  # fmt: skip
                return False
            self._time = current_time + step_size
            self._write_outputs()
            return True
        except Exception as exc:  # the FMI boundary: log as fmi2Error, never raise
            return self._step_error(current_time, exc)
