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
import platform
import shutil
import subprocess
import sys
import tempfile
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import casadi as ca

from cpmodel.errors import CompilerUnavailableError, InvalidParameterError

__all__ = [
    "CompiledEventLoop",
    "CompilerUnavailableError",
    "CtypesFunction",
    "cache_dir",
    "cached_library",
    "compile_function",
    "compile_source",
    "have_compiler",
]


def cache_dir() -> Path:
    """Directory for compiled Functions (``$CPWALK_CACHE`` or ``~/.cache/cpwalk``)."""
    root = os.environ.get("CPWALK_CACHE")
    path = Path(root) if root else Path.home() / ".cache" / "cpwalk"
    path.mkdir(parents=True, exist_ok=True)
    return path


def _compiler() -> str | None:
    cc = os.environ.get("CC", "cc")
    key = (cc, os.environ.get("PATH", ""))
    if key not in _COMPILERS:  # a PATH search per call costs a campaign walk ~0.1 ms
        _COMPILERS[key] = shutil.which(cc) or shutil.which("gcc")
    return _COMPILERS[key]


#: The compiler found for (CC, PATH) (:func:`_compiler`).
_COMPILERS: dict[tuple[str, str], str | None] = {}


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


def cached_library(
    name: str,
    ident: Sequence[str],
    command: Callable[[Path, Path], list[str]],
    what: str,
) -> Path:
    """A shared library in the cache, built once per key and published atomically.

    Parameters
    ----------
    name : str
        File name stem (``<name>_<key>.so``).
    ident : sequence of str
        What the binary depends on (sources, flags, libraries); the key is the SHA-256 of
        these and of the machine and platform (a cache directory shared by the workers of a
        cluster, e.g. on NFS, must not hand one architecture another's binary).
    command : callable
        ``command(tmp_dir, out)``: writes the sources into the temporary folder ``tmp_dir``
        and returns the compiler command that writes the library ``out``.
    what : str
        Names the library in the error message.

    Raises
    ------
    CompilerUnavailableError
        If compilation fails.
    """
    key_text = "\0".join([*ident, platform.machine(), sys.platform])
    key = hashlib.sha256(key_text.encode()).hexdigest()[:16]
    folder = cache_dir()
    lib = folder / f"{name}_{key}.so"
    if lib.exists():
        return lib
    with tempfile.TemporaryDirectory() as tmp:
        # built beside its final name (same file system), then published atomically:
        # concurrent processes may compile the same source; each renames a complete file
        tmp_lib = folder / f".{lib.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"
        try:
            cmd = command(Path(tmp), tmp_lib)
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if proc.returncode != 0:
                raise CompilerUnavailableError(f"compiling {what} failed: {proc.stderr[-2000:]}")
            os.replace(tmp_lib, lib)
        finally:
            tmp_lib.unlink(missing_ok=True)
    return lib


#: Flags of every in-process library besides the optimisation level: ``-ffp-contract=off``
#: as the native FMUs (``fmu.native_build.COMPILE_FLAGS``), so that a compiler that fuses
#: multiply-adds by default (GCC on aarch64) gives the in-process paths the FMUs' numbers.
_FLAGS: tuple[str, ...] = ("-std=c99", "-ffp-contract=off", "-shared", "-fPIC",
                          "-fno-semantic-interposition")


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

    def command(tmp: Path, out: Path) -> list[str]:
        c_file = tmp / f"{name}.c"
        c_file.write_text(source)
        return [cc, opt, *_FLAGS, "-o", str(out), str(c_file), "-lm"]

    return cached_library(name, [source, opt, *_FLAGS], command, name)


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


class CompiledEventLoop:
    r"""A closed loop with an event-driven part, stepped in one compiled C loop.

    Per sample :math:`i` (time ``t[i]``): if ``due(x, t_i)`` then ``x <- advance(x, r, p)``
    with ``r`` the row :math:`\min(x_0 + L, n_{rows} - 1)` of a table given per call
    (``x_0`` the phase index, the first entry of ``x``; ``L`` = ``lookahead``; the plan table
    of :mod:`cpmodel.cp_system`, :func:`~cpmodel.cp_system.plan_row_index`);
    then ``(y_next, record_i) = body([y; x], t_i, u_i, c...)`` and ``y <- y_next``. ``y`` is
    the first ``n_fast`` entries of the state (updated every sample, e.g. a plant), ``x`` the
    rest (changed only by ``advance``, e.g. a controller's plan window). The C driver is
    bookkeeping only (a loop, two buffers, one branch); the three Functions are CasADi's
    generated code. It is the same computation as the ``mapaccum`` of the composed MX Function
    ``[y; x] -> [body(...)[0]; if_else(due, advance(x), x)]``, without copying the whole state
    through the MX graph every sample (tests compare both).

    Parameters
    ----------
    due, advance, body : casadi.Function
        ``due(x, t) -> (flag)``, ``advance(x, row, p) -> (x_next)``, ``body(state, t, *inputs)
        -> (y_next, record)``; ``body``'s inputs after ``t`` are per-sample (``per_sample``)
        or constant, ``p`` (the parameter vector of ``advance``) is one of the constant ones
        (index ``p_index`` among ``body``'s inputs).
    per_sample : sequence of int
        Indices of ``body``'s inputs (after ``state`` and ``t``) given per sample.
    p_index : int
        Index of the input of ``body`` that is ``advance``'s ``p``.
    lookahead : int
        ``L`` of the table row rule.
    adjust_due, adjust : casadi.Function, optional
        An optional second event after the advance: if ``adjust_due(x, t, p)`` then
        ``x <- adjust(state, t, *[inputs[i] for i in adjust_inputs])`` (e.g. online step
        adjustment from the plant's outputs).
    adjust_inputs : sequence of int
        Indices of ``body``'s inputs passed to ``adjust`` after ``state`` and ``t``.
    """

    def __init__(
        self,
        due: ca.Function,
        advance: ca.Function,
        body: ca.Function,
        per_sample: tuple[int, ...],
        p_index: int,
        lookahead: int,
        *,
        adjust_due: ca.Function | None = None,
        adjust: ca.Function | None = None,
        adjust_inputs: tuple[int, ...] = (),
        opt: str = "-O2",
    ) -> None:
        import ctypes

        import numpy as np

        self._np = np
        self.n_state = body.numel_in(0)
        self.n_fast = body.numel_out(0)
        self.n_record = body.numel_out(1)
        self.n_in = body.n_in()
        self.sizes = [body.numel_in(i) for i in range(self.n_in)]
        self.per_sample = tuple(per_sample)
        self.n_fields = advance.numel_in(1)
        names = (due.name(), advance.name(), body.name())
        fns = [due, advance, body]
        if adjust is not None and adjust_due is not None:
            fns += [adjust_due, adjust]
        gen = ca.CodeGenerator("event_loop.c", {"with_header": False, "casadi_real": "double"})
        for f in fns:
            gen.add(f)
        with tempfile.TemporaryDirectory() as tmp:
            gen.generate(tmp + os.sep)
            src = Path(tmp, "event_loop.c").read_text()
        n_arg = max(f.sz_arg() for f in fns)
        n_res = max(f.sz_res() for f in fns)
        n_iw = max(f.sz_iw() for f in fns)
        n_w = max(f.sz_w() for f in fns)
        if len(fns) == 5:
            args = "".join(f" arg[{2 + j}] = inputs[{k}] + EVL_STRIDE[{k}] * i;"
                           for j, k in enumerate(adjust_inputs))  # per-sample ones too
            adjust_c = f"""
    arg[0] = x; arg[1] = t; arg[2] = inputs[{p_index}]; res[0] = &flag;
    if ({adjust_due.name()}(arg, res, iw, w, 0)) return 1;
    if (flag != 0.0) {{
      arg[0] = state; arg[1] = t;{args} res[0] = x_next;
      if ({adjust.name()}(arg, res, iw, w, 0)) return 1;
      memcpy(x, x_next, sizeof x_next);
    }}"""
        else:
            adjust_c = ""
        nx = self.n_state - self.n_fast
        stride = ", ".join(str(self.sizes[i] if i in self.per_sample else 0)
                           for i in range(self.n_in))  # fmt: skip
        src += f"""
/* cpwalk CompiledEventLoop driver: bookkeeping only (generated by cpmodel.codegen) */
#include <string.h>
static const long long EVL_STRIDE[{self.n_in}] = {{{stride}}};
CASADI_SYMBOL_EXPORT int event_loop(long long n, double *state, const double **inputs,
                                    double *records, const double *table, long long n_rows) {{
  const casadi_real *arg[{n_arg + 1}];
  casadi_real *res[{n_res + 1}];
  casadi_int iw[{n_iw + 1}];
  casadi_real w[{n_w + 1}];
  double x_next[{nx}], y_next[{self.n_fast}], flag;
  double *x = state + {self.n_fast};
  long long i, row;
  int j;
  for (i = 0; i < n; ++i) {{
    const double *t = inputs[1] + i;
    arg[0] = x; arg[1] = t; res[0] = &flag;
    if ({names[0]}(arg, res, iw, w, 0)) return 1;
    if (flag != 0.0) {{
      row = (long long)x[0] + {int(lookahead)};
      if (row > n_rows - 1) row = n_rows - 1;
      if (row < 0) return 2;
      arg[0] = x; arg[1] = table + {self.n_fields} * row; arg[2] = inputs[{p_index}];
      res[0] = x_next;
      if ({names[1]}(arg, res, iw, w, 0)) return 1;
      memcpy(x, x_next, sizeof x_next);
    }}{adjust_c}
    arg[0] = state;
    for (j = 1; j < {self.n_in}; ++j) arg[j] = inputs[j] + (j == 1 ? i : EVL_STRIDE[j] * i);
    res[0] = y_next; res[1] = records + (long long){self.n_record} * i;
    if ({names[2]}(arg, res, iw, w, 0)) return 1;
    memcpy(state, y_next, sizeof y_next);
  }}
  return 0;
}}
/* many independent loops in one call (a batch of samples): bookkeeping only */
CASADI_SYMBOL_EXPORT void event_loop_batch(long long b, const long long *n, double **state,
                                           const double ***inputs, double **records,
                                           const double **table, const long long *n_rows,
                                           int *status) {{
  long long k;
  for (k = 0; k < b; ++k)
    status[k] = event_loop(n[k], state[k], inputs[k], records[k], table[k], n_rows[k]);
}}
"""
        lib_path = compile_source(src, f"{names[2]}_event_loop", opt=opt)
        self._lib = ctypes.CDLL(str(lib_path))
        self._fn = self._lib.event_loop
        self._fn.restype = ctypes.c_int
        self._p_double = ctypes.POINTER(ctypes.c_double)
        self._fn.argtypes = [ctypes.c_longlong, self._p_double,
                             ctypes.POINTER(self._p_double), self._p_double, self._p_double,
                             ctypes.c_longlong]  # fmt: skip
        self._ctypes = ctypes
        self._batch_fn = self._lib.event_loop_batch
        self._batch_fn.restype = None
        self._batch_fn.argtypes = [ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p,
                                   ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                   ctypes.c_void_p, ctypes.c_void_p]  # fmt: skip

    def _prepare(self, n: int, state0: Any, inputs: tuple[Any, ...],
                 table: Any) -> tuple[Any, Any, list[Any], Any]:  # fmt: skip
        """Validated contiguous arrays of one run: state, table rows, inputs, records."""
        np = self._np
        state = np.array(state0, dtype=float).ravel().copy()
        if state.size != self.n_state:
            raise InvalidParameterError("state0", state.size, f"{self.n_state} values")
        rows = np.ascontiguousarray(np.asarray(table, dtype=float))
        if rows.ndim != 2 or rows.shape[1] != self.n_fields or len(rows) < 1:
            raise InvalidParameterError("table", rows.shape, f"(n_rows >= 1, {self.n_fields})")
        if not 0 <= state[self.n_fast] < len(rows):
            raise InvalidParameterError("state0 phase index", state[self.n_fast],
                                        f"in [0, {len(rows) - 1}]")  # fmt: skip
        arrays = [np.zeros(1)]
        for j, value in enumerate(inputs, start=1):
            arr = np.ascontiguousarray(np.asarray(value, dtype=float).ravel())
            want = n * self.sizes[j] if (j == 1 or j in self.per_sample) else self.sizes[j]
            if arr.size != want:
                raise InvalidParameterError(f"input {j}", arr.size, f"{want} values")
            arrays.append(arr)
        return state, rows, arrays, np.empty((n, self.n_record))

    def batch(self, runs: list[tuple[int, Any, tuple[Any, ...], Any]]) -> list[tuple[Any, Any]]:
        """Many independent runs in one C call (a campaign's chunk of samples).

        Parameters
        ----------
        runs : list of (n, state0, inputs, table)
            The arguments of :meth:`__call__` per run (``inputs`` a tuple).

        Returns
        -------
        list of (final state, records)
            As :meth:`__call__`, per run.
        """
        np, ct = self._np, self._ctypes
        prepared = [self._prepare(n, s0, tuple(inp), tab) for n, s0, inp, tab in runs]
        b = len(prepared)
        if b == 0:
            return []
        p_d = self._p_double
        ptr_arrays = [(p_d * len(a))(*[x.ctypes.data_as(p_d) for x in a])
                      for _s, _r, a, _rec in prepared]  # fmt: skip
        ns = np.array([n for n, *_ in runs], dtype=np.longlong)
        states = (p_d * b)(*[s.ctypes.data_as(p_d) for s, *_ in prepared])
        inputs = (ct.c_void_p * b)(*[ct.cast(a, ct.c_void_p) for a in ptr_arrays])
        records = (p_d * b)(*[rec.ctypes.data_as(p_d) for *_, rec in prepared])
        tables = (p_d * b)(*[r.ctypes.data_as(p_d) for _s, r, _a, _rec in prepared])
        n_rows = np.array([len(r) for _s, r, _a, _rec in prepared], dtype=np.longlong)
        status = np.zeros(b, dtype=np.intc)
        self._batch_fn(b, ns.ctypes.data, ct.addressof(states), ct.addressof(inputs),
                       ct.addressof(records), ct.addressof(tables), n_rows.ctypes.data,
                       status.ctypes.data)  # fmt: skip
        if np.any(status != 0):
            k = int(np.flatnonzero(status)[0])
            raise CompilerUnavailableError(f"the generated closed loop returned an error "
                                           f"(run {k} of the batch)")  # fmt: skip
        return [(s, rec) for s, _r, _a, rec in prepared]

    def __call__(self, n: int, state0: Any, *inputs: Any, table: Any) -> tuple[Any, Any]:
        """Run ``n`` samples from ``state0``; ``inputs`` are ``body``'s after ``state``
        (``t`` of shape (n,), per-sample ones (n, size), constant ones (size,)); ``table``
        the rows ``advance`` takes, shape (n_rows, n_fields).

        Returns the final state (n_state,) and the records (n, n_record).
        """
        state, rows, arrays, records = self._prepare(n, state0, inputs, table)
        ptrs = (self._p_double * len(arrays))(*[a.ctypes.data_as(self._p_double)
                                                for a in arrays])  # fmt: skip
        status = self._fn(n, state.ctypes.data_as(self._p_double), ptrs,
                          records.ctypes.data_as(self._p_double),
                          rows.ctypes.data_as(self._p_double), len(rows))  # fmt: skip
        if status != 0:
            raise CompilerUnavailableError("the generated closed loop returned an error")
        return state, records
