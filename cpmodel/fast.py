"""Fast numeric evaluation of CasADi Functions.

A plain ``casadi.Function`` call from Python costs 12-40 µs, dominated by argument conversion.
:class:`BufferedFunction` evaluates the same Function through ``Function.buffer()``: the inputs
and outputs live in preallocated NumPy arrays and one evaluation costs ~0.1-0.2 µs plus the
cost of the expression. This is the evaluation path for simulation loops and FMU slaves; the
symbolic ``Function`` stays the single source of truth and tests compare both to round-off.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from cpmodel.errors import InvalidParameterError

__all__ = ["BufferedFunction", "ChunkedMap", "chunked"]


class BufferedFunction:
    """Evaluate a CasADi ``Function`` through its buffer interface.

    Parameters
    ----------
    function : casadi.Function
        The symbolic Function (dense inputs and outputs).

    Notes
    -----
    Inputs are written with :meth:`set` (or given to :meth:`__call__`), outputs read from
    :attr:`outputs`, a list of NumPy arrays of the output shapes (column-major flattening of
    CasADi matrices, returned reshaped to ``(n_rows,)`` for column vectors). The object is not
    thread-safe: each thread/FMU instance owns its own.
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self.name = function.name()
        self._buf, self._trigger = function.buffer()
        self.inputs: list[np.ndarray] = []
        self.outputs: list[np.ndarray] = []
        self._in_shapes: list[tuple[int, int]] = []
        self._out_shapes: list[tuple[int, int]] = []
        for i in range(function.n_in()):
            shape = (function.size1_in(i), function.size2_in(i))
            arr = np.zeros(shape[0] * shape[1])
            self._buf.set_arg(i, memoryview(arr))
            self.inputs.append(arr)
            self._in_shapes.append(shape)
        for i in range(function.n_out()):
            shape = (function.size1_out(i), function.size2_out(i))
            arr = np.zeros(shape[0] * shape[1])
            self._buf.set_res(i, memoryview(arr))
            self.outputs.append(arr)
            self._out_shapes.append(shape)
        self._index_in = {function.name_in(i): i for i in range(function.n_in())}
        self._index_out = {function.name_out(i): i for i in range(function.n_out())}

    def index_in(self, name: str) -> int:
        """Index of the input called ``name``."""
        return self._index_in[name]

    def index_out(self, name: str) -> int:
        """Index of the output called ``name``."""
        return self._index_out[name]

    def set(self, index: int, value: np.ndarray | float | Sequence[float]) -> None:
        """Copy ``value`` into input ``index`` (column-major for matrices).

        Raises
        ------
        InvalidParameterError
            ``value`` has not the input's number of entries (a 2-D value for a matrix input:
            not its shape). Nothing is broadcast.
        """
        arr = np.asarray(value, dtype=float)
        shape = self._in_shapes[index]
        target = self.inputs[index]
        if arr.ndim == 2 and shape[1] > 1:
            if arr.shape != shape:
                raise InvalidParameterError(
                    self.function.name_in(index), value, f"an array of shape {shape}"
                )
            # CasADi stores matrices column-major
            target[:] = arr.ravel(order="F")
        else:
            if arr.size != target.size:
                raise InvalidParameterError(
                    self.function.name_in(index), value, f"{target.size} value(s), shape {shape}"
                )
            target[:] = arr.ravel()

    def evaluate(self) -> None:
        """Evaluate with the current inputs; results land in :attr:`outputs`."""
        self._trigger()

    def __call__(self, *args: np.ndarray | float) -> list[np.ndarray]:
        """Set all inputs positionally, evaluate, and return copies of the outputs.

        Matrix outputs are returned with their CasADi shape (column-major unflattened).
        """
        for i, value in enumerate(args):
            self.set(i, value)
        self._trigger()
        result = []
        for out, shape in zip(self.outputs, self._out_shapes, strict=True):
            if shape[1] == 1:
                result.append(out.copy())
            else:
                result.append(out.reshape(shape, order="F").copy())
        return result


_KEEP: list[ca.Function] = []  # keeps cached Functions alive (cache keys are ids)

class ChunkedMap:
    """Evaluate a Function over many samples in fixed-size chunks, as compiled C if possible.

    ``function.map(chunk)`` (or ``function.mapaccum(chunk)`` with ``accumulate=True``) is
    generated as C and compiled once (:mod:`cpmodel.codegen`, cached on disk), then evaluated
    chunk by chunk through a buffer: any number of samples costs ``ceil(n / chunk)`` calls of
    compiled code, about 30x faster than CasADi's VM map of a small Function. Without a C
    compiler (or with ``evaluator="vm"``) the VM evaluates the same chunked map.

    Parameters
    ----------
    function : casadi.Function
        The per-sample Function.
    chunk : int
        Samples per call.
    accumulate : bool
        ``mapaccum`` semantics: input 0 is the initial accumulator, output 0 its value after
        each sample (fed back as input 0 of the next).
    evaluator : {"auto", "compiled", "vm"}
    """

    def __init__(
        self,
        function: ca.Function,
        chunk: int = 1024,
        *,
        accumulate: bool = False,
        evaluator: str = "auto",
    ) -> None:
        from cpmodel._validation import check_positive_int
        from cpmodel.codegen import CompilerUnavailableError, compile_function, have_compiler
        from cpmodel.errors import InvalidParameterError

        check_positive_int(chunk, "chunk")
        if evaluator not in ("auto", "compiled", "vm"):
            raise InvalidParameterError("evaluator", evaluator, "'auto', 'compiled' or 'vm'")
        self.function = function
        self.chunk = chunk
        self.accumulate = accumulate
        name = f"{function.name()}_{'accum' if accumulate else 'map'}{chunk}"
        mapped_f = (
            function.mapaccum(name, chunk, 1)
            if accumulate
            else function.map(name, "serial", chunk, [], [])
        )
        self.evaluator = "vm"
        if evaluator in ("auto", "compiled") and have_compiler():
            try:
                mapped_f = compile_function(mapped_f)
                self.evaluator = "compiled"
            except CompilerUnavailableError:
                if evaluator == "compiled":
                    raise
        elif evaluator == "compiled":
            raise CompilerUnavailableError("evaluator='compiled' needs a C compiler")
        self._buf = BufferedFunction(mapped_f)
        self._in_sizes = [function.numel_in(i) for i in range(function.n_in())]
        self._out_sizes = [function.numel_out(i) for i in range(function.n_out())]

    def __call__(self, n: int, *args: np.ndarray | float) -> list[np.ndarray]:
        """Evaluate ``n`` samples.

        Each argument is either per sample, shape ``(n, numel_i)`` (a matrix input flattened
        column-major), or broadcast, shape ``(numel_i,)`` or a scalar. With ``accumulate``,
        argument 0 is the initial accumulator ``(numel_0,)``. Returns one ``(n, numel_out)``
        array per output.
        """
        c = self.chunk
        buf = self._buf
        outs = [np.empty((n, k)) for k in self._out_sizes]
        arrs = []
        for i, (a, k) in enumerate(zip(args, self._in_sizes, strict=True)):
            arr = np.asarray(a, dtype=float)
            per_sample = arr.ndim == 2 and not (self.accumulate and i == 0)
            if per_sample:
                arr = arr.reshape(n, k)
            else:
                # a matrix given with its shape: CasADi stores it column-major
                buf.inputs[i].reshape(-1, k)[:] = arr.ravel(order="F")
            arrs.append(arr if per_sample else None)
        for start in range(0, n, c):
            stop = min(start + c, n)
            m = stop - start
            for i, arr in enumerate(arrs):
                if arr is None:
                    continue
                view = buf.inputs[i].reshape(c, -1)
                view[:m] = arr[start:stop]
                if m < c:
                    view[m:] = arr[stop - 1]
            buf.evaluate()
            for j, out in enumerate(outs):
                out[start:stop] = buf.outputs[j].reshape(c, -1)[:m]
            if self.accumulate:
                buf.inputs[0][:] = outs[0][stop - 1]
        return outs


_CHUNKED: dict[tuple[int, int, bool, str], ChunkedMap] = {}


def chunked(
    function: ca.Function, chunk: int = 1024, *, accumulate: bool = False, evaluator: str = "auto"
) -> ChunkedMap:
    """Process-wide cache of :class:`ChunkedMap` objects."""
    key = (id(function), chunk, accumulate, evaluator)
    obj = _CHUNKED.get(key)
    if obj is None:
        obj = ChunkedMap(function, chunk, accumulate=accumulate, evaluator=evaluator)
        _CHUNKED[key] = obj
        _KEEP.append(function)
    return obj
