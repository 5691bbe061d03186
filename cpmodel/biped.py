r"""The multibody biped plant (MuJoCo), FMI-free: robot, sensors, estimator, whole-body layer.

The robot (``cpmodel/data/biped.xml``, loaded with :func:`load_biped_model`)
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

Sensors (what the robot knows)
------------------------------
6-axis force-torque sensors at the ankles (MuJoCo ``force``/``torque`` at sites ``l_ft``,
``r_ft``; the reading of a control period is the mean over its physics steps, i.e. a
box-car anti-aliasing filter), an IMU in the torso (its orientation quaternion and body-frame
angular rate) and joint encoders (positions, velocities), all sampled at the end of every
control period. The estimates below never read the simulator's COM, base position or
contacts; ``fallen`` and :meth:`BipedPlant.truth` are simulation status / ground truth.

* ZMP: :mod:`cpmodel.biped_zmp` (per-foot centre of pressure from the wrench, foot mass below
  the sensor compensated, combined by normal force).
* COM position: forward kinematics of a private copy of the model with the base orientation
  from the IMU and the joint angles from the encoders, base at the origin, giving the COM
  :math:`c_k` and the sole centres :math:`s_{L,k}, s_{R,k}`. The base position is unknown;
  the stance sole :math:`S` is assumed to lie at its planned position :math:`a_S` (the
  ``foot_*`` input): :math:`c = c_k + (a_S - s_{S,k})`; in double support the mean over both
  feet.
* COM velocity: the stance sole does not move, so with the COM and sole Jacobians
  :math:`J_c, J_S` (``mj_jacSubtreeCom``, ``mj_jacSite``) and
  :math:`\dot q = (v_b, \omega_b, \dot q_j)`, :math:`\dot c = (J_c - J_S)\,\dot q`; the
  unknown base velocity :math:`v_b` cancels (both Jacobians have the identity in its columns)
  and :math:`\omega_b` is the gyro reading. Double support: mean over both feet.

Outputs (DESIGN.md names): ``com_x/y`` = estimate + ``com_bias``, ``com_vx/vy``, ``zmp_x/y``
(measured), ``cp_x/y`` = com + com_v / ω with ω = sqrt(g / ``com_height``), ``fallen``.
Like in :class:`~cpmodel.plant.LipPlant`, ``com_bias`` is a pure output error: the
whole-body layer uses the unbiased estimate.

Whole-body layer (paper Fig. 10, after the CP controller), every control period
--------------------------------------------------------------------------------
1. Position-based ZMP controller (:class:`~cpmodel.biped_zmp.ZmpController`): from the
   commanded ZMP :math:`p_p`, the measured COM :math:`c_m` and the measured ZMP :math:`p_m`,

   .. math::

       \ddot x_d = \omega^2 (c_m - p_p) + k_z\,\omega^2 (\bar p_m - p_p)

   integrated to the desired COM :math:`(x_d, \dot x_d)`; :math:`k_z` = ``zmp_feedback``
   (default 3), :math:`\bar p_m` the measured ZMP low-passed with 5 ms.
2. Inverse kinematics (:class:`~cpmodel.biped_ik.WholeBodyIK`): COM at
   :math:`(x_d, z_c)`, soles at the planned ``foot_*`` positions (flat, zero yaw), torso
   upright; one Newton step per period, warm-started (the targets move < 1 mm per period).
   :math:`z_c` is ``com_height`` plus the static correction found at initialisation (servo
   deflection), so that the *estimated* COM height is ``com_height``.
3. Servo set points (above); physics steps with ``push_force_x/y`` applied at the torso COM
   (MuJoCo ``xfrc_applied``), all inputs held over the period.

Foot inputs ``foot_left_x/y/z``, ``foot_right_x/y/z``: the planned **sole centre** (the point
of the sole under the ankle) in the world frame; standing, it lies on the ground,
:math:`z = 0`. The swing trajectory is the controller's (the gait plan's quintic blend with
lift :math:`h\,64 s^3 (1-s)^3`, ``swing_height`` :math:`h` = 0.05 m by default); the plant
tracks it open loop, like the DLR Biped. ``support`` only selects the feet the estimator
anchors to.

Rates
-----
Physics step 0.5 ms (``physics_timestep``; 1 ms also walks, slightly less accurately),
control period 1 ms (``control_period``: ZMP controller, IK, servo set points, sensor
samples); a communication step ``h`` of :meth:`BipedPlant.step` may be any multiple of the
control period.

Initial state
-------------
Standing at rest, soles centred at :math:`(0, \pm` ``stance_width``/2, 0), the estimated COM
at :math:`(0, 0,` ``com_height``), velocity zero: the IK pose is released on the ground, the
servos settle for ``settle_time``, the IK COM target is corrected by the remaining error
(servo deflection under gravity), three times, then settled once more; the simulation time
restarts at 0.

Falls: ``fallen`` latches when the torso tilt exceeds ``fall_tilt`` (default 30°) or the true
COM drops below ``fall_height_ratio`` × ``com_height`` (default 0.5); the servo set points are
then frozen and the simulation goes on without NaN. A numerically unstable physics step
(MuJoCo's bad-acceleration warning, non-finite state) raises :class:`SimulationError`.

State (:meth:`BipedPlant.get_state`): MuJoCo's full integration state (``mjSTATE_INTEGRATION``:
time, qpos, qvel, act, warm start, ctrl, applied forces, ...), the IK warm start, the ZMP
controller state, the current and previous IK joint angles, the last sensor sample and
estimate, the COM-height correction and the fall flag: restoring it continues bitwise
identically.
"""

from __future__ import annotations

import importlib.resources
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Literal

import mujoco
import numpy as np

from cpmodel._validation import (
    check_finite,
    check_in_range,
    check_nonnegative,
    check_positive,
    check_positive_int,
)
from cpmodel.biped_ik import WholeBodyIK
from cpmodel.biped_zmp import ZmpController, ZmpControllerGains, combine_cops, foot_cop
from cpmodel.controllers import CapturePointController, PreviewController
from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError, SimulationError
from cpmodel.gait import GaitPlan, Support
from cpmodel.simulation import PushProfile, SimulationResult, _columns

__all__ = [
    "BIPED_INPUT_NAMES",
    "BIPED_OUTPUT_NAMES",
    "MODEL_FOOT_LENGTH",
    "MODEL_FOOT_WIDTH",
    "BipedInputs",
    "BipedOutputs",
    "BipedParameters",
    "BipedPlant",
    "BipedTruth",
    "ZmpLagFit",
    "biped_xml",
    "find_max_push",
    "identify_zmp_lag",
    "landing_errors",
    "load_biped_model",
    "simulate_biped",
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

_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
_MAX_PUSH = 1e4  # [N] per axis


def biped_xml() -> str:
    """The MJCF text of the reference biped (package data ``cpmodel/data/biped.xml``)."""
    return importlib.resources.files("cpmodel").joinpath("data", "biped.xml").read_text()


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
    stance_width: float = 0.20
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
        return math.sqrt(self.gravity / self.com_height)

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


# ------------------------------------------------------------------------------ estimator
class _Estimator:
    """COM position/velocity and ZMP from IMU, encoders and FT sensors (module docstring)."""

    def __init__(self, model: mujoco.MjModel, params: BipedParameters) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.params = params
        self.torso = model.body("torso").id
        self.soles = (model.site("l_sole").id, model.site("r_sole").id)
        self.fts = (model.site("l_ft").id, model.site("r_ft").id)
        foot = model.body("l_foot").id
        self.foot_mass = float(model.body_mass[foot])
        self.foot_com = tuple(float(x) for x in model.body_ipos[foot])  # foot (= sensor) frame
        self.jac_com = np.zeros((3, model.nv))
        self.jac_sole = np.zeros((3, model.nv))
        self.jac_sole2 = np.zeros((3, model.nv))
        self.qvel = np.zeros(model.nv)
        self.out = np.zeros(10)  # com (3), com_vel (3), zmp (2), fz_left, fz_right

    def measure(
        self,
        wrenches: np.ndarray,
        imu_quat: np.ndarray,
        imu_gyro: np.ndarray,
        joint_pos: np.ndarray,
        joint_vel: np.ndarray,
        support: int,
        anchors: tuple[np.ndarray, np.ndarray],
    ) -> np.ndarray:
        """Return ``[com (3), com_vel (3), zmp (2), fz_left, fz_right]`` (a view, reused).

        ``wrenches`` is ``[f_L, tau_L, f_R, tau_R]`` (12,) of the FT sensors.
        """
        m, d, p = self.model, self.data, self.params
        d.qpos[0:3] = 0.0
        d.qpos[3:7] = imu_quat
        d.qpos[7:] = joint_pos
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        self.qvel[3:6] = imu_gyro
        self.qvel[6:] = joint_vel
        mujoco.mj_jacSubtreeCom(m, d, self.jac_com, self.torso)
        c_kin = d.subtree_com[self.torso]
        v_com = self.jac_com @ self.qvel
        xpos = d.site_xpos
        jac = self.jac_sole
        if support == Support.DOUBLE:
            shift = 0.5 * (anchors[0] + anchors[1] - xpos[self.soles[0]] - xpos[self.soles[1]])
            mujoco.mj_jacSite(m, d, jac, None, self.soles[0])
            mujoco.mj_jacSite(m, d, self.jac_sole2, None, self.soles[1])
            jac += self.jac_sole2
            jac *= 0.5
        else:
            i = 0 if support == Support.LEFT else 1
            shift = anchors[i] - xpos[self.soles[i]]
            mujoco.mj_jacSite(m, d, jac, None, self.soles[i])
        o = self.out
        o[0:3] = c_kin + shift
        o[3:6] = v_com - jac @ self.qvel
        # ZMP: the feet poses follow from the same kinematics and anchoring
        cops, fzs = [], []
        for i in (0, 1):
            cop, fz = foot_cop(
                wrenches[6 * i : 6 * i + 3],
                wrenches[6 * i + 3 : 6 * i + 6],
                d.site_xmat[self.fts[i]],
                xpos[self.fts[i]] + shift,
                sensor_height=SENSOR_HEIGHT,
                foot_mass=self.foot_mass,
                foot_com=self.foot_com,
                gravity=p.gravity,
            )
            cops.append(cop)
            fzs.append(fz)
        zmp, _valid = combine_cops((cops[0], cops[1]), (fzs[0], fzs[1]), p.min_normal_force)
        o[6:8], o[8], o[9] = zmp, fzs[0], fzs[1]
        return o


# ------------------------------------------------------------------------------ the plant
class BipedPlant:
    """The MuJoCo biped with sensors, estimator and whole-body layer (module docstring).

    Parameters
    ----------
    params : BipedParameters, optional
        Read once at construction (defaults: DESIGN.md).

    Notes
    -----
    The FMU wrapper maps: parameters -> :class:`BipedParameters` at the end of
    initialization; ``doStep(t, h)`` -> :meth:`step`; outputs -> :meth:`outputs`
    (``as_dict()`` has the DESIGN names); FMU state -> :meth:`get_state`/:meth:`set_state`;
    reset -> :meth:`reset`.
    """

    def __init__(self, params: BipedParameters | None = None) -> None:
        self.params = p = params if params is not None else BipedParameters()
        self.model = m = load_biped_model(gravity=p.gravity, physics_timestep=p.physics_timestep)
        self.data = mujoco.MjData(m)
        self._scratch = mujoco.MjData(m)
        self.omega = p.omega
        self._bias = np.asarray(p.com_bias, dtype=float)
        self._torso = m.body("torso").id
        self._soles = (m.site("l_sole").id, m.site("r_sole").id)
        self._floor = m.geom("floor").id
        self._kv_over_kp = m.actuator_biasprm[:, 2] / m.actuator_biasprm[:, 1]  # kv/kp (both <0)
        self._substeps = p.substeps
        self._estimator = _Estimator(m, p)
        self._ik = WholeBodyIK(m)
        self._zmp_ctrl = ZmpController(
            self.omega, p.control_period, ZmpControllerGains(p.zmp_feedback, p.zmp_filter_time)
        )
        self._mj_state_size = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION)
        self._q_des = np.zeros(m.nu)
        self._q_des_prev = np.zeros(m.nu)
        self._ff_prev = np.zeros(m.nu)  # velocity feedforward (kv/kp) qdot_d of the last period
        self._meas = np.zeros(10)
        self._wrench = np.zeros(12)
        adr = [int(m.sensor_adr[m.sensor(name).id]) for name in
               ("l_ft_force", "l_ft_torque", "r_ft_force", "r_ft_torque")]  # fmt: skip
        self._wrench_index = np.concatenate([np.arange(a, a + 3) for a in adr])
        self._fallen = False
        self._bad_qacc = 0
        half = 0.5 * p.stance_width
        self._anchors0 = (np.array([0.0, half, 0.0]), np.array([0.0, -half, 0.0]))
        self._settle()
        self._initial_state = self.get_state()

    # ------------------------------------------------------------------ construction
    def _initial_pose(self) -> np.ndarray:
        """IK pose standing at rest (cold start from a bent-knee guess)."""
        m, ik = self.model, self._ik
        q = m.qpos0.copy()
        q[2] = self.params.com_height + 0.05
        for side in (0, 6):
            q[7 + side + 2], q[7 + side + 3], q[7 + side + 4] = -0.5, 1.0, -0.5
        ik.set_qpos(q)
        target = np.array([0.0, 0.0, self.params.com_height])
        res = ik.solve(target, *self._anchors0, max_iterations=50, tolerance=1e-12)
        if not res.residual < 1e-9:
            raise SimulationError(f"initial pose IK did not converge (residual {res.residual:g})")
        return res.qpos

    def _settle(self) -> None:
        p, m, d = self.params, self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self._initial_pose()
        d.ctrl[:] = d.qpos[7:]
        self._q_des[:] = d.ctrl
        self._q_des_prev[:] = d.ctrl
        self._ff_prev[:] = 0.0
        target = np.array([0.0, 0.0, p.com_height])
        ik_target = target.copy()
        n = max(1, round(p.settle_time / p.control_period))
        no_push = np.zeros(2)
        for rnd in range(4):
            for _ in range(n):
                self._physics_period(no_push)
            self._check_physics()
            self._measure(Support.DOUBLE, self._anchors0)
            if rnd == 3:
                break
            ik_target += target - self._meas[0:3]
            res = self._ik.solve(ik_target, *self._anchors0, max_iterations=20,
                                 tolerance=1e-12)  # fmt: skip
            self._q_des[:] = res.qpos[7:]
            self._q_des_prev[:] = res.qpos[7:]
        d.time = 0.0
        self._com_z = float(ik_target[2])
        self._zmp_ctrl.reset(ik_target[:2], self._meas[6:8])
        self._fallen = False

    # ------------------------------------------------------------------ measurement
    def _physics_period(self, push: np.ndarray) -> None:
        """One control period of physics: set points interpolated linearly at the physics
        rate from the previous to the new IK solution (first-order hold), the velocity
        feedforward ``(kv/kp) qdot_d`` likewise from the previous to the new difference
        quotient (else each change of qdot_d is a torque step of kv * delta qdot_d), push force
        held, FT wrenches averaged over the substeps."""
        m, d = self.model, self.data
        n = self._substeps
        q0, q1 = self._q_des_prev, self._q_des
        ff0 = self._ff_prev
        ff1 = self._kv_over_kp * (q1 - q0) / self.params.control_period
        d.xfrc_applied[self._torso, 0:2] = push[0:2]
        acc = self._wrench
        acc[:] = 0.0
        sd = d.sensordata
        for j in range(n):
            s = (j + 1) / n
            d.ctrl[:] = q0 + s * (q1 - q0) + ff0 + s * (ff1 - ff0)
            mujoco.mj_step(m, d)
            acc += sd[self._wrench_index]
        acc /= n
        ff0[:] = ff1
        # kinematics of the current state (sensors read now; also for truth() and falls)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)

    def _measure(self, support: int, anchors: tuple[np.ndarray, np.ndarray]) -> None:
        """Sample the sensors: FT wrenches (period average), IMU (torso orientation and
        body-frame angular rate), encoders; update the estimate ``_meas``."""
        d = self.data
        self._meas[:] = self._estimator.measure(
            self._wrench, d.qpos[3:7], d.qvel[3:6], d.qpos[7:], d.qvel[6:], support, anchors
        )

    def _check_physics(self) -> None:
        d = self.data
        n_bad = d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
        if n_bad != self._bad_qacc or not math.isfinite(float(d.qpos.sum())):
            self._bad_qacc = n_bad
            raise SimulationError(
                f"the MuJoCo simulation became unstable at t = {d.time:.6g} s "
                "(bad acceleration or non-finite state)"
            )

    def _check_fall(self) -> None:
        d, p = self.data, self.params
        tilt = math.acos(min(1.0, max(-1.0, float(d.xmat[self._torso][8]))))
        height = float(d.subtree_com[self._torso][2])
        if tilt > p.fall_tilt or height < p.fall_height_ratio * p.com_height:
            self._fallen = True

    # ------------------------------------------------------------------ public API
    @property
    def time(self) -> float:
        """Simulation time [s] (0 after construction / reset)."""
        return float(self.data.time)

    @property
    def fallen(self) -> bool:
        """Latched fall flag (the ``fallen`` output)."""
        return self._fallen

    def outputs(self) -> BipedOutputs:
        """Measured outputs at the current time (from the last sensor sample)."""
        com = self._meas[0:2] + self._bias
        vel = self._meas[3:5].copy()
        return BipedOutputs(
            com=com, com_vel=vel, zmp=self._meas[6:8].copy(), cp=com + vel / self.omega,
            fallen=self._fallen,
        )  # fmt: skip

    def estimate(self) -> dict[str, np.ndarray]:
        """Full last estimate (no bias): ``com`` (3,), ``com_vel`` (3,), ``zmp`` (2,),
        ``normal_force`` (2,) (left, right) [SI]."""
        s = self._meas
        return {"com": s[0:3].copy(), "com_vel": s[3:6].copy(), "zmp": s[6:8].copy(),
                "normal_force": s[8:10].copy()}  # fmt: skip

    def truth(self) -> BipedTruth:
        """Simulator ground truth at the current time (for tests and metrics only).

        Contact forces are those of a forward-dynamics evaluation of the current state with
        the last servo set points, on a scratch copy (the simulation is not touched).
        """
        m = self.model
        d = self._scratch
        mj = np.empty(self._mj_state_size)
        mujoco.mj_getState(m, self.data, mj, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_setState(m, d, mj, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(m, d)
        jac = np.zeros((3, m.nv))
        mujoco.mj_jacSubtreeCom(m, d, jac, self._torso)
        f = np.zeros(6)
        total, moment = np.zeros(3), np.zeros(3)
        for i in range(d.ncon):
            c = d.contact[i]
            if self._floor not in (c.geom1, c.geom2):
                continue
            mujoco.mj_contactForce(m, d, i, f)
            force = c.frame.reshape(3, 3).T @ f[:3]
            if c.geom1 != self._floor:  # force on geom2; make it the floor's push on the foot
                force = -force
            total += force
            moment += np.cross(c.pos, force)
        cop = (np.array([-moment[1] / total[2], moment[0] / total[2]]) if total[2] > 1e-9
               else np.full(2, np.nan))  # fmt: skip
        return BipedTruth(
            com=d.subtree_com[self._torso].copy(),
            com_vel=jac @ d.qvel,
            torso_tilt=math.acos(min(1.0, max(-1.0, float(d.xmat[self._torso][8])))),
            sole_left=d.site_xpos[self._soles[0]].copy(),
            sole_right=d.site_xpos[self._soles[1]].copy(),
            cop=cop,
            normal_force=float(total[2]),
        )

    def _check_inputs(self, h: float, u: np.ndarray) -> int:
        ts = self.params.control_period
        allowed = f"a positive multiple of control_period = {ts:g} s"
        try:
            hv = float(h)
        except (TypeError, ValueError):
            raise InvalidParameterError("h", h, allowed) from None
        if isinstance(h, bool) or not (math.isfinite(hv) and hv > 0.0):
            raise InvalidParameterError("h", h, allowed)
        n = round(hv / ts)
        if n < 1 or abs(hv - n * ts) > 1e-9 * max(1.0, hv):
            raise InvalidParameterError("h", h, allowed)
        if u.shape != (len(BIPED_INPUT_NAMES),):
            raise InvalidParameterError("inputs", u, f"{len(BIPED_INPUT_NAMES)} values")
        if not np.all(np.isfinite(u)):
            bad = [BIPED_INPUT_NAMES[i] for i in np.flatnonzero(~np.isfinite(u))]
            raise InvalidParameterError(
                bad[0], float(u[BIPED_INPUT_NAMES.index(bad[0])]), "a finite real number",
                f"non-finite plant input(s) {bad} at t = {self.time:.6g} s",
            )
        if u[8] not in (0.0, 1.0, 2.0):
            raise InvalidParameterError("support", u[8], "0 (double), 1 (left) or 2 (right)")
        if abs(u[9]) > _MAX_PUSH or abs(u[10]) > _MAX_PUSH:
            raise InvalidParameterError(
                "push_force", u[9:11].tolist(), f"|F| <= {_MAX_PUSH:g} N per axis"
            )
        return n

    def step(self, h: float, inputs: BipedInputs | Mapping[str, float]) -> BipedOutputs:
        """Advance by ``h`` [s] (a multiple of ``control_period``) with the inputs held.

        Per control period: ZMP controller and IK from the last measurement and the inputs,
        servo set points, physics substeps with the push, then a new sensor sample.

        Raises
        ------
        InvalidParameterError
            On a non-finite or out-of-range input (named) or a bad ``h``.
        SimulationError
            If the physics becomes numerically unstable.
        """
        if not isinstance(inputs, BipedInputs):
            inputs = BipedInputs.from_mapping(inputs)
        u = inputs.to_array()
        n = self._check_inputs(h, u)
        self.step_array(n, u)
        return self.outputs()

    def step_array(self, n_periods: int, u: np.ndarray) -> None:
        """:meth:`step` over ``n_periods`` control periods from a validated input array
        (:data:`BIPED_INPUT_NAMES` order); the in-process hot path."""
        p = self.params
        zmp_cmd = u[0:2]
        anchors = (u[2:5], u[5:8])
        support = int(u[8])
        target = np.empty(3)
        target[2] = self._com_z
        for _ in range(n_periods):
            self._q_des_prev[:] = self._q_des
            if not self._fallen:
                x_d, _v_d = self._zmp_ctrl.update(zmp_cmd, self._meas[0:2], self._meas[6:8])
                target[0:2] = x_d
                self._q_des[:] = self._ik.track(target, anchors[0], anchors[1],
                                                p.ik_iterations)  # fmt: skip
            self._physics_period(u[9:11])
            self._check_physics()
            self._measure(support, anchors)
            if not self._fallen:
                self._check_fall()

    # ------------------------------------------------------------------ state
    @property
    def state_size(self) -> int:
        """Length of :meth:`get_state`."""
        m = self.model
        return self._mj_state_size + m.nq + ZmpController.STATE_SIZE + 3 * m.nu + 12 + 10 + 2

    def get_state(self) -> np.ndarray:
        """The full plant state as a flat float64 array (see module docstring)."""
        m, d = self.model, self.data
        mj = np.empty(self._mj_state_size)
        mujoco.mj_getState(m, d, mj, mujoco.mjtState.mjSTATE_INTEGRATION)
        return np.concatenate([
            mj, self._ik.data.qpos, self._zmp_ctrl.get_state(), self._q_des, self._q_des_prev,
            self._ff_prev, self._wrench, self._meas, [self._com_z, 1.0 if self._fallen else 0.0],
        ])  # fmt: skip

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state` (of a plant with the same parameters)."""
        s = np.asarray(state, dtype=float)
        if s.shape != (self.state_size,) or not np.all(np.isfinite(s)):
            raise InvalidParameterError(
                "state", s.shape, f"a finite array of shape ({self.state_size},)"
            )
        m, d = self.model, self.data
        k = self._mj_state_size
        mujoco.mj_setState(m, d, s[:k], mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_kinematics(m, d)  # derived quantities for truth() and the fall check
        mujoco.mj_comPos(m, d)
        self._ik.data.qpos[:] = s[k : k + m.nq]
        k += m.nq
        self._zmp_ctrl.set_state(s[k : k + ZmpController.STATE_SIZE])
        k += ZmpController.STATE_SIZE
        self._q_des[:] = s[k : k + m.nu]
        k += m.nu
        self._q_des_prev[:] = s[k : k + m.nu]
        k += m.nu
        self._ff_prev[:] = s[k : k + m.nu]
        k += m.nu
        self._wrench[:] = s[k : k + 12]
        k += 12
        self._meas[:] = s[k : k + 10]
        self._com_z = float(s[k + 10])
        self._fallen = bool(s[k + 11] > 0.5)
        self._bad_qacc = int(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)

    def reset(self) -> None:
        """Back to the settled initial standing state at t = 0."""
        self.set_state(self._initial_state)


# ------------------------------------------------------------------------------ simulation
ControllerName = Literal["cpt", "cps", "preview"]


def _make_controller(
    plan: GaitPlan, controller: str
) -> CapturePointController | PreviewController:
    name = controller.lower() if isinstance(controller, str) else ""
    if name == "cpt":
        return CapturePointController(plan, ControlMode.CPT)
    if name == "cps":
        return CapturePointController(plan, ControlMode.CPS)
    if name == "preview":
        return PreviewController(plan)
    raise InvalidParameterError("controller", controller, "'cpt', 'cps' or 'preview'")


def simulate_biped(
    plan: GaitPlan,
    controller: ControllerName = "cpt",
    *,
    params: BipedParameters | None = None,
    push: PushProfile | None = None,
    extra_time: float = 0.0,
    stop_on_fall: bool = True,
    record_qpos: bool = True,
) -> SimulationResult:
    """Closed loop of a step-wise controller and :class:`BipedPlant`, in process.

    Per 1 ms macro step (DESIGN.md order): read the plant outputs, ``controller.step``, plant
    step with the commands (and the push) held. Columns: the DESIGN.md schema of
    :mod:`cpmodel.simulation` (built by its ``_columns``), plus ``projection_case``,
    ``push_force_x/y``, ``walking_done``, ``fallen``, the true COM ``com_true_x/y/z``, the
    true torso tilt ``torso_tilt`` [rad] and the true sole centres
    ``sole_left_x/y/z``, ``sole_right_x/y/z``.

    Parameters
    ----------
    plan : GaitPlan
    controller : {"cpt", "cps", "preview"}
    params : BipedParameters, optional
        Default :meth:`BipedParameters.for_plan`.
    push : PushProfile, optional
        Force on the torso.
    extra_time : float
        Simulate this long past the plan's end [s].
    stop_on_fall : bool
        End the run 0.5 s after a fall (the remaining rows are cut).
    record_qpos : bool
        Keep the MuJoCo ``qpos`` of every row in ``meta["qpos"]`` (for rendering).

    Returns
    -------
    SimulationResult
        ``controller`` is ``"CPT"``, ``"CPS"`` or ``"PREVIEW"``; ``meta`` holds ``plant``
        (the parameters), ``fallen``, ``fall_time``, ``qpos``, ``wall_time`` [s] and
        ``real_time_factor`` (simulated / wall time).
    """
    ctrl = _make_controller(plan, controller)
    pp = params if params is not None else BipedParameters.for_plan(plan)
    if abs(pp.com_height - plan.params.com_height) > 1e-12:
        raise InvalidParameterError(
            "params.com_height", pp.com_height, f"equal to the plan's {plan.params.com_height} m"
        )
    check_nonnegative(extra_time, "extra_time", "s")
    plant = BipedPlant(pp)
    ts = pp.control_period
    t = plan.time_grid(ts, extra_time)
    n = len(t)
    forces = push.sample(t) if push is not None else np.zeros((n, 2))
    rec = np.zeros((n, 12))  # com, vel, zmp, cp, zmp_des, zmp_cmd
    cpd, cpr = np.zeros((n, 2)), np.zeros((n, 2))
    dts = np.zeros(n)
    case = np.zeros(n, dtype=int)
    extra = np.zeros((n, 11))  # fallen, com_true (3), tilt, sole_left (3), sole_right (3)
    qpos = np.zeros((n, plant.model.nq)) if record_qpos else None
    d = plant.data
    u = np.zeros(len(BIPED_INPUT_NAMES))
    fall_row = None
    last = n
    wall = time.perf_counter()
    for k in range(n):
        y = plant.outputs()
        o = ctrl.step(float(t[k]), y.com, y.com_vel)
        rec[k, 0:2], rec[k, 2:4], rec[k, 4:6], rec[k, 6:8] = y.com, y.com_vel, y.zmp, o.cp
        rec[k, 8:10], rec[k, 10:12] = o.zmp_des, o.zmp_cmd
        cpd[k], cpr[k], dts[k], case[k] = o.cp_des, o.cp_ref, o.dT_now, o.projection_case
        extra[k, 0] = y.fallen
        extra[k, 1:4] = d.subtree_com[plant._torso]
        extra[k, 4] = math.acos(min(1.0, max(-1.0, float(d.xmat[plant._torso][8]))))
        extra[k, 5:8] = d.site_xpos[plant._soles[0]]
        extra[k, 8:11] = d.site_xpos[plant._soles[1]]
        if qpos is not None:
            qpos[k] = d.qpos
        if y.fallen and fall_row is None:
            fall_row = k
        if stop_on_fall and fall_row is not None and k - fall_row >= round(0.5 / ts):
            last = k + 1
            break
        u[0:2], u[2:5], u[5:8] = o.zmp_cmd, o.foot_left, o.foot_right
        u[8] = o.support
        u[9:11] = forces[k]
        if not np.all(np.isfinite(u)):
            raise SimulationError(f"the controller produced non-finite commands at t = {t[k]:g}")
        plant.step_array(1, u)
    wall = time.perf_counter() - wall
    sl = slice(0, last)
    t, rec, forces = t[sl], rec[sl], forces[sl]
    samples = plan.sample(t)
    cols = _columns(t, rec[:, 0:2].T, rec[:, 2:4].T, rec[:, 4:6].T, rec[:, 6:8].T,
                    rec[:, 8:10].T, rec[:, 10:12].T, cpd[sl], cpr[sl], dts[sl], samples,
                    forces)  # fmt: skip
    cols["projection_case"] = case[sl]
    ex = extra[sl]
    cols["fallen"] = ex[:, 0].astype(int)
    for i, ax in enumerate("xyz"):
        cols[f"com_true_{ax}"] = ex[:, 1 + i].copy()
        cols[f"sole_left_{ax}"] = ex[:, 5 + i].copy()
        cols[f"sole_right_{ax}"] = ex[:, 8 + i].copy()
    cols["torso_tilt"] = ex[:, 4].copy()
    name = {"cpt": "CPT", "cps": "CPS", "preview": "PREVIEW"}[controller.lower()]
    return SimulationResult(
        controller=name, columns=cols, plan=plan, Ts=ts,
        meta={"evaluator": "biped", "plant": pp, "fallen": fall_row is not None,
              "fall_time": None if fall_row is None else float(t[fall_row]),
              "qpos": None if qpos is None else qpos[sl], "wall_time": wall,
              "real_time_factor": float(t[-1]) / wall if wall > 0 else float("inf")},
    )  # fmt: skip


def landing_errors(result: SimulationResult) -> np.ndarray:
    """Horizontal distance of every landed foot from its planned foothold [m].

    For each step of the plan the true sole centre of the landed foot is taken at the middle
    of the following phase (the foot is then loaded), compared with the plan's foothold.
    """
    plan = result.plan
    t = result.time
    out = []
    for i, ph in enumerate(plan.phases[1:-1], start=1):
        nxt = plan.phases[i + 1]
        k = int(np.searchsorted(t, nxt.t_start + 0.5 * nxt.duration - 1e-9))
        if k >= len(t):
            break
        for side in ("left", "right"):
            start, end = getattr(ph, f"foot_{side}_start"), getattr(ph, f"foot_{side}_end")
            if np.allclose(start, end):
                continue
            true = np.array([result[f"sole_{side}_x"][k], result[f"sole_{side}_y"][k]])
            out.append(float(np.linalg.norm(true - end)))
    return np.array(out)


@dataclass(frozen=True)
class ZmpLagFit:
    """First-order fit :math:`T\\dot p = p_{cmd} - p` (eq. 24) of a run's ZMP.

    ``T`` is fitted on both axes jointly, ``T_x``/``T_y`` per axis [s]; ``r_squared`` is the
    coefficient of determination of the simulated first-order response against the measured
    ZMP (both axes pooled), ``rms_residual`` [m] its RMS error, ``n_samples`` per axis.
    """

    T: float
    T_x: float
    T_y: float
    r_squared: float
    rms_residual: float
    n_samples: int


def _lag_response(cmd: np.ndarray, p0: float, T: float, Ts: float) -> np.ndarray:
    """ZOH response of eq. (24): ``p[k+1] = a p[k] + (1 - a) cmd[k]``, ``p[0] = p0``."""
    from scipy.signal import lfilter

    if T <= 0.0:
        out = np.empty_like(cmd)
        out[0] = p0
        out[1:] = cmd[:-1]
        return out
    a = math.exp(-Ts / T)
    return p0 + lfilter([0.0, 1.0 - a], [1.0, -a], cmd - p0)


def identify_zmp_lag(
    result: SimulationResult, *, t_min: float = 0.0, t_max: float | None = None,
    max_lag: float = 0.5,
) -> ZmpLagFit:  # fmt: skip
    """Identify the ZMP lag :math:`T` of eq. (24) from a run: commanded -> measured ZMP.

    Output-error fit: the first-order ZOH model :math:`p_{k+1} = a p_k + (1 - a) p_{cmd,k}`,
    :math:`a = e^{-T_s/T}`, started at the measured :math:`p` at ``t_min``, is simulated
    from the recorded command and :math:`T \\in [0, \\text{max\\_lag}]` minimises the
    sum of squared errors to the measured ZMP over ``[t_min, t_max]`` (bounded scalar search).
    """
    from scipy.optimize import minimize_scalar

    t = result.time
    hi = t[-1] if t_max is None else t_max
    sel = (t >= t_min) & (t <= hi)
    if int(np.sum(sel)) < 10:
        raise InvalidParameterError("t_min/t_max", (t_min, t_max), "a window of >= 10 samples")
    ts = result.Ts
    data = [(result[f"zmp_cmd_{ax}"][sel], result[f"zmp_{ax}"][sel]) for ax in "xy"]

    def sse(T: float, axes: list[tuple[np.ndarray, np.ndarray]]) -> float:
        return float(sum(np.sum((_lag_response(c, p[0], T, ts) - p) ** 2) for c, p in axes))

    def fit(axes: list[tuple[np.ndarray, np.ndarray]]) -> float:
        r = minimize_scalar(lambda T: sse(T, axes), bounds=(0.0, max_lag), method="bounded",
                            options={"xatol": 1e-5})  # fmt: skip
        return float(r.x)

    T = fit(data)
    ss_res = sse(T, data)
    ss_tot = float(sum(np.sum((p - p.mean()) ** 2) for _c, p in data))
    n = len(data[0][1])
    return ZmpLagFit(
        T=T, T_x=fit(data[:1]), T_y=fit(data[1:]),
        r_squared=1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan"),
        rms_residual=math.sqrt(ss_res / (2 * n)), n_samples=n,
    )  # fmt: skip


def find_max_push(
    plan: GaitPlan,
    controller: ControllerName = "cpt",
    *,
    direction: Literal["x", "y"] = "x",
    t_start: float | None = None,
    duration: float = 0.1,
    low: float = 0.0,
    high: float = 400.0,
    tolerance: float = 5.0,
    params: BipedParameters | None = None,
) -> tuple[float, list[tuple[float, bool]]]:
    """Largest push force [N] over ``duration`` the walking robot survives (bisection).

    The push acts at the torso COM in +x (forward) or +y (to the left) during single support,
    by default from the middle of the second step (``t_start``). Survival: the whole plan
    (plus 1 s) without ``fallen``. Returns ``(force, trials)`` with ``trials`` the
    ``(force, survived)`` pairs tried; the force impulse is ``force * duration`` [N s].
    """
    if direction not in ("x", "y"):
        raise InvalidParameterError("direction", direction, "'x' or 'y'")
    check_positive(duration, "duration", "s")
    check_positive(tolerance, "tolerance", "N")
    if t_start is None:
        ph = plan.phases[min(2, plan.n_phases - 1)]
        t_start = ph.t_start + 0.5 * ph.duration - 0.5 * duration
    trials: list[tuple[float, bool]] = []

    def survives(force: float) -> bool:
        f = (force, 0.0) if direction == "x" else (0.0, force)
        res = simulate_biped(plan, controller, params=params, extra_time=1.0,
                             push=PushProfile(f, t_start, duration), record_qpos=False)
        ok = not res.meta["fallen"]
        trials.append((force, ok))
        return ok

    lo, hi = float(low), float(high)
    if not survives(lo):
        return lo, trials
    if survives(hi):
        return hi, trials
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        if survives(mid):
            lo = mid
        else:
            hi = mid
    return lo, trials
