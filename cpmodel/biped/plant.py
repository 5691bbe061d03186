r"""The multibody biped plant (MuJoCo), FMI-free: physics, sensors and whole-body layer.

Everything below runs in C (``cpmodel/biped/csrc/cpw_biped.c`` through :mod:`ctypes`,
:mod:`cpmodel.biped.native`): the one implementation, shared with the native ``BipedPlant``
FMU. This module validates, owns the MuJoCo objects and reads the ground truth.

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
3. Stabilizer (``stabilizer``, on by default; below): foot flattening, offsets added to the
   IK's ankle pitch and roll set points of the loaded soles that tip.
4. Servo set points (above); physics steps with ``push_force_x/y`` applied at the torso COM
   (MuJoCo ``xfrc_applied``), all inputs held over the period.

Stabilizer
----------
A position-controlled robot whose ZMP reaches a sole's edge starts to tip about that edge,
and its IK, which keeps the soles flat relative to an upright torso, does not see it: the
robot rotates as one body, the measured ZMP stays at the edge for 0.1–0.25 s after the
command has left it, and a high-gain controller (CPT) then rocks the stance foot from heel
to toe with a growing amplitude until it falls (``docs/biped_push_diagnosis.md``). With
``stabilizer`` on (the default), foot flattening closes a loop the IK leaves open: per sole
:math:`k` whose normal force exceeds ``contact_force``, its tilt :math:`\theta_k` (pitch: toe
down +, roll: right edge down +, in the frame of the sole's yaw; from the IMU and the
encoders, the estimator's kinematics) beyond a dead zone drives offsets :math:`\delta_k` on
the IK's ankle pitch and roll set points,

.. math::

    \dot\delta_k = -K_f\, \mathrm{dz}_\epsilon(\theta_k) - \delta_k / T_l, \qquad
    |\delta_k| \le \delta_{max}

(explicit Euler over the control period, after the IK; :math:`K_f` = ``foot_flattening``,
:math:`\epsilon` = ``foot_tilt_deadband``, :math:`T_l` = ``ankle_leak_time``,
:math:`\delta_{max}` = ``ankle_max_offset``; an unloaded sole's offsets only leak back to
zero). A sole that has started to tip is turned back flat by its ankle, so the ground
reaction returns from the edge instead of levering the whole robot about it. In a walk whose
soles never tip by more than the dead zone the offsets stay exactly zero and the plant is bit
for bit the one with ``stabilizer`` off (the undisturbed benchmark walks of CPT, CPS and
preview control are such walks: tested). The ankle-torque "foot damping" of Kajita et al.
("Biped walking stabilization based on linear inverted pendulum tracking", IROS 2010) was
tried as well: it made loaded soles creep 5–7 mm per walk, alone it barely raised the push
limits (CPT forward 65.6 → 68.8 N) and with foot flattening not reliably.

Torque control
--------------
With ``torque_control`` on (off by default), steps 1–3 are replaced in every period in which
a controller drives the plant (not in the stance hold, not after a fall): the stance legs
are torque-controlled and the commanded ZMP becomes a contact wrench, not a COM trajectory.
A position-controlled robot realises a ZMP only through the stiff servos' kinematic
targets; when its centre of pressure reaches a sole's edge it tips, and the stepping of a
large push becomes a kinematic conflict between a landing target and the ground
(``docs/biped_push_diagnosis.md``). Here, from the estimate (COM :math:`c`, velocity
:math:`\dot c`, both anchored as the ZMP of step 4 above) and the IMU:

1. The vertical force :math:`f_z = m g + k_h (z_c - c_z) - d_h \dot c_z` (total mass
   :math:`m`; :math:`k_h, d_h` = ``balance_height_stiffness``/``_damping``) and the moment
   about the COM of the torso's orientation PD towards upright at the IK's torso yaw,
   :math:`M = -k_R\, e_R - d_R\, \omega` (:math:`e_R` the vee of
   :math:`(R_d^T R - R^T R_d)/2` in the world, :math:`\omega` the gyro;
   ``balance_torso_stiffness``/``_damping``).
2. The centre of pressure that realises :math:`M` with the commanded ZMP :math:`p_p`,
   :math:`p = p_p + (-M_y, M_x)/f_z`, is clipped into each stance sole shrunk by
   ``cop_margin``; in double support the force is shared by the position of :math:`p`
   between the soles (the share of the left sole is the projection of :math:`p` onto the
   segment from the right sole's centre to the left's, in [0, 1]), giving the realised
   centre of pressure :math:`\bar p` (the shares' weighted mean of the clipped points).
3. The horizontal force follows from :math:`\bar p`, so that the moment about the COM is
   still :math:`M`: :math:`f_{xy} = (f_z (c - \bar p)_{xy} + (-M_y, M_x)) / h` with
   :math:`h` the COM height above the stance soles. Unclipped this is the LIP's
   :math:`f_{xy} = m\omega^2 (c - p_p)_{xy}`; clipped, the torso keeps upright and the COM
   accelerates as a LIP with its ZMP at the sole's edge (which the CP controller and its
   step adjuster predict), instead of the robot rotating about that edge.
4. Each stance sole :math:`k` receives the share of the force at its clipped centre of
   pressure, the wrench :math:`w_k` at its sole site, and the joint torques are
   :math:`\tau = g(q) - \sum_k J_k^T w_k` (the sensed configuration's gravity torques,
   MuJoCo's ``mj_rne`` at zero velocity; :math:`J_k` the actuated columns of the sole
   site's Jacobian), clipped to the actuators' torque limits, applied over the period
   (``qfrc_applied``) with the stance legs' servo gains set to zero.
5. The swing leg follows the IK, solved from the *sensed* COM and torso orientation (so
   that its set points place the foot at the planned swing position in the world whatever
   the torso does), on servos with ``swing_servo_share`` of their gains (2 %: 2000 N m/rad
   at the hip roll and pitch, the knee and the ankle, 600 N m/rad at the hip yaw) plus its
   gravity torques; a swing foot that meets the
   ground early yields instead of fighting it. Foot flattening (``stabilizer``) does not
   act while torque control does: a centre of pressure inside the sole does not tip it.

The MJCF's servo gains are restored after every period (the plant's model holds them
between periods) and the applied torques reset to zero, so the state of
:meth:`BipedPlant.get_state` is as without torque control.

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
COM drops below ``fall_height_ratio`` × ``com_height`` (default 0.5) (the tilt from the
free joint's quaternion, the COM height from the true base height and the estimator's
kinematics of the same configuration, so a period needs no second kinematics pass; both
independent of the
feet's and the torso's yaw; the measured ZMP and the ground truth use the soles' actual
frames, any yaw: :mod:`cpmodel.biped.soles`); the servo set points are
then frozen and the simulation goes on without NaN. A numerically unstable physics step
(MuJoCo's bad-acceleration warning, non-finite state) raises :class:`SimulationError`.

State (:meth:`BipedPlant.get_state`): MuJoCo's full integration state (``mjSTATE_INTEGRATION``:
time, qpos, qvel, act, warm start, ctrl, applied forces, ...), the IK warm start, the ZMP
controller state, the current and previous IK joint angles, the last sensor sample, the
stabilizer's ankle offsets, the sole tilts, the last estimate, the COM-height correction,
the fall flag, the stance-hold flag and the contact flags: restoring it
continues bitwise identically.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Mapping

import mujoco
import numpy as np

from cpmodel.biped import native
from cpmodel.biped.ik import WholeBodyIK
from cpmodel.biped.model import (
    BIPED_INPUT_NAMES,
    MAX_PUSH_FORCE,
    BipedInputs,
    BipedOutputs,
    BipedParameters,
    BipedTruth,
    load_biped_model,
)
from cpmodel.errors import InvalidParameterError, SimulationError
from cpmodel.parameters import parameter

__all__ = ["STANCE_HOLD_DT", "BipedPlant"]

#: :math:`dT` of the stance hold's CP law (eq. 12) [s]: the CPT default ``dT`` of the parameter
#: table (module docstring, "Stance hold").
STANCE_HOLD_DT: float = float(parameter("dT").default)

_ERR_LEN = 512


class BipedPlant:
    """The MuJoCo biped with sensors, estimator and whole-body layer (module docstring).

    Everything a control period does runs in the C of :mod:`cpmodel.biped.native`
    (``cpw_biped_step``, the one implementation, which the native ``BipedPlant`` FMU runs
    too) on this object's ``MjModel``/``MjData``; Python validates, holds the MuJoCo objects
    and reads the ground truth.

    Parameters
    ----------
    params : BipedParameters, optional
        Read once at construction (defaults: DESIGN.md).

    Raises
    ------
    SimulationError
        If the robot cannot be settled (initial pose IK or physics).
    CompilerUnavailableError
        If the whole-body layer's C cannot be compiled (first use on a machine).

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
        self._est_data = mujoco.MjData(m)
        self.omega = p.omega
        self._torso = m.body("torso").id
        self._soles = (m.site("l_sole").id, m.site("r_sole").id)
        self._floor = m.geom("floor").id
        self._mj_state_size = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION)
        self._ik = WholeBodyIK(m)
        self._lib = lib = native.library()
        self._c = ctypes.create_string_buffer(native.struct_sizes()[3])
        self._err = ctypes.create_string_buffer(_ERR_LEN)
        self._out = np.zeros(12)
        self._cparams = native.c_params(p)
        rc = lib.cpw_biped_init(self._c, m._address, self.data._address, self._ik.handle,
                                self._est_data._address, ctypes.byref(self._cparams), self._err,
                                _ERR_LEN)  # fmt: skip
        if rc == 1:
            raise InvalidParameterError("model", m.nq, "the reference biped",
                                        self._err.value.decode())  # fmt: skip
        if rc != 0:
            raise SimulationError(self._err.value.decode())
        # the simulation's kinematics (xpos, subtree_com, site frames) after every step, for
        # the readers of ``self.data`` (simulate_biped's truth columns, rendering, analyses)
        lib.cpw_biped_set_refresh_kinematics(self._c, 1)
        self._state_size = int(lib.cpw_biped_state_size(self._c))
        self._initial_state = self.get_state()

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
        simulation's current state), from the free joint's quaternion (the C
        ``cpw_tilt_of_quat``: :math:`2\\,\\mathrm{atan2}(|(x, y)|, |(w, z)|)`, well
        conditioned near 0, unlike :math:`\\arccos R_{22}`)."""
        if data is None:
            return float(self._lib.cpw_biped_torso_tilt(self._c))
        q = np.ascontiguousarray(data.qpos[3:7], dtype=float)
        return float(self._lib.cpw_tilt_of_quat(native.pointer(q)))

    @property
    def time(self) -> float:
        """Simulation time [s] (0 after construction / reset)."""
        return float(self.data.time)

    def _read_outputs(self) -> np.ndarray:
        self._lib.cpw_biped_outputs(self._c, native.pointer(self._out))
        return self._out

    @property
    def fallen(self) -> bool:
        """Latched fall flag (the ``fallen`` output)."""
        return bool(self._read_outputs()[8] > 0.5)

    @property
    def stance_hold(self) -> bool:
        """True while the plant holds its stance by itself: every step so far had the start
        controller inputs (module docstring, "Stance hold")."""
        return bool(self.get_state()[-3] > 0.5)

    def outputs(self) -> BipedOutputs:
        """Measured outputs at the current time (from the last sensor sample)."""
        o = self._read_outputs()
        return BipedOutputs(
            com=o[0:2].copy(), com_vel=o[2:4].copy(), zmp=o[4:6].copy(), cp=o[6:8].copy(),
            fallen=bool(o[8] > 0.5), contact_left=bool(o[9] > 0.5),
            contact_right=bool(o[10] > 0.5),
        )  # fmt: skip

    def estimate(self) -> dict[str, np.ndarray]:
        """Full last estimate (no bias): ``com`` (3,), ``com_vel`` (3,), ``zmp`` (2,),
        ``normal_force`` (2,) (left, right) [SI]."""
        s = self.get_state()[-15:-5]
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
        (:data:`BIPED_INPUT_NAMES` order); the in-process hot path (one C call).

        Raises
        ------
        SimulationError
            If the physics becomes numerically unstable.
        """
        ua = np.ascontiguousarray(u, dtype=float)
        if self._lib.cpw_biped_step(self._c, int(n_periods), native.pointer(ua), self._err,
                                    _ERR_LEN):  # fmt: skip
            raise SimulationError(self._err.value.decode())

    def profile(self, on: bool) -> np.ndarray:
        """Read and restart the C layer's timing of :meth:`step_array`, and switch it on/off.

        Parameters
        ----------
        on : bool
            Time the following periods (two clock reads per MuJoCo step and per part; off by
            default).

        Returns
        -------
        ndarray, shape (5,)
            Since the last call: wall time [s] of the MuJoCo steps, the IK, the estimator and
            the whole of the periods, and the number of periods.
        """
        out = np.zeros(5)
        self._lib.cpw_biped_profile(self._c, 1 if on else 0, native.pointer(out))
        return out

    # ------------------------------------------------------------------ state
    @property
    def state_size(self) -> int:
        """Length of :meth:`get_state`."""
        return self._state_size

    def get_state(self) -> np.ndarray:
        """The full plant state as a flat float64 array (see module docstring)."""
        s = np.empty(self._state_size)
        self._lib.cpw_biped_get_state(self._c, native.pointer(s))
        return s

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state` (of a plant with the same parameters)."""
        s = np.ascontiguousarray(state, dtype=float)
        if s.shape != (self.state_size,) or not np.all(np.isfinite(s)):
            raise InvalidParameterError(
                "state", s.shape, f"a finite array of shape ({self.state_size},)"
            )
        self._lib.cpw_biped_set_state(self._c, native.pointer(s))

    def reset(self) -> None:
        """Back to the settled initial standing state at t = 0."""
        self.set_state(self._initial_state)
