"""Shared definitions of the biped analyses: the benchmark controllers, the robot's masses."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Literal

import numpy as np

from cpmodel.biped import load_biped_model
from cpmodel.errors import InvalidParameterError

__all__ = ["CONTROLLERS", "ControllerName", "biped_mass", "check_controllers", "leg_mass", "rms"]

ControllerName = Literal["cpt", "cps", "preview"]

#: The benchmark controllers, in the column order of Figs. 13/14.
CONTROLLERS: tuple[str, ...] = ("cpt", "cps", "preview")


def check_controllers(names: Iterable[str]) -> list[str]:
    """``names`` as a list, each one of :data:`CONTROLLERS` (at least one)."""
    out = []
    for n in names:
        if n not in CONTROLLERS:
            raise InvalidParameterError("controller", n, "one of " + ", ".join(CONTROLLERS))
        out.append(n)
    if not out:
        raise InvalidParameterError("controllers", list(out), "at least one of cpt, cps, preview")
    return out


def rms(a: np.ndarray) -> float:
    """Root mean square of ``a`` (nan if empty)."""
    return float(np.sqrt(np.mean(np.square(a)))) if a.size else float("nan")


def biped_mass() -> float:
    """Total mass of the reference biped [kg] (sum of the MJCF body masses)."""
    return float(np.sum(load_biped_model().body_mass))


def leg_mass() -> float:
    """Mass of one leg of the reference biped [kg] (subtree of the left hip yaw link)."""
    m = load_biped_model()
    return float(m.body_subtreemass[m.body("l_hip_yaw_link").id])
