"""The win64 binaries of the native FMUs (fmu.win64, issue 12 item 6), checked two ways:

* statically: each DLL is a PE32+ x86-64 file whose export table holds exactly the FMI 2.0
  common and co-simulation functions, the same names the linux64 library exports, and which
  imports only Windows system DLLs (it loads without a mingw runtime);
* by running it: tests/c_host/cpw_host.c, cross-compiled to a Windows executable, co-simulates
  the win64 controller and LIP DLLs under wine, and the trajectory equals the linux64 one of
  the same C host and sources to ``WIN_TOL``.

Needs the mingw-w64 cross compiler (``apt-get install gcc-mingw-w64-x86-64``) and, for the run,
wine64 (``apt-get install wine64``); .ci/run installs both.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cpmodel.codegen import CompilerUnavailableError
from fmu import native_build
from fmu.native_build import NATIVE_MODELS, NATIVE_SOURCE_DIR
from fmu.win64 import (
    FMI2_CS_FUNCTIONS,
    WIN64_COMPILER,
    check_win64_binary,
    pe_exports,
    pe_imports,
    win64_compiler,
)

pytestmark = [
    pytest.mark.fmu,
    pytest.mark.skipif(win64_compiler() is None,
                       reason=f"needs the mingw-w64 cross compiler {WIN64_COMPILER}"),
]  # fmt: skip

#: Linux and Windows trajectories of the same sources [m]: the only difference is the C
#: library's exp/sin/cos/sqrt (glibc vs. msvcrt, each within an ulp), which the stable closed
#: loop does not amplify; measured 1.2e-15 over the 6.8 s benchmark walk.
WIN_TOL = 1e-12
H = 0.001


def _wine() -> str | None:
    return shutil.which("wine64") or next(
        (p for p in ("/usr/lib/wine/wine64", "/usr/lib64/wine/wine64") if os.access(p, os.X_OK)),
        None)  # fmt: skip


@pytest.fixture(scope="module")
def unzipped(native_fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = {}
    for model in NATIVE_MODELS:
        d = tmp_path_factory.mktemp(f"win64_{model}")
        with zipfile.ZipFile(native_fmu_dir / f"{model}.fmu") as zf:
            zf.extractall(d)
        out[model] = d
    return out


def _linux_exports(lib: Path) -> set[str]:
    proc = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True,
                          text=True, check=True)  # fmt: skip
    return {line.split()[-1] for line in proc.stdout.splitlines() if line.split()}


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_dll_exports_the_fmi2_interface_of_the_linux_library(
    unzipped: dict[str, Path], model: str
) -> None:
    dll = unzipped[model] / "binaries" / "win64" / f"{model}.dll"
    so = unzipped[model] / "binaries" / "linux64" / f"{model}.so"
    assert dll.is_file() and so.is_file()
    check_win64_binary(dll)
    exports = set(pe_exports(dll))
    assert exports == set(FMI2_CS_FUNCTIONS)
    assert len(FMI2_CS_FUNCTIONS) == 34  # the standard: 25 common + 9 co-simulation functions
    assert exports == {s for s in _linux_exports(so) if s.startswith("fmi2")}
    assert {d.lower() for d in pe_imports(dll)} <= {"kernel32.dll", "msvcrt.dll"}


def test_check_rejects_what_is_not_an_fmu_dll(unzipped: dict[str, Path], tmp_path: Path) -> None:
    model = "LipPlant"
    with pytest.raises(CompilerUnavailableError, match="not a PE32\\+ x86-64"):
        check_win64_binary(unzipped[model] / "binaries" / "linux64" / f"{model}.so")
    # a DLL that misses an FMI function and exports another name
    src = tmp_path / "bad.c"
    src.write_text("__declspec(dllexport) int fmi2DoStep(void) { return 0; }\n"
                   "__declspec(dllexport) int helper(void) { return 1; }\n")  # fmt: skip
    dll = tmp_path / "bad.dll"
    subprocess.run([WIN64_COMPILER, "-shared", "-o", str(dll), str(src)], check=True)
    with pytest.raises(CompilerUnavailableError, match=r"missing \['fmi2CancelStep'.*"
                                                        r"unexpected \['helper'\]"):
        check_win64_binary(dll)


def test_build_line_of_the_sources_makes_the_same_dll(
    unzipped: dict[str, Path], tmp_path: Path
) -> None:
    """sources/BUILD.txt's mingw-w64 line, run in a copy of the unzipped FMU, builds a DLL
    with the interface of the shipped one (the LIP: seconds; the controllers need minutes)."""
    model = "LipPlant"
    root = tmp_path / model
    shutil.copytree(unzipped[model], root)
    shutil.rmtree(root / "binaries" / "win64")
    (root / "binaries" / "win64").mkdir()
    line = next(ln.strip() for ln in (root / "sources" / "BUILD.txt").read_text().splitlines()
                if ln.strip().startswith(WIN64_COMPILER))  # fmt: skip
    proc = subprocess.run(line, shell=True, cwd=root / "sources", capture_output=True,
                          text=True, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    dll = root / "binaries" / "win64" / f"{model}.dll"
    check_win64_binary(dll)
    assert set(pe_exports(dll)) == set(pe_exports(unzipped[model] / "binaries" / "win64"
                                                  / f"{model}.dll"))  # fmt: skip


def test_win64_required_without_the_cross_compiler(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(native_build, "win64_compiler", lambda: None)
    with pytest.raises(CompilerUnavailableError, match="win64=True needs the mingw-w64"):
        native_build.build_native_fmu("LipPlant", tmp_path, win64=True)


@pytest.fixture(scope="module")
def hosts(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """tests/c_host/cpw_host.c built for Linux and cross-compiled for Windows."""
    d = tmp_path_factory.mktemp("hosts")
    src = Path(__file__).parent / "c_host" / "cpw_host.c"
    inc = str(NATIVE_SOURCE_DIR / "fmi2")
    out = {"linux64": d / "cpw_host", "win64": d / "cpw_host.exe"}
    for cc, exe, extra in (("cc", out["linux64"], ["-ldl"]),
                           (WIN64_COMPILER, out["win64"], [])):  # fmt: skip
        proc = subprocess.run([cc, "-O2", "-std=c99", "-Wall", "-I", inc, "-o", str(exe),
                               str(src), *extra], capture_output=True, text=True,
                              check=False)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
    assert {d.lower() for d in pe_imports(out["win64"])} <= {"kernel32.dll", "msvcrt.dll"}
    return out


def _host_run(cmd: list[str], env: dict[str, str]) -> np.ndarray:
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False,
                          timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    return np.loadtxt(proc.stdout.splitlines(), delimiter=",")


@pytest.mark.slow
@pytest.mark.skipif(_wine() is None, reason="needs wine64 to run the Windows binaries")
@pytest.mark.parametrize("controller", ["CapturePointController", "PreviewController"])
def test_dlls_walk_under_wine_as_the_linux_libraries(
    unzipped: dict[str, Path], hosts: dict[str, Path], tmp_path: Path, controller: str
) -> None:
    from fmpy import read_model_description

    plant = "LipPlant"
    guids = {m: read_model_description(str(unzipped[m])).guid for m in (controller, plant)}
    stop = 6.8
    rows = {}
    for plat, suffix in (("linux64", ".so"), ("win64", ".dll")):
        libs = {m: str(unzipped[m] / "binaries" / plat / f"{m}{suffix}")
                for m in (controller, plant)}  # fmt: skip
        cmd = [str(hosts[plat]), "run", libs[controller], guids[controller], libs[plant],
               guids[plant], repr(stop), repr(H)]  # fmt: skip
        env: dict[str, str] = {}
        if plat == "win64":
            wine = _wine()
            assert wine is not None
            cmd.insert(0, wine)
            env = {"WINEPREFIX": str(tmp_path / "wine"), "WINEDEBUG": "-all",
                   "HOME": str(tmp_path), "PATH": os.environ.get("PATH", "")}  # fmt: skip
        rows[plat] = _host_run(cmd, env)
    lin, win = rows["linux64"], rows["win64"]
    assert lin.shape == win.shape == (round(stop / H) + 1, 28)
    assert np.all(np.isfinite(win))
    assert np.max(np.abs(win - lin)) <= WIN_TOL
    # the walk went somewhere (not a trivial agreement): the COM travelled most of the
    # benchmark plan's 0.45 m and the last phase is the final double support
    assert win[-1, 18] - win[0, 18] > 0.4
    assert win[-1, 27] == win[:, 27].max() > 4
