r"""The biped's state estimator: COM position/velocity and ZMP from its sensors.

Sensors (what the robot knows)
------------------------------
6-axis force-torque sensors at the ankles (MuJoCo ``force``/``torque`` at sites ``l_ft``,
``r_ft``; the reading of a control period is the mean over its physics steps, i.e. a
box-car anti-aliasing filter), an IMU in the torso (its orientation quaternion and body-frame
angular rate) and joint encoders (positions, velocities), all sampled at the end of every
control period. The estimates below never read the simulator's COM, base position or
contacts; ``fallen`` and :meth:`BipedPlant.truth` are simulation status / ground truth.

* ZMP: :mod:`cpmodel.biped.zmp` (per-foot centre of pressure from the wrench, foot mass below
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

"""

from __future__ import annotations

import mujoco
import numpy as np

from cpmodel.biped.model import SENSOR_HEIGHT, BipedParameters
from cpmodel.biped.zmp import combine_cops, foot_cop
from cpmodel.gait import Support

__all__ = ["Estimator"]


class Estimator:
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
