"""The native (Python-free) BipedPlant FMU, FMI 2.0 and FMI 3.0 (fmu/native/biped_plant.c).

What is compared here (the FMI boundary, not the physics):

* the native FMU run by a host that has **only fmpy and NumPy** (``python -I`` with a
  ``sys.path`` of the standard library and fmpy's own dependencies; ``mujoco``, ``casadi`` and
  ``cpmodel`` cannot be imported there), FMI 2.0 and FMI 3.0, against the Python plant
  :class:`cpmodel.biped.BipedPlant` stepped with the recorded inputs and against the
  pythonfmu ``BipedPlant`` FMU. All of them run the one C layer (``cpw_biped.c``) on the same
  libmujoco, so they agree bit for bit, and that agreement checks the FMUs' packaging,
  parameters, state, inputs and outputs, not the whole-body layer itself. The physics is
  checked elsewhere: against the golden baseline of the former NumPy implementation
  (tests/test_golden.py: COM within 7.5e-12 m) and part by part against MuJoCo's own
  quantities (tests/test_biped_clayer.py).
"""

from __future__ import annotations

import ctypes
import importlib.metadata as metadata
import json
import re
import shutil
import subprocess
import sys
import time
import zipfile
import zlib
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
mujoco = pytest.importorskip("mujoco")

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
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from cpmodel.biped import (  # noqa: E402
    BIPED_INPUT_NAMES,
    BIPED_INPUT_START,
    BipedParameters,
    BipedPlant,
    native,
)
from cpmodel.biped.model import biped_xml  # noqa: E402
from cpmodel.codegen import have_compiler  # noqa: E402
from cpmodel.gait import default_gait  # noqa: E402
from fmu.cosim import controller_parameters, plant_parameters  # noqa: E402
from fmu.native_build import (  # noqa: E402
    biped_state_sizes,
    build_native_fmus,
    compile_command,
    start_values,
)

pytestmark = [
    pytest.mark.fmu,
    pytest.mark.mujoco,
    pytest.mark.skipif(not have_compiler(), reason="needs a C compiler"),
]

MODEL = "BipedPlant"
H = 0.001  # [s]
#: libcosim vs. the master on the same biped SSP, 0.5 s [m, m/s]: measured 1.2e-11 (CPT),
#: 1.5e-11 (CPS), 1.4e-11 (preview): the same binaries, the contact dynamics amplify the
#: round-off of the exchanged values; about 7x that.
BIPED_SSP_TOL = 1e-10
#: The recorded plant outputs (DESIGN.md names; the Booleans as 0/1).
OUTPUTS = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y",
           "torso_tilt", "fallen", "contact_left", "contact_right")  # fmt: skip
#: A walk of three steps of the default plan (0.8 s initial double support + 3 x 0.8 s).
WALK_TIME = 3.2
#: Walks run in the fmpy-only host: mode -> controller (native controller FMU, same FMI version)
WALKS = {"walk": "cpt", "walk_cps": "cps", "walk_preview": "preview"}
STANCE_TIME = 2.0


# ---------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[int, dict[str, Path]]:
    """FMI version -> {model: FMU} of the native BipedPlant and controllers."""
    out = tmp_path_factory.mktemp("native_biped")
    t0 = time.perf_counter()
    built = {v: build_native_fmus(out, ["CapturePointController", "PreviewController", MODEL],
                                  fmi_version=v, win64=False) for v in (2, 3)}  # fmt: skip
    print(f"native BipedPlant + the controllers, FMI 2 and 3: built in "
          f"{time.perf_counter() - t0:.1f} s (cached objects reused)")
    return built


@pytest.fixture(scope="module")
def unzipped(fmus: dict[int, dict[str, Path]], tmp_path_factory: pytest.TempPathFactory
             ) -> dict[int, Path]:  # fmt: skip
    out = {}
    for v, paths in fmus.items():
        d = tmp_path_factory.mktemp(f"biped_unzipped{v}")
        with zipfile.ZipFile(paths[MODEL]) as zf:
            zf.extractall(d)
        out[v] = d
    return out


@pytest.fixture(scope="module")
def pythonfmu_biped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("pythonfmu")
    from fmu.build import build_fmu

    return build_fmu(MODEL, tmp_path_factory.mktemp("pythonfmu_biped"), smoke_test=False)


def _plan_parameters() -> dict[str, float]:
    return plant_parameters(BipedParameters.for_plan(default_gait()))


class Slave:
    """One instance through fmpy (FMI 2.0 or 3.0), log captured, by variable names."""

    def __init__(self, path: Path, version: int, name: str = "plant", *,
                 unzipdir: str | None = None, logging: bool = False) -> None:  # fmt: skip
        self.md = read_model_description(str(path))
        self.version = version
        self.var = {v.name: v for v in self.md.modelVariables}
        self.log: list[str] = []
        cls = FMU2Slave if version == 2 else FMU3Slave
        uid = self.md.guid if version == 2 else self.md.instantiationToken
        self.fmu = cls(guid=uid, unzipDirectory=unzipdir or extract(str(path)),
                       modelIdentifier=MODEL, instanceName=name)  # fmt: skip
        if version == 2:

            def log2(env: Any, inst: Any, status: int, cat: Any, msg: bytes) -> None:
                self.log.append(msg.decode())

            cbs = fmi2CallbackFunctions()
            cbs.logger = fmi2CallbackLoggerTYPE(log2)
            cbs.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_calloc)
            cbs.freeMemory = fmi2CallbackFreeMemoryTYPE(_free)
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(cbs))  # formats printf-style messages (pythonfmu's)
            self._cbs = cbs
            self.fmu.instantiate(callbacks=cbs, loggingOn=logging)
        else:

            def log3(env: Any, status: int, cat: Any, msg: bytes) -> None:
                self.log.append(msg.decode())

            self._cb = fmi3LogMessageCallback(log3)
            self.fmu.instantiate(logMessage=self._cb, loggingOn=logging)

    def init(self, params: dict[str, float] | None = None) -> None:
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.set(params or {})
        self.fmu.exitInitializationMode()

    def set(self, values: dict[str, float]) -> None:
        for name, value in values.items():
            vr = [self.var[name].valueReference]
            t = self.var[name].type
            if t in ("Real", "Float64"):
                (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(vr, [value])
            elif t in ("Integer", "Int32"):
                (self.fmu.setInteger if self.version == 2 else self.fmu.setInt32)(
                    vr, [int(value)])
            else:
                self.fmu.setBoolean(vr, [bool(value)])

    def get(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        out = []
        for name in names:
            vr = [self.var[name].valueReference]
            t = self.var[name].type
            if t in ("Real", "Float64"):
                fn = self.fmu.getReal if self.version == 2 else self.fmu.getFloat64
            elif t in ("Integer", "Int32"):
                fn = self.fmu.getInteger if self.version == 2 else self.fmu.getInt32
            else:
                fn = self.fmu.getBoolean
            out.append(float(fn(vr)[0]))
        return np.array(out)

    def step(self, t: float, h: float = H) -> None:
        self.fmu.doStep(t, h)

    # FMU state (FMI 2.0 and 3.0 names)
    def get_state(self) -> Any:
        return self.fmu.getFMUState() if self.version == 3 else self.fmu.getFMUstate()

    def set_state(self, state: Any) -> None:
        (self.fmu.setFMUState if self.version == 3 else self.fmu.setFMUstate)(state)

    def serialize(self, state: Any) -> bytes:
        f = self.fmu
        return bytes(f.serializeFMUState(state) if self.version == 3
                     else f.serializeFMUstate(state))  # fmt: skip

    def deserialize(self, blob: bytes) -> Any:
        f = self.fmu
        return f.deserializeFMUState(blob) if self.version == 3 else f.deSerializeFMUstate(blob)

    def close(self) -> None:
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        self.fmu.freeInstance()


# ---------------------------------------------------------------------------------- fmpy-only env
def _fmpy_only_site(directory: Path) -> Path:
    """A folder of symlinks to fmpy, NumPy and fmpy's own (non-extra) dependencies, found from
    the distributions' metadata."""
    from packaging.requirements import Requirement

    site = directory / "site"
    site.mkdir()
    seen: set[str] = set()
    todo = ["fmpy", "numpy"]
    while todo:
        name = todo.pop()
        key = re.sub(r"[-_.]+", "-", name).lower()
        if key in seen:
            continue
        seen.add(key)
        dist = metadata.distribution(name)
        for f in dist.files or []:
            top = f.parts[0]
            if top == ".." or top.endswith(".pth") or top == "bin":
                continue
            src, dst = Path(str(dist.locate_file(top))), site / top
            if src.exists() and not dst.exists():
                dst.symlink_to(src)
        for r in dist.requires or []:
            req = Requirement(r)
            if req.marker is None or req.marker.evaluate({"extra": ""}):
                todo.append(req.name)
    return site


_ISOLATED = """
import sys
sys.path[:] = [p for p in sys.path if 'site-packages' not in p and 'dist-packages' not in p]
sys.path.append({site!r})
blocked = []
for name in ('mujoco', 'casadi', 'cpmodel', 'fmu', 'pythonfmu'):
    try:
        __import__(name)
    except ImportError:
        blocked.append(name)
print('BLOCKED', ','.join(blocked))
import runpy
sys.argv = ['fmpy_only_host.py', {spec!r}, {out!r}]
runpy.run_path({host!r}, run_name='__main__')
"""


@pytest.fixture(scope="module")
def isolated_runs(fmus: dict[int, dict[str, Path]], tmp_path_factory: pytest.TempPathFactory
                  ) -> dict[tuple[str, int], dict[str, Any]]:  # fmt: skip
    """(stance | walk | walk_cps | walk_preview, FMI version) -> the plant inputs ``u`` and
    outputs ``y`` of the native FMUs run in a host with only fmpy and NumPy
    (tests/fmpy_only_host.py), the modules that could not be imported there, and the wall time
    per macro step."""
    tmp = tmp_path_factory.mktemp("fmpy_only")
    site = _fmpy_only_site(tmp)
    plan = default_gait()
    runs = {}
    for mode, stop in (("stance", STANCE_TIME), *((m, WALK_TIME) for m in WALKS)):
        controller = WALKS.get(mode, "cpt")
        model = "PreviewController" if controller == "preview" else "CapturePointController"
        for v in (2, 3):
            spec = {"fmi_version": v, "plant": str(fmus[v][MODEL]),
                    "plant_parameters": _plan_parameters(),
                    "controller": str(fmus[v][model]) if mode != "stance" else None,
                    "controller_parameters": controller_parameters(controller, plan.params),
                    "inputs": list(BIPED_INPUT_NAMES), "outputs": list(OUTPUTS),
                    "step": H, "stop": stop}  # fmt: skip
            spec_path, out = tmp / f"{mode}{v}.json", tmp / f"{mode}{v}.npz"
            spec_path.write_text(json.dumps(spec))
            code = _ISOLATED.format(site=str(site), spec=str(spec_path), out=str(out),
                                    host=str(Path(__file__).parent / "fmpy_only_host.py"))
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, "-I", "-c", code], capture_output=True,
                                  text=True, cwd=tmp, check=False)  # fmt: skip
            wall = time.perf_counter() - t0
            assert proc.returncode == 0, proc.stderr[-3000:]
            blocked = proc.stdout.split("BLOCKED", 1)[1].split()[0].split(",")
            data = np.load(out)
            runs[mode, v] = {"u": data["u"], "y": data["y"], "blocked": blocked, "wall": wall}
    return runs


@pytest.mark.slow
def test_fmpy_only_environment_cannot_import_mujoco_casadi_cpmodel(
    isolated_runs: dict[tuple[str, int], dict[str, Any]],
) -> None:
    for run in isolated_runs.values():
        assert {"mujoco", "casadi", "cpmodel", "pythonfmu"} <= set(run["blocked"])


@pytest.mark.slow
def test_stance_without_controller_stands(
    isolated_runs: dict[tuple[str, int], dict[str, Any]],
) -> None:
    y = isolated_runs["stance", 2]["y"]
    assert y.shape == (round(STANCE_TIME / H) + 1, len(OUTPUTS))
    col = {n: y[:, k] for k, n in enumerate(OUTPUTS)}
    assert not col["fallen"].any() and col["contact_left"].all() and col["contact_right"].all()
    # standing at rest, the estimated COM at the stance midpoint (0, 0)
    assert np.max(np.abs(col["com_x"])) < 1e-6 and np.max(np.abs(col["com_y"])) < 1e-6
    assert np.max(np.abs(col["com_vx"])) < 1e-6 and np.max(np.abs(col["torso_tilt"])) < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("mode", list(WALKS))
def test_every_native_controller_walks_the_native_biped(
    isolated_runs: dict[tuple[str, int], dict[str, Any]], mode: str
) -> None:
    run = isolated_runs[mode, 2]
    col = {n: run["y"][:, k] for k, n in enumerate(OUTPUTS)}
    u = {n: run["u"][:, k] for k, n in enumerate(BIPED_INPUT_NAMES)}
    assert not col["fallen"].any()
    assert set(np.unique(u["support"])) == {0.0, 1.0, 2.0}  # double support and both feet
    # three steps of 0.1 m: the COM has moved forward with the plan (about 0.25 m at 3.2 s)
    assert 0.15 < col["com_x"][-1] < 0.35
    assert (~col["contact_left"].astype(bool)).any() and (~col["contact_right"].astype(bool)).any()


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["stance", *WALKS])
def test_fmi3_equals_fmi2_bit_for_bit(isolated_runs: dict[tuple[str, int], dict[str, Any]],
                                      mode: str) -> None:  # fmt: skip
    a, b = isolated_runs[mode, 2], isolated_runs[mode, 3]
    np.testing.assert_array_equal(a["u"], b["u"])
    np.testing.assert_array_equal(a["y"], b["y"])


def _plant_run(inputs: np.ndarray) -> np.ndarray:
    """The in-process :class:`BipedPlant` (the same C through ctypes) stepped with the FMU
    run's inputs; rows in the FMU's output order."""
    plant = BipedPlant(BipedParameters.for_plan(default_gait()))

    def row() -> list[float]:
        o = plant.outputs()
        return [*o.com, *o.com_vel, *o.zmp, *o.cp, plant.torso_tilt(), o.fallen,
                o.contact_left, o.contact_right]  # fmt: skip

    rows = [row()]
    for u in inputs:
        plant.step(H, dict(zip(BIPED_INPUT_NAMES, u, strict=True)))
        rows.append(row())
    return np.array(rows, dtype=float)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["stance", *WALKS])
def test_native_fmu_equals_the_python_plant_bit_for_bit(
    isolated_runs: dict[tuple[str, int], dict[str, Any]], mode: str
) -> None:
    """The FMU in the fmpy-only host and cpmodel.biped.BipedPlant in this process run the same
    C on the same libmujoco: every output, every period, bit for bit."""
    run = isolated_runs[mode, 2]
    np.testing.assert_array_equal(_plant_run(run["u"]), run["y"])


# ---------------------------------------------------------------------------------- the FMU files
@pytest.mark.parametrize("version", [2, 3])
def test_validate_fmu_clean(fmus: dict[int, dict[str, Path]], version: int) -> None:
    path = fmus[version][MODEL]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    cs = md.coSimulation
    assert cs.needsExecutionTool is False
    assert cs.canGetAndSetFMUstate is True and cs.canSerializeFMUstate is True
    if version == 2:
        from fmu.build import model_description_problems

        xml = zipfile.ZipFile(path).read("modelDescription.xml")
        assert model_description_problems(xml, MODEL) == []


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_layout_resources_licences_sources(unzipped: dict[int, Path], version: int) -> None:
    root = unzipped[version]
    plat = "linux64" if version == 2 else "x86_64-linux"
    assert (root / "resources" / "biped.xml").read_text() == biped_xml()
    lib = native.mujoco_library()
    assert (root / "binaries" / plat / lib.name).read_bytes() == lib.read_bytes()
    lic = root / "documentation" / "licenses"
    assert "Apache License" in (lic / "mujoco-LICENSE").read_text()
    assert (lic / "mujoco-LICENSES_THIRD_PARTY.md").is_file()
    assert sorted(p.name for p in (root / "binaries").iterdir()) == [plat]  # no win64
    src = root / "sources"
    for name in ("cpw_biped.c", "cpw_biped.h", "cpw_biped_config.h", "cpw_biped_functions.c",
                 "biped_plant.c", "cpw_core.c", "mujoco/mujoco.h"):  # fmt: skip
        assert (src / name).is_file(), name
    assert compile_command(MODEL, fmi_version=version) in (src / "BUILD.txt").read_text()
    if version == 3:
        bd = ET.parse(src / "buildDescription.xml").getroot()
        libs = [e.get("name") for e in bd.iter("Library")]
        assert "mujoco" in libs and [e.get("name") for e in bd.iter("IncludeDirectory")] == ["."]


def test_start_values_and_variables_equal_the_pythonfmu_fmu(
    fmus: dict[int, dict[str, Path]], pythonfmu_biped: Path
) -> None:
    native_md = read_model_description(str(fmus[2][MODEL]))
    python_md = read_model_description(str(pythonfmu_biped))

    def rows(md: Any) -> list[tuple[Any, ...]]:
        return [(v.name, v.valueReference, v.causality, v.type, v.unit, v.description,
                 None if v.start is None else float(v.start == "true" if v.type == "Boolean"
                                                    else v.start))
                for v in md.modelVariables]  # fmt: skip

    assert rows(native_md) == rows(python_md)
    md3 = read_model_description(str(fmus[3][MODEL]))
    starts3 = {v.name: float(v.start) for v in md3.modelVariables if v.name in start_values(MODEL)}
    assert starts3 == start_values(MODEL) and starts3  # the foot inputs at the stance
    feet = [(n, v) for n, v in zip(BIPED_INPUT_NAMES, BIPED_INPUT_START, strict=True)
            if n.startswith("foot")]  # fmt: skip
    assert [starts3.get(n, 0.0) for n, _ in feet] == [v for _, v in feet]


@pytest.mark.parametrize("version", [2, 3])
def test_binary_needs_only_mujoco_libc_libm_runpath_origin(unzipped: dict[int, Path],
                                                            version: int) -> None:  # fmt: skip
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("readelf not installed")
    plat = "linux64" if version == 2 else "x86_64-linux"
    lib = unzipped[version] / "binaries" / plat / f"{MODEL}.so"
    dyn = subprocess.run([readelf, "-d", str(lib)], capture_output=True, text=True,
                         check=True).stdout  # fmt: skip
    needed = {line.split("[")[1].split("]")[0] for line in dyn.splitlines() if "(NEEDED)" in line}
    assert needed == {native.mujoco_library().name, "libc.so.6", "libm.so.6"}
    runpath = [line.split("[")[1].split("]")[0] for line in dyn.splitlines()
               if "(RUNPATH)" in line or "(RPATH)" in line]  # fmt: skip
    assert runpath == ["$ORIGIN"]
    table = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True,
                           text=True, check=True).stdout  # fmt: skip
    exported = [line.split()[-1] for line in table.splitlines() if line.strip()]
    assert exported and all(n.startswith(f"fmi{version}") for n in exported), exported


def test_win64_is_skipped_for_the_biped(tmp_path: Path) -> None:
    """win64=True (an error without the cross compiler for the other models) builds the
    BipedPlant without a Windows binary: there is no Windows MuJoCo here."""
    from fmu.native_build import build_native_fmu

    path = build_native_fmu(MODEL, tmp_path, win64=True)
    names = zipfile.ZipFile(path).namelist()
    assert f"binaries/linux64/{MODEL}.so" in names
    assert not any(n.startswith("binaries/win64") for n in names)


def test_state_size_is_generated_from_the_model(unzipped: dict[int, Path]) -> None:
    header = (unzipped[2] / "sources" / "cpw_model.h").read_text()
    mj, total = biped_state_sizes()
    assert f"#define CPW_BIPED_MJ_STATE_SIZE {mj}\n" in header
    assert f"#define CPW_BIPED_STATE_SIZE {total}\n" in header
    assert total == BipedPlant(BipedParameters()).state_size


@pytest.mark.slow
def test_documented_compile_command_rebuilds_the_binary(unzipped: dict[int, Path],
                                                        tmp_path: Path) -> None:  # fmt: skip
    for version in (2, 3):
        root = tmp_path / f"v{version}"
        shutil.copytree(unzipped[version], root)
        plat = "linux64" if version == 2 else "x86_64-linux"
        (root / "binaries" / plat / f"{MODEL}.so").unlink()
        proc = subprocess.run(compile_command(MODEL, fmi_version=version), shell=True,
                              cwd=root / "sources", capture_output=True, text=True,
                              check=False)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert (root / "binaries" / plat / f"{MODEL}.so").is_file()


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
def test_valgrind_c_host_no_leak_no_error_in_the_fmu(unzipped: dict[int, Path],
                                                     tmp_path: Path) -> None:  # fmt: skip
    """tests/c_host/biped_host.c (no Python in the process): instantiate, settle, step, FMU
    state round trip, reset, step again, free; memcheck finds no block lost and no error
    in the FMU or MuJoCo. (glibc's loader reads the RUNPATH string "$ORIGIN" with a word-wide
    strncmp that memcheck reports inside ld.so, dl-load.c; those reports are not ours.)"""
    host = tmp_path / "biped_host"
    src = Path(__file__).parent / "c_host" / "biped_host.c"
    from fmu.native_build import NATIVE_SOURCE_DIR

    subprocess.run(["cc", "-O1", "-g", "-std=c99", "-Wall", "-I", str(NATIVE_SOURCE_DIR / "fmi2"),
                    "-o", str(host), str(src), "-ldl"], check=True)  # fmt: skip
    root = unzipped[2]
    md = read_model_description(str(root / "modelDescription.xml"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    cmd = ["valgrind", "--leak-check=full", "--errors-for-leak-kinds=definite",
           str(host), str(root / "binaries" / "linux64" / f"{MODEL}.so"), md.guid,
           (root / "resources").as_uri(), "1", "30", str(vr["com_x"]),
           str(vr["push_force_x"])]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env={}, check=False,
                          timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    com = [float(x) for x in proc.stdout.split()]
    assert len(com) == 2 and com[0] == com[1]  # after reset: the same run bit for bit
    assert "definitely lost: 0 bytes" in proc.stderr and "indirectly lost: 0 bytes" in proc.stderr
    records = re.split(r"\n==\d+== *\n", proc.stderr)
    errors = [r for r in records if re.search(r"== (Invalid|Conditional|Use of uninitialised|"
                                              r"Syscall param|Mismatched|Source and dest)", r)]
    assert len(errors) <= 8 and not [r for r in errors if "dl-load.c" not in r], errors


# ---------------------------------------------------------------------------------- FMI behaviour
@pytest.mark.parametrize("version", [2, 3])
def test_fmu_state_round_trip_continues_bit_for_bit(fmus: dict[int, dict[str, Path]],
                                                    version: int) -> None:  # fmt: skip
    s = Slave(fmus[version][MODEL], version)
    s.init(_plan_parameters())
    t = 0.0
    s.set({"push_force_y": 40.0})
    for _ in range(150):
        s.step(t)
        t += H
    blob = s.serialize(s.get_state())

    def continue_from_150(slave: Slave) -> np.ndarray:
        rows = []
        for k in range(150, 250):
            slave.step(k * H)
            rows.append(slave.get(OUTPUTS))
        return np.array(rows)

    ref = continue_from_150(s)
    # restore the deserialized state and continue: the same outputs bit for bit
    s.set_state(s.deserialize(blob))
    np.testing.assert_array_equal(continue_from_150(s), ref)
    # into a second instance with the same parameters
    s2 = Slave(fmus[version][MODEL], version, "second")
    s2.init(_plan_parameters())
    s2.set_state(s2.deserialize(blob))
    np.testing.assert_array_equal(continue_from_150(s2), ref)
    s.close()
    s2.close()


def _crc_fix(blob: bytes) -> bytes:
    """The CRC-32 of a cpwalk state (cpw_core.c: offset 12, computed with crc = 0)."""
    b = bytearray(blob)
    b[12:16] = b"\0\0\0\0"
    b[12:16] = (zlib.crc32(bytes(b)) & 0xFFFFFFFF).to_bytes(4, sys.byteorder)
    return bytes(b)


BAD_PARAMETERS = [
    ("com_height", 0.5), ("com_height", float("nan")), ("gravity", 0.0), ("gravity", 31.0),
    ("com_bias_x", 0.6), ("com_bias_y", -0.7), ("foot_length", 0.3), ("foot_width", -0.1),
    ("step_width", 0.5), ("step_width", 0.1),
]  # fmt: skip


@pytest.mark.parametrize(("name", "value"), BAD_PARAMETERS, ids=[f"{n}={v}" for n, v in
                                                                  BAD_PARAMETERS])  # fmt: skip
def test_bad_parameter_is_an_error_with_the_pythonfmu_message(
    fmus: dict[int, dict[str, Path]], pythonfmu_biped: Path, name: str, value: float
) -> None:
    logs = {}
    for key, (path, version) in {"python": (pythonfmu_biped, 2), "native2": (fmus[2][MODEL], 2),
                                 "native3": (fmus[3][MODEL], 3)}.items():  # fmt: skip
        s = Slave(path, version, key)
        with pytest.raises(FMICallException) as exc:
            s.init({name: value})
        assert "status 3" in str(exc.value), exc.value  # fmi2Error / fmi3Error
        logs[key] = [m for m in s.log if "invalid parameter" in m]
        assert logs[key] and f"`{name}`" in logs[key][0], s.log
        s.close()
    assert logs["native2"] == logs["native3"] == logs["python"]


@pytest.mark.parametrize("version", [2, 3])
def test_bad_inputs_are_errors_outputs_kept(fmus: dict[int, dict[str, Path]],
                                            version: int) -> None:  # fmt: skip
    s = Slave(fmus[version][MODEL], version)
    s.init()
    s.step(0.0)
    before = s.get(OUTPUTS)
    for bad, word in (({"zmp_cmd_x": float("nan")}, "zmp_cmd_x = nan"),
                      ({"foot_left_yaw": float("inf")}, "foot_left_yaw = inf"),
                      ({"support": 3}, "`support`"), ({"push_force_x": 2e4}, "push_force")):
        start = {n: v for n, v in zip(BIPED_INPUT_NAMES, BIPED_INPUT_START, strict=True)}
        s.set(bad)
        s.log.clear()
        with pytest.raises(FMICallException):
            s.step(H)
        assert any(word in m and "step refused" in m for m in s.log), s.log
        np.testing.assert_array_equal(s.get(OUTPUTS), before)
        s.set({k: start[k] for k in bad})
    s.step(H)  # finite inputs again: the step runs
    s.close()


@pytest.mark.parametrize("version", [2, 3])
def test_bad_step_sizes_are_refused(fmus: dict[int, dict[str, Path]], version: int) -> None:
    s = Slave(fmus[version][MODEL], version)
    s.init()
    for h, word in ((0.0015, "positive multiple of the control period"),
                    (2.0, "maximum step")):  # fmt: skip
        s.log.clear()
        with pytest.raises(FMICallException):
            s.step(0.0, h)
        assert any(word in m for m in s.log), s.log
    s.step(0.0, 0.005)  # 5 periods
    s.close()


@pytest.mark.parametrize("version", [2, 3])
def test_unstable_physics_refuses_later_steps_until_a_state_is_restored(
    fmus: dict[int, dict[str, Path]], version: int, tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo's warning handler appends to ./MUJOCO_LOG.TXT
    s = Slave(fmus[version][MODEL], version)
    s.init()
    good = s.get_state()
    blob = bytearray(s.serialize(good))
    # a plant state with an absurd joint velocity: MuJoCo's bad-acceleration check trips
    _, total = biped_state_sizes()
    # biped_plant.c's blob at the end of the state: double plant[total]; int; char[512]
    start = len(blob) - (total * 8 + 520)
    q = np.frombuffer(bytes(blob[start:start + total * 8]), dtype=np.float64).copy()
    # mjSTATE_INTEGRATION: time, qpos (19), qvel; 1e9 rad/s: below MuJoCo's mjMAXVAL (1e10,
    # above which mj_checkVel resets the data with mjWARN_BADQVEL), the accelerations blow up
    q[1 + 19 + 7] = 1e9
    blob[start:start + total * 8] = q.tobytes()
    s.set_state(s.deserialize(_crc_fix(bytes(blob))))
    s.log.clear()
    with pytest.raises(FMICallException):
        s.step(0.0)
    assert any("unstable" in m for m in s.log), s.log
    s.log.clear()
    with pytest.raises(FMICallException):
        s.step(0.0)
    assert any("restore an FMU state or reset" in m for m in s.log), s.log
    s.set_state(good)
    s.step(0.0)  # a good state restored: stepping again
    s.close()


def test_missing_or_unloadable_resources_are_errors_not_crashes(
    fmus: dict[int, dict[str, Path]], tmp_path: Path
) -> None:
    for version in (2, 3):
        d = tmp_path / f"no_mjcf{version}"
        with zipfile.ZipFile(fmus[version][MODEL]) as zf:
            zf.extractall(d)
        (d / "resources" / "biped.xml").unlink()
        s = Slave(fmus[version][MODEL], version, unzipdir=str(d))
        with pytest.raises(FMICallException):
            s.init()
        assert any("cannot load the MJCF" in m and "biped.xml" in m for m in s.log), s.log
        with pytest.raises(FMICallException):
            s.step(0.0)
        s.close()
        (d / "resources" / "biped.xml").write_text("<mujoco><worldbody>")  # not MJCF
        s = Slave(fmus[version][MODEL], version, unzipdir=str(d))
        with pytest.raises(FMICallException):
            s.init()
        assert any("cannot load the MJCF" in m for m in s.log), s.log
        s.close()


def test_resource_uri_with_escapes_is_decoded(fmus: dict[int, dict[str, Path]],
                                             tmp_path: Path) -> None:  # fmt: skip
    """fmpy passes file:///.../with%20space%25/resources: the core decodes it."""
    for version in (2, 3):
        d = tmp_path / f"with space% é {version}"
        with zipfile.ZipFile(fmus[version][MODEL]) as zf:
            zf.extractall(d)
        s = Slave(fmus[version][MODEL], version, unzipdir=str(d))
        s.init()
        s.step(0.0)
        s.close()


def test_rebuild_with_equal_parameters_and_reset_keep_the_settled_state(
    fmus: dict[int, dict[str, Path]],
) -> None:
    """A rebuild with equal parameters (leaving Initialization Mode after reading outputs in
    it) and a re-initialization after fmi2Reset restore the kept settled state instead of
    settling again (the FMU logs which, with logging on), to the bit; the times are printed
    (settling takes ~0.2 s; the kept state ~0.1 ms)."""
    s = Slave(fmus[2][MODEL], 2, logging=True)
    f = s.fmu
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    s.set(_plan_parameters())
    init_outputs = s.get(OUTPUTS)  # builds (settles) in Initialization Mode
    settled = [m for m in s.log if "settled the robot standing" in m]
    assert len(settled) == 1, s.log
    t0 = time.perf_counter()
    f.exitInitializationMode()  # equal parameters: the kept settled state
    rebuild = time.perf_counter() - t0
    np.testing.assert_array_equal(s.get(OUTPUTS), init_outputs)
    for k in range(50):
        s.step(k * H)
    f.reset()
    t0 = time.perf_counter()
    s.init(_plan_parameters())
    after_reset = time.perf_counter() - t0
    np.testing.assert_array_equal(s.get(OUTPUTS), init_outputs)
    assert [m for m in s.log if "settled the robot standing" in m] == settled  # no re-settling
    assert sum("the kept settled state (no settling)" in m for m in s.log) >= 2
    print(f"rebuild with equal parameters {rebuild * 1e3:.2f} ms, after reset "
          f"{after_reset * 1e3:.2f} ms")
    s.close()


@pytest.mark.slow
def test_pythonfmu_and_native_biped_agree(fmus: dict[int, dict[str, Path]],
                                          pythonfmu_biped: Path) -> None:  # fmt: skip
    """0.5 s with a push: the pythonfmu slave (Python plant on the C layer) and the native FMU
    (the same C, no Python) agree bit for bit."""
    runs = []
    for path in (pythonfmu_biped, fmus[2][MODEL]):
        s = Slave(path, 2)
        s.init(_plan_parameters())
        s.set({"push_force_x": 30.0})
        rows = [s.get(OUTPUTS)]
        for k in range(500):
            s.step(k * H)
            rows.append(s.get(OUTPUTS))
        s.close()
        runs.append(np.array(rows))
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.slow
def test_native_biped_ssps_run_in_libcosim_and_the_master(
    fmus: dict[int, dict[str, Path]], tmp_path: Path
) -> None:
    pytest.importorskip("libcosimpy")
    from fmu.libcosim import run_ssp_libcosim
    from fmu.ssp import run_ssp
    from fmu.systems import write_system_ssps

    paths = {p.stem: p for p in write_system_ssps(tmp_path, fmus[2])}
    assert set(paths) == {"cpt_biped", "cps_biped", "preview_biped", "cpt_biped_push",
                          "cps_biped_push"}
    stop = 0.5
    names = [("plant", n) for n in OUTPUTS[:9]]
    paths3 = {p.stem: p for p in write_system_ssps(tmp_path / "v3", fmus[3])}
    for system in sorted(paths):  # every controller against the native BipedPlant
        lc = run_ssp_libcosim(paths[system], stop, H, names)
        got = run_ssp(paths[system], ordering="jacobi", stop_time=stop)
        got3 = run_ssp(paths3[system], ordering="jacobi", stop_time=stop)
        errs = {}
        for key in lc:
            if key != "time":
                errs[key] = float(np.max(np.abs(lc[key] - got.columns[key])))
                # FMI 3.0 system in the master: the same numbers as the FMI 2.0 one
                np.testing.assert_array_equal(got3.columns[key], got.columns[key], err_msg=key)
        print(f"{system} (native): libcosim vs master (Jacobi) max |diff| = "
              f"{max(errs.values()):.3g}")
        assert max(errs.values()) <= BIPED_SSP_TOL, (system, errs)
