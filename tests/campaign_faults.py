"""Dask worker preload of tests/test_campaign.py: samples that hang or crash their process.

``dask_setup`` runs in every worker process at start (restarted workers included) and wraps
:func:`verification.campaign.tasks.simulate_sample`: a plan with ``n_steps = 2`` sleeps for an
hour (a hung FMU), one with ``n_steps = 3`` aborts the process (a crashing FMU).
"""

from __future__ import annotations

import os
import time
from typing import Any

import verification.campaign.tasks as tasks

_original = tasks.simulate_sample


def _faulty(spec: Any, system: Any, fmu_dir: Any = None) -> Any:
    n = system.plan.params.n_steps
    if n == 2:
        time.sleep(3600.0)
    if n == 3:  # a crash mid-simulation (a crash within the worker's start-up is not restarted
        time.sleep(2.0)  # by distributed 2026.11's nanny: its status is still "starting")
        os.abort()
    return _original(spec, system, fmu_dir)


def dask_setup(worker: Any) -> None:
    """Install the faults (Dask preload hook)."""
    tasks.simulate_sample = _faulty
