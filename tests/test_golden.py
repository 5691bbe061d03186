"""Golden baseline: today's trajectories, recorded at a fixed commit, re-run with the current code.

``tests/data/golden_*.npz`` were written by ``tests/golden/record_golden.py`` on the commit
named in ``tests/data/golden_meta.json`` (``source_commit``; see the script's docstring for how
to record them again). Every recorded run is re-run here with the code under test, with the
same public call, and compared at the stored rows (every ``stride``-th control period and the
last row):

* the LIP paths (in process, pythonfmu FMUs, native FMUs): every real column within
  :data:`LIP_ATOL` (m, m/s, s), integer columns (``support``, ``step_index``) exactly;
* the MuJoCo biped (in process, controller FMU + ``BipedPlant`` FMU): see
  :data:`BIPED_ATOL_POS` for how its tolerance was measured.

A failure names the path, run, column, the largest difference and where it occurs: either the
change of behaviour is a bug, or it is intended and the baseline is recorded again (on the new
commit, with a message saying why).

The preview runs are checked against the named set ``preview`` (``golden_preview_meta.json``,
``golden_<path>_preview.npz``), recorded again when every preview path took its gains from
the generated SDA solution of the DARE instead of ``control.dlqr`` (whose digits depend on the
CPU's LAPACK kernel: on an AMD EPYC the main set's preview runs, recorded elsewhere, were
reproduced only to 7.7e-10 m; the SDA moves them by 6.3e-10 m from that recording on every
CPU). The main set keeps its ``control.dlqr`` preview runs: the native PreviewController is
compared with them to issue 12's 1e-9 m in ``tests/test_native_preview.py``.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cpmodel.gait import default_gait
from cpmodel.simulation import SimulationResult
from verification.scenarios import SCENARIOS, get_scenario

DATA = Path(__file__).parent / "data"
META: dict[str, Any] = json.loads((DATA / "golden_meta.json").read_text())
#: The preview runs recorded again (module docstring); they supersede the main set's.
PREVIEW_META: dict[str, Any] = json.loads((DATA / "golden_preview_meta.json").read_text())

#: Max abs error of every real column of the LIP paths [m, m/s, s].
LIP_ATOL = 1e-12
#: Biped, columns that go through the physics (COM, ZMP, CP, commanded/desired ZMP) [m].
#:
#: Measured at the recorded commit e9e7fa2 (this machine, MuJoCo 3.x/4.1.0, numpy 2.4.6):
#: run to run (twice in one process, in separate processes, three recordings) every column
#: is bitwise equal (0); in process vs. FMU (simulate_biped vs. run_cosim with BipedPlant)
#: every plant and controller output is bitwise equal (0), the foot columns differ by
#: 2.2e-16 m (simulate_biped records the plan's feet, the co-simulation the controller's
#: outputs). As both are bitwise, the round-off noise floor (what a reordered floating-point
#: operation, another libm or CPU gives) was measured by perturbing the COM measurement by
#: 3e-16 ... 5e-14 m (``BipedParameters.com_bias``, 6 perturbations x 3 controllers): the
#: contact and servo dynamics grow it to <= 2.6e-11 m in most runs and to 6.5e-10 m (measured
#: ZMP, CPS, 2 of 6 perturbations; 1.1e-10 m on zmp_cmd, 1.8e-11 m on cp, 8.5e-14 m on com),
#: 6.2e-11 m/s on the COM velocity, 0 on the plan-derived columns. The tolerances are about
#: 3x those largest values.
BIPED_ATOL_POS = 2e-9
#: Biped, COM velocity columns [m/s] (see :data:`BIPED_ATOL_POS`).
BIPED_ATOL_VEL = 2e-10
#: Biped columns that depend on time and the plan only (no physics): the LIP tolerance.
PLAN_COLUMNS = frozenset({"time", "cp_des_x", "cp_des_y", "cp_ref_x", "cp_ref_y", "dT_now",
                          "foot_left_x", "foot_left_y", "foot_left_z",
                          "foot_right_x", "foot_right_y", "foot_right_z"})  # fmt: skip
INT_COLUMNS = frozenset(META["int_columns"])
BIPED_EXTRA_TIME = 1.0

_MARKS = {
    "lip_inprocess": (),
    "lip_pythonfmu": (pytest.mark.fmu,),
    "lip_native": (pytest.mark.fmu,),
    "biped_inprocess": (pytest.mark.mujoco, pytest.mark.slow),
    "biped_fmu": (pytest.mark.fmu, pytest.mark.mujoco, pytest.mark.slow),
}


def _superseded(run: dict[str, Any]) -> bool:
    """A main-set run that the preview set recorded again."""
    return any(run["path"] == f["path"] and run["controller"] == r["controller"]
               for f in PREVIEW_META["files"].values() for r in f["runs"].values())  # fmt: skip


def _cases() -> list[Any]:
    out = []
    for meta in (META, PREVIEW_META):
        for name, f in sorted(meta["files"].items(),
                              key=lambda kv: list(_MARKS).index(kv[1]["path"])):  # fmt: skip
            for key, run in f["runs"].items():
                if meta is META and _superseded(run):
                    continue
                tag = f"{run['path']}-{run['controller']}-{run['scenario']}"
                out.append(pytest.param(name, key, run, marks=_MARKS[run["path"]], id=tag))
    return out


@cache
def _golden(name: str) -> dict[str, np.ndarray]:
    with np.load(DATA / name) as z:
        return {k: z[k] for k in z.files}


# ------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="session")
def golden_fmu_dir(fmu_dir: Path) -> Path:
    """The pythonfmu FMUs (``cpwalk build``) of the code under test (the session's shared
    build, tests/conftest.py)."""
    return fmu_dir


@pytest.fixture(scope="session")
def golden_native_dir(native_fmu_dir: Path) -> Path:
    """The native FMUs (``cpwalk build --native``) of the code under test: their folder."""
    return native_fmu_dir


# ------------------------------------------------------------------------------ re-running
def _rerun(run: dict[str, Any], request: pytest.FixtureRequest) -> SimulationResult:
    """The recorded call of ``run`` (see ``record_golden.CALLS``) with the current code."""
    path, controller, scenario = run["path"], run["controller"], run["scenario"]
    plan = default_gait()
    if path == "lip_inprocess":
        from verification.benchmark import simulate_controller

        return simulate_controller(controller, plan, get_scenario(scenario))
    from fmu.cosim import run_cosim

    if path in ("lip_pythonfmu", "lip_native"):
        fixture = "golden_fmu_dir" if path == "lip_pythonfmu" else "golden_native_dir"
        sc = get_scenario(scenario)
        plant = sc.plant(plan.params.com_height, plan.params.gravity)
        return run_cosim(controller, request.getfixturevalue(fixture), plan=plan, plant=plant,
                         push=sc.push)  # fmt: skip
    from cpmodel.biped import BipedParameters, simulate_biped

    params = BipedParameters.for_plan(plan)
    if path == "biped_inprocess":
        if BIPED_EXTRA_TIME == 1.0 and scenario == "nominal":  # the session's shared run
            return request.getfixturevalue("biped_benchmark_walk")(controller)
        return simulate_biped(plan, controller, params=params, extra_time=BIPED_EXTRA_TIME,
                              record_qpos=False)  # fmt: skip
    assert path == "biped_fmu", path
    return run_cosim(controller, request.getfixturevalue("golden_fmu_dir"), plan=plan,
                     plant=params, plant_name="biped", extra_time=BIPED_EXTRA_TIME)  # fmt: skip


def _tolerance(path: str, column: str) -> float:
    if column in INT_COLUMNS:
        return 0.0
    if path.startswith("lip") or column in PLAN_COLUMNS:
        return LIP_ATOL
    return BIPED_ATOL_VEL if column.startswith("com_v") else BIPED_ATOL_POS


# ------------------------------------------------------------------------------ tests
@pytest.mark.parametrize(("name", "key", "run"), _cases())
def test_golden_trajectory(
    name: str, key: str, run: dict[str, Any], request: pytest.FixtureRequest
) -> None:
    """The current code reproduces the recorded run at every stored row."""
    gold = _golden(name)
    res = _rerun(run, request)
    n = int(gold[f"{key}/_n_rows"])
    assert len(res.time) == n, f"{run['path']} {key}: {len(res.time)} rows, golden {n}"
    rows = gold[f"{key}/_rows"]
    columns = [k.rsplit("/", 1)[1] for k in gold if k.startswith(f"{key}/")
               and not k.rsplit("/", 1)[1].startswith("_")]  # fmt: skip
    assert len(columns) >= len(META["columns"])
    t = gold[f"{key}/time"]
    failures = []
    for c in columns:
        g = gold[f"{key}/{c}"]
        v = np.asarray(res[c])[rows]
        tol = _tolerance(run["path"], c)
        err = np.abs(v.astype(np.float64) - g.astype(np.float64))
        worst = int(np.argmax(err))
        if not err[worst] <= tol:  # also catches NaN
            failures.append(f"{c}: max |diff| {err[worst]:.3g} > {tol:g} at t = {t[worst]:.3f} s "
                            f"(now {v[worst].item()!r}, golden {g[worst].item()!r})")  # fmt: skip
    source = (PREVIEW_META if name in PREVIEW_META["files"] else META)["source_commit"]
    assert not failures, (f"{run['path']} {key} differs from the golden of {source[:7]} "
                          f"({name}):\n  " + "\n  ".join(failures))  # fmt: skip
    if run["path"].startswith("biped"):
        assert not res.meta["fallen"]


def test_golden_inputs_unchanged() -> None:
    """The plan, the scenarios and the biped parameters are still those of the recording.

    (Fields added since the recording are not compared; their defaults must keep the
    behaviour, which the trajectory tests check.)
    """
    from dataclasses import asdict

    plan = default_gait()
    p = asdict(plan.params)
    for k, v in META["plan"].items():
        now = list(p[k]) if isinstance(p[k], tuple) else p[k]
        assert now == v, f"default_gait().params.{k} = {now!r}, recorded {v!r}"
    runs = [r for f in META["files"].values() for r in f["runs"].values()]
    for r in runs:
        if "scenario_params" in r:
            sc = asdict(SCENARIOS[r["scenario"]])
            for k, v in r["scenario_params"].items():
                assert json.loads(json.dumps(sc[k])) == v, (r["scenario"], k, sc[k], v)
    biped = [r for r in runs if r["path"].startswith("biped")]
    if biped:
        pytest.importorskip("mujoco")
        from cpmodel.biped import BipedParameters

        bp = asdict(BipedParameters.for_plan(plan))
        for k, v in biped[0]["plant"].items():
            assert json.loads(json.dumps(bp[k])) == v, (k, bp[k], v)


def test_golden_files_consistent() -> None:
    """Every file names the same commit and stride as its meta (golden_meta.json, or the
    preview set's); rows are as stated; the preview set re-records only preview runs."""
    assert (set(META["files"]) | set(PREVIEW_META["files"])
            == {p.name for p in DATA.glob("golden_*.npz")})  # fmt: skip
    # the same plan (fields added since the main recording keep their behaviour-free defaults)
    assert all(PREVIEW_META["plan"][k] == v for k, v in META["plan"].items())
    assert PREVIEW_META["stride"] == META["stride"]
    assert {r["controller"] for f in PREVIEW_META["files"].values()
            for r in f["runs"].values()} == {"preview"}  # fmt: skip
    for top, name, f in [(m, n, f) for m in (META, PREVIEW_META) for n, f in m["files"].items()]:
        gold = _golden(name)
        meta = json.loads(str(gold["_meta"]))
        assert (meta["source_commit"], meta["stride"]) == (top["source_commit"], top["stride"])
        assert not meta["source_dirty"]
        for key, run in f["runs"].items():
            n = int(gold[f"{key}/_n_rows"])
            assert n == run["n_rows"]
            rows = gold[f"{key}/_rows"]
            assert rows[-1] == n - 1
            assert np.array_equal(rows[:-1], np.arange(0, n - 1, META["stride"])[: len(rows) - 1])
            for c in META["columns"]:
                assert gold[f"{key}/{c}"].dtype == (np.int64 if c in INT_COLUMNS else np.float64)
