r"""The biped's soles in the world: yaw from the MuJoCo site frames, rotated sole rectangles
and the support polygon of the actual feet.

A sole's pose is read from its site (``l_sole``/``r_sole``, the sole centre under the ankle,
axes of the foot): position :math:`s` and orientation :math:`R` (``site_xmat``). Its yaw is the
heading of the sole's x axis projected on the floor,

.. math:: \psi = \operatorname{atan2}(R_{10}, R_{00}),

exact for a flat foot and the yaw of the ZYX decomposition in general. The footprint is the
rotated rectangle of the model's sole (:data:`~cpmodel.biped.model.MODEL_FOOT_LENGTH` ×
:data:`~cpmodel.biped.model.MODEL_FOOT_WIDTH`, :func:`cpmodel.polygon.rectangle`) and the
support polygon of several feet their convex hull (:func:`cpmodel.polygon.convex_hull`); the
polygon geometry is :mod:`cpmodel.polygon`'s, nothing is re-derived here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from cpmodel.biped.model import MODEL_FOOT_LENGTH, MODEL_FOOT_WIDTH
from cpmodel.errors import InvalidParameterError
from cpmodel.polygon import convex_hull, normalize_polygon, rectangle

__all__ = ["SOLE_SITES", "sole_poses", "sole_rectangle", "sole_yaw", "support_polygon"]

#: MuJoCo site names of the sole centres (left, right).
SOLE_SITES: tuple[str, str] = ("l_sole", "r_sole")


def sole_yaw(xmat: np.ndarray) -> float:
    """Yaw of a sole frame about the vertical [rad], in :math:`(-\\pi, \\pi]`.

    Parameters
    ----------
    xmat : array_like, shape (9,) or (3, 3)
        Orientation of the sole frame in the world (MuJoCo ``site_xmat``, row-major).
    """
    r = np.asarray(xmat, dtype=float).reshape(9)
    return math.atan2(float(r[3]), float(r[0]))


def sole_poses(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Poses of the two soles from the current kinematics of ``data``.

    Parameters
    ----------
    model : mujoco.MjModel
        The biped (:func:`~cpmodel.biped.model.load_biped_model`).
    data : mujoco.MjData
        With its kinematics computed (``mj_kinematics`` or a physics step).

    Returns
    -------
    ndarray, shape (2, 4)
        Rows left, right: sole centre ``x, y, z`` [m] and :func:`sole_yaw` [rad].
    """
    out = np.empty((2, 4))
    for i, name in enumerate(SOLE_SITES):
        sid = model.site(name).id
        out[i, 0:3] = data.site_xpos[sid]
        out[i, 3] = sole_yaw(data.site_xmat[sid])
    return out


def sole_rectangle(center: np.ndarray, yaw: float) -> np.ndarray:
    """CCW footprint (4, 2) of the model's sole centred at ``center`` (x, y[, z]) [m],
    rotated by ``yaw`` [rad] (:func:`cpmodel.polygon.rectangle`)."""
    return rectangle(center, MODEL_FOOT_LENGTH, MODEL_FOOT_WIDTH, yaw)


def support_polygon(poses: Sequence[np.ndarray] | np.ndarray) -> np.ndarray:
    """Support polygon of the feet with the given poses: hull of their rotated soles.

    Parameters
    ----------
    poses : array_like, shape (K, 3) or (K, 4), K in {1, 2}
        Rows ``x, y[, z], yaw`` of the feet in contact (e.g. rows of :func:`sole_poses`);
        the last column is the yaw [rad].

    Returns
    -------
    ndarray, shape (V, 2)
        CCW vertices [m] (4 for one foot, 4 to 8 for two).
    """
    try:
        arr = np.array(poses, dtype=float)
    except (TypeError, ValueError):
        arr = np.empty(0)
    if arr.ndim != 2 or arr.shape[0] not in (1, 2) or arr.shape[1] not in (3, 4):
        raise InvalidParameterError("poses", poses, "1 or 2 rows (x, y[, z], yaw)")
    rects = [sole_rectangle(row[:2], float(row[-1])) for row in arr]
    if len(rects) == 1:
        return normalize_polygon(rects[0], "poses")
    return convex_hull(np.vstack(rects))
