"""Speed of the native biped co-simulation, and where a control period's time goes.

:func:`measure_native_biped` runs the benchmark walk with the native controller FMU and the
native ``BipedPlant`` FMU through the project's master (compiled stepping loop), then replays
the plant inputs the master recorded, period by period, into the in-process
:class:`~cpmodel.biped.BipedPlant` with the C layer's profile on (``cpw_biped_profile``: wall
time of the MuJoCo steps, the IK, the estimator and the whole period). Both run the same C
(``cpmodel/biped/csrc/cpw_biped.c``) on the same ``libmujoco``, so the replay is the FMU's
trajectory (its outputs are compared: ``max_com_difference``) and its MuJoCo time is the floor
of the FMU run, measured in the same run on the same physics. The ratio of the co-simulation's
period to that floor is the figure of issue 12 (≤ 1.3); the rest of the period is the IK, the
estimator, the controller FMU and the master.

Absolute times drift on a shared machine (MuJoCo's step on this 2-core machine took 20–45 µs
at different times of one day); only ratios measured in one run mean anything.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cpmodel.biped.model import BIPED_INPUT_NAMES, BipedParameters
from cpmodel.gait import GaitPlan, default_gait

__all__ = ["BipedSpeed", "measure_native_biped", "profile_replay"]


@dataclass(frozen=True)
class BipedSpeed:
    """One native biped walk: co-simulation speed and the per-period breakdown.

    Attributes
    ----------
    controller : str
        ``"cpt"``, ``"cps"`` or ``"preview"``.
    periods : int
        Control periods stepped.
    cosim_us : float
        Wall time per 1 ms period of the master's stepping loop (controller + plant FMU) [µs].
    real_time_factor : float
        Simulated time / wall time of that loop.
    mujoco_us, ik_us, estimator_us, plant_us : float
        Per period in the replay: the two MuJoCo steps, the IK, the estimator and the whole
        plant period (``cpw_biped_step``) [µs].
    ratio_to_mujoco : float
        ``cosim_us / mujoco_us`` (the co-simulation period over MuJoCo's steps alone).
    max_com_difference : float
        Largest difference of the COM output between the FMU run and the replay [m].
    """

    controller: str
    periods: int
    cosim_us: float
    real_time_factor: float
    mujoco_us: float
    ik_us: float
    estimator_us: float
    plant_us: float
    ratio_to_mujoco: float
    max_com_difference: float

    @property
    def rest_us(self) -> float:
        """The co-simulation period minus the plant's (controller FMU, master, FMI calls)."""
        return self.cosim_us - self.plant_us


def profile_replay(
    inputs: np.ndarray, params: BipedParameters
) -> tuple[np.ndarray, np.ndarray]:
    """Step a new in-process plant through recorded inputs with the C profile on.

    Parameters
    ----------
    inputs : ndarray, shape (n, 13)
        Plant inputs per control period, :data:`~cpmodel.biped.BIPED_INPUT_NAMES` order.
    params : BipedParameters
        The plant's parameters.

    Returns
    -------
    profile : ndarray, shape (5,)
        Wall time [s] of the MuJoCo steps, the IK, the estimator, the whole plant periods,
        and the number of periods.
    com : ndarray, shape (n + 1, 2)
        The COM output before the first and after every period [m].
    """
    from cpmodel.biped import BipedPlant

    plant = BipedPlant(params)
    com = np.empty((len(inputs) + 1, 2))
    com[0] = plant.outputs().com
    plant.profile(True)
    u = np.empty(len(BIPED_INPUT_NAMES))
    for k, row in enumerate(inputs):
        u[:] = row
        plant.step_array(1, u)
        com[k + 1] = plant.outputs().com
    return plant.profile(False), com


def measure_native_biped(
    native_dir: str | Path, controllers: tuple[str, ...] = ("cpt", "cps", "preview"), *,
    plan: GaitPlan | None = None, rounds: int = 3,
) -> list[BipedSpeed]:
    """Time the native pair through the master and break a period down (module docstring).

    Per controller, ``rounds`` interleaved rounds of (co-simulation, replay); every time is the
    minimum over the rounds (this machine is shared: a slow phase is not the code's cost), so
    the ratio compares the co-simulation and MuJoCo's steps each at their quietest.

    Parameters
    ----------
    native_dir : str or Path
        Folder with the native ``CapturePointController.fmu``, ``PreviewController.fmu`` and
        ``BipedPlant.fmu`` (``cpwalk build --native``).
    controllers : tuple of str
        Controllers to run.
    plan : GaitPlan, optional
        Default: the benchmark plan.
    rounds : int
        Interleaved repetitions (>= 1).
    """
    from fmu.cosim import run_cosim

    plan = plan if plan is not None else default_gait()
    params = BipedParameters.for_plan(plan)
    out = []
    for controller in controllers:
        cosim, parts, diff, n = np.inf, np.full(4, np.inf), 0.0, 0
        for _ in range(max(1, rounds)):
            t0 = time.perf_counter()
            res = run_cosim(controller, native_dir, plan=plan, plant=params,
                            plant_name="biped")  # fmt: skip
            step_time = float(res.meta.get("step_time") or time.perf_counter() - t0)
            n = len(res.time) - 1  # the last row is not stepped
            inputs = np.column_stack([
                np.asarray(res[name], dtype=float) if name in res.columns
                else np.zeros(len(res.time)) for name in BIPED_INPUT_NAMES
            ])[:n]  # fmt: skip
            prof, com = profile_replay(inputs, params)
            fmu_com = np.column_stack([res["com_x"], res["com_y"]])[: n + 1]
            diff = max(diff, float(np.max(np.abs(com - fmu_com))))
            cosim = min(cosim, 1e6 * step_time / n)
            parts = np.minimum(parts, 1e6 * prof[:4] / prof[4])
        mj, ik, est, plant = (float(x) for x in parts)
        out.append(BipedSpeed(
            controller=controller, periods=n, cosim_us=cosim,
            real_time_factor=1e6 * params.control_period / cosim, mujoco_us=mj, ik_us=ik,
            estimator_us=est, plant_us=plant, ratio_to_mujoco=cosim / mj,
            max_com_difference=diff,
        ))  # fmt: skip
    return out
