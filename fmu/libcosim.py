r"""Run an SSP system in libcosim (the Open Simulation Platform's engine, via libcosimpy).

:func:`run_ssp_libcosim` loads an ``.ssp`` (e.g. ``cpt_lip.ssp`` of
:func:`fmu.systems.write_system_ssps`) with ``CosimExecution.from_ssp_file`` and a fixed
base step, records the requested variables with libcosim's time-series observer and returns
them as arrays, one row per communication point. It is an FMI importer independent of fmpy
and of :mod:`fmu.master`, used by the tests to check the FMUs and the SSP files.

What libcosim does (libcosim as bundled in libcosimpy 0.0.6; measured, and read in
libcosim's ``fixed_step_algorithm.cpp`` and ``ssp_loader.cpp``)
--------------------------------------------------------------------------------------

* **Parameters.** The component ``ssd:ParameterBindings`` are applied: inline
  ``ssd:ParameterValues/ssv:ParameterSet`` (what :func:`fmu.ssp.write_ssp` writes) and
  external ``.ssv`` files (``source=``) alike; the first parameter set of each component is
  the default set, set as start values before initialization.
* **Initialization.** ``fmi2SetupExperiment`` and ``fmi2EnterInitializationMode`` for every
  FMU, then *N* iterations (N = number of FMUs) of "set the inputs, get the outputs, transfer
  along the connections" **in Initialization Mode**, then ``fmi2ExitInitializationMode`` for
  every FMU and one more transfer. An importer may read the outputs of an FMU in
  Initialization Mode (they are its ``InitialUnknowns``); what a controller computes when its
  initialization ends therefore depends on what the plant returns *before* its own
  initialization ended.
* **Stepping** is Jacobi: at :math:`t_k` every FMU steps with the inputs transferred after
  the previous step, then all outputs are transferred. This is :mod:`fmu.master` with
  ``ordering="jacobi"``.
* **Recording.** The time-series observer samples each variable once after initialization
  (step 0, time 0) and after every step *n* (time :math:`n h`). Only Real and Integer
  variables can be observed.
* **Errors.** A failing ``fmi2DoStep`` makes the simulation call return failure (reported
  here as :class:`~cpmodel.errors.SimulationError` with libcosim's message). A failure in
  ``fmi2ExitInitializationMode`` (e.g. an invalid parameter) is thrown in a worker thread
  and **aborts the process** (``std::terminate``); ``isolate=True`` runs libcosim in a child
  process, so that the caller survives and gets the FMU's message.

Time axis
---------
Sample *n* holds the values after *n* steps, at :math:`t_n = n h`: the plant outputs
:math:`y(t_n)` and the controller outputs of its step at :math:`t_{n-1}` (for *n* = 0, those
of its initialization). The master in Jacobi mode records row *k* after setting the inputs
at :math:`t_k` and before stepping, i.e. the same values: **sample n = master row n**, and
both have ``round(stop_time / step_size) + 1`` rows with ``time = n * step_size``.
"""

from __future__ import annotations

import ctypes
import json
import math
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np

from cpmodel._validation import check_positive
from cpmodel.errors import InvalidParameterError, SimulationError

__all__ = ["run_ssp_libcosim"]

LogLevel = Literal["trace", "debug", "info", "warning", "error", "fatal"]

#: libcosim's time unit: integer nanoseconds.
_NS_PER_S = 1_000_000_000


def _samples_function(kind: str):  # type: ignore[no-untyped-def]
    """``cosim_observer_slave_get_{real,integer}_samples`` with its C signature.

    Called directly, not through ``CosimObserver.time_series_*_samples``: libcosimpy 0.0.6
    trims the result by counting zero *step numbers* as empty slots, which drops the last
    sample whenever step 0 is among those read.
    """
    from libcosimpy._internal import libcosimc

    c_val = ctypes.c_double if kind == "real" else ctypes.c_int
    f = libcosimc()[f"cosim_observer_slave_get_{kind}_samples"]
    f.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.c_int64, ctypes.c_size_t,
                  ctypes.POINTER(c_val), ctypes.POINTER(ctypes.c_int64),
                  ctypes.POINTER(ctypes.c_int64)]  # fmt: skip
    f.restype = ctypes.c_int64
    return f, c_val


def _last_error() -> str:
    from libcosimpy._internal import get_last_error_message

    try:
        return get_last_error_message()
    except Exception:  # the message itself could not be read
        return "(no message)"


def run_ssp_libcosim(
    ssp_path: str | Path,
    stop_time: float,
    step_size: float,
    variables: Sequence[tuple[str, str]],
    *,
    isolate: bool = False,
    log_level: LogLevel = "warning",
) -> dict[str, np.ndarray]:
    """Run an SSP package in libcosim and record variables at every communication point.

    Parameters
    ----------
    ssp_path : path
        The ``.ssp`` file (a zip with ``SystemStructure.ssd`` and the FMUs).
    stop_time : float
        [s], > 0; rounded to a whole number of steps.
    step_size : float
        Base communication step [s], > 0, a whole number of nanoseconds (libcosim's time
        unit), e.g. 0.001.
    variables : sequence of (component, variable)
        What to record: Real or Integer variables of the SSP's components.
    isolate : bool
        Run libcosim in a child Python process (same interpreter and environment), which
        survives libcosim aborting on an initialization failure; costs the start-up of a
        Python process (~1 s with the imports of the FMUs).
    log_level : {"trace", "debug", "info", "warning", "error", "fatal"}
        libcosim's output level to stderr (a process-wide setting of libcosim; the bundled
        library starts at "debug", which prints every FMI Library call).

    Returns
    -------
    dict
        ``"time"`` (``n * step_size`` [s], n = 0 .. round(stop_time / step_size)) and one
        float array per variable, keyed ``"component.variable"``. Row *n* is the state after
        *n* steps (see the module docstring: the same rows as
        ``CoSimulation(ordering="jacobi")``).

    Raises
    ------
    InvalidParameterError
        Bad ``stop_time``/``step_size``, a missing file, an FMI 3.0 FMU in the package
        (libcosim imports FMI 1.0/2.0 only), an unknown component or variable (the message
        lists the valid ones), a Boolean or String variable.
    SimulationError
        libcosim could not load the system or a step failed (with libcosim's message), or
        (``isolate=True``) the child process died.
    """
    path = Path(ssp_path)
    if not path.is_file():
        raise InvalidParameterError("ssp_path", str(ssp_path), "an existing .ssp file")
    _check_fmi_versions(path)
    stop_time = check_positive(stop_time, "stop_time", "s")
    step_size = check_positive(step_size, "step_size", "s")
    step_ns = round(step_size * _NS_PER_S)
    if step_ns < 1 or not math.isclose(step_ns / _NS_PER_S, step_size, rel_tol=1e-12):
        raise InvalidParameterError("step_size", step_size, "a whole number of nanoseconds",
                                    "libcosim counts time in integer ns")  # fmt: skip
    n = round(stop_time / step_size)
    if n < 1:
        raise InvalidParameterError("stop_time", stop_time, f">= step_size = {step_size!r} s")
    if not variables:
        raise InvalidParameterError("variables", list(variables), "at least one (component, "
                                    "variable) pair")  # fmt: skip
    levels = ("trace", "debug", "info", "warning", "error", "fatal")
    if log_level not in levels:
        raise InvalidParameterError("log_level", log_level, "one of " + ", ".join(levels))
    pairs = [(str(c), str(v)) for c, v in variables]
    if isolate:
        return _run_isolated(path, stop_time, step_size, pairs, log_level)
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel[log_level.upper()])
    return _run(path, n, step_ns, step_size, pairs)


def _check_fmi_versions(path: Path) -> None:
    """Refuse an SSP with an FMI 3.0 FMU: libcosim (libcosimpy 0.0.6) imports FMI 1.0/2.0 only."""
    import zipfile

    from fmpy import read_model_description

    if not zipfile.is_zipfile(path):
        return  # libcosim reports what it cannot read
    with zipfile.ZipFile(path) as zf:
        for name in zf.namelist():
            if not name.endswith(".fmu"):
                continue
            with tempfile.TemporaryDirectory(prefix="cpwalk_libcosim_md_") as tmp:
                fmu = zf.extract(name, tmp)
                version = read_model_description(fmu).fmiVersion
            if version.startswith("3"):
                raise InvalidParameterError(
                    "ssp_path", str(path), "an SSP of FMI 1.0/2.0 FMUs",
                    f"{name} is FMI {version}, which libcosim does not import; run the package "
                    "with fmu.ssp.run_ssp (the project's master)",
                )  # fmt: skip


_CHILD = """
import json, sys
import numpy as np
from cpmodel.errors import InvalidParameterError
from fmu.libcosim import run_ssp_libcosim
args = json.loads(sys.argv[1])
try:
    out = run_ssp_libcosim(args["path"], args["stop"], args["step"],
                           [tuple(p) for p in args["variables"]], log_level=args["log"])
except InvalidParameterError as exc:
    with open(sys.argv[3], "w") as fh:
        json.dump({"name": exc.name, "value": exc.value, "allowed": exc.allowed}, fh,
                  default=repr)
    sys.exit(3)
np.savez(sys.argv[2], **out)
"""


def _run_isolated(
    path: Path, stop_time: float, step_size: float, pairs: list[tuple[str, str]], log: str
) -> dict[str, np.ndarray]:
    with tempfile.TemporaryDirectory(prefix="cpwalk_libcosim_") as tmp:
        result, error = Path(tmp) / "result.npz", Path(tmp) / "error.json"
        args = json.dumps({"path": str(path.resolve()), "stop": stop_time, "step": step_size,
                           "variables": pairs, "log": log})  # fmt: skip
        proc = subprocess.run([sys.executable, "-c", _CHILD, args, str(result), str(error)],
                              capture_output=True, text=True, check=False)  # fmt: skip
        if proc.returncode == 3 and error.is_file():
            e = json.loads(error.read_text())
            raise InvalidParameterError(e["name"], e["value"], e["allowed"])
        if proc.returncode != 0 or not result.is_file():
            lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
            raise SimulationError(f"libcosim (child process, exit code {proc.returncode}) "
                                  "failed: " + " | ".join(lines[-4:]))  # fmt: skip
        with np.load(result) as data:
            return {k: np.array(data[k]) for k in data.files}


def _run(
    path: Path, n: int, step_ns: int, step_size: float, pairs: list[tuple[str, str]]
) -> dict[str, np.ndarray]:
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    try:
        execution = CosimExecution.from_ssp_file(str(path), step_ns)
    except AssertionError:  # libcosimpy asserts on a null execution
        raise SimulationError(f"libcosim could not load {path}: {_last_error()}") from None
    observer = CosimObserver.create_time_series()
    try:
        if not execution.add_observer(observer):
            raise SimulationError(f"libcosim: cannot add an observer: {_last_error()}")
        slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
        table: list[tuple[str, int, int, str]] = []  # key, slave index, value reference, kind
        for component, name in pairs:
            if component not in slaves:
                raise InvalidParameterError("component", component,
                                            "one of " + ", ".join(sorted(slaves)))  # fmt: skip
            descr = {v.name.decode(): v for v in execution.slave_variables(slaves[component])}
            if name not in descr:
                raise InvalidParameterError(
                    f"{component}.{name}", name,
                    f"a variable of {component}: " + ", ".join(sorted(descr)),
                )  # fmt: skip
            vtype = CosimVariableType(descr[name].type)
            if vtype not in (CosimVariableType.REAL, CosimVariableType.INTEGER):
                raise InvalidParameterError(
                    f"{component}.{name}", vtype.name.lower(), "a Real or Integer variable",
                    "libcosim's time-series observer records only these",
                )  # fmt: skip
            ref = descr[name].reference
            if not observer.start_time_series(slaves[component], ref, vtype):
                raise SimulationError(f"libcosim: cannot observe {component}.{name}: "
                                      f"{_last_error()}")  # fmt: skip
            kind = "real" if vtype == CosimVariableType.REAL else "integer"
            table.append((f"{component}.{name}", slaves[component], ref, kind))

        if not execution.simulate_until(n * step_ns):
            raise SimulationError(f"libcosim: the simulation failed before t = {n * step_size}"
                                  f" s: {_last_error()}")  # fmt: skip

        rows = n + 1
        steps = np.zeros(rows, dtype=np.int64)
        times = np.zeros(rows, dtype=np.int64)
        p_i64 = ctypes.POINTER(ctypes.c_int64)
        obs_ptr = ctypes.cast(observer.ptr(), ctypes.c_void_p)
        out: dict[str, np.ndarray] = {"time": np.arange(rows) * step_size}
        for key, index, ref, kind in table:
            f, c_val = _samples_function(kind)
            buf = (c_val * rows)()
            got = f(obs_ptr, index, ref, 0, rows, buf, steps.ctypes.data_as(p_i64),
                    times.ctypes.data_as(p_i64))  # fmt: skip
            if got != rows or not np.array_equal(steps, np.arange(rows)):
                raise SimulationError(f"libcosim returned {got} samples of {key}, expected "
                                      f"steps 0..{n}: {_last_error()}")  # fmt: skip
            if not np.array_equal(times, steps * step_ns):
                raise SimulationError(f"libcosim's time points of {key} are not n * {step_ns} "
                                      "ns")  # fmt: skip
            out[key] = np.array(buf[:], dtype=float)
        return out
    finally:
        # the execution holds the observer: free it first
        del execution
        del observer
