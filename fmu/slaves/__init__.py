"""pythonfmu slave scripts of cpwalk, one per FMU model.

Each script is copied into its FMU by :mod:`fmu.build` and imported there as a top-level
module, so the file names are unique (two FMUs whose scripts share a module name cannot be
loaded in one process). The scripts import ``cpmodel`` and ``fmu`` from the host's Python
environment.
"""

from __future__ import annotations

__all__ = ["SLAVE_SCRIPTS"]

#: FMU model name -> slave script file name (in this folder).
SLAVE_SCRIPTS: dict[str, str] = {
    "CapturePointController": "cpwalk_cp_controller.py",
    "PreviewController": "cpwalk_preview_controller.py",
    "LipPlant": "cpwalk_lip_plant.py",
    "BipedPlant": "cpwalk_biped_plant.py",
}
