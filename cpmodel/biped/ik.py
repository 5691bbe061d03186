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

Implementation: the C ``cpw_ik_*`` of ``cpmodel/biped/csrc/cpw_biped.c``
(:mod:`cpmodel.biped.native`), the one solver of the plant, of this class and of the native
``BipedPlant`` FMU. Both linear systems are solved by LU with partial pivoting (the first
largest pivot, as LAPACK's ``dgetrf``; an exactly zero pivot counts as singular). Against the
NumPy/LAPACK solver it replaced, the benchmark walks of the golden baseline
(``tests/test_golden.py``) moved by at most 7.5e-12 m on the COM and 2.7e-10 m on the
measured ZMP, the round-off floor of those runs.

Yaw. A flat foot's yaw relative to the torso is its hip yaw joint angle (the other five joints
of the leg are roll and pitch axes, and a roll-pitch-roll product that maps the vertical to
itself is the identity within the joint ranges), so the torso yaw fixes the hip yaws:
:math:`q_{hip\,yaw,S} = \psi_S - \psi_t`. With :math:`\psi_t` the mean of the feet
(:func:`torso_yaw`) both hips share the relative yaw :math:`\pm\frac12 \Delta\psi` of the feet,
which is what :func:`cpmodel.biped.model.step_limits` bounds.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from cpmodel._validation import check_finite, check_positive, check_positive_int
from cpmodel.biped import native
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
    return float(native.library().cpw_torso_yaw(foot_left_yaw, foot_right_yaw))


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

    The solver is the C of :mod:`cpmodel.biped.native` (``cpw_ik_*`` in
    ``cpmodel/biped/csrc/cpw_biped.c``, the one implementation, which the plant and the native
    ``BipedPlant`` FMU run too); this class holds its ``MjData`` and its C state.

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
        self._lib = native.library()
        self._c = ctypes.create_string_buffer(native.struct_sizes()[1])
        err = ctypes.create_string_buffer(512)
        if self._lib.cpw_ik_init(self._c, model._address, self.data._address, self.damping,
                                 err, len(err)):  # fmt: skip
            raise InvalidParameterError("model", model.nq, "the reference biped",
                                        err.value.decode())  # fmt: skip
        self._torso_yaw = 0.0

    @property
    def handle(self) -> ctypes.Array:
        """The solver's C state (``cpw_ik``), for :class:`~cpmodel.biped.BipedPlant`."""
        return self._c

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
        q = np.ascontiguousarray(qpos, dtype=float)
        if q.shape != (self.model.nq,):
            raise InvalidParameterError("qpos", q.shape, f"an array of shape ({self.model.nq},)")
        self._lib.cpw_ik_set_qpos(self._c, native.pointer(q))

    def set_yaw_targets(self, foot_left_yaw: float, foot_right_yaw: float) -> None:
        """Sole yaw targets [rad] of the following :meth:`solve_unchecked` calls; the warm
        start's torso turns to their mean (:func:`torso_yaw`), its joint angles are kept
        (a state-free setter: the targets follow from the arguments alone)."""
        self._lib.cpw_ik_set_yaw_targets(self._c, foot_left_yaw, foot_right_yaw)
        self._torso_yaw = torso_yaw(foot_left_yaw, foot_right_yaw)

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
        it = ctypes.c_int(0)
        args = [np.ascontiguousarray(v, dtype=float) for v in (com, foot_left, foot_right)]
        res = self._lib.cpw_ik_solve(self._c, *(native.pointer(a) for a in args),
                                     int(max_iterations), float(tolerance),
                                     ctypes.byref(it))  # fmt: skip
        return IKResult(qpos=self.data.qpos.copy(), residual=float(res), iterations=it.value,
                        converged=bool(res <= tolerance))  # fmt: skip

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
        args = [np.ascontiguousarray(v, dtype=float) for v in (com, foot_left, foot_right)]
        self._lib.cpw_ik_track(self._c, *(native.pointer(a) for a in args), int(iterations),
                               float(foot_left_yaw), float(foot_right_yaw))  # fmt: skip
        self._torso_yaw = torso_yaw(foot_left_yaw, foot_right_yaw)
        return self.data.qpos[7:]
