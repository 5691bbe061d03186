"""Tests of :class:`cpmodel.fast.BufferedFunction` against the plain CasADi ``Function`` call.

The symbolic Function is the single source of truth; the buffered evaluation must give the
same numbers for every builder of :mod:`cpmodel.lip` and :mod:`cpmodel.cp_control`, for
positional calls and for the ``set``/``evaluate``/``outputs`` path, including matrix inputs
(column-major, as CasADi stores them).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from cpmodel.cp_control import build_cp_control_law, build_cps_dT, build_ideal_zmp
from cpmodel.fast import BufferedFunction, ChunkedMap, chunked
from cpmodel.lip import (
    build_capture_point,
    build_com_dynamics,
    build_cp_dynamics,
    build_cp_solution,
    build_lip_dynamics,
    build_lip_solution,
    build_theta_dynamics,
)

BUILDERS = {
    "lip_dynamics": build_lip_dynamics,
    "lip_solution": build_lip_solution,
    "capture_point": build_capture_point,
    "com_dynamics": build_com_dynamics,
    "cp_dynamics": build_cp_dynamics,
    "theta_dynamics": build_theta_dynamics,
    "cp_solution": build_cp_solution,
    "cp_control_law": build_cp_control_law,
    "ideal_zmp": build_ideal_zmp,
    "cps_dT": build_cps_dT,
}

N_DRAWS = 100  # random input sets per builder


def _plain(f: ca.Function, args: list[np.ndarray]) -> list[np.ndarray]:
    """Plain Function call, outputs as NumPy arrays squeezed like BufferedFunction's."""
    out = []
    for value in f.call([ca.DM(a) for a in args]):
        arr = np.asarray(value)
        out.append(arr[:, 0] if arr.shape[1] == 1 else arr)
    return out


@pytest.mark.parametrize("name", list(BUILDERS))
def test_buffered_call_equals_plain_call(name: str, rng, sample_inputs) -> None:
    f = BUILDERS[name]()
    bf = BufferedFunction(f)
    assert bf.name == f.name() == name
    for _ in range(N_DRAWS):
        args = sample_inputs(f, rng)
        got = bf(*args)
        expected = _plain(f, args)
        assert len(got) == f.n_out()
        for g, e in zip(got, expected, strict=True):
            assert g.shape == e.shape
            # contract: round-off only (<= 1e-14 relative); observed bit-identical, see below
            np.testing.assert_allclose(g, e, rtol=1e-14, atol=1e-300)


@pytest.mark.parametrize("name", list(BUILDERS))
def test_buffered_call_is_bit_identical(name: str, rng, sample_inputs) -> None:
    """Observation (CasADi 3.8.2): buffer and plain call run the same SX virtual machine on the
    same doubles, so the results are exactly equal, not only to round-off."""
    f = BUILDERS[name]()
    bf = BufferedFunction(f)
    for _ in range(20):
        args = sample_inputs(f, rng)
        for g, e in zip(bf(*args), _plain(f, args), strict=True):
            np.testing.assert_array_equal(g, e)


@pytest.mark.parametrize("name", list(BUILDERS))
def test_set_by_name_evaluate_outputs(name: str, rng, sample_inputs) -> None:
    f = BUILDERS[name]()
    bf = BufferedFunction(f)
    for _ in range(10):
        args = sample_inputs(f, rng)
        # inputs set by name in a random order, as an FMU slave does on setReal
        for i in rng.permutation(f.n_in()):
            bf.set(bf.index_in(f.name_in(int(i))), args[int(i)])
        bf.evaluate()
        expected = _plain(f, args)
        for k in range(f.n_out()):
            np.testing.assert_array_equal(bf.outputs[bf.index_out(f.name_out(k))], expected[k])


def test_index_maps_match_function_names() -> None:
    f = build_lip_solution()
    bf = BufferedFunction(f)
    assert [bf.index_in(n) for n in f.name_in()] == list(range(f.n_in()))
    assert [bf.index_out(n) for n in f.name_out()] == list(range(f.n_out()))
    assert [a.shape for a in bf.inputs] == [(2,), (2,), (2,), (1,), (1,)]
    assert [a.shape for a in bf.outputs] == [(2,), (2,)]


def test_inputs_persist_between_evaluations() -> None:
    bf = BufferedFunction(build_cp_control_law())
    bf([0.1, 0.0], [0.2, 0.05], 3.5, 0.05)
    first = bf.outputs[0].copy()
    bf.set(bf.index_in("dT"), 0.8)  # change one input only
    bf.evaluate()
    expected = np.asarray(build_cp_control_law()([0.1, 0.0], [0.2, 0.05], 3.5, 0.8)).ravel()
    np.testing.assert_array_equal(bf.outputs[0], expected)
    assert not np.array_equal(first, bf.outputs[0])


def test_returned_outputs_are_copies() -> None:
    bf = BufferedFunction(build_capture_point())
    out = bf([0.1, 0.2], [0.35, 0.0], 3.5)[0]
    out[:] = -1.0
    np.testing.assert_array_equal(bf.outputs[0], [0.2, 0.2])  # 0.1 + 0.35/3.5 = 0.2
    again = bf([0.0, 0.0], [0.0, 0.0], 3.5)[0]
    np.testing.assert_array_equal(again, [0.0, 0.0])
    np.testing.assert_array_equal(out, [-1.0, -1.0])  # earlier result untouched


def test_two_instances_do_not_share_buffers() -> None:
    f = build_cp_dynamics()
    a, b = BufferedFunction(f), BufferedFunction(f)
    ra = a([1.0, 0.0], [0.0, 0.0], 2.0)[0]
    b([0.0, 1.0], [0.0, 0.0], 3.0)
    a.evaluate()  # a's inputs are still its own
    np.testing.assert_array_equal(a.outputs[0], ra)
    np.testing.assert_array_equal(a.outputs[0], [2.0, 0.0])
    np.testing.assert_array_equal(b.outputs[0], [0.0, 3.0])


@pytest.mark.parametrize("name", ["cp_solution", "cps_dT", "lip_solution", "cp_control_law"])
def test_chunked_map_equals_sample_loop(name: str, rng, sample_inputs) -> None:
    """``ChunkedMap`` over n samples (n not a multiple of the chunk) vs. n plain calls.

    The VM evaluator is used (no compilation in unit tests); per-sample inputs are ``(n, numel)``
    and the last input is broadcast as one value for all samples.
    """
    f = BUILDERS[name]()
    n, chunk = 11, 4
    samples = [sample_inputs(f, rng) for _ in range(n)]
    shared = samples[0][-1]
    for args in samples:
        args[-1] = shared
    per_sample = [np.stack([np.atleast_1d(a[i]) for a in samples]) for i in range(f.n_in() - 1)]
    cm = ChunkedMap(f, chunk, evaluator="vm")
    assert cm.evaluator == "vm"
    outs = cm(n, *per_sample, shared)
    assert [o.shape for o in outs] == [(n, f.numel_out(k)) for k in range(f.n_out())]
    for j, args in enumerate(samples):
        for k, expected in enumerate(_plain(f, args)):
            # the serial map runs the same SX virtual machine per sample: identical numbers
            np.testing.assert_array_equal(outs[k][j], expected)


def test_chunked_map_accumulate_equals_recursion(rng: np.random.Generator) -> None:
    """``accumulate=True``: output 0 of sample j is input 0 of sample j + 1 (CP over phases)."""
    f = build_cp_solution()
    n, chunk = 9, 4
    zmps, w, ts = rng.uniform(-0.3, 0.3, (n, 2)), 3.5, rng.uniform(0.0, 0.3, (n, 1))
    cp0 = np.array([0.05, -0.02])
    outs = ChunkedMap(f, chunk, accumulate=True, evaluator="vm")(n, cp0, zmps, w, ts)
    cp = cp0
    for j in range(n):
        cp = _plain(f, [cp, zmps[j], w, ts[j, 0]])[0]
        np.testing.assert_array_equal(outs[0][j], cp)


def test_chunked_cache_returns_same_object() -> None:
    f = build_cps_dT()
    a = chunked(f, 8, evaluator="vm")
    assert chunked(f, 8, evaluator="vm") is a
    assert chunked(f, 16, evaluator="vm") is not a


# --------------------------------------------------------------------------------------------
# matrix inputs and outputs (column-major)
# --------------------------------------------------------------------------------------------


def _matrix_function() -> ca.Function:
    m, v = ca.SX.sym("M", 2, 3), ca.SX.sym("v", 3)
    return ca.Function(
        "matrix_test",
        [m, v],
        [ca.mtimes(m, v), m.T, ca.sum1(ca.sum2(m))],
        ["M", "v"],
        ["Mv", "MT", "total"],
    )


def test_matrix_input_is_column_major(rng: np.random.Generator) -> None:
    f = _matrix_function()
    bf = BufferedFunction(f)
    for _ in range(10):
        m, v = rng.normal(size=(2, 3)), rng.normal(size=3)
        mv, mt, total = bf(m, v)
        ref = f(m, v)
        np.testing.assert_array_equal(mv, np.asarray(ref[0]).ravel())
        assert mt.shape == (3, 2)  # matrix outputs keep their CasADi shape
        np.testing.assert_array_equal(mt, np.asarray(ref[1]))
        np.testing.assert_array_equal(mt, m.T)
        np.testing.assert_array_equal(total, [float(ref[2])])
        # the buffer holds the matrix column-major; a flat column-major vector sets the same
        np.testing.assert_array_equal(bf.inputs[0], m.ravel(order="F"))
        bf.set(0, m.ravel(order="F"))
        bf.evaluate()
        np.testing.assert_array_equal(bf.outputs[1], mt.ravel(order="F"))
        # a row-major flattening is a different matrix: proves the order matters here
        bf.set(0, m.ravel(order="C"))
        bf.evaluate()
        assert not np.array_equal(bf.outputs[0], mv)


def test_matrix_input_fortran_ordered_array(rng: np.random.Generator) -> None:
    f = _matrix_function()
    bf = BufferedFunction(f)
    m, v = np.asfortranarray(rng.normal(size=(2, 3))), rng.normal(size=3)
    np.testing.assert_array_equal(bf(m, v)[0], np.asarray(f(m, v)[0]).ravel())


# --------------------------------------------------------------------------------------------
# wrong sizes
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("index", "value"),
    [
        pytest.param(0, [1.0, 2.0, 3.0], id="vector-too-long"),
        pytest.param(0, [1.0], id="vector-too-short"),
        pytest.param(0, 5.0, id="scalar-into-vector"),
        pytest.param(2, [3.5, 3.5], id="vector-into-scalar"),
    ],
)
def test_set_rejects_wrong_size(index: int, value: object) -> None:
    """``com`` has 2 entries, ``omega`` 1: anything else is a clear error, not a broadcast."""
    bf = BufferedFunction(build_capture_point())
    with pytest.raises(ValueError):
        bf.set(index, value)


def test_set_rejects_transposed_matrix(rng: np.random.Generator) -> None:
    """A (3, 2) array for a (2, 3) input would be silently re-read in another order."""
    bf = BufferedFunction(_matrix_function())
    with pytest.raises(ValueError):
        bf.set(0, rng.normal(size=(3, 2)))
