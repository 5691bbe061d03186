r"""Swing-leg impact effects of a biped run (the encircled details of Fig. 14).

:func:`impact_stats`: for every step, how long before the planned touchdown :math:`t_e` the
swing sole reaches the floor (true sole centre below :math:`z = 0`), the mean lateral deviation
of the measured from the commanded ZMP between that contact and :math:`t_e` (positive: towards
the next stance foot), the peak :math:`|p - p_{cmd}|` around the touchdown
(:math:`[t_e - 20\,ms, t_e + 50\,ms]`) against its RMS in the steady middle of the step, and
the largest CP error in the first :data:`IMPACT_CP_WINDOW` of the next step.
:func:`zmp_at_edge`: how much of a time window the ZMP spends at the foot's edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cpmodel.errors import InvalidParameterError
from cpmodel.gait import Support
from cpmodel.simulation import SimulationResult
from verification.biped.common import rms
from verification.metrics import phase_polygon_margins

__all__ = [
    "IMPACT_CP_WINDOW",
    "ImpactStats",
    "impact_stats",
    "polygon_margins",
    "touchdown_windows",
    "zmp_at_edge",
]

#: Window after a step start in which the impact's effect on the CP is measured [s].
IMPACT_CP_WINDOW = 0.2


def polygon_margins(run: SimulationResult, name: str) -> np.ndarray:
    """Signed distance [m] of ``name_x/y`` to the planned support polygon at each sample."""
    return phase_polygon_margins(run.plan, run.time, run.xy(name))


def touchdown_windows(run: SimulationResult) -> np.ndarray:
    """Samples within [t_e - 60 ms, t_e + 30 ms] of a phase switch (the early-loaded swing
    foot carries the measured ZMP out of the planned polygon there)."""
    t = run.time
    near = np.zeros(len(t), dtype=bool)
    for ph in run.plan.phases[1:]:
        near |= (t > ph.t_start - 0.06) & (t < ph.t_start + 0.03)
    return near


def zmp_at_edge(
    run: SimulationResult, t_start: float, t_end: float, *, tolerance: float = 0.005
) -> tuple[float, float]:
    """Share of the samples in ``[t_start, t_end)`` (touchdown windows excluded) with the
    commanded ZMP clipped to the support polygon's edge (projection active) and with the
    measured ZMP within ``tolerance`` [m] of the edge (or outside): how much of the time the
    foot is on the verge of rolling about its edge."""
    t = run.time
    sel = (t >= t_start) & (t < t_end) & ~touchdown_windows(run)
    if not np.any(sel):
        return 0.0, 0.0
    clipped = polygon_margins(run, "zmp_cmd")[sel] < 1e-6  # on the edge (or beyond)
    meas = polygon_margins(run, "zmp")[sel] < tolerance
    return float(np.mean(clipped)), float(np.mean(meas))


@dataclass(frozen=True)
class ImpactStats:
    r"""Swing-leg impact effects of a biped run (module docstring), one entry per step.

    ``contact_lead`` [s]: planned touchdown minus first floor contact of the swing sole;
    ``zmp_toward_middle`` [m]: mean measured-minus-commanded lateral ZMP between contact and
    planned touchdown, positive towards the next stance foot; ``zmp_peak_x/y`` [m]: max
    :math:`|p - p_{cmd}|` per axis around the touchdown; ``zmp_rms_mid_x/y`` [m]: RMS of
    :math:`p - p_{cmd}` in the middle of the steps (0.2 s after the start to 0.1 s before the
    end); ``cp_error_after_step`` [m]: max CP error in the first 0.2 s of the next phase;
    ``zmp_margin_away`` [m]: smallest margin of the measured ZMP to the planned support polygon
    outside the touchdown windows :math:`[t_e - 60\,ms, t_e + 30\,ms]` (inside them the
    early-loaded swing foot carries the ZMP out of the planned single-support polygon).
    """

    controller: str
    contact_lead: list[float]
    zmp_toward_middle: list[float]
    zmp_peak_x: list[float]
    zmp_peak_y: list[float]
    zmp_rms_mid_x: float
    zmp_rms_mid_y: float
    cp_error_after_step: list[float]
    zmp_margin_away: float


def impact_stats(run: SimulationResult) -> ImpactStats:
    """Measure the swing-leg impact effects of a biped run (see :class:`ImpactStats`)."""
    if "sole_left_z" not in run.columns:
        raise InvalidParameterError("run", run.controller, "a simulate_biped run (sole columns)")
    plan, t = run.plan, run.time
    dev = run.xy("zmp")[1:] - run.xy("zmp_cmd")[:-1]  # p(t_k) - p_cmd(t_{k-1}), as metrics
    tk = t[1:]
    err = np.linalg.norm(run.xy("cp") - run.xy("cp_ref"), axis=1)
    lead, toward, peak_x, peak_y, after = [], [], [], [], []
    mid = np.zeros(len(tk), dtype=bool)
    for ph in plan.phases[1:-1]:
        if ph.support == Support.DOUBLE:
            continue
        te = ph.t_end
        if te + 0.05 > t[-1]:
            break
        mid |= (tk >= ph.t_start + 0.2) & (tk < te - 0.1)
        swing = "right" if ph.support == Support.LEFT else "left"
        z = run[f"sole_{swing}_z"]
        near = (t > te - 0.3) & (t < te + 0.1) & (z < 0.0)
        tc = float(t[np.argmax(near)]) if np.any(near) else te
        lead.append(te - tc)
        sign = -1.0 if ph.support == Support.LEFT else 1.0  # the next foot lies on the swing side
        w = (tk >= tc) & (tk < te)
        toward.append(float(np.mean(sign * dev[w, 1])) if np.any(w) else 0.0)
        w2 = (tk >= te - 0.02) & (tk < te + 0.05)
        peak_x.append(float(np.max(np.abs(dev[w2, 0]))))
        peak_y.append(float(np.max(np.abs(dev[w2, 1]))))
        w3 = (t >= te) & (t < te + IMPACT_CP_WINDOW)
        after.append(float(np.max(err[w3])))
    margin = np.where(touchdown_windows(run), np.inf, polygon_margins(run, "zmp"))
    return ImpactStats(
        controller=run.controller.lower(), contact_lead=lead, zmp_toward_middle=toward,
        zmp_peak_x=peak_x, zmp_peak_y=peak_y,
        zmp_rms_mid_x=rms(dev[mid, 0]), zmp_rms_mid_y=rms(dev[mid, 1]),
        cp_error_after_step=after, zmp_margin_away=float(np.min(margin)),
    )  # fmt: skip
