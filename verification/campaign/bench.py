"""Throughput of campaigns, measured in one run (part of ``cpwalk bench-perf``).

* in-process LIP (CPT, the benchmark walk of 6.8 s, as every walk here): walks per second
  on one core, recorded
  (the cost per control period split into the plan, ``default_gait``, the compiled closed loop,
  :func:`cpmodel.perturbed.simulate_cp_perturbed`, and the outcome,
  :func:`verification.metrics.run_outcome`) and as the campaigns run them, in a batch
  (:func:`verification.campaign.tasks.run_batch_chunk`);
* native-FMU LIP (fixed footholds): walks per second on one core through the fmpy master's
  compiled loop (:func:`fmu.cosim.run_cosim` with the worker's
  :class:`~fmu.master.InstancePool`: one extraction and instantiation, ``fmi2Reset`` per
  walk, the loop marshalled once; only the outcome's columns recorded), split into the FMUs'
  reset, the initialization, the stepping loop and the rest (building the sample, the
  outcome); the best of :data:`_NATIVE_ROUNDS` rounds (this machine is shared: its speed
  varies by up to 2x from minute to minute);
* biped campaign (CPS, ``BipedPlant`` + ``CapturePointController`` pythonfmu FMUs): the
  per-sample overhead beyond the sample's own co-simulation (its initialization with the
  biped's settling and its stepping), as a fraction of the sample's wall time;
* the same in-process campaign on the embedded Dask cluster with 1 and 2 workers: throughput
  ratio and parallel efficiency (wall time from the first submission to the last result;
  the best of :data:`_DASK_ROUNDS` interleaved runs each), next to what the machine's two
  cores give 2 Dask workers vs 1 on pure-Python work before and after (a shared machine's
  second core is sometimes much less than a core).
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from verification.campaign.runner import build_fmus_for, run_campaign
from verification.campaign.sampling import sample_values
from verification.campaign.spec import parse_spec
from verification.campaign.tasks import (
    build_system,
    outcome,
    run_batch_chunk,
    run_sample_meta,
    simulate_sample,
)

__all__ = ["CampaignThroughput", "measure_campaigns"]

#: The throughput walks: the benchmark walk of 6.8 s (the issue's unit), CPT, plant varied.
_BASE: dict[str, Any] = {
    "controller": "cpt", "plant": "lip", "seed": 3, "extra_time": 0.0,
    "vary": {"zmp_lag": {"uniform": [0.0, 0.05]}, "com_bias_x": {"uniform": [-0.01, 0.01]}},
}  # fmt: skip
#: Rounds of the native-FMU measurement: the machine is shared, so the best round is the
#: code's cost (the median is reported next to it).
_NATIVE_ROUNDS = 5
#: Interleaved rounds of the 1- and 2-worker Dask runs.
_DASK_ROUNDS = 2
_BIPED: dict[str, Any] = {
    "controller": "cps", "plant": "biped", "backend": "fmu", "seed": 3,
    "vary": {"push_fx": {"uniform": [0.0, 40.0]}},
    "fixed": {"push_t0": 2.0, "push_duration": 0.1},
}  # fmt: skip


@dataclass(frozen=True)
class CampaignThroughput:
    """One measurement: ``walks_per_s`` and the cost per control period [µs]."""

    name: str
    walks_per_s: float
    us_per_period: float
    note: str = ""


def _inprocess(n: int) -> tuple[list[CampaignThroughput], int]:
    spec = parse_spec({**_BASE, "backend": "inprocess", "samples": n, "chunk_size": 4})
    run_sample_meta(spec, 0)  # build the compiled loop once
    t_plan = t_sim = t_out = 0.0
    periods = 0
    for i in range(n):
        t0 = time.perf_counter()
        system = build_system(spec, sample_values(spec, i))
        t1 = time.perf_counter()
        res = simulate_sample(spec, system)
        t2 = time.perf_counter()
        outcome(spec, res)
        t3 = time.perf_counter()
        t_plan, t_sim, t_out = t_plan + t1 - t0, t_sim + t2 - t1, t_out + t3 - t2
        periods += len(res.time)
    total = t_plan + t_sim + t_out
    us = 1e6 / periods
    rec = CampaignThroughput(
        "in-process LIP, one core, recorded walks", n / total, total * us,
        f"per period: plan {t_plan * us:.3f} µs, compiled loop {t_sim * us:.3f} µs, outcome "
        f"{t_out * us:.3f} µs")  # fmt: skip
    run_batch_chunk(spec, [0], watchdog=False)  # the campaign loop built once
    t0 = time.perf_counter()
    rows = run_batch_chunk(spec, list(range(n)), watchdog=False)
    dt = time.perf_counter() - t0
    if any(r["error"] for r in rows):
        raise RuntimeError("a batched benchmark walk failed")
    batch = CampaignThroughput(
        "in-process LIP, one core, batch (what campaigns run)", n / dt, 1e6 * dt / periods,
        f"{n} walks per C call, outcome in the loop; target 1000 walks/s = 0.15 µs per "
        "period")  # fmt: skip
    return [rec, batch], periods // n


def _native(n: int, out: Path, periods: int) -> CampaignThroughput:
    spec = parse_spec({**_BASE, "backend": "native", "samples": n})
    build_fmus_for(spec, out)
    fmu_dir = out / "fmus" / "native"
    run_sample_meta(spec, 0, fmu_dir)  # extract and instantiate once (the worker's pool)
    rounds = []
    for _ in range(_NATIVE_ROUNDS):
        parts = {"instantiate_time": 0.0, "initialize_time": 0.0, "step_time": 0.0}
        t0 = time.perf_counter()
        for i in range(n):
            row, meta = run_sample_meta(spec, i, fmu_dir)
            if row["error"]:
                raise RuntimeError(f"native campaign sample {i}: {row['error']}")
            for k in parts:
                parts[k] += float(meta[k])
        rounds.append((time.perf_counter() - t0, parts))
    dt, parts = min(rounds, key=lambda r: r[0])
    median = sorted(r[0] for r in rounds)[len(rounds) // 2]
    us = 1e6 / (periods * n)
    init = parts["initialize_time"] - parts["instantiate_time"]
    rest = dt - parts["initialize_time"] - parts["step_time"]
    return CampaignThroughput(
        "native-FMU LIP, one core", n / dt, dt * us,
        f"best of {_NATIVE_ROUNDS} rounds of {n} walks (median round {n / median:.0f} walks/s); "
        f"per period: fmi2Reset {parts['instantiate_time'] * us:.3f} µs, initialization "
        f"{init * us:.3f} µs, stepping (compiled master) {parts['step_time'] * us:.3f} µs, "
        f"sample + outcome {rest * us:.3f} µs; target 100 walks/s")  # fmt: skip


def _biped(n: int, out: Path) -> CampaignThroughput:
    spec = parse_spec({**_BIPED, "samples": n})
    build_fmus_for(spec, out)
    fmu_dir = out / "fmus"
    run_sample_meta(spec, 0, fmu_dir)  # extract and instantiate once (the worker's pool)
    wall = cosim = 0.0
    for i in range(n):
        row, meta = run_sample_meta(spec, i, fmu_dir)
        if row["error"]:
            raise RuntimeError(f"biped campaign sample {i}: {row['error']}")
        wall += row["wall_time"]
        # the sample's own co-simulation: initialization (with the settling) and stepping
        cosim += float(meta["initialize_time"]) - float(meta["instantiate_time"])
        cosim += float(meta["step_time"])
    over = (wall - cosim) / wall
    return CampaignThroughput(
        "biped campaign (CPS, pythonfmu), one core", n / wall, float("nan"),
        f"overhead beyond the co-simulation {over:.2%} of {wall / n:.2f} s per sample "
        f"(reset, sample, outcome); target <= 5 %")  # fmt: skip


def _spin(n: int) -> int:
    """Pure-Python work of a fixed size (the machine's reference)."""
    s = 0
    for i in range(n):
        s += i
    return s


def _machine_parallel(units: int = 2, size: int = 3_000_000) -> float:
    """Throughput of 2 Dask workers vs 1 on the same pure-Python work (:func:`_spin`), now:
    what this machine's two cores give any two processes (a shared machine's second core is
    not always a whole core), against which the campaign's ratio is to be read."""
    from distributed import Client, LocalCluster

    rates = []
    for n in (1, 2):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None)  # fmt: skip
        with cluster, Client(cluster) as client:
            client.gather(client.map(_spin, [1] * n, pure=False))  # the workers are up
            t0 = time.perf_counter()
            client.gather(client.map(_spin, [size] * (units * n), pure=False))
            rates.append(units * n / (time.perf_counter() - t0))
    return rates[1] / rates[0]


def measure_campaigns(*, quick: bool = False) -> list[CampaignThroughput]:
    """Measure the campaign paths (module docstring).

    Parameters
    ----------
    quick : bool
        Fewer samples (a smoke run; the ratios are noisier).
    """
    n = 8 if quick else 24
    rows, periods = _inprocess(n)
    with tempfile.TemporaryDirectory() as tmp:
        rows.append(_native(max(4, n // 2), Path(tmp) / "native", periods))
        rows.append(_biped(2 if quick else 3, Path(tmp) / "biped"))
        # 48 samples per task (12 tasks per run): a task's round trip through the scheduler
        # (~15 ms here) stays small against the task; 1 and 2 workers interleaved, twice,
        # the best run of each (the machine's speed drifts between runs)
        spec = parse_spec({**_BASE, "backend": "inprocess", "samples": 24 * n,
                           "chunk_size": 48})  # fmt: skip
        runs: dict[int, list[Any]] = {1: [], 2: []}
        machine = [_machine_parallel()]
        for r in range(_DASK_ROUNDS):
            for w in (1, 2):
                runs[w].append(run_campaign(spec, Path(tmp) / f"dask{w}-{r}", workers=w,
                                            progress=False, report=False, log=lambda s: None))
        rates = {}
        for w in (1, 2):
            run = min(runs[w], key=lambda x: x.wall_time)
            rates[w] = run.ran / run.wall_time
            rows.append(CampaignThroughput(
                f"in-process LIP on Dask, {w} worker(s)", rates[w],
                1e6 * run.wall_time / (periods * run.ran) * w,
                f"best of {_DASK_ROUNDS} runs: wall {run.wall_time:.2f} s for {run.ran} walks "
                f"in tasks of {spec.chunk_size}"))  # fmt: skip
        machine.append(_machine_parallel())
        cores = os.cpu_count() or 1
        rows.append(CampaignThroughput(
            "2 workers vs 1", rates[2] / rates[1], float("nan"),
            f"{rates[2] / rates[1]:.2f}x, efficiency {rates[2] / rates[1] / 2:.0%} on {cores} "
            f"cores (the machine itself gave {machine[0]:.2f}x before and {machine[1]:.2f}x "
            "after for 2 Dask workers vs 1 on pure-Python work); target >= 1.7x on 2 "
            "cores"))  # fmt: skip
    return rows
