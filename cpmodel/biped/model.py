r"""The reference biped: its MJCF model, its parameters and the plant's I/O records.

The robot (``cpmodel/biped/data/biped.xml``, loaded with :func:`load_biped_model` through
:mod:`importlib.resources`; the one model of the robot)
--------------------------------------------------------------------------------
A floating-base biped loosely modelled on the DLR Biped, total mass 50.2 kg:

=====================  ========  ==============================================
body                   mass      geometry / inertia
=====================  ========  ==============================================
torso (+ pelvis)       27.0 kg   COM 0.20 m above the hip line; box 0.2x0.3x0.4 m
hip yaw + roll links   2x0.8 kg  at the hip centre (hip joints intersect)
thigh                  5.0 kg    0.44 m, COM 0.19 m below the hip
shank                  3.0 kg    0.44 m, COM 0.18 m below the knee
ankle pitch link       0.5 kg    at the ankle centre (ankle joints intersect)
foot                   1.5 kg    sole 0.22 x 0.12 m, 0.08 m below the ankle
=====================  ========  ==============================================

Hips at :math:`y = \pm 0.10` m. Per leg 6 joints (hip yaw z, hip roll x, hip pitch y, knee y,
ankle pitch y, ankle roll x) with limits [rad] yaw ±0.6, roll ±0.5, pitch [-1.6, 0.7],
knee [0, 2.3], ankle pitch ±1.2, ankle roll ±0.6; armature 0.5 kg m² (reflected motor
inertia), viscous damping 0.5 N m s/rad (the per-step limits a footstep plan must respect,
read from the MJCF: :func:`step_limits`, :func:`stance_reach`, :func:`reachable_step_box`).
With straight legs the COM is 0.882 m above the soles;
the nominal 0.80 m needs 56° of knee flexion; ``com_height`` is accepted in [0.70, 0.86] m.
Only the soles collide: box-plane contact (4 corners per foot), friction 1, condim 3,
``solref = 0.01 1``; the soles sink 0.2 mm into the floor under the robot's weight.

Actuation: stiff position servos with torque limits (MuJoCo ``position`` actuators,
:math:`\tau = \mathrm{clamp}(k_p(u - q) - k_v \dot q, \pm\tau_{max})`, damping integrated
implicitly by MuJoCo's ``implicitfast`` integrator):

=============  ===========  =============  ===========
joint          kp [Nm/rad]  kv [Nm s/rad]  limit [Nm]
=============  ===========  =============  ===========
hip yaw        3e4          1200           120
hip roll       1e5          4000           250
hip pitch      1e5          4000           250
knee           1e5          4000           300
ankle pitch    1e5          4000           200
ankle roll     1e5          4000           150
=============  ===========  =============  ===========

(the whole robot rocking on its stance ankle, ~30 kg m², then has a 9 Hz mode with damping
ratio ~1). The plant sends :math:`u = q_d(t) + (k_v/k_p)\,\dot q_d(t)`, i.e. the PD law
:math:`k_p(q_d - q) + k_v(\dot q_d - \dot q)`. Within each control period both the set point
and the velocity feedforward are interpolated linearly at the physics rate, from the previous
to the new IK solution and from the previous to the new difference quotient
:math:`\dot q_d = (q_{d,k} - q_{d,k-1})/T_s` (first-order hold, one control period of delay):
held constant instead, every period's set-point step and change of :math:`\dot q_d` is a
torque step :math:`k_p \Delta q_d` or :math:`k_v \Delta\dot q_d` (measured: a 1 kHz ripple of
up to 60 N m at the swing knee); interpolated, the ripple is below 0.2 N m.

"""

from __future__ import annotations

import importlib.resources
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from functools import cache

import mujoco
import numpy as np

from cpmodel._validation import (
    check_finite,
    check_in_range,
    check_nonnegative,
    check_positive,
    check_positive_int,
)
from cpmodel.biped.ik import WholeBodyIK, yaw_difference
from cpmodel.biped.zmp import ZmpControllerGains
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitParameters, GaitPlan
from cpmodel.lip import omega

__all__ = [
    "BIPED_ADJUST_PARAMETERS",
    "BIPED_INPUT_NAMES",
    "BIPED_INPUT_START",
    "BIPED_OUTPUT_NAMES",
    "COM_HEIGHT_RANGE",
    "DEFAULT_STANCE_WIDTH",
    "JOINT_MARGIN",
    "MAX_PUSH_FORCE",
    "MODEL_FOOT_LENGTH",
    "MODEL_FOOT_WIDTH",
    "SENSOR_HEIGHT",
    "BipedInputs",
    "BipedOutputs",
    "BipedParameters",
    "BipedStepLimits",
    "BipedTruth",
    "StanceReach",
    "StepBox",
    "biped_gait",
    "biped_xml",
    "load_biped_model",
    "reachable_step_box",
    "stance_reach",
    "step_limits",
]

#: Sole size of the MJCF model [m] (the model geometry is fixed).
MODEL_FOOT_LENGTH = 0.22
MODEL_FOOT_WIDTH = 0.12
#: Height of the FT sensor (ankle centre) above the sole [m].
SENSOR_HEIGHT = 0.08
#: Reachable nominal COM heights [m] (straight legs: 0.882 m).
COM_HEIGHT_RANGE = (0.70, 0.86)

#: DESIGN.md input names of the plant, in :class:`BipedInputs` order.
BIPED_INPUT_NAMES: tuple[str, ...] = (
    "zmp_cmd_x", "zmp_cmd_y",
    "foot_left_x", "foot_left_y", "foot_left_z",
    "foot_right_x", "foot_right_y", "foot_right_z",
    "support", "push_force_x", "push_force_y",
    "foot_left_yaw", "foot_right_yaw",
)  # fmt: skip
#: DESIGN.md output names of the plant.
BIPED_OUTPUT_NAMES: tuple[str, ...] = (
    "com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y", "fallen",
    "contact_left", "contact_right",
)  # fmt: skip

#: The step adjuster's parameters for the biped (controller parameters of
#: :mod:`cpmodel.step_adjust` / :func:`cpmodel.cp_system.build_cp_step_adjust`; their table
#: defaults suit a LIP, whose ankle holds any ZMP on the sole and whose "foot" lands at once):
#: the ankle's ZMP assumed 0.04 m inside the sole's edges (at the edge the foot tips), the
#: re-targeted landing following the adjuster's target critically damped at 30 rad/s, at most
#: 1 m/s and 10 m/s^2 faster than planned (a swing re-targeted by 0.1 m needs about 0.2 s),
#: and the step duration changing at most as fast as time (the swing's phase never goes
#: back). Apply them with :func:`biped_gait`.
BIPED_ADJUST_PARAMETERS: dict[str, float] = {
    "adjust_zmp_margin": 0.04, "adjust_max_foot_speed": 1.0, "adjust_max_foot_accel": 10.0,
    "adjust_max_time_rate": 1.0, "adjust_retarget_bandwidth": 30.0,
}

#: Largest push force the plant accepts, per axis [N].
MAX_PUSH_FORCE = 1e4
#: Default lateral distance of the sole centres in the initial stance [m] (DESIGN.md
#: ``step_width``).
DEFAULT_STANCE_WIDTH = 0.20
#: Start values of the plant inputs, in :data:`BIPED_INPUT_NAMES` order: ZMP command at the
#: origin (the stance midpoint), soles at the default initial stance
#: :math:`(0, \pm` :data:`DEFAULT_STANCE_WIDTH`/2, 0) m, double support, no push, foot yaws 0.
#: They are the ``BipedPlant`` FMU's start values and :meth:`BipedInputs.start`. While the
#: inputs other than the pushes still hold them, the plant is not driven by a controller and
#: holds its initial stance by itself (stance hold, :mod:`cpmodel.biped.plant`).
BIPED_INPUT_START: tuple[float, ...] = (
    0.0, 0.0,
    0.0, 0.5 * DEFAULT_STANCE_WIDTH, 0.0,
    0.0, -0.5 * DEFAULT_STANCE_WIDTH, 0.0,
    0.0, 0.0, 0.0,
    0.0, 0.0,
)  # fmt: skip


def biped_xml() -> str:
    """The MJCF text of the reference biped (package data ``cpmodel/biped/data/biped.xml``)."""
    return importlib.resources.files("cpmodel.biped").joinpath("data", "biped.xml").read_text()


def load_biped_model(
    *, gravity: float = 9.81, physics_timestep: float = 0.0005
) -> mujoco.MjModel:
    """Compile the reference biped with the given gravity [m/s^2] and physics step [s]."""
    g = check_positive(gravity, "gravity", "m/s^2")
    dt = check_positive(physics_timestep, "physics_timestep", "s")
    model = mujoco.MjModel.from_xml_string(biped_xml())
    model.opt.gravity[:] = (0.0, 0.0, -g)
    model.opt.timestep = dt
    return model


# ------------------------------------------------------------------------------ parameters
@dataclass(frozen=True)
class BipedParameters:
    """Parameters of :class:`BipedPlant` (read at construction).

    Parameters
    ----------
    com_height : float
        Nominal COM height the IK holds, :math:`z_c` [m], in [0.70, 0.86]; also sets
        ω of the ``cp`` output and of the ZMP controller.
    gravity : float
        [m/s^2], in (0, 30].
    com_bias : tuple of float
        Constant error added to the COM output (eq. 16), (x, y) [m], |.| <= 0.5.
    foot_length, foot_width : float
        Must equal the model's sole, 0.22 x 0.12 m (the MJCF geometry is fixed; the values are
        checked so that a plan with other feet is refused).
    stance_width : float
        Lateral distance of the sole centres in the initial stance [m], in [0.14, 0.40].
    control_period : float
        :math:`T_s` of the whole-body layer [s] (1 ms).
    physics_timestep : float
        MuJoCo step [s]; ``control_period`` must be an integer multiple of it.
    zmp_feedback : float
        ZMP-error gain :math:`k_z` of the ZMP controller [-], in [0, 10].
    zmp_filter_time : float
        Low-pass time constant of the measured ZMP in the ZMP controller [s].
    ik_iterations : int
        Newton iterations of the IK per control period (>= 1).
    settle_time : float
        Duration of each of the three settling phases at construction [s].
    fall_tilt : float
        Torso tilt that counts as a fall [rad], in (0, pi/2].
    fall_height_ratio : float
        A true COM height below this fraction of ``com_height`` counts as a fall, in (0, 1).
    min_normal_force : float
        A foot whose normal force is below it is unloaded for the ZMP [N].
    contact_force : float
        Touchdown threshold of the ``contact_left``/``contact_right`` outputs [N]: a sole is
        in contact once the normal force of its FT sensor (period mean, foot mass
        compensated) exceeds it, and until it drops below half of it (hysteresis against
        the swing foot's inertial spikes); also the normal force above which the
        stabilizer treats a sole as loaded.
    stabilizer : bool
        Foot flattening of the whole-body layer on (:mod:`cpmodel.biped.plant`,
        "Stabilizer"): a loaded sole that starts to tip is turned back flat by offsets on its
        ankle pitch and roll set points.
    foot_flattening : float
        Gain :math:`K_f` [1/s], >= 0, of the loaded sole's measured tilt (IMU and encoders)
        beyond the dead zone on the rate of its ankle offsets.
    foot_tilt_deadband : float
        Sole tilt within which foot flattening does not act [rad], in [0, 0.1].
    ankle_leak_time : float
        Time constant :math:`T_l` [s], > 0, with which an ankle offset returns to zero.
    ankle_max_offset : float
        Bound of each ankle offset [rad], in [0, 0.5].
    torque_control : bool
        Balance by torque control of the stance legs (:mod:`cpmodel.biped.plant`, "Torque
        control") instead of the IK's joint set points: the contact wrench of the commanded
        ZMP, its centre of pressure kept ``cop_margin`` inside the soles, mapped to joint
        torques; the swing leg follows the IK with softened servos. Off by default (the
        position-controlled plant, bit for bit); foot flattening (``stabilizer``) does not act
        while it is on (a centre of pressure inside the sole does not tip it).
    balance_height_stiffness, balance_height_damping : float
        PD gains of the COM height on the vertical contact force [N/m], [N s/m], in
        [0, 1e5] and [0, 1e4].
    balance_torso_stiffness, balance_torso_damping : float
        PD gains of the torso orientation (upright, the feet's mean yaw) on the moment about
        the COM [N m/rad], [N m s/rad], in [0, 1e4] and [0, 1e3].
    swing_servo_share : float
        Share of the servo gains (kp, kv of the MJCF) left in the swing leg, in (0, 1].
    cop_margin : float
        Distance of the commanded centres of pressure from the sole's edges [m], in
        [0, 0.05].
    """

    com_height: float = 0.80
    gravity: float = 9.81
    com_bias: tuple[float, float] = (0.0, 0.0)
    foot_length: float = MODEL_FOOT_LENGTH
    foot_width: float = MODEL_FOOT_WIDTH
    stance_width: float = DEFAULT_STANCE_WIDTH
    control_period: float = 0.001
    physics_timestep: float = 0.0005
    zmp_feedback: float = 3.0
    zmp_filter_time: float = 0.005
    ik_iterations: int = 1
    settle_time: float = 1.0
    fall_tilt: float = math.radians(30.0)
    fall_height_ratio: float = 0.5
    min_normal_force: float = 10.0
    contact_force: float = 50.0
    stabilizer: bool = True
    foot_flattening: float = 100.0
    foot_tilt_deadband: float = 0.005
    ankle_leak_time: float = 0.5
    ankle_max_offset: float = 0.1
    torque_control: bool = False
    balance_height_stiffness: float = 5000.0
    balance_height_damping: float = 700.0
    balance_torso_stiffness: float = 1500.0
    balance_torso_damping: float = 150.0
    swing_servo_share: float = 0.02
    cop_margin: float = 0.02

    def __post_init__(self) -> None:
        check_in_range(self.com_height, "com_height", *COM_HEIGHT_RANGE, "m")
        check_in_range(self.gravity, "gravity", 0.0, 30.0, "m/s^2", low_inclusive=False)
        if len(self.com_bias) != 2:
            raise InvalidParameterError("com_bias", self.com_bias, "a pair (x, y) in m")
        for v in self.com_bias:
            if abs(check_finite(v, "com_bias")) > 0.5:
                raise InvalidParameterError("com_bias", self.com_bias, "in [-0.5, 0.5] m")
        for name, model_value in (("foot_length", MODEL_FOOT_LENGTH),
                                  ("foot_width", MODEL_FOOT_WIDTH)):  # fmt: skip
            value = check_positive(getattr(self, name), name, "m")
            if abs(value - model_value) > 1e-9:
                raise InvalidParameterError(
                    name, value, f"{model_value:g} m", "the biped's sole geometry is fixed"
                )
        check_in_range(self.stance_width, "stance_width", 0.14, 0.40, "m")
        ts = check_positive(self.control_period, "control_period", "s")
        dt = check_in_range(self.physics_timestep, "physics_timestep", 0.0, 0.002, "s",
                            low_inclusive=False)  # fmt: skip
        ratio = ts / dt
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise InvalidParameterError(
                "physics_timestep", dt, f"an integer fraction of control_period = {ts:g} s"
            )
        ZmpControllerGains(self.zmp_feedback, self.zmp_filter_time)
        check_positive_int(self.ik_iterations, "ik_iterations")
        check_positive(self.settle_time, "settle_time", "s")
        check_in_range(self.fall_tilt, "fall_tilt", 0.0, math.pi / 2, "rad",
                       low_inclusive=False)  # fmt: skip
        check_in_range(self.fall_height_ratio, "fall_height_ratio", 0.0, 1.0,
                       low_inclusive=False, high_inclusive=False)  # fmt: skip
        check_nonnegative(self.min_normal_force, "min_normal_force", "N")
        check_positive(self.contact_force, "contact_force", "N")
        if not isinstance(self.stabilizer, bool | np.bool_):
            raise InvalidParameterError("stabilizer", self.stabilizer, "True or False")
        check_nonnegative(self.foot_flattening, "foot_flattening", "1/s")
        check_in_range(self.foot_tilt_deadband, "foot_tilt_deadband", 0.0, 0.1, "rad")
        check_positive(self.ankle_leak_time, "ankle_leak_time", "s")
        check_in_range(self.ankle_max_offset, "ankle_max_offset", 0.0, 0.5, "rad")
        if not isinstance(self.torque_control, bool | np.bool_):
            raise InvalidParameterError("torque_control", self.torque_control, "True or False")
        check_in_range(self.balance_height_stiffness, "balance_height_stiffness", 0.0, 1e5,
                       "N/m")  # fmt: skip
        check_in_range(self.balance_height_damping, "balance_height_damping", 0.0, 1e4,
                       "N s/m")  # fmt: skip
        check_in_range(self.balance_torso_stiffness, "balance_torso_stiffness", 0.0, 1e4,
                       "N m/rad")  # fmt: skip
        check_in_range(self.balance_torso_damping, "balance_torso_damping", 0.0, 1e3,
                       "N m s/rad")  # fmt: skip
        check_in_range(self.swing_servo_share, "swing_servo_share", 0.0, 1.0,
                       low_inclusive=False)  # fmt: skip
        check_in_range(self.cop_margin, "cop_margin", 0.0, 0.05, "m")

    @property
    def omega(self) -> float:
        """LIP natural frequency of the nominal COM height [1/s]."""
        return omega(self.com_height, self.gravity)

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period / self.physics_timestep)

    @classmethod
    def for_plan(cls, plan: GaitPlan, **overrides: object) -> BipedParameters:
        r"""Parameters matching a gait plan (COM height, gravity, feet, stance width).

        Raises
        ------
        InvalidParameterError
            If the plan starts from another stance than the biped's initial one, the feet at
            :math:`(0, \pm` ``step_width``/2) with yaw 0 (a footstep plan's ``start``).
        """
        p = plan.params
        start = plan.records[0, 2:8]
        stance = np.array([0.0, 0.5 * p.step_width, 0.0, 0.0, -0.5 * p.step_width, 0.0])
        if not np.array_equal(start, stance):
            raise InvalidParameterError(
                "plan.start", start.tolist(),
                f"the biped's initial stance {stance.tolist()} (left x, y, yaw, right x, y, yaw)",
                "the biped starts standing at (0, +-step_width/2), yaw 0")  # fmt: skip
        kw: dict[str, object] = {
            "com_height": p.com_height,
            "gravity": p.gravity,
            "foot_length": p.foot_length,
            "foot_width": p.foot_width,
            "stance_width": p.step_width,
        }
        kw.update(overrides)
        names = {f.name for f in fields(cls)}
        bad = sorted(set(kw) - names)
        if bad:
            raise InvalidParameterError("overrides", bad, "names of BipedParameters fields")
        return cls(**kw)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------ I/O records
@dataclass(frozen=True)
class BipedInputs:
    """Plant inputs of one communication step (DESIGN.md names, world frame, SI units).

    ``foot_left``/``foot_right`` are the planned sole centres (x, y, z) [m] (z = 0 on the
    ground); ``support`` is 0 (double), 1 (left) or 2 (right); ``push_force`` [N] acts at the
    torso COM; ``foot_left_yaw``/``foot_right_yaw`` are the planned sole yaws about the
    vertical [rad] (0: the sole's x axis along the world x axis; any real value, taken
    modulo 2 pi).
    """

    zmp_cmd: np.ndarray
    foot_left: np.ndarray
    foot_right: np.ndarray
    support: int = 0
    push_force: np.ndarray = field(default_factory=lambda: np.zeros(2))
    foot_left_yaw: float = 0.0
    foot_right_yaw: float = 0.0

    @classmethod
    def start(cls) -> BipedInputs:
        """The start inputs :data:`BIPED_INPUT_START` (no controller: the plant holds its
        stance)."""
        u = BIPED_INPUT_START
        return cls(zmp_cmd=np.array(u[0:2]), foot_left=np.array(u[2:5]),
                   foot_right=np.array(u[5:8]), support=int(u[8]),
                   push_force=np.array(u[9:11]))  # fmt: skip

    def to_array(self) -> np.ndarray:
        """The 13 values in :data:`BIPED_INPUT_NAMES` order."""
        parts = []
        for name, value, size in (("zmp_cmd", self.zmp_cmd, 2), ("foot_left", self.foot_left, 3),
                                  ("foot_right", self.foot_right, 3),
                                  ("support", [self.support], 1),
                                  ("push_force", self.push_force, 2),
                                  ("foot_left_yaw", [self.foot_left_yaw], 1),
                                  ("foot_right_yaw", [self.foot_right_yaw], 1)):  # fmt: skip
            try:
                arr = np.asarray(value, dtype=float).reshape(size)
            except (TypeError, ValueError):
                raise InvalidParameterError(name, value, f"{size} real number(s)") from None
            parts.append(arr)
        return np.concatenate(parts)

    @classmethod
    def from_mapping(cls, values: Mapping[str, float]) -> BipedInputs:
        """From a mapping of :data:`BIPED_INPUT_NAMES` (``push_force_*`` and ``foot_*_yaw``
        default to 0)."""
        optional = ("push_force_x", "push_force_y", "foot_left_yaw", "foot_right_yaw")
        missing = [n for n in BIPED_INPUT_NAMES if n not in values and n not in optional]
        if missing:
            raise InvalidParameterError("inputs", sorted(values), f"a mapping with {missing}")
        g = values.get
        return cls(
            zmp_cmd=np.array([g("zmp_cmd_x"), g("zmp_cmd_y")], dtype=float),
            foot_left=np.array([g("foot_left_x"), g("foot_left_y"), g("foot_left_z")], float),
            foot_right=np.array(
                [g("foot_right_x"), g("foot_right_y"), g("foot_right_z")], dtype=float
            ),
            support=values["support"],  # type: ignore[arg-type]
            push_force=np.array([g("push_force_x", 0.0), g("push_force_y", 0.0)], float),
            foot_left_yaw=g("foot_left_yaw", 0.0),  # type: ignore[arg-type]
            foot_right_yaw=g("foot_right_yaw", 0.0),  # type: ignore[arg-type]
        )


@dataclass(frozen=True)
class BipedOutputs:
    """Measured plant outputs (DESIGN.md names through :meth:`as_dict`)."""

    com: np.ndarray  # (2,) estimate + com_bias [m]
    com_vel: np.ndarray  # (2,) [m/s]
    zmp: np.ndarray  # (2,) from the FT sensors [m]
    cp: np.ndarray  # (2,) com + com_vel / omega [m]
    fallen: bool
    contact_left: bool = False  # touchdown from the left FT sensor (BipedParameters)
    contact_right: bool = False

    def as_dict(self) -> dict[str, float | bool]:
        """``{name: value}`` for :data:`BIPED_OUTPUT_NAMES`."""
        return {
            "com_x": float(self.com[0]), "com_y": float(self.com[1]),
            "com_vx": float(self.com_vel[0]), "com_vy": float(self.com_vel[1]),
            "zmp_x": float(self.zmp[0]), "zmp_y": float(self.zmp[1]),
            "cp_x": float(self.cp[0]), "cp_y": float(self.cp[1]),
            "fallen": bool(self.fallen),
            "contact_left": bool(self.contact_left), "contact_right": bool(self.contact_right),
        }  # fmt: skip


@dataclass(frozen=True)
class BipedTruth:
    """Simulator ground truth (not available to the controller), world frame, SI units."""

    com: np.ndarray  # (3,) MuJoCo subtree COM of the robot
    com_vel: np.ndarray  # (3,)
    torso_tilt: float  # [rad] angle of the torso z axis to the vertical
    sole_left: np.ndarray  # (3,) sole centre
    sole_right: np.ndarray  # (3,)
    cop: np.ndarray  # (2,) centre of pressure of all floor contacts (nan if none)
    normal_force: float  # [N] total floor normal force


# ------------------------------------------------------------------------------ step limits
#: Smallest distance to a joint bound [rad] for a stance to count as reachable (a joint at its
#: bound, e.g. a stretched knee at 0, leaves the IK singular or clamped).
JOINT_MARGIN = 0.05


@dataclass(frozen=True)
class StanceReach:
    """Outcome of :func:`stance_reach`.

    ``reachable``: the IK converged (residual < 1e-9 m/rad) with every joint at least
    ``joint_margin`` inside its range; ``residual`` [m or rad]; ``margin`` the smallest
    distance of a joint to its bound [rad] and ``joint`` its name; ``qpos`` (19,) the pose.
    """

    reachable: bool
    residual: float
    margin: float
    joint: str
    qpos: np.ndarray


@dataclass(frozen=True)
class BipedStepLimits:
    r"""Per-step kinematic limits of the reference biped, read from the MJCF (not retyped).

    For a footstep-plan feasibility check. Yaw: a flat foot's yaw relative to the torso is its
    hip yaw angle (:mod:`cpmodel.biped.ik`), and the IK holds the torso at the feet's mean yaw,
    so the wrapped yaw difference :math:`\Delta\psi = \psi_L - \psi_R` of two feet on the
    ground (double support, and every landing) must lie in ``relative_yaw``:
    :math:`q_{L} = \Delta\psi/2 \in` ``hip_yaw_left``, :math:`q_{R} = -\Delta\psi/2 \in`
    ``hip_yaw_right``. :math:`\Delta\psi > 0` opens the toes (left foot turned left of the
    right one); a turn in place of :math:`\Delta\Psi` takes at least
    :math:`\lceil |\Delta\Psi| / \Delta\psi_{max} \rceil` steps of the leading foot.
    Reach (``step_length``, ``step_width``): from :func:`reachable_step_box`.

    Parameters
    ----------
    hip_yaw_left, hip_yaw_right : tuple of float
        Ranges of ``l_hip_yaw``/``r_hip_yaw`` [rad].
    hip_roll_left, hip_roll_right : tuple of float
        Ranges of the hip roll joints [rad] (they bound side steps).
    relative_yaw : tuple of float
        Allowed :math:`\psi_L - \psi_R` (wrapped to :math:`[-\pi, \pi]`) [rad].
    hip_offset : float
        Lateral distance of each hip from the torso origin [m].
    leg_length : float
        Hip to ankle with a straight knee (thigh + shank) [m].
    sole_height : float
        Ankle centre above the sole [m].
    """

    hip_yaw_left: tuple[float, float]
    hip_yaw_right: tuple[float, float]
    hip_roll_left: tuple[float, float]
    hip_roll_right: tuple[float, float]
    relative_yaw: tuple[float, float]
    hip_offset: float
    leg_length: float
    sole_height: float

    def relative_yaw_ok(
        self, foot_left_yaw: float, foot_right_yaw: float, margin: float = JOINT_MARGIN
    ) -> bool:
        """True if two feet on the ground with these yaws [rad] keep both hip yaw joints at
        least ``margin`` [rad] inside their ranges (the wrapped difference within
        ``relative_yaw`` shrunk by ``2 margin``)."""
        lo, hi = self.relative_yaw
        d = yaw_difference(foot_left_yaw, foot_right_yaw)
        return lo + 2.0 * margin <= d <= hi - 2.0 * margin


def _joint_range(model: mujoco.MjModel, name: str) -> tuple[float, float]:
    lo, hi = model.jnt_range[model.joint(name).id]
    return (float(lo), float(hi))


def step_limits(model: mujoco.MjModel | None = None) -> BipedStepLimits:
    """The per-step limits of :class:`BipedStepLimits`, from ``model`` (default: the reference
    biped, :func:`load_biped_model`)."""
    m = model if model is not None else _reference_model()
    yl, yr = _joint_range(m, "l_hip_yaw"), _joint_range(m, "r_hip_yaw")
    rel = (max(2.0 * yl[0], -2.0 * yr[1]), min(2.0 * yl[1], -2.0 * yr[0]))
    thigh = float(np.linalg.norm(m.body_pos[m.body("l_shank").id]))
    shank = float(np.linalg.norm(m.body_pos[m.body("l_ankle_link").id]))
    return BipedStepLimits(
        hip_yaw_left=yl, hip_yaw_right=yr,
        hip_roll_left=_joint_range(m, "l_hip_roll"), hip_roll_right=_joint_range(m, "r_hip_roll"),
        relative_yaw=rel,
        hip_offset=float(m.body_pos[m.body("l_hip_yaw_link").id][1]),
        leg_length=thigh + shank,
        sole_height=float(-m.site_pos[m.site("l_sole").id][2]),
    )  # fmt: skip


@cache
def _reference_model() -> mujoco.MjModel:
    return load_biped_model()


def _foot(value: object, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "(x, y, yaw) in m, m, rad") from None
    for v in arr:
        check_finite(v, name)
    return arr


def stance_reach(
    foot_left: np.ndarray,
    foot_right: np.ndarray,
    com_height: float = 0.80,
    *,
    joint_margin: float = JOINT_MARGIN,
    stages: int = 8,
) -> StanceReach:
    """Can the biped stand on these two footholds (double support, COM over their midpoint)?

    Whole-body IK (:class:`~cpmodel.biped.ik.WholeBodyIK`) from the default stance (feet at
    :math:`y = \\pm 0.10` m, yaw 0), moved to the target in ``stages`` equal steps of the
    feet (30 Newton iterations each): reachable if it converges with every joint at least
    ``joint_margin`` inside its range. This is the landing configuration of a step (both feet
    down, both legs stretched furthest), the binding one for reach and yaw. About 10 ms.

    Parameters
    ----------
    foot_left, foot_right : array_like, shape (3,)
        Sole centre ``x, y`` [m] and yaw [rad] on the ground.
    com_height : float
        COM height [m], in :data:`COM_HEIGHT_RANGE`.
    joint_margin : float
        Required distance of every joint from its bounds [rad], >= 0.
    stages : int
        Continuation steps from the default stance (>= 1).
    """
    fl, fr = _foot(foot_left, "foot_left"), _foot(foot_right, "foot_right")
    zc = check_in_range(com_height, "com_height", *COM_HEIGHT_RANGE, "m")
    margin_req = check_nonnegative(joint_margin, "joint_margin", "rad")
    n = check_positive_int(stages, "stages")
    m = _reference_model()
    ik = WholeBodyIK(m)
    q = m.qpos0.copy()
    q[2] = zc + 0.05
    for side in (0, 6):  # bent knees: away from the straight-knee singularity
        q[7 + side + 2], q[7 + side + 3], q[7 + side + 4] = -0.5, 1.0, -0.5
    ik.set_qpos(q)
    start = (np.array([0.0, 0.10, 0.0]), np.array([0.0, -0.10, 0.0]))
    res = ik.solve(np.array([0.0, 0.0, zc]), *start, max_iterations=50, tolerance=1e-12)
    yaw_right = math.remainder(fr[2], 2.0 * math.pi)
    yaw_left = yaw_right + yaw_difference(fl[2], fr[2])  # = fl[2] modulo 2 pi
    for k in range(1, n + 1):
        s = k / n
        left = np.array([s * fl[0], start[0][1] + s * (fl[1] - start[0][1]), 0.0])
        right = np.array([s * fr[0], start[1][1] + s * (fr[1] - start[1][1]), 0.0])
        com = np.array([0.5 * (left[0] + right[0]), 0.5 * (left[1] + right[1]), zc])
        res = ik.solve(com, left, right, foot_left_yaw=s * yaw_left,
                       foot_right_yaw=s * yaw_right, max_iterations=30,
                       tolerance=1e-12)  # fmt: skip
    qj = res.qpos[7:]
    lo, hi = m.jnt_range[1:, 0], m.jnt_range[1:, 1]
    dist = np.minimum(qj - lo, hi - qj)
    j = int(np.argmin(dist))
    name = m.joint(j + 1).name
    margin = float(dist[j])
    ok = res.residual < 1e-9 and margin >= margin_req
    return StanceReach(reachable=bool(ok), residual=res.residual, margin=margin, joint=name,
                       qpos=res.qpos)  # fmt: skip


@dataclass(frozen=True)
class StepBox:
    """Reach of the feet from :func:`reachable_step_box` (both feet on the ground, yaw 0).

    Parameters
    ----------
    com_height : float
        COM height it holds for [m].
    step_width : float
        Lateral distance of the sole centres at which ``max_step_length`` was found [m].
    max_step_length : float
        Largest distance of the sole centres along x [m] (forward = backward: the stance is
        symmetric).
    min_step_width, max_step_width : float
        Smallest and largest lateral distance of the sole centres at equal x [m]
        (kinematics only: soles narrower than :data:`MODEL_FOOT_WIDTH` apart overlap, which a
        plan check refuses separately).
    resolution : float
        Bisection resolution [m]; each bound is reachable, bound + resolution is not.
    """

    com_height: float
    step_width: float
    max_step_length: float
    min_step_width: float
    max_step_width: float
    resolution: float


def _bisect(reachable: Callable[[float], bool], good: float, bad: float,
            resolution: float) -> float:  # fmt: skip
    """The boundary between ``good`` (reachable) and ``bad`` (not), to ``resolution``; the
    returned value is a reachable one."""
    while abs(bad - good) > resolution:
        mid = 0.5 * (good + bad)
        if reachable(mid):
            good = mid
        else:
            bad = mid
    return good


@cache
def reachable_step_box(
    com_height: float = 0.80, step_width: float = 0.20, resolution: float = 1e-3
) -> StepBox:
    """Reach of the legs by bisection on :func:`stance_reach` (cached; about 0.3 s).

    Parameters
    ----------
    com_height : float
        COM height [m], in :data:`COM_HEIGHT_RANGE`.
    step_width : float
        Lateral distance of the sole centres for the step-length search [m], in [0.05, 0.5].
    resolution : float
        Bisection resolution [m], in [1e-5, 0.05].
    """
    zc = check_in_range(com_height, "com_height", *COM_HEIGHT_RANGE, "m")
    w = check_in_range(step_width, "step_width", 0.05, 0.5, "m")
    res = check_in_range(resolution, "resolution", 1e-5, 0.05, "m")

    def length_ok(length: float) -> bool:
        h = 0.5 * length
        return stance_reach((h, 0.5 * w, 0.0), (-h, -0.5 * w, 0.0), zc).reachable

    def width_ok(width: float) -> bool:
        return stance_reach((0.0, 0.5 * width, 0.0), (0.0, -0.5 * width, 0.0), zc).reachable

    if not length_ok(0.0):
        raise InvalidParameterError("step_width", w, "a width the biped can stand at",
                                    f"feet {w:g} m apart are out of reach")  # fmt: skip
    return StepBox(
        com_height=zc, step_width=w,
        max_step_length=_bisect(length_ok, 0.0, 2.0 * step_limits().leg_length, res),
        min_step_width=_bisect(width_ok, w, 0.0, res),
        max_step_width=_bisect(width_ok, w, 2.0 * step_limits().leg_length, res),
        resolution=res,
    )  # fmt: skip


def biped_gait(params: GaitParameters) -> GaitParameters:
    """``params`` with the step adjuster's parameters for the biped
    (:data:`BIPED_ADJUST_PARAMETERS`)."""
    return replace(params, **BIPED_ADJUST_PARAMETERS)  # type: ignore[arg-type]
