"""Generated C for CasADi Functions: generate, compile once, load back as a Function.

``compile_function(f)`` writes ``f`` (and everything it calls) as C with CasADi's code
generator, compiles it with the machine's C compiler (``$CC``, default ``cc``) into a shared
library in a cache directory keyed by the SHA-256 of the source, and returns
``casadi.external`` of it: a Function with the same name, inputs and outputs, evaluated by
compiled code. Tests compare it with the symbolic Function to round-off. The cache directory
is ``$CPWALK_CACHE`` or ``~/.cache/cpwalk``.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from cpmodel.errors import CPWalkError

__all__ = [
    "CompilerUnavailableError",
    "CtypesFunction",
    "cache_dir",
    "compile_function",
    "compile_source",
    "have_compiler",
]


class CompilerUnavailableError(CPWalkError, RuntimeError):
    """No working C compiler was found (set ``$CC``)."""


def cache_dir() -> Path:
    """Directory for compiled Functions (``$CPWALK_CACHE`` or ``~/.cache/cpwalk``)."""
    root = os.environ.get("CPWALK_CACHE")
    path = Path(root) if root else Path.home() / ".cache" / "cpwalk"
    path.mkdir(parents=True, exist_ok=True)
    return path


def _compiler() -> str | None:
    cc = os.environ.get("CC", "cc")
    return shutil.which(cc) or shutil.which("gcc")


def have_compiler() -> bool:
    """True if a C compiler is available."""
    return _compiler() is not None


def generate_source(function: ca.Function) -> str:
    """C source of ``function`` (CasADi code generator, with mem/work helpers)."""
    with tempfile.TemporaryDirectory() as tmp:
        name = f"{function.name()}.c"
        gen = ca.CodeGenerator(name, {"with_header": False, "casadi_real": "double"})
        gen.add(function)
        gen.generate(tmp + os.sep)
        return Path(tmp, name).read_text()


def compile_source(source: str, name: str, *, opt: str = "-O2") -> Path:
    """Compile C ``source`` into a shared library in the cache (keyed by its SHA-256).

    Returns the path of the library (load it with ``ctypes.CDLL``).

    Raises
    ------
    CompilerUnavailableError
        If no C compiler is found or compilation fails.
    """
    cc = _compiler()
    if cc is None:
        raise CompilerUnavailableError("no C compiler found (install gcc or set $CC)")
    key = hashlib.sha256((source + opt).encode()).hexdigest()[:16]
    lib = cache_dir() / f"{name}_{key}.so"
    if not lib.exists():
        with tempfile.TemporaryDirectory() as tmp:
            c_file = Path(tmp, f"{name}.c")
            c_file.write_text(source)
            tmp_lib = Path(tmp, lib.name)
            cmd = [cc, opt, "-std=c99", "-shared", "-fPIC", "-o", str(tmp_lib), str(c_file),
                   "-lm"]  # fmt: skip
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if proc.returncode != 0:
                raise CompilerUnavailableError(f"compiling {name} failed: {proc.stderr[-2000:]}")
            # atomic publish: concurrent processes may compile the same source
            os.replace(tmp_lib, lib)
    return lib


def compile_function(function: ca.Function, *, opt: str = "-O2") -> ca.Function:
    """Compile ``function`` to C and return it as an external CasADi Function.

    Raises
    ------
    CompilerUnavailableError
        If no C compiler is found or compilation fails.
    """
    lib = compile_source(generate_source(function), function.name(), opt=opt)
    return ca.external(function.name(), str(lib))


class CtypesFunction:
    """A CasADi Function generated as C, compiled, and called through ``ctypes``.

    The generated entry point ``int name(const casadi_real** arg, casadi_real** res,
    casadi_int* iw, casadi_real* w, int mem)`` is called with preallocated argument, result
    and work arrays; inputs are written to :attr:`inputs`, outputs read from :attr:`outputs`
    (NumPy arrays, column-major like :class:`~cpmodel.fast.BufferedFunction`). Used to
    measure what a call of generated code costs from Python, and as a third evaluation of
    the same Function in tests.
    """

    def __init__(self, function: ca.Function, *, opt: str = "-O2") -> None:
        import ctypes

        import numpy as np

        name = function.name()
        src = generate_source(function)
        lib_path = compile_source(src, f"{name}_ctypes", opt=opt)
        self._lib = ctypes.CDLL(str(lib_path))
        self._fn = getattr(self._lib, name)
        self._fn.restype = ctypes.c_int
        int_t = ctypes.c_longlong  # casadi_int is long long in CasADi's generated code
        self.inputs = [np.zeros(function.numel_in(i)) for i in range(function.n_in())]
        self.outputs = [np.zeros(function.numel_out(i)) for i in range(function.n_out())]
        p_double = ctypes.POINTER(ctypes.c_double)
        self._arg = (p_double * max(1, function.sz_arg()))()
        self._res = (p_double * max(1, function.sz_res()))()
        for i, a in enumerate(self.inputs):
            self._arg[i] = a.ctypes.data_as(p_double)
        for i, r in enumerate(self.outputs):
            self._res[i] = r.ctypes.data_as(p_double)
        self._iw = (int_t * max(1, function.sz_iw()))()
        self._w = (ctypes.c_double * max(1, function.sz_w()))()
        self._fn.argtypes = [ctypes.POINTER(p_double), ctypes.POINTER(p_double),
                             ctypes.POINTER(int_t), ctypes.POINTER(ctypes.c_double),
                             ctypes.c_int]  # fmt: skip
        self._args = (self._arg, self._res, self._iw, self._w, 0)

    def evaluate(self) -> None:
        """Evaluate with the current :attr:`inputs` into :attr:`outputs`."""
        if self._fn(*self._args) != 0:
            raise CompilerUnavailableError("the generated function returned an error")
