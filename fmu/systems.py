"""The benchmark systems as SSP packages: one ``.ssp`` per (controller, plant) pair.

Each system has two components, ``controller`` and ``plant``, connected by equal variable
names (every output of one that is an input of the other), with the parameters of the
default benchmark plan and the nominal plant bound inline. libcosim and ``fmpy.ssp`` run
them unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from fmpy import read_model_description

from cpmodel.gait import default_gait
from cpmodel.plant import LipPlantParameters
from fmu.cosim import CONTROLLER_FMU, controller_parameters, plant_parameters
from fmu.master import Connection
from fmu.ssp import SspComponent, write_ssp

__all__ = ["connections_by_name", "system_components", "write_system_ssps"]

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
    controller: str, fmus: Mapping[str, Path], plant: LipPlantParameters | None = None
) -> list[SspComponent]:
    """The two components of a benchmark system with their parameters."""
    plan = default_gait()
    model = CONTROLLER_FMU[controller][0]
    pp = plant if plant is not None else LipPlantParameters()
    return [
        SspComponent("controller", Path(fmus[model]), controller_parameters(controller,
                                                                          plan.params)),
        SspComponent("plant", Path(fmus["LipPlant"]), plant_parameters(pp)),
    ]  # fmt: skip


def write_system_ssps(out_dir: str | Path, fmus: Mapping[str, Path]) -> list[Path]:
    """Write ``<controller>_lip.ssp`` for cpt, cps and preview into ``out_dir``."""
    out = []
    for controller in CONTROLLER_FMU:
        comps = system_components(controller, fmus)
        conns = connections_by_name({c.name: c.fmu for c in comps})
        out.append(write_ssp(Path(out_dir) / f"{controller}_lip.ssp", f"{controller}_lip", comps,
                             conns, stop_time=STOP_TIME))  # fmt: skip
    return out
