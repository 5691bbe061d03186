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

__all__ = ["BufferedFunction"]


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
        """Copy ``value`` into input ``index`` (column-major for matrices)."""
        arr = np.asarray(value, dtype=float)
        shape = self._in_shapes[index]
        if arr.ndim == 2:
            # CasADi stores matrices column-major
            self.inputs[index][:] = arr.reshape(shape).ravel(order="F")
        else:
            self.inputs[index][:] = arr.ravel()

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


_MAPPED: dict[tuple[int, int], BufferedFunction] = {}


def mapped(function: ca.Function, n: int) -> BufferedFunction:
    """A cached :class:`BufferedFunction` of ``function.map(n)`` (inputs stacked by column).

    Avoids the slow NumPy <-> ``casadi.DM`` conversions of a plain call on long horizons.
    The cache is keyed by the Function object and ``n``; callers must not keep references to
    ``outputs`` across calls.
    """
    key = (id(function), n)
    buf = _MAPPED.get(key)
    if buf is None:
        buf = BufferedFunction(function.map(n))
        _MAPPED[key] = buf
        _KEEP.append(function)  # keep the id valid for the cache's lifetime
    return buf


_KEEP: list[ca.Function] = []
