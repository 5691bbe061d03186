r"""Shared machinery of the cpwalk pythonfmu slaves (FMI 2.0 co-simulation).

Every slave registers the variables of its model from the interface table
(:func:`fmu.interface.variables_of`) in table order; the value reference of a variable is its
position in that list. Values live in one flat Python list ``self._v`` (index = value
reference), so the getters and setters of the hot path are list look-ups: no per-variable
Python objects, no conversions.

Life cycle and FMI semantics (DESIGN.md):

* ``__init__`` (``fmi2Instantiate``) only registers variables with the table's start values.
  Parameters are read when initialization ends (``exit_initialization_mode``), so start values
  set by the importer are honoured. Parameters are ``variability="fixed"``: setting one after
  initialization is refused (fmi2Error).
* ``exit_initialization_mode`` builds the cpmodel objects from the parameters (their
  constructors validate and raise :class:`~cpmodel.errors.InvalidParameterError` naming the
  parameter) and computes the outputs at the start time, so they are valid right after
  initialization.
* ``do_step(t_k, h)`` is implemented by each slave; on non-finite inputs it refuses the step
  (no output changes, so no NaN is ever emitted).
* ``fmi2GetFMUstate``/``fmi2SetFMUstate`` (and serialisation, JSON) save and restore the whole
  internal state: all variable values (inputs, parameters, latest outputs), the current time,
  the life-cycle flags and the model's internal state (:meth:`CPWalkSlave._save_model`).

How errors reach the importer (pythonfmu 0.7.0, measured with fmpy 0.3.32)
-------------------------------------------------------------------------
pythonfmu's C++ wrapper maps a Python exception raised in any callback (also in
``exit_initialization_mode``) to **fmi2Fatal** ("Fatal py exception encountered: ..." in the
log; it also drops its references to the Python class and instance, so the component must
not be used any more), ``do_step`` returning ``False`` to **fmi2Discard**, and it has no way
to return **fmi2Error**: return values of the other callbacks are ignored, and ``self.log(msg,
Fmi2Status.error)`` only logs (and only when the importer instantiated with
``loggingOn=True``). After any of these, fmpy can still call ``fmi2FreeInstance`` and
instantiate again. The slaves therefore never raise: every callback catches its errors,
logs them with status fmi2Error (category ``logStatusError``) and returns normally
(``do_step`` returns ``False``). The FMU binary built by :mod:`fmu.build` is a small status
shim around pythonfmu's library that turns any call during which an fmi2Error message was
logged into the return value fmi2Error, always lets the real library log (it forwards
warnings and errors to the importer whatever ``loggingOn`` says, other messages only when
logging is on), and leaves every other status alone. Without the shim (``status_shim=False``
or a platform without it) the same slaves give fmi2OK/fmi2Discard with the error in the log.
Messages are sanitised (``%`` doubled), because the FMI logger treats them as printf formats.
"""

from __future__ import annotations

import json
import math
from abc import abstractmethod
from collections.abc import Callable, Sequence
from typing import Any, ClassVar, Literal

import numpy as np
from pythonfmu import (
    Boolean,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Status

from cpmodel._validation import check_finite
from cpmodel.errors import CPWalkError, InvalidParameterError
from cpmodel.gait import GaitParameters, GaitPlan
from cpmodel.parameters import MAX_TEXT_LENGTH, dataclass_fields, parameters_of
from fmu.interface import CONTROLLER_MODELS, Variable, variables_of

__all__ = [
    "CONTROLLER_OUTPUT_NAMES",
    "STEP_OUTPUT_NAMES",
    "TIME_TOLERANCE",
    "CPWalkSlave",
    "ControllerSlave",
    "controller_output_values",
    "controller_plan",
    "gait_parameters",
    "output_writer",
    "value_references",
]

#: Relative tolerance on the communication time a slave expects [-] (times are compared as
#: ``|t - t_expected| <= TIME_TOLERANCE * (1 + |t|)``).
TIME_TOLERANCE = 1e-9

#: Controller outputs in the order :func:`controller_output_values` produces them.
CONTROLLER_OUTPUT_NAMES: tuple[str, ...] = (
    "zmp_cmd_x", "zmp_cmd_y", "zmp_des_x", "zmp_des_y", "cp_x", "cp_y",
    "cp_des_x", "cp_des_y", "cp_ref_x", "cp_ref_y", "dT_now",
    "foot_left_x", "foot_left_y", "foot_left_z", "foot_right_x", "foot_right_y", "foot_right_z",
    "support", "step_index", "walking_done", "projection_case", "foot_left_yaw", "foot_right_yaw",
)  # fmt: skip


#: Outputs of the adjusted step (:attr:`~cpmodel.controllers.ControllerOutput.next_foot`,
#: ``step_duration``), CapturePointController only.
STEP_OUTPUT_NAMES: tuple[str, ...] = ("next_foot_x", "next_foot_y", "step_duration")


def value_references(model: str) -> dict[str, int]:
    """Variable name -> value reference of ``model`` (its position in the interface table)."""
    return {var.name: vr for vr, (var, _) in enumerate(variables_of(model))}


def output_writer(
    vrs: dict[str, int], names: Sequence[str]
) -> Callable[[list[Any], list[Any]], None]:
    """A function ``write(values_list, outputs)`` storing ``outputs`` (ordered as ``names``).

    A single slice assignment when the value references of ``names`` are contiguous and
    increasing (the case for the interface table), else one assignment per variable.
    """
    idx = [vrs[n] for n in names]
    if idx == list(range(idx[0], idx[0] + len(idx))):
        lo, hi = idx[0], idx[0] + len(idx)

        def write_slice(v: list[Any], out: list[Any]) -> None:
            v[lo:hi] = out

        return write_slice

    pairs = tuple(enumerate(idx))

    def write_scatter(v: list[Any], out: list[Any]) -> None:
        for j, i in pairs:
            v[i] = out[j]

    return write_scatter


def controller_output_values(o: Any) -> list[Any]:
    """The values of a :class:`~cpmodel.controllers.ControllerOutput` as plain Python scalars,
    ordered as :data:`CONTROLLER_OUTPUT_NAMES`."""
    return [
        *o.zmp_cmd.tolist(), *o.zmp_des.tolist(), *o.cp.tolist(), *o.cp_des.tolist(),
        *o.cp_ref.tolist(), float(o.dT_now), *o.foot_left.tolist(), *o.foot_right.tolist(),
        int(o.support), int(o.step_index), bool(o.walking_done), int(o.projection_case),
        float(o.foot_left_yaw), float(o.foot_right_yaw),
    ]  # fmt: skip


def controller_plan(value: Callable[[str], Any], model: str, **fixed: Any) -> GaitPlan:
    """The gait plan of a controller FMU's parameters: the footstep plan of the String
    parameter ``footsteps`` (JSON, :mod:`cpmodel.footsteps`) or, when it is empty, the straight
    plan of ``n_steps``, ``step_length``, ... (``value`` and ``fixed`` as
    :func:`gait_parameters`)."""
    params = gait_parameters(value, model, **fixed)
    text = value("footsteps")
    if text:
        return GaitPlan.from_footsteps(text, params)
    return GaitPlan.from_parameters(params)


def gait_parameters(
    value: Callable[[str], Any], model: str | None = None, **fixed: Any
) -> GaitParameters:
    """:class:`~cpmodel.gait.GaitParameters` from FMU parameters (``value(name)``).

    Reads every plan parameter of the table (:mod:`cpmodel.parameters`) that the controller
    FMU ``model`` has (default: those both controller FMUs have; choices such as
    ``eos_method``/``first_swing`` as their Integer codes, pairs such as ``cp_offset`` as two
    scalars); ``fixed`` gives fields the FMU does not have as parameters or that the caller
    reads itself. The other fields keep their defaults (e.g. ``dT`` of the preview controller).
    """
    models = CONTROLLER_MODELS if model is None else (model,)
    names = [p.name for p in parameters_of("GaitParameters")
             if p.field_name not in fixed and all(m in p.models for m in models)]
    kwargs = dataclass_fields("GaitParameters", {n: value(n) for n in names})
    kwargs.update(fixed)
    return GaitParameters(**kwargs)


def _value_kind(value: Any) -> str:
    """"Boolean", "Integer", "Real" or "String" (NumPy scalars count as their Python kind),
    else "?"."""
    if isinstance(value, str):
        return "String"
    if isinstance(value, bool | np.bool_):
        return "Boolean"
    if isinstance(value, int | np.integer):
        return "Integer"
    if isinstance(value, float | np.floating):
        return "Real"
    return "?"


def _sanitize(message: str) -> str:
    # the FMI logger callback treats the message as a printf format
    return message.replace("%", "%%")


def _typed_start(var: Variable) -> Any:
    if var.type == "String":
        return str(var.start)
    if var.type == "Real":
        return float(var.start)
    if var.type == "Integer":
        return int(var.start)
    return bool(var.start)


class CPWalkSlave(Fmi2Slave):
    """Base class of the cpwalk slaves: variables from the interface table, fast accessors,
    errors as logged fmi2Error, full FMU-state handling.

    Subclasses set :attr:`MODEL` (the interface model name, also the class name, i.e. the
    FMU's ``modelName``/``modelIdentifier``) and implement :meth:`_build`,
    :meth:`_publish_initial`, :meth:`_save_model`, :meth:`_restore_model` and ``do_step``.
    """

    #: Interface model name (fmu.interface.MODEL_NAMES).
    MODEL: ClassVar[str]
    #: Variability of the Real outputs: "discrete" (sampled-data controllers) or "continuous".
    REAL_OUTPUT_VARIABILITY: ClassVar[Fmi2Variability] = Fmi2Variability.discrete

    author = "cpwalk"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._v: list[Any] = []
        self._vr: dict[str, int] = {}
        kinds: dict[tuple[str, str], set[int]] = {}
        for var, causality in variables_of(self.MODEL):
            vr = len(self._v)
            self._v.append(_typed_start(var))
            self._vr[var.name] = vr
            kinds.setdefault((var.type, causality), set()).add(vr)
            self.register_variable(self._scalar_variable(var, causality, vr))
            if self.vars[vr].name != var.name:  # pythonfmu numbers variables in order
                raise RuntimeError(f"value reference of {var.name} is not {vr}")

        def vrs(types: tuple[str, ...], causalities: tuple[str, ...]) -> frozenset[int]:
            return frozenset().union(*(kinds.get((t, c), set())
                                       for t in types for c in causalities))  # fmt: skip

        self._readable = {t: vrs((t,), ("input", "output", "parameter"))
                          for t in ("Real", "Integer", "Boolean", "String")}  # fmt: skip
        self._settable_init = {t: vrs((t,), ("input", "parameter"))
                               for t in ("Real", "Integer", "Boolean", "String")}  # fmt: skip
        types = ("Real", "Integer", "Boolean", "String")
        self._settable_run = {t: vrs((t,), ("input",)) for t in types}
        self._settable = self._settable_init
        self._param_vrs = tuple(sorted(vrs(types, ("parameter",))))
        self._known_vrs = tuple(sorted(vrs(types,
                                           ("input", "parameter"))))  # fmt: skip
        self._in_init = False
        self._init_key: tuple[Any, ...] | None = None
        self._names = {vr: name for name, vr in self._vr.items()}
        self._initialized = False
        self._failed: str | None = None
        self._start_time = 0.0
        self._time = 0.0
        self._params_key: tuple[Any, ...] | None = None

    # ---------------------------------------------------------------- registration
    def _scalar_variable(self, var: Variable, causality: str, vr: int) -> Any:
        values = self._v

        def getter() -> Any:
            return values[vr]

        def setter(x: Any) -> None:
            values[vr] = x

        kind = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}[var.type]
        kwargs: dict[str, Any] = {"description": var.description, "getter": getter,
                                  "setter": setter}  # fmt: skip
        if causality == "parameter":
            kwargs.update(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        elif causality == "input":
            kwargs.update(causality=Fmi2Causality.input,
                          variability=Fmi2Variability.continuous if var.type == "Real"
                          else Fmi2Variability.discrete)  # fmt: skip
        else:
            kwargs.update(causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                          variability=self.REAL_OUTPUT_VARIABILITY if var.type == "Real"
                          else Fmi2Variability.discrete)  # fmt: skip
        return kind(var.name, **kwargs)

    # ---------------------------------------------------------------- logging / errors
    def _log_error(self, message: str) -> None:
        """Log ``message`` with status fmi2Error (the shim then returns fmi2Error)."""
        self.log(_sanitize(message), Fmi2Status.error)

    def _log_info(self, message: str) -> None:
        self.log(_sanitize(message), Fmi2Status.ok)

    def _fail(self, message: str) -> None:
        """Initialization failed: log, and refuse every later step until reset."""
        self._failed = message
        self._initialized = False
        self._log_error(message)

    def _refuse_step(self, current_time: float) -> bool:
        """Log why ``do_step`` cannot run (failed or not initialized); returns False."""
        if self._failed is not None:
            self._log_error(f"{self.MODEL}: doStep refused at t = {current_time!r} s, "
                            f"initialization failed: {self._failed}")  # fmt: skip
        else:
            self._log_error(f"{self.MODEL}: doStep at t = {current_time!r} s before "
                            "initialization ended")  # fmt: skip
        return False

    def _reject_nonfinite(self, current_time: float, vrs: Sequence[int]) -> bool:
        """Log the non-finite inputs among ``vrs`` (after a cheap sum check fired).

        Returns True if an input is really non-finite (the step must be refused), False if
        the sum only overflowed.
        """
        bad = [f"{self._names[i]} = {self._v[i]!r}" for i in vrs
               if not math.isfinite(self._v[i])]  # fmt: skip
        if bad:
            self._log_error(f"{self.MODEL}: non-finite input at t = {current_time!r} s: "
                            + ", ".join(bad) + "; step refused, outputs kept")  # fmt: skip
            return True
        return False

    def _reject_nonfinite_outputs(
        self, current_time: float, kept: Literal["outputs", "outputs and state"] = "outputs"
    ) -> bool:
        """Log a step refused for its non-finite outputs (``kept``: what it left unchanged,
        as the native FMUs say it); returns False (fmi2Error)."""
        self._log_error(f"{self.MODEL}: the step at t = {current_time!r} s produced non-finite "
                        f"outputs; step refused, {kept} kept")  # fmt: skip
        return False

    def _step_error(self, current_time: float, exc: BaseException) -> bool:
        self._log_error(f"{self.MODEL}: doStep failed at t = {current_time!r} s: "
                        f"{type(exc).__name__}: {exc}")  # fmt: skip
        return False

    # ---------------------------------------------------------------- parameters
    def _par(self, name: str) -> Any:
        """Current value of variable ``name``."""
        return self._v[self._vr[name]]

    def _current_params(self) -> tuple[Any, ...]:
        v = self._v
        return tuple(v[i] for i in self._param_vrs)

    # ---------------------------------------------------------------- subclass interface
    @abstractmethod
    def _build(self) -> None:
        """Build the cpmodel objects from the parameters (raises InvalidParameterError)."""

    @abstractmethod
    def _publish_initial(self) -> bool:
        """Compute the outputs at ``self._start_time``; False (logged) if impossible."""

    @abstractmethod
    def _save_model(self) -> Any:
        """JSON-serialisable internal state of the model (beyond the variable values)."""

    @abstractmethod
    def _restore_model(self, state: Any) -> None:
        """Restore :meth:`_save_model`'s state."""

    # ---------------------------------------------------------------- FMI life cycle
    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        try:
            self._start_time = check_finite(start_time, "startTime")
        except CPWalkError as exc:
            self._fail(f"{self.MODEL}: setupExperiment: {exc}")

    def enter_initialization_mode(self) -> None:
        self._in_init = True
        self._init_key = None

    def _initial_unknowns(self) -> None:
        """Outputs in Initialization Mode (FMI 2.0 ``InitialUnknowns``): the values at the
        start time computed from the current parameters and inputs, as after
        ``exitInitializationMode``. Importers read them to propagate initial values between
        FMUs before initialization ends (libcosim does). Errors are left to
        ``exitInitializationMode``, which reports them."""
        v = self._v
        key = tuple(v[i] for i in self._known_vrs)
        if key == self._init_key or self._failed is not None:
            return
        self._init_key = key
        try:
            self._build()
            self._time = self._start_time
            self._publish_initial()
        except Exception:  # the FMI boundary; reported by exitInitializationMode
            pass

    def exit_initialization_mode(self) -> None:
        self._in_init = False
        if self._failed is not None:
            self._log_error(f"{self.MODEL}: initialization failed earlier: {self._failed}")
            return
        try:
            self._build()
            self._params_key = self._current_params()
            self._time = self._start_time
            ok = self._publish_initial()
        except CPWalkError as exc:
            self._fail(f"{self.MODEL}: invalid parameter: {exc}")
        except Exception as exc:  # the FMI boundary: never let pythonfmu turn it into Fatal
            self._fail(f"{self.MODEL}: initialization failed: {type(exc).__name__}: {exc}")
        else:
            if ok:
                self._initialized = True
                self._settable = self._settable_run
            else:
                self._fail(f"{self.MODEL}: the outputs at the start time "
                           f"{self._start_time!r} s could not be computed")  # fmt: skip

    def terminate(self) -> None:
        pass

    # ---------------------------------------------------------------- accessors (hot path)
    def _bad_get(self, kind: str, vrs: Sequence[int], fill: Any) -> list[Any]:
        self._log_error(f"{self.MODEL}: get{kind}: value references {list(vrs)} are not all "
                        f"{kind} variables")  # fmt: skip
        return [fill] * len(vrs)

    def _bad_set(self, kind: str, vrs: Sequence[int]) -> None:
        wrong = [self._names.get(i, str(i)) for i in vrs if i not in self._settable[kind]]
        phase = "after initialization (parameters are fixed)" if self._initialized else ""
        self._log_error(f"{self.MODEL}: set{kind} refused for {wrong} {phase}".rstrip()
                        + "; nothing was set")  # fmt: skip

    def get_real(self, vrs: Sequence[int]) -> list[float]:
        if self._in_init:
            self._initial_unknowns()
        if self._readable["Real"].issuperset(vrs):
            v = self._v
            return [v[i] for i in vrs]
        return self._bad_get("Real", vrs, 0.0)

    def get_integer(self, vrs: Sequence[int]) -> list[int]:
        if self._in_init:
            self._initial_unknowns()
        if self._readable["Integer"].issuperset(vrs):
            v = self._v
            return [v[i] for i in vrs]
        return self._bad_get("Integer", vrs, 0)

    def get_boolean(self, vrs: Sequence[int]) -> list[bool]:
        if self._in_init:
            self._initial_unknowns()
        if self._readable["Boolean"].issuperset(vrs):
            v = self._v
            return [v[i] for i in vrs]
        return self._bad_get("Boolean", vrs, False)

    def get_string(self, vrs: Sequence[int]) -> list[str]:
        if not self._readable["String"]:
            self._log_error(f"{self.MODEL} has no String variables (getString {list(vrs)})")
            return [""] * len(vrs)
        if self._readable["String"].issuperset(vrs):
            v = self._v
            return [v[i] for i in vrs]
        return self._bad_get("String", vrs, "")

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        if self._settable["Real"].issuperset(vrs):
            v = self._v
            for i, x in zip(vrs, values, strict=True):
                v[i] = x
        else:
            self._bad_set("Real", vrs)

    def set_integer(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        if self._settable["Integer"].issuperset(vrs):
            v = self._v
            for i, x in zip(vrs, values, strict=True):
                v[i] = int(x)
        else:
            self._bad_set("Integer", vrs)

    def set_boolean(self, vrs: Sequence[int], values: Sequence[bool]) -> None:
        if self._settable["Boolean"].issuperset(vrs):
            v = self._v
            for i, x in zip(vrs, values, strict=True):
                v[i] = bool(x)
        else:
            self._bad_set("Boolean", vrs)

    def set_string(self, vrs: Sequence[int], values: Sequence[str]) -> None:
        if not self._readable["String"]:
            self._log_error(f"{self.MODEL} has no String variables (setString {list(vrs)})")
            return
        if not self._settable["String"].issuperset(vrs):
            self._bad_set("String", vrs)
            return
        texts = [x if isinstance(x, str) else None for x in values]
        for i, x in zip(vrs, texts, strict=True):
            if x is None or len(x) > MAX_TEXT_LENGTH:
                got = f"a text of {len(x)} characters" if x is not None else "not a text"
                self._log_error(f"{self.MODEL}: setString refused for {self._names[i]}: "
                                f"{got}, at most {MAX_TEXT_LENGTH} characters allowed; "
                                "nothing was set")  # fmt: skip
                return
        v = self._v
        for i, x in zip(vrs, texts, strict=True):
            v[i] = x

    # ---------------------------------------------------------------- FMU state
    @staticmethod
    def _fmu_state_to_bytes(state: Any) -> bytes:
        """pythonfmu's serializer (JSON), which must never raise (an exception there is
        pythonfmu's fmi2Fatal): a state that cannot be encoded becomes a marker that
        :meth:`_set_fmu_state` refuses. The status shim wraps these bytes in its versioned,
        checksummed header (``fmu/csrc/status_shim.c``)."""
        try:
            return json.dumps(state).encode("utf-8")
        except Exception as exc:  # FMI boundary
            return json.dumps({"invalid": f"{type(exc).__name__}: {exc}"}).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> Any:
        """pythonfmu's deserializer, which must never raise: the status shim validates the
        blob first, and without the shim a blob that is not JSON becomes a marker that
        :meth:`_set_fmu_state` refuses with a logged fmi2Error (never fmi2Fatal)."""
        try:
            return json.loads(bytes(state).decode("utf-8"))
        except Exception as exc:  # FMI boundary
            return {"invalid": f"not a serialized FMU state: {type(exc).__name__}: {exc}"}

    def _get_fmu_state(self) -> dict[str, Any]:
        try:
            model = self._save_model() if self._initialized else None
        except Exception as exc:  # FMI boundary
            self._log_error(f"{self.MODEL}: getFMUstate failed: {type(exc).__name__}: {exc}")
            model = None
        return {
            "model_name": self.MODEL,
            "values": list(self._v),
            "time": self._time,
            "start_time": self._start_time,
            "initialized": self._initialized,
            "failed": self._failed,
            "model": model,
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            if not isinstance(state, dict) or state.get("model_name") != self.MODEL:
                got = state.get("invalid", "") if isinstance(state, dict) else ""
                raise InvalidParameterError(
                    "FMUstate", got or type(state).__name__,
                    f"a state saved by a {self.MODEL} instance",
                )
            values = list(state["values"])
            if len(values) != len(self._v):
                raise InvalidParameterError("FMUstate", len(values),
                                            f"{len(self._v)} variable values")  # fmt: skip
            if any(_value_kind(x) != _value_kind(y) for x, y in zip(values, self._v,
                                                                   strict=True)):
                raise InvalidParameterError("FMUstate", "values",
                                            "values of this FMU's variable types")  # fmt: skip
            time, start_time = float(state["time"]), float(state["start_time"])
            failed, initialized = state["failed"], bool(state["initialized"])
            if not (math.isfinite(time) and math.isfinite(start_time)):
                raise InvalidParameterError("FMUstate", time, "a finite time")
            if failed is not None and not isinstance(failed, str):
                raise InvalidParameterError("FMUstate", failed, "a failure message or None")
            self._v[:] = values
            self._time = time
            self._start_time = start_time
            self._failed = failed
            self._initialized = initialized
            self._settable = self._settable_run if self._initialized else self._settable_init
            if self._initialized:
                key = self._current_params()
                if key != self._params_key:
                    self._build()
                    self._params_key = key
                self._restore_model(state["model"])
        except Exception as exc:  # FMI boundary
            self._log_error(f"{self.MODEL}: setFMUstate failed: {type(exc).__name__}: {exc}")


class ControllerSlave(CPWalkSlave):
    """Shared stepping of the controller slaves (CapturePointController, PreviewController).

    Subclasses set ``MODEL`` and build ``self._ctrl`` (an object with
    ``step(t, com, com_vel) -> ControllerOutput``) in ``_build``. Each period: reject
    non-finite inputs (``com_*``, and the logged ``zmp_*``), run the controller at the
    communication time with the inputs of that time, reject non-finite outputs, publish.

    A sampled-data controller: one ``doStep(t, h)`` is one control period (the control
    period is the communication step), its outputs are computed from the inputs at ``t`` and
    held over the whole communication step, whatever ``h`` is; the plan advances at most one
    phase per period, so a ``t`` past the end of the next phase too (a communication step
    longer than a phase) is refused with fmi2Error (the status shim refuses a non-finite or
    non-positive ``h`` and a ``t`` that is not the FMU's time, fmu/native/fmi2_states.h).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._ctrl: Any = None
        self._com = np.zeros(2)
        self._vel = np.zeros(2)
        vr = value_references(self.MODEL)
        self._in_com = (vr["com_x"], vr["com_y"], vr["com_vx"], vr["com_vy"])
        self._in_all = (*self._in_com, vr["zmp_x"], vr["zmp_y"])
        self._write_outputs = output_writer(vr, CONTROLLER_OUTPUT_NAMES)
        # the adjusted step (issue 10): outputs of the controllers that have them
        self._step_vrs = (tuple(vr[n] for n in STEP_OUTPUT_NAMES)
                          if all(n in vr for n in STEP_OUTPUT_NAMES) else None)  # fmt: skip
        # the touchdown inputs (issue 10, contact_timing): the controllers that have them
        self._in_contact = ((vr["contact_left"], vr["contact_right"])
                            if "contact_left" in vr else None)  # fmt: skip

    def _compute(self, t: float) -> bool:
        """Outputs at ``t`` from the current inputs; False (logged) if refused."""
        v = self._v
        i_cx, i_cy, i_vx, i_vy = self._in_com
        cx, cy, vx, vy = v[i_cx], v[i_cy], v[i_vx], v[i_vy]
        s = cx + cy + vx + vy + v[self._in_all[4]] + v[self._in_all[5]]
        if s - s != 0.0 and self._reject_nonfinite(t, self._in_all):
            return False
        com, vel = self._com, self._vel
        com[0], com[1], vel[0], vel[1] = cx, cy, vx, vy
        saved = self._ctrl.get_state()  # a step refused for its outputs keeps the state
        if self._in_contact is None:
            o = self._ctrl.step(t, com, vel)
        else:
            o = self._ctrl.step(t, com, vel, (bool(v[self._in_contact[0]]),
                                              bool(v[self._in_contact[1]])))  # fmt: skip
        out = controller_output_values(o)
        s = sum(out)
        # the sum is not finite if an output is not, or if large finite outputs overflow it
        if s - s != 0.0 and not all(map(math.isfinite, out)):
            self._ctrl.set_state(saved)
            return self._reject_nonfinite_outputs(t, "outputs and state")
        self._write_outputs(v, out)
        if self._step_vrs is not None and o.next_foot is not None:
            i_x, i_y, i_t = self._step_vrs
            v[i_x], v[i_y] = o.next_foot.tolist()
            v[i_t] = float(o.step_duration)
        self._time = t
        return True

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failed is not None or not self._initialized:
            return self._refuse_step(current_time)
        try:
            return self._compute(current_time)
        except Exception as exc:  # the FMI boundary: log as fmi2Error, never raise
            return self._step_error(current_time, exc)
