"""The benchmark systems as SSP packages: one ``.ssp`` per (controller, plant) pair.

Each system has two components, ``controller`` and ``plant``, connected by equal variable
names (every output of one that is an input of the other), with the parameters of the
default benchmark plan and the nominal plant (the LIP's defaults, or the biped matching the
plan, :meth:`cpmodel.biped.BipedParameters.for_plan`) bound inline. With the biped, two
push-recovery systems besides: ``cpt_biped_push.ssp`` and ``cps_biped_push.ssp``, the
controller with location + timing adjustment and the biped's adjuster settings
(:func:`cpmodel.biped.biped_gait`), the plant with torque control (``torque_control`` true):
the configuration of issue 10's push targets, ready for a tool chain that drives
``push_force_x/y``. libcosim, ``fmpy.ssp``
and the project's master (:func:`fmu.ssp.run_ssp`) run them unchanged. The same functions
write the systems of the FMI 3.0 native FMUs (``cpwalk build --native --fmi-version 3``:
``native3/cpt_lip.ssp`` ...); only the project's master runs those (neither ``fmpy.ssp`` nor
libcosim imports FMI 3.0 today).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from fmpy import read_model_description

from cpmodel.gait import GaitParameters, GaitPlan, default_gait
from cpmodel.plant import LipPlantParameters
from fmu.cosim import CONTROLLER_FMU, PLANT_FMU, controller_parameters, plant_parameters
from fmu.master import Connection
from fmu.ssp import SspComponent, write_ssp

if TYPE_CHECKING:
    from cpmodel.biped import BipedParameters

__all__ = [
    "PUSH_SYSTEM_CONTROLLERS",
    "connections_by_name",
    "push_recovery_components",
    "system_components",
    "write_system_ssps",
]

#: Controllers of the push-recovery systems ``<controller>_biped_push.ssp``.
PUSH_SYSTEM_CONTROLLERS: tuple[str, ...] = ("cpt", "cps")

#: Stop time of the default experiment of the benchmark systems [s].
STOP_TIME = 8.0


def connections_by_name(fmus: Mapping[str, Path]) -> list[Connection]:
    """All ``a.x -> b.x`` where ``x`` is an output of ``a`` and an input of ``b``."""
    causal: dict[str, dict[str, str]] = {}
    for name, path in fmus.items():
        md = read_model_description(str(path))
        causal[name] = {v.name: v.causality for v in md.modelVariables}
    out = []
    for a, va in causal.items():
        for b, vb in causal.items():
            if a == b:
                continue
            for var, cz in va.items():
                if cz == "output" and vb.get(var) == "input":
                    out.append(Connection(a, var, b, var))
    return out


def system_components(
    controller: str,
    fmus: Mapping[str, Path],
    plant: LipPlantParameters | BipedParameters | None = None,
    *,
    plant_name: str = "lip",
    gait: GaitParameters | None = None,
) -> list[SspComponent]:
    """The two components of a benchmark system with their parameters (``plant`` default:
    the nominal LIP, or the biped for the plan; ``gait`` default: the benchmark plan)."""
    plan = default_gait() if gait is None else GaitPlan.from_parameters(gait)
    model = CONTROLLER_FMU[controller][0]
    if plant is None:
        if plant_name == "biped":
            from cpmodel.biped import BipedParameters

            plant = BipedParameters.for_plan(plan)
        else:
            plant = LipPlantParameters()
    return [
        SspComponent("controller", Path(fmus[model]), controller_parameters(controller,
                                                                          plan.params)),
        SspComponent("plant", Path(fmus[PLANT_FMU[plant_name]]), plant_parameters(plant)),
    ]  # fmt: skip


def push_recovery_components(controller: str, fmus: Mapping[str, Path]) -> list[SspComponent]:
    """The components of ``<controller>_biped_push.ssp`` (module docstring)."""
    from cpmodel.biped import BipedParameters, biped_gait

    gait = replace(biped_gait(default_gait().params), step_adjustment="timing")
    plant = BipedParameters.for_plan(GaitPlan.from_parameters(gait), torque_control=True)
    return system_components(controller, fmus, plant, plant_name="biped", gait=gait)


def write_system_ssps(out_dir: str | Path, fmus: Mapping[str, Path]) -> list[Path]:
    """Write ``<controller>_<plant>.ssp`` into ``out_dir`` for cpt, cps and preview and
    every plant whose FMU is in ``fmus`` (``lip``: ``LipPlant``, ``biped``: ``BipedPlant``),
    for the controllers whose FMU is there too; with the biped also
    ``<controller>_biped_push.ssp`` for :data:`PUSH_SYSTEM_CONTROLLERS`."""
    out = []

    def write(name: str, comps: list[SspComponent]) -> None:
        conns = connections_by_name({c.name: c.fmu for c in comps})
        out.append(write_ssp(Path(out_dir) / f"{name}.ssp", name, comps, conns,
                             stop_time=STOP_TIME))  # fmt: skip

    for plant_name, plant_model in PLANT_FMU.items():
        if plant_model not in fmus:
            continue
        for controller, (model, _fixed) in CONTROLLER_FMU.items():
            if model not in fmus:
                continue
            write(f"{controller}_{plant_name}",
                  system_components(controller, fmus, plant_name=plant_name))
        if plant_name != "biped":
            continue
        for controller in PUSH_SYSTEM_CONTROLLERS:
            if CONTROLLER_FMU[controller][0] in fmus:
                write(f"{controller}_biped_push", push_recovery_components(controller, fmus))
    return out
