"""FMI 3.0 native FMUs (``cpwalk build --native --fmi-version 3``) against the FMI 2.0 ones.

Two independent paths through the same model C files and generated code: the FMI 2.0 adapter
(``fmu/native/fmi2_cosim.c``) driven by fmpy's ``FMU2Slave`` and the FMI 3.0 adapter
(``fmi3_cosim.c``) driven by ``FMU3Slave``, ``fmpy.simulate_fmu`` and the project's master
(Python and compiled loops, FMI 3.0 alone and mixed with FMI 2.0). Both adapters call one core
(``cpw_core.c``) and the same model code compiled with the same flags, so every comparison is
exact (``assert_array_equal``): a difference of one ulp means the adapters disagree on a value,
a step or an ordering.
"""

from __future__ import annotations

import ctypes
import math
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from cpmodel.codegen import have_compiler  # noqa: E402
from cpmodel.errors import InvalidParameterError  # noqa: E402
from cpmodel.footsteps import arc  # noqa: E402
from cpmodel.gait import GaitPlan, default_gait  # noqa: E402
from cpmodel.parameters import parameter  # noqa: E402
from cpmodel.plant import LipPlantParameters  # noqa: E402
from fmu.cosim import build_system  # noqa: E402
from fmu.interface import variables_of  # noqa: E402
from fmu.model_description3 import time_value_reference  # noqa: E402
from fmu.native_build import (  # noqa: E402
    LIBC_MODELS,
    NATIVE_MODELS,
    NATIVE_SOURCE_DIR,
    build_native_fmus,
    c_sources,
    compile_command,
)

pytestmark = [
    pytest.mark.fmu,
    pytest.mark.skipif(not have_compiler(), reason="needs a C compiler"),
]

CTRL, PLANT, PREVIEW = "CapturePointController", "LipPlant", "PreviewController"
H = 0.001  # [s] communication step


# ---------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def native_sets(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    """Both native sets, built once by the function the CLI calls (binaries cached)."""
    root = tmp_path_factory.mktemp("native_fmi3")
    out = {}
    for version in (2, 3):
        fmus = build_native_fmus(root, fmi_version=version)
        out[version] = fmus[CTRL].parent
    return out


@pytest.fixture(scope="session")
def fmi3_dir(native_sets: dict[int, Path]) -> Path:
    return native_sets[3]


@pytest.fixture(scope="session")
def fmi2_dir(native_sets: dict[int, Path]) -> Path:
    return native_sets[2]


class Slave3:
    """One FMI 3.0 instance through fmpy's FMU3Slave with its log captured."""

    def __init__(self, path: Path, name: str = "x", unzipdir: str | None = None) -> None:
        self.md = read_model_description(str(path))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.unzipdir = unzipdir or extract(str(path))
        self.own = unzipdir is None
        self.log: list[tuple[int, str]] = []
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)  # fmt: skip
        self.fmu.instantiate(loggingOn=False, logMessage=self._logger)

    def _logger(self, env, status, category, message) -> None:  # type: ignore[no-untyped-def]
        self.log.append((int(status), message.decode()))

    def errors(self) -> list[str]:
        return [m for s, m in self.log if s >= 3]

    def set(self, **values: float) -> None:
        for name, value in values.items():
            v = self.var[name]
            fn = {"Float64": self.fmu.setFloat64, "Int32": self.fmu.setInt32,
                  "Enumeration": self.fmu.setInt64, "Boolean": self.fmu.setBoolean,
                  "String": self.fmu.setString}[v.type]  # fmt: skip
            fn([v.valueReference], [value])

    def get(self, *names: str) -> list[float]:
        out = []
        for name in names:
            v = self.var[name]
            fn = {"Float64": self.fmu.getFloat64, "Int32": self.fmu.getInt32,
                  "Enumeration": self.fmu.getInt64, "Boolean": self.fmu.getBoolean}[v.type]
            out.append(float(fn([v.valueReference])[0]))
        return out

    def init(self, **params: float) -> None:
        self.fmu.enterInitializationMode(startTime=0.0)
        self.set(**params)
        self.fmu.exitInitializationMode()

    def free(self) -> None:
        self.fmu.fmi3FreeInstance(self.fmu.component)
        if self.own:
            shutil.rmtree(self.unzipdir, ignore_errors=True)


_CTRL_IN = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
_CTRL_OUT = tuple(v.name for v, c in variables_of(CTRL) if c == "output")
_PLANT_OUT = tuple(v.name for v, c in variables_of(PLANT) if c == "output")


def _step_pair(c: Slave3, p: Slave3, k0: int, n: int) -> np.ndarray:
    """n macro steps of the DESIGN.md order from step k0; one row of every output per step."""
    rows = []
    for k in range(k0, k0 + n):
        t = k * H
        y = p.get(*_PLANT_OUT)
        c.set(**dict(zip(_CTRL_IN, p.get(*_CTRL_IN), strict=True)))
        c.fmu.doStep(t, H)
        u = c.get(*_CTRL_OUT)
        p.set(zmp_cmd_x=u[_CTRL_OUT.index("zmp_cmd_x")], zmp_cmd_y=u[_CTRL_OUT.index("zmp_cmd_y")])
        p.fmu.doStep(t, H)
        rows.append(u + y)
    return np.array(rows)


# ---------------------------------------------------------------------------------- XML
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_validate_fmu_clean(fmi3_dir: Path, model: str) -> None:
    assert validate_fmu(str(fmi3_dir / f"{model}.fmu")) == []


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_same_variables_as_fmi2(fmi2_dir: Path, fmi3_dir: Path, model: str) -> None:
    """Same names, value references, causalities, descriptions, units and start values;
    FMI 3.0 types; choice parameters as Enumerations with the table's items; one independent
    variable after the table's value references; outputs and initial unknowns listed."""
    md2 = read_model_description(str(fmi2_dir / f"{model}.fmu"))
    md3 = read_model_description(str(fmi3_dir / f"{model}.fmu"))
    assert md3.fmiVersion == "3.0" and md2.fmiVersion == "2.0"
    v3 = {v.name: v for v in md3.modelVariables}
    time = v3.pop("time")
    assert time.causality == "independent" and time.valueReference == time_value_reference(model)
    assert list(v3) == [v.name for v in md2.modelVariables]
    mapped = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
    n_enum = 0
    for a in md2.modelVariables:
        b = v3[a.name]
        assert (b.valueReference, b.causality, b.variability, b.initial, b.description,
                b.unit) == (a.valueReference, a.causality, a.variability, a.initial,
                            a.description, a.unit)  # fmt: skip
        choices = parameter(a.name).choices if a.causality == "parameter" else None
        if choices is not None:
            n_enum += 1
            assert b.type == "Enumeration" and a.type == "Integer"
            assert [(i.name.replace("_", " "), int(i.value)) for i in b.declaredType.items] == [
                (m, c) for c, m in choices]
        else:
            assert b.type == mapped[a.type]
        if a.type in ("Real", "Integer"):
            assert (a.start is None) == (b.start is None)
            assert a.start is None or float(a.start) == float(b.start)
        else:
            assert a.start == b.start or (str(a.start).lower(), str(b.start).lower()) in (
                ("true", "true"), ("false", "false"), ("", ""))
    assert n_enum == sum(1 for v, c in variables_of(model)
                         if c == "parameter" and parameter(v.name).choices is not None)
    assert (n_enum > 0) == (model in ("CapturePointController", "PreviewController"))
    outputs = {v.name for v in md2.modelVariables if v.causality == "output"}
    assert {u.variable.name for u in md3.outputs} == outputs
    assert {u.variable.name for u in md3.initialUnknowns} == outputs
    assert {u.name: u.baseUnit for u in md3.unitDefinitions}.keys() == {
        u.name for u in md2.unitDefinitions}
    cs = md3.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert md3.guid != md2.guid  # other adapter, other sources: another build


# ---------------------------------------------------------------------------------- runs
def test_fmu3slave_and_simulate_fmu_equal_fmi2(fmi2_dir: Path, fmi3_dir: Path) -> None:
    """A single FMU through fmpy.simulate_fmu: FMI 3.0 gives the FMI 2.0 numbers."""
    starts = {"mode": 1, "step_adjustment": 1, "com_x": 0.01, "com_vx": 0.05}
    r2 = simulate_fmu(str(fmi2_dir / f"{CTRL}.fmu"), stop_time=1.5, output_interval=H,
                      start_values=starts)  # fmt: skip
    r3 = simulate_fmu(str(fmi3_dir / f"{CTRL}.fmu"), stop_time=1.5, output_interval=H,
                      start_values=starts)  # fmt: skip
    assert len(r3) == len(r2) > 1000
    for name in r2.dtype.names:
        np.testing.assert_array_equal(r3[name].astype(float), r2[name].astype(float), name)
    lip = {"com_vx0": 0.1, "zmp_lag": 0.05, "zmp_cmd_x": 0.02}
    r2 = simulate_fmu(str(fmi2_dir / f"{PLANT}.fmu"), stop_time=0.5, output_interval=H,
                      start_values=lip)  # fmt: skip
    r3 = simulate_fmu(str(fmi3_dir / f"{PLANT}.fmu"), stop_time=0.5, output_interval=H,
                      start_values=lip)  # fmt: skip
    for name in r2.dtype.names:
        np.testing.assert_array_equal(r3[name], r2[name], name)
    assert r3["com_x"][-1] != r3["com_x"][0]  # it moved


def _benchmark(directory: Path, controller: str, loop: str, plan: GaitPlan | None = None
               ) -> dict[str, np.ndarray]:  # fmt: skip
    """The benchmark system of fmu.cosim (the one `cpwalk cosim` runs) from `directory`."""
    plan = plan or default_gait()
    sim = build_system(controller, directory, plan=plan, plant=LipPlantParameters(zmp_lag=0.02))
    try:
        res = sim.run(plan.duration, loop=loop)  # type: ignore[arg-type]
    finally:
        sim.close()
    assert res.meta["loop"] == loop
    return res.columns


def _mixed_dir(tmp_path: Path, controller_dir: Path, plant_dir: Path, model: str) -> Path:
    d = tmp_path / "mixed"
    d.mkdir(exist_ok=True)
    shutil.copyfile(controller_dir / f"{model}.fmu", d / f"{model}.fmu")
    shutil.copyfile(plant_dir / f"{PLANT}.fmu", d / f"{PLANT}.fmu")
    return d


@pytest.mark.parametrize("controller", ["cps", "preview"])
def test_benchmark_fmi3_pair_equals_fmi2_pair(fmi2_dir: Path, fmi3_dir: Path, tmp_path: Path,
                                              controller: str) -> None:  # fmt: skip
    """The benchmark (5 steps, ZMP lag) with the project's master: FMI 3.0 pair, FMI 3.0
    controller + FMI 2.0 plant, in the Python and the compiled loop, each equal to the FMI 2.0
    pair bit for bit in every recorded column."""
    ref = _benchmark(fmi2_dir, controller, "compiled")
    model = PREVIEW if controller == "preview" else CTRL
    runs = {"fmi3/compiled": _benchmark(fmi3_dir, controller, "compiled"),
            "fmi3/python": _benchmark(fmi3_dir, controller, "python"),
            "mixed/compiled": _benchmark(_mixed_dir(tmp_path, fmi3_dir, fmi2_dir, model),
                                         controller, "compiled")}  # fmt: skip
    if controller == "cps":  # the mixed system in the Python loop too (and the other mix)
        runs["mixed/python"] = _benchmark(tmp_path / "mixed", controller, "python")
        other = tmp_path / "other"
        shutil.copytree(_mixed_dir(tmp_path, fmi2_dir, fmi3_dir, model), other)
        runs["mixed2/compiled"] = _benchmark(other, controller, "compiled")
    assert len(ref["time"]) == round(default_gait().duration / H) + 1
    assert np.ptp(ref["com_x"]) > 0.4  # it walked
    for label, cols in runs.items():
        assert list(cols) == list(ref)
        for name in ref:
            np.testing.assert_array_equal(cols[name], ref[name], f"{label}: {name}")


def test_pooled_fmi3_instances_reset_between_runs(fmi2_dir: Path, fmi3_dir: Path) -> None:
    """An InstancePool keeps FMI 3.0 instances (fmi3Reset between runs): a second run with
    other parameters, and a third with the first ones again, equal fresh runs bit for bit."""
    from fmu.master import InstancePool

    plan = default_gait()
    pool = InstancePool()
    try:
        runs = []
        for lag in (0.02, 0.05, 0.02):
            sim = build_system("cps", fmi3_dir, plan=plan, plant=LipPlantParameters(zmp_lag=lag),
                               pool=pool)  # fmt: skip
            runs.append(sim.run(2.0, loop="compiled").columns)
        assert len(pool) == 2
    finally:
        pool.close()
    for lag, got in zip((0.02, 0.05), runs, strict=False):
        sim = build_system("cps", fmi2_dir, plan=plan, plant=LipPlantParameters(zmp_lag=lag))
        try:
            ref = sim.run(2.0, loop="compiled").columns
        finally:
            sim.close()
        for name in ref:
            np.testing.assert_array_equal(got[name], ref[name], name)
    for name in runs[0]:
        np.testing.assert_array_equal(runs[2][name], runs[0][name], name)
    assert not np.array_equal(runs[1]["zmp_x"], runs[0]["zmp_x"])


def test_footstep_plan_string_parameter(fmi2_dir: Path, fmi3_dir: Path) -> None:
    """The String parameter `footsteps` (a turning plan as JSON): FMI 3.0 equals FMI 2.0 bit
    for bit; a malformed text is an fmi3Error naming the parameter."""
    plan = GaitPlan.from_footsteps(arc(1.0, 4))
    assert plan.footsteps
    ref = _benchmark(fmi2_dir, "cpt", "compiled", plan)
    got = _benchmark(fmi3_dir, "cpt", "compiled", plan)
    assert abs(ref["foot_left_yaw"]).max() > 0.1  # it turned
    for name in ref:
        np.testing.assert_array_equal(got[name], ref[name], name)
    s = Slave3(fmi3_dir / f"{CTRL}.fmu")
    try:
        s.fmu.enterInitializationMode(startTime=0.0)
        s.set(footsteps='{"steps": [')
        assert s.fmu.getString([s.var["footsteps"].valueReference]) == ['{"steps": [']
        with pytest.raises(FMICallException):
            s.fmu.exitInitializationMode()
        assert "footsteps" in s.errors()[-1]
    finally:
        s.free()


def test_state_roundtrip_and_serialization_continue_bit_for_bit(fmi3_dir: Path) -> None:
    """Get the state of both FMUs at 1.4 s, step on, set it back and step again; serialize,
    deserialize into fresh instances and step again: three continuations, equal bits."""
    c, p = Slave3(fmi3_dir / f"{CTRL}.fmu", "c"), Slave3(fmi3_dir / f"{PLANT}.fmu", "p")
    c2 = Slave3(fmi3_dir / f"{CTRL}.fmu", "c2", unzipdir=c.unzipdir)
    p2 = Slave3(fmi3_dir / f"{PLANT}.fmu", "p2", unzipdir=p.unzipdir)
    try:
        p.init(zmp_lag=0.03)
        c.set(**dict(zip(_CTRL_IN, p.get(*_CTRL_IN), strict=True)))
        c.init(mode=1, step_adjustment=2)
        _step_pair(c, p, 0, 1400)
        states = [s.fmu.getFMUState() for s in (c, p)]
        blobs = [s.fmu.serializeFMUState(st) for s, st in zip((c, p), states, strict=True)]
        first = _step_pair(c, p, 1400, 400)
        for s, st in zip((c, p), states, strict=True):
            s.fmu.setFMUState(st)
        again = _step_pair(c, p, 1400, 400)
        for s, blob in zip((c2, p2), blobs, strict=True):
            s.fmu.enterInitializationMode(startTime=0.0)  # any state: the blob overrides it
            st = s.fmu.deserializeFMUState(blob)
            s.fmu.setFMUState(st)
            s.fmu.freeFMUState(st)
        fresh = _step_pair(c2, p2, 1400, 400)
        np.testing.assert_array_equal(again, first)
        np.testing.assert_array_equal(fresh, first)
        assert np.ptp(first[:, _CTRL_OUT.index("step_index")]) >= 1  # a phase change inside
        for s, st in zip((c, p), states, strict=True):
            s.fmu.freeFMUState(st)
        # a corrupted blob is refused with a message, nothing changes
        bad = bytearray(blobs[0])
        bad[len(bad) // 2] ^= 0xFF
        with pytest.raises(FMICallException):
            c.fmu.deserializeFMUState(bytes(bad))
        assert "checksum mismatch" in c.errors()[-1]
        assert all(not s.errors() for s in (p, c2, p2))
    finally:
        for s in (c, p, c2, p2):
            s.free()


# ---------------------------------------------------------------------------------- errors
@pytest.mark.parametrize(("model", "name", "value"), [
    (CTRL, "max_step_length", 0.0),
    (CTRL, "com_height", math.nan),
    (CTRL, "step_adjustment", 7),
    (PREVIEW, "step_time", -0.8),
    (PLANT, "mass", math.nan),
], ids=lambda x: str(x))  # fmt: skip
def test_bad_parameter_is_fmi3_error_naming_it(fmi3_dir: Path, model: str, name: str,
                                              value: float) -> None:  # fmt: skip
    s = Slave3(fmi3_dir / f"{model}.fmu")
    try:
        s.fmu.enterInitializationMode(startTime=0.0)
        s.set(**{name: value})
        with pytest.raises(FMICallException) as exc:
            s.fmu.exitInitializationMode()
        assert exc.value.status == 3  # fmi3Error, not fatal
        assert f"invalid parameter: `{name}` must be" in s.errors()[-1]
        with pytest.raises(FMICallException):  # the instance stays refused, no crash
            s.fmu.doStep(0.0, H)
        assert "initialization failed" in s.errors()[-1]
    finally:
        s.free()


def test_calls_out_of_order_and_unsupported_are_errors(fmi3_dir: Path) -> None:
    s = Slave3(fmi3_dir / f"{PLANT}.fmu")
    try:
        cases = [
            (lambda: s.fmu.doStep(0.0, H), "fmi3DoStep is not allowed in state Instantiated"),
            (s.fmu.exitInitializationMode,
             "fmi3ExitInitializationMode is not allowed in state Instantiated"),
            (s.fmu.enterEventMode, "fmi3EnterEventMode is not supported: this FMU has no "
             "event mode"),
            (s.fmu.enterStepMode, "fmi3EnterStepMode is not supported"),
            (s.fmu.enterConfigurationMode, "no structural parameters"),
            (lambda: s.fmu.fmi3SetTime(s.fmu.component, 0.1), "co-simulation FMU only"),
            (lambda: s.fmu.getClock([0]), "no clocks"),
            (lambda: s.fmu.getFloat32([0]), "are not all Float32 variables"),
        ]  # fmt: skip
        for call, text in cases:
            with pytest.raises(FMICallException) as exc:
                call()
            assert exc.value.status == 3
            assert text in s.errors()[-1], (text, s.errors()[-1])
        s.init(com0_x=0.02)
        assert s.get("com_x", "zmp_x") == [0.02, 0.02]
        with pytest.raises(FMICallException):
            s.set(mass=60.0)  # a parameter after initialization
        assert "parameters are fixed" in s.errors()[-1]
        with pytest.raises(FMICallException):
            s.fmu.doStep(0.5, H)  # not the FMU's time
        assert "currentCommunicationPoint = 0.5 s but the FMU is at t = 0 s" in s.errors()[-1]
        with pytest.raises(FMICallException):
            s.fmu.enterInitializationMode(startTime=0.0)
        assert "not allowed in state StepMode" in s.errors()[-1]
        s.set(zmp_cmd_x=math.nan)
        with pytest.raises(FMICallException):
            s.fmu.doStep(0.0, H)
        assert "non-finite input at t = 0.0 s: zmp_cmd_x = nan" in s.errors()[-1]
        s.set(zmp_cmd_x=0.03)
        n_errors = len(s.errors())
        s.fmu.doStep(0.0, H)  # the refused calls changed nothing
        assert len(s.errors()) == n_errors
        assert s.fmu.getFloat64([time_value_reference(PLANT)]) == [H]  # the independent var
        assert s.get("zmp_x") == [0.03] and s.get("com_x")[0] < 0.02  # it stepped
        s.fmu.terminate()
        with pytest.raises(FMICallException):
            s.fmu.doStep(H, H)
        assert "not allowed in state Terminated" in s.errors()[-1]
    finally:
        s.free()


def test_model_exchange_and_scheduled_execution_refused(fmi3_dir: Path) -> None:
    """Both instantiate functions return NULL and log why; eventModeUsed is refused too."""
    md = read_model_description(str(fmi3_dir / f"{PLANT}.fmu"))
    unzip = extract(str(fmi3_dir / f"{PLANT}.fmu"))
    try:
        lib = ctypes.CDLL(str(Path(unzip) / "binaries" / "x86_64-linux" / f"{PLANT}.so"))
        log: list[str] = []
        cb = fmi3LogMessageCallback(lambda env, status, cat, msg: log.append(msg.decode()))
        fn = lib.fmi3InstantiateModelExchange
        fn.restype = ctypes.c_void_p
        assert fn(b"me", md.guid.encode(), b"", False, False, None, cb) is None
        assert "co-simulation FMU only" in log[-1]
        fn = lib.fmi3InstantiateScheduledExecution
        fn.restype = ctypes.c_void_p
        assert fn(b"se", md.guid.encode(), b"", False, False, None, cb, None, None,
                  None) is None  # fmt: skip
        assert "no scheduled execution" in log[-1]
        fn = lib.fmi3InstantiateCoSimulation
        fn.restype = ctypes.c_void_p
        assert fn(b"cs", md.guid.encode(), b"", False, False, True, False, None, 0, None, cb,
                  None) is None  # fmt: skip
        assert "eventModeUsed = true" in log[-1]
        assert fn(b"cs", b"{wrong}", b"", False, False, False, False, None, 0, None, cb,
                  None) is None  # fmt: skip
        assert "instantiationToken {wrong} does not match" in log[-1]
    finally:
        shutil.rmtree(unzip, ignore_errors=True)


def test_enumerations(fmi3_dir: Path) -> None:
    """Choice parameters are Enumerations: fmi3SetInt64/GetInt64 work, fmi3SetInt32 on them
    and values outside 32 bits are refused, and the value takes effect (CPT vs. CPS)."""
    s = Slave3(fmi3_dir / f"{CTRL}.fmu")
    try:
        vr = s.var["step_adjustment"].valueReference
        s.fmu.enterInitializationMode(startTime=0.0)
        s.fmu.setInt64([vr], [2])
        assert s.fmu.getInt64([vr]) == [2]
        with pytest.raises(FMICallException):
            s.fmu.setInt32([vr], [1])
        assert "setInt32 refused for ['step_adjustment']" in s.errors()[-1]
        with pytest.raises(FMICallException):
            s.fmu.setInt64([vr], [2**40])
        assert "outside the 32-bit range" in s.errors()[-1]
        assert s.fmu.getInt64([vr]) == [2]  # refused: unchanged
        n_steps = s.var["n_steps"]
        assert n_steps.type == "Int32"
        with pytest.raises(FMICallException):
            s.fmu.getInt64([n_steps.valueReference])
        s.fmu.exitInitializationMode()
    finally:
        s.free()
    dts = {}
    for mode in (0, 1):
        s = Slave3(fmi3_dir / f"{CTRL}.fmu")
        try:
            s.init(mode=mode)
            for k in range(1500):
                s.fmu.doStep(k * H, H)
            dts[mode] = s.get("dT_now")[0]
        finally:
            s.free()
    assert dts[0] == 0.05 and dts[1] != 0.05  # CPT constant dT, CPS its saw tooth


# ---------------------------------------------------------------------------------- sources
def test_build_description_and_recompile_from_sources(fmi3_dir: Path, tmp_path: Path) -> None:
    """sources/buildDescription.xml (schema-valid) lists exactly the files of the documented
    compile line; that line, run in sources/, rebuilds a binary giving the shipped numbers
    (LipPlant: the controller's line differs only in its model file, compiled the same)."""
    from xml.etree import ElementTree as ET

    for model in LIBC_MODELS:  # BipedPlant (links MuJoCo): tests/test_native_biped.py
        with zipfile.ZipFile(fmi3_dir / f"{model}.fmu") as zf:
            root = ET.fromstring(zf.read("sources/buildDescription.xml"))
            names = set(zf.namelist())
            build_txt = zf.read("sources/BUILD.txt").decode()
        files = [f.get("name") for f in root.iter("SourceFile")]
        cmd = compile_command(model, fmi_version=3)
        assert files == c_sources(model, 3) == cmd.split(f"{model}.so ")[1][:-4].split()
        assert all(f"sources/{f}" in names for f in files)
        assert root.find("BuildConfiguration").get("modelIdentifier") == model
        assert cmd in build_txt
        assert f"binaries/x86_64-linux/{model}.so" in names
    try:
        from lxml import etree
    except ImportError:  # pragma: no cover - lxml ships with fmpy
        pass
    else:
        xsd = Path(fmpy.__file__).parent / "schema" / "fmi3" / "fmi3BuildDescription.xsd"
        schema = etree.XMLSchema(etree.parse(str(xsd)))
        with zipfile.ZipFile(fmi3_dir / f"{PLANT}.fmu") as zf:
            doc = etree.fromstring(zf.read("sources/buildDescription.xml"))
        assert schema.validate(doc), schema.error_log
    d = tmp_path / "rebuilt"
    with zipfile.ZipFile(fmi3_dir / f"{PLANT}.fmu") as zf:
        zf.extractall(d)
    (d / "binaries" / "x86_64-linux" / f"{PLANT}.so").unlink()
    proc = subprocess.run(compile_command(PLANT, fmi_version=3), shell=True, cwd=d / "sources",
                          capture_output=True, text=True, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    results = []
    for path in (fmi3_dir / f"{PLANT}.fmu", d):
        s = Slave3(path, unzipdir=None if path.suffix == ".fmu" else str(d))
        try:
            s.init(com_vx0=0.2, zmp_lag=0.05)
            for k in range(300):
                s.fmu.doStep(k * H, H)
            results.append(s.get(*_PLANT_OUT))
        finally:
            s.free()
    assert results[0] == results[1] and results[0][0] != 0.0


def _fmi3_function_names() -> list[str]:
    header = (NATIVE_SOURCE_DIR / "fmi3" / "fmi3Functions.h").read_text()
    names = re.findall(r"^#define (fmi3[A-Z]\w+)\s+fmi3FullName", header, flags=re.MULTILINE)
    return sorted(set(names))


def test_every_fmi3_function_is_exported(fmi3_dir: Path, tmp_path: Path) -> None:
    """``nm -D``: every function of fmi3Functions.h is exported, and nothing else is."""
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm not installed")
    wanted = _fmi3_function_names()
    assert len(wanted) > 70 and "fmi3DoStep" in wanted and "fmi3InstantiateModelExchange" in wanted
    for model in NATIVE_MODELS:
        with zipfile.ZipFile(fmi3_dir / f"{model}.fmu") as zf:
            lib = Path(zf.extract(f"binaries/x86_64-linux/{model}.so", tmp_path / model))
        table = subprocess.run([nm, "-D", "--defined-only", str(lib)], capture_output=True,
                               text=True, check=True).stdout  # fmt: skip
        exported = sorted(line.split()[-1] for line in table.splitlines()
                          if " T " in line)  # fmt: skip
        assert exported == wanted, model
        readelf = shutil.which("readelf")
        if readelf is not None and model in LIBC_MODELS:  # Python-free: libc and libm only
            dyn = subprocess.run([readelf, "-d", str(lib)], capture_output=True, text=True,
                                 check=True).stdout  # fmt: skip
            needed = {line.split("[")[1].split("]")[0] for line in dyn.splitlines()
                      if "(NEEDED)" in line}  # fmt: skip
            assert needed <= {"libc.so.6", "libm.so.6"} and "libc.so.6" in needed, needed


def test_build_rejects_unknown_fmi_version(tmp_path: Path) -> None:
    for bad in (1, 4, True):
        with pytest.raises(InvalidParameterError, match="`fmi_version` must be 2 or 3"):
            build_native_fmus(tmp_path, fmi_version=bad)


# ---------------------------------------------------------------------------------- SSP, CLI
def test_cli_build_fmi3_writes_fmus_and_ssps_the_master_runs(
    fmi2_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`cpwalk build --native --fmi-version 3` writes native3/<Model>.fmu and the SSPs of the
    FMI 3.0 pairs; the master runs an SSP equal to the FMI 2.0 one bit for bit, and `cpwalk
    cosim --fmi-version 3` writes the CSV of the FMI 2.0 pair."""
    import csv

    from fmpy.ssp.ssd import read_ssd

    import fmu.build
    from fmu.ssp import run_ssp
    from fmu.systems import write_system_ssps
    from verification.cli import main

    monkeypatch.setattr(fmu.build, "build_fmus", lambda out: {})  # the pythonfmu FMUs: not here
    out = tmp_path / "fmus"
    assert main(["build", "--out", str(out), "--native", "--fmi-version", "3"]) == 0
    fmi3 = out / "native3"
    assert sorted(p.name for p in fmi3.glob("*.fmu")) == sorted(f"{m}.fmu" for m in NATIVE_MODELS)
    assert not (out / "native").exists()  # FMI 2.0 only when asked for
    ssps = {p.stem: p for p in fmi3.glob("*.ssp")}
    benchmark = {f"{c}_{p}" for c in ("cpt", "cps", "preview") for p in ("lip", "biped")}
    assert set(ssps) == benchmark | {"cpt_biped_push", "cps_biped_push"}
    ssd = read_ssd(str(ssps["cps_lip"]), validate=True)  # SSP 1.0 schema
    assert {e.name for e in ssd.system.elements} == {"controller", "plant"}
    with zipfile.ZipFile(ssps["cps_lip"]) as zf:
        text = zf.read("SystemStructure.ssd").decode()
    types = set(re.findall(r"<ssc:(\w+) */>", text))
    assert types == {"Real", "Integer", "Boolean"}  # FMI 3.0 types as SSP 1.0 types
    assert '<ssv:Integer value="1"' in text  # the Enumeration `mode` (CPS) by its code
    ref_ssp = {p.stem: p for p in write_system_ssps(
        tmp_path / "fmi2_ssp", {m: fmi2_dir / f"{m}.fmu" for m in NATIVE_MODELS})}
    for name in ("cps_lip", "preview_lip"):
        ref = run_ssp(ref_ssp[name], stop_time=2.0)
        got = run_ssp(ssps[name], stop_time=2.0)
        assert list(got.columns) == list(ref.columns) and len(ref.time) == 2001
        for col in ref.columns:
            np.testing.assert_array_equal(got.columns[col], ref.columns[col], f"{name}: {col}")
    from fmu.libcosim import run_ssp_libcosim

    with pytest.raises(InvalidParameterError, match="libcosim does not import"):
        run_ssp_libcosim(ssps["cps_lip"], 1.0, H, [("plant", "com_x")])
    assert main(["build", "--out", str(out), "--fmi-version", "3"]) == 2  # needs --native
    csvs = {}
    for version, fmu_dir in ((3, out), (2, fmi2_dir)):
        d = tmp_path / f"cosim{version}"
        assert main(["cosim", "--controller", "cps", "--fmi-version", str(version),
                     "--fmu-dir", str(fmu_dir), "--out", str(d), "--quiet"]) == 0  # fmt: skip
        (path,) = d.glob("*.csv")
        with path.open() as fh:
            csvs[version] = list(csv.reader(fh))
    assert len(csvs[3]) > 6000 and csvs[3] == csvs[2]
    # (`--plant biped --fmi-version 3` runs the native BipedPlant of native3/ since it exists;
    # its pairs are tested in tests/test_native_biped.py)


def test_c_host_without_python(fmi3_dir: Path, tmp_path: Path) -> None:
    """tests/c_host/cpw_host3.c, in an empty environment (no Python in the process): every
    fmi3Functions.h function resolves with dlsym, model exchange is refused, the FMU steps,
    and a serialized state restores a continuation bit for bit; the numbers are fmpy's."""
    host = tmp_path / "cpw_host3"
    cmd = ["cc", "-O2", "-std=c99", "-Wall", "-I", str(NATIVE_SOURCE_DIR / "fmi3"), "-o",
           str(host), str(Path(__file__).parent / "c_host" / "cpw_host3.c"), "-ldl"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    names = _fmi3_function_names()
    for model, out, setting, value in ((PLANT, "com_x", "com_vx0", 0.3),
                                       (CTRL, "cp_ref_x", "step_length", 0.12)):  # fmt: skip
        vr = {v.name: i for i, (v, _) in enumerate(variables_of(model))}
        with zipfile.ZipFile(fmi3_dir / f"{model}.fmu") as zf:
            lib = Path(zf.extract(f"binaries/x86_64-linux/{model}.so", tmp_path / model))
        token = read_model_description(str(fmi3_dir / f"{model}.fmu")).guid
        run = subprocess.run([str(host), str(lib), token, "1000", str(vr[out]), str(vr[setting]),
                              repr(value), *names], capture_output=True, text=True, env={},
                             check=False)  # fmt: skip
        assert run.returncode == 0, (run.stdout, run.stderr[-2000:])
        y = [float(x) for x in run.stdout.split()]
        s = Slave3(fmi3_dir / f"{model}.fmu")
        try:
            s.init(**{setting: value})
            for k in range(2000):
                s.fmu.doStep(k * H, H)
                if k == 999:
                    first = s.get(out)[0]
            assert [first, s.get(out)[0]] == y[:2] and y[1] == y[2] and y[0] != y[1]
        finally:
            s.free()
    bad = subprocess.run([str(host), str(lib), token, "1", "0", "0", "0", "fmi3DoStep",
                          "fmi3NoSuchFunction"], capture_output=True, text=True, env={},
                         check=False)  # fmt: skip
    assert bad.returncode == 2 and "missing fmi3NoSuchFunction" in bad.stdout


@pytest.mark.parametrize("loop", ["python", "compiled"])
def test_recorded_enumeration_parameter_in_both_loops(fmi3_dir: Path, loop: str) -> None:
    """A recorded choice parameter (an FMI 3.0 Enumeration) is read with fmi3GetInt64 in both
    loops of the master (the Python loop used to call fmi3GetInt32, which the FMU refuses)."""
    plan = default_gait()
    sim = build_system("cps", fmi3_dir, plan=plan, plant=LipPlantParameters())
    sim.record([("mode_rec", "controller", "mode"), ("adj", "controller", "step_adjustment")])
    try:
        res = sim.run(0.05, loop=loop)  # type: ignore[arg-type]
    finally:
        sim.close()
    assert res.meta["loop"] == loop
    assert np.all(res.columns["mode_rec"] == 1) and np.all(res.columns["adj"] == 0)


def test_model_structure_initial_unknowns_depend_on_all(fmi3_dir: Path) -> None:
    """<InitialUnknown>s carry no dependency list (they depend on all: in Initialization Mode
    the outputs follow the parameters, checked here), <Output>s have none on the inputs; the
    per-element dependency functions are refused (providesPerElementDependencies=false)."""
    import xml.etree.ElementTree as ET

    with zipfile.ZipFile(fmi3_dir / f"{PLANT}.fmu") as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    structure = root.find("ModelStructure")
    assert structure is not None
    initial = structure.findall("InitialUnknown")
    assert initial and all("dependencies" not in e.attrib for e in initial)
    assert all(e.get("dependencies") == "" for e in structure.findall("Output"))
    assert root.find("CoSimulation").get("providesPerElementDependencies") in (None, "false")
    s = Slave3(fmi3_dir / f"{PLANT}.fmu")
    try:
        s.fmu.enterInitializationMode(startTime=0.0)
        before = s.get("com_x")[0]
        s.set(com0_x=0.25)
        assert s.get("com_x")[0] == 0.25 != before  # an initial unknown follows a parameter
        lib = s.fmu.dll
        n = ctypes.c_size_t(99)
        fn = lib.fmi3GetNumberOfVariableDependencies
        fn.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.POINTER(ctypes.c_size_t)]
        fn.restype = ctypes.c_int
        assert fn(s.fmu.component, 0, ctypes.byref(n)) == 3
        assert "per-element dependencies" in s.errors()[-1]
    finally:
        s.free()


def test_null_arrays_are_errors_with_a_message(fmi3_dir: Path) -> None:
    """Get/set calls with nvr > 0 and a NULL array (Binary included, which crashed) return
    fmi3Error and log which array is NULL."""
    s = Slave3(fmi3_dir / f"{PLANT}.fmu")
    try:
        s.init()
        lib = s.fmu.dll
        for name, extra in (("fmi3GetFloat64", ()), ("fmi3SetInt32", ()),
                            ("fmi3GetBinary", (None,)), ("fmi3SetBinary", (None,)),
                            ("fmi3GetString", ())):  # fmt: skip
            fn = getattr(lib, name)
            fn.restype = ctypes.c_int
            n_log = len(s.log)
            if extra:  # (instance, vr, nvr, valueSizes, values, nValues)
                status = fn(s.fmu.component, None, ctypes.c_size_t(1), None, None,
                            ctypes.c_size_t(1))  # fmt: skip
            else:
                status = fn(s.fmu.component, None, ctypes.c_size_t(1), None, ctypes.c_size_t(1))
            assert status == 3, name
            assert len(s.log) > n_log and "is NULL with nvr = 1" in s.log[-1][1], name
    finally:
        s.free()


def test_state_refused_into_an_instance_with_other_strings(fmi3_dir: Path) -> None:
    """The state keeps a checksum of the String values: restored into an instance with another
    footstep plan it is refused with a message (not silently mixed with the other plan); with
    the same plan it restores."""
    text = GaitPlan.from_footsteps(arc(1.0, 4)).footsteps
    assert text
    a = Slave3(fmi3_dir / f"{CTRL}.fmu", "a")
    try:
        a.init()
        for k in range(10):
            a.fmu.doStep(k * H, H)
        state = a.fmu.getFMUState()
        a.fmu.reset()
        a.fmu.enterInitializationMode(startTime=0.0)
        a.set(footsteps=text)
        a.fmu.exitInitializationMode()
        with pytest.raises(FMICallException):
            a.fmu.setFMUState(state)
        assert "other String values" in a.errors()[-1]
        a.fmu.reset()
        a.init()
        a.fmu.setFMUState(state)  # the same (empty) footsteps: restored
        assert a.fmu.getFloat64([time_value_reference(CTRL)])[0] == pytest.approx(10 * H)
        a.fmu.freeFMUState(state)
    finally:
        a.free()


@pytest.mark.parametrize(("flag", "status", "reason"), [(1, 7, "terminate the simulation"),
                                                         (2, 8, "returned early")])
def test_do_step_stop_flags_end_the_run(flag: int, status: int, reason: str) -> None:
    """An OK fmi3DoStep with terminateSimulation or earlyReturn set is an FMUCallError naming
    the reason (this fixed-step master cannot continue from either)."""
    from types import SimpleNamespace

    from cpmodel.errors import FMUCallError
    from fmu.master import FMI3_STOP, RawFmiCalls

    raw = RawFmiCalls.__new__(RawFmiCalls)  # the stepping part only, on a stand-in FMU
    raw.fmi_version, raw.component, raw._step_name = 3, None, "fmi3DoStep"
    raw.inst = SimpleNamespace(name="ctrl", log=["[OK] stepped"], time=0.0)
    raw._flags = [ctypes.c_bool() for _ in range(3)]
    raw._out = ()

    def do_step(*args: object) -> int:
        raw._flags[flag].value = True
        return 0

    raw.do_step_fn = do_step
    with pytest.raises(FMUCallError, match=reason) as info:
        raw.do_step(0.5, H)
    assert info.value.status == status and status in FMI3_STOP
    assert info.value.time == 0.5


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_bad_step_sizes_and_times_are_fmi3_errors(fmi3_dir: Path, model: str) -> None:
    """fmi3DoStep with a zero, negative or non-finite step size, or a non-finite time, is
    refused with fmi3Error and a message naming the argument; the FMU then steps on."""
    s = Slave3(fmi3_dir / f"{model}.fmu")
    try:
        s.init()
        for t, h, what in ((0.0, 0.0, "communicationStepSize"), (0.0, -H, "communicationStepSize"),
                           (0.0, math.nan, "communicationStepSize"),
                           (math.inf, H, "currentCommunicationPoint")):  # fmt: skip
            with pytest.raises(FMICallException):
                s.fmu.doStep(t, h)
            assert what in s.errors()[-1] and "step refused" in s.errors()[-1]
        s.fmu.doStep(0.0, H)  # the refused calls changed nothing
        assert s.fmu.getFloat64([time_value_reference(model)])[0] == H
    finally:
        s.free()
