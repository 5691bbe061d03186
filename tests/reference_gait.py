"""An independent plain-NumPy reference of the gait plan and the CP controller's targets.

This is the hand-written plan of cpwalk before the controller became one CasADi system
(commit e9e7fa2, ``cpmodel/gait.py`` and ``CapturePointController.targets``), kept here as the
second computation the tests compare :mod:`cpmodel.cp_system` with: explicit loops over the
steps, the full backward recursion (no look-ahead window), NumPy polygons
(:func:`cpmodel.polygon.convex_hull`), eq. (12)/(13) written out with ``numpy.exp``.
It is test code only; nothing in the package imports it.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from cpmodel.gait import GaitParameters
from cpmodel.polygon import convex_hull, rectangle

TIME_EPS = 1e-9


@dataclass(frozen=True)
class RefPlan:
    t_start: np.ndarray  # (n,)
    duration: np.ndarray  # (n,)
    support: np.ndarray  # (n,) 0 double, 1 left, 2 right
    cp0: np.ndarray  # (n, 2)
    eos: np.ndarray  # (n, 2)
    zmp: np.ndarray  # (n, 2)
    polygons: list[np.ndarray]
    feet_start: np.ndarray  # (n, 2, 2) [phase, left/right, xy]
    feet_end: np.ndarray
    omega: float
    swing_height: float

    @property
    def n(self) -> int:
        return len(self.t_start)


def _ideal(c0: np.ndarray, c1: np.ndarray, w: float, T: float) -> np.ndarray:
    b = np.exp(w * T)
    return (c1 - b * c0) / (1.0 - b)  # eq. (12) with dT = T


def _solution(c0: np.ndarray, zmp: np.ndarray, w: float, tau: float) -> np.ndarray:
    return zmp + np.exp(w * tau) * (c0 - zmp)  # eq. (13)


def reference_plan(p: GaitParameters) -> RefPlan:
    w = float(np.sqrt(p.gravity / p.com_height))
    half = 0.5 * p.step_width
    left, right = np.array([0.0, half]), np.array([0.0, -half])
    feet = [(left, right)]
    stance_left = []
    swing_right = p.first_swing == "right"
    for i in range(1, p.n_steps + 1):
        lf, rf = feet[-1]
        if swing_right:
            rf = np.array([i * p.step_length, -half])
            stance_left.append(True)
        else:
            lf = np.array([i * p.step_length, half])
            stance_left.append(False)
        feet.append((lf, rf))
        swing_right = not swing_right
    n = p.n_steps
    rest = 0.5 * (feet[-1][0] + feet[-1][1])

    def stance(i: int) -> np.ndarray:
        lf, rf = feet[i - 1]
        return lf if stance_left[i - 1] else rf

    def inward(i: int) -> float:
        return -1.0 if stance_left[i - 1] else 1.0

    eos = [rest.copy() for _ in range(n + 1)]
    if n > 0 and p.eos_method == "offset":
        fwd, inw = p.cp_offset
        for i in range(n):
            eos[i] = stance(i + 1) + np.array([fwd, inward(i + 1) * inw])
    elif n > 0:
        fwd, inw = p.zmp_anchor_offset
        decay = np.exp(-w * p.step_time)
        for i in range(n, 0, -1):
            anchor = stance(i) + np.array([fwd, inward(i) * inw])
            eos[i - 1] = anchor + decay * (eos[i] - anchor)
    com0 = 0.5 * (left + right)
    rows = []
    t = 0.0
    for i in range(n + 2):
        if i == 0:
            sup, T, fs, fe = 0, p.initial_ds_time, feet[0], feet[0]
            c0, c1 = com0, eos[0]
        elif i <= n:
            sup, T, fs, fe = (1 if stance_left[i - 1] else 2), p.step_time, feet[i - 1], feet[i]
            c0, c1 = eos[i - 1], eos[i]
        else:
            sup, T, fs, fe = 0, p.final_ds_time, feet[n], feet[n]
            c0, c1 = rest, rest
        if sup == 0:
            poly = convex_hull(np.vstack([rectangle(f, p.foot_length, p.foot_width) for f in fs]))
        else:
            poly = rectangle(fs[0] if sup == 1 else fs[1], p.foot_length, p.foot_width)
        zmp = _ideal(c0, c1, w, T) if i <= n else rest
        rows.append((t, T, sup, c0, c1, zmp, poly, fs, fe))
        t += T
    return RefPlan(
        t_start=np.array([r[0] for r in rows]),
        duration=np.array([r[1] for r in rows]),
        support=np.array([r[2] for r in rows]),
        cp0=np.array([r[3] for r in rows]),
        eos=np.array([r[4] for r in rows]),
        zmp=np.array([r[5] for r in rows]),
        polygons=[r[6] for r in rows],
        feet_start=np.array([np.array(r[7]) for r in rows]),
        feet_end=np.array([np.array(r[8]) for r in rows]),
        omega=w,
        swing_height=p.swing_height,
    )


def phase_of(ref: RefPlan, t: float) -> int:
    k = bisect.bisect_right(list(ref.t_start), t + TIME_EPS) - 1
    return min(max(k, 0), ref.n - 1)


def cp_ref_at(ref: RefPlan, t: float, k: int | None = None, tau: float | None = None):
    k = phase_of(ref, t) if k is None else k
    if k == ref.n - 1:
        return ref.cp0[k].copy()
    if tau is None:
        tau = min(max(t - ref.t_start[k], 0.0), ref.duration[k])
    return _solution(ref.cp0[k], ref.zmp[k], ref.omega, tau)


def targets(ref: RefPlan, t: float, mode: int, cpt_reference: int, dT: float, dT_min: float):
    """``(cp_desired, dT, cp_ref, phase)`` at ``t``."""
    k = phase_of(ref, t)
    cp_ref = cp_ref_at(ref, t, k)
    if mode == 0:
        if cpt_reference == 0:
            return cp_ref_at(ref, t + dT), dT, cp_ref, k
        tau = max(t - ref.t_start[k], 0.0) + dT
        return cp_ref_at(ref, t, k, tau), dT, cp_ref, k
    if k == ref.n - 1:
        return ref.eos[k].copy(), dT_min, cp_ref, k
    tau = max(t - ref.t_start[k], 0.0)
    return ref.eos[k].copy(), max(ref.duration[k] - tau, dT_min), cp_ref, k


def feet(ref: RefPlan, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Left and right foot (x, y, z) at ``t``: quintic blend, lift 64 h (s(1-s))^3."""
    k = phase_of(ref, t)
    s = min(max((t - ref.t_start[k]) / ref.duration[k], 0.0), 1.0)
    h = 10 * s**3 - 15 * s**4 + 6 * s**5
    lift = ref.swing_height * 64.0 * (s * (1.0 - s)) ** 3
    out = []
    for side, swinging in ((0, ref.support[k] == 2), (1, ref.support[k] == 1)):
        a, b = ref.feet_start[k, side], ref.feet_end[k, side]
        out.append(np.r_[a + h * (b - a), lift if swinging else 0.0])
    return out[0], out[1]
