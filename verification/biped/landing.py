"""Where the biped's feet landed and how it ended its walk (simulator ground truth)."""

from __future__ import annotations

import numpy as np

from cpmodel.biped.ik import yaw_difference
from cpmodel.simulation import SimulationResult

__all__ = ["landing_errors", "landing_yaw_errors", "walk_summary"]


def _landings(result: SimulationResult) -> list[tuple[str, int, np.ndarray]]:
    """``(side, row, planned foothold (x, y[, yaw]))`` of every landed foot: the row in the
    middle of the phase after its landing (the foot is then loaded)."""
    plan = result.plan
    t = result.time
    out = []
    for i, ph in enumerate(plan.phases[1:-1], start=1):
        nxt = plan.phases[i + 1]
        k = int(np.searchsorted(t, nxt.t_start + 0.5 * nxt.duration - 1e-9))
        if k >= len(t):
            break
        for side in ("left", "right"):
            start, end = getattr(ph, f"foot_{side}_start"), getattr(ph, f"foot_{side}_end")
            if np.allclose(start, end):
                continue
            out.append((side, k, np.asarray(end, dtype=float)))
    return out


def landing_errors(result: SimulationResult) -> np.ndarray:
    """Horizontal distance of every landed foot from its planned foothold [m].

    For each step of the plan the true sole centre of the landed foot is taken at the middle
    of the following phase (the foot is then loaded), compared with the plan's foothold.
    """
    out = []
    for side, k, end in _landings(result):
        true = np.array([result[f"sole_{side}_x"][k], result[f"sole_{side}_y"][k]])
        out.append(float(np.linalg.norm(true - end[:2])))
    return np.array(out)


def landing_yaw_errors(result: SimulationResult) -> np.ndarray:
    """Yaw error of every landed foot [rad]: the true sole yaw (``sole_*_yaw``, from the site
    frame) minus the commanded one (``foot_*_yaw``, the planned foothold's yaw once the foot
    stands), wrapped to [-pi, pi], at the instants of :func:`landing_errors`."""
    return np.array([
        yaw_difference(float(result[f"sole_{side}_yaw"][k]), float(result[f"foot_{side}_yaw"][k]))
        for side, k, _end in _landings(result)
    ])  # fmt: skip


def walk_summary(run: SimulationResult) -> dict[str, object]:
    """Biped-only figures of a run: fall, landing errors [m] and yaw errors [deg], max torso
    tilt [deg], final error
    of the true COM [m], largest COM-estimate error [m], speed (``metrics.json`` keys)."""
    land = landing_errors(run)
    land_yaw = np.abs(landing_yaw_errors(run))
    max_yaw = float(np.degrees(np.max(land_yaw))) if land_yaw.size else None
    true_final = np.array([run["com_true_x"][-1], run["com_true_y"][-1]])
    return {
        "fallen": bool(run.meta.get("fallen")),
        "fall_time": run.meta.get("fall_time"),
        "landing_errors": land.tolist(),
        "max_landing_error": float(np.max(land)) if land.size else None,
        "max_landing_yaw_error_deg": max_yaw,
        "max_torso_tilt_deg": float(np.degrees(np.max(run["torso_tilt"]))),
        "final_true_com_error": float(np.linalg.norm(true_final - run.plan.rest_point)),
        "max_com_estimate_error": float(np.max(np.hypot(run["com_x"] - run["com_true_x"],
                                                         run["com_y"] - run["com_true_y"]))),
        "wall_time_s": run.meta.get("wall_time"),
        "real_time_factor": run.meta.get("real_time_factor"),
    }  # fmt: skip
