"""Windows (win64) binaries of the native FMUs, cross-compiled here with mingw-w64.

A native FMU built on Linux carries ``binaries/linux64/<Model>.so`` (FMI 3.0:
``binaries/x86_64-linux/``); when the mingw-w64 cross compiler is installed (Debian/Ubuntu:
``apt-get install gcc-mingw-w64-x86-64``) it also carries ``binaries/win64/<Model>.dll``
(FMI 3.0: ``binaries/x86_64-windows/``, :func:`win64_platform`), compiled from the same
``sources/`` with the same optimisation and floating-point flags (:data:`WIN64_FLAGS`). The
DLL links libgcc statically and imports only Windows system libraries (``KERNEL32.dll``,
``msvcrt.dll``), so it loads on a Windows machine without any mingw runtime. Its exports are
checked when it is built (:func:`check_win64_binary`): exactly the FMI functions of the
vendored standard header (:func:`fmi_functions`: FMI 2.0's common and co-simulation
functions, :data:`FMI2_CS_FUNCTIONS`; FMI 3.0: every function ``fmi3Functions.h`` declares,
as the FMI 3.0 adapter exports them all).

The native ``BipedPlant`` is built for Linux only: it links MuJoCo's C library, which this
machine's ``mujoco`` wheel has for Linux only (no Windows ``mujoco.dll`` to link or ship).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections.abc import Iterable
from pathlib import Path

from cpmodel.codegen import CompilerUnavailableError
from cpmodel.errors import InvalidParameterError

__all__ = [
    "FMI2_CS_FUNCTIONS",
    "WIN64_COMPILER",
    "WIN64_FLAGS",
    "WIN64_SYSTEM_DLLS",
    "check_win64_binary",
    "fmi_functions",
    "pe_exports",
    "pe_imports",
    "win64_command",
    "win64_compile_line",
    "win64_compiler",
    "win64_platform",
]

#: The mingw-w64 cross compiler (Debian package ``gcc-mingw-w64-x86-64``).
WIN64_COMPILER = "x86_64-w64-mingw32-gcc"
#: The flags of the Linux build (fmu.native_build.COMPILE_FLAGS) that apply to a DLL, plus
#: libgcc linked statically. ``-fPIC`` and ``-fvisibility`` do not apply to PE files: the
#: headers mark the FMI functions ``__declspec(dllexport)``.
WIN64_FLAGS: tuple[str, ...] = ("-O2", "-std=c99", "-ffp-contract=off", "-shared",
                                "-static-libgcc", "-Wall")  # fmt: skip
#: The DLLs a win64 binary may import: the ones every Windows installation has.
WIN64_SYSTEM_DLLS = frozenset({"kernel32.dll", "msvcrt.dll"})

_HEADER = Path(__file__).parent / "native" / "fmi2" / "fmi2Functions.h"
_HEADER3 = Path(__file__).parent / "native" / "fmi3" / "fmi3Functions.h"


def _fmi2_cs_functions() -> tuple[str, ...]:
    """The functions ``fmi2Functions.h`` declares for every FMU and for co-simulation."""
    text = _HEADER.read_text()
    text = text[text.rindex("Common Functions"):]  # the declarations (after the #defines)
    me = text.index("Functions for FMI2 for Model Exchange")
    cs = text.index("Functions for FMI2 for Co-Simulation")
    names = re.compile(r"FMI2_Export\s+\w+TYPE\s+(fmi2\w+);")
    return tuple(names.findall(text[:me]) + names.findall(text[cs:]))


#: Every function an FMI 2.0 co-simulation FMU exports (common and co-simulation parts).
FMI2_CS_FUNCTIONS: tuple[str, ...] = _fmi2_cs_functions()


def fmi_functions(fmi_version: int = 2) -> tuple[str, ...]:
    """The functions a native FMU of ``fmi_version`` exports: :data:`FMI2_CS_FUNCTIONS`, or
    every function ``fmi3Functions.h`` declares.

    Parameters
    ----------
    fmi_version : {2, 3}
        The FMU's FMI version.
    """
    if fmi_version == 2:
        return FMI2_CS_FUNCTIONS
    if fmi_version == 3:
        text = _HEADER3.read_text()
        return tuple(re.findall(r"FMI3_Export\s+\w+TYPE\s+(fmi3\w+);", text))
    raise InvalidParameterError("fmi_version", fmi_version, "2 or 3")


def win64_platform(fmi_version: int = 2) -> str:
    """The FMU's folder of the Windows binary: ``win64`` (FMI 2.0) or ``x86_64-windows``.

    Parameters
    ----------
    fmi_version : {2, 3}
        The FMU's FMI version.
    """
    if fmi_version not in (2, 3):
        raise InvalidParameterError("fmi_version", fmi_version, "2 or 3")
    return "win64" if fmi_version == 2 else "x86_64-windows"


def win64_compiler() -> str | None:
    """Path of the mingw-w64 cross compiler, or None if it is not installed."""
    return shutil.which(WIN64_COMPILER)


def win64_command(compiler: str, src: Path, files: Iterable[str | Path],
                  lib: Path) -> list[str]:  # fmt: skip
    """The cross-compile command of ``files`` (with the headers of ``src``) into ``lib``.

    Parameters
    ----------
    compiler : str
        Path of the cross compiler (:func:`win64_compiler`).
    src : Path
        The FMU's ``sources/`` folder (the include directory).
    files : iterable of path
        The C files (and cached objects) to compile and link.
    lib : Path
        The DLL to write.
    """
    return [compiler, *WIN64_FLAGS, "-I", str(src), "-o", str(lib), *(str(f) for f in files),
            "-lm"]  # fmt: skip


def win64_compile_line(model: str, c_files: Iterable[str], fmi_version: int = 2) -> str:
    """The shell line that cross-compiles ``model``'s DLL in the unzipped FMU's ``sources/``.

    Parameters
    ----------
    model : str
        The model identifier (the DLL's name).
    c_files : iterable of str
        The C files of the model's ``sources/``.
    fmi_version : {2, 3}
        The FMU's FMI version (the binary's folder, :func:`win64_platform`).
    """
    target = f"../binaries/{win64_platform(fmi_version)}/{model}.dll"
    return (f"{WIN64_COMPILER} {' '.join(WIN64_FLAGS[:-1])} -I. -o {target} "
            f"{' '.join(c_files)} -lm")


def _objdump(compiler: str) -> str:
    tool = compiler.removesuffix("-gcc") + "-objdump"
    if shutil.which(tool) is None:
        tool = shutil.which("x86_64-w64-mingw32-objdump") or ""
    if not tool:
        raise CompilerUnavailableError(
            "x86_64-w64-mingw32-objdump not found (Debian package binutils-mingw-w64-x86-64)")
    return tool


def _private_headers(path: Path, compiler: str | None = None) -> str:
    tool = _objdump(compiler or win64_compiler() or WIN64_COMPILER)
    proc = subprocess.run([tool, "-p", str(path)], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise CompilerUnavailableError(f"{tool} -p {path} failed: {proc.stderr.strip()}")
    return proc.stdout


def pe_exports(path: str | Path, compiler: str | None = None) -> list[str]:
    """The names a PE (Windows) DLL exports, from its export table.

    Parameters
    ----------
    path : path
        The DLL.
    compiler : str, optional
        The cross compiler whose ``objdump`` reads the table (default :func:`win64_compiler`).
    """
    return _exports(_private_headers(Path(path), compiler))


def _exports(text: str) -> list[str]:
    """The export table's names in ``objdump -p`` output."""
    start = text.find("[Ordinal/Name Pointer] Table")
    if start < 0:
        return []
    names = []
    for line in text[start:].splitlines()[1:]:
        m = re.match(r"\s*\[\s*\d+\]\s+(\S+)\s*$", line)
        if not m:
            break
        names.append(m.group(1))
    return names


def _imports(text: str) -> list[str]:
    """The imported DLLs' names in ``objdump -p`` output."""
    return re.findall(r"DLL Name:\s*(\S+)", text)


def pe_imports(path: str | Path, compiler: str | None = None) -> list[str]:
    """The DLLs a PE file imports (names as the import table spells them).

    Parameters
    ----------
    path : path
        The DLL or executable.
    compiler : str, optional
        As :func:`pe_exports`.
    """
    return _imports(_private_headers(Path(path), compiler))


def check_win64_binary(path: str | Path, compiler: str | None = None,
                       fmi_version: int = 2) -> None:  # fmt: skip
    """Check a cross-compiled FMU binary: a PE32+ x86-64 DLL that exports exactly
    :func:`fmi_functions` of ``fmi_version`` and imports only :data:`WIN64_SYSTEM_DLLS`.

    Parameters
    ----------
    path : path
        The DLL.
    compiler : str, optional
        As :func:`pe_exports`.
    fmi_version : {2, 3}
        The FMU's FMI version.

    Raises
    ------
    CompilerUnavailableError
        The binary is not such a DLL (the message says what is wrong).
    """
    text = _private_headers(Path(path), compiler)
    if "file format pei-x86-64" not in text:
        raise CompilerUnavailableError(f"{path} is not a PE32+ x86-64 file")
    want = set(fmi_functions(fmi_version))
    exports = set(_exports(text))
    missing, extra = sorted(want - exports), sorted(exports - want)
    if missing or extra:
        raise CompilerUnavailableError(
            f"{path}: the exports differ from the FMI {fmi_version}.0 interface (missing "
            f"{missing}, unexpected {extra})")  # fmt: skip
    foreign = sorted(d for d in _imports(text) if d.lower() not in WIN64_SYSTEM_DLLS)
    if foreign:
        raise CompilerUnavailableError(
            f"{path} imports {foreign}, which a plain Windows installation lacks (allowed: "
            f"{sorted(WIN64_SYSTEM_DLLS)})")  # fmt: skip
