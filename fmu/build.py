r"""Build, post-process and validate the cpwalk FMUs (FMI 2.0 co-simulation, pythonfmu 0.7.0).

Pipeline of :func:`build_fmu` for one model (``CapturePointController``, ``PreviewController``,
``LipPlant``, ``BipedPlant``):

1. **pythonfmu** (``FmuBuilder.build_FMU``) packs the slave script ``fmu/slaves/<script>.py``
   (one unique module name per model: two FMUs whose scripts share a module name cannot be
   loaded in one process) with pythonfmu's C++ wrapper library. Only the script is copied
   into the FMU (plus pythonfmu's own Python files); ``cpmodel`` and ``fmu`` are imported from
   the **host's Python environment**, which must have cpwalk installed (the FMU binary does
   not link libpython either: it runs inside a Python host such as fmpy or libcosimpy; a C
   host needs ``LD_PRELOAD`` of libpython and a ``PYTHONPATH`` with cpwalk).
2. **modelDescription.xml rewritten** by the one writer of both kinds of FMU,
   :func:`fmu.model_description.model_description`, from the interface and parameter tables
   (:data:`fmu.interface.VARIABLES`, :data:`fmu.interface.UNITS`, :mod:`cpmodel.parameters`;
   pythonfmu's header, capabilities and log categories are kept):
   ``<UnitDefinitions>`` with SI base-unit exponents (dimensionless ``"1"`` included),
   ``unit=`` on every Real (FMI 2.0 Integer/Boolean variables carry no unit), the table's
   description on every variable, ``<DefaultExperiment>`` (start 0 s, stop = the default
   plan's duration + :data:`FINAL_REST_TIME`, step :data:`DEFAULT_STEP_SIZE`), and a
   consistent ``<ModelStructure>``: outputs are ``initial="calculated"`` (computed when
   initialization ends) and listed as ``<InitialUnknowns>``; in ``<Outputs>`` they declare no
   direct dependency on the inputs (``dependencies=""``: an output changes only in
   ``doStep``, so controller and plant form no algebraic loop).
3. **Status shim** (Linux x86-64): pythonfmu 0.7.0 turns a Python exception into fmi2Fatal
   and ``do_step() -> False`` into fmi2Discard and cannot return fmi2Error. The FMU's binary
   ``binaries/linux64/<model>.so`` becomes a small C library (``fmu/csrc/status_shim.c``,
   :data:`STATUS_SHIM_SOURCE`, compiled once with the machine's C compiler and cached) that
   loads pythonfmu's library, renamed ``<model>_pythonfmu.so``, forwards every FMI function
   and returns fmi2Error from a call during which the slave logged an fmi2Error message (see
   :mod:`fmu._slave_common`). It enforces the FMI 2.0 state machine and the doStep time and
   step checks of ``fmu/native/fmi2_states.h`` (shared with the native FMUs), checks the
   GUID, FMU type and instance name in ``fmi2Instantiate``, and wraps FMU states in a
   versioned, checksummed blob that it validates before pythonfmu decodes it (so a malformed
   blob gives fmi2Error, never pythonfmu's fmi2Fatal path). It also defuses a use-after-free
   of pythonfmu 0.7.0 at process exit (its static ``pyState`` is assigned after its
   destructor ran, which corrupts the heap and can abort the host at exit: "corrupted
   double-linked list"). The Windows binary is pythonfmu's, unchanged (errors there are
   fmi2Discard/fmi2OK + log).
4. **Validation**: ``fmpy.validation.validate_fmu`` must report nothing, the cpwalk checks of
   :func:`model_description_problems` (units, descriptions, names and causalities equal to
   the table, default experiment, capabilities) must pass, and a smoke test instantiates the
   FMU in this process (fmpy), initializes it, takes one step, and checks that an invalid
   parameter gives fmi2Error with a message naming it. Any problem raises
   :class:`FMUBuildError` listing them.

:func:`build_fmus` builds all of them (``cpwalk build [--out DIR]``, default
:data:`DEFAULT_OUT_DIR`).
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

from cpmodel.errors import CPWalkError, FMUBuildError, InvalidParameterError
from fmu.interface import UNITS, variables_of
from fmu.model_description import BASE_UNITS as _BASE_UNITS
from fmu.model_description import (
    DEFAULT_STEP_SIZE,
    FINAL_REST_TIME,
    default_experiment,
    model_description,
)
from fmu.slaves import SLAVE_SCRIPTS

__all__ = [
    "BUILDABLE_MODELS",
    "DEFAULT_OUT_DIR",
    "DEFAULT_STEP_SIZE",
    "FINAL_REST_TIME",
    "STATUS_SHIM_SOURCE",
    "FMUBuildError",
    "build_fmu",
    "build_fmus",
    "compile_status_shim",
    "default_experiment",
    "model_description_problems",
    "postprocess_model_description",
    "validate_fmu",
]

#: Models :func:`build_fmus` builds by default (every slave script of :mod:`fmu.slaves`).
BUILDABLE_MODELS: tuple[str, ...] = tuple(SLAVE_SCRIPTS)
#: Default output folder of ``cpwalk build``.
DEFAULT_OUT_DIR = Path("build/fmus")

_CAPABILITIES = {
    "needsExecutionTool": "true",  # a Python host with cpwalk installed
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "canNotUseMemoryManagementFunctions": "true",
}
_SHIM_PLATFORM = "linux64"
_FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_REAL_SUFFIX = "_pythonfmu"


def _check_model(model: str) -> str:
    if model not in SLAVE_SCRIPTS:
        raise InvalidParameterError("model", model, "one of " + ", ".join(SLAVE_SCRIPTS))
    return model


# ------------------------------------------------------------------------------ XML
def _version() -> str:
    try:
        from importlib.metadata import version

        return version("cpwalk")
    except Exception:  # not installed as a distribution (e.g. a source checkout)
        return "unknown"


def postprocess_model_description(xml: bytes, model: str) -> bytes:
    """Add units, descriptions, default experiment and a consistent ModelStructure.

    Parameters
    ----------
    xml : bytes
        ``modelDescription.xml`` as written by pythonfmu.
    model : str
        Interface model name (:data:`fmu.interface.MODEL_NAMES`).

    Returns
    -------
    bytes
        The post-processed ``modelDescription.xml`` (UTF-8).
    """
    _check_model(model)
    root = ET.fromstring(xml)
    cs = root.find("CoSimulation")
    if cs is None:
        raise FMUBuildError(model, ["modelDescription.xml has no <CoSimulation> element"])
    variables = root.find("ModelVariables")
    if variables is None:
        raise FMUBuildError(model, ["modelDescription.xml has no <ModelVariables> element"])
    # pythonfmu numbers the variables in registration order: the interface table's
    table = [var for var, _ in variables_of(model)]
    found = variables.findall("ScalarVariable")
    variability = "continuous"
    for vr, sv in enumerate(found):
        name = sv.get("name", "")
        if vr >= len(table) or name != table[vr].name:
            raise FMUBuildError(model, [f"variable {name!r} (value reference {vr}) is not the "
                                        "interface table's"])  # fmt: skip
        if sv.find(table[vr].type) is None:
            raise FMUBuildError(model, [f"variable {name!r} is not of type {table[vr].type}"])
        if sv.get("causality") == "output" and table[vr].type == "Real":
            variability = sv.get("variability", variability)  # the slave's REAL_OUTPUT_VARIABILITY
    if len(found) != len(table):
        raise FMUBuildError(model, [f"pythonfmu wrote {len(found)} variables, the interface "
                                    f"table has {len(table)}"])  # fmt: skip
    header = dict(root.attrib)
    header.pop("fmiVersion", None)
    header["generationTool"] = header.get("generationTool", "PythonFMU") + " + cpwalk fmu.build"
    header["version"] = _version()
    cats = [(c.get("name", ""), c.get("description", ""))
            for c in root.iterfind("LogCategories/Category")]  # fmt: skip
    # start values a slave sets itself (e.g. the BipedPlant's foot inputs at its stance)
    starts = {}
    for sv, var in zip(found, table, strict=True):
        start = sv.find(var.type).get("start")
        if start is not None and sv.get("causality") != "output" and var.type == "Real" \
                and float(start) != float(var.start):
            starts[var.name] = repr(float(start))
    return model_description(model, header=header, cosimulation={**cs.attrib, **_CAPABILITIES},
                             log_categories=cats, real_output_variability=variability,
                             start_values=starts)


def model_description_problems(xml: bytes, model: str) -> list[str]:
    """cpwalk's checks of a ``modelDescription.xml`` against the interface table.

    Every variable of ``model`` present, in table order, with the table's causality and a
    description; every Real with a unit defined in ``<UnitDefinitions>`` with the table's
    base-unit exponents; model name and identifier equal ``model``; the default experiment of
    :func:`default_experiment`; FMU-state capability. Returns the problems (empty: clean).
    """
    _check_model(model)
    problems: list[str] = []
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        return [f"modelDescription.xml is not well-formed XML: {exc}"]
    if root.get("modelName") != model:
        problems.append(f"modelName is {root.get('modelName')!r}, expected {model!r}")
    cs = root.find("CoSimulation")
    if cs is None or cs.get("modelIdentifier") != model:
        problems.append(f"CoSimulation/modelIdentifier is not {model!r}")
    elif cs.get("canGetAndSetFMUstate") != "true":
        problems.append("CoSimulation does not declare canGetAndSetFMUstate")
    defined: dict[str, dict[str, int]] = {}
    for unit in root.iterfind("UnitDefinitions/Unit"):
        base = unit.find("BaseUnit")
        exps = {} if base is None else {k: int(v) for k, v in base.attrib.items()
                                        if k in _BASE_UNITS}  # fmt: skip
        defined[unit.get("name", "")] = exps
    for name, exps in UNITS.items():
        if name in defined and defined[name] != {k: e for k, e in exps.items() if e}:
            problems.append(f"unit {name!r} has base units {defined[name]}, expected {exps}")
    expected = [(var, causality) for var, causality in variables_of(model)]
    found = root.findall("ModelVariables/ScalarVariable")
    names = [sv.get("name") for sv in found]
    if names != [var.name for var, _ in expected]:
        problems.append(f"variables {names} differ from the interface table")
    for sv, (var, causality) in zip(found, expected, strict=False):
        name = sv.get("name")
        if not sv.get("description"):
            problems.append(f"variable {name!r} has no description")
        if sv.get("causality", "local") != causality:
            problems.append(f"variable {name!r} has causality {sv.get('causality')!r}, "
                            f"expected {causality!r}")  # fmt: skip
        real = sv.find("Real")
        if real is not None:
            unit = real.get("unit")
            if unit is None:
                problems.append(f"Real variable {name!r} has no unit")
            elif unit not in defined:
                problems.append(f"unit {unit!r} of {name!r} is not in <UnitDefinitions>")
            elif unit != var.unit:
                problems.append(f"variable {name!r} has unit {unit!r}, expected {var.unit!r}")
    experiment = root.find("DefaultExperiment")
    if experiment is None:
        problems.append("no <DefaultExperiment>")
    else:
        for attr, value in zip(("startTime", "stopTime", "stepSize"), default_experiment(),
                               strict=True):  # fmt: skip
            got = experiment.get(attr)
            if got is None or not math.isclose(float(got), value, rel_tol=1e-12, abs_tol=0.0):
                problems.append(f"DefaultExperiment {attr} is {got!r}, expected {value!r}")
    return problems


# ------------------------------------------------------------------------------ status shim
#: The status shim's C source (package data ``fmu/csrc/status_shim.c``).
STATUS_SHIM_SOURCE: str = (Path(__file__).parent / "csrc" / "status_shim.c").read_text()
#: Folders of the headers the shim includes: the shared FMI 2.0 state machine
#: (``fmu/native/fmi2_states.h``) and the vendored FMI 2.0 standard headers.
_SHIM_INCLUDES = (Path(__file__).parent / "native", Path(__file__).parent / "native" / "fmi2")


def _fmi_headers() -> Path:
    """Folder of the vendored FMI 2.0 standard headers (licence in its LICENSE.txt)."""
    include = _SHIM_INCLUDES[1]
    if not (include / "fmi2Functions.h").is_file():
        raise FMUBuildError("status shim", [f"no fmi2Functions.h in {include}"])
    return include


def compile_status_shim() -> Path:
    """Compile :data:`STATUS_SHIM_SOURCE` (once; cached by source hash) and return the library.

    Raises
    ------
    FMUBuildError
        Not on Linux x86-64, no C compiler (``$CC``, ``cc``, ``gcc``), or compilation failed.
    """
    if not (sys.platform.startswith("linux") and sys.maxsize > 2**32):
        raise FMUBuildError("status shim", [
            f"the status shim is built for linux64 only, this is {sys.platform}; "
            "pass status_shim=False"])  # fmt: skip
    from cpmodel.codegen import cache_dir

    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if cc is None:
        raise FMUBuildError("status shim", ["no C compiler found (install gcc or set $CC), or "
                                            "pass status_shim=False"])  # fmt: skip
    include = _fmi_headers()
    headers = b"".join((include / h).read_bytes() for h in _FMI2_HEADERS)
    headers += (_SHIM_INCLUDES[0] / "fmi2_states.h").read_bytes()
    key = hashlib.sha256(STATUS_SHIM_SOURCE.encode() + headers + cc.encode()
                         + _REAL_SUFFIX.encode()).hexdigest()[:16]  # fmt: skip
    lib = cache_dir() / f"cpwalk_fmi2_status_shim_{key}.so"
    if lib.is_file():
        return lib
    with tempfile.TemporaryDirectory(prefix="cpwalk_shim_") as tmp:
        src = Path(tmp, "status_shim.c")
        src.write_text(STATUS_SHIM_SOURCE)
        out = Path(tmp, lib.name)
        cmd = [cc, "-O2", "-Wall", "-shared", "-fPIC", "-fvisibility=hidden",
               f'-DCPW_REAL_SUFFIX="{_REAL_SUFFIX}"', "-I", str(_SHIM_INCLUDES[0]), "-I",
               str(include), "-o", str(out), str(src), "-ldl", "-lpthread", "-lm"]  # fmt: skip
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise FMUBuildError("status shim", [f"compilation failed: {' '.join(cmd)}",
                                                proc.stderr.strip()])  # fmt: skip
        shutil.move(out, lib)
    return lib


# ------------------------------------------------------------------------------ building
def _slave_script(model: str) -> Path:
    return Path(__file__).parent / "slaves" / SLAVE_SCRIPTS[model]


def _run_pythonfmu(script: Path, dest: Path) -> Path:
    """pythonfmu's builder, keeping ``sys.path``/``sys.modules`` of this process unchanged."""
    from pythonfmu import FmuBuilder

    with _isolated_import(script.stem):
        sys.path.insert(0, str(script.parent))
        return Path(FmuBuilder.build_FMU(script, dest=dest,
                                         canGetAndSetFMUstate=True,
                                         canSerializeFMUstate=True))  # fmt: skip


@contextmanager
def _isolated_import(module: str) -> Iterator[None]:
    """Import ``module`` afresh inside the block; restore ``sys.path`` and ``sys.modules``.

    pythonfmu (its builder, and the FMU when instantiated) imports the slave script as a
    top-level module by name and inserts folders into ``sys.path``; this keeps a stale module
    (e.g. of an earlier build) from being reused and leaves the caller's import state as it was.
    """
    saved_path = list(sys.path)
    saved_module = sys.modules.pop(module, None)
    try:
        yield
    finally:
        sys.path[:] = saved_path
        sys.modules.pop(module, None)
        if saved_module is not None:
            sys.modules[module] = saved_module


def _repack(raw: Path, target: Path, model: str, shim: Path | None) -> None:
    """Write ``target``: ``raw`` with the post-processed XML and (optionally) the shim."""
    binary = f"binaries/{_SHIM_PLATFORM}/{model}.so"
    tmp = target.with_name(f".{target.name}.tmp")
    with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        names = zin.namelist()
        if "modelDescription.xml" not in names:
            raise FMUBuildError(model, ["pythonfmu wrote no modelDescription.xml"])
        xml = postprocess_model_description(zin.read("modelDescription.xml"), model)
        for name in names:
            data = zin.read(name)
            if name == "modelDescription.xml":
                data = xml
            elif name == binary and shim is not None:
                zout.writestr(f"binaries/{_SHIM_PLATFORM}/{model}{_REAL_SUFFIX}.so", data)
                # the GUID the shim checks in fmi2Instantiate (importers such as fmpy's
                # simulate_fmu extract only binaries/ and resources/)
                guid = ET.fromstring(xml).get("guid", "")
                zout.writestr(f"binaries/{_SHIM_PLATFORM}/{model}.guid", guid)
                data = shim.read_bytes()
            zout.writestr(name, data)
        if shim is not None and binary not in names:
            raise FMUBuildError(model, [f"pythonfmu wrote no {binary}"])
    os.replace(tmp, target)


def build_fmu(
    model: str,
    out_dir: str | Path = DEFAULT_OUT_DIR,
    *,
    status_shim: bool = True,
    smoke_test: bool = True,
) -> Path:
    """Build, post-process and validate the FMU of one model.

    Parameters
    ----------
    model : str
        ``"CapturePointController"``, ``"PreviewController"``, ``"LipPlant"`` or
        ``"BipedPlant"``.
    out_dir : path
        Output folder (created); the FMU is ``out_dir / f"{model}.fmu"``.
    status_shim : bool
        Replace the linux64 binary by the status shim (fmi2Error on logged errors; needs a C
        compiler). ``False`` keeps pythonfmu's binary (errors: fmi2OK/fmi2Discard + log).
    smoke_test : bool
        Instantiate, initialize and step the FMU once in this process after building.

    Returns
    -------
    Path
        The validated FMU.

    Raises
    ------
    InvalidParameterError
        Unknown ``model``.
    FMUBuildError
        pythonfmu failed, or validation found problems (listed in ``.problems``).
    """
    _check_model(model)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    shim = compile_status_shim() if status_shim else None
    target = out / f"{model}.fmu"
    with tempfile.TemporaryDirectory(prefix=f"cpwalk_{model}_") as tmp:
        try:
            raw = _run_pythonfmu(_slave_script(model), Path(tmp))
        except CPWalkError:
            raise
        except Exception as exc:  # pythonfmu raises bare exceptions
            raise FMUBuildError(model, [f"pythonfmu failed: {type(exc).__name__}: {exc}"]) from exc
        _repack(raw, target, model, shim)
    problems = validate_fmu(target, model, smoke_test=smoke_test, status_shim=status_shim)
    if problems:
        raise FMUBuildError(model, problems)
    return target


def build_fmus(
    out_dir: str | Path = DEFAULT_OUT_DIR,
    models: Iterable[str] | None = None,
    *,
    status_shim: bool = True,
    smoke_test: bool = True,
) -> dict[str, Path]:
    """Build, post-process and validate several FMUs (default: :data:`BUILDABLE_MODELS`).

    Returns
    -------
    dict
        Model name -> path of its FMU in ``out_dir``.

    Raises
    ------
    InvalidParameterError
        An unknown model name.
    FMUBuildError
        For the first model that fails (its problems listed).
    """
    names = list(BUILDABLE_MODELS if models is None else models)
    for model in names:
        _check_model(model)
    return {m: build_fmu(m, out_dir, status_shim=status_shim, smoke_test=smoke_test)
            for m in names}  # fmt: skip


# ------------------------------------------------------------------------------ validation
def validate_fmu(
    path: str | Path,
    model: str | None = None,
    *,
    smoke_test: bool = True,
    status_shim: bool = True,
) -> list[str]:
    """All problems of a built FMU (empty list: valid).

    fmpy's ``validate_fmu``, :func:`model_description_problems`, the presence of the slave
    script and binaries, and (``smoke_test``) one initialization and step in this process plus
    an invalid parameter that must give fmi2Error (``status_shim``) with a message naming it.

    Parameters
    ----------
    path : path
        The ``.fmu`` file.
    model : str, optional
        Expected model (default: the file's stem).
    """
    from fmpy.validation import validate_fmu as fmpy_validate

    fmu_path = Path(path)
    model = _check_model(model if model is not None else fmu_path.stem)
    problems = [f"fmpy: {p}" for p in fmpy_validate(str(fmu_path))]
    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
        problems += model_description_problems(zf.read("modelDescription.xml"), model)
    required = [f"resources/{SLAVE_SCRIPTS[model]}", f"binaries/{_SHIM_PLATFORM}/{model}.so"]
    if status_shim:
        required.append(f"binaries/{_SHIM_PLATFORM}/{model}{_REAL_SUFFIX}.so")
    problems += [f"missing {name} in the FMU" for name in required if name not in names]
    if smoke_test and not problems:
        problems += _smoke_test(fmu_path, model, status_shim)
    return problems


def _smoke_test(path: Path, model: str, status_shim: bool) -> list[str]:
    """Instantiate, initialize and step once; an invalid com_height must give fmi2Error."""
    from ctypes import byref

    from fmpy import calloc, extract, free, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import (
        FMU2Slave,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    from fmpy.logging import addLoggerProxy

    messages: list[tuple[int, str]] = []

    def logger(env: Any, name: Any, status: int, category: Any, message: bytes) -> None:
        messages.append((status, message.decode("utf-8", "replace")))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))
    problems: list[str] = []
    module = Path(SLAVE_SCRIPTS[model]).stem
    with (tempfile.TemporaryDirectory(prefix=f"cpwalk_smoke_{model}_") as tmp,
          _isolated_import(module)):  # fmt: skip
        unzipped = extract(str(path), unzipdir=tmp)
        md = read_model_description(unzipped)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        outputs = [v.valueReference for v in md.modelVariables
                   if v.causality == "output" and v.type == "Real"]  # fmt: skip
        start, _, step = default_experiment()
        for bad in (False, True):
            messages.clear()
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=model,
                            instanceName=f"smoke_{model}")  # fmt: skip
            fmu.instantiate(callbacks=callbacks, loggingOn=True)
            try:
                fmu.setupExperiment(startTime=start)
                fmu.enterInitializationMode()
                if bad:
                    fmu.setReal([vr["com_height"]], [-1.0])
                try:
                    fmu.exitInitializationMode()
                    status = 0
                except FMICallException as exc:
                    status = exc.status
                log = " | ".join(m for _, m in messages)
                if bad:
                    if status != (3 if status_shim else 0) or "com_height" not in log:
                        problems.append(f"smoke test: com_height = -1 gave status {status}"
                                        f" and log {log!r}; expected fmi2Error naming "
                                        "com_height")  # fmt: skip
                    continue
                if status != 0:
                    problems.append(f"smoke test: initialization returned {status}: {log}")
                    continue
                fmu.doStep(currentCommunicationPoint=start, communicationStepSize=step)
                values = fmu.getReal(outputs)
                if not all(math.isfinite(x) for x in values):
                    problems.append(f"smoke test: non-finite outputs {values}")
                fmu.terminate()
            except FMICallException as exc:
                log = " | ".join(m for _, m in messages)
                problems.append(f"smoke test: {exc}; log: {log}")
            finally:
                fmu.freeInstance()
    return problems
