"""The benchmark through the FMUs: (controller, plant) systems, run by the fmpy master.

:func:`build_system` wires a controller FMU (``CapturePointController`` for ``cpt``/``cps``,
``PreviewController`` for ``preview``) to a plant FMU (``LipPlant`` for ``lip``,
``BipedPlant`` for ``biped``) by the DESIGN.md names, sets the parameters of the gait plan and
of the scenario, drives the push-force inputs, and records the DESIGN.md time-series columns
(for the biped also ``fallen`` and ``torso_tilt``). The biped's inputs ``foot_*`` and
``support`` come from the controller's outputs of the same names. :func:`run_cosim` runs it
and returns a :class:`~cpmodel.simulation.SimulationResult`, so the metrics, figures and CSV
of the in-process benchmark apply unchanged.

Plant parameters: a :class:`~cpmodel.plant.LipPlantParameters` for ``lip``, a
:class:`~cpmodel.biped.BipedParameters` for ``biped`` (its FMU parameters are ``com_height``,
``gravity``, ``com_bias``, ``foot_length``/``foot_width`` and ``stance_width`` as
``step_width``; the other fields must keep their defaults, which the FMU uses). The
communication step is the plant's control period (``Ts`` resp. ``control_period``).

A :class:`~cpmodel.perturbed.PlantPerturbation` (``run_cosim(perturbation=...)``) is applied
by the master on the connections (:meth:`fmu.master.CoSimulation.perturb`), with the numbers
and the rule of the in-process perturbed loop (:mod:`cpmodel.perturbed`): the controller reads
the plant's COM and COM velocity plus :func:`~cpmodel.perturbed.measurement_noise` of the
run, and every command of the controller reaches the plant ``control_delay`` periods late
(before the first one arrives the plant gets its own initial real ZMP as ZMP command, and the
controller's initial outputs as its other commands). The result's COM columns are then the
COM as the controller measured it, as in-process.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitParameters, GaitPlan
from cpmodel.parameters import fmu_values, parameter, parameters_of
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import CSV_COLUMNS, PushProfile, SimulationResult
from fmu.master import CoSimulation, InstancePool, Ordering

if TYPE_CHECKING:
    from cpmodel.biped import BipedParameters
    from cpmodel.perturbed import PlantPerturbation

__all__ = [
    "CONTROLLER_FMU",
    "PLANT_FMU",
    "biped_plant_of",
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
PLANT_FMU: dict[str, str] = {"lip": "LipPlant", "biped": "BipedPlant"}

_PLANT_OUT = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
_EXTRAS = ("walking_done", "projection_case", "foot_left_yaw", "foot_right_yaw")
_CP_ONLY = ("mode", "cpt_reference", "dT", "dT_min")
#: Step adjustment (issue 10): CP controller only.
_ADJUST_ONLY = ("step_adjustment", "adjust_weight_step", "adjust_weight_offset",
                "adjust_weight_time", "adjust_deadband", "adjust_lock_time",
                "adjust_zmp_margin", "adjust_max_foot_speed", "adjust_max_foot_accel",
                "adjust_max_time_rate", "adjust_retarget_bandwidth", "contact_timing",
                "contact_early_window", "contact_max_delay")  # fmt: skip
_BIPED_EXTRAS = ("fallen", "torso_tilt", "contact_left", "contact_right")
#: The CP controller's adjusted step (issue 10).
_CP_EXTRAS = ("next_foot_x", "next_foot_y", "step_duration")
#: BipedParameters fields -> BipedPlant FMU parameters (the other fields keep their defaults).
_BIPED_FMU_PARAMETERS = {"com_height": "com_height", "gravity": "gravity",
                         "foot_length": "foot_length", "foot_width": "foot_width",
                         "stance_width": "step_width", "stabilizer": "stabilizer",
                         "torque_control": "torque_control"}  # fmt: skip


def controller_parameters(
    controller: str, params: GaitParameters
) -> dict[str, float | int | str]:
    """FMU parameters of a benchmark controller on the plan ``params``: the whole plan.

    Every :class:`~cpmodel.gait.GaitParameters` field is mapped through the parameter table
    (:func:`cpmodel.parameters.fmu_values`: ``first_swing``/``eos_method`` as Integer codes,
    ``cp_offset``/``zmp_anchor_offset`` as ``*_forward``/``*_inward``). ``dT`` and ``dT_min``
    are CP-controller settings: the preview controller does not use them (neither does the
    in-process :class:`~cpmodel.controllers.PreviewController`), so they are not passed to it.

    Raises
    ------
    InvalidParameterError
        A field the controller's FMU has no parameter for (other than ``dT``/``dT_min`` of the
        preview controller): refused rather than silently dropped.
    """
    if controller not in CONTROLLER_FMU:
        raise InvalidParameterError("controller", controller, "one of " + ", ".join(CONTROLLER_FMU))
    model, fixed = CONTROLLER_FMU[controller]
    out: dict[str, float | int | str] = dict(fixed)
    accepted = {p.name for p in parameters_of(model)}
    for name, value in fmu_values(params).items():
        if name in accepted:
            out[name] = value
        elif model == "PreviewController" and name in _ADJUST_ONLY and value == parameter(
                name).default:
            continue  # the preview controller does not adjust steps: only the default passes
        elif not (model == "PreviewController" and name in _CP_ONLY):
            raise InvalidParameterError(f"plan.{name}", value, f"a parameter of {model}",
                                        "the FMU cannot take this plan field")  # fmt: skip
    return out


def plant_parameters(plant: LipPlantParameters | BipedParameters) -> dict[str, float]:
    """FMU parameters of the LIP plant or of the biped plant.

    Raises
    ------
    InvalidParameterError
        A :class:`~cpmodel.biped.BipedParameters` field that is no FMU parameter of
        ``BipedPlant`` differs from its default (the FMU would silently use the default).
    """
    if not isinstance(plant, LipPlantParameters):
        return _biped_parameters(plant)
    return {
        "com_height": plant.com_height,
        "gravity": plant.gravity,
        "zmp_lag": plant.zmp_lag,
        "com_bias_x": plant.com_bias[0],
        "com_bias_y": plant.com_bias[1],
        "mass": plant.mass,
    }


def _biped_parameters(plant: BipedParameters) -> dict[str, float]:
    from cpmodel.biped import BipedParameters

    if not isinstance(plant, BipedParameters):
        raise InvalidParameterError("plant", type(plant).__name__,
                                    "LipPlantParameters or BipedParameters")  # fmt: skip
    default = BipedParameters()
    fixed = [f.name for f in fields(BipedParameters)
             if f.name not in _BIPED_FMU_PARAMETERS and f.name != "com_bias"
             and getattr(plant, f.name) != getattr(default, f.name)]  # fmt: skip
    if fixed:
        name = fixed[0]
        raise InvalidParameterError(
            f"plant.{name}", getattr(plant, name), f"the default {getattr(default, name)!r}",
            "the BipedPlant FMU has no such parameter",
        )
    out: dict[str, float] = {fmu: float(getattr(plant, f))
                             for f, fmu in _BIPED_FMU_PARAMETERS.items()}  # fmt: skip
    out["com_bias_x"], out["com_bias_y"] = (float(b) for b in plant.com_bias)
    return out


def biped_plant_of(plan: GaitPlan, values: Mapping[str, Any]) -> BipedParameters:
    """The :class:`~cpmodel.biped.BipedParameters` of ``BipedPlant`` FMU parameter values.

    The inverse of :func:`plant_parameters` for the biped: every given value, by its FMU
    name (``com_bias_x``, ``com_bias_y``, ``stabilizer``, ``torque_control``, ...), on
    :meth:`~cpmodel.biped.BipedParameters.for_plan` of ``plan`` (the plan's COM height,
    gravity and stance).

    Parameters
    ----------
    plan : GaitPlan
        The walked plan.
    values : mapping
        FMU parameter name -> value; a name that is no ``BipedPlant`` parameter raises
        :class:`~cpmodel.errors.InvalidParameterError`.
    """
    from cpmodel.biped import BipedParameters

    inverse = {fmu: f for f, fmu in _BIPED_FMU_PARAMETERS.items()}
    bias = [0.0, 0.0]
    kw: dict[str, Any] = {}
    booleans = {f.name for f in fields(BipedParameters) if f.type in ("bool", bool)}
    for name, value in values.items():
        if name in ("com_bias_x", "com_bias_y"):
            bias[name.endswith("y")] = value
        elif name in inverse:
            field_name = inverse[name]
            kw[field_name] = bool(value) if field_name in booleans else value
        else:
            raise InvalidParameterError(name, value, "a BipedPlant FMU parameter")
    try:
        return BipedParameters.for_plan(plan, com_bias=(bias[0], bias[1]), **kw)
    except InvalidParameterError as exc:  # name the FMU parameter (stance_width: step_width)
        fmu_name = _BIPED_FMU_PARAMETERS.get(exc.name, exc.name)
        if fmu_name == exc.name:
            raise
        raise InvalidParameterError(fmu_name, exc.value, exc.allowed) from None


def _check_plant(plant: Any, plant_name: str, plan: GaitPlan) -> float:
    """Validate the plant parameters against ``plant_name`` and ``plan``; its control period."""
    if plant_name not in PLANT_FMU:
        raise InvalidParameterError("plant", plant_name, "one of " + ", ".join(PLANT_FMU))
    if plant_name == "lip":
        if not isinstance(plant, LipPlantParameters):
            raise InvalidParameterError("plant", type(plant).__name__,
                                        "LipPlantParameters for the plant 'lip'")  # fmt: skip
        return plant.Ts
    from cpmodel.biped import BipedParameters

    if not isinstance(plant, BipedParameters):
        raise InvalidParameterError("plant", type(plant).__name__,
                                    "BipedParameters for the plant 'biped'")  # fmt: skip
    if abs(plant.com_height - plan.params.com_height) > 1e-12:
        raise InvalidParameterError("plant.com_height", plant.com_height,
                                    f"equal to the plan's {plan.params.com_height} m")  # fmt: skip
    return plant.control_period


def build_system(
    controller: str,
    fmu_dir: str | Path,
    *,
    plan: GaitPlan,
    plant: LipPlantParameters | BipedParameters,
    push: PushProfile | None = None,
    plant_name: str = "lip",
    ordering: Ordering = "gauss-seidel",
    step_size: float = 0.001,
    pool: InstancePool | None = None,
    columns: Sequence[str] | None = None,
) -> CoSimulation:
    """The (controller, plant) co-simulation of the benchmark, ready to run.

    ``plant`` is a :class:`~cpmodel.plant.LipPlantParameters` for ``plant_name="lip"`` and a
    :class:`~cpmodel.biped.BipedParameters` (with the plan's ``com_height``) for ``"biped"``.
    With ``pool`` the FMU instances come from (and stay in) it: extracted and instantiated
    once, reset for every run (:class:`fmu.master.InstancePool`). ``columns``: record only
    these of the result's columns (default: all; campaigns record what their outcome reads).
    """
    _check_plant(plant, plant_name, plan)
    fmu_dir = Path(fmu_dir)
    model, _ = CONTROLLER_FMU.get(controller, (None, None))
    cparams = controller_parameters(controller, plan.params)  # validates the name
    if plan.footsteps is None:
        raise InvalidParameterError("plan", "a plan built from a record table",
                                    "a straight plan or a footstep plan (GaitPlan.from_footsteps)",
                                    "an FMU takes a plan as its `footsteps` JSON text")  # fmt: skip
    if plan.footsteps:
        cparams["footsteps"] = plan.footsteps
    pparams = plant_parameters(plant)
    paths = {m: fmu_dir / f"{m}.fmu" for m in (model, PLANT_FMU[plant_name])}
    for m, p in paths.items():
        if not p.is_file():
            raise InvalidParameterError(
                "fmu_dir", str(fmu_dir), f"a directory containing {m}.fmu (run `cpwalk build`)"
            )
    sim = CoSimulation(step_size, ordering, pool=pool)
    sim.add("controller", paths[model], cparams)
    sim.add("plant", paths[PLANT_FMU[plant_name]], pparams)
    sim.connect_by_name("plant", "controller")
    sim.connect_by_name("controller", "plant")
    if push is not None:
        # the same window rule as the in-process simulation (PushProfile.sample)
        def force(axis: int):  # type: ignore[no-untyped-def]
            return lambda t: float(push.sample(np.array([t]))[0, axis])

        def forces(axis: int):  # type: ignore[no-untyped-def]
            return lambda times: push.sample(times)[:, axis]

        sim.drive("plant", "push_force_x", force(0), vectorized=forces(0))
        sim.drive("plant", "push_force_y", force(1), vectorized=forces(1))
    rec = [(c, "plant", c) for c in _PLANT_OUT]
    rec += [(c, "controller", c) for c in CSV_COLUMNS[7:]]
    rec += [(c, "controller", c) for c in _EXTRAS]
    if model == "CapturePointController" and columns is not None:  # on request only
        rec += [(c, "controller", c) for c in _CP_EXTRAS if c in columns]
    rec += [(c, "plant", c) for c in ("push_force_x", "push_force_y")]
    if plant_name == "biped":
        rec += [(c, "plant", c) for c in _BIPED_EXTRAS]
    if columns is not None:
        names = [c for c, _i, _v in rec]
        unknown = [c for c in columns if c not in names]
        if unknown:
            raise InvalidParameterError("columns", unknown[0],
                                        "a column of the result: " + ", ".join(names))  # fmt: skip
        keep = set(columns) | ({"fallen"} if plant_name == "biped" else set())  # fall flag
        rec = [r for r in rec if r[0] in keep]
    sim.record(rec)
    return sim


#: The COM outputs the controller measures, in the column order of measurement_noise.
_MEASURED = ("com_x", "com_y", "com_vx", "com_vy")


def _perturb(sim: CoSimulation, perturbation: PlantPerturbation, n: int) -> None:
    """Noise on the measured COM state and the delay of every command (module docstring)."""
    from cpmodel.perturbed import measurement_noise

    noise = measurement_noise(n, perturbation)
    for j, name in enumerate(_MEASURED):
        sim.perturb("controller", name, offset=noise[:, j])
    if perturbation.control_delay:
        for c in [c for c in sim.connections if c.source == "controller"]:
            initial = ("plant", "zmp" + c.input[len("zmp_cmd"):]) if c.input in (
                "zmp_cmd_x", "zmp_cmd_y") else None  # fmt: skip
            sim.perturb("plant", c.input, delay=perturbation.control_delay, initial=initial)
    # the COM columns as measured (the controller's inputs), as the in-process loop records
    sim.recorded = [(col, "controller", var) if inst == "plant" and var in _MEASURED else
                    (col, inst, var) for col, inst, var in sim.recorded]  # fmt: skip


def run_cosim(
    controller: str,
    fmu_dir: str | Path,
    *,
    plan: GaitPlan,
    plant: LipPlantParameters | BipedParameters,
    push: PushProfile | None = None,
    plant_name: str = "lip",
    ordering: Ordering = "gauss-seidel",
    extra_time: float = 0.0,
    progress: bool = False,
    pool: InstancePool | None = None,
    columns: Sequence[str] | None = None,
    perturbation: PlantPerturbation | None = None,
    time_steps: bool = False,
) -> SimulationResult:
    """Run the benchmark through the FMUs; the result has the in-process columns.

    For the biped the result also has the columns ``fallen`` (0/1) and ``torso_tilt`` [rad],
    and ``meta`` holds ``fallen``, ``fall_time`` [s] (None without a fall), ``wall_time``
    [s] (instantiation, initialization and stepping) and ``real_time_factor`` (simulated /
    wall time), like :func:`cpmodel.biped.simulate_biped`. ``meta`` also holds the master's
    ``instantiate_time``, ``initialize_time`` and ``step_time`` [s]. ``pool`` and
    ``columns`` (then the result has ``time`` and these): as :func:`build_system`.
    ``perturbation``: measurement noise and computation delay (module docstring).
    ``time_steps``: time each ``doStep`` call (:meth:`fmu.master.CoSimulation.run`); ``meta``
    then holds ``do_step_ns``, instance name -> the calls' durations [ns].
    """
    ts = _check_plant(plant, plant_name, plan)
    sim = build_system(controller, fmu_dir, plan=plan, plant=plant, push=push,
                       plant_name=plant_name, ordering=ordering, step_size=ts,
                       pool=pool, columns=columns)  # fmt: skip
    if perturbation is not None and not perturbation.is_zero:
        _perturb(sim, perturbation, round((plan.duration + extra_time) / ts) + 1)
    wall = time.perf_counter()
    try:
        res = sim.run(plan.duration + extra_time, progress=progress, time_steps=time_steps)
    finally:
        sim.close()
    wall = time.perf_counter() - wall
    cols = dict(res.columns)
    for c in ("support", "step_index", "walking_done", "projection_case"):
        if c in cols:
            cols[c] = np.round(cols[c]).astype(int)
    meta: dict[str, object] = {"evaluator": f"fmu/{ordering}", "plant": plant,
                               "instantiate_time": res.meta.get("instantiate_time"),
                               "initialize_time": res.meta.get("initialize_time"),
                               "step_time": res.meta.get("step_time")}  # fmt: skip
    if time_steps:
        meta["do_step_ns"] = res.meta["do_step_ns"]
    if plant_name == "biped":
        cols["fallen"] = np.round(cols["fallen"]).astype(int)  # recorded whatever ``columns``
        fall = np.flatnonzero(cols["fallen"])
        t = cols["time"]
        meta.update(fallen=bool(fall.size), fall_time=float(t[fall[0]]) if fall.size else None,
                    wall_time=wall, loop=res.meta.get("loop"),
                    real_time_factor=float(t[-1]) / wall if wall > 0 else float("inf"))  # fmt: skip
    return SimulationResult(
        controller=controller.upper(),
        columns=cols,
        plan=plan,
        Ts=ts,
        meta=meta,
    )
