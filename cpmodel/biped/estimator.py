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

import ctypes

import mujoco
import numpy as np

from cpmodel.biped import native
from cpmodel.biped.model import BipedParameters

__all__ = ["Estimator"]


class Estimator:
    """COM position/velocity and ZMP from IMU, encoders and FT sensors (module docstring).

    The computation is the C ``cpw_estimate`` of :mod:`cpmodel.biped.native` (the one
    implementation, run by the plant and the native FMU as well), on a private ``MjData``.

    Parameters
    ----------
    model : mujoco.MjModel
        The biped model (:func:`cpmodel.biped.model.load_biped_model`).
    params : BipedParameters
        For ``gravity`` and ``min_normal_force``.
    """

    def __init__(self, model: mujoco.MjModel, params: BipedParameters) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.params = params
        self._lib = native.library()
        self._c = ctypes.create_string_buffer(native.struct_sizes()[2])
        err = ctypes.create_string_buffer(512)
        if self._lib.cpw_estimator_init(self._c, model._address, self.data._address,
                                        params.gravity, params.min_normal_force, err,
                                        len(err)):  # fmt: skip
            raise ValueError(err.value.decode())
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

        Parameters
        ----------
        wrenches : ndarray, shape (12,)
            ``[f_L, tau_L, f_R, tau_R]`` of the FT sensors (sensor frames) [N, N m].
        imu_quat : ndarray, shape (4,)
            Torso orientation (w, x, y, z).
        imu_gyro : ndarray, shape (3,)
            Torso angular rate, body frame [rad/s].
        joint_pos, joint_vel : ndarray, shape (12,)
            Encoders [rad, rad/s].
        support : int
            0 double, 1 left, 2 right (the soles the estimate is anchored to).
        anchors : pair of ndarray, shape (3,)
            Planned sole centres (left, right) [m].
        """
        p = native.pointer
        args = [np.ascontiguousarray(v, dtype=float)
                for v in (wrenches, imu_quat, imu_gyro, joint_pos, joint_vel)]  # fmt: skip
        anc = np.ascontiguousarray(np.concatenate([anchors[0], anchors[1]]), dtype=float)
        self._lib.cpw_estimate(self._c, *(p(a) for a in args), int(support), p(anc),
                               p(self.out))  # fmt: skip
        return self.out
