"""cpmodel: the symbolic Capture Point model (CasADi), gait plan and plants. No FMI here.

Englsberger et al., "Bipedal walking control based on Capture Point dynamics", IROS 2011.
"""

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
from cpmodel.fast import BufferedFunction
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
from cpmodel.polygon import (
    MAX_VERTICES,
    convex_hull,
    normalize_polygon,
    pad_polygon,
    point_in_polygon,
    polygon_margin,
    rectangle,
)

__all__ = [
    "GRAVITY",
    "MAX_VERTICES",
    "BufferedFunction",
    "CPWalkError",
    "ControlMode",
    "CptReference",
    "FMUCallError",
    "InvalidParameterError",
    "InvalidPlanError",
    "InvalidPolygonError",
    "SimulationError",
    "build_capture_point",
    "build_com_dynamics",
    "build_cp_control_law",
    "build_cp_dynamics",
    "build_cp_solution",
    "build_cps_dT",
    "build_ideal_zmp",
    "build_lip_dynamics",
    "build_lip_solution",
    "build_theta_dynamics",
    "capture_point",
    "convex_hull",
    "cp_control_law",
    "cp_gain",
    "cp_solution",
    "ideal_zmp",
    "lip_solution",
    "normalize_polygon",
    "omega",
    "pad_polygon",
    "point_in_polygon",
    "polygon_margin",
    "rectangle",
]
