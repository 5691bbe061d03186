"""The benchmark through the FMUs: (controller, plant) systems, run by the fmpy master.

:func:`build_system` wires a controller FMU (``CapturePointController`` for ``cpt``/``cps``,
``PreviewController`` for ``preview``) to a plant FMU (``LipPlant``) by the DESIGN.md names,
sets the parameters of the gait plan and of the scenario, drives the push-force inputs, and
records the DESIGN.md time-series columns. :func:`run_cosim` runs it and returns a
:class:`~cpmodel.simulation.SimulationResult`, so the metrics, figures and CSV of the
in-process benchmark apply unchanged.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np

from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitParameters, GaitPlan
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import CSV_COLUMNS, PushProfile, SimulationResult
from fmu.master import CoSimulation, Ordering

__all__ = [
    "CONTROLLER_FMU",
    "PLANT_FMU",
    "build_system",
    "controller_parameters",
    "plant_parameters",
    "run_cosim",
]

#: Benchmark controller name -> (FMU model, fixed parameters).
CONTROLLER_FMU: dict[str, tuple[str, dict[str, int]]] = {
    "cpt": ("CapturePointController", {"mode": 0}),
    "cps": ("CapturePointController", {"mode": 1}),
    "preview": ("PreviewController", {}),
}
#: Plant name -> FMU model.
PLANT_FMU: dict[str, str] = {"lip": "LipPlant"}

_PLANT_OUT = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
_EXTRAS = ("walking_done", "projection_case")
_CP_ONLY = ("mode", "cpt_reference", "dT", "dT_min")


def controller_parameters(controller: str, params: GaitParameters) -> dict[str, float | int]:
    """FMU parameters of a benchmark controller on the plan ``params``."""
    if controller not in CONTROLLER_FMU:
        raise InvalidParameterError("controller", controller, "one of " + ", ".join(CONTROLLER_FMU))
    model, fixed = CONTROLLER_FMU[controller]
    out: dict[str, float | int] = dict(fixed)
    for f in fields(GaitParameters):
        value = getattr(params, f.name)
        if f.name == "eos_method":
            out["eos_method"] = 0 if value == "offset" else 1
        elif isinstance(value, int | float) and not isinstance(value, bool):
            out[f.name] = value
    if model == "PreviewController":
        for k in _CP_ONLY:
            out.pop(k, None)
    for k in ("cp_offset", "zmp_anchor_offset", "first_swing"):
        out.pop(k, None)
    return out


def plant_parameters(plant: LipPlantParameters) -> dict[str, float]:
    """FMU parameters of the LIP plant."""
    return {
        "com_height": plant.com_height,
        "gravity": plant.gravity,
        "zmp_lag": plant.zmp_lag,
        "com_bias_x": plant.com_bias[0],
        "com_bias_y": plant.com_bias[1],
        "mass": plant.mass,
    }


def build_system(
    controller: str,
    fmu_dir: str | Path,
    *,
    plan: GaitPlan,
    plant: LipPlantParameters,
    push: PushProfile | None = None,
    plant_name: str = "lip",
    ordering: Ordering = "gauss-seidel",
    step_size: float = 0.001,
) -> CoSimulation:
    """The (controller, plant) co-simulation of the benchmark, ready to run."""
    if plant_name not in PLANT_FMU:
        raise InvalidParameterError("plant", plant_name, "one of " + ", ".join(PLANT_FMU))
    fmu_dir = Path(fmu_dir)
    model, _ = CONTROLLER_FMU.get(controller, (None, None))
    cparams = controller_parameters(controller, plan.params)  # validates the name
    pparams = plant_parameters(plant)
    paths = {m: fmu_dir / f"{m}.fmu" for m in (model, PLANT_FMU[plant_name])}
    for m, p in paths.items():
        if not p.is_file():
            raise InvalidParameterError(
                "fmu_dir", str(fmu_dir), f"a directory containing {m}.fmu (run `cpwalk build`)"
            )
    sim = CoSimulation(step_size, ordering)
    sim.add("controller", paths[model], cparams)
    sim.add("plant", paths[PLANT_FMU[plant_name]], pparams)
    sim.connect_by_name("plant", "controller")
    sim.connect_by_name("controller", "plant")
    if push is not None:
        f = np.asarray(push.force, dtype=float)
        t0, t1 = push.t_start, push.t_start + push.duration

        def force(axis: int):  # type: ignore[no-untyped-def]
            return lambda t: float(f[axis]) if (t0 - 1e-12 <= t < t1 - 1e-12) else 0.0

        sim.drive("plant", "push_force_x", force(0))
        sim.drive("plant", "push_force_y", force(1))
    rec = [(c, "plant", c) for c in _PLANT_OUT]
    rec += [(c, "controller", c) for c in CSV_COLUMNS[7:]]
    rec += [(c, "controller", c) for c in _EXTRAS]
    rec += [(c, "plant", c) for c in ("push_force_x", "push_force_y")]
    sim.record(rec)
    return sim


def run_cosim(
    controller: str,
    fmu_dir: str | Path,
    *,
    plan: GaitPlan,
    plant: LipPlantParameters,
    push: PushProfile | None = None,
    plant_name: str = "lip",
    ordering: Ordering = "gauss-seidel",
    extra_time: float = 0.0,
    progress: bool = False,
) -> SimulationResult:
    """Run the benchmark through the FMUs; the result has the in-process columns."""
    sim = build_system(controller, fmu_dir, plan=plan, plant=plant, push=push,
                       plant_name=plant_name, ordering=ordering, step_size=plant.Ts)  # fmt: skip
    try:
        res = sim.run(plan.duration + extra_time, progress=progress)
    finally:
        sim.close()
    cols = dict(res.columns)
    for c in ("support", "step_index", "walking_done", "projection_case"):
        cols[c] = np.round(cols[c]).astype(int)
    return SimulationResult(
        controller=controller.upper(),
        columns=cols,
        plan=plan,
        Ts=plant.Ts,
        meta={"evaluator": f"fmu/{ordering}", "plant": plant},
    )
