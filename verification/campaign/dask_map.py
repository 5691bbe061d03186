"""Many independent runs on Dask distributed: an ordered ``map`` for the other batch jobs.

The campaign runner (:mod:`verification.campaign.runner`) is the engine for sampled
campaigns. The push searches (:func:`verification.biped.push.push_recovery`,
:func:`verification.push_map.push_map`) are lists of independent, picklable jobs whose
results are wanted in order: :func:`dask_map` runs them on an embedded ``LocalCluster``
(processes, one thread each; default as many workers as cores and jobs) or on any Dask
scheduler by address, with a progress bar, and returns the results in the jobs' order. One
worker and no scheduler runs the jobs in this process (no cluster to start). A job that
raises makes :func:`dask_map` raise the same exception (these jobs are simulations whose
failure is a bug, not a sample's outcome).

Worker processes are spawned: a script that calls this must sit under
``if __name__ == "__main__":`` (the CLI and the tests do).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import dask
from distributed import Client, LocalCluster, as_completed
from tqdm import tqdm

from cpmodel._validation import check_positive_int
from verification.campaign.runner import EMBEDDED_CONFIG

__all__ = ["dask_map"]

T = TypeVar("T")


def dask_map(
    fn: Callable[[Any], T],
    jobs: Sequence[Any],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
    desc: str = "jobs",
) -> list[T]:
    """``[fn(j) for j in jobs]`` on Dask, in the order of ``jobs``.

    Parameters
    ----------
    fn : callable
        A module-level function (workers import it).
    jobs : sequence
        Picklable arguments, one job each.
    workers : int, optional
        Workers of the embedded cluster (default: the cores, at most ``len(jobs)``); 1 without
        ``scheduler`` runs in this process.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``) instead of an embedded cluster.
    progress : bool
        tqdm progress bar.
    desc : str
        Its label.
    """
    jobs = list(jobs)
    if workers is not None:
        check_positive_int(workers, "workers")
    n = min(len(jobs), os.cpu_count() or 1) if workers is None else workers
    bar = tqdm(total=len(jobs), desc=desc, unit="job", disable=not progress)
    try:
        if not jobs:
            return []
        if scheduler is None and n == 1:
            out = []
            for j in jobs:
                out.append(fn(j))
                bar.update()
            return out
        cluster = None
        if scheduler is None:
            with dask.config.set(EMBEDDED_CONFIG):
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=None)  # fmt: skip
        client = Client(cluster if cluster is not None else scheduler)
        try:
            futures = client.map(fn, jobs, pure=False)
            index = {f.key: i for i, f in enumerate(futures)}
            results: list[Any] = [None] * len(jobs)
            for fut in as_completed(futures):
                results[index[fut.key]] = fut.result()  # re-raises a job's exception
                fut.release()
                bar.update()
            return results
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    finally:
        bar.close()
