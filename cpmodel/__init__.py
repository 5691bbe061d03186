"""cpmodel: the symbolic Capture Point model (CasADi), gait plan and plants. No FMI here.

Englsberger et al., "Bipedal walking control based on Capture Point dynamics", IROS 2011.
"""

import os as _os

# One OpenBLAS thread, set before NumPy loads: cpwalk's matrices are tiny, and idle OpenBLAS
# worker threads only cost time (they doubled the LIP plant's step on a loaded 2-core
# machine). (The exit-time heap corruption first blamed on them is pythonfmu 0.7.0's
# use-after-free of its static Python state; the FMUs' status shim fixes it, fmu/build.py.)
# An explicit user setting is respected.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from cpmodel.codegen import CompilerUnavailableError, compile_function, have_compiler
from cpmodel.controllers import (
    CapturePointController,
    ControllerOutput,
    PreviewController,
    build_cp_controller_step,
)
from cpmodel.cp_control import (
    ControlMode,
    CptReference,
    build_cp_control_law,
    build_cps_dT,
    build_ideal_zmp,
    cp_control_law,
    cp_gain,
    ideal_zmp,
)
from cpmodel.errors import (
    CPWalkError,
    FMUCallError,
    InvalidParameterError,
    InvalidPlanError,
    InvalidPolygonError,
    SimulationError,
)
from cpmodel.fast import BufferedFunction, ChunkedMap, chunked
from cpmodel.gait import (
    ControllerTargets,
    GaitParameters,
    GaitPlan,
    Phase,
    PlanSamples,
    Support,
    default_gait,
)
from cpmodel.lip import (
    GRAVITY,
    build_capture_point,
    build_com_dynamics,
    build_cp_dynamics,
    build_cp_solution,
    build_lip_dynamics,
    build_lip_solution,
    build_theta_dynamics,
    capture_point,
    cp_solution,
    lip_solution,
    omega,
)
from cpmodel.plant import (
    LipPlant,
    LipPlantParameters,
    build_lip_plant_output,
    build_lip_plant_step,
    lip_discretization,
)
from cpmodel.polygon import (
    MAX_VERTICES,
    closest_point,
    convex_hull,
    normalize_polygon,
    pad_polygon,
    point_in_polygon,
    polygon_margin,
    rectangle,
)
from cpmodel.preview import (
    PatternResult,
    PreviewGains,
    PreviewPatternGenerator,
    PreviewState,
    ZmpComStabilizer,
    build_preview_stabilizer,
    cart_table_matrices,
    compute_preview_gains,
)
from cpmodel.projection import (
    ProjectionCase,
    build_projection,
    project_zmp,
    reference_project_zmp,
)
from cpmodel.simulation import (
    CSV_COLUMNS,
    PushProfile,
    SimulationResult,
    build_cp_closed_loop_step,
    simulate_cp,
    simulate_preview,
    simulate_stepwise,
)

__all__ = [
    "CSV_COLUMNS",
    "GRAVITY",
    "MAX_VERTICES",
    "BufferedFunction",
    "CPWalkError",
    "CapturePointController",
    "ChunkedMap",
    "CompilerUnavailableError",
    "ControlMode",
    "ControllerOutput",
    "ControllerTargets",
    "CptReference",
    "FMUCallError",
    "GaitParameters",
    "GaitPlan",
    "InvalidParameterError",
    "InvalidPlanError",
    "InvalidPolygonError",
    "LipPlant",
    "LipPlantParameters",
    "PatternResult",
    "Phase",
    "PlanSamples",
    "PreviewController",
    "PreviewGains",
    "PreviewPatternGenerator",
    "PreviewState",
    "ProjectionCase",
    "PushProfile",
    "SimulationError",
    "SimulationResult",
    "Support",
    "ZmpComStabilizer",
    "build_capture_point",
    "build_com_dynamics",
    "build_cp_closed_loop_step",
    "build_cp_control_law",
    "build_cp_controller_step",
    "build_cp_dynamics",
    "build_cp_solution",
    "build_cps_dT",
    "build_ideal_zmp",
    "build_lip_dynamics",
    "build_lip_plant_output",
    "build_lip_plant_step",
    "build_lip_solution",
    "build_preview_stabilizer",
    "build_projection",
    "build_theta_dynamics",
    "capture_point",
    "cart_table_matrices",
    "chunked",
    "closest_point",
    "compile_function",
    "compute_preview_gains",
    "convex_hull",
    "cp_control_law",
    "cp_gain",
    "cp_solution",
    "default_gait",
    "have_compiler",
    "ideal_zmp",
    "lip_discretization",
    "lip_solution",
    "normalize_polygon",
    "omega",
    "pad_polygon",
    "point_in_polygon",
    "polygon_margin",
    "project_zmp",
    "rectangle",
    "reference_project_zmp",
    "simulate_cp",
    "simulate_preview",
    "simulate_stepwise",
]
