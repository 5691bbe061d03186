r"""The multibody reference biped (MuJoCo), FMI-free; needs the ``biped`` extra.

One subject per module, dependencies pointing down the list:

=================================  ==========================================================
:mod:`cpmodel.biped.native`        the whole-body layer's C (``csrc/cpw_biped.c``, the one
                                   implementation of the modules below and of the native FMU),
                                   built and loaded through ctypes
:mod:`cpmodel.biped.zmp`           ZMP from the ankle FT sensors, position-based ZMP control
:mod:`cpmodel.biped.ik`            whole-body inverse kinematics (COM, feet with yaw, upright
                                   torso at the feet's mean yaw)
:mod:`cpmodel.biped.model`         the MJCF model (``data/biped.xml``, the one model of the
                                   robot), :class:`BipedParameters`, the plant's I/O records,
                                   per-step limits for plan checks (:func:`step_limits`,
                                   :func:`stance_reach`, :func:`reachable_step_box`)
:mod:`cpmodel.biped.soles`         sole poses (yaw) from the site frames, rotated footprints,
                                   support polygon of the actual feet
:mod:`cpmodel.biped.estimator`     COM position/velocity and ZMP from IMU, encoders, FT sensors
:mod:`cpmodel.biped.plant`         :class:`BipedPlant`: physics, sensors, whole-body layer
:mod:`cpmodel.biped.simulation`    :func:`simulate_biped`: closed loop with a controller
:mod:`cpmodel.biped.render`        offscreen rendering (frames, GIF, key frames)
=================================  ==========================================================

Analyses of biped runs (ZMP-lag identification, push search, landing errors, impacts) are not
part of the model: they live in :mod:`verification.biped`.
"""

from cpmodel.biped.ik import (
    IK_DAMPING,
    MAX_STEP,
    IKResult,
    WholeBodyIK,
    torso_yaw,
    yaw_difference,
)
from cpmodel.biped.model import (
    BIPED_ADJUST_PARAMETERS,
    BIPED_INPUT_NAMES,
    BIPED_INPUT_START,
    BIPED_OUTPUT_NAMES,
    COM_HEIGHT_RANGE,
    DEFAULT_STANCE_WIDTH,
    JOINT_MARGIN,
    MAX_PUSH_FORCE,
    MODEL_FOOT_LENGTH,
    MODEL_FOOT_WIDTH,
    SENSOR_HEIGHT,
    BipedInputs,
    BipedOutputs,
    BipedParameters,
    BipedStepLimits,
    BipedTruth,
    StanceReach,
    StepBox,
    biped_gait,
    biped_xml,
    load_biped_model,
    reachable_step_box,
    stance_reach,
    step_limits,
)
from cpmodel.biped.plant import BipedPlant
from cpmodel.biped.simulation import ControllerName, simulate_biped
from cpmodel.biped.soles import sole_poses, sole_rectangle, sole_yaw, support_polygon
from cpmodel.biped.zmp import (
    MAX_ZMP_FEEDBACK,
    ZmpController,
    ZmpControllerGains,
    combine_cops,
    foot_cop,
)

__all__ = [
    "BIPED_ADJUST_PARAMETERS",
    "BIPED_INPUT_NAMES",
    "BIPED_INPUT_START",
    "BIPED_OUTPUT_NAMES",
    "COM_HEIGHT_RANGE",
    "DEFAULT_STANCE_WIDTH",
    "IK_DAMPING",
    "JOINT_MARGIN",
    "MAX_PUSH_FORCE",
    "MAX_STEP",
    "MAX_ZMP_FEEDBACK",
    "MODEL_FOOT_LENGTH",
    "MODEL_FOOT_WIDTH",
    "SENSOR_HEIGHT",
    "BipedInputs",
    "BipedOutputs",
    "BipedParameters",
    "BipedPlant",
    "BipedStepLimits",
    "BipedTruth",
    "ControllerName",
    "IKResult",
    "StanceReach",
    "StepBox",
    "WholeBodyIK",
    "ZmpController",
    "ZmpControllerGains",
    "biped_gait",
    "biped_xml",
    "combine_cops",
    "foot_cop",
    "load_biped_model",
    "reachable_step_box",
    "simulate_biped",
    "sole_poses",
    "sole_rectangle",
    "sole_yaw",
    "stance_reach",
    "step_limits",
    "support_polygon",
    "torso_yaw",
    "yaw_difference",
]

#: Analyses that left the model for :mod:`verification.biped` (cpmodel never imports
#: verification, so they cannot be re-exported here; the error names the new home).
_MOVED_TO_VERIFICATION = {
    "ZmpLagFit": "verification.biped.identification",
    "identify_zmp_lag": "verification.biped.identification",
    "landing_errors": "verification.biped.landing",
    "find_max_push": "verification.biped.push",
}


def __getattr__(name: str) -> object:
    if name in _MOVED_TO_VERIFICATION:
        raise AttributeError(
            f"cpmodel.biped.{name} moved to {_MOVED_TO_VERIFICATION[name]}.{name} (an analysis, "
            "not part of the model; cpmodel does not import verification)"
        )
    raise AttributeError(f"module 'cpmodel.biped' has no attribute {name!r}")
