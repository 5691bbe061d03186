r"""ZMP of the biped from its ankle force-torque sensors, and the position-based ZMP controller.

ZMP measurement (as on a real robot: per foot, then combined by normal force)
-----------------------------------------------------------------------------
Each ankle carries a 6-axis force-torque sensor (MuJoCo ``force``/``torque`` sensors at the
site ``S_ft``, the ankle centre, axes of the foot). MuJoCo reports the wrench
:math:`(f_s, \tau_s)` that the parent (the leg) exerts on the foot, in the sensor frame (checked
numerically: standing, :math:`f_{s,z} \approx -` the weight carried by the leg). The foot
below the sensor (mass :math:`m_f`, COM :math:`r_f` in the sensor frame) is compensated
statically, as robots do with their "mass below the sensor", giving the ground reaction wrench
about the sensor point:

.. math::

    f = -f_s - m_f\, g_s, \qquad \tau = -\tau_s - r_f \times (m_f\, g_s), \qquad
    g_s = R^T (0, 0, -g)^T

(:math:`R` the foot orientation from kinematics). With the sensor at height :math:`d`
(``sensor_height`` = 0.08 m) above the sole, the centre of pressure of the foot in the sensor
frame is the standard (Kajita et al., *Introduction to Humanoid Robotics*, eq. 3.26)

.. math::

    p_x = \frac{-\tau_y - f_x d}{f_z}, \qquad p_y = \frac{\tau_x - f_y d}{f_z}, \qquad p_z = -d,

mapped to the world with the foot pose, and the ZMP is the normal-force-weighted mean over the
loaded feet (:math:`f_z >` ``min_normal_force``):

.. math::

    p = \frac{p_L f_{L,z} + p_R f_{R,z}}{f_{L,z} + f_{R,z}}

which is the exact ZMP on the ground plane when both soles lie in it (flat feet at
:math:`z = 0`). Static compensation leaves the foot's inertial forces in the reading (small:
:math:`m_f` = 1.5 kg); a swing foot reads ~0 and is excluded by the threshold.

Position-based ZMP controller (the role of ref. [5] of the paper, Fig. 10)
-------------------------------------------------------------------------
From the commanded ZMP :math:`p_p` (the CP controller's output after projection), the measured
COM :math:`c_m` and the measured ZMP :math:`p_m` it produces the desired COM position and
velocity :math:`(x_d, \dot x_d)` for the inverse kinematics, per horizontal axis:

.. math::

    \ddot x_d = \omega^2 (c_m - p_p) + k_z\, \omega^2 (\bar p_m - p_p), \qquad
    \dot{\bar p}_m = (p_m - \bar p_m) / T_f

integrated exactly over each control period :math:`T_s` (constant acceleration:
:math:`x_d \mathrel{+}= \dot x_d T_s + \ddot x_d T_s^2/2`, :math:`\dot x_d \mathrel{+}=
\ddot x_d T_s`). The first term is the LIP (eq. 2) evaluated at the *measured* COM: a robot
whose COM follows :math:`x_d` has the COM acceleration of a LIP with ZMP :math:`p_p`, so its
real ZMP :math:`c - \ddot c / \omega^2` is :math:`p_p` (the position-controlled robot
realises the commanded ZMP kinematically; using :math:`c_m` rather than :math:`x_d` makes
static servo deflections cancel). The second term is ZMP error feedback (gain
:math:`k_z \ge 0`, dimensionless; :math:`\bar p_m` the measured ZMP low-passed with
:math:`T_f`): if the real ZMP is ahead of the command, the COM is accelerated forward, which
moves the ZMP back. If the real ZMP follows :math:`p_{eff} = p_p + k_z (p_p - \bar p_m)` with a
first-order lag :math:`T` (eq. 24), the closed inner loop is a first-order lag
:math:`T/(1 + k_z)` with unit DC gain (for :math:`T_f \ll T`): the feedback divides the
biped's ZMP lag and its multibody ZMP errors (swing leg, servo deflection) by
:math:`1 + k_z`. Like [5] it weighs ZMP error against COM motion; unlike [5] it needs no
reference COM trajectory, since the outer CP loop closes on the measured COM.

Measured on the reference biped (:mod:`cpmodel.biped.plant`, default gait): with :math:`k_z = 0`
the multibody ZMP error drives the CP controllers' ZMP into the foot edges, the stance foot
rolls and CPT and preview control fall (without the plant's foot flattening CPS fell as
well, in the final double support, and with :math:`k_z = 1` only CPS walked; with it all
three walk at :math:`k_z = 1`); all three walk the benchmark for :math:`k_z \in [1.5, 8]`
(tested). Default :math:`k_z = 3`, :math:`T_f` = 5 ms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cpmodel._validation import check_nonnegative, check_positive
from cpmodel.biped import native
from cpmodel.errors import InvalidParameterError

__all__ = ["MAX_ZMP_FEEDBACK", "ZmpController", "ZmpControllerGains", "combine_cops", "foot_cop"]

#: Largest accepted ZMP feedback gain :math:`k_z`.
MAX_ZMP_FEEDBACK = 10.0


def foot_cop(
    force_sensor: np.ndarray,
    torque_sensor: np.ndarray,
    rotation: np.ndarray,
    sensor_position: np.ndarray,
    *,
    sensor_height: float,
    foot_mass: float,
    foot_com: np.ndarray,
    gravity: float,
) -> tuple[np.ndarray, float]:
    """Centre of pressure of one foot (world frame) and its normal force from the FT sensor.

    Parameters
    ----------
    force_sensor, torque_sensor : ndarray, shape (3,)
        MuJoCo force/torque sensor readings (parent on foot, sensor frame) [N], [N m].
    rotation : ndarray, shape (3, 3) or (9,)
        Sensor (foot) orientation in the world (from kinematics).
    sensor_position : ndarray, shape (3,)
        Sensor position in the world (from kinematics) [m].
    sensor_height : float
        Height :math:`d` of the sensor above the sole [m].
    foot_mass : float
        Mass below the sensor [kg].
    foot_com : ndarray, shape (3,)
        Its COM in the sensor frame [m].
    gravity : float
        [m/s^2].

    Returns
    -------
    cop_world : ndarray, shape (3,)
        The foot's centre of pressure on its sole plane [m] (meaningless if ``fz`` ~ 0).
    fz : float
        Normal force of the ground on the foot, sole-normal component [N].
    """
    f = np.ascontiguousarray(force_sensor, dtype=float).reshape(3)
    t = np.ascontiguousarray(torque_sensor, dtype=float).reshape(3)
    rot = np.ascontiguousarray(rotation, dtype=float).reshape(9)
    pos = np.ascontiguousarray(sensor_position, dtype=float).reshape(3)
    com = np.ascontiguousarray(foot_com, dtype=float).reshape(3)
    cop = np.empty(3)
    p = native.pointer
    fz = native.library().cpw_foot_cop(p(f), p(t), p(rot), p(pos), float(sensor_height),
                                       float(foot_mass), p(com), float(gravity), p(cop))
    return cop, float(fz)


def combine_cops(
    cops: tuple[np.ndarray, np.ndarray], forces: tuple[float, float], min_normal_force: float
) -> tuple[np.ndarray, bool]:
    """Normal-force-weighted ZMP of the feet with :math:`f_z >` ``min_normal_force``.

    Returns ``(zmp (2,), valid)``; ``valid`` is False (and the ZMP the plain mean of the
    COPs) when no foot is loaded, e.g. in flight or after a fall.
    """
    c0 = np.ascontiguousarray(cops[0], dtype=float)[:3].copy()
    c1 = np.ascontiguousarray(cops[1], dtype=float)[:3].copy()
    if c0.shape != (3,) or c1.shape != (3,):  # (2,) COPs: the z is not used
        c0, c1 = np.resize(c0, 3), np.resize(c1, 3)
    zmp = np.empty(2)
    p = native.pointer
    ok = native.library().cpw_combine_cops(p(c0), p(c1), float(forces[0]), float(forces[1]),
                                           float(min_normal_force), p(zmp))  # fmt: skip
    return zmp, bool(ok)


@dataclass(frozen=True)
class ZmpControllerGains:
    """Gains of :class:`ZmpController` (see the module docstring).

    Parameters
    ----------
    zmp_feedback : float
        :math:`k_z` [-], in [0, 10].
    filter_time : float
        :math:`T_f`, time constant of the measured-ZMP low-pass [s], > 0.
    """

    zmp_feedback: float = 3.0
    filter_time: float = 0.005

    def __post_init__(self) -> None:
        kz = check_nonnegative(self.zmp_feedback, "zmp_feedback")
        if kz > MAX_ZMP_FEEDBACK:
            raise InvalidParameterError(
                "zmp_feedback", self.zmp_feedback, f"in [0, {MAX_ZMP_FEEDBACK:g}]"
            )
        check_positive(self.filter_time, "filter_time", "s")


class ZmpController:
    """Position-based ZMP controller: state :math:`(x_d, \\dot x_d, \\bar p_m)` per axis.

    Parameters
    ----------
    omega : float
        LIP natural frequency of the nominal COM height [1/s].
    Ts : float
        Control period [s].
    gains : ZmpControllerGains
    """

    #: Length of :meth:`get_state`.
    STATE_SIZE = 6

    def __init__(self, omega: float, Ts: float, gains: ZmpControllerGains) -> None:
        self.omega = check_positive(omega, "omega", "1/s")
        self.Ts = check_positive(Ts, "Ts", "s")
        self.gains = gains
        self._lib = native.library()
        # the C struct cpw_zmp: w2, alpha, kz, ts, com (2), com_vel (2), zmp_filtered (2)
        if native.struct_sizes()[0] != 10 * 8:
            raise RuntimeError("cpw_zmp is not 10 doubles: cpw_biped.h changed")
        self._c = np.zeros(10)
        if self._lib.cpw_zmp_init(native.pointer(self._c), self.omega, self.Ts,
                                  gains.zmp_feedback, gains.filter_time):  # fmt: skip
            raise InvalidParameterError("gains", gains, "valid ZmpControllerGains")
        self._ptr = native.pointer(self._c)

    @property
    def com(self) -> np.ndarray:
        """Desired COM :math:`x_d` (2,) [m] (a view of the state)."""
        return self._c[4:6]

    @property
    def com_vel(self) -> np.ndarray:
        """Desired COM velocity :math:`\\dot x_d` (2,) [m/s] (a view of the state)."""
        return self._c[6:8]

    @property
    def zmp_filtered(self) -> np.ndarray:
        """Low-passed measured ZMP :math:`\\bar p_m` (2,) [m] (a view of the state)."""
        return self._c[8:10]

    def reset(self, com: np.ndarray, zmp: np.ndarray) -> None:
        """At rest at ``com`` with the measured ZMP ``zmp`` (both (2,)) [m]."""
        c = np.ascontiguousarray(com, dtype=float).reshape(2)
        z = np.ascontiguousarray(zmp, dtype=float).reshape(2)
        self._lib.cpw_zmp_reset(self._ptr, native.pointer(c), native.pointer(z))

    def update(
        self, zmp_cmd: np.ndarray, com_measured: np.ndarray, zmp_measured: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """One control period: returns the desired COM ``(x_d, xdot_d)`` at the period's end
        (copies)."""
        args = [np.ascontiguousarray(v, dtype=float).reshape(2)
                for v in (zmp_cmd, com_measured, zmp_measured)]  # fmt: skip
        self._lib.cpw_zmp_update(self._ptr, *(native.pointer(a) for a in args))
        return self.com.copy(), self.com_vel.copy()

    def get_state(self) -> np.ndarray:
        """``[x_d (2), xdot_d (2), p_filtered (2)]``."""
        return self._c[4:10].copy()

    def set_state(self, state: np.ndarray) -> None:
        """Restore :meth:`get_state`."""
        self._c[4:10] = np.asarray(state, dtype=float).reshape(6)
