"""Tests of :mod:`cpmodel.codegen` (generated C) and :class:`cpmodel.fast.ChunkedMap`.

Second computations: the symbolic CasADi Function (SX virtual machine) against the same
Function generated as C, compiled and loaded back; ``ChunkedMap`` (compiled and VM) against a
Python loop of plain Function calls, and its ``accumulate`` mode against a step-by-step
simulation of the LIP plant.

Compilation costs ~0.1-0.5 s per Function, so the module compiles only four distinct
Functions (the controller step, its chunked map, the chunked plant recursion and a tiny probe),
all into temporary cache directories (``$CPWALK_CACHE``).
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cpmodel.codegen import CompilerUnavailableError, cache_dir, compile_function, have_compiler
from cpmodel.controllers import build_cp_controller_step
from cpmodel.errors import CPWalkError, InvalidParameterError
from cpmodel.fast import ChunkedMap
from cpmodel.gait import default_gait
from cpmodel.plant import LipPlant, LipPlantParameters, build_lip_plant_step
from cpmodel.polygon import MAX_VERTICES

needs_cc = pytest.mark.skipif(not have_compiler(), reason="no C compiler")

CHUNK = 4  # small chunk: n = 10 needs two full chunks and a partial one


@pytest.fixture(scope="module")
def shared_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One temporary cache for the module: each Function is compiled once."""
    return tmp_path_factory.mktemp("cpwalk_cache")


@pytest.fixture
def cache(shared_cache: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("CPWALK_CACHE", str(shared_cache))
    return shared_cache


def _controller_inputs(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Per-sample inputs of cp_controller_step: the plan's polygons, random COM states."""
    plan = default_gait()
    verts, counts = plan.padded_polygons
    k = rng.integers(0, plan.n_phases, n)
    # vertices (2 x MAX_VERTICES) per sample, flattened column-major = (x0, y0, x1, y1, ...)
    v = verts[k].reshape(n, 2 * MAX_VERTICES)
    centre = plan.zmp_ideal[k]
    return [
        centre + rng.uniform(-0.15, 0.15, (n, 2)),  # com [m]
        rng.uniform(-0.6, 0.6, (n, 2)),  # com_vel [m/s]
        centre + rng.uniform(-0.2, 0.2, (n, 2)),  # cp_desired [m]
        rng.uniform(0.02, 0.8, (n, 1)),  # dT [s]
        rng.uniform(2.5, 5.0, (n, 1)),  # omega [1/s]
        v,
        counts[k].reshape(n, 1).astype(float),
    ]


def _loop(f: ca.Function, args: list[np.ndarray], n: int) -> list[np.ndarray]:
    """Reference: n plain calls of the symbolic Function, outputs flattened column-major."""
    outs: list[list[np.ndarray]] = [[] for _ in range(f.n_out())]
    for j in range(n):
        call = []
        for i, a in enumerate(args):
            a = np.asarray(a, dtype=float)
            row = a[j] if a.ndim == 2 else a
            call.append(ca.DM(np.reshape(row, (f.size1_in(i), f.size2_in(i)), order="F")))
        for o, value in zip(outs, f.call(call), strict=True):
            o.append(np.asarray(value).ravel(order="F"))
    return [np.array(o).reshape(n, -1) for o in outs]


# --------------------------------------------------------------------------------------------
# compile_function
# --------------------------------------------------------------------------------------------


@needs_cc
def test_compiled_controller_step_equals_symbolic(cache: Path, rng: np.random.Generator):
    f = build_cp_controller_step()
    g = compile_function(f)
    assert g.name() == f.name()
    assert g.name_in() == f.name_in() and g.name_out() == f.name_out()
    assert any(p.suffix == ".so" for p in cache.iterdir())
    n = 400
    args = _controller_inputs(rng, n)
    cases = set()
    for j in range(n):
        call = [a[j] if a.shape[1] != 2 * MAX_VERTICES else a[j].reshape(2, -1, order="F")
                for a in args]  # fmt: skip
        want = [np.asarray(v) for v in f.call([ca.DM(c) for c in call])]
        got = [np.asarray(v) for v in g.call([ca.DM(c) for c in call])]
        for w, h in zip(want, got, strict=True):
            # same IEEE operations in C (-O2, no fast-math) and in the VM: round-off at most
            np.testing.assert_allclose(h, w, rtol=1e-14, atol=1e-14)
        cases.add(round(float(want[3][0, 0])))
    assert cases == {1, 2, 3}  # all projection branches went through the generated code


def test_compile_cache_hit_and_compiler_failure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, rng: np.random.Generator
) -> None:
    if not have_compiler():
        pytest.skip("no C compiler")
    monkeypatch.setenv("CPWALK_CACHE", str(tmp_path / "cache"))
    assert cache_dir() == tmp_path / "cache" and cache_dir().is_dir()
    x, y = ca.SX.sym("x", 2), ca.SX.sym("y")
    f = ca.Function("codegen_probe", [x, y], [ca.sin(x) * y + ca.exp(-y)], ["x", "y"], ["z"])
    g = compile_function(f)
    libs = sorted((tmp_path / "cache").glob("codegen_probe_*.so"))
    assert len(libs) == 1
    stamp = libs[0].stat().st_mtime_ns
    for _ in range(20):
        xv, yv = rng.uniform(-2, 2, 2), float(rng.uniform(-2, 2))
        # sin/exp of libm from C and from the VM: identical or within an ulp
        np.testing.assert_allclose(
            np.asarray(g(xv, yv)).ravel(), np.asarray(f(xv, yv)).ravel(), rtol=1e-15, atol=0
        )
    # a cache hit does not run the compiler: with a compiler that always fails it still works
    monkeypatch.setenv("CC", "false")
    g2 = compile_function(f)
    assert sorted((tmp_path / "cache").glob("codegen_probe_*.so")) == libs
    assert libs[0].stat().st_mtime_ns == stamp
    np.testing.assert_array_equal(np.asarray(g2(1.0, 0.5)), np.asarray(g(1.0, 0.5)))
    # another optimisation level is another cache entry: now the failing compiler is run
    with pytest.raises(CompilerUnavailableError, match="codegen_probe failed") as info:
        compile_function(f, opt="-O1")
    assert isinstance(info.value, CPWalkError) and isinstance(info.value, RuntimeError)


def test_no_compiler(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CPWALK_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("PATH", str(tmp_path))  # no gcc either
    assert not have_compiler()
    f = build_lip_plant_step()
    with pytest.raises(CompilerUnavailableError, match="no C compiler"):
        compile_function(f)
    with pytest.raises(CompilerUnavailableError, match="compiled"):
        ChunkedMap(f, CHUNK, evaluator="compiled")
    cm = ChunkedMap(f, CHUNK, evaluator="auto")
    assert cm.evaluator == "vm"


# --------------------------------------------------------------------------------------------
# ChunkedMap
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def controller_maps(shared_cache: Path) -> dict[str, ChunkedMap]:
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("CPWALK_CACHE", str(shared_cache))
        maps = {"vm": ChunkedMap(build_cp_controller_step(), CHUNK, evaluator="vm")}
        if have_compiler():
            maps["compiled"] = ChunkedMap(
                build_cp_controller_step(), CHUNK, evaluator="compiled"
            )
    return maps


@pytest.mark.parametrize("evaluator", ["vm", pytest.param("compiled", marks=needs_cc)])
@pytest.mark.parametrize("n", [0, 1, 3, 4, 10])
def test_chunked_map_equals_loop(
    controller_maps: dict, evaluator: str, n: int, rng: np.random.Generator
) -> None:
    cm = controller_maps[evaluator]
    assert cm.evaluator == evaluator
    f = cm.function
    args = _controller_inputs(rng, n)
    outs = cm(n, *args)
    assert [o.shape for o in outs] == [(n, 2), (n, 2), (n, 2), (n, 1)]
    if n == 0:
        return
    for got, want in zip(outs, _loop(f, args, n), strict=True):
        # VM map = VM loop exactly; compiled: round-off (see test_compiled_...)
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-14)


@needs_cc
def test_chunked_vm_equals_compiled(controller_maps: dict, rng: np.random.Generator) -> None:
    n = 37  # 9 full chunks + 1 sample
    args = _controller_inputs(rng, n)
    vm = controller_maps["vm"](n, *args)
    cc = controller_maps["compiled"](n, *args)
    for a, b in zip(vm, cc, strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("evaluator", ["vm", pytest.param("compiled", marks=needs_cc)])
def test_chunked_broadcast_equals_per_sample(
    controller_maps: dict, evaluator: str, rng: np.random.Generator
) -> None:
    cm = controller_maps[evaluator]
    n = 10
    args = _controller_inputs(rng, n)
    # one polygon, one dT and one omega for all samples: broadcast vs. repeated rows
    shared = [args[3][0], args[4][0], args[5][0], args[6][0]]
    per_sample = [*args[:3], *(np.tile(s, (n, 1)) for s in shared)]
    broadcast = [*args[:3], shared[0], float(shared[1][0]), shared[2], float(shared[3][0])]
    a, b = cm(n, *per_sample), cm(n, *broadcast)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)  # the same numbers go into the same code
    # a later call with per-sample rows is not affected by the earlier broadcast values
    c = cm(n, *args)
    for x, y in zip(c, _loop(cm.function, args, n), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-14, atol=1e-14)


@pytest.fixture(scope="module")
def plant_maps(shared_cache: Path) -> dict[str, ChunkedMap]:
    f = build_lip_plant_step()
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("CPWALK_CACHE", str(shared_cache))
        maps = {"vm": ChunkedMap(f, CHUNK, accumulate=True, evaluator="vm")}
        if have_compiler():
            maps["compiled"] = ChunkedMap(f, CHUNK, accumulate=True, evaluator="compiled")
    return maps


@pytest.mark.parametrize("evaluator", ["vm", pytest.param("compiled", marks=needs_cc)])
@pytest.mark.parametrize("lag", [0.0, 0.05])
def test_chunked_accumulate_equals_plant_loop(
    plant_maps: dict, evaluator: str, lag: float, rng: np.random.Generator
) -> None:
    cm = plant_maps[evaluator]
    f = cm.function
    params = LipPlantParameters(zmp_lag=lag)
    for n in (10, 3):  # second call: the accumulator restarts from the new initial state
        plant = LipPlant(params, rng.uniform(-0.1, 0.1, 2), rng.uniform(-0.3, 0.3, 2))
        zmp, push = rng.uniform(-0.2, 0.2, (n, 2)), rng.uniform(-50.0, 50.0, (n, 2))
        ad, bd = plant.Ad.ravel(order="F"), plant.Bd.ravel(order="F")
        (states,) = cm(n, plant.state.ravel(order="F"), zmp, push, ad, bd)
        assert states.shape == (n, 6)
        s = plant.state.copy()
        for j in range(n):
            s = np.asarray(f(s, zmp[j], push[j], plant.Ad, plant.Bd))  # the Function, looped
            plant.step(zmp[j], push[j])  # and the numeric plant
            got = states[j].reshape(3, 2, order="F")
            # the VM map is the VM loop; compiled C and NumPy's matmul: round-off of <= 1
            np.testing.assert_allclose(got, s, rtol=0, atol=1e-14)
            np.testing.assert_allclose(got, plant.state, rtol=0, atol=1e-14)


def test_chunked_accumulate_matrix_initial_state(plant_maps: dict) -> None:
    cm = plant_maps["vm"]
    plant = LipPlant(LipPlantParameters(), (0.1, 0.2), (0.3, 0.4))
    n, u = 3, np.zeros((3, 2))
    ad, bd = plant.Ad.ravel(order="F"), plant.Bd.ravel(order="F")
    flat = cm(n, plant.state.ravel(order="F"), u, u, ad, bd)[0]
    try:
        matrix = cm(n, plant.state, u, u, ad, bd)[0]
    except (InvalidParameterError, ValueError):
        return  # rejecting it is fine too
    np.testing.assert_array_equal(matrix, flat)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        pytest.param({"evaluator": "jit"}, "evaluator", id="evaluator"),
        pytest.param({"chunk": 0}, "chunk", id="chunk-zero"),
        pytest.param({"chunk": 2.5}, "chunk", id="chunk-float"),
    ],
)
def test_chunked_map_bad_options(kwargs: dict, name: str) -> None:
    args = {"chunk": CHUNK, "evaluator": "vm"} | kwargs
    with pytest.raises(InvalidParameterError, match=f"`{name}`"):
        ChunkedMap(build_lip_plant_step(), args.pop("chunk"), **args)


def test_compile_cache_is_safe_under_concurrent_builds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Campaign workers compile the same generated loop at once into one cache: every build
    returns a complete, loadable library, one entry stays, no temporary file is left."""
    import ctypes
    from concurrent.futures import ThreadPoolExecutor

    from cpmodel.codegen import compile_source, generate_source

    if not have_compiler():
        pytest.skip("no C compiler")
    monkeypatch.setenv("CPWALK_CACHE", str(tmp_path / "cache"))
    x = ca.SX.sym("x")
    f = ca.Function("race_probe", [x], [ca.exp(x) * x])
    source = generate_source(f)
    with ThreadPoolExecutor(6) as pool:  # six compilers run at the same time (subprocesses)
        libs = list(pool.map(lambda _: compile_source(source, "race_probe"), range(6)))
    assert len(set(libs)) == 1
    files = sorted(p.name for p in (tmp_path / "cache").iterdir())
    assert files == [libs[0].name]
    assert hasattr(ctypes.CDLL(str(libs[0])), "race_probe")
