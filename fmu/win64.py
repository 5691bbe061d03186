"""Windows (win64) binaries of the native FMUs, cross-compiled here with mingw-w64.

A native FMU built on Linux carries ``binaries/linux64/<Model>.so``; when the mingw-w64 cross
compiler is installed (Debian/Ubuntu: ``apt-get install gcc-mingw-w64-x86-64``) it also
carries ``binaries/win64/<Model>.dll``, compiled from the same ``sources/`` with the same
optimisation and floating-point flags (:data:`WIN64_FLAGS`). The DLL links libgcc
statically and imports only Windows system libraries (``KERNEL32.dll``, ``msvcrt.dll``), so
it loads on a Windows machine without any mingw runtime. Its exports are checked when it is
built (:func:`check_win64_binary`): every FMI 2.0 function of the common and co-simulation
interfaces (:data:`FMI2_CS_FUNCTIONS`, read from the vendored ``fmi2Functions.h``) and no
other symbol.

The biped plant has no native FMU with a Windows build here (its MuJoCo library exists in
this machine's wheel for Linux only).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections.abc import Iterable
from pathlib import Path

from cpmodel.codegen import CompilerUnavailableError

__all__ = [
    "FMI2_CS_FUNCTIONS",
    "WIN64_COMPILER",
    "WIN64_FLAGS",
    "WIN64_SYSTEM_DLLS",
    "check_win64_binary",
    "pe_exports",
    "pe_imports",
    "win64_command",
    "win64_compile_line",
    "win64_compiler",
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


def win64_compiler() -> str | None:
    """Path of the mingw-w64 cross compiler, or None if it is not installed."""
    return shutil.which(WIN64_COMPILER)


def win64_command(compiler: str, src: Path, c_files: Iterable[str], lib: Path) -> list[str]:
    """The cross-compile command of the files ``c_files`` of ``src`` into ``lib``.

    Parameters
    ----------
    compiler : str
        Path of the cross compiler (:func:`win64_compiler`).
    src : Path
        The FMU's ``sources/`` folder.
    c_files : iterable of str
        The C files to compile (names in ``src``).
    lib : Path
        The DLL to write.
    """
    return [compiler, *WIN64_FLAGS, "-I", str(src), "-o", str(lib),
            *(str(src / f) for f in c_files), "-lm"]  # fmt: skip


def win64_compile_line(model: str, c_files: Iterable[str]) -> str:
    """The shell line that cross-compiles ``model``'s DLL in the unzipped FMU's ``sources/``.

    Parameters
    ----------
    model : str
        The model identifier (the DLL's name).
    c_files : iterable of str
        The C files of the model's ``sources/``.
    """
    return (f"{WIN64_COMPILER} {' '.join(WIN64_FLAGS[:-1])} -I. -o ../binaries/win64/{model}.dll "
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
    text = _private_headers(Path(path), compiler)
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


def pe_imports(path: str | Path, compiler: str | None = None) -> list[str]:
    """The DLLs a PE file imports (names as the import table spells them).

    Parameters
    ----------
    path : path
        The DLL or executable.
    compiler : str, optional
        As :func:`pe_exports`.
    """
    text = _private_headers(Path(path), compiler)
    return re.findall(r"DLL Name:\s*(\S+)", text)


def check_win64_binary(path: str | Path, compiler: str | None = None) -> None:
    """Check a cross-compiled FMU binary: a PE32+ x86-64 DLL that exports exactly
    :data:`FMI2_CS_FUNCTIONS` and imports only :data:`WIN64_SYSTEM_DLLS`.

    Parameters
    ----------
    path : path
        The DLL.
    compiler : str, optional
        As :func:`pe_exports`.

    Raises
    ------
    CompilerUnavailableError
        The binary is not such a DLL (the message says what is wrong).
    """
    text = _private_headers(Path(path), compiler)
    if "file format pei-x86-64" not in text:
        raise CompilerUnavailableError(f"{path} is not a PE32+ x86-64 file")
    exports = set(pe_exports(path, compiler))
    missing = sorted(set(FMI2_CS_FUNCTIONS) - exports)
    extra = sorted(exports - set(FMI2_CS_FUNCTIONS))
    if missing or extra:
        raise CompilerUnavailableError(
            f"{path}: the exports differ from the FMI 2.0 co-simulation interface (missing "
            f"{missing}, unexpected {extra})")  # fmt: skip
    foreign = sorted(d for d in pe_imports(path, compiler) if d.lower() not in WIN64_SYSTEM_DLLS)
    if foreign:
        raise CompilerUnavailableError(
            f"{path} imports {foreign}, which a plain Windows installation lacks (allowed: "
            f"{sorted(WIN64_SYSTEM_DLLS)})")  # fmt: skip
