r"""Whole-body inverse kinematics of the reference biped (COM, feet with yaw, upright torso).

Unknowns: the base (torso) position :math:`p_b \in \mathbb{R}^3` and the 12 joint angles
:math:`q_j`; the torso orientation is fixed upright with the yaw :math:`\psi_t` of
:func:`torso_yaw` (the feet's mean yaw), so the configuration is
:math:`q = (p_b, \cos\frac{\psi_t}{2}, 0, 0, \sin\frac{\psi_t}{2}, q_j)` (MuJoCo ``qpos``
layout of the free joint). Tasks (15 equations for 15 unknowns, a square system):

.. math::

    e(q) = \begin{bmatrix}
        c^* - c(q) \\
        s_L^* - s_L(q) \\ \tfrac12 \operatorname{vee}(E_L - E_L^T) \\
        s_R^* - s_R(q) \\ \tfrac12 \operatorname{vee}(E_R - E_R^T)
    \end{bmatrix} = 0, \qquad E_S = R_z(\psi_S^*)\, R_S^T

with :math:`c` the whole-robot COM (MuJoCo subtree COM of the torso), :math:`s_{L/R}` the
sole centres (sites ``l_sole``/``r_sole``), :math:`R_{L/R}` the sole orientations and
:math:`\psi^*_{L/R}` the commanded sole yaws (target: flat, rotated by :math:`\psi^*` about
the vertical; the rotation error is the small-angle :math:`\log E_S`, world frame, exactly
the former :math:`-\tfrac12\operatorname{vee}(R - R^T)` for :math:`\psi^* = 0`). Newton's
method on MuJoCo's analytic Jacobians (``mj_jacSubtreeCom``, ``mj_jacSite``; the base angular
columns are dropped because the torso orientation is fixed),
:math:`J \in \mathbb{R}^{15 \times 15}`:

.. math::

    \Delta q = J^{-1} e, \qquad q \leftarrow \mathrm{clamp}(q + \Delta q)

(clamped to the joint ranges). Near a singularity (stretched knee), when :math:`J` is singular
or a component of :math:`\Delta q` exceeds ``MAX_STEP`` = 0.2, the step is the Levenberg one,
:math:`\Delta q = (J^T J + \lambda^2 I)^{-1} J^T e` with :math:`\lambda` = 1e-3, bounded to
±0.2. The solver runs on its own ``MjData`` (kinematics only, never stepped) and is
warm-started from its last solution: during the benchmark walk one Newton step per 1 ms
control period (:meth:`WholeBodyIK.track`) leaves a residual below 2e-7 m.

Yaw. A flat foot's yaw relative to the torso is its hip yaw joint angle (the other five joints
of the leg are roll and pitch axes, and a roll-pitch-roll product that maps the vertical to
itself is the identity within the joint ranges), so the torso yaw fixes the hip yaws:
:math:`q_{hip\,yaw,S} = \psi_S - \psi_t`. With :math:`\psi_t` the mean of the feet
(:func:`torso_yaw`) both hips share the relative yaw :math:`\pm\frac12 \Delta\psi` of the feet,
which is what :func:`cpmodel.biped.model.step_limits` bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from cpmodel._validation import check_finite, check_positive, check_positive_int
from cpmodel.errors import InvalidParameterError

__all__ = ["IK_DAMPING", "MAX_STEP", "IKResult", "WholeBodyIK", "torso_yaw", "yaw_difference"]

#: Default Levenberg damping :math:`\lambda` of the fallback step near singularities.
IK_DAMPING = 1e-3
#: Largest joint/base change accepted from one Newton step [rad or m].
MAX_STEP = 0.2


def yaw_difference(yaw_a: float, yaw_b: float) -> float:
    r""":math:`\psi_a - \psi_b` wrapped to :math:`[-\pi, \pi]` [rad] (IEEE remainder, exact
    for ``yaw_a == yaw_b``)."""
    return math.remainder(yaw_a - yaw_b, 2.0 * math.pi)


def torso_yaw(foot_left_yaw: float, foot_right_yaw: float) -> float:
    r"""Torso yaw that the IK holds for the given sole yaws [rad]: their mean on the circle.

    .. math:: \psi_t = \psi_R + \tfrac12\,\mathrm{wrap}(\psi_L - \psi_R)

    (the wrapped difference, not the raw sum, so that feet at :math:`\pm(\pi - \epsilon)`
    give a torso yaw near :math:`\pi`, not 0); exactly 0 for zero yaws.

    Parameters
    ----------
    foot_left_yaw, foot_right_yaw : float
        Sole yaws about the vertical [rad].
    """
    return foot_right_yaw + 0.5 * yaw_difference(foot_left_yaw, foot_right_yaw)


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`WholeBodyIK.solve`.

    ``qpos`` is the full configuration (19,), ``residual`` the max-norm of :math:`e` at the
    returned configuration [m or rad], ``iterations`` the Newton steps taken.
    """

    qpos: np.ndarray
    residual: float
    iterations: int
    converged: bool


class WholeBodyIK:
    """Damped-Newton whole-body IK on a private ``MjData`` of ``model``.

    Parameters
    ----------
    model : mujoco.MjModel
        The biped model (:func:`cpmodel.biped.model.load_biped_model`).
    damping : float
        Levenberg damping :math:`\\lambda` of the fallback step (> 0).
    """

    def __init__(self, model: mujoco.MjModel, damping: float = IK_DAMPING) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.damping = check_positive(damping, "damping")
        self._torso = model.body("torso").id
        self._soles = (model.site("l_sole").id, model.site("r_sole").id)
        self._cols = np.r_[0:3, 6 : model.nv]
        self._jac = np.zeros((15, model.nv))
        self._err = np.zeros(15)
        self._jnt_lo = model.jnt_range[1:, 0].copy()
        self._jnt_hi = model.jnt_range[1:, 1].copy()
        self._eye = np.eye(15) * self.damping**2
        self._yaw_cs = [1.0, 0.0, 1.0, 0.0]  # cos, sin of the left and right sole yaw targets
        self._torso_yaw = 0.0
        self.data.qpos[:] = model.qpos0

    @property
    def qpos(self) -> np.ndarray:
        """Current (warm-start) configuration (19,), a copy."""
        return self.data.qpos.copy()

    @property
    def torso_yaw(self) -> float:
        """Torso yaw of the current targets [rad] (:func:`torso_yaw` of the sole yaws)."""
        return self._torso_yaw

    def set_qpos(self, qpos: np.ndarray) -> None:
        """Set the warm start (the base orientation is forced upright, at the torso yaw of the
        current yaw targets)."""
        self.data.qpos[:] = qpos
        self._set_base_orientation()

    def _set_base_orientation(self) -> None:
        half = 0.5 * self._torso_yaw
        self.data.qpos[3:7] = (math.cos(half), 0.0, 0.0, math.sin(half))

    def set_yaw_targets(self, foot_left_yaw: float, foot_right_yaw: float) -> None:
        """Sole yaw targets [rad] of the following :meth:`solve_unchecked` calls; the warm
        start's torso turns to their mean (:func:`torso_yaw`), its joint angles are kept
        (a state-free setter: the targets follow from the arguments alone)."""
        cs = self._yaw_cs
        cs[0], cs[1] = math.cos(foot_left_yaw), math.sin(foot_left_yaw)
        cs[2], cs[3] = math.cos(foot_right_yaw), math.sin(foot_right_yaw)
        self._torso_yaw = torso_yaw(foot_left_yaw, foot_right_yaw)
        self._set_base_orientation()

    def _residual(self, com: np.ndarray, feet: tuple[np.ndarray, np.ndarray]) -> float:
        """Kinematics at the current qpos, fill error and Jacobian; return max |e|."""
        m, d, jac, e = self.model, self.data, self._jac, self._err
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSubtreeCom(m, d, jac[0:3], self._torso)
        e[0:3] = com - d.subtree_com[self._torso]
        r = 3
        cs = self._yaw_cs
        for i, (site, target) in enumerate(zip(self._soles, feet, strict=True)):
            mujoco.mj_jacSite(m, d, jac[r : r + 3], jac[r + 3 : r + 6], site)
            rot = d.site_xmat[site]  # R row-major: rot[3 i + j] = R[i, j]
            c, s = cs[2 * i], cs[2 * i + 1]
            e[r : r + 3] = target - d.site_xpos[site]
            # vee(E - E^T) / 2 of E = Rz(yaw) R^T (for yaw = 0: R^T, the former expression)
            e[r + 3] = 0.5 * (rot[5] - (s * rot[6] + c * rot[7]))
            e[r + 4] = 0.5 * ((c * rot[6] - s * rot[7]) - rot[2])
            e[r + 5] = 0.5 * ((s * rot[0] + c * rot[1]) - (c * rot[3] - s * rot[4]))
            r += 6
        return float(np.max(np.abs(e)))

    def solve(
        self,
        com: np.ndarray,
        foot_left: np.ndarray,
        foot_right: np.ndarray,
        *,
        foot_left_yaw: float = 0.0,
        foot_right_yaw: float = 0.0,
        max_iterations: int = 2,
        tolerance: float = 1e-7,
    ) -> IKResult:
        """Solve for the configuration reaching the targets, warm-started from the last one.

        Parameters
        ----------
        com : array_like, shape (3,)
            Target whole-body COM, world frame [m].
        foot_left, foot_right : array_like, shape (3,)
            Target sole centres, world frame [m] (the feet are kept flat).
        foot_left_yaw, foot_right_yaw : float
            Target sole yaws about the vertical [rad] (the torso takes :func:`torso_yaw`).
        max_iterations : int
            Newton iterations at most (>= 1).
        tolerance : float
            Stop when max |e| is below it [m, rad].

        Returns
        -------
        IKResult
        """
        check_positive_int(max_iterations, "max_iterations")
        check_positive(tolerance, "tolerance")
        c = np.asarray(com, dtype=float)
        fl = np.asarray(foot_left, dtype=float)
        fr = np.asarray(foot_right, dtype=float)
        for name, v in (("com", c), ("foot_left", fl), ("foot_right", fr)):
            if v.shape != (3,):
                raise InvalidParameterError(name, v, "an array of shape (3,)")
            for x in v:
                check_finite(x, name)
        self.set_yaw_targets(check_finite(foot_left_yaw, "foot_left_yaw"),
                             check_finite(foot_right_yaw, "foot_right_yaw"))  # fmt: skip
        return self.solve_unchecked(c, fl, fr, max_iterations, tolerance)

    def solve_unchecked(
        self,
        com: np.ndarray,
        foot_left: np.ndarray,
        foot_right: np.ndarray,
        max_iterations: int = 2,
        tolerance: float = 1e-7,
    ) -> IKResult:
        """:meth:`solve` without input validation (yaw targets: :meth:`set_yaw_targets`)."""
        feet = (foot_left, foot_right)
        res = self._residual(com, feet)
        it = 0
        while res > tolerance and it < max_iterations:
            self._newton_step()
            it += 1
            res = self._residual(com, feet)
        return IKResult(
            qpos=self.data.qpos.copy(), residual=res, iterations=it, converged=res <= tolerance
        )

    def track(
        self,
        com: np.ndarray,
        foot_left: np.ndarray,
        foot_right: np.ndarray,
        iterations: int,
        foot_left_yaw: float = 0.0,
        foot_right_yaw: float = 0.0,
    ) -> np.ndarray:
        """The 1 ms hot path: ``iterations`` Newton steps from the warm start towards the
        targets (sole yaws [rad] included), no convergence check; returns the joint angles
        (12,) (a view of the solver's configuration)."""
        self.set_yaw_targets(foot_left_yaw, foot_right_yaw)
        feet = (foot_left, foot_right)
        for _ in range(iterations):
            self._residual(com, feet)
            self._newton_step()
        return self.data.qpos[7:]

    def _newton_step(self) -> None:
        d = self.data
        a = self._jac[:, self._cols]
        try:  # square and well-conditioned away from singularities: plain Newton step
            dq = np.linalg.solve(a, self._err)
            ok = bool(np.max(np.abs(dq)) < MAX_STEP)
        except np.linalg.LinAlgError:
            ok = False
        if not ok:  # near a singularity (e.g. straight knee): damped, bounded step
            dq = np.linalg.solve(a.T @ a + self._eye, a.T @ self._err)
            np.clip(dq, -MAX_STEP, MAX_STEP, out=dq)
        d.qpos[0:3] += dq[0:3]
        q = d.qpos[7:] + dq[3:]
        np.clip(q, self._jnt_lo, self._jnt_hi, out=q)
        d.qpos[7:] = q
