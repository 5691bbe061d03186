"""Throughput of campaigns, measured in one run (part of ``cpwalk bench-perf``).

* in-process LIP (CPT, the benchmark walk plus 2 s): walks per second on one core, and the
  cost per control period split into the plan (``default_gait``), the compiled closed loop
  (:func:`cpmodel.perturbed.simulate_cp_perturbed`) and the outcome
  (:func:`verification.campaign.tasks.outcome`: the metrics, dominated by the support-polygon
  margins);
* native-FMU LIP (fixed footholds): walks per second on one core through the fmpy master
  (:func:`fmu.cosim.run_cosim`, one instantiation per walk);
* the same in-process campaign on the embedded Dask cluster with 1 and 2 workers: throughput
  ratio and parallel efficiency (wall time from the first submission to the last result).
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from verification.campaign.runner import build_fmus_for, run_campaign
from verification.campaign.sampling import sample_values
from verification.campaign.spec import parse_spec
from verification.campaign.tasks import build_system, outcome, run_sample, simulate_sample

__all__ = ["CampaignThroughput", "measure_campaigns"]

_BASE = {"controller": "cpt", "plant": "lip", "seed": 3,
         "vary": {"zmp_lag": {"uniform": [0.0, 0.05]}, "com_bias_x": {"uniform": [-0.01, 0.01]}}}


@dataclass(frozen=True)
class CampaignThroughput:
    """One measurement: ``walks_per_s`` and the cost per control period [µs]."""

    name: str
    walks_per_s: float
    us_per_period: float
    note: str = ""


def measure_campaigns(*, quick: bool = False) -> list[CampaignThroughput]:
    """Measure the campaign paths (module docstring)."""
    n = 8 if quick else 24
    rows = []
    spec = parse_spec({**_BASE, "backend": "inprocess", "samples": n, "chunk_size": 4})
    run_sample(spec, 0)  # build the compiled loop once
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
    rows.append(CampaignThroughput(
        "in-process LIP, one core", n / total, total * us,
        f"per period: plan {t_plan * us:.3f} µs, compiled loop {t_sim * us:.3f} µs, outcome "
        f"(metrics) {t_out * us:.3f} µs; target 1000 walks/s = 0.15 µs per period"))
    with tempfile.TemporaryDirectory() as tmp:
        nspec = parse_spec({**_BASE, "backend": "native", "samples": max(2, n // 4)})
        blobs = build_fmus_for(nspec, Path(tmp))
        fmu_dir = Path(tmp) / "fmus" / "native"
        run_sample(nspec, 0, fmu_dir)
        t0 = time.perf_counter()
        for i in range(nspec.n_samples):
            run_sample(nspec, i, fmu_dir)
        dt = time.perf_counter() - t0
        rows.append(CampaignThroughput("native-FMU LIP, one core", nspec.n_samples / dt,
                                       1e6 * dt / (periods / n * nspec.n_samples),
                                       f"{len(blobs)} FMUs; target 100 walks/s"))  # fmt: skip
        rates = {}
        for w in (1, 2):
            run = run_campaign(spec, Path(tmp) / f"dask{w}", workers=w, progress=False,
                               report=False, log=lambda s: None)  # fmt: skip
            rates[w] = run.ran / run.wall_time
            rows.append(CampaignThroughput(f"in-process LIP on Dask, {w} worker(s)", rates[w],
                                           1e6 * run.wall_time / periods * w,
                                           f"wall {run.wall_time:.2f} s for {run.ran} walks"))
        rows.append(CampaignThroughput(
            "2 workers vs 1", rates[2] / rates[1], float("nan"),
            f"{rates[2] / rates[1]:.2f}x, efficiency {rates[2] / rates[1] / 2:.0%}; target "
            ">= 1.7x on 2 cores"))
    return rows
