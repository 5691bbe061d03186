"""Tests of the co-simulation master :mod:`fmu.master` on the cpwalk FMUs.

What is checked, each against an independent computation or an exact property:

* connections declared by names are checked (unknown instance or variable, wrong causality,
  an input connected twice), with messages that list the valid names;
* start values are per instance: two ``LipPlant`` instances with different parameters in one
  system follow their own closed-form ZMP lag; a controller's plan parameters give the plan
  of :class:`cpmodel.gait.GaitPlan` with the same parameters;
* the recording: row count and time axis, what a row holds (plant outputs at t_k, controller
  outputs computed from them), recorded inputs, and the CSV round trip (``repr`` floats);
* every FMI failure surfaces as one exception type, :class:`~cpmodel.errors.FMUCallError`,
  naming the instance, the FMI call, the communication time, the status and the FMU's log;
* argument validation of ``CoSimulation``, ``add``, ``drive``, ``record`` and ``run``.

"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from cpmodel.codegen import have_compiler
from cpmodel.errors import CPWalkError, FMUCallError, InvalidParameterError
from cpmodel.gait import default_gait
from fmu.master import Connection, CoSimResult, CoSimulation

pytestmark = pytest.mark.fmu

#: The FMUs of the LIP benchmark systems.
LIP_MODELS = ("CapturePointController", "PreviewController", "LipPlant")

H = 0.001
_CTRL, _PLANT = "CapturePointController", "LipPlant"
_PLANT_OUT = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
_FMI_ERROR = 3  # fmi2Error: the FMUs' status shim returns it for logged errors

_LOGS_BUG = ("master bug: fmpy's addLoggerProxy keeps one logger per process, so an FMU's "
             "messages land in the log of the instance instantiated last")  # fmt: skip
_MESSAGE_BUG = ("master: the 'already connected/driven' and 'not an input' messages do not "
                "list the valid names; connect() does not see drivers")  # fmt: skip


def _system(fmu_dir: Path, ordering: str = "gauss-seidel", **plant_start: float) -> CoSimulation:
    sim = CoSimulation(H, ordering)  # type: ignore[arg-type]
    sim.add("controller", fmu_dir / f"{_CTRL}.fmu")
    sim.add("plant", fmu_dir / f"{_PLANT}.fmu", plant_start)
    return sim


@pytest.fixture
def sim(fmu_dir: Path):  # type: ignore[no-untyped-def]
    s = _system(fmu_dir)
    yield s
    s.close()


def _loops() -> list[str]:
    return ["python", "compiled"] if have_compiler() else ["python"]


# ----------------------------------------------------------------------------- connections
def test_connect_by_name_makes_the_interface_connections(sim: CoSimulation) -> None:
    made = sim.connect_by_name("plant", "controller") + sim.connect_by_name("controller", "plant")
    expected = [Connection("plant", n, "controller", n) for n in _PLANT_OUT] + [
        Connection("controller", n, "plant", n) for n in ("zmp_cmd_x", "zmp_cmd_y")
    ]
    assert made == expected == sim.connections
    # cp_x/cp_y are outputs of both (output -> output is not a connection); the plant's push
    # inputs have no source
    assert not any(c.input.startswith(("cp_", "push_")) for c in made)


@pytest.mark.parametrize(("args", "match"), [
    (("nope", "com_x", "controller", "com_x"), r"`instance` must be one of controller, plant"),
    (("plant", "com_x", "ctrl", "com_x"), r"`instance` must be one of controller, plant"),
    (("plant", "com_q", "controller", "com_x"),
     r"`plant.com_q` must be a variable of LipPlant: com0_x, .*com_x, .*zmp_y"),
    (("plant", "com_x", "controller", "com_q"),
     r"`controller.com_q` must be a variable of CapturePointController: .*com_x"),
    # output -> output
    (("plant", "com_x", "controller", "zmp_cmd_x"),
     r"`controller.zmp_cmd_x` must be an input of controller: com_x, com_y, com_vx, com_vy, "
     r"zmp_x, zmp_y"),
    # an input as the source
    (("plant", "zmp_cmd_x", "controller", "com_x"),
     r"`plant.zmp_cmd_x` must be an output of plant: com_x, com_y, com_vx, com_vy, zmp_x, "
     r"zmp_y, cp_x, cp_y"),
    # a parameter as the target
    (("plant", "com_x", "controller", "step_length"),
     r"`controller.step_length` must be an input of controller: com_x"),
])  # fmt: skip
def test_bad_connections_name_the_valid_choices(
    sim: CoSimulation, args: tuple[str, str, str, str], match: str
) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        sim.connect(*args)
    assert sim.connections == []


def test_an_input_cannot_be_connected_twice(sim: CoSimulation) -> None:
    sim.connect("plant", "com_x", "controller", "com_x")
    with pytest.raises(InvalidParameterError, match=r"`controller.com_x` must be an unconnected"):
        sim.connect("plant", "cp_x", "controller", "com_x")
    assert len(sim.connections) == 1
    # one output may feed several inputs
    sim.connect("plant", "com_x", "controller", "zmp_x")
    assert len(sim.connections) == 2


def test_double_connection_message_lists_the_free_inputs(sim: CoSimulation) -> None:
    sim.connect("plant", "com_x", "controller", "com_x")
    with pytest.raises(InvalidParameterError,
                       match=r"unconnected input of controller: com_y, com_vx, com_vy, zmp_x, "
                             r"zmp_y.*already connected from plant\.com_x"):  # fmt: skip
        sim.connect("plant", "cp_x", "controller", "com_x")


def test_drive_rejects_connected_inputs_and_non_inputs(sim: CoSimulation) -> None:
    sim.connect("plant", "com_x", "controller", "com_x")
    with pytest.raises(InvalidParameterError, match=r"`controller.com_x` must be an unconnected"):
        sim.drive("controller", "com_x", lambda t: 0.0)
    with pytest.raises(InvalidParameterError, match=r"`controller.zmp_cmd_x` must be an input"):
        sim.drive("controller", "zmp_cmd_x", lambda t: 0.0)
    with pytest.raises(InvalidParameterError, match=r"a variable of LipPlant: .*push_force_x"):
        sim.drive("plant", "push_force", lambda t: 0.0)
    assert sim.drivers == []


def test_drive_messages_list_the_inputs_and_connect_sees_drivers(sim: CoSimulation) -> None:
    with pytest.raises(InvalidParameterError,
                       match=r"an input of controller: com_x, com_y, com_vx"):  # fmt: skip
        sim.drive("controller", "zmp_cmd_x", lambda t: 0.0)
    sim.drive("controller", "com_x", lambda t: 0.0)
    # a driven input is not free either: a connection would be overwritten each step
    with pytest.raises(InvalidParameterError, match=r"already driven"):
        sim.connect("plant", "com_x", "controller", "com_x")


# ---------------------------------------------------------------------------- start values
def test_start_values_are_per_instance(fmu_dir: Path) -> None:
    """Two LipPlant instances with different start values follow their own parameters.

    Both plants start at rest; their ZMP command input is left at its start value 0. The
    real ZMP then decays from the initial (true) COM position as
    :math:`p(t) = p_0 e^{-t/T}` (eq. 24 with :math:`p_c = 0`) for the plant with lag T, and
    is 0 from the first step for the ideal plant.
    """
    sim = CoSimulation(H)
    sim.add("lagged", fmu_dir / f"{_PLANT}.fmu",
            {"com0_x": 0.03, "com_bias_y": -0.01, "zmp_lag": 0.05})  # fmt: skip
    sim.add("ideal", fmu_dir / f"{_PLANT}.fmu", {"com0_x": -0.02, "com_height": 0.9})
    sim.record(["lagged.zmp_x", ("ideal_zmp_x", "ideal", "zmp_x"), "lagged.com_y",
                ("ideal_com_x", "ideal", "com_x"), ("lag", "lagged", "zmp_lag"),
                ("height", "ideal", "com_height")])  # fmt: skip
    try:
        res = sim.run(0.2)
    finally:
        sim.close()
    t = res.time
    # 1e-12 m: the exact discretisation of eq. (24) over 200 steps, round-off only
    np.testing.assert_allclose(res.columns["zmp_x"], 0.03 * np.exp(-t / 0.05), rtol=0,
                               atol=1e-12)  # fmt: skip
    np.testing.assert_array_equal(res.columns["ideal_zmp_x"], np.r_[-0.02, np.zeros(len(t) - 1)])
    np.testing.assert_array_equal(res.columns["com_y"], -0.01)  # bias only, the COM stays at 0
    assert res.columns["ideal_com_x"][0] == -0.02
    assert np.all(res.columns["lag"] == 0.05) and np.all(res.columns["height"] == 0.9)


def test_controller_start_values_set_its_plan(fmu_dir: Path) -> None:
    """A controller with ``step_length``/``n_steps`` start values walks the plan of
    :class:`~cpmodel.gait.GaitPlan` with those parameters (not the defaults)."""
    start = {"step_length": 0.05, "n_steps": 3, "step_time": 0.7}
    sim = CoSimulation(H)
    sim.add("controller", fmu_dir / f"{_CTRL}.fmu", start)
    sim.add("plant", fmu_dir / f"{_PLANT}.fmu")
    sim.connect_by_name("plant", "controller")
    sim.connect_by_name("controller", "plant")
    names = ("cp_ref_x", "cp_ref_y", "foot_left_x", "foot_left_z", "foot_right_x", "step_index")
    sim.record([f"controller.{n}" for n in names])
    plan = default_gait(**start)
    try:
        res = sim.run(plan.duration)
    finally:
        sim.close()
    t = res.time
    ref = plan.cp_reference(t)
    left, right = plan.feet(t)
    # 1e-12 m: the FMU evaluates the plan in scalar arithmetic (feet_at), the reference
    # vectorised; same formulas, round-off only
    np.testing.assert_allclose(res.columns["cp_ref_x"], ref[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.columns["cp_ref_y"], ref[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.columns["foot_left_x"], left[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.columns["foot_left_z"], left[:, 2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.columns["foot_right_x"], right[:, 0], rtol=0, atol=1e-12)
    assert res.columns["step_index"].max() == 3 + 1  # 3 steps, then the final double support
    default_left, _ = default_gait().feet(t)
    assert abs(res.columns["foot_left_x"][-1] - default_left[-1, 0]) > 0.1  # not the default


def test_unknown_start_value_lists_the_variables(fmu_dir: Path) -> None:
    sim = CoSimulation(H)
    with pytest.raises(InvalidParameterError, match=r"`plant.com_hieght` must be a variable of "
                                                    r"LipPlant: .*com_height"):  # fmt: skip
        sim.add("plant", fmu_dir / f"{_PLANT}.fmu", {"com_hieght": 0.8})
    assert sim.instances == {}


def test_start_value_of_an_output_is_rejected_when_added(fmu_dir: Path) -> None:
    sim = CoSimulation(H)
    with pytest.raises(InvalidParameterError, match=r"`plant.com_x` must be a parameter or "
                                                    r"input of LipPlant: .*com0_x"):  # fmt: skip
        sim.add("plant", fmu_dir / f"{_PLANT}.fmu", {"com_x": 0.1})


# ------------------------------------------------------------------------------- recording

def _recorded_run(fmu_dir: Path, ordering: str, loop: str = "auto") -> CoSimResult:
    sim = _system(fmu_dir, ordering)
    sim.connect_by_name("plant", "controller")
    sim.connect_by_name("controller", "plant")
    sim.record(["plant.zmp_y", ("cmd", "controller", "zmp_cmd_y"),
                ("plant_cmd", "plant", "zmp_cmd_y"), ("seen_com", "controller", "com_y"),
                "plant.com_y", ("push", "plant", "push_force_x")])  # fmt: skip
    try:
        return sim.run(1.0, loop=loop)  # type: ignore[arg-type]
    finally:
        sim.close()


@pytest.mark.parametrize("ordering", ["gauss-seidel", "jacobi"])
def test_recording_rows_and_what_a_row_holds(fmu_dir: Path, ordering: str) -> None:
    res = _recorded_run(fmu_dir, ordering)
    assert isinstance(res, CoSimResult) and res.ordering == ordering and res.step_size == H
    n = round(1.0 / H) + 1
    assert list(res.columns) == ["time", "zmp_y", "cmd", "plant_cmd", "seen_com", "com_y",
                                 "push"]  # fmt: skip
    assert all(len(v) == n for v in res.columns.values())
    np.testing.assert_array_equal(res.time, np.arange(n) * H)
    c = res.columns
    # the controller's recorded input is what the master wrote into it: the plant output
    np.testing.assert_array_equal(c["seen_com"], c["com_y"])
    np.testing.assert_array_equal(c["push"], 0.0)  # unconnected: its start value
    assert np.ptp(c["cmd"]) > 0.05  # the controller really moved the ZMP (single support)
    # in both orders row k holds the command the plant holds over [t_k, t_{k+1}) (computed at
    # t_k in Gauss-Seidel order, at t_{k-1} in Jacobi order), and the ideal plant reports
    # the ZMP it held over the last step: zmp(t_{k+1}) = cmd row k, exactly
    np.testing.assert_array_equal(c["zmp_y"][1:], c["cmd"][:-1])


@pytest.mark.parametrize("loop", _loops())
@pytest.mark.parametrize("ordering", ["gauss-seidel", "jacobi"])
def test_recorded_plant_input_is_the_one_of_its_step(
    fmu_dir: Path, ordering: str, loop: str
) -> None:
    """A recorded input shows the value the FMU holds over the step from that row's time:
    the connected controller output of the same row."""
    c = _recorded_run(fmu_dir, ordering, loop).columns
    np.testing.assert_array_equal(c["plant_cmd"], c["cmd"])


@pytest.mark.skipif(not have_compiler(), reason="the compiled loop needs a C compiler")
def test_loops_agree_on_connections_within_a_role(fmu_dir: Path) -> None:
    """Plant ``b``'s ZMP command is plant ``a``'s COM: both loops must give the same rows."""
    res = {}
    for loop in ("python", "compiled"):
        sim = CoSimulation(H)
        sim.add("a", fmu_dir / f"{_PLANT}.fmu", {"com_vx0": 0.1})
        sim.add("b", fmu_dir / f"{_PLANT}.fmu")
        sim.connect("a", "com_x", "b", "zmp_cmd_x")
        sim.record(["a.com_x", "b.zmp_x", "b.com_x"])
        try:
            res[loop] = sim.run(0.05, loop=loop)  # type: ignore[arg-type]
        finally:
            sim.close()
    for name in res["python"].columns:
        np.testing.assert_array_equal(res["python"].columns[name], res["compiled"].columns[name],
                                      err_msg=name)  # fmt: skip


def test_csv_round_trip(fmu_dir: Path, tmp_path: Path) -> None:
    sim = _system(fmu_dir)
    sim.connect_by_name("plant", "controller")
    sim.connect_by_name("controller", "plant")
    sim.record([f"plant.{n}" for n in _PLANT_OUT]
               + [("support", "controller", "support"), "controller.walking_done"])  # fmt: skip
    try:
        res = sim.run(0.25)
    finally:
        sim.close()
    path = res.to_csv(tmp_path / "out" / "run.csv")
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == list(res.columns) and rows[0][0] == "time"
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    assert data.shape == (len(res.time), len(res.columns))
    for j, name in enumerate(res.columns):
        # repr(float) round-trips exactly
        np.testing.assert_array_equal(data[:, j], res.columns[name], err_msg=name)


def test_record_rejects_unknown_names(sim: CoSimulation) -> None:
    with pytest.raises(InvalidParameterError, match=r"`plant.foo` must be a variable of LipPlant"):
        sim.record(["plant.foo"])
    with pytest.raises(InvalidParameterError, match=r"`instance` must be one of controller"):
        sim.record([("x", "robot", "com_x")])
    assert sim.recorded == []


# --------------------------------------------------------------------------------- errors
@pytest.mark.parametrize("loop", _loops())
def test_non_finite_input_raises_fmu_call_error(fmu_dir: Path, loop: str) -> None:
    """A NaN driven into the controller's com_x: its doStep at that time fails."""
    sim = _system(fmu_dir)
    for name in _PLANT_OUT[1:]:
        sim.connect("plant", name, "controller", name)
    sim.connect_by_name("controller", "plant")
    t_bad = 0.011
    sim.drive("controller", "com_x", lambda t: math.nan if t > t_bad - H / 2 else 0.0)
    try:
        with pytest.raises(FMUCallError) as info:
            sim.run(0.05, loop=loop)  # type: ignore[arg-type]
    finally:
        sim.close()
    err = info.value
    assert isinstance(err, CPWalkError) and isinstance(err, RuntimeError)
    assert (err.instance, err.call, err.status) == ("controller", "fmi2DoStep", _FMI_ERROR)
    assert err.time == pytest.approx(t_bad, abs=1e-12)
    assert "'controller'" in str(err) and "fmi2DoStep" in str(err) and "0.011" in str(err)


@pytest.mark.parametrize("loop", _loops())
def test_fmu_call_error_carries_the_fmus_own_log(fmu_dir: Path, loop: str) -> None:
    sim = _system(fmu_dir)
    for name in _PLANT_OUT[1:]:
        sim.connect("plant", name, "controller", name)
    sim.connect_by_name("controller", "plant")
    sim.drive("controller", "com_x", lambda t: math.nan if t > 0.0105 else 0.0)
    try:
        with pytest.raises(FMUCallError) as info:
            sim.run(0.05, loop=loop)  # type: ignore[arg-type]
    finally:
        sim.close()
    assert "non-finite input" in info.value.log and "com_x = nan" in info.value.log


@pytest.mark.parametrize(("instance", "start", "name"), [
    ("plant", {"com_height": -1.0}, "com_height"),
    ("plant", {"com_bias_x": 0.9}, "com_bias_x"),
    ("plant", {"zmp_lag": -0.01}, "zmp_lag"),
    ("controller", {"dT": -0.1}, "dT"),
    ("controller", {"n_steps": -2}, "n_steps"),
])  # fmt: skip
def test_bad_parameter_raises_fmu_call_error_at_initialization(
    fmu_dir: Path, instance: str, start: dict[str, float], name: str
) -> None:
    """The instance is added alone: its log is its own even with the logger bug."""
    model = _PLANT if instance == "plant" else _CTRL
    sim = CoSimulation(H)
    sim.add(instance, fmu_dir / f"{model}.fmu", start)
    try:
        with pytest.raises(FMUCallError) as info:
            sim.run(0.01)
    finally:
        sim.close()
    err = info.value
    assert (err.instance, err.call, err.time, err.status) == (
        instance, "fmi2ExitInitializationMode", 0.0, _FMI_ERROR)  # fmt: skip
    assert "invalid parameter" in err.log and f"`{name}`" in err.log
    assert f"`{name}`" in str(err)  # the message carries the log


def test_bad_parameter_log_reaches_its_instance_in_a_system(fmu_dir: Path) -> None:
    sim = CoSimulation(H)
    sim.add("plant", fmu_dir / f"{_PLANT}.fmu", {"com_height": -1.0})
    sim.add("controller", fmu_dir / f"{_CTRL}.fmu")  # instantiated after the plant
    try:
        with pytest.raises(FMUCallError) as info:
            sim.run(0.01)
    finally:
        sim.close()
    assert info.value.instance == "plant" and "`com_height`" in info.value.log
    assert sim.instances["controller"].log == []


def test_run_frees_the_instances_after_an_error(fmu_dir: Path) -> None:
    sim = _system(fmu_dir, zmp_lag=-1.0)
    try:
        with pytest.raises(FMUCallError):
            sim.run(0.01)
        assert all(inst._slave is None for inst in sim.instances.values())
    finally:
        sim.close()


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(("kwargs", "match"), [
    ({"step_size": 0.0}, r"`step_size` must be > 0 s"),
    ({"step_size": -0.001}, r"`step_size` must be > 0 s"),
    ({"step_size": math.nan}, r"`step_size` must be > 0 s"),
    ({"step_size": math.inf}, r"`step_size` must be > 0 s"),
    ({"ordering": "gauss"}, r"`ordering` must be 'gauss-seidel' or 'jacobi', got 'gauss'"),
    ({"ordering": "Jacobi"}, r"`ordering` must be 'gauss-seidel' or 'jacobi'"),
])  # fmt: skip
def test_cosimulation_arguments(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        CoSimulation(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(("stop", "loop", "match"), [
    (0.0, "auto", r"`stop_time` must be > 0 s, got 0.0"),
    (-1.0, "auto", r"`stop_time` must be > 0 s"),
    (math.nan, "auto", r"`stop_time` must be > 0 s"),
    (math.inf, "auto", r"`stop_time` must be > 0 s"),
    (0.1, "fast", r"`loop` must be 'auto', 'python' or 'compiled', got 'fast'"),
])  # fmt: skip
def test_run_arguments(sim: CoSimulation, stop: float, loop: str, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        sim.run(stop, loop=loop)  # type: ignore[arg-type]
    assert all(inst._slave is None for inst in sim.instances.values())  # nothing started


def test_add_arguments(fmu_dir: Path, tmp_path: Path) -> None:
    sim = CoSimulation(H)
    sim.add("plant", fmu_dir / f"{_PLANT}.fmu")
    with pytest.raises(InvalidParameterError, match=r"`name` must be a new instance name"):
        sim.add("plant", fmu_dir / f"{_PLANT}.fmu")
    with pytest.raises(InvalidParameterError, match=r"`path` must be an existing .fmu file"):
        sim.add("other", tmp_path / "missing.fmu")
    assert list(sim.instances) == ["plant"]
    sim.close()


@pytest.mark.fmu
@pytest.mark.parametrize("kind", ["pythonfmu", "native"])
def test_pooled_instances_give_the_runs_of_fresh_ones(
    fmu_dir: Path, native_fmu_dir: Path, kind: str
) -> None:
    """A campaign worker's InstancePool: one extraction and instantiation per FMU, fmi2Reset
    per run, the compiled loop marshalled once per system. Runs with other parameters, with a
    push, after a run refused at initialization (bad parameter), and runs that record only
    the campaign outcome's columns in between (another system for the compiled loop) equal
    runs on fresh instances bit for bit."""
    from cpmodel.gait import default_gait as gait
    from cpmodel.plant import LipPlantParameters
    from cpmodel.simulation import PushProfile
    from fmu.cosim import run_cosim
    from fmu.master import InstancePool
    from verification.metrics import RUN_OUTCOME_COLUMNS

    folder = fmu_dir if kind == "pythonfmu" else native_fmu_dir
    cases = [("cpt", gait(n_steps=2), LipPlantParameters(zmp_lag=0.03), None),
             ("cps", gait(n_steps=3, step_time=0.7), LipPlantParameters(com_bias=(0.004, 0.0)),
              PushProfile((40.0, 10.0), 1.0, 0.1)),
             ("cpt", gait(n_steps=2, step_length=0.2), LipPlantParameters(), None)]  # fmt: skip
    pool = InstancePool()
    try:
        pooled, few = [], []
        for i, (ctrl, plan, plant, push) in enumerate(cases):
            pooled.append(run_cosim(ctrl, folder, plan=plan, plant=plant, push=push, pool=pool))
            few.append(run_cosim(ctrl, folder, plan=plan, plant=plant, push=push, pool=pool,
                                 columns=RUN_OUTCOME_COLUMNS))  # fmt: skip
            if i == 0:  # a refused run in between: the plant's lag out of its range
                bad = LipPlantParameters.__new__(LipPlantParameters)
                bad.__dict__.update(LipPlantParameters().__dict__, zmp_lag=-1.0)
                with pytest.raises(FMUCallError, match="zmp_lag"):
                    run_cosim("cpt", folder, plan=plan, plant=bad, pool=pool)
        assert len(pool) == 2  # one CapturePointController (CPT and CPS), one LipPlant
        for (ctrl, plan, plant, push), a, f in zip(cases, pooled, few, strict=True):
            b = run_cosim(ctrl, folder, plan=plan, plant=plant, push=push)
            assert a.columns.keys() == b.columns.keys()
            for c in b.columns:
                np.testing.assert_array_equal(a.columns[c], b.columns[c], err_msg=c)
            assert set(f.columns) == {"time", *RUN_OUTCOME_COLUMNS}
            for c in f.columns:
                np.testing.assert_array_equal(f.columns[c], b.columns[c], err_msg=c)
    finally:
        pool.close()
    assert len(pool) == 0


@pytest.mark.fmu
def test_run_cosim_columns_must_be_result_columns(native_fmu_dir: Path) -> None:
    from cpmodel.plant import LipPlantParameters
    from fmu.cosim import run_cosim

    with pytest.raises(InvalidParameterError, match=r"columns.*cp_ref_x.*'cp_err'"):
        run_cosim("cpt", native_fmu_dir, plan=default_gait(n_steps=1),
                  plant=LipPlantParameters(), columns=["cp_x", "cp_err"])  # fmt: skip


def test_timing_needs_the_compiled_loop(sim: CoSimulation) -> None:
    with pytest.raises(InvalidParameterError,
                       match=r"`time_steps` must be False with the Python loop.*got True"):
        sim.run(0.1, loop="python", time_steps=True)
    assert all(inst._slave is None for inst in sim.instances.values())  # nothing started


@pytest.mark.fmu
@pytest.mark.skipif(not have_compiler(), reason="the compiled loop needs a C compiler")
def test_timed_steps_record_every_do_step_and_change_nothing(native_fmu_dir: Path) -> None:
    """``time_steps``: one duration per macro step and instance, each a positive, finite
    time, and the run's columns bit for bit those of the untimed run."""
    from cpmodel.plant import LipPlantParameters
    from fmu.cosim import run_cosim

    plan = default_gait(n_steps=1)
    runs = [run_cosim("cpt", native_fmu_dir, plan=plan, plant=LipPlantParameters(),
                      time_steps=timed) for timed in (False, True)]  # fmt: skip
    assert "do_step_ns" not in runs[0].meta
    ns = runs[1].meta["do_step_ns"]
    assert set(ns) == {"controller", "plant"}
    for name, each in ns.items():
        assert each.shape == (len(runs[1].time),), name
        assert np.all(np.isfinite(each)) and np.all(each > 0.0), name
    for col in runs[0].columns:
        np.testing.assert_array_equal(runs[0].columns[col], runs[1].columns[col], err_msg=col)
