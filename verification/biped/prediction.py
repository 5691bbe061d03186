"""The LIP's prediction of a biped run: the same controller on the ``LipPlant`` (FMU or in
process) with a given ZMP lag, and the RMS difference of COM and CP."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from cpmodel._validation import check_nonnegative
from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitPlan
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import SimulationResult, simulate_cp, simulate_preview
from fmu.cosim import run_cosim
from verification.biped.common import ControllerName, biped_mass, check_controllers, rms

__all__ = ["LipBackend", "LipPrediction", "lip_prediction", "run_lip"]

LipBackend = Literal["fmu", "inprocess"]


def run_lip(
    controller: ControllerName,
    plan: GaitPlan,
    zmp_lag: float = 0.0,
    *,
    backend: LipBackend = "fmu",
    fmu_dir: str | Path | None = None,
    extra_time: float = 0.0,
    mass: float | None = None,
) -> SimulationResult:
    """One controller on the LIP with ZMP lag ``zmp_lag`` [s] (eq. 24).

    Parameters
    ----------
    controller : {"cpt", "cps", "preview"}
    plan : GaitPlan
    zmp_lag : float
        T [s], in [0, 1].
    backend : {"fmu", "inprocess"}
        ``"fmu"``: the ``LipPlant`` FMU with the controller FMU through
        :func:`fmu.cosim.run_cosim` (needs ``fmu_dir`` with the built FMUs);
        ``"inprocess"``: :func:`cpmodel.simulation.simulate_cp` / ``simulate_preview``
        (the same computation, equal to round-off).
    fmu_dir : path, optional
        Directory of ``CapturePointController.fmu``, ``PreviewController.fmu`` and
        ``LipPlant.fmu`` (backend ``"fmu"``).
    extra_time : float
        Simulated time after the plan [s].
    mass : float, optional
        Plant mass [kg] (only scales pushes); default :func:`biped_mass`.
    """
    check_controllers([controller])
    check_nonnegative(extra_time, "extra_time", "s")
    p = plan.params
    plant = LipPlantParameters(com_height=p.com_height, gravity=p.gravity, zmp_lag=float(zmp_lag),
                               mass=biped_mass() if mass is None else mass)  # fmt: skip
    if backend == "fmu":
        if fmu_dir is None:
            raise InvalidParameterError("fmu_dir", None, "a directory with the built FMUs")
        return run_cosim(controller, fmu_dir, plan=plan, plant=plant, extra_time=extra_time)
    if backend != "inprocess":
        raise InvalidParameterError("backend", backend, "'fmu' or 'inprocess'")
    if controller == "preview":
        return simulate_preview(plan, plant=plant, extra_time=extra_time)
    mode = ControlMode.CPT if controller == "cpt" else ControlMode.CPS
    return simulate_cp(plan, mode, plant=plant, extra_time=extra_time)



@dataclass(frozen=True)
class LipPrediction:
    """How well the LIP (``LipPlant`` FMU) with lag ``zmp_lag`` predicts a biped run.

    RMS [m] of biped minus LIP over ``[0, t_max]``, of the COM (the biped's estimated COM,
    what the controller sees, ``com_*``; and the simulator's true COM, ``true_com_*``) and
    the CP, per axis and as the Euclidean norm; ``max_*`` are the largest Euclidean
    differences [m].
    """

    controller: str
    zmp_feedback: float
    zmp_lag: float
    label: str
    t_max: float
    rms_com_x: float
    rms_com_y: float
    rms_cp_x: float
    rms_cp_y: float
    rms_com: float
    rms_cp: float
    rms_true_com: float
    max_com: float
    max_cp: float


def lip_prediction(
    biped: SimulationResult, lip: SimulationResult, *, t_max: float | None = None,
    label: str = "",
) -> LipPrediction:  # fmt: skip
    """Compare a biped run with a LIP run of the same controller and plan (see
    :class:`LipPrediction`); both must share the time grid (the shorter run sets the end)."""
    n = min(len(biped.time), len(lip.time))
    if n < 2 or not np.allclose(biped.time[:n], lip.time[:n], atol=1e-9):
        raise InvalidParameterError("lip", lip.controller, "a run on the biped run's time grid")
    end = float(biped.time[n - 1]) if t_max is None else float(t_max)
    sel = biped.time[:n] <= end + 1e-9
    d_com = (biped.xy("com")[:n] - lip.xy("com")[:n])[sel]
    d_cp = (biped.xy("cp")[:n] - lip.xy("cp")[:n])[sel]
    if "com_true_x" in biped.columns:
        true = np.column_stack([biped["com_true_x"], biped["com_true_y"]])[:n][sel]
        d_true = true - lip.xy("com")[:n][sel]
    else:
        d_true = d_com
    lag = float(getattr(lip.meta.get("plant"), "zmp_lag", float("nan")))
    kz = float(getattr(biped.meta.get("plant"), "zmp_feedback", float("nan")))
    return LipPrediction(
        controller=biped.controller.lower(), zmp_feedback=kz, zmp_lag=lag, label=label,
        t_max=end, rms_com_x=rms(d_com[:, 0]), rms_com_y=rms(d_com[:, 1]),
        rms_cp_x=rms(d_cp[:, 0]), rms_cp_y=rms(d_cp[:, 1]),
        rms_com=rms(np.linalg.norm(d_com, axis=1)), rms_cp=rms(np.linalg.norm(d_cp, axis=1)),
        rms_true_com=rms(np.linalg.norm(d_true, axis=1)),
        max_com=float(np.max(np.linalg.norm(d_com, axis=1))),
        max_cp=float(np.max(np.linalg.norm(d_cp, axis=1))),
    )  # fmt: skip
