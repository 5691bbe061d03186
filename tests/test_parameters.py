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
    first = names.index("first_swing")
    assert names[first:first + 5] == ["first_swing", "cp_offset_forward", "cp_offset_inward",
                             "zmp_anchor_forward", "zmp_anchor_inward"]  # fmt: skip
    # then, in this order, appended: issue 15's footstep limits and `footsteps`, issue 10's
    # step adjustment, the signals appended after the parameters (the foot yaws), and
    # issue 10's biped part
    groups = [["max_step_length", "min_step_width", "max_step_width", "min_step_time",
               "max_step_time", "max_step_yaw", "footsteps"],
              ["step_adjustment", "adjust_weight_step", "adjust_weight_offset",
               "adjust_weight_time", "adjust_deadband", "adjust_lock_time"],
              ["foot_left_yaw", "foot_right_yaw"],
              # issue 10, the biped: the adjusted step's outputs, then its parameters
              ["next_foot_x", "next_foot_y", "step_duration", "adjust_zmp_margin",
               "adjust_max_foot_speed", "adjust_max_foot_accel",
               "adjust_max_time_rate", "adjust_retarget_bandwidth"],
              # issue 10, the biped: the touchdown closes the step timing
              ["contact_timing", "contact_early_window", "contact_max_delay", "contact_left",
               "contact_right"]]  # fmt: skip
    start = names.index("zmp_anchor_inward") + 1
    assert names[start:] == [n for g in groups for n in g]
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
        if model == PV:  # CP-controller settings the preview controller lacks (and drops
            # at their defaults: it adjusts no steps and keeps the plan's timing)
            names -= {"dT", "dT_min", *(p.name for p in parameters_of("GaitParameters")
                                        if p.name.startswith(("step_adjustment", "adjust_",
                                                              "contact_")))}  # fmt: skip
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
            if p.type == "String":  # read where the model parses it (cp_controller.c)
                continue
            assert f"VR_{p.name}]" in c, (model, p.name)


# ------------------------------------------------------------------------------ parity
def _just(x: float, direction: float) -> float:
    return float(np.nextafter(x, direction))


def _cases(model: str) -> list[tuple[str, Any]]:
    """(name, value) probes of every parameter of ``model`` at and around its bounds."""
    out: list[tuple[str, Any]] = []
    for p in parameters_of(model):
        if p.type == "String":  # `footsteps`: its refusals name the step, in every kind
            continue  # (tests/test_footstep_walks.py; the C parser's texts differ)
        if p.choices is not None:
            codes = [c for c, _ in p.choices]
            out += [(p.name, v) for v in (min(codes), max(codes), min(codes) - 1,
                                           max(codes) + 1)]  # fmt: skip
            continue
        r = p.range_of(model)
        if p.type == "Integer":
            # n_steps = 10^4 included: the largest allowed plan initializes in bounded time
            # (the plan states by a compiled mapaccum; ~0.5 s for the CP controller here)
            vals = [int(r.low), int(r.low) - 1, int(r.high) + 1, int(r.high)]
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


# ------------------------------------------------------------------------------ property test
#: Random parameter sets per model and the steps each accepted set is run (simulated time
#: capped at 0.2 s: the property is the consistency of the kinds, not the walk's end).
N_RANDOM_SETS = 12
RANDOM_STEPS = 200


def _random_set(model: str, rng: np.random.Generator) -> dict[str, Any]:
    """Every parameter of ``model`` at random inside its range: uniform over the whole range
    for one set in three (mostly plans the cross rules or the plan check refuse), else the
    default scaled by U(0.7, 1.3) and clipped to the range (mostly accepted)."""
    values: dict[str, Any] = {}
    wide = rng.uniform() < 1.0 / 3.0
    for p in parameters_of(model):
        if p.type == "String":  # the straight plan (footstep plans: test_footstep_walks.py)
            continue
        if p.choices is not None:
            values[p.name] = int(rng.choice([c for c, _ in p.choices]))
            continue
        r = p.range_of(model)
        lo = r.low if r.low_inclusive else _just(r.low, math.inf)
        hi = r.high if r.high_inclusive else _just(r.high, -math.inf)
        if p.type == "Integer":
            x = rng.integers(int(lo), int(hi) + 1) if wide else round(p.default * rng.uniform(
                0.7, 1.3))  # fmt: skip
            values[p.name] = int(min(max(x, math.ceil(lo)), math.floor(hi)))
            continue
        x = rng.uniform(lo, hi) if wide else p.default * rng.uniform(0.7, 1.3)
        values[p.name] = float(min(max(x, lo), hi))
    return values


def _run_set(path: Path, unzipdir: Path, values: dict[str, Any], steps: int
             ) -> tuple[int, list[str], np.ndarray | None]:  # fmt: skip
    """(status of exitInitializationMode, logged errors, outputs of ``steps`` doSteps with
    the inputs at their start values, None if refused)."""
    inst = _Instances(path, unzipdir)
    fmu = inst.fmu
    fmu.instantiate(callbacks=inst._cb, loggingOn=False)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for name, value in values.items():
            v = inst.var[name]
            if v.type == "Real":
                fmu.setReal([v.valueReference], [float(value)])
            else:
                fmu.setInteger([v.valueReference], [int(value)])
        try:
            fmu.exitInitializationMode()
        except FMICallException as exc:
            return int(exc.status), [m for st, m in inst.log if st >= 3], None
        outs = [v.valueReference for v in inst.md.modelVariables
                if v.causality == "output" and v.type == "Real"]  # fmt: skip
        rows = []
        for k in range(steps):
            fmu.doStep(k * 0.001, 0.001)
            rows.append(fmu.getReal(outs))
        return 0, [m for st, m in inst.log if st >= 3], np.array(rows)
    finally:
        fmu.fmi2FreeInstance(fmu.component)
        inst.close()


@pytest.mark.slow
@pytest.mark.parametrize("model", [CP, LIP])
def test_random_parameters_inside_the_ranges_agree_in_every_kind(
    model: str, parity_fmus: dict[tuple[str, str], Path], tmp_path: Path
) -> None:
    """Issue 13's property test: seeded random parameter sets inside the table's ranges are
    refused by the Python API, the pythonfmu and the native FMU alike (with the same message)
    or accepted by all three, and then both FMUs run the same 0.2 s (outputs equal to 1e-12 m:
    the same CasADi Functions, evaluated through a buffer and as generated C; measured
    <= 1e-15 m on the benchmark)."""
    if ("native", model) not in parity_fmus:
        pytest.skip("no native FMU (no C compiler)")
    rng = np.random.default_rng(20261217)
    accepted = refused = 0
    for i in range(N_RANDOM_SETS):
        values = _random_set(model, rng)
        expected = _python_outcome(model, values)
        runs = {kind: _run_set(parity_fmus[(kind, model)], tmp_path / f"{kind}_{i}", values,
                               RANDOM_STEPS)
                for kind in ("pythonfmu", "native")}  # fmt: skip
        for kind, (status, errors, _) in runs.items():
            if expected is None:
                assert status == 0 and not errors, (kind, values, errors)
            else:
                assert status == 3 and len(errors) == 1, (kind, values, status, errors)
                assert expected.split(" (phase")[0] in errors[0], (kind, errors, expected)
        if expected is None:
            accepted += 1
            py, nat = runs["pythonfmu"][2], runs["native"][2]
            assert py is not None and nat is not None
            np.testing.assert_allclose(py, nat, rtol=1e-12, atol=1e-12, err_msg=str(values))
        else:
            refused += 1
    # both branches exercised (seeded); the LipPlant's ranges have no cross rule that a set
    # inside them can break: every set is accepted (measured 12 of 12)
    assert accepted >= 2 and refused >= (2 if model == CP else 0)


def test_parity_probes_cover_every_fmu_parameter() -> None:
    for model in (CP, PV, LIP):
        probed = {n for n, _ in _cases(model)}
        # (String parameters: `footsteps`, probed in tests/test_footstep_walks.py)
        assert probed == {p.name for p in parameters_of(model) if p.type != "String"}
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
