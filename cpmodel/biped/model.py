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
inertia), viscous damping 0.5 N m s/rad. With straight legs the COM is 0.882 m above the soles;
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
from collections.abc import Mapping
from dataclasses import dataclass, field, fields

import mujoco
import numpy as np

from cpmodel._validation import (
    check_finite,
    check_in_range,
    check_nonnegative,
    check_positive,
    check_positive_int,
)
from cpmodel.biped.zmp import ZmpControllerGains
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitPlan
from cpmodel.lip import omega

__all__ = [
    "BIPED_INPUT_NAMES",
    "BIPED_INPUT_START",
    "BIPED_OUTPUT_NAMES",
    "COM_HEIGHT_RANGE",
    "DEFAULT_STANCE_WIDTH",
    "MAX_PUSH_FORCE",
    "MODEL_FOOT_LENGTH",
    "MODEL_FOOT_WIDTH",
    "SENSOR_HEIGHT",
    "BipedInputs",
    "BipedOutputs",
    "BipedParameters",
    "BipedTruth",
    "biped_xml",
    "load_biped_model",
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
)  # fmt: skip
#: DESIGN.md output names of the plant.
BIPED_OUTPUT_NAMES: tuple[str, ...] = (
    "com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y", "fallen",
)  # fmt: skip

#: Largest push force the plant accepts, per axis [N].
MAX_PUSH_FORCE = 1e4
#: Default lateral distance of the sole centres in the initial stance [m] (DESIGN.md
#: ``step_width``).
DEFAULT_STANCE_WIDTH = 0.20
#: Start values of the plant inputs, in :data:`BIPED_INPUT_NAMES` order: ZMP command at the
#: origin (the stance midpoint), soles at the default initial stance
#: :math:`(0, \pm` :data:`DEFAULT_STANCE_WIDTH`/2, 0) m, double support, no push. They are the
#: ``BipedPlant`` FMU's start values and :meth:`BipedInputs.start`. While the inputs other
#: than the pushes still hold them, the plant is not driven by a controller and holds its
#: initial stance by itself (stance hold, :mod:`cpmodel.biped.plant`).
BIPED_INPUT_START: tuple[float, ...] = (
    0.0, 0.0,
    0.0, 0.5 * DEFAULT_STANCE_WIDTH, 0.0,
    0.0, -0.5 * DEFAULT_STANCE_WIDTH, 0.0,
    0.0, 0.0, 0.0,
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
        """Parameters matching a gait plan (COM height, gravity, feet, stance width)."""
        p = plan.params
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
    torso COM.
    """

    zmp_cmd: np.ndarray
    foot_left: np.ndarray
    foot_right: np.ndarray
    support: int = 0
    push_force: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @classmethod
    def start(cls) -> BipedInputs:
        """The start inputs :data:`BIPED_INPUT_START` (no controller: the plant holds its
        stance)."""
        u = BIPED_INPUT_START
        return cls(zmp_cmd=np.array(u[0:2]), foot_left=np.array(u[2:5]),
                   foot_right=np.array(u[5:8]), support=int(u[8]),
                   push_force=np.array(u[9:11]))  # fmt: skip

    def to_array(self) -> np.ndarray:
        """The 11 values in :data:`BIPED_INPUT_NAMES` order."""
        parts = []
        for name, value, size in (("zmp_cmd", self.zmp_cmd, 2), ("foot_left", self.foot_left, 3),
                                  ("foot_right", self.foot_right, 3),
                                  ("support", [self.support], 1),
                                  ("push_force", self.push_force, 2)):  # fmt: skip
            try:
                arr = np.asarray(value, dtype=float).reshape(size)
            except (TypeError, ValueError):
                raise InvalidParameterError(name, value, f"{size} real number(s)") from None
            parts.append(arr)
        return np.concatenate(parts)

    @classmethod
    def from_mapping(cls, values: Mapping[str, float]) -> BipedInputs:
        """From a mapping of :data:`BIPED_INPUT_NAMES` (``push_force_*`` default to 0)."""
        missing = [n for n in BIPED_INPUT_NAMES if n not in values and "push" not in n]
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
        )


@dataclass(frozen=True)
class BipedOutputs:
    """Measured plant outputs (DESIGN.md names through :meth:`as_dict`)."""

    com: np.ndarray  # (2,) estimate + com_bias [m]
    com_vel: np.ndarray  # (2,) [m/s]
    zmp: np.ndarray  # (2,) from the FT sensors [m]
    cp: np.ndarray  # (2,) com + com_vel / omega [m]
    fallen: bool

    def as_dict(self) -> dict[str, float | bool]:
        """``{name: value}`` for :data:`BIPED_OUTPUT_NAMES`."""
        return {
            "com_x": float(self.com[0]), "com_y": float(self.com[1]),
            "com_vx": float(self.com_vel[0]), "com_vy": float(self.com_vel[1]),
            "zmp_x": float(self.zmp[0]), "zmp_y": float(self.zmp[1]),
            "cp_x": float(self.cp[0]), "cp_y": float(self.cp[1]),
            "fallen": bool(self.fallen),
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
