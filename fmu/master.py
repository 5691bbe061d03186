"""A fixed-step co-simulation master for FMI 2.0 and FMI 3.0 co-simulation FMUs, built on fmpy.

:class:`CoSimulation` holds named FMU instances (:class:`FmuInstance`, a thin wrapper of
``fmpy.fmi2.FMU2Slave`` or ``fmpy.fmi3.FMU3Slave``, by the FMU's ``fmiVersion``; FMI 2.0 and
FMI 3.0 instances mix in one system), connections declared by variable names, start values per
instance, and the variables to record. All FMI calls go through :meth:`FmuInstance._call`,
the one place that checks status codes: any status other than OK/warning raises
:class:`~cpmodel.errors.FMUCallError` naming the instance, the call, the communication time,
the status and what the FMU logged.

Macro step at :math:`t_k` (communication step :math:`h`), DESIGN.md semantics
("gauss-seidel", the default):

1. every *controller* instance gets its inputs from the current outputs of their sources
   (the plants' :math:`y(t_k)`) and steps ``doStep(t_k, h)``; a sampled-data controller's
   outputs are then :math:`u(t_k)`, computed from its inputs at :math:`t_k`;
2. every *plant* instance gets its inputs (:math:`u(t_k)`), and the row of :math:`t_k` is
   recorded (plant outputs :math:`y(t_k)`, controller outputs :math:`u(t_k)`, recorded
   inputs: the values of this step);
3. every plant steps ``doStep(t_k, h)``, which makes its outputs :math:`y(t_{k+1})`.

Within a role all instances get their inputs before any of them steps (so a connection
between two plants, or two controllers, has one step of delay), in both stepping loops.

``"jacobi"`` (what libcosim does): all inputs are set from the outputs available at
:math:`t_k`, the row is recorded, then all instances step. The plant then sees the controller
outputs of the previous step, :math:`u(t_{k-1})`: one step of delay in the loop.

Perturbed connections (:meth:`CoSimulation.perturb`): a connected input may be delayed by
:math:`d` macro steps (it gets at :math:`t_k` what its source gave at :math:`t_{k-d}`, and a
given initial value before that: a computation delay of the controller) and a connected Real
input may get a per-step value added after the delay (measurement noise on the plant's
outputs as the controller reads them). Both loops apply them alike; a recorded perturbed input
records what the master wrote.

Initialisation: plants are initialised first (parameters, then
``exitInitializationMode``), then each controller gets its inputs from the plants' initial
outputs before its own ``exitInitializationMode``, so every output is valid at :math:`t_0`.
Roles are taken from the FMU's model name (``fmu.interface.CONTROLLER_MODELS``), or given.

FMI 3.0: variables are addressed by the same names; a ``Float64`` is handled as a Real, an
``Int32`` as an Integer, an ``Enumeration`` (a choice parameter) as an Integer read and set
with ``fmi3GetInt64``/``fmi3SetInt64`` (:meth:`FmuInstance.batch_type`); the start time goes
to ``fmi3EnterInitializationMode`` (FMI 2.0: ``fmi2SetupExperiment``). Both stepping loops
call the FMI 3.0 functions with their own signatures, so the macro steps are the same for
both versions, value for value. A ``fmi3DoStep`` that returns with ``terminateSimulation`` or
``earlyReturn`` set stops the run with :class:`~cpmodel.errors.FMUCallError`
(:data:`FMI3_STOP`: this is a fixed-step master).
"""

from __future__ import annotations

import csv
import ctypes
import shutil
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from ctypes import byref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi2 import calloc as _calloc
from fmpy.fmi2 import free as _free
from fmpy.fmi3 import FMU3Slave

from cpmodel.codegen import compile_source, have_compiler
from cpmodel.errors import FMUCallError, InvalidParameterError
from fmu.interface import CONTROLLER_MODELS
from fmu.model_description3 import FMI2_TYPES, FMI3_TYPES

__all__ = ["CoSimResult", "CoSimulation", "Connection", "FmuInstance", "InputPerturbation",
           "InstancePool", "RawFmi2Calls", "RawFmiCalls", "ValueBatch"]

Role = Literal["controller", "plant"]
Loop = Literal["auto", "python", "compiled"]
Ordering = Literal["gauss-seidel", "jacobi"]


def _route_log(env, instance_name, status, category, message):  # type: ignore[no-untyped-def]
    """The one FMI logger of the process: hands the message to the instance in ``env``."""
    inst = _LOG_ROUTES.get(env or 0)
    if inst is not None:
        inst._logger(env, instance_name, status, category, message)


#: componentEnvironment (``id`` of the instance) -> instance, for :func:`_route_log`.
_LOG_ROUTES: dict[int, FmuInstance] = {}
_ROUTE_LOG = fmi2CallbackLoggerTYPE(_route_log)


#: FMI 3.0 variable type -> the master's type (the FMI 2.0 name).
_FMI3_TYPES = FMI2_TYPES


class FmuInstance:
    """One instance of an FMU (FMI 2.0 or FMI 3.0 co-simulation) with name-based access.

    Parameters
    ----------
    name : str
        Instance name (unique in a :class:`CoSimulation`).
    path : path
        The ``.fmu`` file.
    start_values : mapping, optional
        Variable name -> start value, set in initialization mode.
    role : {"controller", "plant"}, optional
        Default: "controller" for the models in ``fmu.interface.CONTROLLER_MODELS``.
    logging : bool
        Turn the FMU's logging on (messages are collected in :attr:`log` either way when
        the FMU calls the logger).
    """

    def __init__(
        self,
        name: str,
        path: str | Path,
        start_values: Mapping[str, float | int | bool | str] | None = None,
        *,
        role: Role | None = None,
        logging: bool = True,
    ) -> None:
        self.name = name
        self.path = Path(path)
        if not self.path.is_file():
            raise InvalidParameterError("path", str(path), "an existing .fmu file")
        self.model_description = read_model_description(str(self.path))
        md = self.model_description
        if md.coSimulation is None:
            raise InvalidParameterError("path", str(path), "a co-simulation FMU")
        self.model_name = md.modelName
        self.role: Role = role or (
            "controller" if self.model_name in CONTROLLER_MODELS else "plant"
        )
        #: 2 or 3 (the FMU's ``fmiVersion``).
        self.fmi_version = 3 if md.fmiVersion.startswith("3") else 2
        self.variables = {v.name: v for v in md.modelVariables
                          if v.causality != "independent"}  # fmt: skip
        #: Variable name -> "Real", "Integer", "Boolean" or "String" (FMI 3.0 types mapped).
        self.types = {n: (_FMI3_TYPES.get(v.type, v.type) if self.fmi_version == 3 else v.type)
                      for n, v in self.variables.items()}  # fmt: skip
        self.set_start_values(start_values)
        self.log: list[str] = []
        self._logging = logging
        self._unzipdir = extract(str(self.path))
        self._slave: FMU2Slave | FMU3Slave | None = None
        self.time = 0.0

    def set_start_values(self, values: Mapping[str, float | int | bool | str] | None) -> None:
        """Replace the start values (applied in initialization mode); names checked.

        Parameters
        ----------
        values : mapping, optional
            Variable name -> value (parameters and inputs only).
        """
        settable = sorted(n for n, v in self.variables.items()
                          if v.causality in ("parameter", "input"))  # fmt: skip
        for key in dict(values or {}):
            if self._variable(key).causality not in ("parameter", "input"):
                raise InvalidParameterError(
                    f"{self.name}.{key}", key, f"a parameter or input of {self.model_name}: "
                    + ", ".join(settable), "start values are for parameters and inputs",
                )  # fmt: skip
        self.start_values = dict(values or {})

    # ------------------------------------------------------------------ names
    def _variable(self, name: str):  # type: ignore[no-untyped-def]
        try:
            return self.variables[name]
        except KeyError:
            raise InvalidParameterError(
                f"{self.name}.{name}", name,
                f"a variable of {self.model_name}: " + ", ".join(sorted(self.variables)),
            ) from None  # fmt: skip

    def names(self, causality: str) -> list[str]:
        """Variable names of a causality ("input", "output", "parameter")."""
        return [v.name for v in self.variables.values() if v.causality == causality]

    # ------------------------------------------------------------------ FMI calls
    def _call(self, call: str, fn, *args, **kwargs):  # type: ignore[no-untyped-def]
        try:
            return fn(*args, **kwargs)
        except FMICallException as exc:
            status = int(getattr(exc, "status", 3))
            log = " | ".join(self.log[-5:])
            raise FMUCallError(self.name, call, self.time, status, log) from None

    def _logger(self, component, instance_name, status, category, message) -> None:  # type: ignore[no-untyped-def]
        label = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        self.log.append(f"[{label[status] if 0 <= status < 6 else status}] {text}")

    def _fn(self, name: str) -> str:
        """The FMI name of a call of this instance's version ("DoStep" -> "fmi3DoStep")."""
        return f"fmi{self.fmi_version}{name}"

    def instantiate(self) -> None:
        """Load, instantiate and set up the experiment (start time 0).

        An instance kept from an earlier run (:meth:`end`) is reset instead (``fmi2Reset``,
        ``fmi3Reset``: the state right after instantiation, every variable at its start
        value); if the FMU refuses the reset it is freed and instantiated anew.
        """
        if self._slave is not None:
            self.log.clear()
            try:
                self._call(self._fn("Reset"), self._slave.reset)
            except FMUCallError:
                self.terminate()
            else:
                self.time = 0.0
                if self.fmi_version == 2:
                    self._call("fmi2SetupExperiment", self._slave.setupExperiment,
                               startTime=0.0)  # fmt: skip
                return
        md = self.model_description
        if self.fmi_version == 3:
            self._instantiate3()
            return
        self._slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self._unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        cb = fmi2CallbackFunctions()
        # fmpy's addLoggerProxy keeps ONE logger per process (a static in fmpy's logging
        # library, replaced by every instantiation): all instances register the same router,
        # which dispatches on the componentEnvironment the FMU passes back
        _LOG_ROUTES[id(self)] = self
        cb.logger = _ROUTE_LOG
        cb.componentEnvironment = id(self)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(byref(cb))
        except Exception:
            pass
        self._callbacks = cb
        try:
            self._slave.instantiate(callbacks=cb, loggingOn=self._logging)
        except Exception as exc:  # fmpy raises a bare Exception here
            raise FMUCallError(self.name, "fmi2Instantiate", 0.0, 3, str(exc)) from None
        self._call("fmi2SetupExperiment", self._slave.setupExperiment, startTime=0.0)

    def _instantiate3(self) -> None:
        md = self.model_description
        self._slave = FMU3Slave(
            guid=md.guid,
            unzipDirectory=self._unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )

        def log3(env, status, category, message):  # type: ignore[no-untyped-def]
            self._logger(env, self.name, status, category, message)

        try:
            self._slave.instantiate(loggingOn=self._logging, logMessage=log3)
        except Exception as exc:  # fmpy raises a bare Exception here
            log = " | ".join(self.log[-5:])
            raise FMUCallError(self.name, "fmi3InstantiateCoSimulation", 0.0, 3,
                               log or str(exc)) from None  # fmt: skip

    def enter_initialization(self) -> None:
        """Enter initialization mode (FMI 3.0: with the start time 0) and apply the start
        values."""
        s = self._require()
        if self.fmi_version == 3:
            self._call("fmi3EnterInitializationMode", s.enterInitializationMode, startTime=0.0)
        else:
            self._call("fmi2EnterInitializationMode", s.enterInitializationMode)
        if self.start_values:
            self.set(self.start_values)  # one fmi2Set* call per type

    def exit_initialization(self) -> None:
        """Leave initialization mode (parameters are read here)."""
        self._call(self._fn("ExitInitializationMode"), self._require().exitInitializationMode)

    def batch_type(self, name: str) -> str:
        """The type by which variable ``name`` is read and written: :attr:`types`, except an
        FMI 3.0 Enumeration (``Int64`` calls), which is ``"Enumeration"``.

        Parameters
        ----------
        name : str
            Variable name.
        """
        return "Enumeration" if self._variable(name).type == "Enumeration" else self.types[name]

    def set(self, values: Mapping[str, float | int | bool | str]) -> None:
        """Set variables by name (any type)."""
        s = self._require()
        groups: dict[str, tuple[list[int], list]] = {}
        for name, value in values.items():
            v = self._variable(name)
            vrs, vals = groups.setdefault(self.batch_type(name), ([], []))
            vrs.append(v.valueReference)
            vals.append(value)
        if self.fmi_version == 3:
            self._set3(s, groups)
            return
        for typ, (vrs, vals) in groups.items():
            if typ == "Real":
                self._call("fmi2SetReal", s.setReal, vrs, [float(x) for x in vals])
            elif typ == "Integer":
                self._call("fmi2SetInteger", s.setInteger, vrs, [int(x) for x in vals])
            elif typ == "Boolean":
                self._call("fmi2SetBoolean", s.setBoolean, vrs, [bool(x) for x in vals])
            elif typ == "String":
                self._call("fmi2SetString", s.setString, vrs, [str(x) for x in vals])
            else:
                raise InvalidParameterError("type", typ, "Real, Integer, Boolean or String")

    def _set3(self, s: FMU3Slave, groups: dict[str, tuple[list[int], list]]) -> None:
        calls = {"Real": ("fmi3SetFloat64", s.setFloat64, float),
                 "Integer": ("fmi3SetInt32", s.setInt32, int),
                 "Enumeration": ("fmi3SetInt64", s.setInt64, int),
                 "Boolean": ("fmi3SetBoolean", s.setBoolean, bool),
                 "String": ("fmi3SetString", s.setString, str)}  # fmt: skip
        for typ, (vrs, vals) in groups.items():
            call, fn, conv = calls[typ]
            self._call(call, fn, vrs, [conv(x) for x in vals])

    def get(self, names: Sequence[str]) -> list[float]:
        """Get variables by name (returned as floats)."""
        s = self._require()
        out = []
        if self.fmi_version == 3:
            for name in names:
                v = self._variable(name)
                call, fn = {"Float64": ("fmi3GetFloat64", s.getFloat64),
                            "Int32": ("fmi3GetInt32", s.getInt32),
                            "Enumeration": ("fmi3GetInt64", s.getInt64),
                            "Boolean": ("fmi3GetBoolean", s.getBoolean)}[v.type]  # fmt: skip
                out.append(float(self._call(call, fn, [v.valueReference])[0]))
            return out
        for name in names:
            v = self._variable(name)
            if v.type == "Real":
                out.append(self._call("fmi2GetReal", s.getReal, [v.valueReference])[0])
            elif v.type == "Integer":
                out.append(float(self._call("fmi2GetInteger", s.getInteger,
                                            [v.valueReference])[0]))  # fmt: skip
            else:
                out.append(float(self._call("fmi2GetBoolean", s.getBoolean,
                                            [v.valueReference])[0]))  # fmt: skip
        return out

    def do_step(self, t: float, h: float) -> None:
        """``fmi2DoStep(t, h)`` (``fmi3DoStep``)."""
        self.time = t
        out = self._call(self._fn("DoStep"), self._require().doStep,
                         currentCommunicationPoint=t, communicationStepSize=h)  # fmt: skip
        if self.fmi_version == 3 and (out[1] or out[2]):  # terminateSimulation, earlyReturn
            raise _call_error(self, self._fn("DoStep"), t, 7 if out[1] else 8)
        self.time = t + h

    def end(self) -> None:
        """``fmi2Terminate`` (``fmi3Terminate``) and keep the instance for the next
        :meth:`instantiate` (which resets it); an instance the FMU does not let terminate is
        freed."""
        if self._slave is None:
            return
        try:
            self._slave.terminate()
        except FMICallException:
            self.terminate()

    def terminate(self) -> None:
        """Terminate and free the instance (safe to call twice)."""
        if self._slave is None:
            return
        try:
            self._slave.terminate()
        except FMICallException:
            pass
        # fmi2FreeInstance, but keep the shared library loaded (no dlclose): pythonfmu 0.7.0's
        # binary holds static Python state that must outlive the instance (its exit-time
        # use-after-free is handled by the status shim, fmu/build.py); the mapping is
        # released at process exit.
        if self.fmi_version == 3:
            self._slave.fmi3FreeInstance(self._slave.component)
        else:
            self._slave.fmi2FreeInstance(self._slave.component)
        self._slave = None

    def close(self) -> None:
        """:meth:`terminate` and remove the extracted files."""
        self.terminate()
        _LOG_ROUTES.pop(id(self), None)
        shutil.rmtree(self._unzipdir, ignore_errors=True)

    def _require(self) -> FMU2Slave | FMU3Slave:
        if self._slave is None:
            raise FMUCallError(self.name, "(not instantiated)", self.time, 4)
        return self._slave


@dataclass(frozen=True)
class Connection:
    """``source.output -> target.input``."""

    source: str
    output: str
    target: str
    input: str


@dataclass(frozen=True)
class InputPerturbation:
    """The perturbation of one connected input (:meth:`CoSimulation.perturb`).

    Parameters
    ----------
    delay : int
        Macro steps of delay (>= 0).
    initial : float, (instance, variable) or None
        The input's value before the first delayed value arrives: a number, the value of
        that variable after initialization, or (None) the source's value after
        initialization.
    offset : ndarray or None
        Added to the (delayed) value at step k: ``offset[k]`` (Real inputs; one value per
        communication point of the run at least).
    """

    delay: int = 0
    initial: float | tuple[str, str] | None = None
    offset: np.ndarray | None = None


@dataclass
class CoSimResult:
    """Recorded columns of a co-simulation (one row per communication step).

    ``meta``: ``loop`` ("compiled" or "python"), ``instantiate_time`` (instantiation, or the
    reset of pooled instances), ``initialize_time`` (that and the initialization) and
    ``step_time`` (the stepping loop) [s]; with ``run(time_steps=True)`` also
    ``do_step_ns``, instance name -> each doStep call's duration [ns].
    """

    columns: dict[str, np.ndarray]
    step_size: float
    ordering: str
    meta: dict[str, object] = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        """Communication points [s]."""
        return self.columns["time"]

    def to_csv(self, path: str | Path) -> Path:
        """Write all columns (``time`` first)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        names = list(self.columns)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(names)
            for row in zip(*(self.columns[n] for n in names), strict=True):
                w.writerow([repr(float(x)) for x in row])
        return path


class CoSimulation:
    """A system of FMU instances, connected by variable names, stepped at a fixed step.

    Parameters
    ----------
    step_size : float
        Communication step [s], > 0.
    ordering : {"gauss-seidel", "jacobi"}
        See the module docstring.
    pool : InstancePool, optional
        Take the instances from ``pool`` (extracted and instantiated once, reset for every
        run) and keep them there after :meth:`run` instead of freeing them.
    """

    def __init__(self, step_size: float = 0.001, ordering: Ordering = "gauss-seidel", *,
                 pool: InstancePool | None = None) -> None:  # fmt: skip
        if not (np.isfinite(step_size) and step_size > 0):
            raise InvalidParameterError("step_size", step_size, "> 0 s")
        if ordering not in ("gauss-seidel", "jacobi"):
            raise InvalidParameterError("ordering", ordering, "'gauss-seidel' or 'jacobi'")
        self.step_size = float(step_size)
        self.ordering = ordering
        self.instances: dict[str, FmuInstance] = {}
        self.connections: list[Connection] = []
        self.recorded: list[tuple[str, str, str]] = []  # (column, instance, variable)
        self.drivers: list[tuple[str, str, Callable[[float], float]]] = []
        self.vectorized: dict[tuple[str, str], Callable[[np.ndarray], np.ndarray]] = {}
        self.perturbations: dict[tuple[str, str], InputPerturbation] = {}
        self.pool = pool
        self.timing: dict[str, float] = {}

    def add(
        self,
        name: str,
        path: str | Path,
        start_values: Mapping[str, float | int | bool | str] | None = None,
        *,
        role: Role | None = None,
    ) -> FmuInstance:
        """Add an FMU instance."""
        if name in self.instances:
            raise InvalidParameterError("name", name, "a new instance name")
        if self.pool is not None:
            inst = self.pool.get(name, path, start_values, role=role)
        else:
            inst = FmuInstance(name, path, start_values, role=role)
        self.instances[name] = inst
        return inst

    def _inst(self, name: str) -> FmuInstance:
        try:
            return self.instances[name]
        except KeyError:
            raise InvalidParameterError(
                "instance", name, "one of " + ", ".join(self.instances)
            ) from None

    def connect(self, source: str, output: str, target: str, input: str) -> None:
        """Connect ``source.output`` to ``target.input`` (names and causalities checked)."""
        src, dst = self._inst(source), self._inst(target)
        if src._variable(output).causality != "output":
            raise InvalidParameterError(
                f"{source}.{output}", output, "an output of " + source + ": "
                + ", ".join(src.names("output")),
            )  # fmt: skip
        if dst._variable(input).causality != "input":
            raise InvalidParameterError(
                f"{target}.{input}", input, "an input of " + target + ": "
                + ", ".join(dst.names("input")),
            )  # fmt: skip
        self._check_unconnected(target, input)
        self.connections.append(Connection(source, output, target, input))

    def _check_unconnected(self, target: str, input: str) -> None:
        """Raise if ``target.input`` is already connected or driven (listing the free ones)."""
        taken = {c.input: f"connected from {c.source}.{c.output}"
                 for c in self.connections if c.target == target}  # fmt: skip
        taken.update({var: "driven" for iname, var, _fn in self.drivers if iname == target})
        if input in taken:
            free = [n for n in self._inst(target).names("input") if n not in taken]
            raise InvalidParameterError(
                f"{target}.{input}", input,
                f"an unconnected input of {target}: " + (", ".join(free) or "(none left)"),
                f"it is already {taken[input]}",
            )  # fmt: skip

    def connect_by_name(self, source: str, target: str) -> list[Connection]:
        """Connect every output of ``source`` to the input of ``target`` with the same name."""
        src, dst = self._inst(source), self._inst(target)
        made = []
        for name in src.names("output"):
            if name in dst.variables and dst.variables[name].causality == "input":
                self.connect(source, name, target, name)
                made.append(self.connections[-1])
        return made

    def drive(self, instance: str, input: str, fn: Callable[[float], float], *,
              vectorized: Callable[[np.ndarray], np.ndarray] | None = None) -> None:  # fmt: skip
        """Drive an unconnected input with a function of time, set before each macro step.

        Parameters
        ----------
        instance, input : str
            The input.
        fn : callable
            ``fn(t) -> value``.
        vectorized : callable, optional
            ``vectorized(times) -> values``, the same function on an array (the compiled
            loop samples every step at once with it instead of calling ``fn`` per step).
        """
        inst = self._inst(instance)
        if inst._variable(input).causality != "input":
            raise InvalidParameterError(f"{instance}.{input}", input, "an input of " + instance
                                        + ": " + ", ".join(inst.names("input")))  # fmt: skip
        self._check_unconnected(instance, input)
        self.drivers.append((instance, input, fn))
        if vectorized is not None:
            self.vectorized[(instance, input)] = vectorized

    def perturb(self, instance: str, input: str, *, delay: int = 0,
                initial: float | tuple[str, str] | None = None,
                offset: np.ndarray | None = None) -> None:  # fmt: skip
        """Delay a connected input and/or add a per-step offset to it (module docstring).

        Parameters
        ----------
        instance, input : str
            A connected input (:meth:`connect`).
        delay : int
            Macro steps of delay, in [0, 100000].
        initial : float, (instance, variable) or None
            See :class:`InputPerturbation`.
        offset : array_like, optional
            Finite values, one per communication point at least; Real inputs only.
        """
        inst = self._inst(instance)
        inst._variable(input)
        if not any(c.target == instance and c.input == input for c in self.connections):
            raise InvalidParameterError(f"{instance}.{input}", input, "a connected input",
                                        "only a connection can be perturbed")  # fmt: skip
        if isinstance(delay, bool) or not isinstance(delay, int | np.integer) or not (
                0 <= delay <= 100_000):
            raise InvalidParameterError("delay", delay, "an integer in [0, 100000] steps")
        if isinstance(initial, tuple):
            self._inst(initial[0])._variable(initial[1])
        elif initial is not None and not np.isfinite(initial):
            raise InvalidParameterError("initial", initial, "a finite number, (instance, "
                                        "variable) or None")  # fmt: skip
        arr = None
        if offset is not None:
            if inst.types[input] != "Real":
                raise InvalidParameterError(f"{instance}.{input}", inst.types[input],
                                            "a Real input for an offset")  # fmt: skip
            arr = np.ascontiguousarray(offset, dtype=float).ravel()
            if not np.all(np.isfinite(arr)):
                raise InvalidParameterError("offset", "non-finite values", "finite values")
        self.perturbations[(instance, input)] = InputPerturbation(
            int(delay), initial if isinstance(initial, tuple) or initial is None
            else float(initial), arr)  # fmt: skip

    def _perturbation_inits(self) -> dict[tuple[str, str], float]:
        """The initial value of every perturbed input, after initialization."""
        out = {}
        for (iname, var), pert in self.perturbations.items():
            if isinstance(pert.initial, tuple):
                out[(iname, var)] = float(self._inst(pert.initial[0]).get([pert.initial[1]])[0])
            elif pert.initial is None:
                c = next(c for c in self.connections if c.target == iname and c.input == var)
                out[(iname, var)] = float(self._inst(c.source).get([c.output])[0])
            else:
                out[(iname, var)] = pert.initial
        return out

    def _check_offsets(self, n: int) -> None:
        for (iname, var), pert in self.perturbations.items():
            if pert.offset is not None and len(pert.offset) < n:
                raise InvalidParameterError(f"offset of {iname}.{var}",
                                            f"{len(pert.offset)} values",
                                            f"at least {n} (one per communication point)")

    def record(self, spec: Iterable[str | tuple[str, str, str]]) -> None:
        """Record ``"instance.variable"`` (column = variable) or (column, instance, var)."""
        for item in spec:
            if isinstance(item, str):
                inst, _, var = item.partition(".")
                item = (var, inst, var)
            col, inst, var = item
            self._inst(inst)._variable(var)
            self.recorded.append((col, inst, var))

    # ------------------------------------------------------------------ running
    def _exchange(self, targets: Sequence[FmuInstance]) -> None:
        names = {t.name for t in targets}
        by_target: dict[str, dict[str, float]] = {}
        for c in self.connections:
            if c.target in names:
                val = self.instances[c.source].get([c.output])[0]
                by_target.setdefault(c.target, {})[c.input] = val
        for t in targets:
            if t.name in by_target:
                t.set(by_target[t.name])

    def initialize(self) -> None:
        """Instantiate everything; plants first, then controllers (see module docstring)."""
        plants = [i for i in self.instances.values() if i.role == "plant"]
        ctrls = [i for i in self.instances.values() if i.role == "controller"]
        t0 = time.perf_counter()
        for inst in self.instances.values():
            inst.instantiate()
        self.timing["instantiate_time"] = time.perf_counter() - t0
        for inst in plants:
            inst.enter_initialization()
            self._exchange([inst])
            inst.exit_initialization()
        for inst in ctrls:
            inst.enter_initialization()
            self._exchange([inst])
            inst.exit_initialization()

    def run(
        self, stop_time: float, *, progress: bool = False, loop: Loop = "auto",
        time_steps: bool = False,
    ) -> CoSimResult:
        """Initialise, step to ``stop_time`` and return the recording (then free the FMUs).

        Rows are the communication points ``k * step_size``, k = 0 .. round(stop/step).

        Parameters
        ----------
        stop_time : float
            [s], > 0.
        progress : bool
            Show a progress bar (Python loop only; the compiled loop runs in one call).
        loop : {"auto", "python", "compiled"}
            ``"python"`` steps in Python through ctypes; ``"compiled"`` runs the same macro
            steps in a small compiled C loop (``fmu/csrc/cosim_loop.c``) calling the FMUs'
            function pointers directly, with driven inputs sampled beforehand (they are
            functions of time only); ``"auto"`` takes the compiled loop when a C compiler is
            available. Both give identical results (tested).
        time_steps : bool
            Time every ``doStep`` call of every instance (the compiled loop, ``CLOCK_MONOTONIC``
            around the call alone): ``meta["do_step_ns"]`` of the result is then a dict of
            instance name -> the calls' durations [ns], one per macro step. Needs the
            compiled loop.
        """
        if loop not in ("auto", "python", "compiled"):
            raise InvalidParameterError("loop", loop, "'auto', 'python' or 'compiled'")
        if not (np.isfinite(stop_time) and stop_time > 0):
            raise InvalidParameterError("stop_time", stop_time, "> 0 s")
        n = round(stop_time / self.step_size) + 1
        h = self.step_size
        use_c = loop == "compiled" or (loop == "auto" and have_compiler())
        if time_steps and not use_c:
            raise InvalidParameterError("time_steps", time_steps,
                                        "False with the Python loop (timing needs the compiled "
                                        "loop and a C compiler)")  # fmt: skip
        try:
            t0 = time.perf_counter()
            self.timing = {}
            self._check_offsets(n)
            self.initialize()
            inits = self._perturbation_inits()
            if use_c:
                self.timing["initialize_time"] = time.perf_counter() - t0
                t0 = time.perf_counter()
                step_ns = np.zeros((len(self.instances), n)) if time_steps else None
                data = self._compiled_loop().run(self, n, h, inits, step_ns)
                self.timing["step_time"] = time.perf_counter() - t0
                if step_ns is not None:
                    self.timing["do_step_ns"] = dict(zip(self.instances, step_ns, strict=True))
                return self._result(data, n, h, "compiled")
            plan = _SteppingPlan(self)
            plan.prepare_perturbations(self, n, inits)
            self.timing["initialize_time"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            everyone = plan.controllers + plan.plants
            plan.read_outputs(everyone)
            data = np.empty((n, len(self.recorded)))
            from tqdm import tqdm

            for k in tqdm(range(n), disable=not progress, desc="co-simulation", unit="step",
                          mininterval=0.5):  # fmt: skip
                t = k * h
                plan.drive(t)
                if self.ordering == "gauss-seidel":
                    plan.write_inputs(plan.controllers, k)
                    plan.step(plan.controllers, t, h)
                    plan.read_outputs(plan.controllers)
                    plan.write_inputs(plan.plants, k)  # recorded plant inputs: this step's
                    plan.sample(data[k])
                    plan.step(plan.plants, t, h)
                    plan.read_outputs(plan.plants)
                else:
                    plan.write_inputs(everyone, k)
                    plan.sample(data[k])
                    plan.step(everyone, t, h)
                    plan.read_outputs(everyone)
        finally:
            for inst in self.instances.values():
                if self.pool is not None:
                    inst.end()
                else:
                    inst.terminate()
        self.timing["step_time"] = time.perf_counter() - t0
        return self._result(data, n, h, "python")

    def _compiled_loop(self) -> _CompiledLoop:
        """The compiled loop's marshalled system; kept in the pool for the next run of the
        same instances (same components), connections, drivers and recording."""
        insts = list(self.instances.values())
        key = (
            self.ordering,
            tuple((i.name, id(i), i.role, i._require().component,
                   ctypes.cast(i._require().dll[i._fn("DoStep")], ctypes.c_void_p).value)
                  for i in insts),  # the same instances in the same loaded libraries
            tuple((c.source, c.output, c.target, c.input) for c in self.connections),
            tuple((i, v) for i, v, _fn in self.drivers),
            tuple(self.recorded),
            tuple((key, p.delay, p.offset is not None) for key, p in self.perturbations.items()),
        )  # fmt: skip
        loops = self.pool.loops if self.pool is not None else {}
        loop = loops.get(key)
        if loop is None:
            loop = _CompiledLoop(self, {i.name: RawFmiCalls(i) for i in insts})
            if self.pool is not None:
                loops.clear()  # one system per pool at a time: keep the newest
                loops[key] = loop
        return loop

    def _result(self, data: np.ndarray, n: int, h: float, loop: str) -> CoSimResult:
        cols = {"time": np.arange(n) * h}
        for j, (col, _inst, _var) in enumerate(self.recorded):
            cols[col] = data[:, j]
        return CoSimResult(columns=cols, step_size=h, ordering=self.ordering,
                           meta={"loop": loop, **self.timing})  # fmt: skip

    def close(self) -> None:
        """Free all instances and their extracted files (those of a pool stay in it)."""
        if self.pool is not None:
            return
        for inst in self.instances.values():
            inst.close()


class InstancePool:
    """FMU instances kept across runs: each FMU is extracted, its model description read and
    an instance created once; a :class:`CoSimulation` with ``pool=`` takes them from here and
    every run resets them (``fmi2Reset``, ``fmi3Reset``) instead of instantiating anew.

    For campaigns: a worker runs thousands of samples of the same system. A run that fails
    leaves its instance here; the next run resets it (or, if the FMU refuses the reset,
    instantiates it anew). Not thread-safe (one pool per thread).
    """

    def __init__(self) -> None:
        self._instances: dict[tuple[str, str], FmuInstance] = {}
        self._keys: dict[tuple[str, str], tuple[str, str]] = {}
        #: The compiled loop of the last system run from this pool (CoSimulation.run).
        self.loops: dict[tuple[object, ...], object] = {}

    def get(self, name: str, path: str | Path,
            start_values: Mapping[str, float | int | bool | str] | None = None, *,
            role: Role | None = None) -> FmuInstance:  # fmt: skip
        """The pooled instance ``name`` of ``path`` with new start values (created once).

        Parameters
        ----------
        name : str
            Instance name.
        path : path
            The ``.fmu`` file.
        start_values : mapping, optional
            As :class:`FmuInstance` (replaced on every call).
        role : {"controller", "plant"}, optional
            As :class:`FmuInstance`.
        """
        given = (name, str(path))
        key = self._keys.get(given)
        if key is None:
            key = self._keys[given] = (name, str(Path(path).resolve()))
        inst = self._instances.get(key)
        if inst is None:
            inst = self._instances[key] = FmuInstance(name, path, start_values, role=role)
            return inst
        inst.set_start_values(start_values)
        if role is not None:
            inst.role = role
        return inst

    def __len__(self) -> int:
        return len(self._instances)

    def close(self) -> None:
        """Free every instance and its extracted files."""
        for inst in self._instances.values():
            inst.close()
        self._instances.clear()
        self.loops.clear()


_CTYPE = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}
#: FMI 3.0 buffers: fmi3Boolean is a C bool.
_CTYPE3 = {"Real": ctypes.c_double, "Integer": ctypes.c_int32, "Boolean": ctypes.c_bool,
           "Enumeration": ctypes.c_int64}  # fmt: skip
_DTYPE = {"Real": np.float64, "Integer": np.intc, "Boolean": np.intc}
_DTYPE3 = {"Real": np.float64, "Integer": np.int32, "Boolean": np.bool_,
           "Enumeration": np.int64}  # fmt: skip
#: The master's type -> the FMI 3.0 name in the get/set functions.
_FMI3_CALL_TYPES = {**{t: FMI3_TYPES[t] for t in ("Real", "Integer", "Boolean")},
                    "Enumeration": "Int64"}  # fmt: skip
_STATUS = ("OK", "warning", "discard", "error", "fatal", "pending")
#: Outcomes of ``fmi3DoStep`` this fixed-step master does not continue from (an OK status with
#: ``terminateSimulation`` or ``earlyReturn`` set), reported as these statuses (the compiled
#: loop's ST_TERMINATE, ST_EARLY in fmu/csrc/cosim_loop.c).
FMI3_STOP = {7: "the FMU asked to terminate the simulation (fmi3DoStep terminateSimulation)",
             8: "the FMU returned early from fmi3DoStep (earlyReturn), which this fixed-step "
                "master does not allow"}  # fmt: skip


def _call_error(inst: FmuInstance, call: str, t: float, status: int) -> FMUCallError:
    """The error of a failed call (an :data:`FMI3_STOP` outcome: its reason before the log)."""
    log = " | ".join(inst.log[-5:])
    if status in FMI3_STOP:
        log = FMI3_STOP[status] + (f"; {log}" if log else "")
    return FMUCallError(inst.name, call, t, status, log)


class RawFmiCalls:
    """Direct ctypes entry points of one FMI 2.0 or FMI 3.0 instance (no per-call conversion).

    The version is :attr:`FmuInstance.fmi_version`. ``fn["GetReal"]`` etc. are the FMU's own
    functions of its version (FMI 3.0: ``fmi3GetFloat64``, ``fmi3GetInt32``,
    ``fmi3GetBoolean``, called with the extra ``nValues`` argument). The status of every call
    is checked in :meth:`check`, which raises the same :class:`~cpmodel.errors.FMUCallError`
    as :meth:`FmuInstance._call`.
    """

    def __init__(self, inst: FmuInstance) -> None:
        slave = inst._require()
        self.inst = inst
        self.fmi_version = inst.fmi_version
        self.component = slave.component
        dll = slave.dll
        v3 = self.fmi_version == 3
        vr_p = ctypes.POINTER(ctypes.c_uint)
        self.fn: dict[str, object] = {}
        self.names: dict[str, str] = {}
        for name, val_t in (_CTYPE3 if v3 else _CTYPE).items():
            for op in ("Get", "Set"):
                fname = f"fmi3{op}{_FMI3_CALL_TYPES[name]}" if v3 else f"fmi2{op}{name}"
                f = dll[fname]
                f.argtypes = [ctypes.c_void_p, vr_p, ctypes.c_size_t, ctypes.POINTER(val_t),
                              *([ctypes.c_size_t] if v3 else [])]  # fmt: skip
                f.restype = ctypes.c_int
                self.fn[f"{op}{name}"] = f
                self.names[f"{op}{name}"] = fname
        f = dll[inst._fn("DoStep")]
        if v3:
            b_p = ctypes.POINTER(ctypes.c_bool)
            f.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                          b_p, b_p, b_p, ctypes.POINTER(ctypes.c_double)]  # fmt: skip
            self._flags = [ctypes.c_bool() for _ in range(3)]
            self._last = ctypes.c_double()
            self._out = (*(ctypes.byref(b) for b in self._flags), ctypes.byref(self._last))
        else:
            f.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
            self._out = (1,)
        f.restype = ctypes.c_int
        self.do_step_fn = f
        self._step_name = inst._fn("DoStep")

    def check(self, status: int, call: str) -> None:
        if status > 1:
            raise _call_error(self.inst, call, self.inst.time, status)

    def do_step(self, t: float, h: float) -> None:
        self.inst.time = t
        if self.fmi_version == 3:
            status = self.do_step_fn(self.component, t, h, True, *self._out)
            if status <= 1 and (self._flags[1].value or self._flags[2].value):
                status = 7 if self._flags[1].value else 8
        else:
            status = self.do_step_fn(self.component, t, h, 1)
        self.check(status, self._step_name)
        self.inst.time = t + h


#: The former name (FMI 2.0 only), kept for existing callers.
RawFmi2Calls = RawFmiCalls


class ValueBatch:
    """A fixed list of value references of one type of one instance, with its buffer."""

    def __init__(self, raw: RawFmiCalls, typ: str, vrs: list[int]) -> None:
        self.raw = raw
        self.typ = typ
        self.n = len(vrs)
        v3 = raw.fmi_version == 3
        self.vr = (ctypes.c_uint * self.n)(*vrs)
        self.buf = ((_CTYPE3 if v3 else _CTYPE)[typ] * self.n)()
        self.view = np.frombuffer(self.buf, dtype=(_DTYPE3 if v3 else _DTYPE)[typ])
        self._get = raw.fn[f"Get{typ}"]
        self._set = raw.fn[f"Set{typ}"]
        self._args = (raw.component, self.vr, self.n, self.buf, *([self.n] if v3 else []))
        self._get_name = raw.names[f"Get{typ}"]
        self._set_name = raw.names[f"Set{typ}"]

    def read(self) -> None:
        self.raw.check(self._get(*self._args), self._get_name)

    def write(self) -> None:
        self.raw.check(self._set(*self._args), self._set_name)


class _SteppingPlan:
    """The stepping loop's data: output caches, input batches, recording map.

    After each ``doStep`` all outputs of the instance are read once (one ``fmi2Get*`` call
    per type) into a cache; inputs are written from the caches of their sources (one
    ``fmi2Set*`` call per type, values gathered with NumPy views of the ctypes buffers);
    the recording copies from the caches, and recorded inputs come from what the master
    wrote (connected or driven) without an FMI call. No name lookups per step.
    """

    def __init__(self, sim: CoSimulation) -> None:
        insts = list(sim.instances.values())
        self.controllers = [i for i in insts if i.role == "controller"]
        self.plants = [i for i in insts if i.role == "plant"]
        self.raw = {i.name: RawFmiCalls(i) for i in insts}
        self.out: dict[str, list[ValueBatch]] = {}
        where: dict[tuple[str, str], tuple[ValueBatch, int]] = {}
        for inst in insts:
            batches = []
            for typ in ("Real", "Integer", "Boolean"):
                names = [v.name for v in inst.variables.values()
                         if v.causality == "output" and inst.types[v.name] == typ]  # fmt: skip
                if names:
                    b = ValueBatch(self.raw[inst.name], typ,
                               [inst.variables[n].valueReference for n in names])  # fmt: skip
                    batches.append(b)
                    for j, n in enumerate(names):
                        where[(inst.name, n)] = (b, j)
            self.out[inst.name] = batches
        # input batches: per target and type, gathered per source batch
        self.inputs: dict[str, list[tuple[ValueBatch, list[tuple[np.ndarray, np.ndarray,
                                                             np.ndarray]]]]] = {}  # fmt: skip
        written: dict[tuple[str, str], tuple[ValueBatch, int]] = {}
        for inst in insts:
            conns = [c for c in sim.connections if c.target == inst.name]
            entries = []
            for typ in ("Real", "Integer", "Boolean"):
                sel = [c for c in conns if inst.types[c.input] == typ]
                if not sel:
                    continue
                b = ValueBatch(self.raw[inst.name], typ,
                           [inst.variables[c.input].valueReference for c in sel])  # fmt: skip
                for j, c in enumerate(sel):
                    written[(inst.name, c.input)] = (b, j)
                groups: dict[int, tuple[ValueBatch, list[int], list[int]]] = {}
                for j, c in enumerate(sel):
                    src, pos = where[(c.source, c.output)]
                    g = groups.setdefault(id(src), (src, [], []))
                    g[1].append(j)
                    g[2].append(pos)
                gathers = [(b.view, np.array(dst), np.array(pos), src.view)
                           for src, dst, pos in groups.values()]  # fmt: skip
                entries.append((b, gathers))
            self.inputs[inst.name] = entries
        self.written = written
        #: per target instance: (batch, position, delay, offset, init, history)
        self.perturbed: dict[str, list[list[object]]] = {}
        self.drivers = []
        for iname, var, fn in sim.drivers:
            v = sim.instances[iname].variables[var]
            b = ValueBatch(self.raw[iname], sim.instances[iname].batch_type(var),
                           [v.valueReference])  # fmt: skip
            written[(iname, var)] = (b, 0)
            self.drivers.append((b, fn))
        # recording: (source view, positions in it, columns in the row)
        rec: dict[int, tuple[ValueBatch, list[int], list[int]]] = {}
        self.extra: list[tuple[ValueBatch, int]] = []
        for col, (_c, iname, var) in enumerate(sim.recorded):
            key = (iname, var)
            if key in where:
                b, pos = where[key]
            elif key in written:
                b, pos = written[key]
            else:  # an unconnected input or a parameter: read it each step
                v = sim.instances[iname].variables[var]
                typ = sim.instances[iname].batch_type(var)
                b, pos = ValueBatch(self.raw[iname], typ, [v.valueReference]), 0
                self.extra.append((b, 0))
            g = rec.setdefault(id(b), (b, [], []))
            g[1].append(pos)
            g[2].append(col)
        self.rec = [(b.view, np.array(pos), np.array(cols)) for b, pos, cols in rec.values()]

    def read_outputs(self, insts: Sequence[FmuInstance]) -> None:
        for i in insts:
            for b in self.out[i.name]:
                b.read()

    def prepare_perturbations(self, sim: CoSimulation, n: int,
                              inits: dict[tuple[str, str], float]) -> None:  # fmt: skip
        """The perturbed inputs of a run of ``n`` steps (:meth:`CoSimulation.perturb`)."""
        self.perturbed = {}
        for (iname, var), pert in sim.perturbations.items():
            b, j = self.written[(iname, var)]
            self.perturbed.setdefault(iname, []).append(
                [b, j, pert.delay, pert.offset, inits[(iname, var)], np.empty(n)])

    def write_inputs(self, insts: Sequence[FmuInstance], k: int) -> None:
        for i in insts:
            perturbed = self.perturbed.get(i.name, ())
            for b, gathers in self.inputs[i.name]:
                for dst_view, dst, pos, src_view in gathers:
                    dst_view[dst] = src_view[pos]
                for pb, j, d, off, init, hist in perturbed:  # as perturb() in cosim_loop.c
                    if pb is not b:
                        continue
                    v = float(b.view[j])
                    hist[k] = v
                    if d:
                        v = hist[k - d] if k >= d else init
                    if off is not None:
                        v += off[k]
                    b.view[j] = v
                b.write()

    def drive(self, t: float) -> None:
        for b, fn in self.drivers:
            b.buf[0] = fn(t)
            b.write()

    def step(self, insts: Sequence[FmuInstance], t: float, h: float) -> None:
        for i in insts:
            self.raw[i.name].do_step(t, h)

    def sample(self, row: np.ndarray) -> None:
        for b, _ in self.extra:
            b.read()
        for view, pos, cols in self.rec:
            row[cols] = view[pos]


_TYPES = ("Real", "Integer", "Boolean")
_CALLS = ("DoStep", "Get*", "Set*")


class _CsInst(ctypes.Structure):
    """Mirror of ``cs_inst`` in ``fmu/csrc/cosim_loop.c``."""

    _fields_ = [
        ("component", ctypes.c_void_p),
        ("fn", ctypes.c_void_p * 7),
        ("role", ctypes.c_int),
        ("n_out", ctypes.c_int * 3),
        ("out_vr", ctypes.POINTER(ctypes.c_uint) * 3),
        ("out_val", ctypes.c_void_p * 3),
        ("n_in", ctypes.c_int * 3),
        ("in_vr", ctypes.POINTER(ctypes.c_uint) * 3),
        ("in_val", ctypes.c_void_p * 3),
        ("in_src", ctypes.POINTER(ctypes.c_int) * 3),
        ("in_pos", ctypes.POINTER(ctypes.c_int) * 3),
        ("kind", ctypes.c_int),
        ("bbuf", ctypes.POINTER(ctypes.c_bool)),
    ]


class _CsPert(ctypes.Structure):
    """Mirror of ``cs_pert`` in ``fmu/csrc/cosim_loop.c``."""

    _fields_ = [
        ("n", ctypes.c_int),
        ("inst", ctypes.POINTER(ctypes.c_int)),
        ("type", ctypes.POINTER(ctypes.c_int)),
        ("pos", ctypes.POINTER(ctypes.c_int)),
        ("off", ctypes.POINTER(ctypes.c_int)),
        ("delay", ctypes.POINTER(ctypes.c_int)),
        ("init", ctypes.POINTER(ctypes.c_double)),
        ("hist", ctypes.POINTER(ctypes.c_double)),
        ("n_steps", ctypes.c_int),
    ]


_LOOP_LIB: ctypes.CDLL | None = None


def _loop_library() -> ctypes.CDLL:
    global _LOOP_LIB
    if _LOOP_LIB is None:
        src = (Path(__file__).parent / "csrc" / "cosim_loop.c").read_text()
        lib = ctypes.CDLL(str(compile_source(src, "cpwalk_cosim_loop")))
        lib.cosim_run.restype = ctypes.c_int
        _LOOP_LIB = lib
    return _LOOP_LIB


class _CompiledLoop:
    """Marshal a :class:`CoSimulation` into ``cosim_run`` of ``fmu/csrc/cosim_loop.c``."""

    def __init__(self, sim: CoSimulation, raws: dict[str, RawFmiCalls]) -> None:
        insts = list(sim.instances.values())
        index = {inst.name: i for i, inst in enumerate(insts)}
        self._keep: list[object] = []  # arrays referenced by pointers
        self.structs = (_CsInst * len(insts))()
        out_pos: dict[tuple[str, str], tuple[int, int]] = {}  # -> (type, pos)
        drivers = {(iname, var): j for j, (iname, var, _fn) in enumerate(sim.drivers)}
        in_pos: dict[tuple[str, str], tuple[int, int]] = {}
        # the outputs the loop reads after each doStep: those connected or recorded
        needed = {(c.source, c.output) for c in sim.connections}
        needed |= {(iname, var) for _col, iname, var in sim.recorded}
        for i, inst in enumerate(insts):
            st = self.structs[i]
            raw = raws[inst.name]
            st.component = raw.component
            for j, name in enumerate(("DoStep", "GetReal", "SetReal", "GetInteger", "SetInteger",
                                      "GetBoolean", "SetBoolean")):  # fmt: skip
                f = raw.do_step_fn if name == "DoStep" else raw.fn[name]
                st.fn[j] = ctypes.cast(f, ctypes.c_void_p).value
            st.role = 0 if inst.role == "controller" else 1
            st.kind = 1 if raw.fmi_version == 3 else 0
            for t, typ in enumerate(_TYPES):
                outs = [v for v in inst.variables.values()
                        if v.causality == "output" and inst.types[v.name] == typ
                        and (inst.name, v.name) in needed]  # fmt: skip
                for p, v in enumerate(outs):
                    out_pos[(inst.name, v.name)] = (t, p)
                st.n_out[t] = len(outs)
                st.out_vr[t] = self._uints([v.valueReference for v in outs])
                st.out_val[t] = self._buffer(t, len(outs))
        for i, inst in enumerate(insts):
            st = self.structs[i]
            conns = {c.input: c for c in sim.connections if c.target == inst.name}
            for t, typ in enumerate(_TYPES):
                names = [n for n in conns if inst.types[n] == typ]
                names += [var for (iname, var) in drivers if iname == inst.name
                          and inst.types[var] == typ]  # fmt: skip
                src, pos = [], []
                for p, n in enumerate(names):
                    in_pos[(inst.name, n)] = (t, p)
                    if n in conns:
                        c = conns[n]
                        st_t, st_p = out_pos[(c.source, c.output)]
                        if st_t != t:
                            raise InvalidParameterError(
                                f"{c.target}.{c.input}", typ,
                                f"the type of {c.source}.{c.output} for the compiled loop",
                            )  # fmt: skip
                        src.append(index[c.source])
                        pos.append(st_p)
                    else:
                        src.append(-1)
                        pos.append(drivers[(inst.name, n)])
                st.n_in[t] = len(names)
                st.in_vr[t] = self._uints([inst.variables[n].valueReference for n in names])
                st.in_val[t] = self._buffer(t, len(names))
                st.in_src[t] = self._ints(src)
                st.in_pos[t] = self._ints(pos)
            n_bool = max(st.n_out[2], st.n_in[2], 1)  # FMI 3.0 Boolean scratch
            bbuf = (ctypes.c_bool * n_bool)()
            self._keep.append(bbuf)
            st.bbuf = ctypes.cast(bbuf, ctypes.POINTER(ctypes.c_bool))
        ri, rt, rk, rp = [], [], [], []
        self.constant_keys: list[tuple[str, str]] = []  # recorded unconnected inputs/parameters
        for _col, iname, var in sim.recorded:
            key = (iname, var)
            if key in drivers:
                kind, (t, p) = 2, (0, drivers[key])
            elif key in out_pos:
                kind, (t, p) = 0, out_pos[key]
            elif key in in_pos:
                kind, (t, p) = 1, in_pos[key]
            else:  # nobody writes it during the run: its value at the start holds throughout
                kind, (t, p) = 2, (0, len(sim.drivers) + len(self.constant_keys))
                self.constant_keys.append(key)
            ri.append(index[iname])
            rt.append(t)
            rk.append(kind)
            rp.append(p)
        self.rec = [np.array(a, dtype=np.intc) for a in (ri, rt, rk, rp)]
        self.insts = insts
        # perturbed inputs: offsets are driver columns after the drivers and the constants
        self.perturbed = list(sim.perturbations)
        n_base = len(sim.drivers) + len(self.constant_keys)
        self.offset_keys = [key for key in self.perturbed
                            if sim.perturbations[key].offset is not None]  # fmt: skip
        off_col = {key: n_base + m for m, key in enumerate(self.offset_keys)}
        self.pert_arrays = [np.array(a, dtype=np.intc) for a in (
            [index[iname] for iname, _v in self.perturbed],
            [in_pos[key][0] for key in self.perturbed],
            [in_pos[key][1] for key in self.perturbed],
            [off_col.get(key, -1) for key in self.perturbed],
            [sim.perturbations[key].delay for key in self.perturbed])]  # fmt: skip

    def _uints(self, values: list[int]) -> ctypes.Array:  # type: ignore[type-arg]
        arr = (ctypes.c_uint * max(1, len(values)))(*values)
        self._keep.append(arr)
        return ctypes.cast(arr, ctypes.POINTER(ctypes.c_uint))

    def _ints(self, values: list[int]) -> ctypes.Array:  # type: ignore[type-arg]
        arr = (ctypes.c_int * max(1, len(values)))(*values)
        self._keep.append(arr)
        return ctypes.cast(arr, ctypes.POINTER(ctypes.c_int))

    def _buffer(self, t: int, n: int) -> int:
        arr = (ctypes.c_double if t == 0 else ctypes.c_int) * max(1, n)
        buf = arr()
        self._keep.append(buf)
        return ctypes.cast(buf, ctypes.c_void_p).value  # type: ignore[return-value]

    def run(self, sim: CoSimulation, n: int, h: float,
            inits: dict[tuple[str, str], float] | None = None,
            step_ns: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        """Step ``sim`` (the system this loop was marshalled from, initialized) ``n`` times;
        ``inits``: the perturbed inputs' initial values (:meth:`CoSimulation.perturb`);
        ``step_ns``: an (instances, n) C-contiguous array that receives each doStep call's
        duration [ns], or None (no timing)."""
        times = np.arange(n) * h
        n_base = len(sim.drivers) + len(self.constant_keys)
        n_drv = n_base + len(self.offset_keys)
        drv = np.zeros((n, max(1, n_drv)))
        for m, key in enumerate(self.offset_keys):
            drv[:, n_base + m] = sim.perturbations[key].offset[:n]  # type: ignore[index]
        for j, (iname, var, fn) in enumerate(sim.drivers):
            vec = sim.vectorized.get((iname, var))
            drv[:, j] = vec(times) if vec is not None else [fn(float(t)) for t in times]
        if self.constant_keys:
            drv[:, len(sim.drivers) : n_base] = [sim.instances[i].get([v])[0]
                                                 for i, v in self.constant_keys]  # fmt: skip
        inits = inits or {}
        init = np.array([inits[key] for key in self.perturbed] or [0.0])
        hist = np.zeros(max(1, len(self.perturbed) * n))
        p_c = ctypes.POINTER(ctypes.c_int)
        pert = _CsPert(len(self.perturbed), *(a.ctypes.data_as(p_c) for a in self.pert_arrays),
                       init.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
                       hist.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), n)  # fmt: skip
        data = np.zeros((max(1, len(sim.recorded)), n))  # column-major: one row per column
        err = np.zeros(4, dtype=np.intc)
        lib = _loop_library()
        p_d = ctypes.POINTER(ctypes.c_double)
        p_i = ctypes.POINTER(ctypes.c_int)
        rc = lib.cosim_run(
            self.structs, ctypes.c_int(len(self.insts)), ctypes.c_int(n), ctypes.c_double(h),
            ctypes.c_int(1 if sim.ordering == "jacobi" else 0),
            drv.ctypes.data_as(p_d), ctypes.c_int(n_drv),
            ctypes.c_int(len(sim.recorded)),
            *(a.ctypes.data_as(p_i) for a in self.rec),
            data.ctypes.data_as(p_d), ctypes.byref(pert), err.ctypes.data_as(p_i),
            None if step_ns is None else step_ns.ctypes.data_as(p_d),
        )  # fmt: skip
        if rc != 0:
            step, i, call, status = (int(x) for x in err)
            inst = self.insts[i]
            raise _call_error(inst, inst._fn(_CALLS[call]), max(step, 0) * h, status)
        return data[: len(sim.recorded)].T  # (n, columns), each column contiguous
