r"""FMI 2.0 co-simulation slave ``LipPlant``: LIP + first-order ZMP lag + COM bias + push force.

The plant is :class:`cpmodel.plant.LipPlant`; per horizontal axis, with COM position
:math:`x`, velocity :math:`v`, real ZMP :math:`p`, commanded ZMP :math:`p_c` (input
``zmp_cmd``) and push force :math:`F` (input ``push_force``):

.. math::

    \dot x = v, \qquad \dot v = \omega^2 (x - p) + F/m \quad (2), \qquad
    \dot p = (p_c - p)/T \quad (24)

with :math:`\omega = \sqrt{g/z_c}` and :math:`T` = ``zmp_lag`` (0 = ideal: :math:`p = p_c`).
Outputs (eqs. 16-18): ``com = x + com_bias``, ``com_v = v``, ``zmp = p``,
``cp = com + com_v/omega`` (the CP of the measured state).

FMI semantics: the outputs at :math:`t_k` are the plant's outputs in its state at
:math:`t_k` (right after initialization: the initial state ``com0``, ``com_v0``, at rest
ZMP ``p = com0``). ``doStep(t_k, h)`` advances the state by :math:`h` with both inputs held
constant (zero-order hold) using the exact discretisation for that :math:`h`,
:math:`s_{k+1} = A_d(h) s_k + B_d(h) u_k` (:func:`cpmodel.plant.build_lip_discretization`;
the matrices are cached per distinct step size, so any positive :math:`h` is exact, variable
steps included). The update and the outputs evaluate the Functions of
:class:`cpmodel.plant.LipPlant` (:func:`~cpmodel.plant.build_lip_plant_step` followed by
:func:`~cpmodel.plant.build_lip_plant_output`, as :func:`~cpmodel.plant.
build_lip_plant_advance`) through two CasADi buffers that swap the state arrays (no
per-step Function call, no copy).
``doStep`` must be called at the current time of the plant (the end of the previous
step, or the time of a restored FMU state), else it returns fmi2Error. The internal state
(COM position, velocity and real ZMP per axis, and the time) is saved and restored by
``fmi2GetFMUstate``/``fmi2SetFMUstate``. Invalid parameters give fmi2Error at the end of
initialization, non-finite inputs fmi2Error at ``doStep``, each with a logged message naming
the variable (see :mod:`fmu._slave_common`).

This script is copied into the FMU by pythonfmu; ``cpmodel`` and ``fmu`` are imported from the
host's Python environment (cpwalk installed), not bundled.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pythonfmu import Fmi2Variability

from cpmodel import plant as _plant
from cpmodel.errors import InvalidParameterError
from cpmodel.parameters import check_parameters, parameters_of
from fmu._slave_common import TIME_TOLERANCE, CPWalkSlave, value_references

__all__ = ["LipPlant"]

_VR = value_references("LipPlant")
_COM_X, _COM_Y = _VR["com_x"], _VR["com_y"]
_COM_VX, _COM_VY = _VR["com_vx"], _VR["com_vy"]
_ZMP_X, _ZMP_Y = _VR["zmp_x"], _VR["zmp_y"]
_CP_X, _CP_Y = _VR["cp_x"], _VR["cp_y"]
_ZMP_CMD_X, _ZMP_CMD_Y = _VR["zmp_cmd_x"], _VR["zmp_cmd_y"]
_PUSH_X, _PUSH_Y = _VR["push_force_x"], _VR["push_force_y"]
_INPUTS = (_ZMP_CMD_X, _ZMP_CMD_Y, _PUSH_X, _PUSH_Y)
_BIAS_NAMES = ("com_bias_x", "com_bias_y")

#: Control period the plant parameters are built with [s] (the default experiment's step).
NOMINAL_STEP = 0.001
#: Number of distinct step sizes whose discretisation is cached.
MAX_CACHED_STEPS = 64


class LipPlant(CPWalkSlave):
    """Linear inverted pendulum plant with ZMP lag, COM measurement bias and push force."""

    MODEL = "LipPlant"
    REAL_OUTPUT_VARIABILITY = Fmi2Variability.continuous
    description = ("Linear inverted pendulum (eq. 2) with first-order ZMP lag (eq. 24), "
                   "constant COM measurement bias (eq. 16) and push force; exact zero-order-"
                   "hold steps of any size; cpwalk")  # fmt: skip

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._lip: _plant.LipPlant | None = None
        self._steps: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self._h = NOMINAL_STEP
        self._advance = _Advance()
        # state (3 x 2 column-major: x, v, p of the x axis, then of the y axis; COM, COM
        # velocity, real ZMP, true, without bias): the Function's current input buffer
        self._st: np.ndarray = self._advance.state
        self._omega = 1.0

    # ---------------------------------------------------------------- model
    def _build(self) -> None:
        par = self._par
        check_parameters({p.name: par(p.name) for p in parameters_of(self.MODEL)}, self.MODEL)
        bias = tuple(par(n) for n in _BIAS_NAMES)
        com0 = tuple(par(n) for n in ("com0_x", "com0_y"))
        vel0 = tuple(par(n) for n in ("com_vx0", "com_vy0"))
        params = _plant.LipPlantParameters(
            com_height=par("com_height"), gravity=par("gravity"), zmp_lag=par("zmp_lag"),
            com_bias=bias, mass=par("mass"), Ts=NOMINAL_STEP,
        )  # fmt: skip
        lip = _plant.LipPlant(params, com0, vel0)
        self._lip = lip
        self._steps = {NOMINAL_STEP: (lip.Ad, lip.Bd)}
        self._use_step(NOMINAL_STEP, lip.Ad, lip.Bd)
        self._advance.bias[:] = bias
        self._advance.omega[0] = lip.omega
        self._omega = lip.omega

    def _publish_initial(self) -> bool:
        self._st[:] = self._lip.state.ravel(order="F")
        self._time = self._start_time
        y = self._lip.outputs()
        self._write_outputs([*y["com"], *y["com_vel"], *y["zmp"], *y["cp"]])
        return True

    def _save_model(self) -> Any:
        return {"state": self._st.tolist()}

    def _restore_model(self, state: Any) -> None:
        st = [float(x) for x in state["state"]]
        if len(st) != 6:
            raise InvalidParameterError("FMUstate.state", len(st), "6 values")
        self._st[:] = st

    # ---------------------------------------------------------------- stepping
    def _write_outputs(self, y: list[float]) -> None:
        # y = [com, com_vel, zmp, cp] (x, y each), as lip_plant_advance's outputs
        v = self._v
        v[_COM_X], v[_COM_Y], v[_COM_VX], v[_COM_VY], v[_ZMP_X], v[_ZMP_Y], v[_CP_X], \
            v[_CP_Y] = y

    def _use_step(self, h: float, ad: np.ndarray, bd: np.ndarray) -> None:
        self._advance.ad[:] = ad.ravel(order="F")
        self._advance.bd[:] = bd.ravel(order="F")
        self._h = h

    def _set_step_size(self, h: float) -> bool:
        if not (h > 0.0 and math.isfinite(h)):
            self._log_error(f"LipPlant: communication step size must be finite and > 0 s, got "
                            f"{h!r}; step refused")  # fmt: skip
            return False
        coef = self._steps.get(h)
        if coef is None:
            if len(self._steps) >= MAX_CACHED_STEPS:
                self._steps = {NOMINAL_STEP: self._steps[NOMINAL_STEP]}
            p = self._lip.params
            coef = _plant.lip_discretization(self._omega, p.zmp_lag, h, p.mass)
            self._steps[h] = coef
        self._use_step(h, *coef)
        return True

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failed is not None or not self._initialized:
            return self._refuse_step(current_time)
        try:
            v = self._v
            pcx, pcy, fx, fy = v[_ZMP_CMD_X], v[_ZMP_CMD_Y], v[_PUSH_X], v[_PUSH_Y]
            s = pcx + pcy + fx + fy
            if s - s != 0.0 and self._reject_nonfinite(current_time, _INPUTS):
                return False
            # "not <=": a NaN or infinite time is refused too (the status shim checks the time
            # first, fmu/native/fmi2_states.h; this is the check without the shim)
            if not abs(current_time - self._time) <= TIME_TOLERANCE * (1.0 + abs(current_time)):
                self._log_error(f"LipPlant: doStep at t = {current_time!r} s but the plant is "
                                f"at t = {self._time!r} s; step refused")  # fmt: skip
                return False
            if step_size != self._h and not self._set_step_size(step_size):
                return False
            # s_next = Ad s + Bd u for this step size and the outputs of s_next
            # (LipPlant.step, then LipPlant.outputs)
            adv = self._advance
            u = adv.u
            u[0], u[1], u[2], u[3] = pcx, pcy, fx, fy
            adv.evaluate()
            y = adv.y.tolist()  # holds every state entry: finite iff the next state is
            s = sum(y)  # not finite also if large finite values overflow it
            if s - s != 0.0 and not all(map(math.isfinite, y)):
                return self._reject_nonfinite_outputs(current_time)
            self._st = adv.commit()
            self._time = current_time + step_size
            self._write_outputs(y)
            return True
        except Exception as exc:  # the FMI boundary: log as fmi2Error, never raise
            return self._step_error(current_time, exc)


class _Advance:
    """:func:`cpmodel.plant.build_lip_plant_advance` through two buffers of the Function.

    Buffer ``i`` reads ``states[i]`` and writes the next state into ``states[1 - i]``, so a
    step costs one evaluation and no copy; :meth:`commit` makes the written state current
    (a refused step leaves the current one untouched). ``u`` = ``[zmp_cmd (2), push_force
    (2)]``, ``ad``/``bd`` column-major, ``y`` the outputs after the step.
    """

    def __init__(self) -> None:
        f = _plant.build_lip_plant_advance()
        self.states = (np.zeros(6), np.zeros(6))
        self.u, self.ad, self.bd = np.zeros(4), np.zeros(9), np.zeros(6)
        self.bias, self.omega, self.y = np.zeros(2), np.zeros(1), np.zeros(8)
        self._current = 0
        self._buffers = []
        for i in (0, 1):
            buf, trigger = f.buffer()
            args = (self.states[i], self.u[:2], self.u[2:], self.ad, self.bd, self.bias,
                    self.omega)  # fmt: skip
            for k, arr in enumerate(args):
                buf.set_arg(k, memoryview(arr))
            buf.set_res(0, memoryview(self.states[1 - i]))
            buf.set_res(1, memoryview(self.y))
            self._buffers.append((buf, trigger))  # the buffer must outlive its trigger

    @property
    def state(self) -> np.ndarray:
        """The current state array (3 x 2 column-major)."""
        return self.states[self._current]

    def evaluate(self) -> None:
        """Step from the current state into the other array and ``y``."""
        self._buffers[self._current][1]()

    def commit(self) -> np.ndarray:
        """Make the state just computed current; returns it."""
        self._current = 1 - self._current
        return self.states[self._current]
