r"""The multibody biped plant (MuJoCo), FMI-free: physics, sensors and whole-body layer.

Model and parameters: :mod:`cpmodel.biped.model`; estimator: :mod:`cpmodel.biped.estimator`.

Whole-body layer (paper Fig. 10, after the CP controller), every control period
--------------------------------------------------------------------------------
1. Position-based ZMP controller (:class:`~cpmodel.biped.zmp.ZmpController`): from the
   commanded ZMP :math:`p_p`, the measured COM :math:`c_m` and the measured ZMP :math:`p_m`,

   .. math::

       \ddot x_d = \omega^2 (c_m - p_p) + k_z\,\omega^2 (\bar p_m - p_p)

   integrated to the desired COM :math:`(x_d, \dot x_d)`; :math:`k_z` = ``zmp_feedback``
   (default 3), :math:`\bar p_m` the measured ZMP low-passed with 5 ms.
2. Inverse kinematics (:class:`~cpmodel.biped.ik.WholeBodyIK`): COM at
   :math:`(x_d, z_c)`, soles at the planned ``foot_*`` positions, flat, at the planned yaws
   ``foot_left_yaw``/``foot_right_yaw``, torso upright at the feet's mean yaw
   (:func:`~cpmodel.biped.ik.torso_yaw`); one Newton step per period, warm-started (the
   targets move < 1 mm per period).
   :math:`z_c` is ``com_height`` plus the static correction found at initialisation (servo
   deflection), so that the *estimated* COM height is ``com_height``.
3. Servo set points (above); physics steps with ``push_force_x/y`` applied at the torso COM
   (MuJoCo ``xfrc_applied``), all inputs held over the period.

Foot inputs ``foot_left_x/y/z``, ``foot_right_x/y/z``: the planned **sole centre** (the point
of the sole under the ankle) in the world frame; standing, it lies on the ground,
:math:`z = 0`. The swing trajectory is the controller's (the gait plan's quintic blend with
lift :math:`h\,64 s^3 (1-s)^3`, ``swing_height`` :math:`h` = 0.05 m by default); the plant
tracks it open loop, like the DLR Biped. ``support`` only selects the feet the estimator
anchors to. ``foot_left_yaw``/``foot_right_yaw`` [rad] are the planned sole yaws (default 0);
the torso follows their mean (:func:`~cpmodel.biped.ik.torso_yaw`), so each hip yaw joint
turns by half their wrapped difference, within ±0.6 rad: feet at most ±1.2 rad apart
(:func:`~cpmodel.biped.model.step_limits`). A loaded sole does not turn on the floor
(friction); a turn is a sequence of steps that land the swing foot at its new yaw.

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

Stance hold (no controller)
---------------------------
Tracking a *fixed* commanded ZMP is an inverted pendulum: stepped with constant inputs, the
COM runs away like :math:`e^{\omega t}` and the robot falls within seconds. So the plant holds
its initial double-support stance by itself while no controller drives it: as long as the
controller inputs (``zmp_cmd``, ``foot_*``, ``support``; the pushes are disturbances, not
controller inputs) have held their start values :data:`~cpmodel.biped.model.BIPED_INPUT_START`
at every step since construction or reset, each period the plant commands its own ZMP by the
CP law (eq. 12) towards the stance midpoint :math:`\xi_s` (the midpoint of its initial soles),
from its own (unbiased) COM estimate,

.. math::

    p_p = \frac{\xi_s - e^{\omega\,dT}\,\xi_m}{1 - e^{\omega\,dT}}, \qquad
    \xi_m = c_m + \dot c_m / \omega \quad (7),

with :math:`dT` the CPT default ``dT`` of the parameter table
(:data:`STANCE_HOLD_DT`, 0.05 s, gain :math:`1/(1 - e^{-\omega dT})` = 6.2 at 0.80 m), and
keeps its soles at the initial stance in double support. On the LIP this is
:math:`\dot\xi = \omega(1 - K)(\xi - \xi_s)`, stable for every :math:`K > 1`. The first
step with any other controller input ends the stance hold for good (until :meth:`reset` or a
restored state that had it); from then on ``zmp_cmd`` and the feet are tracked as given, so a
controller-driven run is unchanged bit for bit (a controller's first command depends on the
measured COM and is in practice never the exact start vector). The choice needs no parameter: a
tool-chain user who steps the FMU with nothing connected sees it stand, and one who connects
a controller gets exactly what the controller commands. The flag is part of the state
(:meth:`BipedPlant.stance_hold`).

Touchdown: ``contact_left``/``contact_right`` (:attr:`BipedOutputs.contact_left`) come from the
FT sensors alone: a sole is in contact once its normal force (the period mean, the foot's
mass below the sensor compensated) exceeds ``contact_force`` (default 50 N, a tenth of the
robot's weight) and until it drops below half of it; a controller can compare them with its
planned support to see an early or a late touchdown.

Falls: ``fallen`` latches when the torso tilt exceeds ``fall_tilt`` (default 30°) or the true
COM drops below ``fall_height_ratio`` × ``com_height`` (default 0.5) (both independent of the
feet's and the torso's yaw; the measured ZMP and the ground truth use the soles' actual
frames, any yaw: :mod:`cpmodel.biped.soles`); the servo set points are
then frozen and the simulation goes on without NaN. A numerically unstable physics step
(MuJoCo's bad-acceleration warning, non-finite state) raises :class:`SimulationError`.

State (:meth:`BipedPlant.get_state`): MuJoCo's full integration state (``mjSTATE_INTEGRATION``:
time, qpos, qvel, act, warm start, ctrl, applied forces, ...), the IK warm start, the ZMP
controller state, the current and previous IK joint angles, the last sensor sample and
estimate, the COM-height correction, the fall flag, the stance-hold flag and the contact
flags: restoring it
continues bitwise identically.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import mujoco
import numpy as np

from cpmodel.biped.estimator import Estimator
from cpmodel.biped.ik import WholeBodyIK
from cpmodel.biped.model import (
    BIPED_INPUT_NAMES,
    BIPED_INPUT_START,
    MAX_PUSH_FORCE,
    BipedInputs,
    BipedOutputs,
    BipedParameters,
    BipedTruth,
    load_biped_model,
)
from cpmodel.biped.zmp import ZmpController, ZmpControllerGains
from cpmodel.cp_control import build_cp_control_law
from cpmodel.errors import InvalidParameterError, SimulationError
from cpmodel.fast import BufferedFunction
from cpmodel.gait import Support
from cpmodel.lip import build_capture_point
from cpmodel.parameters import parameter

__all__ = ["STANCE_HOLD_DT", "BipedPlant"]

#: :math:`dT` of the stance hold's CP law (eq. 12) [s]: the CPT default ``dT`` of the parameter
#: table (module docstring, "Stance hold").
STANCE_HOLD_DT: float = float(parameter("dT").default)
#: Controller inputs (all but the pushes) at their start values: the stance-hold condition.
#: The controller's inputs (all but the pushes) and their start values.
_CONTROLLER_INPUTS = np.array([i for i, n in enumerate(BIPED_INPUT_NAMES)
                               if not n.startswith("push_force")])  # fmt: skip
_CONTROLLER_START = np.array(BIPED_INPUT_START)[_CONTROLLER_INPUTS]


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
        # eq. (7), cpmodel.lip.build_capture_point, through a buffer (a plain Function call
        # per period would cost ~30 us)
        self._cp_fn = BufferedFunction(build_capture_point())
        self._cp_fn.inputs[2][0] = self.omega
        # stance hold: eq. (12) towards the stance midpoint, cpmodel.cp_control
        self._hold_fn = BufferedFunction(build_cp_control_law())
        self._hold_fn.inputs[2][0] = self.omega
        self._hold_fn.inputs[3][0] = STANCE_HOLD_DT
        self._hold = True
        self._bias = np.asarray(p.com_bias, dtype=float)
        self._torso = m.body("torso").id
        self._soles = (m.site("l_sole").id, m.site("r_sole").id)
        self._floor = m.geom("floor").id
        self._kv_over_kp = m.actuator_biasprm[:, 2] / m.actuator_biasprm[:, 1]  # kv/kp (both <0)
        self._substeps = p.substeps
        self._estimator = Estimator(m, p)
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
        self._contact = np.zeros(2, dtype=bool)  # touchdown from the FT sensors (left, right)
        self._bad_qacc = 0
        half = 0.5 * p.stance_width
        self._anchors0 = (np.array([0.0, half, 0.0]), np.array([0.0, -half, 0.0]))
        self._hold_fn.inputs[1][:] = 0.5 * (self._anchors0[0][:2] + self._anchors0[1][:2])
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
        self._hold = True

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
        # touchdown: on above contact_force, off below half of it
        fz, on = self._meas[8:10], self.params.contact_force
        c = self._contact
        c[:] = np.where(c, fz >= 0.5 * on, fz > on)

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
        tilt = self.torso_tilt()
        height = float(d.subtree_com[self._torso][2])
        if tilt > p.fall_tilt or height < p.fall_height_ratio * p.com_height:
            self._fallen = True

    # ------------------------------------------------------------------ public API
    @property
    def torso_body(self) -> int:
        """MuJoCo body id of the torso (its subtree COM is the whole robot's COM)."""
        return self._torso

    @property
    def sole_sites(self) -> tuple[int, int]:
        """MuJoCo site ids of the sole centres (left, right)."""
        return self._soles

    def torso_tilt(self, data: mujoco.MjData | None = None) -> float:
        """True angle of the torso z axis to the vertical [rad] (of ``data``, default the
        simulation's current kinematics)."""
        d = self.data if data is None else data
        return math.acos(min(1.0, max(-1.0, float(d.xmat[self._torso][8]))))

    @property
    def time(self) -> float:
        """Simulation time [s] (0 after construction / reset)."""
        return float(self.data.time)

    @property
    def fallen(self) -> bool:
        """Latched fall flag (the ``fallen`` output)."""
        return self._fallen

    @property
    def stance_hold(self) -> bool:
        """True while the plant holds its stance by itself: every step so far had the start
        controller inputs (module docstring, "Stance hold")."""
        return self._hold

    def _stance_zmp(self) -> np.ndarray:
        """Eq. (12) from the measured CP (eq. 7, unbiased estimate) to the stance midpoint."""
        f = self._hold_fn
        f.inputs[0][:] = self._capture_point(self._meas[0:2], self._meas[3:5])
        f.evaluate()
        return f.outputs[0]

    def _capture_point(self, com: np.ndarray, vel: np.ndarray) -> np.ndarray:
        f = self._cp_fn
        f.inputs[0][:] = com
        f.inputs[1][:] = vel
        f.evaluate()
        return f.outputs[0].copy()

    def outputs(self) -> BipedOutputs:
        """Measured outputs at the current time (from the last sensor sample)."""
        com = self._meas[0:2] + self._bias
        vel = self._meas[3:5].copy()
        return BipedOutputs(
            com=com, com_vel=vel, zmp=self._meas[6:8].copy(),
            cp=self._capture_point(com, vel),
            fallen=self._fallen,
            contact_left=bool(self._contact[0]), contact_right=bool(self._contact[1]),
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
            torso_tilt=self.torso_tilt(d),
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
        if abs(u[9]) > MAX_PUSH_FORCE or abs(u[10]) > MAX_PUSH_FORCE:
            raise InvalidParameterError(
                "push_force", u[9:11].tolist(), f"|F| <= {MAX_PUSH_FORCE:g} N per axis"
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
        hold = self._hold = self._hold and bool(
            np.array_equal(u[_CONTROLLER_INPUTS], _CONTROLLER_START)
        )
        zmp_cmd = u[0:2]
        anchors = (u[2:5], u[5:8])
        support = int(u[8])
        yaw_left, yaw_right = float(u[11]), float(u[12])
        if hold:  # no controller: the plant's own CP law, soles at the initial stance
            anchors = self._anchors0
            support = Support.DOUBLE
        target = np.empty(3)
        target[2] = self._com_z
        for _ in range(n_periods):
            self._q_des_prev[:] = self._q_des
            if not self._fallen:
                if hold:
                    zmp_cmd = self._stance_zmp()
                x_d, _v_d = self._zmp_ctrl.update(zmp_cmd, self._meas[0:2], self._meas[6:8])
                target[0:2] = x_d
                self._q_des[:] = self._ik.track(target, anchors[0], anchors[1], p.ik_iterations,
                                                yaw_left, yaw_right)  # fmt: skip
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
        return self._mj_state_size + m.nq + ZmpController.STATE_SIZE + 3 * m.nu + 12 + 10 + 5

    def get_state(self) -> np.ndarray:
        """The full plant state as a flat float64 array (see module docstring)."""
        m, d = self.model, self.data
        mj = np.empty(self._mj_state_size)
        mujoco.mj_getState(m, d, mj, mujoco.mjtState.mjSTATE_INTEGRATION)
        return np.concatenate([
            mj, self._ik.data.qpos, self._zmp_ctrl.get_state(), self._q_des, self._q_des_prev,
            self._ff_prev, self._wrench, self._meas,
            [self._com_z, 1.0 if self._fallen else 0.0, 1.0 if self._hold else 0.0],
            self._contact.astype(float),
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
        self._hold = bool(s[k + 12] > 0.5)
        self._contact[:] = s[k + 13 : k + 15] > 0.5
        self._bad_qacc = int(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)

    def reset(self) -> None:
        """Back to the settled initial standing state at t = 0."""
        self.set_state(self._initial_state)
