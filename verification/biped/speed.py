"""Speed of the native biped co-simulation, and where a control period's time goes.

:func:`measure_native_biped` runs the benchmark walk with the native controller FMU and the
native ``BipedPlant`` FMU through the project's master (compiled stepping loop). With logging
on, the plant FMU times its own periods (``cpw_biped_profile`` of the C layer: wall time of
the MuJoCo steps, the IK, the estimator and the whole plant period) and logs that profile
when it terminates, so MuJoCo's steps alone, the floor of the period, are measured inside the
same run as the co-simulation. The ratio of the co-simulation's period (controller + plant +
master) to that floor is the figure of issue 12 (<= 1.3); the rest of the period is the IK,
the estimator, the controller FMU and the master.

The recorded plant inputs are then replayed into the in-process
:class:`~cpmodel.biped.BipedPlant` (:func:`profile_replay`): both run the same C
(``cpmodel/biped/csrc/cpw_biped.c``) on the same ``libmujoco``, so the replay gives the FMU's
trajectory (``max_com_difference`` is 0).

Absolute times drift on a shared machine (MuJoCo's step on this 2-core machine took 24–48 µs
within one hour); only ratios measured in one run mean anything.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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


#: The native BipedPlant's profile message at terminate (fmu/native/biped_plant.c).
_PROFILE = re.compile(r"profile over (\d+) control periods .*?MuJoCo steps ([\d.]+) us, IK "
                      r"([\d.]+) us, estimator ([\d.]+) us, whole plant period ([\d.]+) us")


def _cosim_round(controller: str, native_dir: str | Path, plan: GaitPlan,
                 params: BipedParameters) -> tuple[float, np.ndarray, Any]:
    """One walk through the master: (µs per period of the stepping loop, the plant FMU's own
    profile [periods, MuJoCo, IK, estimator, plant µs per period], the result)."""
    from fmu.cosim import build_system

    sim = build_system(controller, native_dir, plan=plan, plant=params, plant_name="biped",
                       step_size=params.control_period)  # fmt: skip
    try:
        res = sim.run(plan.duration)
        plant = next(i for i in sim.instances.values() if i.role == "plant")
    finally:
        sim.close()  # terminate: the plant logs its profile
    found = [m for m in map(_PROFILE.search, plant.log) if m]
    if not found:
        raise RuntimeError("the BipedPlant FMU logged no profile (a native FMU with logging "
                           "on is needed): " + " | ".join(plant.log[-3:]))
    prof = np.array([float(x) for x in found[-1].groups()])
    n = len(res.time) - 1
    return 1e6 * float(res.meta["step_time"]) / n, prof, res


def measure_native_biped(
    native_dir: str | Path, controllers: tuple[str, ...] = ("cpt", "cps", "preview"), *,
    plan: GaitPlan | None = None, rounds: int = 3,
) -> list[BipedSpeed]:
    """Time the native pair through the master and break a period down (module docstring).

    The plant FMU times its own periods (logging on) and logs the profile when it terminates:
    the MuJoCo floor is measured inside the same run as the co-simulation. Per controller,
    ``rounds`` walks; the figures are those of the fastest walk (this machine is shared: a slow
    phase is not the code's cost). The last walk's plant inputs are replayed once into the
    in-process plant (:func:`profile_replay`) to check that it gives the FMU's trajectory.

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
        Walks per controller (>= 1).
    """
    plan = plan if plan is not None else default_gait()
    params = BipedParameters.for_plan(plan)
    out = []
    for controller in controllers:
        best: tuple[float, np.ndarray] | None = None
        res = None
        for _ in range(max(1, rounds)):
            cosim, prof, res = _cosim_round(controller, native_dir, plan, params)
            if best is None or cosim < best[0]:
                best = (cosim, prof)
        assert best is not None and res is not None
        n = len(res.time) - 1
        cols = res.columns
        inputs = np.column_stack([
            np.asarray(cols[name], dtype=float) if name in cols else np.zeros(len(res.time))
            for name in BIPED_INPUT_NAMES
        ])[:n]  # fmt: skip
        _, com = profile_replay(inputs, params)
        fmu_com = np.column_stack([cols["com_x"], cols["com_y"]])[: n + 1]
        cosim, prof = best
        periods, mj, ik, est, plant = (float(x) for x in prof)
        out.append(BipedSpeed(
            controller=controller, periods=int(periods), cosim_us=cosim,
            real_time_factor=1e6 * params.control_period / cosim, mujoco_us=mj, ik_us=ik,
            estimator_us=est, plant_us=plant, ratio_to_mujoco=cosim / mj,
            max_com_difference=float(np.max(np.abs(com - fmu_com))),
        ))  # fmt: skip
    return out
