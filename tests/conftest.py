"""Shared fixtures: seeded random inputs for the named CasADi Functions, a finite-difference
Jacobian check, and the folder of built FMUs.

The symbolic Functions of :mod:`cpmodel` name their inputs, so one table of input domains (by
input name, SI units) serves every builder: positions within a foot-sized region around the
origin, walking-speed velocities, LIP frequencies of a 0.4-1.6 m COM height, and time spans of a
control horizon.
"""

from __future__ import annotations

import os

# before NumPy loads (one OpenBLAS thread: tiny matrices; the README recommends the same)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest

#: Uniform sampling interval of each named Function input (low, high) [SI units].
INPUT_DOMAINS: dict[str, tuple[float, float]] = {
    # positions [m]
    "com": (-0.3, 0.3),
    "com0": (-0.3, 0.3),
    "cp": (-0.3, 0.3),
    "cp0": (-0.3, 0.3),
    "cp_desired": (-0.3, 0.3),
    "cp_start": (-0.3, 0.3),
    "cp_end": (-0.3, 0.3),
    "zmp": (-0.3, 0.3),
    "theta": (-0.3, 0.3),
    # velocities [m/s]
    "com_vel": (-0.6, 0.6),
    "com_vel0": (-0.6, 0.6),
    # LIP natural frequency [1/s] (z_c from 1.6 m down to 0.4 m)
    "omega": (2.5, 5.0),
    # times [s]
    "t": (0.0, 1.0),
    "dT": (0.02, 0.8),
    "duration": (0.02, 0.8),
    "time_in_phase": (0.0, 1.0),
    "phase_duration": (0.5, 1.0),
    "dT_min": (0.02, 0.1),
}

SampleInputs = Callable[[ca.Function, np.random.Generator], list[np.ndarray]]
JacobianPairs = Callable[
    [ca.Function, list[np.ndarray], float], list[tuple[str, str, np.ndarray, np.ndarray]]
]


#: Test files that run in the serial part of the suite (``-m serial``, after the parallel part
#: ``-n auto -m "not serial"``; README): they start Dask clusters of their own or hold
#: samples and fuzz cases to wall-clock limits, which a second test process on the same cores
#: would make flaky.
SERIAL_FILES: frozenset[str] = frozenset({"test_campaign.py", "test_push_map.py",
                                          "test_fmu_hardening.py"})  # fmt: skip


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark the tests of :data:`SERIAL_FILES` ``serial``."""
    for item in items:
        if item.path.name in SERIAL_FILES:
            item.add_marker(pytest.mark.serial)


@pytest.fixture
def rng() -> np.random.Generator:
    """A freshly seeded generator per test (tests do not depend on their order)."""
    return np.random.default_rng(20110925)


@pytest.fixture
def sample_inputs() -> SampleInputs:
    """``sample(f, rng)`` draws one numeric value per input of ``f`` from :data:`INPUT_DOMAINS`.

    Each value is a float64 array of the input's CasADi shape ``(size1, size2)`` (squeezed to
    ``(size1,)`` for column vectors).
    """

    def sample(f: ca.Function, gen: np.random.Generator) -> list[np.ndarray]:
        values = []
        for i in range(f.n_in()):
            low, high = INPUT_DOMAINS[f.name_in(i)]
            shape = (f.size1_in(i), f.size2_in(i))
            x = gen.uniform(low, high, size=shape)
            values.append(x[:, 0] if shape[1] == 1 else x)
        return values

    return sample


def _flat(value: np.ndarray | ca.DM) -> np.ndarray:
    """Column-major flattening, the order CasADi uses for Jacobian rows/columns."""
    return np.asarray(ca.DM(value)).ravel(order="F")


@pytest.fixture
def jacobian_pairs() -> JacobianPairs:
    """``pairs(f, args, h)``: CasADi Jacobian and central-difference Jacobian of ``f`` at ``args``.

    The symbolic Jacobian is ``casadi.jacobian`` of the SX expression obtained by calling ``f``
    with fresh symbols; the numeric one perturbs each input component by
    ``+-h * max(1, |x_k|)`` and evaluates ``f`` itself. Returns one
    ``(output_name, input_name, J_casadi, J_fd)`` tuple per output/input pair.
    """

    def pairs(
        f: ca.Function, args: list[np.ndarray], h: float
    ) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
        syms = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
        outs = f.call(syms)
        blocks = [ca.jacobian(o, s) for o in outs for s in syms]
        jac = ca.Function(f"{f.name()}_jacobians", syms, blocks)
        j_sym = [np.asarray(ca.densify(b)) for b in jac.call([ca.DM(a) for a in args])]

        result = []
        for i_out in range(f.n_out()):
            for i_in in range(f.n_in()):
                x0 = np.asarray(args[i_in], dtype=float)
                flat = x0.ravel(order="F")
                cols = []
                for k in range(flat.size):
                    step = h * max(1.0, abs(flat[k]))
                    plus, minus = flat.copy(), flat.copy()
                    plus[k] += step
                    minus[k] -= step
                    a_plus, a_minus = list(args), list(args)
                    a_plus[i_in] = plus.reshape(x0.shape, order="F")
                    a_minus[i_in] = minus.reshape(x0.shape, order="F")
                    f_plus = _flat(f.call([ca.DM(a) for a in a_plus])[i_out])
                    f_minus = _flat(f.call([ca.DM(a) for a in a_minus])[i_out])
                    cols.append((f_plus - f_minus) / (2.0 * step))
                j_fd = np.stack(cols, axis=1)
                result.append(
                    (f.name_out(i_out), f.name_in(i_in), j_sym[i_out * f.n_in() + i_in], j_fd)
                )
        return result

    return pairs


# ------------------------------------------------------------------------------ FMU folders
@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Every pythonfmu FMU (:data:`fmu.build.BUILDABLE_MODELS`), built once per session."""
    pytest.importorskip("fmpy")
    pytest.importorskip("pythonfmu")
    from fmu.build import BUILDABLE_MODELS, build_fmus

    root = tmp_path_factory.getbasetemp() / "cpwalk_fmus"
    if not all((root / f"{m}.fmu").is_file() for m in BUILDABLE_MODELS):
        build_fmus(root)
    return root


@pytest.fixture(scope="session")
def native_fmu_dir(fmu_dir: Path) -> Path:
    """Every native FMU, built once per session into ``fmu_dir/native``."""
    from cpmodel.codegen import have_compiler
    from fmu.native_build import NATIVE_MODELS, build_native_fmus

    if not have_compiler():
        pytest.skip("needs a C compiler")
    native = fmu_dir / "native"
    if not all((native / f"{m}.fmu").is_file() for m in NATIVE_MODELS):
        build_native_fmus(fmu_dir)
    return native


def unzip_fmus(directory: Path, tmp: pytest.TempPathFactory, tag: str) -> dict[str, Path]:
    """Every native FMU of ``directory`` (:data:`fmu.native_build.NATIVE_MODELS`) unzipped into
    a folder of its own; model -> folder."""
    import zipfile

    from fmu.native_build import NATIVE_MODELS

    out = {}
    for model in NATIVE_MODELS:
        d = tmp.mktemp(f"{tag}_{model}")
        with zipfile.ZipFile(directory / f"{model}.fmu") as zf:
            zf.extractall(d)
        out[model] = d
    return out


@pytest.fixture(scope="session")
def native_unzipped(native_fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory
                    ) -> dict[str, Path]:  # fmt: skip
    """The session's native FMUs, unzipped once (:func:`unzip_fmus`)."""
    return unzip_fmus(native_fmu_dir, tmp_path_factory, "unzipped")


@pytest.fixture(scope="session")
def fmu_build_dir(fmu_dir: Path, native_fmu_dir: Path) -> Path:
    """The folder as ``cpwalk build --native`` writes it: pythonfmu FMUs, native in native/."""
    return fmu_dir


# ------------------------------------------------------------------------------ biped walks
@pytest.fixture(scope="session")
def biped_benchmark_walk() -> Callable[[str], Any]:
    """``walk(controller)``: the benchmark walk of the in-process biped,
    ``simulate_biped(default_gait(), controller, params=BipedParameters.for_plan(plan),
    extra_time=1.0, record_qpos=False)``, simulated once per session and controller (the
    golden traces and the benchmark requirements of tests/test_biped.py read the same run;
    results are frozen)."""
    pytest.importorskip("mujoco")
    from cpmodel.biped import BipedParameters, simulate_biped
    from cpmodel.gait import default_gait

    runs: dict[str, Any] = {}

    def walk(controller: str) -> Any:
        if controller not in runs:
            plan = default_gait()
            runs[controller] = simulate_biped(
                plan, controller, params=BipedParameters.for_plan(plan),  # type: ignore[arg-type]
                extra_time=1.0, record_qpos=False,
            )
        return runs[controller]

    return walk
