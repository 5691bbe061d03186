"""Fault injection for the campaign tests: a Dask worker plugin that makes chosen samples
crash their worker process (a segfault, as a broken FMU would) or hang (as a stuck FMU would).

The scheduler installs a registered plugin on every worker, also on the workers the nannies
restart after a crash, so a sample keeps failing in every try.
"""

from __future__ import annotations

import ctypes
import time
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin


class FaultPlugin(WorkerPlugin):
    """Replace ``verification.campaign.tasks.sample_values`` in the worker process by a version
    that segfaults for the samples in ``crash`` and sleeps for an hour for those in ``hang``."""

    name = "cpwalk-test-faults"

    def __init__(self, crash: tuple[int, ...] = (), hang: tuple[int, ...] = ()) -> None:
        self.crash, self.hang = frozenset(crash), frozenset(hang)

    def setup(self, worker: Any) -> None:
        import verification.campaign.tasks as tasks

        # both the one-by-one and the batch path draw a sample's values first
        original = getattr(tasks, "_unfaulted_sample_values", tasks.sample_values)
        tasks._unfaulted_sample_values = original  # type: ignore[attr-defined]
        crash, hang = self.crash, self.hang

        def sample_values(spec: Any, i: int) -> dict[str, Any]:
            if i in crash:
                ctypes.string_at(0)  # SIGSEGV: the process dies, as with a crashing FMU
            if i in hang:
                time.sleep(3600.0)  # a stuck sample: only the watchdog ends it
            return original(spec, i)

        tasks.sample_values = sample_values
