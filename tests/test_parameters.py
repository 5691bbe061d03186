"""The one parameter table (cpmodel.parameters) and the parity of every implementation with it.

The parity test (issue 9): for every parameter of every FMU, values just inside and just
outside each bound of its range (or its choices), and NaN, +inf, -inf, are accepted or
rejected identically by the Python API (the in-process objects: GaitParameters + GaitPlan +
controller, LipPlantParameters + LipPlant), the pythonfmu FMU and the native FMU, and every
rejection is fmi2Error with a logged message naming the parameter, byte for byte the Python
message.
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Iterator
from ctypes import byref
from dataclasses import fields
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from fmpy import read_model_description  # noqa: E402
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
from fmpy.logging import addLoggerProxy  # noqa: E402

from cpmodel import controllers as _controllers  # noqa: E402
from cpmodel.codegen import have_compiler  # noqa: E402
from cpmodel.cp_control import ControlMode  # noqa: E402
from cpmodel.errors import CPWalkError, InvalidParameterError, InvalidPlanError  # noqa: E402
from cpmodel.gait import MAX_DT, GaitParameters, GaitPlan  # noqa: E402
from cpmodel.parameters import (  # noqa: E402
    DATACLASS_MODELS,
    FMU_MODELS,
    PARAMETERS,
    Parameter,
    check_parameter,
    check_parameters,
    dataclass_fields,
    dataclass_values,
    default_values,
    fmu_values,
    parameter,
    parameters_of,
)
from cpmodel.plant import MAX_ZMP_LAG, LipPlant, LipPlantParameters  # noqa: E402
from cpmodel.preview import compute_preview_gains  # noqa: E402
from cpmodel.simulation import simulate_cp, simulate_preview  # noqa: E402
from fmu.cosim import controller_parameters, run_cosim  # noqa: E402
from fmu.interface import UNITS, variables_of  # noqa: E402
from fmu.param_codegen import validation_sources  # noqa: E402

CP, PV, LIP = "CapturePointController", "PreviewController", "LipPlant"
#: pythonfmu slave of the preview controller: its pattern grid [s] is the horizon's low bound
PATTERN_DT = 0.005


# ------------------------------------------------------------------------------ the table
def test_table_units_models_and_defaults() -> None:
    for p in PARAMETERS:
        assert p.unit in UNITS, p.name
        assert p.models and all(m in FMU_MODELS + DATACLASS_MODELS for m in p.models)
        assert (p.range is None) != (p.choices is None) or p.type in ("Boolean", "String"), p.name
        check_parameter(p.name, p.default)  # every default is allowed
        for m in p.models:
            check_parameter(p.name, p.default, m if m in FMU_MODELS else None)
    # the dataclass field defaults are the table's
    for cls in (GaitParameters, LipPlantParameters):
        assert fmu_values(cls()) == default_values(cls.__name__)


def test_table_bounds_equal_the_model_constants() -> None:
    assert parameter("dT").range.high == MAX_DT
    assert parameter("dT_min").range.high == MAX_DT
    assert parameter("zmp_lag").range.high == MAX_ZMP_LAG
    assert parameter("preview_horizon").range.low == PATTERN_DT
    biped = pytest.importorskip("cpmodel.biped")
    r = parameter("com_height").range_of("BipedPlant")
    assert (r.low, r.high) == biped.COM_HEIGHT_RANGE
    assert parameter("foot_length").range_of("BipedPlant").low == biped.MODEL_FOOT_LENGTH
    assert parameter("foot_width").range_of("BipedPlant").low == biped.MODEL_FOOT_WIDTH


def test_interface_parameters_come_from_the_table() -> None:
    for model in FMU_MODELS:
        fmu = [(v.name, v.type, v.unit, v.start, v.description)
               for v, c in variables_of(model) if c == "parameter"]  # fmt: skip
        table = [(p.name, p.type, p.unit, p.default, p.description)
                 for p in parameters_of(model)]  # fmt: skip
        assert fmu == table
    # the new plan parameters are appended: existing value references unchanged
    names = [v.name for v, _ in variables_of(CP)]
    assert names[-11:-6] == ["first_swing", "cp_offset_forward", "cp_offset_inward",
                             "zmp_anchor_forward", "zmp_anchor_inward"]  # fmt: skip
    # issue 15: the footstep limits after them
    assert names[-6:] == ["max_step_length", "min_step_width", "max_step_width",
                          "min_step_time", "max_step_time", "max_step_yaw"]  # fmt: skip
    assert names.index("com_height") == 27 and names.index("eos_method") == 42  # as at e9e7fa2


@pytest.mark.parametrize(
    ("name", "value", "model", "message"),
    [
        ("dT", 50, None, "`dT` must be in (0, 10] s, got 50"),
        ("dT", 0.0, None, "`dT` must be in (0, 10] s, got 0.0"),
        ("com_height", math.nan, None, "`com_height` must be a finite real number, got nan"),
        ("com_height", 0.9, "BipedPlant", "`com_height` must be in [0.7, 0.86] m, got 0.9"),
        ("gravity", 1e300, None, "`gravity` must be in [0.1, 100] m/s^2, got 1e+300"),
        ("n_steps", 2.0, None, "`n_steps` must be an integer, got 2.0"),
        ("n_steps", True, None, "`n_steps` must be an integer, got True"),
        ("n_steps", 10001, None, "`n_steps` must be in [0, 10000], got 10001"),
        ("mode", 2, CP, "`mode` must be 0 (CPT) or 1 (CPS), got 2"),
        ("first_swing", 2, CP, "`first_swing` must be 0 (right) or 1 (left), got 2"),
        ("first_swing", "up", "GaitParameters",
         "`first_swing` must be 'right' or 'left', got 'up'"),
        ("eos_method", 1, "GaitParameters", "`eos_method` must be 'offset' or 'recursion', got 1"),
        ("step_length", 1.5, None, "`step_length` must be in (-1.5, 1.5) m, got 1.5"),
        ("mass", "x", None, "`mass` must be a finite real number, got 'x'"),
    ],
)
def test_check_parameter_messages(name: str, value: Any, model: str | None, message: str) -> None:
    with pytest.raises(InvalidParameterError) as info:
        check_parameter(name, value, model)
    assert str(info.value) == message
    assert info.value.name == name and info.value.value is value


def test_check_parameter_returns_typed_values() -> None:
    assert check_parameter("dT", 1) == 1.0 and type(check_parameter("dT", 1)) is float
    assert check_parameter("n_steps", np.int64(3)) == 3
    assert check_parameter("first_swing", "left", "GaitParameters") == "left"
    with pytest.raises(InvalidParameterError, match="`name` must be a parameter"):
        parameter("no_such")
    with pytest.raises(InvalidParameterError, match="`model` must be one of"):
        parameters_of("NoModel")


@pytest.mark.parametrize(
    ("values", "model", "error", "message"),
    [
        ({"step_width": 0.1}, CP, InvalidPlanError,
         "`step_width` must be > foot_width = 0.12 m, got 0.1 (the feet would overlap)"),
        ({"final_ds_time": 0.05}, "GaitParameters", InvalidPlanError,
         "`final_ds_time` must be > dT_min = 0.05 s, got 0.05 (CPS needs time to saturate dT)"),
        # the preview controller's plan keeps the default dT_min (it has no such parameter)
        ({"step_time": 0.04}, PV, InvalidPlanError, "`step_time` must be > dT_min = 0.05 s"),
        # omega = sqrt(100 / 0.2) = 22.36 1/s: 30 s would be e^670
        ({"gravity": 100.0, "com_height": 0.2, "step_time": 30.0}, CP, InvalidPlanError,
         "`step_time` must be <= 600 / omega = 26.8328 s, got 30.0 (omega = sqrt(gravity / "
         "com_height) = 22.3607 1/s; e^(omega t) must stay finite)"),
        ({"gravity": 100.0, "com_height": 0.2, "Ts": 30.0}, "LipPlantParameters",
         InvalidParameterError, "`Ts` must be <= 600 / omega = 26.8328 s, got 30.0"),
        ({"nope": 1.0}, LIP, InvalidParameterError, "`nope` must be a parameter of LipPlant"),
    ],
)
def test_check_parameters_cross_rules(values: dict[str, Any], model: str, error: type,
                                      message: str) -> None:  # fmt: skip
    with pytest.raises(error) as info:
        check_parameters(values, model)
    assert str(info.value).startswith(message)
    check_parameters({k: v for k, v in values.items() if k in ("gravity", "com_height")}, model)


def test_dataclasses_validate_through_the_table() -> None:
    with pytest.raises(InvalidParameterError, match=r"^`dT` must be in \(0, 10\] s, got 50$"):
        GaitParameters(dT=50)
    with pytest.raises(InvalidParameterError, match=r"^`cp_offset` must be a pair \(forward, "):
        GaitParameters(cp_offset=(0.1,))
    with pytest.raises(InvalidParameterError,
                       match=r"^`com_bias` must be in \[-0.5, 0.5\] m, got \(0.0, 0.6\)$"):
        LipPlantParameters(com_bias=(0.0, 0.6))
    with pytest.raises(InvalidParameterError, match=r"^`com_bias` must be a pair \(x, y\) in m"):
        LipPlantParameters(com_bias=(0.0,))
    gp = GaitParameters(first_swing="left", eos_method="recursion", zmp_anchor_offset=(0.01, 0))
    values = dataclass_values(gp)
    assert values["first_swing"] == "left" and values["zmp_anchor_forward"] == 0.01
    fmu = fmu_values(gp)
    assert fmu["first_swing"] == 1 and fmu["eos_method"] == 1
    assert GaitParameters(**dataclass_fields("GaitParameters", fmu)) == gp


def test_run_cosim_passes_the_whole_plan() -> None:
    gp = GaitParameters(first_swing="left", cp_offset=(0.02, -0.01), zmp_anchor_offset=(0.01, 0))
    for controller, model in (("cpt", CP), ("preview", PV)):
        out = controller_parameters(controller, gp)
        names = set(fmu_values(gp))
        if model == PV:
            names -= {"dT", "dT_min"}  # CP-controller settings the preview controller lacks
        assert names <= set(out)
        assert out["first_swing"] == 1 and out["cp_offset_forward"] == 0.02
        assert out["cp_offset_inward"] == -0.01 and out["zmp_anchor_forward"] == 0.01
    # every GaitParameters field reaches the CP controller FMU
    covered = {parameter(n).field_name for n in controller_parameters("cpt", gp)
               if n != "mode"}  # fmt: skip
    assert covered == {f.name for f in fields(GaitParameters)}


def test_generated_c_mentions_every_parameter_and_rule() -> None:
    for model in (CP, LIP, PV):
        c = validation_sources(model)["cpw_params.c"]
        for p in parameters_of(model):
            assert f"VR_{p.name}]" in c, (model, p.name)


# ------------------------------------------------------------------------------ parity
def _just(x: float, direction: float) -> float:
    return float(np.nextafter(x, direction))


def _cases(model: str) -> list[tuple[str, Any]]:
    """(name, value) probes of every parameter of ``model`` at and around its bounds."""
    out: list[tuple[str, Any]] = []
    for p in parameters_of(model):
        if p.choices is not None:
            codes = [c for c, _ in p.choices]
            out += [(p.name, v) for v in (min(codes), max(codes), min(codes) - 1,
                                           max(codes) + 1)]  # fmt: skip
            continue
        r = p.range_of(model)
        if p.type == "Integer":
            vals = [int(r.low), int(r.low) - 1, int(r.high) + 1]
            if p.name != "n_steps":
                vals.append(int(r.high))
            # n_steps = 10^4 is allowed, but today's plan takes ~30 s to build it in Python
            # (issue 13's bounded initialization is another item): not probed here
            out += [(p.name, v) for v in vals]
            continue
        lo_in = r.low if r.low_inclusive else _just(r.low, math.inf)
        lo_out = _just(r.low, -math.inf) if r.low_inclusive else r.low
        hi_in = r.high if r.high_inclusive else _just(r.high, -math.inf)
        hi_out = _just(r.high, math.inf) if r.high_inclusive else r.high
        out += [(p.name, v) for v in (lo_in, lo_out, hi_in, hi_out, math.nan, math.inf,
                                       -math.inf)]  # fmt: skip
    return out


def _python_outcome(model: str, values: dict[str, Any]) -> str | None:
    """The in-process API on the FMU's parameter values: None if accepted, else the message."""
    full = {**default_values(model), **values}
    try:
        check_parameters(full, model)
        if model == LIP:
            params = LipPlantParameters(
                com_height=full["com_height"], gravity=full["gravity"], zmp_lag=full["zmp_lag"],
                com_bias=(full["com_bias_x"], full["com_bias_y"]), mass=full["mass"],
            )  # fmt: skip
            LipPlant(params, (full["com0_x"], full["com0_y"]), (full["com_vx0"], full["com_vy0"]))
            return None
        gait = {n: v for n, v in full.items() if "GaitParameters" in parameter(n).models}
        plan = GaitPlan.from_parameters(
            GaitParameters(**dataclass_fields("GaitParameters", gait)))
        if model == CP:
            _controllers.CapturePointController(plan, full["mode"], dT=full["dT"],
                                                dT_min=full["dT_min"],
                                                cpt_reference=full["cpt_reference"])  # fmt: skip
        else:
            gains = compute_preview_gains(full["com_height"], full["gravity"], dt=PATTERN_DT,
                                          horizon=full["preview_horizon"])  # fmt: skip
            _controllers.PreviewController(plan, gains=gains)
    except CPWalkError as exc:
        return str(exc)
    return None


class _Instances:
    """Instances of one FMU (library loaded once), each initialized with one probe."""

    def __init__(self, path: Path, unzipdir: Path) -> None:
        with zipfile.ZipFile(path) as zf:
            zf.extractall(unzipdir)
        self.md = read_model_description(str(path))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(unzipdir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName="probe")  # fmt: skip
        self.log: list[tuple[int, str]] = []
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_free)
        addLoggerProxy(byref(cb))
        self._cb = cb

    def _logger(self, component, instance, status, category, message) -> None:  # type: ignore[no-untyped-def]
        self.log.append((int(status), message.decode()))

    def outcome(self, name: str, value: Any) -> tuple[int, list[str]]:
        """(status of exitInitializationMode, error messages logged) with ``name = value``."""
        self.log.clear()
        self.fmu.instantiate(callbacks=self._cb, loggingOn=False)
        try:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
            v = self.var[name]
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [float(value)])
            else:
                self.fmu.setInteger([v.valueReference], [int(value)])
            try:
                self.fmu.exitInitializationMode()
                status = 0
            except FMICallException as exc:
                status = int(exc.status)
        finally:
            self.fmu.fmi2FreeInstance(self.fmu.component)
        return status, [m for s, m in self.log if s >= 3]

    def close(self) -> None:
        self.fmu.freeLibrary()


@pytest.fixture(scope="session")
def parity_fmus(fmu_dir: Path, request: pytest.FixtureRequest) -> dict[tuple[str, str], Path]:
    """The FMUs of the parity test: (kind, model) -> path (the session's shared builds,
    tests/conftest.py; the native ones when a compiler is there)."""
    paths = {("pythonfmu", m): fmu_dir / f"{m}.fmu" for m in (CP, PV, LIP)}
    if have_compiler():
        native = request.getfixturevalue("native_fmu_dir")
        paths.update({("native", m): native / f"{m}.fmu" for m in (CP, LIP)})
    return paths


def _check_parity(kind: str, model: str, fmus: dict[tuple[str, str], Path],
                  tmp: Path) -> Iterator[str]:  # fmt: skip
    """Yield a description of every probe whose outcome differs from the Python API's."""
    if (kind, model) not in fmus:
        pytest.skip(f"no {kind} {model} FMU (no C compiler)")
    inst = _Instances(fmus[(kind, model)], tmp / f"{kind}_{model}")
    try:
        for name, value in _cases(model):
            expected = _python_outcome(model, {name: value})
            status, errors = inst.outcome(name, value)
            if expected is None:
                if status != 0 or errors:
                    yield f"{name} = {value!r}: Python accepts, FMU status {status} {errors}"
                continue
            if status != 3 or len(errors) != 1:
                yield f"{name} = {value!r}: Python rejects, FMU status {status} {errors}"
                continue
            msg = errors[0]
            # the infeasible-plan detail prints the plan's phase data (numpy in Python)
            if f"{model}: invalid parameter: {expected.split(' (phase')[0]}" not in msg:
                yield f"{name} = {value!r}: message {msg!r}, Python {expected!r}"
            if f"`{name}`" not in expected and name not in expected and "`params`" not in expected:
                yield f"{name} = {value!r}: the message does not name it: {expected!r}"
    finally:
        inst.close()


@pytest.mark.parametrize(
    ("kind", "model"),
    [
        ("pythonfmu", CP),
        ("pythonfmu", PV),
        ("pythonfmu", LIP),
        ("native", LIP),
        ("native", CP),
    ],
)
def test_parameter_parity(kind: str, model: str, parity_fmus: dict[tuple[str, str], Path],
                          tmp_path: Path) -> None:  # fmt: skip
    problems = list(_check_parity(kind, model, parity_fmus, tmp_path))
    assert not problems, "\n".join(problems)


def test_parity_probes_cover_every_fmu_parameter() -> None:
    for model in (CP, PV, LIP):
        probed = {n for n, _ in _cases(model)}
        assert probed == {p.name for p in parameters_of(model)}
        assert isinstance(parameters_of(model)[0], Parameter)


# ------------------------------------------------------------------------------ whole plan
#: Non-default plans: every plan field the FMUs lacked before (first swing, CP offsets,
#: anchor offsets) away from its default.
_PLANS = {
    "left_offset": GaitParameters(n_steps=2, first_swing="left", cp_offset=(0.02, 0.0)),
    "left_recursion": GaitParameters(n_steps=3, first_swing="left", eos_method="recursion",
                                     zmp_anchor_offset=(0.01, 0.005)),
}
#: FMU vs in-process: the same float64 equations (as tests/test_cosim_equivalence.py:
#: observed differences there are <= 2e-15); 1e-9 is issue 9's bound for the LIP paths.
_EQUIV_TOL = 1e-9


@pytest.mark.parametrize("plan_name", list(_PLANS))
@pytest.mark.parametrize(
    ("kind", "controller"),
    [
        ("pythonfmu", "cpt"),
        ("pythonfmu", "preview"),
        ("native", "cps"),
    ],
)
def test_run_cosim_walks_the_whole_plan(parity_fmus: dict[tuple[str, str], Path], kind: str,
                                        controller: str, plan_name: str) -> None:  # fmt: skip
    if (kind, CP) not in parity_fmus:
        pytest.skip(f"no {kind} FMUs")
    plan = GaitPlan.from_parameters(_PLANS[plan_name])
    plant = LipPlantParameters()
    fmu_dir = parity_fmus[(kind, CP if controller != "preview" else PV)].parent
    fmu = run_cosim(controller, fmu_dir, plan=plan, plant=plant)
    if controller == "preview":
        ref = simulate_preview(plan, plant=plant)
    else:
        mode = ControlMode.CPT if controller == "cpt" else ControlMode.CPS
        ref = simulate_cp(plan, mode, plant=plant)
    for name in ("com_x", "com_y", "zmp_cmd_x", "zmp_cmd_y", "foot_left_x", "foot_left_y",
                 "foot_right_x", "foot_right_y"):  # fmt: skip
        np.testing.assert_allclose(fmu[name], ref[name], rtol=0, atol=_EQUIV_TOL, err_msg=name)
    np.testing.assert_array_equal(fmu["support"], ref["support"])
    # the left foot swings first: it leaves its start before the right one does
    moved_l = np.flatnonzero(np.abs(fmu["foot_left_x"] - fmu["foot_left_x"][0]) > 1e-6)
    moved_r = np.flatnonzero(np.abs(fmu["foot_right_x"] - fmu["foot_right_x"][0]) > 1e-6)
    assert moved_l[0] < moved_r[0]


# ------------------------------------------------------------------------------ XML
def test_one_model_description_writer(parity_fmus: dict[tuple[str, str], Path]) -> None:
    """Both kinds of FMU carry the same variables, units, bounds and structure."""
    def part(path: Path, tag: str) -> list[tuple[str, dict[str, str]]]:
        with zipfile.ZipFile(path) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
        return [(e.tag, dict(e.attrib)) for e in root.find(tag).iter()]

    for model in (CP, LIP):
        if ("native", model) not in parity_fmus:
            pytest.skip("no native FMUs")
        py, nat = parity_fmus[("pythonfmu", model)], parity_fmus[("native", model)]
        for tag in ("ModelVariables", "ModelStructure", "UnitDefinitions"):
            assert part(py, tag) == part(nat, tag), (model, tag)
    bounds = {a["name"]: b for (_, a), (_, b) in
              zip(part(parity_fmus[("pythonfmu", LIP)], "ModelVariables")[1::2],
                  part(parity_fmus[("pythonfmu", LIP)], "ModelVariables")[2::2],
                  strict=True)}  # fmt: skip
    assert bounds["zmp_lag"] == {"unit": "s", "start": "0.0", "min": "0.0", "max": "1.0"}
    assert bounds["com_height"] == {"unit": "m", "start": "0.8", "max": "5.0"}  # (0.1, 5]
