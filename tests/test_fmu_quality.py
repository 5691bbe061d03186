"""FMU quality: the built FMUs run through fmpy (``FMU2Slave``) against in-process cpmodel.

Second computations: :func:`cpmodel.simulation.simulate_stepwise` and hand-written in-process
loops of :class:`~cpmodel.controllers.CapturePointController` /
:class:`~cpmodel.controllers.PreviewController` / :class:`~cpmodel.plant.LipPlant` with the
same parameters and the DESIGN.md macro-step ordering; the FMUs must reproduce them through
the FMI boundary to round-off (the controllers run the same code; the plant FMU writes the
exact-ZOH update in scalar arithmetic where LipPlant uses numpy's BLAS matmul: ~1e-15 m
apart over 8 s). FMI life-cycle properties (start values, outputs at t = 0, state rollback,
serialisation, several instances, reset, re-instantiation) and error handling (invalid
parameters and non-finite inputs give fmi2Error with a logged message naming the variable,
the host keeps working) are checked on the same FMUs.
"""

from __future__ import annotations

import math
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

from cpmodel.controllers import CapturePointController, PreviewController
from cpmodel.gait import GaitPlan, default_gait
from cpmodel.plant import LipPlant, LipPlantParameters
from cpmodel.simulation import simulate_stepwise
from fmu.build import BUILDABLE_MODELS

pytestmark = pytest.mark.fmu

H = 0.001  # communication step = control period Ts [s]
FMI_ERROR = 3
# The FMU and in-process runs differ only in the rounding of the plant update (scalar sums
# vs. BLAS matmul, measured <= 2e-15 m over the 8 s default experiment); 1e-12 m (the issue's
# bound) leaves more than two orders of magnitude. FMU-vs-FMU comparisons (rollback, reset,
# re-instantiation) run identical code and must agree exactly (tolerance 0).
TOL = 1e-12

CTRL_IN = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
PLANT_OUT = CTRL_IN
CTRL_REAL_OUT = ("zmp_cmd_x", "zmp_cmd_y", "zmp_des_x", "zmp_des_y", "cp_x", "cp_y",
                 "cp_des_x", "cp_des_y", "cp_ref_x", "cp_ref_y", "dT_now", "foot_left_x",
                 "foot_left_y", "foot_left_z", "foot_right_x", "foot_right_y",
                 "foot_right_z")  # fmt: skip
CTRL_INT_OUT = ("support", "step_index", "projection_case")


# ------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="session")
def unzipped(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Every FMU (the session's ``fmu_dir``, tests/conftest.py) extracted."""
    paths = {m: fmu_dir / f"{m}.fmu" for m in BUILDABLE_MODELS}
    out = tmp_path_factory.mktemp("unzipped")
    return {m: Path(extract(str(p), unzipdir=str(out / m))) for m, p in paths.items()}


class Slave:
    """One FMU instance through fmpy's FMU2Slave, with its log captured."""

    def __init__(self, unzipped: dict[str, Path], model: str, name: str,
                 logging_on: bool = True) -> None:  # fmt: skip
        self.model = model
        self.dir = str(unzipped[model])
        md = read_model_description(self.dir)
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        self.log: list[tuple[int, str]] = []

        def logger(env: Any, inst: Any, status: int, category: Any, message: bytes) -> None:
            self.log.append((status, message.decode("utf-8", "replace")))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))
        self._callbacks = cb  # keep alive
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.dir, modelIdentifier=model,
                             instanceName=name)  # fmt: skip
        self.fmu.instantiate(callbacks=cb, loggingOn=logging_on)
        self.freed = False

    def set(self, **values: float) -> None:
        for name, value in values.items():
            kind = self.type[name]
            if kind == "Real":
                self.fmu.setReal([self.vr[name]], [value])
            elif kind == "Integer":
                self.fmu.setInteger([self.vr[name]], [value])
            else:
                self.fmu.setBoolean([self.vr[name]], [value])

    def real(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def integer(self, *names: str) -> list[int]:
        return self.fmu.getInteger([self.vr[n] for n in names])

    def init(self, start: float = 0.0, **params: float) -> None:
        self.fmu.setupExperiment(startTime=start)
        self.fmu.enterInitializationMode()
        self.set(**params)
        self.fmu.exitInitializationMode()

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

    def make(model: str, name: str = "", logging_on: bool = True) -> Slave:
        s = Slave(unzipped, model, name or f"{model}_{len(made)}", logging_on)
        made.append(s)
        return s

    yield make
    for s in made:
        s.free()


# ------------------------------------------------------------------------------ loops
def fmu_loop(ctrl: Slave, plant: Slave, k0: int, n: int) -> dict[str, np.ndarray]:
    """DESIGN.md macro steps k0 .. k0+n-1 through the FMI calls; one row per step."""
    c, p = ctrl.fmu, plant.fmu
    p_out = [plant.vr[v] for v in PLANT_OUT]
    c_in = [ctrl.vr[v] for v in CTRL_IN]
    c_out = [ctrl.vr[v] for v in CTRL_REAL_OUT]
    c_int = [ctrl.vr[v] for v in CTRL_INT_OUT]
    p_in = [plant.vr["zmp_cmd_x"], plant.vr["zmp_cmd_y"]]
    y_rec, u_rec, i_rec = np.empty((n, 6)), np.empty((n, len(c_out))), np.empty((n, 3), int)
    for j in range(n):
        t = (k0 + j) * H
        y = p.getReal(p_out)
        c.setReal(c_in, y)
        c.doStep(t, H)
        u = c.getReal(c_out)
        i_rec[j] = c.getInteger(c_int)
        p.setReal(p_in, u[:2])
        p.doStep(t, H)
        y_rec[j], u_rec[j] = y, u
    out = {name: y_rec[:, i] for i, name in enumerate(PLANT_OUT)}
    out.update({name: u_rec[:, i] for i, name in enumerate(CTRL_REAL_OUT)})
    out.update({name: i_rec[:, i] for i, name in enumerate(CTRL_INT_OUT)})
    return out


def inprocess_loop(ctrl: Any, lip: LipPlant, n: int) -> dict[str, np.ndarray]:
    """The same macro steps with the cpmodel objects (same ordering, no FMI)."""
    rec: dict[str, list[float]] = {k: [] for k in (*PLANT_OUT, *CTRL_REAL_OUT, *CTRL_INT_OUT)}
    for k in range(n):
        y = lip.outputs()
        o = ctrl.step(k * H, y["com"], y["com_vel"])
        vals = {"com_x": y["com"][0], "com_y": y["com"][1], "com_vx": y["com_vel"][0],
                "com_vy": y["com_vel"][1], "zmp_x": y["zmp"][0], "zmp_y": y["zmp"][1],
                "zmp_cmd_x": o.zmp_cmd[0], "zmp_cmd_y": o.zmp_cmd[1], "zmp_des_x": o.zmp_des[0],
                "zmp_des_y": o.zmp_des[1], "cp_x": o.cp[0], "cp_y": o.cp[1],
                "cp_des_x": o.cp_des[0], "cp_des_y": o.cp_des[1], "cp_ref_x": o.cp_ref[0],
                "cp_ref_y": o.cp_ref[1], "dT_now": o.dT_now, "support": o.support,
                "step_index": o.step_index, "projection_case": o.projection_case}  # fmt: skip
        for i, ax in enumerate("xyz"):
            vals[f"foot_left_{ax}"], vals[f"foot_right_{ax}"] = o.foot_left[i], o.foot_right[i]
        for name, value in vals.items():
            rec[name].append(value)
        lip.step(o.zmp_cmd)
    return {name: np.asarray(v) for name, v in rec.items()}


def assert_runs_equal(a: dict[str, np.ndarray], b: dict[str, np.ndarray], tol: float = TOL,
                      names: tuple[str, ...] | None = None) -> None:  # fmt: skip
    for name in names or tuple(a):
        np.testing.assert_allclose(a[name], b[name], rtol=0, atol=tol, err_msg=name)


def pair(slaves: Any, ctrl_model: str = "CapturePointController",
         ctrl_params: dict[str, float] | None = None,
         plant_params: dict[str, float] | None = None) -> tuple[Slave, Slave]:  # fmt: skip
    c = slaves(ctrl_model)
    p = slaves("LipPlant")
    c.init(**(ctrl_params or {}))
    p.init(**(plant_params or {}))
    return c, p


# ------------------------------------------------------------------------------ closed loop
@pytest.mark.parametrize(
    ("ctrl_params", "plant_params", "seconds"),
    [
        ({}, {}, 8.0),  # the whole default experiment: walk + standing
        ({"mode": 1}, {}, 1.0),  # CPS
        ({}, {"zmp_lag": 0.05}, 1.0),  # ZMP lag T = 50 ms (eq. 24)
        ({"mode": 1, "dT_min": 0.1}, {"zmp_lag": 0.02, "com_bias_x": 0.01}, 2.0),
    ],
    ids=["cpt-8s", "cps", "lag", "cps-bias-lag"],
)
def test_closed_loop_equals_simulate_stepwise(
    slaves: Any, ctrl_params: dict[str, float], plant_params: dict[str, float], seconds: float
) -> None:
    c, p = pair(slaves, ctrl_params=ctrl_params, plant_params=plant_params)
    n = round(seconds / H)
    run = fmu_loop(c, p, 0, n)
    plan = default_gait()
    pp = LipPlantParameters(zmp_lag=plant_params.get("zmp_lag", 0.0),
                            com_bias=(plant_params.get("com_bias_x", 0.0), 0.0))  # fmt: skip
    ref = simulate_stepwise(plan, ctrl_params.get("mode", 0), plant=pp,
                            dT_min=ctrl_params.get("dT_min"),
                            extra_time=max(0.0, seconds - plan.duration))  # fmt: skip
    cols = {k: np.asarray(v)[:n] for k, v in ref.columns.items()}
    assert_runs_equal(run, cols, names=("com_x", "com_y", "zmp_cmd_x", "zmp_cmd_y"))
    assert_runs_equal(run, cols, names=("com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y",
                                        "zmp_des_x", "zmp_des_y", "cp_des_x", "cp_des_y",
                                        "cp_ref_x", "cp_ref_y", "dT_now", "foot_left_z",
                                        "foot_right_x", "support", "step_index",
                                        "projection_case"))  # fmt: skip
    assert not c.errors() and not p.errors()


def test_start_values_change_behaviour(slaves: Any) -> None:
    """mode = 1 and zmp_lag = 0.05 set by the importer take effect (vs. the defaults)."""
    n = 900
    base = fmu_loop(*pair(slaves), 0, n)
    cps = fmu_loop(*pair(slaves, ctrl_params={"mode": 1}), 0, n)
    lag = fmu_loop(*pair(slaves, plant_params={"zmp_lag": 0.05}), 0, n)
    # CPT holds dT = 0.05 s; CPS counts down the phase (0.8 s at t = 0, saturating at dT_min)
    assert np.all(base["dT_now"] == 0.05)
    assert cps["dT_now"][0] == pytest.approx(0.8, abs=1e-12)
    assert np.min(cps["dT_now"]) == pytest.approx(0.05, abs=1e-12)
    # ideal plant: the real ZMP is the command of the previous period; with lag it is not
    np.testing.assert_allclose(base["zmp_x"][1:], base["zmp_cmd_x"][:-1], rtol=0, atol=0)
    assert np.max(np.abs(lag["zmp_x"][1:] - lag["zmp_cmd_x"][:-1])) > 1e-3
    assert np.max(np.abs(lag["com_x"] - base["com_x"])) > 1e-5


# ------------------------------------------------------------------------------ initialization
def test_outputs_valid_right_after_initialization(slaves: Any) -> None:
    c = slaves("CapturePointController")
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    c.set(com_x=0.01, com_y=-0.02, com_vx=0.03, com_vy=0.04, dT=0.1)
    c.fmu.exitInitializationMode()
    ref = CapturePointController(default_gait(), 0, dT=0.1).step(
        0.0, np.array([0.01, -0.02]), np.array([0.03, 0.04]))
    got = c.real(*CTRL_REAL_OUT)
    expected = [*ref.zmp_cmd, *ref.zmp_des, *ref.cp, *ref.cp_des, *ref.cp_ref, ref.dT_now,
                *ref.foot_left, *ref.foot_right]  # fmt: skip
    np.testing.assert_allclose(got, expected, rtol=0, atol=TOL)
    assert c.integer(*CTRL_INT_OUT) == [ref.support, ref.step_index, ref.projection_case]

    p = slaves("LipPlant")
    p.init(com0_x=0.03, com0_y=-0.01, com_vx0=0.1, com_vy0=-0.2, com_bias_y=0.01, zmp_lag=0.03)
    lip = LipPlant(LipPlantParameters(zmp_lag=0.03, com_bias=(0.0, 0.01)), (0.03, -0.01),
                   (0.1, -0.2))  # fmt: skip
    y = lip.outputs()
    got = p.real("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y")
    np.testing.assert_allclose(got, [*y["com"], *y["com_vel"], *y["zmp"], *y["cp"]],
                               rtol=0, atol=TOL)  # fmt: skip

    q = slaves("PreviewController")
    q.init()
    ref_q = PreviewController(default_gait()).step(0.0, np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(q.real("zmp_cmd_x", "zmp_cmd_y", "cp_des_x", "cp_des_y"),
                               [*ref_q.zmp_cmd, *ref_q.cp_des], rtol=0, atol=TOL)  # fmt: skip


def test_outputs_before_initialization_are_finite(slaves: Any) -> None:
    for model in BUILDABLE_MODELS:
        s = slaves(model)
        names = [v.name for v in s.md.modelVariables if v.causality == "output"
                 and v.type == "Real"]  # fmt: skip
        assert all(math.isfinite(x) for x in s.real(*names))


def test_start_time_other_than_zero(slaves: Any) -> None:
    """Start at t0 = 2.0 s: the controller is at plan time 2.0 s, the plant clock at 2.0 s."""
    c, p = slaves("CapturePointController"), slaves("LipPlant")
    c.init(start=2.0)
    p.init(start=2.0)
    ctrl = CapturePointController(default_gait(), 0)
    ctrl.seek(2.0)  # the FMU's initialization advances the plan to its start time
    ref = ctrl.step(2.0, np.zeros(2), np.zeros(2))
    assert c.integer("step_index") == [ref.step_index]
    np.testing.assert_allclose(c.real("cp_ref_x", "cp_ref_y"), ref.cp_ref, rtol=0, atol=TOL)
    assert status_of(p.fmu.doStep, 2.0, H) == 0
    assert status_of(p.fmu.doStep, 0.0, H) == FMI_ERROR  # not the plant's time
    assert "the FMU is at t = 2.001 s" in p.errors()


# ------------------------------------------------------------------------------ FMU state
@pytest.mark.parametrize("ctrl_model", ["CapturePointController", "PreviewController"])
@pytest.mark.parametrize("serialize", [False, True], ids=["state", "serialized"])
def test_state_rollback_reproduces_the_run(slaves: Any, ctrl_model: str,
                                           serialize: bool) -> None:  # fmt: skip
    """Roll both FMUs back and re-simulate: identical results (bitwise).

    The rollback point 0.702 s lies between two 5 ms samples of the preview generator and
    before the end of the initial double support (0.8 s), so the re-run crosses a phase change.
    """
    c, p = pair(slaves, ctrl_model, plant_params={"zmp_lag": 0.02})
    k0, n = 702, 300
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
    assert_runs_equal(first, second, tol=0.0)
    assert first["step_index"][0] == 0 and first["step_index"][-1] == 1
    assert not c.errors() and not p.errors()


def test_state_restores_parameters_and_time(slaves: Any) -> None:
    """A state saved by one instance (mode 1) restored into another (mode 0) continues it."""
    a, pa = pair(slaves, ctrl_params={"mode": 1})
    b, pb = pair(slaves)
    fmu_loop(a, pa, 0, 400)
    sa, spa = a.fmu.getFMUState(), pa.fmu.getFMUState()
    blob_c, blob_p = a.fmu.serializeFMUState(sa), pa.fmu.serializeFMUState(spa)
    a.fmu.freeFMUState(sa)
    pa.fmu.freeFMUState(spa)
    ref = fmu_loop(a, pa, 400, 200)
    sb, spb = b.fmu.deSerializeFMUstate(blob_c), pb.fmu.deSerializeFMUstate(blob_p)
    b.fmu.setFMUState(sb)
    pb.fmu.setFMUState(spb)
    b.fmu.freeFMUState(sb)
    pb.fmu.freeFMUState(spb)
    got = fmu_loop(b, pb, 400, 200)
    assert_runs_equal(ref, got, tol=0.0)
    assert np.all(got["dT_now"] != 0.05)  # CPS came with the state


# ------------------------------------------------------------------------------ instances
def test_several_instances_in_one_process(slaves: Any) -> None:
    """CPT, CPS and preview pairs stepped interleaved; each equals its own reference."""
    plan = default_gait()
    configs = {"cpt": ("CapturePointController", {}, CapturePointController(plan, 0)),
               "cps": ("CapturePointController", {"mode": 1}, CapturePointController(plan, 1)),
               "preview": ("PreviewController", {}, PreviewController(plan))}  # fmt: skip
    pairs = {k: pair(slaves, m, ctrl_params=cp) for k, (m, cp, _) in configs.items()}
    n, chunk = 600, 50
    runs: dict[str, list[dict[str, np.ndarray]]] = {k: [] for k in pairs}
    for k0 in range(0, n, chunk):
        for key, (c, p) in pairs.items():
            runs[key].append(fmu_loop(c, p, k0, chunk))
    for key, (_, _, ctrl) in configs.items():
        run = {name: np.concatenate([r[name] for r in runs[key]]) for name in runs[key][0]}
        ref = inprocess_loop(ctrl, LipPlant(LipPlantParameters(), plan.com_start), n)
        assert_runs_equal(run, ref)
    # the runs really differ (so the instances do not share state)
    joined = {k: {n: np.concatenate([r[n] for r in rs]) for n in ("dT_now", "zmp_cmd_x")}
              for k, rs in runs.items()}  # fmt: skip
    assert np.min(np.abs(joined["cps"]["dT_now"] - joined["cpt"]["dT_now"])) > 0.1
    assert np.max(np.abs(joined["preview"]["zmp_cmd_x"] - joined["cpt"]["zmp_cmd_x"])) > 1e-4


def test_reset_gives_a_fresh_instance(slaves: Any) -> None:
    c, p = pair(slaves)
    fresh = fmu_loop(*pair(slaves, ctrl_params={"mode": 1}), 0, 300)
    fmu_loop(c, p, 0, 500)
    for s in (c, p):
        s.fmu.reset()
    c.init(mode=1)
    p.init()
    assert_runs_equal(fmu_loop(c, p, 0, 300), fresh, tol=0.0)


def test_reinstantiation_after_free(slaves: Any, unzipped: dict[str, Path]) -> None:
    first_c, first_p = pair(slaves)
    first = fmu_loop(first_c, first_p, 0, 300)
    first_c.free()
    first_p.free()
    again = fmu_loop(*pair(slaves), 0, 300)
    assert_runs_equal(first, again, tol=0.0)


# ------------------------------------------------------------------------------ errors
INVALID_PARAMETERS = [
    ("CapturePointController", "com_height", -0.1),
    ("CapturePointController", "com_height", 0.0),
    ("CapturePointController", "gravity", float("nan")),
    ("CapturePointController", "dT", 0.0),
    ("CapturePointController", "dT_min", -0.01),
    ("CapturePointController", "step_time", 0.05),  # <= dT_min
    ("CapturePointController", "mode", 2),
    ("CapturePointController", "mode", -1),
    ("CapturePointController", "cpt_reference", 3),
    ("CapturePointController", "n_steps", -1),
    ("CapturePointController", "eos_method", 2),
    ("CapturePointController", "step_width", 0.1),  # < foot_width: the feet overlap
    ("CapturePointController", "swing_height", -0.01),
    ("PreviewController", "com_height", 0.0),
    ("PreviewController", "preview_horizon", 0.0),
    ("PreviewController", "final_ds_time", 0.0),
    ("LipPlant", "com_height", -1.0),
    ("LipPlant", "gravity", 0.0),
    ("LipPlant", "zmp_lag", -0.01),
    ("LipPlant", "zmp_lag", 2.0),
    ("LipPlant", "mass", 0.0),
    ("LipPlant", "com_bias_x", 1.0),
    ("LipPlant", "com0_y", float("inf")),
    ("LipPlant", "com_vx0", float("nan")),
]


@pytest.mark.parametrize(("model", "name", "value"), INVALID_PARAMETERS,
                         ids=[f"{m}-{n}={v}" for m, n, v in INVALID_PARAMETERS])  # fmt: skip
def test_invalid_parameter_gives_fmi2error(slaves: Any, model: str, name: str,
                                           value: float) -> None:  # fmt: skip
    s = slaves(model)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(**{name: value})
    assert status_of(s.fmu.exitInitializationMode) == FMI_ERROR
    assert f"`{name}`" in s.errors()
    # the instance refuses to step, and the host keeps working with it and with others
    assert status_of(s.fmu.doStep, 0.0, H) == FMI_ERROR
    outputs = [v.name for v in s.md.modelVariables if v.causality == "output"
               and v.type == "Real"]  # fmt: skip
    assert all(math.isfinite(x) for x in s.real(*outputs))
    s.free()
    other = slaves(model)
    other.init()
    assert status_of(other.fmu.doStep, 0.0, H) == 0


def test_errors_are_logged_without_logging_on(slaves: Any) -> None:
    s = slaves("LipPlant", logging_on=False)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(mass=-5.0)
    assert status_of(s.fmu.exitInitializationMode) == FMI_ERROR
    assert "`mass`" in s.errors()
    ok = slaves("LipPlant", logging_on=False)
    ok.init()
    ok.fmu.doStep(0.0, H)
    assert ok.log == []  # nothing but errors and warnings reaches a non-logging importer


def test_invalid_parameter_after_reset_can_be_fixed(slaves: Any) -> None:
    s = slaves("CapturePointController")
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(dT=-1.0)
    assert status_of(s.fmu.exitInitializationMode) == FMI_ERROR
    s.fmu.reset()
    s.init(dT=0.1)
    assert status_of(s.fmu.doStep, 0.0, H) == 0
    assert s.real("dT_now") == [0.1]


NONFINITE_INPUTS = [
    ("CapturePointController", "com_x", float("nan")),
    ("CapturePointController", "com_vy", float("inf")),
    ("CapturePointController", "zmp_x", float("-inf")),
    ("PreviewController", "com_y", float("nan")),
    ("LipPlant", "zmp_cmd_x", float("inf")),
    ("LipPlant", "zmp_cmd_y", float("nan")),
    ("LipPlant", "push_force_y", float("nan")),
]


@pytest.mark.parametrize(("model", "name", "value"), NONFINITE_INPUTS,
                         ids=[f"{m}-{n}={v}" for m, n, v in NONFINITE_INPUTS])  # fmt: skip
def test_nonfinite_input_is_refused(slaves: Any, model: str, name: str, value: float) -> None:
    s = slaves(model)
    s.init()
    assert status_of(s.fmu.doStep, 0.0, H) == 0
    outputs = [v.name for v in s.md.modelVariables if v.causality == "output"
               and v.type == "Real"]  # fmt: skip
    before = s.real(*outputs)
    s.set(**{name: value})
    assert status_of(s.fmu.doStep, H, H) == FMI_ERROR
    assert name in s.errors() and "non-finite input" in s.errors()
    after = s.real(*outputs)
    assert after == before and all(math.isfinite(x) for x in after)  # no NaN emitted
    # a finite input again: stepping continues (the refused step changed nothing)
    s.set(**{name: 0.0})
    assert status_of(s.fmu.doStep, H, H) == 0


def test_fixed_parameters_and_outputs_cannot_be_set(slaves: Any) -> None:
    s = slaves("CapturePointController")
    s.init()
    assert status_of(s.fmu.setReal, [s.vr["dT"]], [0.2]) == FMI_ERROR
    assert "parameters are fixed" in s.errors()
    assert status_of(s.fmu.setReal, [s.vr["zmp_cmd_x"]], [0.2]) == FMI_ERROR
    assert status_of(s.fmu.setInteger, [s.vr["com_x"]], [1]) == FMI_ERROR  # wrong type
    assert status_of(s.fmu.getInteger, [s.vr["com_x"]]) == FMI_ERROR
    assert s.real("dT_now") == [0.05]  # nothing changed


def test_step_before_initialization_is_refused(slaves: Any) -> None:
    s = slaves("LipPlant")
    s.fmu.setupExperiment(startTime=0.0)
    assert status_of(s.fmu.doStep, 0.0, H) == FMI_ERROR
    assert "fmi2DoStep is not allowed in state Instantiated" in s.errors()


# ------------------------------------------------------------------------------ plant steps
def test_plant_steps_of_any_size_are_exact(slaves: Any) -> None:
    """h = 2 ms and a mix of 1/2/5 ms steps equal LipPlant discretised for those steps."""
    rng = np.random.default_rng(7)
    steps = rng.choice([0.001, 0.002, 0.005], size=200)
    cmds = rng.uniform(-0.05, 0.05, size=(200, 2))
    pushes = rng.uniform(-20.0, 20.0, size=(200, 2))
    s = slaves("LipPlant")
    s.init(zmp_lag=0.03, mass=40.0)
    t = 0.0
    refs = {h: LipPlant(LipPlantParameters(zmp_lag=0.03, mass=40.0, Ts=float(h)))
            for h in (0.001, 0.002, 0.005)}  # fmt: skip
    state = refs[0.001].state.copy()
    for h, u, f in zip(steps, cmds, pushes, strict=True):
        s.set(zmp_cmd_x=u[0], zmp_cmd_y=u[1], push_force_x=f[0], push_force_y=f[1])
        s.fmu.doStep(t, float(h))
        t += float(h)
        ref = refs[float(h)]
        ref.state = state
        ref.step(u, f)
        state = ref.state
    got = s.real("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
    np.testing.assert_allclose(got, state.ravel(), rtol=0, atol=TOL)


def test_preview_controller_follows_gait_parameters(slaves: Any) -> None:
    """A 3-step plan with 0.6 s steps: the preview FMU equals PreviewController on that plan."""
    from cpmodel.gait import GaitParameters

    c, p = pair(slaves, "PreviewController", ctrl_params={"n_steps": 3, "step_time": 0.6})
    run = fmu_loop(c, p, 0, 500)
    plan = GaitPlan.from_parameters(GaitParameters(n_steps=3, step_time=0.6))
    ref = inprocess_loop(PreviewController(plan), LipPlant(), 500)
    assert_runs_equal(run, ref)
