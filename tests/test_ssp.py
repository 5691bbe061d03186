r"""The SSP packages of the benchmark systems, run by two independent SSP importers.

``cpwalk build`` writes ``<controller>_lip.ssp`` (:func:`fmu.systems.write_system_ssps`):
components ``controller`` and ``plant``, connections by equal names, inline parameter
bindings. Here:

* the SSD validates against the SSP 1.0 schema (``fmpy.ssp.ssd.read_ssd(validate=True)``)
  and describes exactly the system the master builds;
* **libcosim** (libcosimpy, :func:`fmu.libcosim.run_ssp_libcosim`) runs each package and
  equals the master in Jacobi order (``CoSimulation(ordering="jacobi")``, libcosim's own
  stepping) on every Real and Integer output, to round-off (measured <= 1e-14); the
  inline parameter bindings are applied (the ZMP-lag and CPS systems differ from the
  nominal CPT one as the master says they should);
* **fmpy.ssp** (``simulate_ssp``) runs the same packages, with two fmpy limitations handled:
  it ignores component parameter bindings when simulating (they are passed as its
  ``parameter_set``), and it connects an *unconnected* input connector to the source of the
  previously listed input (a stale variable in ``fmpy.ssp.ssd.get_connections``): the plant's
  push-force inputs would receive ``zmp_cmd_y``, so those connectors are removed from the
  copy given to fmpy. Its loop is Jacobi too, but it starts every connector at 0.0 instead
  of exchanging the initial outputs and records each row after the step. Result: the
  preview system equals the master to 3e-12 (round-off of fmpy's accumulated time); for
  CPT/CPS the plant's first step sees a commanded ZMP of 0 instead of the controller's
  initial 5.9 mm, whose effect on the CP is one kick :math:`(e^{\omega h}-1)|u_0|` = 2.05e-5
  m, removed by the CP feedback (<= 1e-12 at the end).

The project's master runs every package too (:func:`fmu.ssp.run_ssp`: the SSD read back),
equal to the co-simulation the master builds directly, bit for bit; ``cpwalk build --native``
writes the native LIP systems (run in libcosim and the master) and, with ``BipedPlant.fmu``,
the biped systems (run in the master).

Time axes: libcosim's sample *n* (after *n* steps) is the master's Jacobi row *n*
(:mod:`fmu.libcosim`); fmpy.ssp's row *j* (stamped with the start of step *j*) holds the
values after that step: master row *j* + 1.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy import read_model_description

from cpmodel.errors import InvalidParameterError, SimulationError
from cpmodel.gait import default_gait
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import CSV_COLUMNS
from fmu.cosim import CONTROLLER_FMU, build_system, controller_parameters, plant_parameters
from fmu.libcosim import run_ssp_libcosim
from fmu.master import CoSimResult
from fmu.ssp import SspComponent, write_ssp
from fmu.systems import STOP_TIME, connections_by_name, system_components, write_system_ssps
from verification.scenarios import CONTROLLERS, SCENARIOS

pytestmark = pytest.mark.fmu

#: The FMUs of the LIP benchmark systems.
LIP_MODELS = ("CapturePointController", "PreviewController", "LipPlant")

H = 0.001
_PLANT_OUT = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y")
_CTRL_OUT = (*CSV_COLUMNS[7:], "projection_case")  # Real and Integer controller outputs
_NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
#: libcosim vs the master in Jacobi order: the same FMUs, the same calls in the same order;
#: measured <= 1e-14 (m, m/s, s). The bound of the issue: 1e-9.
LIBCOSIM_TOL = 1e-9
_INIT_BUG = ("FMU bug: in Initialization Mode the pythonfmu slaves return their outputs' "
             "start values (LipPlant: com_x = 0) instead of the values computed from the "
             "parameters (com0 + com_bias); libcosim reads them there to initialise the "
             "controller")  # fmt: skip


@pytest.fixture(scope="session")
def fmus(fmu_dir: Path) -> dict[str, Path]:
    """The LIP-system FMUs (the session's ``fmu_dir``, tests/conftest.py)."""
    return {m: fmu_dir / f"{m}.fmu" for m in LIP_MODELS}


@pytest.fixture(scope="session")
def ssps(fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    paths = write_system_ssps(tmp_path_factory.mktemp("ssp"), fmus)
    return {p.stem.removesuffix("_lip"): p for p in paths if p.stem.endswith("_lip")}


def _scenario_ssp(fmus: dict[str, Path], out: Path, controller: str, scenario: str) -> Path:
    comps = system_components(controller, fmus, SCENARIOS[scenario].plant())
    conns = connections_by_name({c.name: c.fmu for c in comps})
    return write_ssp(out / f"{controller}_{scenario}.ssp", f"{controller}_{scenario}", comps,
                     conns, stop_time=STOP_TIME)  # fmt: skip


def _master(fmus: dict[str, Path], controller: str, scenario: str = "nominal",
            ordering: str = "jacobi") -> CoSimResult:  # fmt: skip
    """The same system in the fmpy master (all plant outputs recorded as ``plant.*``)."""
    plan = default_gait()
    sim = build_system(controller, fmus["LipPlant"].parent, plan=plan,
                       plant=SCENARIOS[scenario].plant(), ordering=ordering)  # type: ignore[arg-type]  # fmt: skip
    sim.record([(f"plant.{n}", "plant", n) for n in _PLANT_OUT])
    try:
        return sim.run(plan.duration)
    finally:
        sim.close()


def _libcosim(ssp: Path) -> dict[str, np.ndarray]:
    names = [("plant", n) for n in _PLANT_OUT] + [("controller", n) for n in _CTRL_OUT]
    return run_ssp_libcosim(ssp, default_gait().duration, H, names)


def _max_diff(lc: dict[str, np.ndarray], ref: CoSimResult) -> dict[str, float]:
    out = {}
    for key in lc:
        col = key if key.startswith("plant.") else key.removeprefix("controller.")
        out[key] = float(np.max(np.abs(lc[key] - ref.columns[col])))
    return out


# ------------------------------------------------------------------------------------ the SSD
def _bindings(ssd_component) -> dict[str, str]:  # type: ignore[no-untyped-def]
    return {p.name: p.value for b in ssd_component.parameterBindings
            for ps in b.parameterValues for p in ps.parameters}  # fmt: skip


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_ssd_is_valid_and_describes_the_master_system(
    fmus: dict[str, Path], ssps: dict[str, Path], controller: str
) -> None:
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(ssps[controller]), validate=True)  # SSP 1.0 schema, raises if invalid
    model = CONTROLLER_FMU[controller][0]
    comps = {c.name: c for c in ssd.system.elements}
    assert set(comps) == {"controller", "plant"}
    assert comps["controller"].source == f"resources/{model}.fmu"
    assert comps["plant"].source == "resources/LipPlant.fmu"
    # connectors: every input and output of the FMU, with its causality
    for name, m in (("controller", model), ("plant", "LipPlant")):
        md = read_model_description(str(fmus[m]))
        expected = {(v.name, v.causality) for v in md.modelVariables
                    if v.causality in ("input", "output")}  # fmt: skip
        assert {(c.name, c.kind) for c in comps[name].connectors} == expected
    # connections: those the master makes by name
    sim = build_system(controller, fmus["LipPlant"].parent, plan=default_gait(),
                       plant=LipPlantParameters())  # fmt: skip
    try:
        master = {(c.source, c.output, c.target, c.input) for c in sim.connections}
    finally:
        sim.close()
    ssd_conns = {(c.startElement, c.startConnector, c.endElement, c.endConnector)
                 for c in ssd.system.connections}  # fmt: skip
    assert ssd_conns == master and len(master) == 8
    # parameters: the benchmark plan's and the nominal plant's, as text that parses back
    cpar = controller_parameters(controller, default_gait().params)
    ppar = plant_parameters(LipPlantParameters())
    for name, ref in (("controller", cpar), ("plant", ppar)):
        got = _bindings(comps[name])
        assert set(got) == set(ref)
        for k, v in ref.items():
            parse = int if isinstance(v, int) else float
            assert parse(got[k]) == v, k
    # the packaged FMUs are the built ones, byte for byte
    with zipfile.ZipFile(ssps[controller]) as zf:
        assert zf.read(f"resources/{model}.fmu") == fmus[model].read_bytes()
        assert zf.read("resources/LipPlant.fmu") == fmus["LipPlant"].read_bytes()


# --------------------------------------------------------------------------------- libcosim
@pytest.mark.slow
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_libcosim_equals_master_in_jacobi_order(
    fmus: dict[str, Path], ssps: dict[str, Path], controller: str
) -> None:
    lc = _libcosim(ssps[controller])
    ref = _master(fmus, controller)
    np.testing.assert_array_equal(lc["time"], ref.time)  # sample n = master row n
    lc.pop("time")
    diff = _max_diff(lc, ref)
    assert max(diff.values()) <= LIBCOSIM_TOL, {k: v for k, v in diff.items() if v > 1e-12}
    # and Jacobi is not Gauss-Seidel: the comparison can tell the orderings apart
    gs = _master(fmus, controller, ordering="gauss-seidel")
    assert _max_diff({"plant.cp_y": lc["plant.cp_y"]}, gs)["plant.cp_y"] > 1e-4


@pytest.mark.slow
def test_libcosim_applies_the_parameter_bindings(
    fmus: dict[str, Path], ssps: dict[str, Path], tmp_path: Path
) -> None:
    """The ZMP-lag system (plant binding ``zmp_lag = 0.05``) equals the master's lag run and
    not the nominal one; the CPS system (controller binding ``mode = 1``) differs from CPT."""
    lag = _libcosim(_scenario_ssp(fmus, tmp_path, "cpt", "lag"))
    lag.pop("time")
    assert max(_max_diff(lag, _master(fmus, "cpt", "lag")).values()) <= LIBCOSIM_TOL
    nominal = _master(fmus, "cpt")
    assert _max_diff({"plant.com_y": lag["plant.com_y"]}, nominal)["plant.com_y"] > 1e-4
    cps = run_ssp_libcosim(ssps["cps"], 2.0, H, [("controller", "dT_now")])
    cpt = run_ssp_libcosim(ssps["cpt"], 2.0, H, [("controller", "dT_now")])
    assert np.all(cpt["controller.dT_now"] == 0.05)  # CPT: constant dT
    assert np.ptp(cps["controller.dT_now"]) > 0.5  # CPS: the saw tooth of the remaining time


@pytest.mark.slow
def test_libcosim_equals_master_with_a_com_bias(fmus: dict[str, Path], tmp_path: Path) -> None:
    lc = _libcosim(_scenario_ssp(fmus, tmp_path, "cpt", "bias_pos"))
    lc.pop("time")
    assert max(_max_diff(lc, _master(fmus, "cpt", "bias_pos")).values()) <= LIBCOSIM_TOL


def test_plant_outputs_in_initialization_mode_are_computed(fmus: dict[str, Path]) -> None:
    """FMI 2.0: the ``InitialUnknowns`` (here all outputs) may be read in Initialization Mode
    and are then computed from the parameters set so far."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmus["LipPlant"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(fmus["LipPlant"]))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="LipPlant",
                      instanceName="plant")  # fmt: skip
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal([vr["com0_x"], vr["com_bias_x"]], [0.02, 0.01])
        in_init = slave.getReal([vr["com_x"], vr["zmp_x"]])
        slave.exitInitializationMode()
        after = slave.getReal([vr["com_x"], vr["zmp_x"]])
        assert after == [0.03, 0.02]  # measured COM = true + bias; ZMP under the true COM
        assert in_init == after
    finally:
        slave.terminate()
        slave.freeInstance()


@pytest.mark.slow
def test_libcosim_initialization_failure_is_reported_not_fatal(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """libcosim aborts its process when exitInitializationMode fails; isolate=True survives
    it and reports the FMU's message."""
    comps = system_components("cpt", fmus)
    bad = [comps[0], SspComponent("plant", comps[1].fmu,
                                  {**comps[1].parameters, "com_height": -1.0})]  # fmt: skip
    ssp = write_ssp(tmp_path / "bad.ssp", "bad", bad,
                    connections_by_name({c.name: c.fmu for c in bad}), stop_time=1.0)  # fmt: skip
    with pytest.raises(SimulationError, match=r"`com_height` must be in \(0.1, 5\] m, got -1.0"):
        run_ssp_libcosim(ssp, 0.1, H, [("plant", "com_x")], isolate=True)


def test_libcosim_isolated_run_equals_in_process(ssps: dict[str, Path]) -> None:
    names = [("plant", "com_y"), ("controller", "support")]
    a = run_ssp_libcosim(ssps["cpt"], 1.0, H, names)
    b = run_ssp_libcosim(ssps["cpt"], 1.0, H, names, isolate=True)
    assert list(a) == list(b) == ["time", "plant.com_y", "controller.support"]
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert len(np.unique(a["controller.support"])) == 2  # double support, then the first step


@pytest.mark.parametrize(("args", "match"), [
    (("missing.ssp", 1.0, H, [("plant", "com_x")]), r"`ssp_path` must be an existing .ssp"),
    ((None, 0.0, H, [("plant", "com_x")]), r"`stop_time` must be > 0 s"),
    ((None, 1.0, -H, [("plant", "com_x")]), r"`step_size` must be > 0 s"),
    ((None, 1.0, 1e-10, [("plant", "com_x")]), r"`step_size` must be a whole number of "
                                               r"nanoseconds"),
    ((None, 1e-4, H, [("plant", "com_x")]), r"`stop_time` must be >= step_size"),
    ((None, 1.0, H, []), r"`variables` must be at least one"),
    ((None, 0.01, H, [("robot", "com_x")]), r"`component` must be one of controller, plant"),
    ((None, 0.01, H, [("plant", "comx")]), r"`plant.comx` must be a variable of plant: .*com_x"),
    ((None, 0.01, H, [("controller", "walking_done")]),
     r"`controller.walking_done` must be a Real or Integer variable"),
])  # fmt: skip
def test_run_ssp_libcosim_arguments(
    ssps: dict[str, Path], args: tuple[object, ...], match: str
) -> None:
    path = args[0] if args[0] is not None else ssps["cpt"]
    with pytest.raises(InvalidParameterError, match=match):
        run_ssp_libcosim(path, *args[1:])  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------- fmpy.ssp
def _for_fmpy(ssp: Path, out: Path) -> Path:
    """A copy of ``ssp`` without the connectors of unconnected inputs (see the module
    docstring: fmpy.ssp would connect them to the previous input's source)."""
    for k, v in _NS.items():
        ET.register_namespace(k, v)
    with zipfile.ZipFile(ssp) as zin:
        root = ET.fromstring(zin.read("SystemStructure.ssd"))
        ends = {(c.get("endElement"), c.get("endConnector"))
                for c in root.iter(f"{{{_NS['ssd']}}}Connection")}  # fmt: skip
        for comp in root.iter(f"{{{_NS['ssd']}}}Component"):
            connectors = comp.find("ssd:Connectors", _NS)
            assert connectors is not None
            for c in list(connectors):
                if c.get("kind") == "input" and (comp.get("name"), c.get("name")) not in ends:
                    connectors.remove(c)
        xml = ET.tostring(root, encoding="utf-8", xml_declaration=True)
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                data = xml if item.filename == "SystemStructure.ssd" else zin.read(item)
                zout.writestr(item, data)
    return out


def _parameter_set(ssp: Path):  # type: ignore[no-untyped-def]
    """The components' parameter bindings as one fmpy ParameterSet ("component.name")."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    ssd = read_ssd(str(ssp), validate=True)
    params = [Parameter(name=f"{c.name}.{name}", value=value)
              for c in ssd.system.elements for name, value in _bindings(c).items()]  # fmt: skip
    return ParameterSet(name="bindings", parameters=params)


def test_fmpy_ssp_would_connect_unconnected_inputs(ssps: dict[str, Path]) -> None:
    """Why :func:`_for_fmpy` is needed (if this fails, fmpy is fixed: drop the workaround)."""
    from fmpy.ssp.ssd import get_connections, read_ssd

    ssd = read_ssd(str(ssps["cpt"]))
    pairs = {(b.parent.name, b.name): (a.parent.name, a.name)
             for a, b in get_connections(ssd.system)}  # fmt: skip
    assert pairs[("plant", "push_force_x")] == ("controller", "zmp_cmd_y")  # not in the SSD


@pytest.mark.slow
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_fmpy_ssp_agrees_with_master_in_jacobi_order(
    fmus: dict[str, Path], ssps: dict[str, Path], tmp_path: Path, controller: str
) -> None:
    from fmpy.ssp.simulation import simulate_ssp

    ssp = _for_fmpy(ssps[controller], tmp_path / f"{controller}_fmpy.ssp")
    plan = default_gait()
    res = simulate_ssp(str(ssp), stop_time=plan.duration, step_size=H,
                       parameter_set=_parameter_set(ssp))  # fmt: skip
    ref = _master(fmus, controller)
    n = round(plan.duration / H)
    assert len(res) == n and len(ref.time) == n + 1
    # fmpy accumulates its time (t += h): 1e-12 s of drift over 6800 steps
    np.testing.assert_allclose(res["time"], np.arange(n) * H, rtol=0, atol=1e-12)

    def fmpy_col(key: str) -> np.ndarray:
        return np.asarray(res[key], dtype=float)

    def master_col(key: str) -> np.ndarray:  # fmpy row j = master row j + 1
        col = key if key.startswith("plant.") else key.removeprefix("controller.")
        return ref.columns[col][1:]

    keys = [f"plant.{c}" for c in _PLANT_OUT] + [f"controller.{c}" for c in _CTRL_OUT]
    diff = {k: np.abs(fmpy_col(k) - master_col(k)) for k in keys}
    # fmpy's first step: the plant held a commanded ZMP of 0 (connector start value)
    u0 = np.array([ref.columns["zmp_cmd_x"][0], ref.columns["zmp_cmd_y"][0]])
    assert fmpy_col("plant.zmp_x")[0] == 0.0 and fmpy_col("plant.zmp_y")[0] == 0.0
    np.testing.assert_array_equal(master_col("plant.zmp_y")[0], u0[1])
    p = plan.params
    omega = math.sqrt(p.gravity / p.com_height)
    # that one-period command error moves the CP by one kick (xi' = omega (xi - p)); the CP
    # error grows by e^{omega h} for one more period (the Jacobi loop's feedback acts one step
    # late) and then decays under the CP law; 1e-11 m: round-off, including fmpy's
    # accumulated time (3e-12 m measured on the preview ZMP)
    kick = math.expm1(omega * H) * float(np.linalg.norm(u0))
    cp_err = np.hypot(fmpy_col("controller.cp_x") - master_col("controller.cp_x"),
                      fmpy_col("controller.cp_y") - master_col("controller.cp_y"))  # fmt: skip
    assert cp_err.max() <= kick * math.exp(omega * H) * (1 + 1e-6) + 1e-11
    for ax in "xy":  # the COM is a low pass of the CP (eq. 7)
        assert diff[f"plant.com_{ax}"].max() <= cp_err.max() + 1e-11
    # once the walk has ended everything agrees: the initial pulse has died out
    assert max(float(d[-1]) for d in diff.values()) <= 1e-9
    if controller == "preview":  # its initial command is 0: no pulse at all
        assert kick == 0.0
        assert max(float(d.max()) for d in diff.values()) <= 1e-9
    else:
        assert kick > 1e-5  # CPT/CPS start with a 5.9 mm command: the pulse exists


# ------------------------------------------------------------------- the project's master
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_master_runs_the_ssp_as_the_cosimulation(
    fmus: dict[str, Path], ssps: dict[str, Path], controller: str
) -> None:
    """fmu.ssp.run_ssp (the SSD read back: components, inline parameters, connections) in
    Gauss-Seidel order equals build_system's co-simulation of the same system bit for bit."""
    from fmu.ssp import run_ssp

    got = run_ssp(ssps[controller], stop_time=default_gait().duration)
    ref = _master(fmus, controller, ordering="gauss-seidel")
    for n in _PLANT_OUT:
        np.testing.assert_array_equal(got.columns[f"plant.{n}"], ref.columns[f"plant.{n}"])
    for n in CSV_COLUMNS[7:]:
        np.testing.assert_array_equal(got.columns[f"controller.{n}"], ref.columns[n], err_msg=n)


@pytest.mark.fmu
def test_native_ssps_run_in_libcosim_and_the_master(
    native_fmu_dir: Path, tmp_path: Path
) -> None:
    """`cpwalk build --native` writes native/<controller>_lip.ssp: libcosim and the master
    (Jacobi order) agree on them as on the pythonfmu ones."""
    from fmu.native_build import NATIVE_MODELS
    from fmu.ssp import run_ssp

    native = {m: native_fmu_dir / f"{m}.fmu" for m in NATIVE_MODELS}
    paths = {p.stem: p for p in write_system_ssps(tmp_path, native)}
    assert set(paths) == {f"{c}_{p}" for c in CONTROLLER_FMU for p in ("lip", "biped")} | {
        "cpt_biped_push", "cps_biped_push"}
    for name in ("cps_lip", "preview_lip"):  # the native biped pairs: tests/test_native_biped.py
        lc = _libcosim(paths[name])
        got = run_ssp(paths[name], ordering="jacobi", stop_time=default_gait().duration)
        for key in lc:
            if key != "time":
                err = float(np.max(np.abs(lc[key] - got.columns[key])))
                assert err <= LIBCOSIM_TOL, (name, key, err)


def _assert_master_runs_it_as_build_system(
    ssp: Path, fmu_dir: Path, plan: object, plant: object, stop: float = 0.3
) -> None:
    """CPS against the BipedPlant: the master runs the ``.ssp`` as build_system runs the
    same pair, bit for bit (the plant's outputs and fall flag)."""
    from fmu.ssp import run_ssp

    got = run_ssp(ssp, stop_time=stop)
    sim = build_system("cps", fmu_dir, plan=plan, plant=plant, plant_name="biped")  # type: ignore[arg-type]
    sim.record([(f"plant.{n}", "plant", n) for n in (*_PLANT_OUT, "fallen")])
    try:
        ref = sim.run(stop)
    finally:
        sim.close()
    for n in (*_PLANT_OUT, "fallen"):
        np.testing.assert_array_equal(got.columns[f"plant.{n}"], ref.columns[f"plant.{n}"])


@pytest.mark.fmu
@pytest.mark.mujoco
def test_biped_ssps_are_written_and_run_in_the_master(fmu_dir: Path, tmp_path: Path) -> None:
    """With BipedPlant.fmu, write_system_ssps adds <controller>_biped.ssp (the plant for the
    default plan); the master runs it as build_system runs the biped pair, bit for bit."""
    from cpmodel.biped import BipedParameters
    from fmu.ssp import read_ssp

    models = ("CapturePointController", "PreviewController", "LipPlant", "BipedPlant")
    paths = {p.stem: p for p in write_system_ssps(tmp_path, {m: fmu_dir / f"{m}.fmu"
                                                             for m in models})}  # fmt: skip
    assert set(paths) == {f"{c}_{p}" for c in CONTROLLER_FMU for p in ("lip", "biped")} | {
        "cpt_biped_push", "cps_biped_push"}
    sys_ = read_ssp(paths["cps_biped"], tmp_path / "x")
    assert [c.name for c in sys_.components] == ["controller", "plant"]
    assert sys_.components[1].fmu.name == "BipedPlant.fmu"
    plan = default_gait()
    _assert_master_runs_it_as_build_system(paths["cps_biped"], fmu_dir, plan,
                                           BipedParameters.for_plan(plan))  # fmt: skip


@pytest.mark.fmu
@pytest.mark.mujoco
def test_push_recovery_ssp_is_the_torque_controlled_adjusted_pair(
    fmu_dir: Path, tmp_path: Path
) -> None:
    """``cps_biped_push.ssp`` binds location + timing adjustment with the biped's adjuster
    settings on the controller and torque control on the plant; the master runs it as
    build_system runs the same pair, bit for bit."""
    from dataclasses import replace

    from cpmodel.biped import BIPED_ADJUST_PARAMETERS, BipedParameters, biped_gait
    from cpmodel.gait import GaitPlan
    from fmu.ssp import read_ssp

    models = ("CapturePointController", "PreviewController", "LipPlant", "BipedPlant")
    paths = {p.stem: p for p in write_system_ssps(tmp_path, {m: fmu_dir / f"{m}.fmu"
                                                             for m in models})}  # fmt: skip
    sys_ = read_ssp(paths["cps_biped_push"], tmp_path / "x")
    ctrl, plant = sys_.components
    assert ctrl.parameters["step_adjustment"] == 2
    for name, value in BIPED_ADJUST_PARAMETERS.items():
        assert ctrl.parameters[name] == pytest.approx(value, abs=0.0), name
    assert plant.parameters["torque_control"] in (True, 1, 1.0)
    assert read_ssp(paths["cps_biped"], tmp_path / "y").components[1].parameters[
        "torque_control"] in (False, 0, 0.0)
    plan = GaitPlan.from_parameters(replace(biped_gait(default_gait().params),
                                            step_adjustment="timing"))  # fmt: skip
    _assert_master_runs_it_as_build_system(paths["cps_biped_push"], fmu_dir, plan,
                                           BipedParameters.for_plan(plan, torque_control=True))


def test_read_ssp_refuses_what_it_cannot_read(tmp_path: Path) -> None:
    from fmu.ssp import read_ssp

    (tmp_path / "a.ssp").write_text("not a zip")
    with pytest.raises(InvalidParameterError, match="zip"):
        read_ssp(tmp_path / "a.ssp", tmp_path / "x")
    with zipfile.ZipFile(tmp_path / "b.ssp", "w") as zf:
        zf.writestr("other.txt", "")
    with pytest.raises(InvalidParameterError, match=r"SystemStructure\.ssd"):
        read_ssp(tmp_path / "b.ssp", tmp_path / "x")
