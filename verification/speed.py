"""Speed of the in-process simulations: simulated seconds per wall second, measured in one run.

``cpwalk bench-speed`` prints, for CPT, CPS and preview control on the nominal benchmark, the
median wall time of ``repeat`` runs and the real-time factor, with the fast path evaluated as
compiled C and by CasADi's virtual machine, and the step-wise Python loop for comparison, so
the ratios come from the same run on the same machine. No thresholds: absolute times drift on
shared machines.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cpmodel.cp_control import ControlMode
from cpmodel.gait import default_gait
from cpmodel.simulation import simulate_cp, simulate_preview, simulate_stepwise

__all__ = ["SpeedRow", "run_speed_benchmark"]


@dataclass(frozen=True)
class SpeedRow:
    """One measured configuration."""

    name: str
    wall_s: float
    simulated_s: float

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second."""
        return self.simulated_s / self.wall_s


def _median_time(fn: Callable[[], object], repeat: int) -> float:
    fn()  # warm-up: code generation, compilation, caches
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def run_speed_benchmark(repeat: int = 5, *, verbose: bool = True) -> list[SpeedRow]:
    """Measure and (if ``verbose``) print the speed table."""
    plan = default_gait()
    sim_t = plan.duration
    cases: list[tuple[str, Callable[[], object], int]] = [
        ("CPT  fast path, compiled C", lambda: simulate_cp(plan, ControlMode.CPT,
                                                           evaluator="compiled"), repeat),
        ("CPT  fast path, CasADi VM", lambda: simulate_cp(plan, ControlMode.CPT,
                                                          evaluator="vm"), repeat),
        ("CPS  fast path, compiled C", lambda: simulate_cp(plan, ControlMode.CPS,
                                                           evaluator="compiled"), repeat),
        ("CPS  fast path, CasADi VM", lambda: simulate_cp(plan, ControlMode.CPS,
                                                          evaluator="vm"), repeat),
        ("CPT  step-wise Python loop (buffers)", lambda: simulate_stepwise(plan,
                                                                     ControlMode.CPT), 1),
        ("preview  step-wise Python loop", lambda: simulate_preview(plan), max(1, repeat // 2)),
    ]  # fmt: skip
    rows = [SpeedRow(name, _median_time(fn, n), sim_t) for name, fn, n in cases]
    if verbose:
        base = rows[0].wall_s
        print(f"simulated duration per run: {sim_t:.3f} s (1 ms control period)")
        print(f"{'configuration':40s} {'wall [ms]':>10s} {'x real time':>12s} {'rel. to 1st':>12s}")
        for r in rows:
            print(f"{r.name:40s} {1e3 * r.wall_s:10.2f} {r.realtime_factor:12.0f} "
                  f"{r.wall_s / base:12.2f}")  # fmt: skip
    return rows


if __name__ == "__main__":
    run_speed_benchmark()
