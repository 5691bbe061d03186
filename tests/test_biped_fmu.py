"""The ``BipedPlant`` FMU (pythonfmu) through fmpy, against the in-process MuJoCo biped.

Second computations: :class:`cpmodel.biped.BipedPlant` stepped in process with the same
parameters and inputs, hand-written in-process loops of it with
:class:`~cpmodel.controllers.CapturePointController` in the DESIGN.md macro-step ordering, and
:func:`cpmodel.biped.simulate_biped` for the whole benchmark. The FMU runs the same code on
the same inputs in the same order, so it must reproduce them bitwise (measured: 0 m apart in
every plant output over the 6.8 s benchmark); the issue's bound of 1e-9 m is asserted where
the in-process recording takes a column from another source (``simulate_biped`` records the
plan's foot positions, the co-simulation the controller's outputs: 2e-16 m apart). FMI
properties (validation, units, start values, outputs at t = 0, state rollback, several
instances, reset) and error handling (invalid parameters, non-finite inputs, a fall) are
checked on the FMU built once per session.
"""

from __future__ import annotations

import itertools
import math
import shutil
from ctypes import byref
from pathlib import Path
from typing import Any

import numpy as np
import pytest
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
from fmpy.validation import validate_fmu as fmpy_validate_fmu

from cpmodel.biped import (
    BIPED_INPUT_NAMES,
    BipedInputs,
    BipedParameters,
    BipedPlant,
    simulate_biped,
)
from cpmodel.controllers import CapturePointController
from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError, SimulationError
from cpmodel.gait import default_gait
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import CSV_COLUMNS
from fmu.build import validate_fmu
from fmu.cosim import build_system, plant_parameters, run_cosim
from fmu.interface import UNITS, variables_of
from verification.biped.landing import landing_errors
from verification.metrics import compute_metrics

pytestmark = [pytest.mark.fmu, pytest.mark.mujoco]

H = 0.001  # communication step = control period [s]
FMI_ERROR = 3
PLANT_OUT = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y",
             "torso_tilt")  # fmt: skip
CTRL_IN = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
CMD_REAL = ("zmp_cmd_x", "zmp_cmd_y", "foot_left_x", "foot_left_y", "foot_left_z",
            "foot_right_x", "foot_right_y", "foot_right_z")  # fmt: skip
STANCE = {"foot_left_x": 0.0, "foot_left_y": 0.10, "foot_left_z": 0.0,
          "foot_right_x": 0.0, "foot_right_y": -0.10, "foot_right_z": 0.0}  # fmt: skip


# ------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="session")
def unzipped(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("unzipped_biped")
    return {m: Path(extract(str(fmu_dir / f"{m}.fmu"), unzipdir=str(out / m)))
            for m in ("BipedPlant", "CapturePointController")}  # fmt: skip


# fmpy's logger proxy (it formats the variadic message) keeps ONE Python logger per process,
# the last one registered: so one module-level logger that files each message under the
# instance name the FMU passes (a logger per instance would receive every instance's messages)
_LOGS: dict[str, list[tuple[int, str]]] = {}
_NAMES = itertools.count()


def _log_message(env: Any, inst: bytes, status: int, category: Any, message: bytes) -> None:
    _LOGS.setdefault(inst.decode(), []).append((status, message.decode("utf-8", "replace")))


_LOGGER = fmi2CallbackLoggerTYPE(_log_message)


class Slave:
    """One FMU instance through fmpy's FMU2Slave, with its log captured."""

    def __init__(self, directory: Path, model: str) -> None:
        md = read_model_description(str(directory))
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        name = f"{model}_{next(_NAMES)}"
        self.log: list[tuple[int, str]] = []
        _LOGS[name] = self.log

        cb = fmi2CallbackFunctions()
        cb.logger = _LOGGER
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))
        self._callbacks = cb  # keep alive
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(directory), modelIdentifier=model,
                             instanceName=name)  # fmt: skip
        self.fmu.instantiate(callbacks=cb, loggingOn=True)
        self.freed = False

    def set(self, **values: float) -> None:
        for name, value in values.items():
            kind = self.type[name]
            if kind == "Real":
                self.fmu.setReal([self.vr[name]], [value])
            elif kind == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setBoolean([self.vr[name]], [bool(value)])

    def real(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def fallen(self) -> bool:
        return bool(self.fmu.getBoolean([self.vr["fallen"]])[0])

    def init(self, **params: float) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**params)
        self.fmu.exitInitializationMode()

    def outputs(self) -> list[float]:
        return [*self.real(*PLANT_OUT), float(self.fallen())]

    def free(self) -> None:
        if not self.freed:
            self.fmu.freeInstance()
            self.freed = True

    def errors(self) -> str:
        return " | ".join(m for s, m in self.log if s >= FMI_ERROR)


def status_of(call: Any, *args: Any, **kwargs: Any) -> int:
    """FMI status of a call (0 = OK; fmpy raises for status > fmi2Warning)."""
    try:
        call(*args, **kwargs)
    except FMICallException as exc:
        return exc.status
    return 0


@pytest.fixture
def slaves(unzipped: dict[str, Path]) -> Any:
    """Factory of Slave instances, all freed at teardown."""
    made: list[Slave] = []

    def make(model: str = "BipedPlant") -> Slave:
        s = Slave(unzipped[model], model)
        made.append(s)
        return s

    yield make
    for s in made:
        s.free()


# ------------------------------------------------------------------------------ loops
def fmu_loop(ctrl: Slave, plant: Slave, k0: int, n: int) -> np.ndarray:
    """DESIGN.md macro steps k0 .. k0+n-1 through the FMI calls; rows of plant outputs
    (PLANT_OUT, fallen) at t_k followed by the commands."""
    c, p = ctrl.fmu, plant.fmu
    p_out = [plant.vr[v] for v in PLANT_OUT]
    c_in = [ctrl.vr[v] for v in CTRL_IN]
    c_out = [ctrl.vr[v] for v in CMD_REAL]
    p_in = [plant.vr[v] for v in CMD_REAL]
    rows = np.empty((n, len(PLANT_OUT) + 1 + len(CMD_REAL)))
    for j in range(n):
        t = (k0 + j) * H
        y = p.getReal(p_out)
        c.setReal(c_in, y[:6])
        c.doStep(t, H)
        u = c.getReal(c_out)
        p.setReal(p_in, u)
        p.setInteger([plant.vr["support"]], c.getInteger([ctrl.vr["support"]]))
        rows[j] = [*y, float(p.getBoolean([plant.vr["fallen"]])[0]), *u]
        p.doStep(t, H)
    return rows


def inprocess_loop(ctrl: CapturePointController, plant: BipedPlant, n: int) -> np.ndarray:
    """The same macro steps with the cpmodel objects (same ordering, no FMI)."""
    rows = np.empty((n, len(PLANT_OUT) + 1 + len(CMD_REAL)))
    for k in range(n):
        y = plant.outputs()
        o = ctrl.step(k * H, y.com, y.com_vel)
        tilt = plant.torso_tilt()
        rows[k] = [*y.com, *y.com_vel, *y.zmp, *y.cp, tilt, float(y.fallen), *o.zmp_cmd,
                   *o.foot_left, *o.foot_right]  # fmt: skip
        plant.step(H, BipedInputs(o.zmp_cmd, o.foot_left, o.foot_right, o.support))
    return rows


def pair(slaves: Any, mode: int = 0, **plant_params: float) -> tuple[Slave, Slave]:
    c, p = slaves("CapturePointController"), slaves("BipedPlant")
    p.init(**plant_params)
    c.init(mode=mode)
    return c, p


# ------------------------------------------------------------------------------ the FMU file
def test_validation_is_clean(fmu_dir: Path) -> None:
    path = fmu_dir / "BipedPlant.fmu"
    assert fmpy_validate_fmu(str(path)) == []
    # cpwalk's checks incl. the smoke test (initialize, step, com_height = -1 -> fmi2Error)
    assert validate_fmu(path, "BipedPlant") == []


def test_units_descriptions_and_causalities(fmu_dir: Path) -> None:
    md = read_model_description(str(fmu_dir / "BipedPlant.fmu"))
    expected = variables_of("BipedPlant")
    assert [v.name for v in md.modelVariables] == [var.name for var, _ in expected]
    units = {u.name: u for u in md.unitDefinitions}
    for v, (var, causality) in zip(md.modelVariables, expected, strict=True):
        assert v.causality == causality and v.type == var.type, v.name
        assert v.description == var.description and v.description, v.name
        if v.type == "Real":
            assert v.unit == var.unit and v.unit in units, v.name
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["torso_tilt"].unit == "rad" and by_name["torso_tilt"].causality == "output"
    assert by_name["fallen"].type == "Boolean" and by_name["fallen"].causality == "output"
    assert by_name["support"].type == "Integer" and by_name["support"].causality == "input"
    assert by_name["push_force_x"].unit == "N" and UNITS["N"] == {"kg": 1, "m": 1, "s": -2}
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    assert params == {"com_height", "gravity", "step_width", "foot_length", "foot_width",
                      "com_bias_x", "com_bias_y", "stabilizer", "torque_control"}  # fmt: skip
    assert by_name["stabilizer"].type == "Boolean" and by_name["stabilizer"].start == "true"
    assert by_name["torque_control"].type == "Boolean"
    assert by_name["torque_control"].start == "false"
    # the foot inputs start at the default stance (feet at y = +-step_width / 2)
    assert [float(by_name[n].start) for n in STANCE] == list(STANCE.values())
    assert float(md.defaultExperiment.stepSize) == H


# ------------------------------------------------------------------------------ initialization
def test_outputs_valid_right_after_initialization(slaves: Any) -> None:
    p = slaves()
    p.init()
    ref = BipedPlant(BipedParameters())
    y = ref.outputs()
    # the same settling code in and out of the FMU: identical outputs
    assert p.real("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y") == \
        [*y.com, *y.com_vel, *y.zmp, *y.cp]  # fmt: skip
    assert not p.fallen()
    # at rest, the estimated COM above the origin, ZMP at the origin (the settling corrects
    # the estimate to 1e-9 m; 1e-6 m / 1e-6 m/s leave three orders of magnitude)
    com_x, com_y, vx, vy, zx, zy, tilt = p.real("com_x", "com_y", "com_vx", "com_vy", "zmp_x",
                                                "zmp_y", "torso_tilt")  # fmt: skip
    assert max(abs(com_x), abs(com_y), abs(zx), abs(zy)) < 1e-6
    assert max(abs(vx), abs(vy)) < 1e-6
    assert 0.0 <= tilt < math.radians(0.1)
    # and the true COM (simulator) 0.80 m above the ground projection (0, 0): the soles sink
    # 0.2 mm into the floor, so 1 mm
    truth = ref.truth()
    np.testing.assert_allclose(truth.com, [0.0, 0.0, 0.80], rtol=0, atol=1e-3)


def test_outputs_in_initialization_mode_are_computed(slaves: Any) -> None:
    """Read in Initialization Mode (InitialUnknowns, as libcosim does), the outputs are those
    of the settled plant with the parameters set so far; the run after it equals the run of an
    instance whose outputs were not read early (the settled plant is reset, not rebuilt)."""
    early, plain = slaves(), slaves()
    early.fmu.setupExperiment(startTime=0.0)
    early.fmu.enterInitializationMode()
    early.set(com_bias_x=0.01)
    in_init = early.real(*PLANT_OUT)
    early.set(zmp_cmd_x=0.01)  # an input change in Initialization Mode: outputs unchanged
    assert early.real(*PLANT_OUT) == in_init
    early.fmu.exitInitializationMode()
    assert early.real(*PLANT_OUT) == in_init
    y = BipedPlant(BipedParameters(com_bias=(0.01, 0.0))).outputs()
    assert in_init[:8] == [*y.com, *y.com_vel, *y.zmp, *y.cp]
    plain.init(com_bias_x=0.01)
    plain.set(zmp_cmd_x=0.01)
    for k in range(100):
        for s in (early, plain):
            s.fmu.doStep(k * H, H)
    assert early.outputs() == plain.outputs()


def test_com_bias_start_value_shifts_only_the_com_output(slaves: Any) -> None:
    base, biased = slaves(), slaves()
    base.init()
    biased.init(com_bias_x=0.01, com_bias_y=-0.02)
    names = ("com_x", "com_y", "cp_x", "cp_y")
    for k0 in (0, 50):  # at t = 0 and after 50 ms of standing with the same inputs
        b, d = np.array(base.real(*names)), np.array(biased.real(*names))
        # (x + bias) - x in floating point: within 1 ulp of 0.02 m (3.5e-18 m)
        np.testing.assert_allclose(d - b, [0.01, -0.02, 0.01, -0.02], rtol=0, atol=1e-17)
        # a pure output error: the dynamics (velocity, ZMP) are identical
        assert base.real("com_vx", "com_vy", "zmp_x", "zmp_y") == \
            biased.real("com_vx", "com_vy", "zmp_x", "zmp_y")  # fmt: skip
        for s in (base, biased):
            for k in range(k0, k0 + 50):
                s.fmu.doStep(k * H, H)


@pytest.mark.parametrize(
    "params",
    [{"com_height": 0.78, "gravity": 9.7}, {"step_width": 0.24}],
    ids=["com_height-gravity", "step_width"],
)
def test_parameters_are_honoured(slaves: Any, params: dict[str, float]) -> None:
    """Standing 0.2 s with a ZMP command off the centre equals the in-process plant built with
    the same parameters (identical code, identical inputs: bitwise)."""
    half = 0.5 * params.get("step_width", 0.20)
    feet = {**STANCE, "foot_left_y": half, "foot_right_y": -half}
    p = slaves()
    p.init(**params)
    ref = BipedPlant(BipedParameters(
        com_height=params.get("com_height", 0.80), gravity=params.get("gravity", 9.81),
        stance_width=2 * half))  # fmt: skip
    default = BipedPlant(BipedParameters())
    inputs = {**feet, "zmp_cmd_x": 0.01, "zmp_cmd_y": 0.005}
    p.set(**inputs)
    for k in range(200):
        p.fmu.doStep(k * H, H)
        y = ref.step(H, BipedInputs.from_mapping({**inputs, "support": 0}))
        default.step(H, BipedInputs.from_mapping({**inputs, "support": 0}))
    got = p.real("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y")
    assert got == [*y.com, *y.com_vel, *y.zmp, *y.cp]
    # ... and the parameters made a difference (vs. the default plant, same inputs)
    yd = default.outputs()
    assert np.max(np.abs(np.array(got) - [*yd.com, *yd.com_vel, *yd.zmp, *yd.cp])) > 1e-6


# ------------------------------------------------------------------------------ FMU state
@pytest.mark.parametrize("serialize", [False, True], ids=["state", "serialized"])
def test_state_rollback_reproduces_the_run_bitwise(slaves: Any, serialize: bool) -> None:
    """Save both FMUs in single support of step 1 (t = 1.0 s), run 0.3 s of the swing, roll
    back, run again: identical (tolerance 0)."""
    c, p = pair(slaves)
    k0, n = 1000, 300
    fmu_loop(c, p, 0, k0)
    states = [s.fmu.getFMUState() for s in (c, p)]
    if serialize:
        blobs = [s.fmu.serializeFMUState(st) for s, st in zip((c, p), states, strict=True)]
        for s, st in zip((c, p), states, strict=True):
            s.fmu.freeFMUState(st)
        states = [s.fmu.deSerializeFMUstate(b) for s, b in zip((c, p), blobs, strict=True)]
    first = fmu_loop(c, p, k0, n)
    for s, st in zip((c, p), states, strict=True):
        s.fmu.setFMUState(st)
    second = fmu_loop(c, p, k0, n)
    for s, st in zip((c, p), states, strict=True):
        s.fmu.freeFMUState(st)
    np.testing.assert_array_equal(first, second)
    # the swing really moved (the state is not trivially constant) and nothing failed
    assert np.ptp(first[:, PLANT_OUT.index("com_x")]) > 0.01
    assert not c.errors() and not p.errors()


def test_state_restores_into_another_instance(slaves: Any) -> None:
    """A serialized state (biased plant, mid-walk) restored into a fresh instance built with
    other parameters continues the original run bitwise (parameters come with the state)."""
    c, p = pair(slaves, com_bias_x=0.01)
    fmu_loop(c, p, 0, 900)
    blob = p.fmu.serializeFMUState(st := p.fmu.getFMUState())
    p.fmu.freeFMUState(st)
    cstate = c.fmu.getFMUState()
    ref = fmu_loop(c, p, 900, 200)
    c.fmu.setFMUState(cstate)
    c.fmu.freeFMUState(cstate)
    other = slaves()
    other.init(com_height=0.78)
    st = other.fmu.deSerializeFMUstate(blob)
    other.fmu.setFMUState(st)
    other.fmu.freeFMUState(st)
    got = fmu_loop(c, other, 900, 200)
    np.testing.assert_array_equal(ref, got)
    assert not other.errors()


# ------------------------------------------------------------------------------ instances
def test_several_instances_interleaved_equal_separate_runs(slaves: Any) -> None:
    """CPT/unbiased and CPS/biased pairs stepped interleaved in chunks of 50 periods; each
    equals its own in-process run (same code and ordering: bitwise)."""
    plan = default_gait()
    configs = {"cpt": (0, {}), "cps": (1, {"com_bias_x": 0.005})}
    pairs = {k: pair(slaves, mode, **pp) for k, (mode, pp) in configs.items()}
    n, chunk = 600, 50
    runs: dict[str, list[np.ndarray]] = {k: [] for k in pairs}
    for k0 in range(0, n, chunk):
        for key, (c, p) in pairs.items():
            runs[key].append(fmu_loop(c, p, k0, chunk))
    joined = {k: np.concatenate(v) for k, v in runs.items()}
    for key, (mode, pp) in configs.items():
        ref = inprocess_loop(
            CapturePointController(plan, ControlMode(mode)),
            BipedPlant(BipedParameters(com_bias=(pp.get("com_bias_x", 0.0), 0.0))), n)
        np.testing.assert_array_equal(joined[key], ref)
    # the runs differ (no shared state between the instances)
    assert np.max(np.abs(joined["cps"] - joined["cpt"])) > 1e-3


def test_reset_gives_a_fresh_instance(slaves: Any) -> None:
    c, p = pair(slaves)
    fmu_loop(c, p, 0, 400)
    fresh = fmu_loop(*pair(slaves, com_bias_y=0.01), 0, 200)
    for s in (c, p):
        s.fmu.reset()
    p.init(com_bias_y=0.01)
    c.init()
    np.testing.assert_array_equal(fmu_loop(c, p, 0, 200), fresh)


# ------------------------------------------------------------------------------ errors
INVALID_PARAMETERS = [
    ("com_height", 0.90),  # above the reachable 0.86 m (straight legs: 0.882 m)
    ("com_height", 0.60),
    ("gravity", 0.0),
    ("foot_length", 0.25),  # the model's sole is 0.22 m
    ("foot_width", 0.10),
    ("com_bias_x", float("nan")),
    ("com_bias_y", 0.6),
    ("step_width", 0.5),
]


@pytest.mark.parametrize(("name", "value"), INVALID_PARAMETERS,
                         ids=[f"{n}={v}" for n, v in INVALID_PARAMETERS])  # fmt: skip
def test_invalid_parameter_gives_fmi2error(slaves: Any, name: str, value: float) -> None:
    s = slaves()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(**{name: value})
    assert status_of(s.fmu.exitInitializationMode) == FMI_ERROR
    assert f"`{name}`" in s.errors() and "invalid parameter" in s.errors()
    assert status_of(s.fmu.doStep, 0.0, H) == FMI_ERROR  # refuses to step
    assert all(math.isfinite(x) for x in s.real(*PLANT_OUT))


NONFINITE_INPUTS = [
    ("zmp_cmd_x", float("nan")),
    ("foot_left_z", float("inf")),
    ("foot_right_x", float("-inf")),
    ("push_force_y", float("nan")),
]


@pytest.mark.parametrize(("name", "value"), NONFINITE_INPUTS,
                         ids=[f"{n}={v}" for n, v in NONFINITE_INPUTS])  # fmt: skip
def test_nonfinite_input_is_refused(slaves: Any, name: str, value: float) -> None:
    s = slaves()
    s.init()
    assert status_of(s.fmu.doStep, 0.0, H) == 0
    before = s.outputs()
    s.set(**{name: value})
    assert status_of(s.fmu.doStep, H, H) == FMI_ERROR
    assert f"{name} = {value!r}" in s.errors() and "non-finite input" in s.errors()
    after = s.outputs()
    assert after == before and all(math.isfinite(x) for x in after)  # no NaN emitted
    s.set(**{name: STANCE.get(name, 0.0)})
    assert status_of(s.fmu.doStep, H, H) == 0  # the refused step changed nothing


@pytest.mark.parametrize(
    ("inputs", "h", "message"),
    [
        ({"support": 3}, H, "`support` must be 0 (double), 1 (left) or 2 (right), got 3"),
        ({"push_force_x": 2e4}, H, "`push_force_x` must be within +-10000 N"),
        ({}, 0.0015, "positive multiple of the control period 0.001 s, got 0.0015"),
        ({}, -H, "communicationStepSize must be finite and > 0 s, got -0.001"),
    ],
    ids=["support", "push", "h-fraction", "h-negative"],
)
def test_bad_inputs_and_step_sizes_are_refused(slaves: Any, inputs: dict[str, float], h: float,
                                               message: str) -> None:  # fmt: skip
    s = slaves()
    s.init()
    before = s.outputs()
    s.set(**inputs)
    assert status_of(s.fmu.doStep, 0.0, h) == FMI_ERROR
    assert message in s.errors()
    assert s.outputs() == before


def test_step_at_the_wrong_time_and_multiple_periods(slaves: Any) -> None:
    """doStep must start at the plant's time; h = 2 ms equals two 1 ms steps (bitwise)."""
    a, b = slaves(), slaves()
    a.init()
    b.init()
    assert status_of(a.fmu.doStep, 0.5, H) == FMI_ERROR
    assert "currentCommunicationPoint = 0.5 s but the FMU is at t = 0 s" in a.errors()
    assert not b.errors()
    for s in (a, b):
        s.set(zmp_cmd_x=0.01)
    for k in range(0, 100, 2):
        a.fmu.doStep(k * H, 2 * H)
        b.fmu.doStep(k * H, H)
        b.fmu.doStep((k + 1) * H, H)
    assert a.outputs() == b.outputs()


def test_huge_push_is_a_fall_not_a_crash(slaves: Any) -> None:
    """3000 N for 0.1 s (300 N s on 50 kg): `fallen` latches, every step succeeds, every
    output stays finite, and the in-process plant falls at the same instant."""
    s = slaves()
    s.init()
    ref = BipedPlant(BipedParameters())
    rows, fell_at, ref_fell_at = [], None, None
    zero = dict.fromkeys(BIPED_INPUT_NAMES, 0.0) | STANCE
    for k in range(1000):
        force = 3000.0 if 100 <= k < 200 else 0.0
        s.set(push_force_x=force)
        assert status_of(s.fmu.doStep, k * H, H) == 0
        ref.step(H, BipedInputs.from_mapping(zero | {"push_force_x": force}))
        rows.append(s.outputs())
        if fell_at is None and s.fallen():
            fell_at = k
        if ref_fell_at is None and ref.fallen:
            ref_fell_at = k
    out = np.array(rows)
    assert fell_at is not None and fell_at == ref_fell_at
    assert np.all(out[fell_at:, -1] == 1.0)  # latched
    assert np.all(np.isfinite(out))
    assert out[-1, PLANT_OUT.index("torso_tilt")] > math.radians(30.0)
    assert not s.errors()


#: Simulated time of the standalone test (issue 13: "tested over 60 s") [s].
STAND_TIME = 60.0


@pytest.mark.slow
def test_stands_alone_when_no_input_is_set(slaves: Any) -> None:
    """Stepped with no input ever set (the start values, no controller), the FMU stands for
    60 s in 1 s communication steps: the first second equals the in-process plant stepped with
    BipedInputs.start() bitwise, and over the whole run the estimated COM and the CP stay at
    the stance midpoint, the torso upright, never fallen."""
    s = slaves()
    s.init()
    ref = BipedPlant(BipedParameters())
    ref.step(1.0, BipedInputs.start())
    assert status_of(s.fmu.doStep, 0.0, 1.0) == 0
    y = ref.outputs()
    assert s.real("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y") == \
        [*y.com, *y.com_vel, *y.zmp, *y.cp]  # fmt: skip
    worst = 0.0
    for k in range(1, round(STAND_TIME)):
        assert status_of(s.fmu.doStep, float(k), 1.0) == 0
        assert not s.fallen()
        com_x, com_y, cp_x, cp_y, tilt = s.real("com_x", "com_y", "cp_x", "cp_y", "torso_tilt")
        worst = max(worst, abs(com_x), abs(com_y), abs(cp_x), abs(cp_y))
        assert tilt < math.radians(0.1)
    # measured in-process: |com| <= 2.3e-12 m (the estimate the stance hold regulates); 1e-6 m:
    # at rest above the stance midpoint (a fixed ZMP command runs away to 1 m within 7 s)
    assert worst < 1e-6
    assert not s.errors()


def test_unstable_physics_is_an_error_until_a_state_is_restored(
    slaves: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Fault injection: the FMU runs in this interpreter (pythonfmu), so making
    BipedPlant.step_array raise MuJoCo's instability error reaches the slave."""
    s = slaves()
    s.init()
    s.fmu.doStep(0.0, H)
    state = s.fmu.getFMUState()
    before = s.outputs()

    def unstable(self: BipedPlant, n: int, u: np.ndarray) -> None:
        raise SimulationError("the MuJoCo simulation became unstable at t = 0.001 s (injected)")

    monkeypatch.setattr(BipedPlant, "step_array", unstable)
    assert status_of(s.fmu.doStep, H, H) == FMI_ERROR
    assert "the physics became unstable" in s.errors() and "(injected)" in s.errors()
    assert s.outputs() == before
    monkeypatch.undo()
    assert status_of(s.fmu.doStep, H, H) == FMI_ERROR  # latched: the MuJoCo state is suspect
    assert "restore an FMU state or reset" in s.errors()
    s.fmu.setFMUState(state)
    s.fmu.freeFMUState(state)
    assert status_of(s.fmu.doStep, H, H) == 0


# ------------------------------------------------------------------------------ co-simulation
def test_cosim_plant_parameters() -> None:
    bp = BipedParameters(com_bias=(0.01, -0.02), stance_width=0.22)
    assert plant_parameters(bp) == {"com_height": 0.8, "gravity": 9.81, "foot_length": 0.22,
                                    "foot_width": 0.12, "step_width": 0.22,
                                    "stabilizer": 1.0, "torque_control": 0.0,
                                    "com_bias_x": 0.01, "com_bias_y": -0.02}  # fmt: skip
    assert plant_parameters(BipedParameters(stabilizer=False))["stabilizer"] == 0.0
    assert plant_parameters(BipedParameters(torque_control=True))["torque_control"] == 1.0
    with pytest.raises(InvalidParameterError, match=r"`plant\.cop_margin`"):
        plant_parameters(BipedParameters(cop_margin=0.01))
    assert "zmp_lag" in plant_parameters(LipPlantParameters())  # the LIP path is unchanged
    with pytest.raises(InvalidParameterError, match=r"`plant\.zmp_feedback`"):
        plant_parameters(BipedParameters(zmp_feedback=1.0))


@pytest.mark.parametrize(
    ("plant", "plant_name", "match"),
    [
        (LipPlantParameters(), "biped", "BipedParameters for the plant 'biped'"),
        (BipedParameters(), "lip", "LipPlantParameters for the plant 'lip'"),
        (BipedParameters(com_height=0.78), "biped", r"`plant\.com_height`"),
        (BipedParameters(), "robot", "`plant` must be one of lip, biped"),
    ],
    ids=["lip-params-for-biped", "biped-params-for-lip", "com_height", "unknown"],
)
def test_build_system_rejects_mismatched_plants(fmu_dir: Path, plant: Any, plant_name: str,
                                                match: str) -> None:  # fmt: skip
    with pytest.raises(InvalidParameterError, match=match):
        build_system("cpt", fmu_dir, plan=default_gait(), plant=plant, plant_name=plant_name)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["cpt", "cps", "preview"])
def test_walks_the_benchmark_through_the_fmus(fmu_dir: Path, controller: str) -> None:
    """The unchanged controller FMU + BipedPlant FMU (fmpy master, compiled loop) walk the
    benchmark, and equal the in-process simulate_biped of the same controller."""
    plan = default_gait()
    bp = BipedParameters.for_plan(plan)
    res = run_cosim(controller, fmu_dir, plan=plan, plant=bp, plant_name="biped")
    ref = simulate_biped(plan, controller, params=bp, record_qpos=False)
    assert res.meta["loop"] == "compiled" and res.columns["fallen"].dtype.kind == "i"
    # FMU co-simulation == in-process loop (same ordering; measured 0 except the foot
    # columns, which simulate_biped takes from the plan and the co-simulation from the
    # controller: 2e-16 m)
    assert len(res.time) == len(ref.time)
    for name in (*CSV_COLUMNS, "fallen", "torso_tilt", "projection_case"):
        np.testing.assert_allclose(np.asarray(res[name], float), np.asarray(ref[name], float),
                                   rtol=0, atol=1e-9, err_msg=name)  # fmt: skip
    # the walking requirements (tilt < 10 deg, feet within 2 cm, final COM within
    # 3 cm and at rest), bounded a few times the values measured in process (equal to the
    # FMU run to 1e-9, above), CPT / CPS / preview: max tilt 0.28 / 0.21 / 0.09 deg, landing
    # 0.91 / 0.89 / 0.79 mm, final COM error 38 / 37 / 42 um and speed 0.14 / 0.13 / 0.15
    # mm/s at the plan's end (no extra time: the COM is still settling)
    assert not res.meta["fallen"] and not np.any(res["fallen"])
    assert float(np.max(res["torso_tilt"])) < math.radians(1.0)
    land = landing_errors(ref)  # true soles of the (identical) in-process run
    assert len(land) == plan.params.n_steps and float(np.max(land)) < 3e-3
    m = compute_metrics(res)
    assert m.final_com_error < 2e-4 and m.final_com_speed < 5e-4
    assert res.meta["real_time_factor"] > 0.0


@pytest.mark.slow
def test_cli_cosim_runs_the_biped(fmu_dir: Path, tmp_path: Path) -> None:
    from verification.cli import main

    out = tmp_path / "cosim"
    assert main(["cosim", "--controller", "cps", "--plant", "biped", "--fmu-dir", str(fmu_dir),
                 "--out", str(out), "--quiet"]) == 0  # fmt: skip
    header = (out / "cps_biped_nominal.csv").read_text().splitlines()[0].split(",")
    assert header[: len(CSV_COLUMNS)] == list(CSV_COLUMNS)  # "time" first, then DESIGN.md
    assert header[-4:] == ["fallen", "torso_tilt", "contact_left", "contact_right"]
    assert (out / "metrics.json").is_file() and (out / "top_cps_biped_nominal.png").is_file()
    # a ZMP lag is a LIP parameter: refused before anything runs
    assert main(["cosim", "--controller", "cpt", "--plant", "biped", "--scenario", "lag",
                 "--fmu-dir", str(fmu_dir), "--out", str(out), "--quiet"]) == 2  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["cpt", "cps"])
def test_native_controller_walks_the_biped(
    fmu_dir: Path, native_fmu_dir: Path, tmp_path: Path, controller: str
) -> None:
    """The Python-free native CapturePointController (CasADi-generated C) against the
    BipedPlant FMU walks the benchmark too, and equals the pythonfmu controller on the same
    plant. The native FMU reproduces the Python controller to round-off (~1e-15 m per
    period on the LIP); the multibody closed loop amplifies that to 6.8e-13 m over the walk
    (measured), so 1e-9 m leaves three orders of magnitude."""
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    shutil.copy(native_fmu_dir / "CapturePointController.fmu", mixed / "CapturePointController.fmu")
    shutil.copy(fmu_dir / "BipedPlant.fmu", mixed / "BipedPlant.fmu")
    plan = default_gait()
    bp = BipedParameters.for_plan(plan)
    res = run_cosim(controller, mixed, plan=plan, plant=bp, plant_name="biped")
    ref = run_cosim(controller, fmu_dir, plan=plan, plant=bp, plant_name="biped")
    assert not res.meta["fallen"] and not np.any(res["fallen"])
    # bounds as in test_walks_the_benchmark_through_the_fmus (the native controller equals
    # the pythonfmu one to 1e-9 m, below): measured tilt <= 0.28 deg, final COM error
    # <= 38 um, speed <= 0.14 mm/s
    assert float(np.max(res["torso_tilt"])) < math.radians(1.0)
    m = compute_metrics(res)
    assert m.final_com_error < 2e-4 and m.final_com_speed < 5e-4
    for name in ("com_x", "com_y", "zmp_cmd_x", "zmp_cmd_y", "cp_x", "cp_y"):
        np.testing.assert_allclose(res[name], ref[name], rtol=0, atol=1e-9, err_msg=name)
