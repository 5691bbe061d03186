r"""The LIP plant with first-order ZMP lag, COM measurement bias and push force (2-D).

Per horizontal axis, with the COM position :math:`x`, velocity :math:`v`, the real ZMP
:math:`p`, the commanded ZMP :math:`p_c` and an external force :math:`F` on the COM:

.. math::

    \dot x = v, \qquad
    \dot v = \omega^2 (x - p) + F / m  \qquad (2) \text{ plus the push},\qquad
    \dot p = (p_c - p) / T \qquad (24)

Both inputs are held constant over a control period :math:`T_s` (zero-order hold), and the
plant is advanced by the exact discretisation
:math:`s_{k+1} = A_d s_k + B_d u_k`, :math:`[A_d\ B_d] =` the top rows of
:math:`\exp\!\big(\begin{bmatrix}A & B\\ 0 & 0\end{bmatrix} T_s\big)`.
With :math:`T = 0` the real ZMP equals the command (:math:`p_{k+1} = p_{c,k}`: the state keeps
the ZMP applied over the last period, which is what the plant reports as ``zmp``).

Measured outputs (eq. 16-18): ``com = x + com_bias`` (constant bias), ``com_vel = v``
(eq. 17), ``zmp = p``, ``cp = com + com_vel / omega`` (the CP of the measured state).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np
from scipy.linalg import expm

from cpmodel._validation import check_nonnegative, check_points, check_positive
from cpmodel.errors import SimulationError
from cpmodel.parameters import check_parameters, dataclass_values

__all__ = [
    "LipPlant",
    "LipPlantParameters",
    "build_lip_plant_output",
    "build_lip_plant_step",
    "lip_discretization",
]

#: Upper limit of the ZMP lag accepted by the plant [s] (beyond, nothing walks).
MAX_ZMP_LAG = 1.0


def lip_discretization(
    omega: float, zmp_lag: float, Ts: float, mass: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation ``(Ad (3, 3), Bd (3, 2))`` of one axis.

    State ``[x, v, p]``, input ``[p_cmd, F]``.
    """
    w = check_positive(omega, "omega", "1/s")
    T = check_nonnegative(zmp_lag, "zmp_lag", "s")
    h = check_positive(Ts, "Ts", "s")
    m = check_positive(mass, "mass", "kg")
    if T > 0.0:
        a = np.array([[0.0, 1.0, 0.0], [w * w, 0.0, -w * w], [0.0, 0.0, -1.0 / T]])
        b = np.array([[0.0, 0.0], [0.0, 1.0 / m], [1.0 / T, 0.0]])
        big = np.zeros((5, 5))
        big[:3, :3], big[:3, 3:] = a * h, b * h
        e = expm(big)
        return e[:3, :3], e[:3, 3:]
    a = np.array([[0.0, 1.0], [w * w, 0.0]])
    b = np.array([[0.0, 0.0], [-w * w, 1.0 / m]])
    big = np.zeros((4, 4))
    big[:2, :2], big[:2, 2:] = a * h, b * h
    e = expm(big)
    ad = np.zeros((3, 3))
    bd = np.zeros((3, 2))
    ad[:2, :2], bd[:2, :] = e[:2, :2], e[:2, 2:]
    bd[2, 0] = 1.0
    return ad, bd


@cache
def build_lip_plant_step() -> ca.Function:
    """Symbolic plant update, 2-D: ``(state (3x2), zmp_cmd, push_force, Ad, Bd) -> state``.

    ``state`` columns are the x and y axes, rows ``[x, v, p]``.
    """
    s = ca.SX.sym("state", 3, 2)
    pc, f = ca.SX.sym("zmp_cmd", 2), ca.SX.sym("push_force", 2)
    ad, bd = ca.SX.sym("Ad", 3, 3), ca.SX.sym("Bd", 3, 2)
    u = ca.horzcat(pc, f).T  # (2 inputs) x (2 axes)
    nxt = ca.mtimes(ad, s) + ca.mtimes(bd, u)
    return ca.Function(
        "lip_plant_step",
        [s, pc, f, ad, bd],
        [nxt],
        ["state", "zmp_cmd", "push_force", "Ad", "Bd"],
        ["state_next"],
    )


@cache
def build_lip_plant_output() -> ca.Function:
    """Symbolic plant outputs: ``(state, com_bias, omega) -> (com, com_vel, zmp, cp)``."""
    s = ca.SX.sym("state", 3, 2)
    bias, w = ca.SX.sym("com_bias", 2), ca.SX.sym("omega")
    com = s[0, :].T + bias
    vel = s[1, :].T
    return ca.Function(
        "lip_plant_output",
        [s, bias, w],
        [com, vel, s[2, :].T, com + vel / w],
        ["state", "com_bias", "omega"],
        ["com", "com_vel", "zmp", "cp"],
    )


@dataclass(frozen=True)
class LipPlantParameters:
    """Parameters of :class:`LipPlant`.

    Parameters
    ----------
    com_height : float
        [m], > 0.
    gravity : float
        [m/s^2], > 0.
    zmp_lag : float
        First-order ZMP lag :math:`T` of eq. (24) [s], in [0, 1]; 0 = ideal.
    com_bias : tuple of float
        Constant COM measurement error :math:`\\Delta x_c` (eq. 16), (x, y) [m], |.| <= 0.5.
    mass : float
        [kg], > 0 (only scales the push force).
    Ts : float
        Control period [s], > 0.
    """

    com_height: float = 0.80
    gravity: float = 9.81
    zmp_lag: float = 0.0
    com_bias: tuple[float, float] = (0.0, 0.0)
    mass: float = 50.0
    Ts: float = 0.001

    def __post_init__(self) -> None:
        # every range and cross rule: the one parameter table (cpmodel.parameters)
        check_parameters(dataclass_values(self), "LipPlantParameters")

    @property
    def omega(self) -> float:
        """LIP natural frequency [1/s]."""
        return float(np.sqrt(self.gravity / self.com_height))


class LipPlant:
    """Numeric LIP plant (2-D) advanced by exact ZOH steps of ``Ts``.

    Parameters
    ----------
    params : LipPlantParameters
    com0 : array_like, shape (2,)
        Initial true COM position [m].
    com_vel0 : array_like, shape (2,)
        Initial COM velocity [m/s].
    zmp0 : array_like, shape (2,), optional
        Initial real ZMP [m]; defaults to ``com0`` (at rest).
    """

    def __init__(
        self,
        params: LipPlantParameters | None = None,
        com0: np.ndarray | tuple[float, float] = (0.0, 0.0),
        com_vel0: np.ndarray | tuple[float, float] = (0.0, 0.0),
        zmp0: np.ndarray | tuple[float, float] | None = None,
    ) -> None:
        self.params = params if params is not None else LipPlantParameters()
        p = self.params
        self.omega = p.omega
        self.Ad, self.Bd = lip_discretization(self.omega, p.zmp_lag, p.Ts, p.mass)
        c = check_points(com0, "com0")[0][0]
        v = check_points(com_vel0, "com_vel0")[0][0]
        z = c if zmp0 is None else check_points(zmp0, "zmp0")[0][0]
        self.state = np.vstack([c, v, z])  # (3, 2): rows x, v, p; columns axes
        self.bias = np.asarray(p.com_bias, dtype=float)
        self.time = 0.0

    def outputs(self) -> dict[str, np.ndarray]:
        """Measured outputs at the current time: com, com_vel, zmp, cp (each (2,))."""
        com = self.state[0] + self.bias
        vel = self.state[1].copy()
        return {
            "com": com,
            "com_vel": vel,
            "zmp": self.state[2].copy(),
            "cp": com + vel / self.omega,
        }

    def step(self, zmp_cmd: np.ndarray, push_force: np.ndarray | None = None) -> None:
        """Advance one period ``Ts`` with the inputs held constant."""
        u = np.empty((2, 2))
        u[0] = zmp_cmd
        u[1] = 0.0 if push_force is None else push_force
        if not np.all(np.isfinite(u)):
            raise SimulationError(f"non-finite plant input at t = {self.time:.6g} s: {u}")
        self.state = self.Ad @ self.state + self.Bd @ u
        self.time += self.params.Ts
