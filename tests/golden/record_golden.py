"""Record the golden baseline trajectories of ``tests/test_golden.py`` (a script, not a test).

Run it on a clean checkout of the commit the data is to describe, with that checkout's
packages shadowing any other installation, e.g. for the baseline stored in ``tests/data``::

    git clone <repo> /tmp/golden_src && git -C /tmp/golden_src checkout <commit>
    PYTHONPATH=/tmp/golden_src .venv/bin/python tests/golden/record_golden.py --out tests/data

The script records whatever commit ``cpmodel`` is imported from: it reads that commit with
``git rev-parse HEAD`` in the folder above ``cpmodel/`` and refuses to run if that checkout
has uncommitted changes to tracked files (``--allow-dirty`` overrides, for experiments only:
the data would then describe no commit). The commit named in ``golden_meta.json``
(``source_commit``) is the one the data must be reproduced on; never record against a working
tree that other people are editing.

What is recorded (the default gait plan, :func:`cpmodel.gait.default_gait`, everywhere)
---------------------------------------------------------------------------------------
``lip_inprocess``
    every controller (cpt, cps, preview) x every scenario of
    :data:`verification.scenarios.SCENARIOS`, in process, with the benchmark's call
    ``verification.benchmark.simulate_controller(controller, plan, scenario)``;
``lip_pythonfmu``
    the same 18 runs through the pythonfmu FMUs (``fmu.build.build_fmus``, what
    ``cpwalk build`` does) with ``fmu.cosim.run_cosim(controller, fmu_dir, plan=plan,
    plant=scenario.plant(z_c, g), push=scenario.push)`` (what ``cpwalk cosim`` does);
``lip_native``
    cpt and cps x 6 scenarios through the native FMUs (``fmu.native_build.build_native_fmus``,
    ``cpwalk build --native``; preview has no native FMU), the same ``run_cosim`` call on
    ``fmu_dir / "native"``;
``biped_inprocess``
    cpt, cps, preview on the MuJoCo biped as the biped benchmark runs them
    (``verification.biped_bench.run_biped_bench``): ``cpmodel.biped.simulate_biped(plan,
    controller, params=BipedParameters.for_plan(plan), extra_time=1.0, record_qpos=False)``;
``biped_fmu``
    the same three through the controller FMU and the ``BipedPlant`` FMU:
    ``run_cosim(controller, fmu_dir, plan=plan, plant=BipedParameters.for_plan(plan),
    plant_name="biped", extra_time=1.0)``.

Named sets (``--name NAME --controllers ... --paths ...``)
-------------------------------------------------------
A part of the baseline recorded again on a later commit, because the behaviour changed on
purpose, goes into its own files ``golden_<path>_<NAME>.npz`` and ``golden_<NAME>_meta.json``
(with that commit), and ``tests/test_golden.py`` checks those runs against it instead of the
main set. ``preview``: the preview runs recorded again when every preview path took its gains
from the generated SDA solution instead of ``control.dlqr`` (the main set keeps the
``control.dlqr`` runs, which ``tests/test_native_preview.py`` compares the native FMU with)::

    PYTHONPATH=/tmp/golden_src .venv/bin/python tests/golden/record_golden.py --out tests/data \
        --name preview --controllers preview \
        --paths lip_inprocess lip_pythonfmu biped_inprocess biped_fmu

Storage
-------
One ``golden_<path>.npz`` per path (``np.savez_compressed``), keys ``<controller>/<scenario>/
<column>`` for the DESIGN.md time-series columns (:data:`COLUMNS`; the biped also ``fallen``),
float64 at full precision (integers as int64), at the rows ``<controller>/<scenario>/_rows``
(every ``stride``-th control period from row 0, plus the last row); ``.../_n_rows`` is the
length of the full run. Each file has a ``_meta`` key (a JSON string) and ``golden_meta.json``
holds the same for all files: source commit, stride, date, library versions, platform, the
plan's parameters, per run its controller, scenario, plant parameters, push, extra time and
the call, and the largest differences between the paths measured on the full runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import importlib.metadata
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import cpmodel
from cpmodel.biped import BipedParameters, simulate_biped
from cpmodel.gait import default_gait
from fmu.build import build_fmus
from fmu.cosim import run_cosim
from fmu.native_build import build_native_fmus
from verification.benchmark import simulate_controller
from verification.scenarios import CONTROLLERS, SCENARIOS

#: DESIGN.md time-series columns stored for every run.
COLUMNS: tuple[str, ...] = (
    "time",
    "com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y",
    "zmp_cmd_x", "zmp_cmd_y", "zmp_des_x", "zmp_des_y",
    "cp_x", "cp_y", "cp_des_x", "cp_des_y", "cp_ref_x", "cp_ref_y", "dT_now",
    "foot_left_x", "foot_left_y", "foot_left_z", "foot_right_x", "foot_right_y", "foot_right_z",
    "support", "step_index",
)  # fmt: skip
#: Integer columns (compared exactly).
INT_COLUMNS: tuple[str, ...] = ("support", "step_index", "fallen")
#: Extra columns of the biped paths.
BIPED_COLUMNS: tuple[str, ...] = ("fallen",)
#: Simulated time after the plan on the biped, as in the biped benchmark (not quick) [s].
BIPED_EXTRA_TIME = 1.0
#: Controllers with a native FMU.
NATIVE_CONTROLLERS: tuple[str, ...] = ("cpt", "cps")
#: Default row stride (control periods).
DEFAULT_STRIDE = 10

PATHS: tuple[str, ...] = (
    "lip_inprocess", "lip_pythonfmu", "lip_native", "biped_inprocess", "biped_fmu",
)  # fmt: skip
CALLS: dict[str, str] = {
    "lip_inprocess": "verification.benchmark.simulate_controller(controller, default_gait(), "
    "verification.scenarios.get_scenario(scenario))",
    "lip_pythonfmu": "fmu.cosim.run_cosim(controller, fmu_dir, plan=plan, "
    "plant=sc.plant(plan.params.com_height, plan.params.gravity), push=sc.push) "
    "with fmu_dir from fmu.build.build_fmus(fmu_dir)",
    "lip_native": "fmu.cosim.run_cosim(controller, fmu_dir / 'native', plan=plan, "
    "plant=sc.plant(plan.params.com_height, plan.params.gravity), push=sc.push) "
    "with fmu.native_build.build_native_fmus(fmu_dir)",
    "biped_inprocess": "cpmodel.biped.simulate_biped(plan, controller, "
    "params=BipedParameters.for_plan(plan), extra_time=1.0, record_qpos=False)",
    "biped_fmu": "fmu.cosim.run_cosim(controller, fmu_dir, plan=plan, "
    "plant=BipedParameters.for_plan(plan), plant_name='biped', extra_time=1.0)",
}


def _jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return obj


def source_commit(allow_dirty: bool) -> tuple[str, Path, bool]:
    """The commit ``cpmodel`` is imported from, its checkout, and whether it is dirty."""
    root = Path(cpmodel.__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], check=True,
                              capture_output=True, text=True).stdout.strip()  # fmt: skip
        status = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                 "--untracked-files=no"], check=True, capture_output=True,
                                text=True).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError) as exc:
        sys.exit(f"record_golden: {root} (where cpmodel is imported from) is no git "
                 f"checkout: {exc}")
    dirty = bool(status)
    if dirty and not allow_dirty:
        sys.exit(f"record_golden: {root} has uncommitted changes; record on a clean checkout "
                 f"(or pass --allow-dirty for an experiment):\n{status}")  # fmt: skip
    return head, root, dirty


def versions() -> dict[str, str]:
    """Versions of Python and of the libraries the trajectories depend on."""
    out = {"python": platform.python_version()}
    for dist in ("casadi", "numpy", "scipy", "mujoco", "fmpy", "pythonfmu"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    try:
        cc = subprocess.run(["cc", "--version"], capture_output=True, text=True, check=False)
        out["cc"] = cc.stdout.splitlines()[0] if cc.stdout else "unknown"
    except OSError:
        out["cc"] = "none"
    return out


def stored_rows(n: int, stride: int) -> np.ndarray:
    """Row indices kept of a run of ``n`` rows: every ``stride``-th from 0, plus the last."""
    return np.unique(np.r_[np.arange(0, n, stride), n - 1]).astype(np.int64)


def run_path(path: str, controller: str, scenario: str, fmu_dir: Path) -> Any:
    """One run of ``path`` (see the module docstring for the calls)."""
    plan = default_gait()
    if path == "lip_inprocess":
        return simulate_controller(controller, plan, SCENARIOS[scenario])
    if path in ("lip_pythonfmu", "lip_native"):
        sc = SCENARIOS[scenario]
        plant = sc.plant(plan.params.com_height, plan.params.gravity)
        d = fmu_dir if path == "lip_pythonfmu" else fmu_dir / "native"
        return run_cosim(controller, d, plan=plan, plant=plant, push=sc.push)
    params = BipedParameters.for_plan(plan)
    if path == "biped_inprocess":
        return simulate_biped(plan, controller, params=params,  # type: ignore[arg-type]
                              extra_time=BIPED_EXTRA_TIME, record_qpos=False)  # fmt: skip
    if path == "biped_fmu":
        return run_cosim(controller, fmu_dir, plan=plan, plant=params, plant_name="biped",
                         extra_time=BIPED_EXTRA_TIME)  # fmt: skip
    raise ValueError(path)


def runs_of(path: str, controllers: tuple[str, ...] = CONTROLLERS) -> list[tuple[str, str]]:
    """(controller, scenario) pairs of ``path`` (of ``controllers`` only)."""
    if path.startswith("biped"):
        return [(c, "nominal") for c in CONTROLLERS if c in controllers]
    ctrls = NATIVE_CONTROLLERS if path == "lip_native" else CONTROLLERS
    return [(c, s) for c in ctrls if c in controllers for s in SCENARIOS]


def run_meta(path: str, controller: str, scenario: str, res: Any) -> dict[str, Any]:
    """JSON-ready description of one run."""
    plan = default_gait()
    meta: dict[str, Any] = {"controller": controller, "scenario": scenario, "path": path,
                            "call": CALLS[path], "n_rows": len(res.time),
                            "evaluator": res.meta.get("evaluator")}  # fmt: skip
    if path.startswith("lip"):
        sc = SCENARIOS[scenario]
        meta["scenario_params"] = _jsonable(sc)
        meta["plant"] = _jsonable(sc.plant(plan.params.com_height, plan.params.gravity))
        meta["push"] = _jsonable(sc.push)
        meta["extra_time"] = 0.0
    else:
        meta["plant"] = _jsonable(BipedParameters.for_plan(plan))
        meta["push"] = None
        meta["extra_time"] = BIPED_EXTRA_TIME
        meta["fallen"] = bool(res.meta.get("fallen"))
        meta["loop"] = res.meta.get("loop")
    return meta


def _max_diff(a: Any, b: Any, columns: tuple[str, ...]) -> dict[str, float]:
    out = {}
    for c in columns:
        x, y = np.asarray(a[c], dtype=float), np.asarray(b[c], dtype=float)
        out[c] = float(np.max(np.abs(x - y))) if x.shape == y.shape else float("inf")
    return out


def main(argv: list[str] | None = None) -> int:
    """Command line; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent.parent / "data",
                    help="output folder (default: tests/data)")
    ap.add_argument("--stride", type=int, default=DEFAULT_STRIDE,
                    help="keep every STRIDE-th control period (and the last row)")
    ap.add_argument("--paths", nargs="+", choices=PATHS, default=list(PATHS))
    ap.add_argument("--fmu-dir", type=Path, default=None,
                    help="build the FMUs here (default: a temporary folder)")
    ap.add_argument("--controllers", nargs="+", choices=CONTROLLERS, default=list(CONTROLLERS),
                    help="record the runs of these controllers only")
    ap.add_argument("--name", default="",
                    help="a named baseline set: files golden_<path>_<NAME>.npz and its own "
                         "golden_<NAME>_meta.json (re-recorded runs that supersede the main "
                         "baseline's, see tests/test_golden.py)")
    ap.add_argument("--allow-dirty", action="store_true",
                    help="record an uncommitted checkout (experiments only)")
    args = ap.parse_args(argv)
    commit, root, dirty = source_commit(args.allow_dirty)
    print(f"record_golden: recording commit {commit} from {root}"
          f"{' (DIRTY)' if dirty else ''}, stride {args.stride}")  # fmt: skip
    tmp = None
    fmu_dir = args.fmu_dir
    if fmu_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="cpwalk_golden_fmus_")
        fmu_dir = Path(tmp.name)
    if any("fmu" in p or "native" in p for p in args.paths):
        t0 = time.perf_counter()
        build_fmus(fmu_dir)
        if "lip_native" in args.paths:
            build_native_fmus(fmu_dir)
        print(f"  FMUs built in {fmu_dir} ({time.perf_counter() - t0:.1f} s)")
    common: dict[str, Any] = {
        "source_commit": commit,
        "source_dirty": dirty,
        "source_dir": str(root),
        "recorded_at": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "stride": args.stride,
        "versions": versions(),
        "platform": platform.platform(),
        "plan": _jsonable(default_gait().params),
        "columns": list(COLUMNS),
        "int_columns": list(INT_COLUMNS),
        "recorder": "tests/golden/record_golden.py",
    }
    args.out.mkdir(parents=True, exist_ok=True)
    full: dict[str, dict[tuple[str, str], Any]] = {}
    files: dict[str, Any] = {}
    for path in args.paths:
        arrays: dict[str, np.ndarray] = {}
        runs: dict[str, Any] = {}
        full[path] = {}
        cols = COLUMNS + (BIPED_COLUMNS if path.startswith("biped") else ())
        for controller, scenario in runs_of(path, tuple(args.controllers)):
            t0 = time.perf_counter()
            res = run_path(path, controller, scenario, fmu_dir)
            full[path][(controller, scenario)] = res
            key = f"{controller}/{scenario}"
            rows = stored_rows(len(res.time), args.stride)
            for c in cols:
                v = np.asarray(res[c])
                v = v.astype(np.int64) if c in INT_COLUMNS else v.astype(np.float64)
                arrays[f"{key}/{c}"] = v[rows]
            arrays[f"{key}/_rows"] = rows
            arrays[f"{key}/_n_rows"] = np.int64(len(res.time))
            runs[key] = run_meta(path, controller, scenario, res)
            print(f"  {path} {key}: {len(res.time)} rows, {len(rows)} kept "
                  f"({time.perf_counter() - t0:.1f} s)")  # fmt: skip
        name = f"golden_{path}_{args.name}.npz" if args.name else f"golden_{path}.npz"
        fmeta = {**common, "path": path, "call": CALLS[path], "runs": runs}
        arrays["_meta"] = np.array(json.dumps(fmeta, sort_keys=True))
        np.savez_compressed(args.out / name, **arrays)
        files[name] = {"path": path, "call": CALLS[path], "runs": runs}
    # agreement between the paths at this commit, on the full runs
    agreement: dict[str, Any] = {}
    pairs = [("lip_pythonfmu", "lip_inprocess"), ("lip_native", "lip_inprocess"),
             ("lip_native", "lip_pythonfmu"), ("biped_fmu", "biped_inprocess")]  # fmt: skip
    for a, b in pairs:
        if a in full and b in full:
            for k in full[a]:
                d = _max_diff(full[a][k], full[b][k], COLUMNS)
                worst = max(d, key=d.__getitem__)
                agreement[f"{a} vs {b}: {k[0]}/{k[1]}"] = {"max": d[worst], "column": worst,
                                                           "per_column": d}  # fmt: skip
                print(f"  {a} vs {b} {k[0]}/{k[1]}: max |diff| {d[worst]:.3g} ({worst})")
    meta_path = args.out / (f"golden_{args.name}_meta.json" if args.name else "golden_meta.json")
    meta: dict[str, Any] = {}
    if meta_path.is_file() and (set(args.paths) != set(PATHS) or args.name):
        # a partial re-recording merges into the existing meta only on the same commit/stride
        old = json.loads(meta_path.read_text())
        if (old.get("source_commit"), old.get("stride")) == (commit, args.stride):
            meta = old
        else:
            print(f"  {meta_path} describes another commit or stride: rewritten")
    meta_files = {**meta.get("files", {}), **files}
    meta_agree = {**meta.get("path_agreement", {}), **agreement}
    meta_path.write_text(json.dumps({**common, "files": meta_files,
                                     "path_agreement": meta_agree},
                                    indent=1, sort_keys=True, allow_nan=False) + "\n")  # fmt: skip
    total = sum(f.stat().st_size for f in args.out.glob("golden_*"))
    print(f"record_golden: wrote {len(files)} files to {args.out} ({total / 1e6:.2f} MB golden_*)")
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
