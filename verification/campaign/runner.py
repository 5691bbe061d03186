r"""Run a campaign on Dask distributed: an embedded LocalCluster, or any scheduler by address.

:func:`run_campaign` splits the missing samples into chunks of ``chunk_size`` (one Dask task
each, :func:`verification.campaign.tasks.run_chunk`), writes every finished chunk to
``DIR/chunks`` at once (a checkpoint: ``--resume`` reruns only the samples without a row), and
at the end writes ``DIR/results.parquet`` and the report.

Fault tolerance:

* a worker that dies (killed, out of memory, a segfaulting FMU, the watchdog of a hanging
  sample) loses only its running task: the runner gives each running worker one task at a
  time, placed on it (so no task waits on a worker that may die, and a worker its nanny is
  restarting gets its next task when it is back; a task pinned to a worker that left the
  cluster is requeued). The lost task fails with ``KilledWorker`` (:data:`EMBEDDED_CONFIG`).
  The runner reruns the samples of a failed chunk one per task, so that the culprit is
  found, and reruns a failed single sample until it has failed ``max_tries`` times; then it
  is recorded (``error``: the worker died in each try) and the others have their rows. On an
  external scheduler its own ``allowed-failures`` applies first (default 3 deaths per task).
* a sample that raises is recorded with its message by the task itself.
* rows are de-duplicated by ``sample`` (:mod:`verification.campaign.results`).

Before any task runs every worker reports :func:`~verification.campaign.tasks.worker_environment`;
a worker with another cpwalk version or other sources than the client, or without a C compiler
when the backend needs one (``inprocess``: the compiled loop; ``native``: the FMUs' code was
compiled on the client, the in-process fall-back would be slower), is refused with
:class:`CampaignEnvironmentError` instead of silently running a slower or different path.
The FMUs of the ``fmu``/``native`` backends are built once on the client (``DIR/fmus``) and
shipped to every worker by a worker plugin (:class:`~verification.campaign.tasks.FmuShipment`:
the scheduler installs it on every worker that joins, also on one restarted after a crash),
which unpacks them once. Workers run one task at a time: start them with ``--nthreads 1``.

Starting a cluster by hand (the same campaign then runs with ``--scheduler``)::

    dask scheduler                          # prints tcp://HOST:8786
    dask worker tcp://HOST:8786 --nthreads 1 --nworkers 4     # on every machine
    cpwalk campaign spec.toml --out DIR --scheduler tcp://HOST:8786

On Slurm/PBS, ``dask_jobqueue.SLURMCluster(...).scale(jobs=N)`` (or ``PBSCluster``) starts the
workers as batch jobs; pass its ``scheduler_address``. Every worker needs the same cpwalk
installation (``pip install "cpwalk[all]"``) and a C compiler.
"""

from __future__ import annotations

import os
import time
import uuid
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import dask
from distributed import Client, Future, KilledWorker, LocalCluster, as_completed, wait
from tqdm import tqdm

from cpmodel.errors import CampaignEnvironmentError
from verification.campaign.report import write_report
from verification.campaign.results import (
    done_samples,
    prepare_directory,
    write_chunk,
    write_results,
)
from verification.campaign.spec import CampaignSpec
from verification.campaign.tasks import FmuShipment, run_chunk, warm_up_worker, worker_environment

__all__ = ["EMBEDDED_CONFIG", "CampaignEnvironmentError", "CampaignRun", "build_fmus_for",
           "run_campaign"]

#: Settings of the embedded cluster: a task whose worker dies fails at once, so that the runner
#: counts the tries of each sample itself; no statistical profiler in the workers (a thread
#: sampling the stack every 10 ms, a debugging aid that costs the samples' Python parts).
EMBEDDED_CONFIG = {"distributed.scheduler.allowed-failures": 0,
                   "distributed.worker.profile.enabled": False}


@dataclass(frozen=True)
class CampaignRun:
    """What :func:`run_campaign` did.

    Parameters
    ----------
    out : Path
        The campaign directory.
    n_samples : int
        Samples of the spec.
    ran : int
        Samples run in this call (the others had rows already).
    failed_tasks : int
        Tasks that failed (KilledWorker and other task errors) and were split or recorded.
    wall_time : float
        Seconds from the first submission to the last result [s] (the workers' compiled
        loops are built before, :func:`~verification.campaign.tasks.warm_up_worker`).
    workers : int
        Workers of the cluster at the start.
    dashboard : str
        The dashboard address.
    """

    out: Path
    n_samples: int
    ran: int
    failed_tasks: int
    wall_time: float
    workers: int
    dashboard: str


def build_fmus_for(spec: CampaignSpec, out: Path) -> dict[str, bytes]:
    """Build (once, into ``out/fmus``) the FMUs of the spec's system; file name -> bytes."""
    from fmu.build import build_fmus
    from fmu.cosim import CONTROLLER_FMU, PLANT_FMU
    from fmu.native_build import build_native_fmus

    models = (CONTROLLER_FMU[spec.controller][0], PLANT_FMU[spec.plant])
    base = out / "fmus"
    folder = base / "native" if spec.backend == "native" else base
    missing = [m for m in models if not (folder / f"{m}.fmu").is_file()]
    if missing:
        if spec.backend == "native":
            build_native_fmus(base, missing)
        else:
            build_fmus(base, models=missing)
    return {f"{m}.fmu": (folder / f"{m}.fmu").read_bytes() for m in models}


def _check_workers(client: Client, spec: CampaignSpec) -> int:
    """Refuse workers whose environment differs from the client's; number of workers."""
    mine = worker_environment()
    theirs = client.run(worker_environment)
    if not theirs:
        raise CampaignEnvironmentError("the scheduler has no workers")
    for addr, env in theirs.items():
        for key in ("cpwalk", "code"):
            if env[key] != mine[key]:
                raise CampaignEnvironmentError(
                    f"worker {addr}: cpwalk {key} {env[key][:16]!r} differs from the "
                    f"client's {mine[key][:16]!r}; install the same cpwalk on every worker")
        if spec.backend == "inprocess" and not env["compiler"]:
            raise CampaignEnvironmentError(
                f"worker {addr}: no C compiler (the in-process campaign runs generated C; "
                "install gcc or set $CC on the worker)")
    return len(theirs)


#: How long the runner waits for a finished task before it looks for free workers [s].
_POLL = 0.5


def _running_workers(workers: dict[str, Any]) -> list[str]:
    """Addresses of the workers (``scheduler_info()["workers"]``) that run tasks now (not
    starting, not closing)."""
    return sorted(a for a, w in workers.items() if w.get("status", "running") == "running")


def _release_orphans(workers: dict[str, Any], pending: dict[str, tuple[list[int], str, Future]],
                     queue: deque[list[int]]) -> None:  # fmt: skip
    """Requeue the tasks pinned to workers that left the cluster (``workers``: the
    scheduler's; cancelled, no try counted: the scheduler marks a task erred when its worker
    dies while it runs it)."""
    for key, (chunk, addr, fut) in list(pending.items()):
        if addr not in workers and fut.status == "pending":
            fut.cancel()
            del pending[key]
            queue.appendleft(chunk)


def _chunks(samples: list[int], size: int) -> list[list[int]]:
    return [samples[k : k + size] for k in range(0, len(samples), size)]


def _died_row(spec: CampaignSpec, i: int, message: str) -> dict[str, Any]:
    from verification.campaign.sampling import sample_values

    values = sample_values(spec, i)
    nan = float("nan")
    row: dict[str, Any] = {"sample": i, **{n: values[n] for n in spec.varied}}
    row.update(fell=False, fall_time=nan, max_cp_error=nan, final_com_error=nan,
               min_zmp_margin=nan, error=message, wall_time=nan)  # fmt: skip
    return row


def run_campaign(
    spec: CampaignSpec,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: bool = True,
    report: bool = True,
    on_result: Callable[[Client, int], None] | None = None,
    log: Callable[[str], None] = print,
    no_worker_timeout: float = 300.0,
) -> CampaignRun:
    """Run (or resume) ``spec`` into ``out`` (module docstring).

    Parameters
    ----------
    spec : CampaignSpec
    out : path
        Campaign directory.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``); default: an embedded LocalCluster.
    workers : int, optional
        Workers of the embedded cluster (processes, one thread each; default: the cores).
    resume : bool
        Continue a campaign in ``out``: run only the samples without a row.
    progress : bool
        Show a progress bar.
    report : bool
        Write ``report.md`` and its figures.
    on_result : callable, optional
        ``on_result(client, n_done)`` after every finished task (tests kill a worker here).
    log : callable
        Where the dashboard address and notes go.
    no_worker_timeout : float
        [s] with samples left and no running worker after which the campaign stops with
        :class:`CampaignEnvironmentError` instead of waiting for ever (the finished samples
        are in ``DIR/chunks``; ``resume`` continues). A restarting worker is back in seconds.

    Raises
    ------
    InvalidParameterError
        ``out`` holds another campaign (or this one, without ``resume``).
    CampaignEnvironmentError
        A worker cannot run the campaign as the client would, or no worker has been running
        for ``no_worker_timeout``.
    """
    out = Path(out)
    prepare_directory(out, spec, resume=resume)
    todo = sorted(set(range(spec.n_samples)) - done_samples(out, spec))
    blobs = build_fmus_for(spec, out) if spec.backend != "inprocess" and todo else None
    cluster = None
    if scheduler is None:
        n = workers if workers is not None else (os.cpu_count() or 1)
        with dask.config.set(EMBEDDED_CONFIG):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=":0")  # fmt: skip
        client = Client(cluster)
    else:
        client = Client(scheduler)
    failed = 0
    try:
        n_workers = _check_workers(client, spec)
        log(f"cpwalk campaign: {spec.n_samples} samples ({len(todo)} to run) on {n_workers} "
            f"workers; dashboard {client.dashboard_link}")  # fmt: skip
        fmus = None
        if blobs:
            shipment = FmuShipment(blobs)
            client.register_plugin(shipment)  # on every worker, also on restarted ones
            fmus = shipment.digest
        client.run(warm_up_worker, spec)  # compiled loops built before the clock and the limits
        t0 = time.perf_counter()
        # task key -> (samples, its worker, future)
        pending: dict[str, tuple[list[int], str, Future]] = {}
        ac = as_completed()
        queue: deque[list[int]] = deque(_chunks(todo, spec.chunk_size))

        def submit(chunk: list[int] | None = None,
                   workers: dict[str, Any] | None = None) -> None:  # fmt: skip
            """Queue ``chunk``, then give every running worker without a task one (pinned
            to it): a dying worker takes only its own running task down, never a queued
            innocent one (tasks are short, so the idle gap between two is negligible)."""
            if chunk is not None:
                queue.appendleft(chunk)
            if not queue:
                return
            if workers is None:
                workers = client.scheduler_info()["workers"]
            busy = {addr for _c, addr, _f in pending.values()}
            for addr in _running_workers(workers):
                if not queue:
                    break
                if addr in busy:
                    continue
                c = queue.popleft()
                key = f"cpwalk-{spec.digest[:8]}-{c[0]}-{len(c)}-{uuid.uuid4().hex[:6]}"
                # a preference, not a restriction: if the worker dies after the task
                # finished, before its result was fetched, the scheduler recomputes it on
                # another worker (a strict pin would wait for a worker that never returns)
                fut = client.submit(run_chunk, spec, c, fmus, key=key, pure=False,
                                    workers=[addr], allow_other_workers=True)  # fmt: skip
                pending[fut.key] = (c, addr, fut)
                ac.add(fut)

        submit()
        bar = tqdm(total=spec.n_samples, initial=spec.n_samples - len(todo), unit="sample",
                   disable=not progress)  # fmt: skip
        n_done = 0
        tries: dict[int, int] = {}
        no_worker_since: float | None = None
        while pending or queue:
            if pending:
                try:
                    wait([f for _c, _a, f in pending.values()], timeout=_POLL,
                         return_when="FIRST_COMPLETED")  # fmt: skip
                except TimeoutError:
                    pass
            else:  # every worker is restarting: wait for one
                time.sleep(_POLL)
            done = ac.next_batch(block=False)
            if not done:
                # nothing finished: a worker may be back (submit to it), or a pinned task's
                # worker may have left the cluster without an error (requeue its task)
                workers = client.scheduler_info()["workers"]
                if _running_workers(workers):
                    no_worker_since = None
                elif no_worker_since is None:
                    no_worker_since = time.monotonic()
                elif time.monotonic() - no_worker_since > no_worker_timeout:
                    raise CampaignEnvironmentError(
                        f"no worker has been running for {no_worker_timeout:g} s with "
                        f"{len(queue) + len(pending)} task(s) left (the workers left the "
                        f"cluster); the finished samples are in {out / 'chunks'}: start "
                        "workers and run again with --resume")  # fmt: skip
                _release_orphans(workers, pending, queue)
                submit(workers=workers)
                continue
            for fut in done:
                entry = pending.pop(fut.key, None)
                if entry is None:  # an orphan, cancelled and requeued already
                    continue
                chunk = entry[0]
                if fut.status == "finished":
                    rows = fut.result()
                else:
                    failed += 1
                    exc = fut.exception()
                    fut.release()
                    if len(chunk) > 1:  # find the culprit: one sample per task
                        for i in reversed(chunk):
                            queue.appendleft([i])
                        continue
                    i = chunk[0]
                    tries[i] = tries.get(i, 0) + 1
                    if isinstance(exc, KilledWorker) and tries[i] < spec.max_tries:
                        queue.appendleft(chunk)
                        continue
                    if isinstance(exc, KilledWorker):
                        msg = (f"WorkerDied: the worker process running this sample died in "
                               f"each of {tries[i]} tries (a crash, or longer than the time "
                               f"limit of {spec.time_limit:g} s)")  # fmt: skip
                    else:
                        msg = f"{type(exc).__name__}: {exc}"
                    rows = [_died_row(spec, i, msg)]
                fut.release()
                write_chunk(out, spec, rows)
                bar.update(len(rows))
                n_done += len(rows)
                if on_result is not None:
                    on_result(client, n_done)
            submit()
        bar.close()
        wall = time.perf_counter() - t0
        dashboard = client.dashboard_link or ""
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    table = write_results(out, spec)
    if report:
        write_report(out, spec, table)
    return CampaignRun(out=out, n_samples=spec.n_samples, ran=len(todo), failed_tasks=failed,
                       wall_time=wall, workers=n_workers, dashboard=dashboard)  # fmt: skip
