r"""What a worker does for a campaign: build the system of a sample, simulate it, measure it.

:func:`run_chunk` is the Dask task: it runs a list of samples and returns one row per sample
(:data:`verification.campaign.results.OUTCOME_COLUMNS`). A sample whose simulation raises is
recorded with its error message; a sample that hangs is stopped by a watchdog that ends the
worker process after the spec's ``time_limit`` (the scheduler then reruns the task on a
restarted worker, and the runner records a sample that keeps killing workers,
:mod:`verification.campaign.runner`). The same holds for a crash (segfault) of an FMU.

Per worker process, :class:`FmuShipment` (a worker plugin, installed on every worker that
joins, also on restarted ones) unpacks the FMUs the client built once (keyed by their digest),
:func:`instance_pool` keeps their instances (extracted and instantiated once, ``fmi2Reset`` for
every sample) and :func:`worker_environment` reports what the runner checks (cpwalk version and
code digest, C compiler) before any task runs. Compiled loops are built once per process and
spec (:func:`warm_up_worker`, before a task's time limit starts) and cached on disk by
:func:`cpmodel.codegen.compile_source` (safe under concurrent workers). In-process CPT/CPS
walks run in batches (:mod:`verification.campaign.batch`).

Outcome of a sample (:func:`outcome`): on the LIP ``fell`` is the benchmark's divergence rule
(:func:`verification.benchmark.sweep_point`: the CP error exceeds the metrics' divergence limit
or the walk does not end at rest within ``REST_TOLERANCE`` = 1 cm), ``fall_time`` the first
instant the CP error exceeds the limit (the end of the run if only the final rule fails; NaN
if it did not fall); on the biped both come from the plant's fall flag. ``max_cp_error``,
``final_com_error`` and ``min_zmp_margin`` are :func:`verification.metrics.compute_metrics`'s
definitions, computed by :func:`~verification.metrics.run_outcome` (only these).
"""

from __future__ import annotations

import hashlib
import inspect
import os
import sys
import tempfile
import threading
import time
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from distributed.diagnostics.plugin import WorkerPlugin

from cpmodel.codegen import have_compiler
from cpmodel.cp_control import ControlMode
from cpmodel.gait import GaitParameters, GaitPlan, default_gait
from cpmodel.parameters import dataclass_fields, parameters_of
from cpmodel.perturbed import PlantPerturbation, perturbed_event_loop, simulate_cp_perturbed
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import PushProfile, SimulationResult, simulate_preview
from fmu.master import InstancePool
from verification.benchmark import REST_TOLERANCE
from verification.campaign import sampling
from verification.campaign.batch import BatchWalk, campaign_event_loop, run_batch
from verification.campaign.sampling import sample_values
from verification.campaign.spec import PUSH_FIELDS, CampaignSpec, name_kind
from verification.cps_walk import simulate_cps_free
from verification.metrics import RUN_OUTCOME_COLUMNS, RunOutcome, compute_metrics, run_outcome

__all__ = [
    "DIVERGENCE_LIMIT",
    "WATCHDOG_EXIT",
    "FmuShipment",
    "SampleSystem",
    "batchable",
    "build_plan",
    "build_system",
    "code_digest",
    "fmu_digest",
    "fmu_directory",
    "instance_pool",
    "outcome",
    "run_batch_chunk",
    "run_chunk",
    "run_sample",
    "run_sample_meta",
    "shipped_directory",
    "simulate_sample",
    "warm_up_worker",
    "worker_environment",
]

#: Exit status of a worker process the watchdog ends (a sample exceeded its time limit).
WATCHDOG_EXIT = 75
#: The metrics' divergence limit of the CP error [m] (verification.metrics.compute_metrics).
DIVERGENCE_LIMIT: float = inspect.signature(compute_metrics).parameters["divergence_limit"].default
_ROOT = Path(__file__).resolve().parents[2]


class SampleSystem:
    """The objects one sample runs: plan, plant, perturbation, push (validated).

    Parameters
    ----------
    plan : GaitPlan
    plant : LipPlantParameters or cpmodel.biped.BipedParameters
    perturbation : PlantPerturbation
    push : PushProfile or None
    """

    def __init__(self, plan: GaitPlan, plant: Any, perturbation: PlantPerturbation,
                 push: PushProfile | None) -> None:  # fmt: skip
        self.plan, self.plant, self.perturbation, self.push = plan, plant, perturbation, push


def _with_pairs(model: str, values: dict[str, Any]) -> dict[str, Any]:
    """``values`` plus the defaults of the other members of any pair field it touches."""
    out = dict(values)
    touched = {p.field_name for p in parameters_of(model) if p.name in values}
    for p in parameters_of(model):
        if p.field_index is not None and p.field_name in touched:
            out.setdefault(p.name, p.default)
    return out


def build_plan(spec: CampaignSpec, values: dict[str, Any]) -> GaitPlan:
    """The sample's gait plan from its plan parameters: the straight plan, or the spec's
    footstep plan (``plan``) with the sample's other plan parameters."""
    plan_values = {n: v for n, v in values.items() if name_kind(n, spec.plant, spec.backend)
                   == "plan"}  # fmt: skip
    key = (spec.digest, tuple(sorted(plan_values.items(), key=lambda kv: kv[0])))
    plan = _PLANS.get(key)
    if plan is None:
        fields = dataclass_fields("GaitParameters", _with_pairs("GaitParameters", plan_values))
        if spec.plan:
            plan = GaitPlan.from_footsteps(spec.plan, GaitParameters(**fields))
        else:
            plan = default_gait(**fields)
        if len(_PLANS) >= _PLAN_CACHE_SIZE:
            _PLANS.pop(next(iter(_PLANS)))
        _PLANS[key] = plan
    return plan


#: Plans a process keeps (a campaign that varies only plant quantities builds one plan).
_PLAN_CACHE_SIZE = 64
_PLANS: dict[tuple[Any, ...], GaitPlan] = {}


def build_system(spec: CampaignSpec, values: dict[str, Any]) -> SampleSystem:
    """Plan, plant, perturbation and push of a sample (InvalidParameterError if invalid)."""
    plan = build_plan(spec, values)
    kinds = {n: name_kind(n, spec.plant, spec.backend) for n in values}
    push_v = {n: v for n, v in values.items() if kinds[n] == "push"}
    push = None
    if push_v:
        d = {n: v[0] for n, v in PUSH_FIELDS.items()}
        d.update(push_v)
        push = PushProfile((d["push_fx"], d["push_fy"]), d["push_t0"], d["push_duration"])
    pert_v = {n: v for n, v in values.items() if kinds[n] == "perturbation"}
    perturbation = PlantPerturbation(**pert_v)
    shared = {"com_height": plan.params.com_height, "gravity": plan.params.gravity}
    shared.update({n.split(".", 1)[1]: v for n, v in values.items() if kinds[n] == "model_error"})
    plant_v = {n: v for n, v in values.items() if kinds[n] == "plant"}
    if spec.plant == "biped":
        from fmu.cosim import biped_plant_of

        plant: Any = biped_plant_of(plan, plant_v)
    else:
        fields = dataclass_fields("LipPlantParameters",
                                  _with_pairs("LipPlantParameters", {**shared, **plant_v}))
        plant = LipPlantParameters(**fields)
    return SampleSystem(plan, plant, perturbation, push)


def simulate_sample(spec: CampaignSpec, system: SampleSystem,
                    fmu_dir: Path | None = None) -> SimulationResult:  # fmt: skip
    """Run one sample on the spec's backend."""
    extra = spec.extra_time
    if spec.backend == "inprocess":
        if spec.controller == "preview":
            return simulate_preview(system.plan, plant=system.plant, push=system.push,
                                    extra_time=extra)  # fmt: skip
        mode = ControlMode.CPT if spec.controller == "cpt" else ControlMode.CPS
        if not spec.support_polygon:
            return simulate_cps_free(system.plan, system.plant, extra_time=extra, mode=mode)
        return simulate_cp_perturbed(system.plan, mode, plant=system.plant,
                                     perturbation=system.perturbation, push=system.push,
                                     extra_time=extra)  # fmt: skip
    from fmu.cosim import run_cosim

    if fmu_dir is None:
        raise RuntimeError(f"the {spec.backend} backend needs fmu_dir, the folder of the "
                           "campaign's FMUs (DIR/fmus, DIR/fmus/native for native)")
    return run_cosim(spec.controller, fmu_dir, plan=system.plan, plant=system.plant,
                     push=system.push, plant_name=spec.plant, extra_time=extra,
                     pool=instance_pool(fmu_dir), columns=RUN_OUTCOME_COLUMNS,
                     perturbation=system.perturbation)  # fmt: skip


def outcome(spec: CampaignSpec, res: SimulationResult) -> dict[str, Any]:
    """``fell``, ``fall_time``, ``max_cp_error``, ``final_com_error``, ``min_zmp_margin``
    of a run (module docstring)."""
    m = run_outcome(res, divergence_limit=DIVERGENCE_LIMIT)
    if spec.plant == "biped":
        ft = res.meta.get("fall_time")
        return _outcome_row(m, bool(res.meta["fallen"]),
                            float(ft) if ft is not None else float("nan"))  # fmt: skip
    return _lip_outcome(m, float(res.time[-1]))


def _lip_outcome(m: RunOutcome, end_time: float) -> dict[str, Any]:
    """The LIP's fall rule (sweep_point's) and fall time on the outcome of a walk."""
    fell = not (m.stable and m.final_com_error < REST_TOLERANCE)
    fall_time = m.first_divergence_time
    if fell and not np.isfinite(fall_time):
        fall_time = end_time
    return _outcome_row(m, fell, fall_time)


def _outcome_row(m: RunOutcome, fell: bool, fall_time: float) -> dict[str, Any]:
    return {"fell": fell, "fall_time": fall_time, "max_cp_error": m.max_cp_error,
            "final_com_error": m.final_com_error, "min_zmp_margin": m.min_zmp_margin}


def _error_row(message: str) -> dict[str, Any]:
    nan = float("nan")
    return {"fell": False, "fall_time": nan, "max_cp_error": nan, "final_com_error": nan,
            "min_zmp_margin": nan, "error": message}  # fmt: skip


def run_sample(spec: CampaignSpec, i: int, fmu_dir: Path | None = None) -> dict[str, Any]:
    """The table row of sample ``i`` (varied values, outcome, ``error``, ``wall_time``)."""
    return run_sample_meta(spec, i, fmu_dir)[0]


def run_sample_meta(
    spec: CampaignSpec, i: int, fmu_dir: Path | None = None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """:func:`run_sample` and the ``meta`` of its simulation result (empty if it failed):
    the FMU backends' master timings there let benchmarks split a sample's wall time."""
    values = sample_values(spec, i)
    row: dict[str, Any] = {"sample": i}
    row.update({n: values[n] for n in spec.varied})
    meta: dict[str, Any] = {}
    t0 = time.perf_counter()
    try:
        system = build_system(spec, values)
        res = simulate_sample(spec, system, fmu_dir)
        meta = res.meta
        row.update(outcome(spec, res))
        row["error"] = ""
    except Exception as exc:  # a failed sample is a result, not the end of the campaign
        row.update(_error_row(f"{type(exc).__name__}: {exc}"))
    row["wall_time"] = time.perf_counter() - t0
    return row, meta


class _Watchdog:
    """Ends the process if a sample runs longer than its limit (a hung FMU cannot be
    interrupted from Python; the Dask nanny restarts the worker).

    One daemon thread per process polls a deadline every :data:`_WATCHDOG_POLL` s; arming and
    disarming only set the deadline (a thread per sample costs the walk ~50 % under the GIL:
    its start and wake-up contend with the sample's NumPy work).
    """

    _deadline: float | None = None
    _thread: threading.Thread | None = None
    _lock = threading.Lock()

    def __init__(self, limit: float) -> None:
        self._limit = limit

    @classmethod
    def _watch(cls) -> None:
        while True:
            time.sleep(_WATCHDOG_POLL)
            deadline = cls._deadline
            if deadline is not None and time.monotonic() > deadline:
                os._exit(WATCHDOG_EXIT)

    def __enter__(self) -> _Watchdog:
        with _Watchdog._lock:
            if _Watchdog._thread is None:
                _Watchdog._thread = threading.Thread(target=_Watchdog._watch, daemon=True,
                                                     name="cpwalk-watchdog")  # fmt: skip
                _Watchdog._thread.start()
        _Watchdog._deadline = time.monotonic() + self._limit
        return self

    def __exit__(self, *exc: object) -> None:
        _Watchdog._deadline = None


#: Polling period of the watchdog [s] (a hung sample ends at most this after its limit).
_WATCHDOG_POLL = 0.2


_POOLS: dict[str, InstancePool] = {}
_POOL_KEYS: dict[str, str] = {}


def instance_pool(fmu_dir: Path) -> InstancePool:
    """The process's FMU instances of ``fmu_dir``: each FMU extracted and instantiated once
    per worker, reset for every sample (:class:`fmu.master.InstancePool`)."""
    key = _POOL_KEYS.get(str(fmu_dir))
    if key is None:
        key = _POOL_KEYS[str(fmu_dir)] = str(Path(fmu_dir).resolve())
    pool = _POOLS.get(key)
    if pool is None:
        pool = _POOLS[key] = InstancePool()
    return pool


_FMU_DIRS: dict[str, Path] = {}
_FMU_LOCK = threading.Lock()


def fmu_digest(blobs: dict[str, bytes]) -> str:
    """The key of a set of FMUs (file name -> bytes)."""
    digest = hashlib.sha256(b"".join(k.encode() + v for k, v in sorted(blobs.items())))
    return digest.hexdigest()[:16]


def fmu_directory(blobs: dict[str, bytes]) -> Path:
    """The shipped FMUs (file name -> bytes) unpacked once per process, keyed by digest."""
    key = fmu_digest(blobs)
    with _FMU_LOCK:
        path = _FMU_DIRS.get(key)
        if path is None:
            path = Path(tempfile.mkdtemp(prefix=f"cpwalk-fmus-{key}-"))
            for name, data in blobs.items():
                (path / name).write_bytes(data)
            _FMU_DIRS[key] = path
    return path


class FmuShipment(WorkerPlugin):
    """The campaign's FMUs, unpacked on every worker when it joins (also on a worker its
    nanny restarted after a crash: the scheduler installs registered plugins on every new
    worker, so no task depends on data that died with a worker).

    Parameters
    ----------
    blobs : dict
        File name -> bytes of the FMUs.
    """

    def __init__(self, blobs: dict[str, bytes]) -> None:
        self.blobs = blobs
        self.digest = fmu_digest(blobs)
        self.name = f"cpwalk-fmus-{self.digest}"

    def setup(self, worker: Any) -> None:
        fmu_directory(self.blobs)


def shipped_directory(digest: str) -> Path:
    """Where this worker unpacked the FMUs of :class:`FmuShipment` ``digest``.

    Raises
    ------
    RuntimeError
        The shipment never reached this worker.
    """
    path = _FMU_DIRS.get(digest)
    if path is None:
        raise RuntimeError(f"the campaign's FMUs ({digest}) were not shipped to this worker")
    return path


def run_chunk(spec: CampaignSpec, samples: list[int], fmus: str | None = None,
              *, watchdog: bool = True) -> list[dict[str, Any]]:  # fmt: skip
    """The Dask task: the rows of ``samples`` (each under the watchdog if ``watchdog``).

    In-process CPT/CPS walks on the LIP with its support polygon run as one batch
    (:func:`run_batch_chunk`); the others one by one (:func:`run_sample`). ``fmus``: the
    digest of the :class:`FmuShipment` the FMU backends run.
    """
    if batchable(spec):
        return run_batch_chunk(spec, samples, watchdog=watchdog)
    fmu_dir = shipped_directory(fmus) if fmus else None
    rows = []
    warm_up_worker(spec)  # outside the time limits (a restarted worker builds here)
    for i in samples:
        if watchdog:
            with _Watchdog(spec.time_limit):
                rows.append(run_sample(spec, i, fmu_dir))
        else:
            rows.append(run_sample(spec, i, fmu_dir))
    return rows


def batchable(spec: CampaignSpec) -> bool:
    """True if the spec's samples run in batches (in-process CPT/CPS, LIP, support polygon)."""
    return (spec.backend == "inprocess" and spec.plant == "lip" and spec.support_polygon
            and spec.controller in ("cpt", "cps"))  # fmt: skip


def run_batch_chunk(spec: CampaignSpec, samples: list[int], *,
                    watchdog: bool = True) -> list[dict[str, Any]]:  # fmt: skip
    """The rows of ``samples`` from one batch (:func:`verification.campaign.batch.run_batch`:
    many walks per C call, the outcome measured in the loop, the same definitions as
    :func:`outcome`). ``wall_time``: the sample's own set-up plus an equal share of the
    batch. The chunk runs under the watchdog (``time_limit`` per sample) if ``watchdog``.

    Parameters
    ----------
    spec : CampaignSpec
        A spec for which :func:`batchable` is true.
    samples : list of int
    watchdog : bool
    """
    warm_up_worker(spec)  # outside the time limit (a restarted worker builds here)
    if watchdog:
        with _Watchdog(spec.time_limit * len(samples)):
            return _batch_rows(spec, samples)
    return _batch_rows(spec, samples)


def _batch_rows(spec: CampaignSpec, samples: list[int]) -> list[dict[str, Any]]:
    mode = ControlMode.CPT if spec.controller == "cpt" else ControlMode.CPS
    rows: list[dict[str, Any]] = []
    walks: list[BatchWalk] = []
    members: list[int] = []
    for i in samples:
        values = sample_values(spec, i)
        row: dict[str, Any] = {"sample": i, **{n: values[n] for n in spec.varied}}
        t0 = time.perf_counter()
        try:
            system = build_system(spec, values)
            campaign_event_loop(system.perturbation.control_delay)
            walks.append(BatchWalk(system.plan, mode, system.plant, system.perturbation,
                                   system.push, spec.extra_time))  # fmt: skip
            members.append(len(rows))
            row["error"] = ""
        except Exception as exc:  # a failed sample is a result, not the end of the campaign
            row.update(_error_row(f"{type(exc).__name__}: {exc}"))
        row["wall_time"] = time.perf_counter() - t0
        rows.append(row)
    if walks:
        t0 = time.perf_counter()
        results = run_batch(walks, DIVERGENCE_LIMIT)
        share = (time.perf_counter() - t0) / len(walks)
        for k, (m, end) in zip(members, results, strict=True):
            row = rows[k]
            row.update(_error_row(m) if isinstance(m, str) else _lip_outcome(m, end))
            row["wall_time"] += share
    return rows


_WARMED: set[str] = set()


def warm_up_worker(spec: CampaignSpec) -> int:
    """Build the compiled loops of every delay the spec can draw (once per process and spec:
    the runner calls it on every worker before any task, a task again on a worker the nanny
    restarted); the number of loops."""
    if spec.digest in _WARMED:
        return 0
    _WARMED.add(spec.digest)
    try:  # the Functions a sample's plan is built from (built on first use in a process)
        build_system(spec, sampling.sample_values(spec, 0))
    except Exception:  # an invalid draw is that sample's recorded error, not the warm-up's
        pass
    if not (spec.backend == "inprocess" and spec.support_polygon and spec.controller != "preview"):
        return 0
    delays = {0}
    for name, value in spec.fixed:
        if name == "control_delay":
            delays = {int(value)}
    for name, dist in spec.vary:
        if name == "control_delay" and dist.kind in ("choice", "grid"):
            delays = {int(v) for v in dist.args}
    build = campaign_event_loop if batchable(spec) else perturbed_event_loop
    for d in sorted(delays):
        build(d)
    return len(delays)


def code_digest() -> str:
    """SHA-256 of cpwalk's Python sources (cpmodel, fmu, verification) and C sources."""
    h = hashlib.sha256()
    for pkg in ("cpmodel", "fmu", "verification"):
        for f in sorted((_ROOT / pkg).rglob("*")):
            if f.suffix in (".py", ".c", ".h") and "__pycache__" not in f.parts:
                h.update(str(f.relative_to(_ROOT)).encode())
                h.update(f.read_bytes())
    return h.hexdigest()


def worker_environment() -> dict[str, Any]:
    """What the runner checks on every worker: cpwalk version and code digest, a C compiler."""
    try:
        version = metadata.version("cpwalk")
    except metadata.PackageNotFoundError:
        version = "not installed"
    return {"cpwalk": version, "code": code_digest(), "compiler": have_compiler(),
            "python": sys.version.split()[0], "pid": os.getpid()}  # fmt: skip
