"""The win64 binaries of the native FMUs (fmu.win64, issue 12 item 6), checked two ways:

* statically: each DLL is a PE32+ x86-64 file whose export table holds exactly the FMI
  functions of its version (FMI 2.0: the common and co-simulation functions; FMI 3.0: all of
  fmi3Functions.h), the same names the Linux library exports, and which imports only Windows
  system DLLs (it loads without a mingw runtime);
* by running it: tests/c_host/cpw_host.c, cross-compiled to a Windows executable, co-simulates
  the win64 controller and LIP DLLs under wine, and the trajectory equals the linux64 one of
  the same C host and sources to ``WIN_TOL``; tests/c_host/cpw_host3.c does the same for the
  FMI 3.0 DLLs (every function resolved, steps, a serialized state restored bit for bit).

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
from fmu.interface import variables_of
from fmu.native_build import LIBC_MODELS, NATIVE_SOURCE_DIR, build_native_fmus
from fmu.win64 import (
    FMI2_CS_FUNCTIONS,
    WIN64_COMPILER,
    check_win64_binary,
    fmi_functions,
    pe_exports,
    pe_imports,
    win64_compiler,
    win64_platform,
)
from tests.conftest import unzip_fmus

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
def unzipped(native_unzipped: dict[str, Path]) -> dict[str, Path]:
    """The session's FMI 2.0 native FMUs (built with win64 when the cross compiler exists)."""
    return native_unzipped


@pytest.fixture(scope="module")
def unzipped3(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The FMI 3.0 native FMUs with their x86_64-windows DLLs (the generated code's objects
    come from the cache of the FMI 2.0 builds)."""
    out = tmp_path_factory.mktemp("fmi3_win")
    build_native_fmus(out, fmi_version=3, win64=True)
    return unzip_fmus(out / "native3", tmp_path_factory, "win64_fmi3")


def _linux_exports(lib: Path) -> set[str]:
    proc = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True,
                          text=True, check=True)  # fmt: skip
    return {line.split()[-1] for line in proc.stdout.splitlines() if line.split()}


@pytest.mark.parametrize("model", LIBC_MODELS)  # BipedPlant: Linux only (links MuJoCo)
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


@pytest.mark.parametrize("model", LIBC_MODELS)
def test_fmi3_dll_exports_every_fmi3_function_as_the_linux_library(
    unzipped3: dict[str, Path], model: str
) -> None:
    dll = unzipped3[model] / "binaries" / win64_platform(3) / f"{model}.dll"
    so = unzipped3[model] / "binaries" / "x86_64-linux" / f"{model}.so"
    assert win64_platform(3) == "x86_64-windows" and dll.is_file() and so.is_file()
    check_win64_binary(dll, fmi_version=3)
    exports = set(pe_exports(dll))
    assert exports == set(fmi_functions(3))
    assert {"fmi3InstantiateCoSimulation", "fmi3DoStep", "fmi3GetFloat64",
            "fmi3SerializeFMUState"} <= exports  # the header was parsed
    assert exports == {s for s in _linux_exports(so) if s.startswith("fmi3")}
    with pytest.raises(CompilerUnavailableError, match=r"FMI 2\.0 interface"):
        check_win64_binary(dll, fmi_version=2)  # the other version's table: refused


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
    src3 = Path(__file__).parent / "c_host" / "cpw_host3.c"
    inc3 = str(NATIVE_SOURCE_DIR / "fmi3")
    out = {"linux64": d / "cpw_host", "win64": d / "cpw_host.exe",
           "x86_64-linux": d / "cpw_host3", "x86_64-windows": d / "cpw_host3.exe"}  # fmt: skip
    for cc, exe, source, include, extra in (
        ("cc", out["linux64"], src, inc, ["-ldl"]),
        (WIN64_COMPILER, out["win64"], src, inc, []),
        ("cc", out["x86_64-linux"], src3, inc3, ["-ldl"]),
        (WIN64_COMPILER, out["x86_64-windows"], src3, inc3, []),
    ):
        proc = subprocess.run([cc, "-O2", "-std=c99", "-Wall", "-I", include, "-o", str(exe),
                               str(source), *extra], capture_output=True, text=True,
                              check=False)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
    assert {d.lower() for d in pe_imports(out["win64"])} <= {"kernel32.dll", "msvcrt.dll"}
    return out


def _host_run(cmd: list[str], env: dict[str, str]) -> np.ndarray:
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False,
                          timeout=300)  # fmt: skip
    assert proc.returncode == 0, (proc.stdout[-500:], proc.stderr[-2000:])
    return np.loadtxt(proc.stdout.splitlines(), delimiter=",")


def _wine_env(tmp_path: Path) -> dict[str, str]:
    return {"WINEPREFIX": str(tmp_path / "wine"), "WINEDEBUG": "-all", "HOME": str(tmp_path),
            "PATH": os.environ.get("PATH", "")}  # fmt: skip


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
            cmd.insert(0, str(_wine()))
            env = _wine_env(tmp_path)
        rows[plat] = _host_run(cmd, env)
    lin, win = rows["linux64"], rows["win64"]
    assert lin.shape == win.shape == (round(stop / H) + 1, 28)
    assert np.all(np.isfinite(win))
    assert np.max(np.abs(win - lin)) <= WIN_TOL
    # the walk went somewhere (not a trivial agreement): the COM travelled most of the
    # benchmark plan's 0.45 m and the last phase is the final double support
    assert win[-1, 18] - win[0, 18] > 0.4
    assert win[-1, 27] == win[:, 27].max() > 4


@pytest.mark.slow
@pytest.mark.skipif(_wine() is None, reason="needs wine64 to run the Windows binaries")
def test_fmi3_dlls_run_under_wine_as_the_linux_libraries(
    unzipped3: dict[str, Path], hosts: dict[str, Path], tmp_path: Path
) -> None:
    """tests/c_host/cpw_host3.c on the FMI 3.0 DLLs under wine: every fmi3Functions.h
    function resolves with GetProcAddress, model exchange is refused, 2000 steps, and the
    serialized state restores the continuation bit for bit (the host's exit status 0); the
    printed values equal the Linux library's to WIN_TOL."""
    from fmpy import read_model_description

    names = list(fmi_functions(3))
    for model, out, setting, value in (("LipPlant", "com_x", "com_vx0", 0.3),
                                       ("CapturePointController", "cp_ref_x", "step_length",
                                        0.12)):  # fmt: skip
        vr = {v.name: i for i, (v, _) in enumerate(variables_of(model))}
        token = read_model_description(str(unzipped3[model])).guid
        values = {}
        for plat, suffix in (("x86_64-linux", ".so"), ("x86_64-windows", ".dll")):
            lib = unzipped3[model] / "binaries" / plat / f"{model}{suffix}"
            cmd = [str(hosts[plat]), str(lib), token, "1000", str(vr[out]), str(vr[setting]),
                   repr(value), *names]  # fmt: skip
            env: dict[str, str] = {}
            if plat == "x86_64-windows":
                cmd.insert(0, str(_wine()))
                env = _wine_env(tmp_path)
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False,
                                  timeout=300)  # fmt: skip
            assert proc.returncode == 0, (model, plat, proc.stdout, proc.stderr[-2000:])
            values[plat] = np.array([float(x) for x in proc.stdout.split()])
        lin, win = values["x86_64-linux"], values["x86_64-windows"]
        assert lin.shape == win.shape == (3,) and lin[0] != lin[1]
        assert np.max(np.abs(win - lin)) <= WIN_TOL, (model, win - lin)


def test_rebuild_takes_the_dll_from_the_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                              ) -> None:  # fmt: skip
    """The DLL is cached like the Linux library: a rebuild from equal sources runs no cross
    compiler and ships the same bytes."""
    (tmp_path / "cache").mkdir()
    monkeypatch.setattr(native_build, "cache_dir", lambda: tmp_path / "cache")
    crosses: list[list[str]] = []
    real_run = subprocess.run

    def counting_run(cmd: list[str], *args: object, **kwargs: object) -> object:
        if cmd and str(cmd[0]).endswith(WIN64_COMPILER) and "--version" not in cmd:
            crosses.append(cmd)  # a compile (not the version query of the cache key)
        return real_run(cmd, *args, **kwargs)  # type: ignore[call-overload]

    monkeypatch.setattr(native_build.subprocess, "run", counting_run)
    dll = "binaries/win64/LipPlant.dll"
    first = native_build.build_native_fmu("LipPlant", tmp_path / "a", win64=True)
    assert len(crosses) == 2  # the generated code's object, then the DLL
    second = native_build.build_native_fmu("LipPlant", tmp_path / "b", win64=True)
    assert len(crosses) == 2
    a, b = (zipfile.ZipFile(p) for p in (first, second))
    assert a.read(dll) == b.read(dll)


def test_cli_win64_needs_native(tmp_path: Path) -> None:
    from verification.cli import main

    assert main(["build", "--out", str(tmp_path), "--win64", "yes"]) == 2
