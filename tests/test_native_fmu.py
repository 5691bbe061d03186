"""Native FMUs (fmu.native_build): Python-free, drop-in replacements of the pythonfmu FMUs.

Two independent computations throughout: the native FMUs (CasADi-generated C + hand-written
C plan) against the pythonfmu FMUs (the Python package's CasADi Functions through buffers,
the Python plan) driven by the same co-simulation code; the native FMUs in a C host with an
empty environment (no Python in the process) against the pythonfmu FMUs in fmpy; the closed-
form discretisation against ``scipy.linalg.expm``.

Tolerances: equal algorithms in equal IEEE order give identical numbers up to the last ulps
where the implementations differ (numpy's BLAS matmul vs. the generated sums in the plant
update, scipy's Pade ``expm`` vs. the closed form of the discretisation); over a 6.8 s run of
6801 stable closed-loop steps the measured difference is below 2e-14 m, so 1e-12 m (the
issue's bound) leaves two orders of magnitude.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import zipfile
from ctypes import byref
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi2 import calloc as _calloc  # noqa: E402
from fmpy.fmi2 import free as _free  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from cpmodel.codegen import CompilerUnavailableError, have_compiler  # noqa: E402
from cpmodel.errors import FMUCallError, InvalidParameterError  # noqa: E402
from cpmodel.gait import GaitParameters, GaitPlan, default_gait  # noqa: E402
from cpmodel.plant import LipPlantParameters  # noqa: E402
from cpmodel.simulation import PushProfile  # noqa: E402
from fmu.interface import UNITS, variables_of  # noqa: E402
from fmu.master import FmuInstance  # noqa: E402
from fmu.native_build import (  # noqa: E402
    COMPILE_FLAGS,
    LIBC_MODELS,
    NATIVE_MODELS,
    NATIVE_SOURCE_DIR,
    build_native_fmus,
    compile_command,
    generate_sources,
    start_values,
)
from verification.scenarios import SCENARIOS  # noqa: E402

pytestmark = [
    pytest.mark.fmu,
    pytest.mark.skipif(not have_compiler(), reason="needs a C compiler"),
]

#: Equality of trajectories [m] (see the module docstring).
TRAJ_TOL = 1e-12
CTRL, PLANT = "CapturePointController", "LipPlant"
H = 0.001  # [s] communication step


# ---------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def native_dir(native_fmu_dir: Path) -> Path:
    """The session's native FMUs (tests/conftest.py: one native build per session)."""
    return native_fmu_dir


@pytest.fixture(scope="session")
def python_dir(fmu_dir: Path) -> Path:
    """The pythonfmu FMUs (the session's ``fmu_dir``, tests/conftest.py)."""
    return fmu_dir


@pytest.fixture(scope="session")
def unzipped(native_unzipped: dict[str, Path]) -> dict[str, Path]:
    """The session's native FMUs, unzipped (tests/conftest.py)."""
    return native_unzipped


@pytest.fixture(scope="session")
def c_host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """tests/c_host/cpw_host.c (a test-only C importer) compiled with debug info, for valgrind."""
    out = tmp_path_factory.mktemp("c_host") / "cpw_host"
    include = NATIVE_SOURCE_DIR / "fmi2"  # the vendored FMI 2.0 headers
    cmd = ["cc", "-O1", "-g", "-std=c99", "-Wall", "-I", str(include), "-o", str(out),
           str(Path(__file__).parent / "c_host" / "cpw_host.c"), "-ldl"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    return out


def _guid(path: Path) -> str:
    return read_model_description(str(path)).guid


def _vrs(model: str) -> dict[str, int]:
    return {var.name: vr for vr, (var, _) in enumerate(variables_of(model))}


# ---------------------------------------------------------------------------------- fmpy slave
_UNZIPPED: dict[Path, str] = {}


def _unzipdir(path: Path) -> str:
    """One extraction per FMU file (instances share it); removed at the end of the session."""
    if path not in _UNZIPPED:
        _UNZIPPED[path] = extract(str(path))
    return _UNZIPPED[path]


@pytest.fixture(scope="session", autouse=True)
def _remove_extractions() -> object:
    yield None
    for d in _UNZIPPED.values():
        shutil.rmtree(d, ignore_errors=True)


class Slave:
    """One FMU instance through fmpy with the log captured (logging on or off)."""

    def __init__(self, path: Path, name: str = "x", *, logging: bool = False,
                 unzipdir: str | None = None) -> None:  # fmt: skip
        self.md = read_model_description(str(path))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.unzipdir = unzipdir or _unzipdir(path)
        self.log: list[tuple[int, str]] = []
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)  # fmt: skip
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_free)
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(cb))
        self._cb = cb
        self.fmu.instantiate(callbacks=cb, loggingOn=logging)

    def _logger(self, component, instance, status, category, message) -> None:  # type: ignore[no-untyped-def]
        self.log.append((int(status), message.decode()))

    def errors(self) -> list[str]:
        return [m for s, m in self.log if s >= 3]

    def set(self, **values: float) -> None:
        for name, value in values.items():
            v = self.var[name]
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [float(value)])
            elif v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [int(value)])
            else:
                self.fmu.setBoolean([v.valueReference], [bool(value)])

    def get(self, *names: str) -> list[float]:
        out = []
        for name in names:
            v = self.var[name]
            fn = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                  "Boolean": self.fmu.getBoolean}[v.type]  # fmt: skip
            out.append(float(fn([v.valueReference])[0]))
        return out

    def init(self, inputs: dict[str, float] | None = None, **params: float) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**params)
        self.set(**(inputs or {}))
        self.fmu.exitInitializationMode()

    def free(self) -> None:
        self.fmu.fmi2FreeInstance(self.fmu.component)


_CTRL_IN = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
_CTRL_REAL_OUT = tuple(v.name for v, c in variables_of(CTRL) if c == "output" and v.type == "Real")
_CTRL_INT_OUT = ("support", "step_index", "walking_done", "projection_case")
_PLANT_OUT = tuple(v.name for v, c in variables_of(PLANT) if c == "output")


class Pair:
    """A (controller, plant) pair stepped by hand in the DESIGN.md order (one row per step)."""

    def __init__(self, ctrl: Slave, plant: Slave) -> None:
        self.c, self.p = ctrl, plant
        cv, pv = _vrs(CTRL), _vrs(PLANT)
        self.c_in = [cv[n] for n in _CTRL_IN]
        self.p_out_for_c = [pv[n] for n in _CTRL_IN]
        self.c_real = [cv[n] for n in _CTRL_REAL_OUT]
        self.c_int = [cv[n] for n in ("support", "step_index", "projection_case")]
        self.p_out = [pv[n] for n in _PLANT_OUT]
        self.p_in = [pv["zmp_cmd_x"], pv["zmp_cmd_y"]]

    def init(self, ctrl_params: dict[str, float], plant_params: dict[str, float]) -> None:
        self.p.init(**plant_params)
        y = dict(zip(_CTRL_IN, self.p.fmu.getReal(self.p_out_for_c), strict=True))
        self.c.init(y, **ctrl_params)

    def step(self, t: float) -> list[float]:
        c, p = self.c.fmu, self.p.fmu
        y = p.getReal(self.p_out)
        c.setReal(self.c_in, p.getReal(self.p_out_for_c))
        c.doStep(t, H)
        u = c.getReal(self.c_real)
        p.setReal(self.p_in, u[:2])
        p.doStep(t, H)
        return u + [float(i) for i in c.getInteger(self.c_int)] + y

    def run(self, k0: int, n: int) -> np.ndarray:
        return np.array([self.step(k * H) for k in range(k0, k0 + n)])


def _pair(native_dir: Path, suffix: str = "") -> Pair:
    return Pair(Slave(native_dir / f"{CTRL}.fmu", "controller" + suffix),
                Slave(native_dir / f"{PLANT}.fmu", "plant" + suffix))  # fmt: skip


# ---------------------------------------------------------------------------------- XML
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_validate_fmu_clean(native_dir: Path, model: str) -> None:
    from fmu.build import model_description_problems

    path = native_dir / f"{model}.fmu"
    assert validate_fmu(str(path)) == []
    xml = zipfile.ZipFile(path).read("modelDescription.xml")
    assert model_description_problems(xml, model) == []  # the pythonfmu FMUs' contract


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_xml_units_descriptions_and_table(native_dir: Path, model: str) -> None:
    root = ET.fromstring(zipfile.ZipFile(native_dir / f"{model}.fmu").read("modelDescription.xml"))
    units = {}
    for u in root.iterfind("UnitDefinitions/Unit"):
        base = u.find("BaseUnit")
        units[u.get("name")] = {k: int(v) for k, v in base.attrib.items()}
    assert units == {name: {k: e for k, e in exps.items() if e} for name, exps in UNITS.items()}
    svs = root.findall("ModelVariables/ScalarVariable")
    table = variables_of(model)
    assert len(svs) == len(table)
    for vr, (sv, (var, causality)) in enumerate(zip(svs, table, strict=True)):
        assert sv.get("name") == var.name
        assert int(sv.get("valueReference")) == vr
        assert sv.get("causality") == causality
        assert sv.get("description") == var.description
        typed = sv.find(var.type)
        assert typed is not None
        if var.type == "Real":
            assert typed.get("unit") == var.unit and var.unit in units
        if causality == "output":
            assert sv.get("initial") == "calculated" and typed.get("start") is None
        elif var.type == "String":
            assert typed.get("start") == var.start
        else:
            assert float(typed.get("start") == "true" if var.type == "Boolean"
                         else typed.get("start")) == start_values(model).get(
                             var.name, var.start)  # fmt: skip (BipedPlant: feet at the stance)
    cs = root.find("CoSimulation")
    assert cs.get("needsExecutionTool") == "false"
    assert cs.get("canGetAndSetFMUstate") == cs.get("canSerializeFMUstate") == "true"
    files = [f.get("name") for f in cs.iterfind("SourceFiles/File")]
    names = zipfile.ZipFile(native_dir / f"{model}.fmu").namelist()
    assert all(f"sources/{f}" in names for f in files)


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_xml_matches_pythonfmu(native_dir: Path, python_dir: Path, model: str) -> None:
    """Drop-in: every variable with the same attributes as in the pythonfmu FMU."""
    native = read_model_description(str(native_dir / f"{model}.fmu"))
    python = read_model_description(str(python_dir / f"{model}.fmu"))
    attrs = ("name", "valueReference", "causality", "variability", "initial", "type", "unit",
             "start", "description")  # fmt: skip

    def start(v: Any) -> object:  # "0" and "0.0" are the same start value
        if v.start is None:
            return None
        if v.type == "String":
            return v.start
        return v.start == "true" if v.type == "Boolean" else float(v.start)

    rows = [[tuple(start(v) if a == "start" else getattr(v, a) for a in attrs)
             for v in md.modelVariables] for md in (native, python)]  # fmt: skip
    for a, b in zip(*rows, strict=True):
        assert a == b
    assert [u.variable.name for u in native.outputs] == [u.variable.name for u in python.outputs]
    exp = native.defaultExperiment, python.defaultExperiment
    assert (exp[0].startTime, exp[0].stopTime, exp[0].stepSize) == (
        exp[1].startTime, exp[1].stopTime, exp[1].stepSize)


# ---------------------------------------------------------------------------------- binaries
@pytest.mark.parametrize("model", LIBC_MODELS)  # BipedPlant: tests/test_native_biped.py
def test_binary_needs_only_libc_and_libm(unzipped: dict[str, Path], model: str) -> None:
    lib = unzipped[model] / "binaries" / "linux64" / f"{model}.so"
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("readelf not installed")
    dyn = subprocess.run([readelf, "-d", str(lib)], capture_output=True, text=True,
                         check=True).stdout  # fmt: skip
    needed = {line.split("[")[1].split("]")[0] for line in dyn.splitlines() if "(NEEDED)" in line}
    assert needed <= {"libc.so.6", "libm.so.6"} and "libc.so.6" in needed
    if shutil.which("ldd"):
        ldd = subprocess.run(["ldd", str(lib)], capture_output=True, text=True,
                             check=True).stdout  # fmt: skip
        for line in ldd.splitlines():
            name = line.split()[0]
            assert name.startswith(("linux-vdso", "libc.so", "libm.so", "/lib64/ld-linux",
                                    "/lib/ld-linux")), line  # fmt: skip
    if shutil.which("nm"):
        table = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True,
                               text=True, check=True).stdout  # fmt: skip
        exported = [line.split()[-1] for line in table.splitlines() if line.strip()]
        # only the FMI API is visible: the generated functions and the plan code are hidden
        assert "fmi2DoStep" in exported
        assert all(name.startswith("fmi2") for name in exported), exported


def _run_host(host: Path, unzipped: dict[str, Path], stop: float,
              settings: list[str]) -> tuple[np.ndarray, str]:  # fmt: skip
    libs = {m: unzipped[m] / "binaries" / "linux64" / f"{m}.so" for m in NATIVE_MODELS}
    cmd = [str(host), "run", str(libs[CTRL]), _guid(unzipped[CTRL]), str(libs[PLANT]),
           _guid(unzipped[PLANT]), repr(stop), repr(H), *settings]  # fmt: skip
    # an empty environment: no PYTHONPATH, no LD_PRELOAD, no venv; the process is C only
    proc = subprocess.run(cmd, capture_output=True, text=True, env={}, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return np.loadtxt(proc.stdout.splitlines(), delimiter=","), proc.stderr


@pytest.mark.parametrize(("controller", "scenario"), [("cpt", "nominal"), ("cps", "lag")])
def test_c_host_without_python_equals_pythonfmu(
    c_host: Path, unzipped: dict[str, Path], python_dir: Path, controller: str, scenario: str
) -> None:
    from fmu.cosim import run_cosim

    plan = default_gait()
    sc = SCENARIOS[scenario]
    cv, pv = _vrs(CTRL), _vrs(PLANT)
    settings = [f"c:i:{cv['mode']}={1 if controller == 'cps' else 0}",
                f"p:r:{pv['zmp_lag']}={sc.zmp_lag!r}"]  # fmt: skip
    rows, stderr = _run_host(c_host, unzipped, plan.duration, settings)
    assert "us_per_step" in stderr
    ref = run_cosim(controller, python_dir, plan=plan, plant=sc.plant())
    assert rows.shape[0] == len(ref.time)
    np.testing.assert_array_equal(rows[:, 0], ref.time)
    # the host reads the 17 Real outputs of value references 6..22 (DESIGN.md's; the foot
    # yaws appended after the parameters are compared through fmpy elsewhere)
    host_out = _CTRL_REAL_OUT[:17]
    assert _vrs(CTRL)[host_out[0]] == 6 and _vrs(CTRL)[host_out[-1]] == 22
    for j, name in enumerate(host_out, start=1):
        np.testing.assert_allclose(rows[:, j], ref[name], rtol=0, atol=TRAJ_TOL, err_msg=name)
    plant_cols = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
    for j, name in enumerate(plant_cols, start=1 + len(host_out)):
        np.testing.assert_allclose(rows[:, j], ref[name], rtol=0, atol=TRAJ_TOL, err_msg=name)
    np.testing.assert_array_equal(rows[:, -2], ref["support"])
    np.testing.assert_array_equal(rows[:, -1], ref["step_index"])


@pytest.mark.slow
def test_documented_compile_command_rebuilds_the_binary(
    c_host: Path, unzipped: dict[str, Path], tmp_path: Path
) -> None:
    """The command of the module docstring (for the README) builds working binaries.

    It is run for the LipPlant (the FMI layer, the generated validation and the vendored
    headers compile in ``sources/`` with ``-I.``). The controller's command differs only by
    its model file and generated functions, which the build compiled with the same flags
    (asserted below); running it too would repeat a ~1 min gcc run of the 0.66 MB generated
    ``cpw_functions.c`` for nothing new.
    """
    rebuilt = dict(unzipped)
    for model in LIBC_MODELS:  # BipedPlant (links MuJoCo): tests/test_native_biped.py
        cmd = compile_command(model)
        assert f"-o ../binaries/linux64/{model}.so" in cmd
        assert cmd.startswith(f"cc {' '.join(COMPILE_FLAGS[:-1])} -I. ")
        files = cmd.split(f"{model}.so ", 1)[1].removesuffix(" -lm").split()
        listed = ET.parse(unzipped[model] / "modelDescription.xml").getroot().findall(
            "CoSimulation/SourceFiles/File")
        assert files == [f.get("name") for f in listed]  # exactly what the build compiled
    d = tmp_path / PLANT
    shutil.copytree(unzipped[PLANT], d)
    (d / "binaries" / "linux64" / f"{PLANT}.so").unlink()
    proc = subprocess.run(compile_command(PLANT), shell=True, cwd=d / "sources",
                          capture_output=True, text=True, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    rebuilt[PLANT] = d
    shipped, _ = _run_host(c_host, unzipped, 1.5, [])
    again, _ = _run_host(c_host, rebuilt, 1.5, [])
    np.testing.assert_array_equal(again, shipped)  # same sources, same flags: same numbers


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("cmake") is None, reason="needs cmake")
def test_fmpy_builds_the_binary_from_sources(unzipped: dict[str, Path], tmp_path: Path) -> None:
    """<SourceFiles> lists everything: fmpy's CMake build of sources/ gives a working FMU."""
    from fmpy.build import build_platform_binary

    d = tmp_path / PLANT
    shutil.copytree(unzipped[PLANT], d)
    (d / "binaries" / "linux64" / f"{PLANT}.so").unlink()
    (tmp_path / "cmake_build").mkdir()
    build_platform_binary(d, tmp_path / "cmake_build")
    s = Slave(d, unzipdir=str(d))
    s.init(com0_x=0.02)
    assert s.get("com_x", "zmp_x") == [0.02, 0.02]
    s.free()


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
@pytest.mark.parametrize("model", LIBC_MODELS)
def test_valgrind_no_leak_over_repeated_instances(
    c_host: Path, unzipped: dict[str, Path], model: str
) -> None:
    """100 instantiate / 20 steps (one refused input) / free cycles under valgrind: no leak,
    no invalid access (valgrind reports a leak of a single cycle; 1000 cycles took 160 s of
    CI time on a loaded machine for nothing more)."""
    lib = unzipped[model] / "binaries" / "linux64" / f"{model}.so"
    bad_input = _vrs(model)["zmp_cmd_x" if model == PLANT else "com_x"]  # an input
    settings = [f"x:i:{_vrs(CTRL)['mode']}=1"] if model == CTRL else []
    cmd = [str(shutil.which("valgrind")), "--leak-check=full",
           "--show-leak-kinds=definite,indirect,possible",
           "--errors-for-leak-kinds=definite,indirect,possible", "--error-exitcode=1", "-q",
           str(c_host), "cycles", str(lib), _guid(unzipped[model]), "100", "20",
           str(bad_input), *settings]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env={}, check=False)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "definitely lost" not in proc.stderr and "Invalid" not in proc.stderr


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
def test_valgrind_closed_loop_clean(c_host: Path, unzipped: dict[str, Path]) -> None:
    libs = {m: unzipped[m] / "binaries" / "linux64" / f"{m}.so" for m in NATIVE_MODELS}
    cmd = [str(shutil.which("valgrind")), "--leak-check=full", "--error-exitcode=1", "-q",
           str(c_host), "time", str(libs[CTRL]), _guid(unzipped[CTRL]), str(libs[PLANT]),
           _guid(unzipped[PLANT]),
           "2.0", repr(H), f"p:r:{_vrs(PLANT)['zmp_lag']}=0.05"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env={}, check=False)
    assert proc.returncode == 0, proc.stderr[-4000:]


# ---------------------------------------------------------------------------------- equivalence
_PUSH_SCENARIOS = tuple(SCENARIOS)  # every benchmark scenario


def _max_diff(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> tuple[float, str]:
    assert set(a) == set(b)
    return max((float(np.max(np.abs(a[c] - b[c]))), c) for c in a)


@pytest.mark.parametrize("scenario", _PUSH_SCENARIOS)
@pytest.mark.parametrize("controller", ["cpt", "cps"])
def test_same_trajectories_as_pythonfmu(
    native_dir: Path, python_dir: Path, controller: str, scenario: str
) -> None:
    from fmu.cosim import run_cosim

    plan = default_gait()
    sc = SCENARIOS[scenario]
    a = run_cosim(controller, native_dir, plan=plan, plant=sc.plant(), push=sc.push)
    b = run_cosim(controller, python_dir, plan=plan, plant=sc.plant(), push=sc.push)
    err, col = _max_diff(a.columns, b.columns)
    assert err <= TRAJ_TOL, col
    for c in ("support", "step_index", "walking_done", "projection_case"):
        np.testing.assert_array_equal(a[c], b[c])
    assert a["walking_done"][-1] == 1  # the walk really happened


@pytest.mark.parametrize("adjustment", ["location", "timing"])
def test_same_trajectories_as_pythonfmu_with_step_adjustment(
    native_dir: Path, python_dir: Path, adjustment: str
) -> None:
    """The native controller runs cp_control_output alone in held periods and cp_controller
    otherwise (tests/test_state_hold.py); the pythonfmu slave runs cp_controller always."""
    from fmu.cosim import run_cosim

    plan = default_gait(step_adjustment=adjustment)
    push = PushProfile((150.0, 40.0), 2.1, 0.1)
    a = run_cosim("cps", native_dir, plan=plan, plant=LipPlantParameters(), push=push)
    b = run_cosim("cps", python_dir, plan=plan, plant=LipPlantParameters(), push=push)
    err, col = _max_diff(a.columns, b.columns)
    assert err <= TRAJ_TOL, col
    assert a["walking_done"][-1] == 1
    fixed = run_cosim("cps", native_dir, plan=default_gait(), plant=LipPlantParameters(),
                      push=push)  # fmt: skip
    moved = max(float(np.max(np.abs(a[f] - fixed[f]))) for f in ("foot_left_x", "foot_right_x"))
    assert moved > 0.01  # the adjuster moved a foothold by more than 1 cm
    for c in ("support", "step_index", "walking_done", "projection_case"):
        np.testing.assert_array_equal(a[c], b[c])


#: Plans that exercise the hand-written plan code (footholds, recursion, hulls, no steps).
_PLAN_VARIANTS = {
    "recursion": ({"eos_method": "recursion"}, {}, "cpt"),
    "recursion_cps": ({"eos_method": "recursion"}, {}, "cps"),
    "extrapolate": ({}, {"cpt_reference": 1}, "cpt"),
    "no_steps": ({"n_steps": 0}, {}, "cps"),
    "backwards_wide": ({"n_steps": 3, "step_length": -0.08, "step_width": 0.3,
                        "foot_length": 0.2, "foot_width": 0.1, "com_height": 1.0}, {}, "cpt"),
    "fast_small": ({"n_steps": 4, "step_time": 0.5, "initial_ds_time": 0.3,
                    "final_ds_time": 0.6, "dT": 0.08, "dT_min": 0.1, "swing_height": 0.0,
                    "step_length": 0.15}, {}, "cps"),
}  # fmt: skip


@pytest.mark.parametrize("variant", list(_PLAN_VARIANTS))
def test_same_trajectories_as_pythonfmu_plan_variants(
    native_dir: Path, python_dir: Path, variant: str
) -> None:
    from fmu.cosim import build_system

    gait, extra, controller = _PLAN_VARIANTS[variant]
    plan = GaitPlan.from_parameters(GaitParameters(**gait))
    plant = LipPlantParameters(com_height=plan.params.com_height, zmp_lag=0.02)
    cols = []
    for d in (native_dir, python_dir):
        sim = build_system(controller, d, plan=plan, plant=plant)
        sim.instances["controller"].start_values.update(extra)
        try:
            cols.append(sim.run(plan.duration + 0.2).columns)
        finally:
            sim.close()
    err, col = _max_diff(*cols)
    assert err <= TRAJ_TOL, col
    np.testing.assert_array_equal(cols[0]["step_index"], cols[1]["step_index"])


# ---------------------------------------------------------------------------------- FMI behaviour
def test_start_values_read_when_initialization_ends(native_dir: Path) -> None:
    c = Slave(native_dir / f"{CTRL}.fmu")
    c.set(dT=0.07)  # instantiated state, before initialization mode
    c.init(mode=0, step_length=0.05)
    assert c.get("dT_now") == [0.07]
    assert c.get("dT") == [0.07]
    c.free()
    c = Slave(native_dir / f"{CTRL}.fmu")
    c.init(mode=1, initial_ds_time=0.6)
    assert c.get("dT_now") == [0.6]  # CPS saw tooth at t = 0: the whole initial phase
    c.free()
    p = Slave(native_dir / f"{PLANT}.fmu")
    p.init(com0_x=0.05, com0_y=-0.02, com_bias_x=0.01, com_vx0=0.1, com_height=0.9)
    cx, cy, vx, zx, cpx = p.get("com_x", "com_y", "com_vx", "zmp_x", "cp_x")
    assert (cx, cy, vx, zx) == (0.05 + 0.01, -0.02, 0.1, 0.05)
    assert cpx == pytest.approx(cx + vx / math.sqrt(9.81 / 0.9), abs=1e-15)
    p.free()


def test_outputs_valid_after_initialization(native_dir: Path, python_dir: Path) -> None:
    """Right after initialization the outputs are those of t = 0 (equal to pythonfmu's)."""
    values = []
    for d in (native_dir, python_dir):
        pair = Pair(Slave(d / f"{CTRL}.fmu"), Slave(d / f"{PLANT}.fmu"))
        pair.init({"mode": 1}, {"com0_x": 0.01})
        c = pair.c.get(*_CTRL_REAL_OUT, *_CTRL_INT_OUT)
        values.append(c + pair.p.get(*_PLANT_OUT))
        first = pair.step(0.0)  # the same instant and inputs: the same outputs
        np.testing.assert_array_equal(first[: len(_CTRL_REAL_OUT)], c[: len(_CTRL_REAL_OUT)])
        pair.c.free()
        pair.p.free()
    np.testing.assert_allclose(values[0], values[1], rtol=0, atol=1e-15)
    assert values[0][_CTRL_REAL_OUT.index("foot_left_y")] == pytest.approx(0.1)


def test_fmu_state_rollback_and_serialization(native_dir: Path) -> None:
    pair = _pair(native_dir)
    pair.init({"mode": 0}, {"zmp_lag": 0.05})
    pair.run(0, 1500)
    states = [s.fmu.getFMUstate() for s in (pair.c, pair.p)]
    blobs = [s.fmu.serializeFMUstate(st) for s, st in zip((pair.c, pair.p), states, strict=True)]
    first = pair.run(1500, 800)
    for s, st in zip((pair.c, pair.p), states, strict=True):
        s.fmu.setFMUstate(st)
    again = pair.run(1500, 800)
    np.testing.assert_array_equal(again, first)  # exact: the whole state came back
    # a fresh pair with *other* parameters takes the serialized state and continues alike
    other = _pair(native_dir, "_2")
    other.init({"mode": 1, "n_steps": 2, "step_length": 0.05}, {"zmp_lag": 0.0, "mass": 80})
    other.run(0, 10)
    for s, blob in zip((other.c, other.p), blobs, strict=True):
        st = s.fmu.deSerializeFMUstate(blob)
        s.fmu.setFMUstate(st)
        s.fmu.freeFMUstate(st)
    np.testing.assert_array_equal(other.run(1500, 800), first)
    for s, st in zip((pair.c, pair.p), states, strict=True):
        s.fmu.freeFMUstate(st)
    for s in (pair.c, pair.p, other.c, other.p):
        s.free()


def test_multiple_instances_are_independent(native_dir: Path) -> None:
    alone = []
    for mode in (0, 1):
        pair = _pair(native_dir, f"_alone{mode}")
        pair.init({"mode": mode}, {})
        alone.append(pair.run(0, 1200))
        pair.c.free()
        pair.p.free()
    pairs = [_pair(native_dir, f"_{k}") for k in range(2)]
    for mode, pair in enumerate(pairs):
        pair.init({"mode": mode}, {})
    rows: list[list[list[float]]] = [[], []]
    for k in range(1200):  # interleaved, in one process, from the same shared library
        for j, pair in enumerate(pairs):
            rows[j].append(pair.step(k * H))
    for j in range(2):
        np.testing.assert_array_equal(np.array(rows[j]), alone[j])
    assert not np.array_equal(alone[0], alone[1])
    for pair in pairs:
        pair.c.free()
        pair.p.free()


def test_reset_gives_a_fresh_instance(native_dir: Path) -> None:
    fresh = _pair(native_dir, "_fresh")
    fresh.init({"mode": 1, "n_steps": 3}, {"zmp_lag": 0.03})
    ref = fresh.run(0, 900)
    pair = _pair(native_dir)
    pair.init({"mode": 0, "dT": 0.1}, {"com_bias_x": 0.01})
    pair.run(0, 700)
    for s in (pair.c, pair.p):
        s.fmu.reset()
    assert pair.c.get("dT", "n_steps") == [0.05, 5.0]  # start values again
    pair.init({"mode": 1, "n_steps": 3}, {"zmp_lag": 0.03})
    np.testing.assert_array_equal(pair.run(0, 900), ref)
    for s in (fresh.c, fresh.p, pair.c, pair.p):
        s.free()


# bad parameters: the value, and the text the message must contain
_BAD_PARAMETERS = [
    (CTRL, {"com_height": -0.1}, "`com_height` must be in (0.1, 5] m, got -0.1"),
    (CTRL, {"com_height": 0.0}, "`com_height` must be in (0.1, 5] m, got 0.0"),
    (CTRL, {"dT": 0.0}, "`dT` must be in (0, 10] s, got 0.0"),
    (CTRL, {"dT": -1.0}, "`dT` must be in (0, 10] s"),
    (CTRL, {"dT_min": 0.0}, "`dT_min` must be in (0, 10] s"),
    (CTRL, {"step_time": 0.05}, "`step_time` must be > dT_min = 0.05 s, got 0.05"),
    (CTRL, {"dT_min": 1e-05, "step_time": 1e-05}, "`step_time` must be > dT_min = 1e-05 s"),
    (CTRL, {"final_ds_time": 0.01}, "`final_ds_time` must be > dT_min"),
    (CTRL, {"mode": 2}, "`mode` must be 0 (CPT) or 1 (CPS), got 2"),
    (CTRL, {"mode": -1}, "`mode` must be 0 (CPT) or 1 (CPS), got -1"),
    (CTRL, {"cpt_reference": 3}, "`cpt_reference` must be 0 (next phase) or 1"),
    (CTRL, {"eos_method": 2}, "`eos_method` must be 0 (offset) or 1 (recursion), got 2"),
    (CTRL, {"n_steps": -1}, "`n_steps` must be in [0, 10000], got -1"),
    (CTRL, {"step_width": 0.1}, "`step_width` must be > foot_width = 0.12 m, got 0.1 (the feet"),
    (CTRL, {"step_length": 1.5}, "`step_length` must be in (-1.5, 1.5) m, got 1.5"),
    (CTRL, {"step_length": -1e20}, "`step_length` must be in (-1.5, 1.5) m, got -1e+20"),
    (CTRL, {"foot_width": 1.2345678901234567e-3, "step_width": 1e-3},
     "`step_width` must be > foot_width = 0.00123457 m, got 0.001"),
    (CTRL, {"swing_height": -0.1}, "`swing_height` must be in [0, 10000] m, got -0.1"),
    (CTRL, {"gravity": math.nan}, "`gravity` must be a finite real number, got nan"),
    (CTRL, {"foot_length": math.inf}, "`foot_length` must be a finite real number, got inf"),
    (CTRL, {"step_width": 100.0}, "`params` must be a plan whose ideal ZMP stays inside"),
    (PLANT, {"zmp_lag": -0.01}, "`zmp_lag` must be in [0, 1] s, got -0.01"),
    (PLANT, {"zmp_lag": 2.0}, "`zmp_lag` must be in [0, 1] s, got 2.0"),
    (PLANT, {"com_height": 0.0}, "`com_height` must be in (0.1, 5] m, got 0.0"),
    (PLANT, {"mass": 0.0}, "`mass` must be in (0, 10000] kg, got 0.0"),
    (PLANT, {"com_bias_x": 0.6}, "`com_bias_x` must be in [-0.5, 0.5] m, got 0.6"),
    (PLANT, {"com0_x": math.nan}, "`com0_x` must be a finite real number, got nan"),
    (PLANT, {"gravity": -9.81}, "`gravity` must be in [0.1, 100] m/s^2, got -9.81"),
]


def _init_error(path: Path, params: dict[str, float]) -> tuple[int, list[str], FmuInstance]:
    inst = FmuInstance("x", path, params, logging=False)
    inst.instantiate()
    inst.enter_initialization()
    with pytest.raises(FMUCallError) as info:
        inst.exit_initialization()
    return info.value.status, list(inst.log), inst


_BAD_IDS = [f"{m}-{'-'.join(p)}-{p[next(iter(p))]}"
            for m, p, _ in (c.values if hasattr(c, "values") else c for c in _BAD_PARAMETERS)]


@pytest.mark.parametrize(("model", "params", "text"), _BAD_PARAMETERS, ids=_BAD_IDS)
def test_bad_parameter_is_fmi2error_naming_it(
    native_dir: Path, python_dir: Path, model: str, params: dict[str, float], text: str
) -> None:
    status, log, inst = _init_error(native_dir / f"{model}.fmu", params)
    assert status == 3  # fmi2Error, not fatal
    assert len(log) == 1 and log[0].startswith(f"[ERROR] {model}: invalid parameter: ")
    assert text in log[0]
    with pytest.raises(FMUCallError, match="initialization failed"):
        inst.do_step(0.0, H)  # refused, no crash
    inst.close()
    # message for message what the pythonfmu FMU says (the infeasible-plan detail aside,
    # which prints a numpy array there)
    py_status, py_log, py_inst = _init_error(python_dir / f"{model}.fmu", params)
    py_inst.close()
    assert py_status == status
    assert py_log[0].split(" (phase")[0] == log[0].split(" (phase")[0]


def test_nonfinite_inputs_refused_outputs_kept(native_dir: Path, python_dir: Path) -> None:
    logs = []
    for d in (native_dir, python_dir):
        c = Slave(d / f"{CTRL}.fmu", logging=False)
        c.init()
        c.fmu.doStep(0.0, H)
        before = c.get(*_CTRL_REAL_OUT)
        c.set(com_x=math.nan, com_vy=math.inf)
        with pytest.raises(FMICallException):
            c.fmu.doStep(H, H)
        assert c.get(*_CTRL_REAL_OUT) == before
        c.set(com_x=0.0, com_vy=0.0)
        c.fmu.doStep(H, H)  # recovers
        p = Slave(d / f"{PLANT}.fmu", logging=False)
        p.init()
        p.set(zmp_cmd_y=-math.inf)
        with pytest.raises(FMICallException):
            p.fmu.doStep(0.0, H)
        assert p.get("com_x", "zmp_y") == [0.0, 0.0]
        logs.append(c.errors() + p.errors())
        c.free()
        p.free()
    assert logs[0] == [
        "CapturePointController: non-finite input at t = 0.001 s: com_x = nan, com_vy = inf; "
        "step refused, outputs kept",
        "LipPlant: non-finite input at t = 0.0 s: zmp_cmd_y = -inf; step refused, outputs kept",
    ]
    assert logs[0] == logs[1]


def test_nonfinite_outputs_refused_state_kept(native_dir: Path, python_dir: Path) -> None:
    """Finite inputs can give non-finite outputs (a COM velocity near the largest double):
    both FMUs refuse the step and keep their state, so after sane inputs they go on alike
    (with step adjustment on, mid step, where a kept state matters: the adjuster would have
    moved the landing). Huge inputs whose outputs are finite are accepted by both (the
    pythonfmu check sums the outputs first; an overflowing sum is not a refusal)."""
    logs, after, huge = [], [], []
    for d in (native_dir, python_dir):
        c = Slave(d / f"{CTRL}.fmu", logging=False)
        c.init(step_adjustment=2)
        t = 0.0
        for _ in range(1200):  # to t = 1.2 s, mid single support of step 1
            c.fmu.doStep(t, H)
            t += H
        c.set(com_x=0.0, com_vx=1.7e308)  # the CP overflows
        before = c.get(*_CTRL_REAL_OUT)
        with pytest.raises(FMICallException):
            c.fmu.doStep(t, H)
        assert c.get(*_CTRL_REAL_OUT) == before
        refused_at = t
        c.set(com_x=0.0, com_vx=0.0)
        c.fmu.doStep(t, H)  # recovers, from the kept state
        t += H
        after.append(c.get(*_CTRL_REAL_OUT, "next_foot_x", "next_foot_y", "step_duration"))
        c.set(com_x=1e200, com_vx=1e308)  # outputs about 3e307: finite
        c.fmu.doStep(t, H)
        huge.append(c.get("cp_x"))
        logs.append(c.errors())
        c.free()
    assert math.isfinite(huge[0][0]) and huge[0][0] > 1e307 and huge[0] == huge[1]
    assert logs[0] == [f"CapturePointController: the step at t = {refused_at!r} s produced "
                       "non-finite outputs; step refused, outputs and state kept"]
    assert logs[0] == logs[1]
    np.testing.assert_allclose(after[1], after[0], rtol=0, atol=1e-12)


def test_nonfinite_input_at_initialization(native_dir: Path, python_dir: Path) -> None:
    logs = []
    for d in (native_dir, python_dir):
        c = Slave(d / f"{CTRL}.fmu")
        with pytest.raises(FMICallException):
            c.init({"zmp_y": math.nan})
        logs.append(c.errors())
        c.free()
    assert logs[0] == [
        "CapturePointController: non-finite input at t = 0.0 s: zmp_y = nan; step refused, "
        "outputs kept",
        "CapturePointController: the outputs at the start time 0.0 s could not be computed",
    ]
    assert logs[0] == logs[1]


def test_other_fmi_errors_match_pythonfmu(native_dir: Path, python_dir: Path) -> None:
    logs = []
    for d in (native_dir, python_dir):
        c = Slave(d / f"{CTRL}.fmu")
        with pytest.raises(FMICallException):
            c.fmu.doStep(0.0, H)  # before initialization
        c.init()
        with pytest.raises(FMICallException):
            c.set(dT=0.1)  # parameters are fixed after initialization
        with pytest.raises(FMICallException):
            c.set(cp_x=0.1)  # an output
        with pytest.raises(FMICallException):
            c.fmu.getReal([_vrs(CTRL)["mode"]])  # an Integer through getReal
        p = Slave(d / f"{PLANT}.fmu")
        p.init()
        with pytest.raises(FMICallException):
            p.fmu.doStep(0.5, H)  # not at the plant's time
        with pytest.raises(FMICallException):
            p.fmu.doStep(0.0, -H)  # negative step
        p.fmu.doStep(0.0, 0.0025)  # any positive step size is fine
        logs.append(c.errors() + p.errors())
        c.free()
        p.free()
    assert logs[0] == logs[1]
    assert len(logs[0]) == 6


def test_errors_are_logged_with_logging_off_and_info_only_when_on(native_dir: Path) -> None:
    quiet = Slave(native_dir / f"{CTRL}.fmu", logging=False)
    quiet.init()
    with pytest.raises(FMICallException):
        quiet.set(mode=1)
    assert [s for s, _ in quiet.log] == [3]
    quiet.free()


def test_controller_warm_up_and_keep_warm_are_on(native_dir: Path) -> None:
    """When initialization ends the native controller runs its warm-up over the plan and, on
    Linux, finds its own code segment for the per-period prefetch (the log says so, with
    logging on). The benchmark plan has 7 phases; the library's code is some 100-500 kB
    (measured 272 kB: 4 300 lines of 64 bytes). That neither changes a number is checked by
    every native equivalence test (``test_same_trajectories_as_pythonfmu*``)."""
    s = Slave(native_dir / f"{CTRL}.fmu", logging=True)
    s.init()
    lines = [m for _, m in s.log if "warm-up over" in m]
    s.free()
    assert len(lines) == 1, s.log
    assert f"{CTRL}: warm-up over {len(default_gait().phases)} phases" in lines[0]
    if sys.platform.startswith("linux"):
        n = int(lines[0].split("keep-warm over ")[1].split(" cache lines")[0])
        assert 100_000 // 64 <= n <= 500_000 // 64, lines[0]


@pytest.mark.parametrize("step", [0.0005, 0.002, 0.0137])
def test_plant_exact_for_any_step_size(native_dir: Path, step: float) -> None:
    """A plant step of h equals the Python plant's exact ZOH step of h (scipy's expm)."""
    from cpmodel.plant import LipPlant

    p = Slave(native_dir / f"{PLANT}.fmu")
    p.init(zmp_lag=0.04, com0_x=0.01, com_vy0=0.1, mass=60.0)
    ref = LipPlant(LipPlantParameters(zmp_lag=0.04, mass=60.0, Ts=step), com0=(0.01, 0.0),
                   com_vel0=(0.0, 0.1))  # fmt: skip
    for k in range(200):
        u = (0.02 * math.sin(k * step * 5), -0.01, 30.0 * (k % 7 == 0), 0.0)
        p.set(zmp_cmd_x=u[0], zmp_cmd_y=u[1], push_force_x=u[2], push_force_y=u[3])
        p.fmu.doStep(k * step, step)
        ref.step(np.array(u[:2]), np.array(u[2:]))
    out = ref.outputs()
    got = p.get("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
    want = [*out["com"], *out["com_vel"], *out["zmp"]]
    # open loop the pendulum diverges (e^{omega t}): the round-off of the two matrix products
    # grows with the state, so the comparison is relative
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)
    p.free()


# ---------------------------------------------------------------------------------- build API
def test_build_rejects_unknown_models_and_compilers(tmp_path: Path) -> None:
    with pytest.raises(InvalidParameterError, match="`model` must be one of"):
        build_native_fmus(tmp_path, models=["Walker"])  # not a model
    with pytest.raises(CompilerUnavailableError, match="not found"):
        build_native_fmus(tmp_path, models=[PLANT], cc="no-such-cc-cpwalk")
    assert not (tmp_path / "native" / f"{PLANT}.fmu").exists()


def test_build_is_reproducible(native_dir: Path, tmp_path: Path) -> None:
    """A second build gives the same sources and modelDescription (same GUID); the binary
    comes from the compile cache (same compiler, flags and sources), see
    test_build_reuses_the_cached_binary_only_for_equal_sources."""
    paths = build_native_fmus(tmp_path)
    assert set(paths) == set(NATIVE_MODELS)
    assert all(p.parent == tmp_path / "native" and p.is_file() for p in paths.values())
    again = paths[CTRL]
    a, b = (zipfile.ZipFile(p) for p in (native_dir / f"{CTRL}.fmu", again))
    assert a.read("modelDescription.xml") == b.read("modelDescription.xml")  # same GUID
    assert {n: a.read(n) for n in a.namelist() if n.startswith("sources/")} == {
        n: b.read(n) for n in b.namelist() if n.startswith("sources/")}
    assert os.path.getsize(again) > 0


def test_build_reuses_the_cached_binary_only_for_equal_sources(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The compile cache: a rebuild from equal sources copies the cached binary (no compiler
    run); the key changes with any source byte and flag, not with the temporary folder."""
    import fmu.native_build as nb

    (tmp_path / "cache").mkdir()
    monkeypatch.setattr(nb, "cache_dir", lambda: tmp_path / "cache")  # an empty cache
    compiles: list[list[str]] = []
    real_run = subprocess.run

    def counting_run(cmd: list[str], *args: Any, **kwargs: Any) -> Any:
        if "-fvisibility=hidden" in cmd:  # the FMU binary (not cpmodel.codegen's cache)
            compiles.append(cmd)
        return real_run(cmd, *args, **kwargs)

    monkeypatch.setattr(nb.subprocess, "run", counting_run)
    # the Linux binaries only (the win64 DLLs' cache: tests/test_win64.py)
    first = build_native_fmus(tmp_path / "a", models=[PLANT], win64=False)[PLANT]
    assert len(compiles) == 2  # the object of the generated cpw_functions.c, then the binary
    assert "-c" in compiles[0] and "-shared" not in compiles[0]
    second = build_native_fmus(tmp_path / "b", models=[PLANT], win64=False)[PLANT]
    assert len(compiles) == 2  # both from the cache
    binary = f"binaries/linux64/{PLANT}.so"
    a, b = (zipfile.ZipFile(p) for p in (first, second))
    assert a.read(binary) == b.read(binary)
    (cached,) = (tmp_path / "cache").glob(f"cpwalk_native_{PLANT}_*.so")
    assert cached.read_bytes() == a.read(binary)
    build_native_fmus(tmp_path / "c", models=[PLANT], fmi_version=3, win64=False)
    assert len(compiles) == 3  # FMI 3.0: another binary, the same cached object
    assert len(list((tmp_path / "cache").glob("cpwalk_native_obj_cpw_functions_*.o"))) == 1
    # the key
    src = tmp_path / "t1" / "sources"
    generate_sources(PLANT, src)
    other = tmp_path / "t2" / "sources"
    shutil.copytree(src, other)

    def cmd(root: Path, *flags: str) -> list[str]:
        return ["cc", *flags, "-I", str(root), "-o", str(root.parent / "x.so"),
                str(root / "fmi2_cosim.c")]  # fmt: skip

    key = nb._binary_key(cmd(src, "-O2"), src)
    assert nb._binary_key(cmd(other, "-O2"), other) == key  # another folder
    assert nb._binary_key(cmd(src, "-O1"), src) != key
    (other / "fmi2_cosim.c").write_bytes((src / "fmi2_cosim.c").read_bytes() + b" ")
    assert nb._binary_key(cmd(other, "-O2"), other) != key


@pytest.mark.parametrize("model", ["LipPlant", "CapturePointController"])
def test_outputs_in_initialization_mode_are_computed(native_dir: Path, model: str) -> None:
    """FMI 2.0 ``InitialUnknowns`` read in Initialization Mode are computed from the
    parameters and inputs set so far, and equal the outputs after initialization (as for
    the pythonfmu FMUs, tests/test_ssp.py); libcosim relies on it."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    path = native_dir / f"{model}.fmu"
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=model,
                      instanceName="x")  # fmt: skip
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        if model == "LipPlant":
            slave.setReal([vr["com0_x"], vr["com_bias_x"]], [0.02, 0.01])
            names = ["com_x", "zmp_x", "cp_x"]
        else:
            slave.setReal([vr["com_x"], vr["com_vx"]], [0.01, 0.02])
            names = ["cp_x", "zmp_cmd_x", "cp_ref_y"]
        in_init = slave.getReal([vr[n] for n in names])
        slave.exitInitializationMode()
        after = slave.getReal([vr[n] for n in names])
        assert in_init == after
        if model == "LipPlant":
            assert after[:2] == [0.03, 0.02]  # measured COM = true + bias; ZMP under it
        else:
            assert after[0] == pytest.approx(0.01 + 0.02 / np.sqrt(9.81 / 0.8), abs=1e-15)
    finally:
        slave.terminate()
        slave.freeInstance()


def test_null_arrays_are_errors_with_a_message(native_dir: Path) -> None:
    """fmi2Get*/fmi2Set* with nvr > 0 and a NULL array return fmi2Error and log which array is
    NULL (before: fmi2Error without a message); the instance keeps working."""
    import ctypes

    s = Slave(native_dir / f"{PLANT}.fmu")
    try:
        s.init()
        lib = s.fmu.dll
        vr = (ctypes.c_uint * 1)(0)
        for name, refs in (("fmi2GetReal", None), ("fmi2SetInteger", None),
                           ("fmi2GetString", None), ("fmi2SetReal", vr)):  # fmt: skip
            fn = getattr(lib, name)
            fn.restype = ctypes.c_int
            n_log = len(s.log)
            assert fn(s.fmu.component, refs, ctypes.c_size_t(1), None) == 3, name
            assert len(s.log) > n_log and "is NULL with nvr = 1" in s.log[-1][1], name
        assert "the value array" in s.log[-1][1]  # the last call had the references
        s.fmu.doStep(0.0, H)  # nothing was read or written: the instance steps on
    finally:
        s.free()
