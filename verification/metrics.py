"""Metrics of a closed-loop walking run (the benchmark table of Sec. V-A).

All metrics are computed from a :class:`~cpmodel.simulation.SimulationResult` (the DESIGN.md
columns), so in-process runs and FMU co-simulations are measured by the same code.

Definitions
-----------
CP error
    :math:`\\|\\xi(t_k) - \\xi_{ref}(t_k)\\|` (Euclidean, measured CP against the plan's ideal
    CP); RMS and max over the whole run, per axis and combined.
ZMP tracking error
    real vs commanded ZMP. The command computed at :math:`t_{k-1}` is held over
    :math:`[t_{k-1}, t_k)`; the error at :math:`t_k` is
    :math:`\\|p(t_k) - p_{cmd}(t_{k-1})\\|` (zero for the ideal plant, the lag's effect
    otherwise).
ZMP margin
    signed distance to the edge of the support polygon of the phase at :math:`t_k` (> 0
    inside) of the commanded ZMP :math:`p_{cmd}(t_k)` and of the real ZMP at the end of the
    period it is held over, :math:`p(t_{k+1}^-)` (for the ideal plant this is the command
    itself; with lag it shows how far the lagging real ZMP is outside the current polygon,
    which a real foot cannot do: it would tilt).
Projection activity
    fraction of samples where the tilting avoidance changed the ZMP (case 2 or 3), and the
    number of separate episodes.
End-of-step CP error
    CP error at the end of every phase (the sample at the next phase's start time).
Mid-step CP error
    CP error at the middle of every single-support phase.
ZMP excursion
    :math:`\\|p_{cmd} - p_{ideal}\\|`: how far the command leaves the plan's ideal piecewise
    constant ZMP; max and RMS, and its peak-to-peak amplitude per axis.
Final state
    distance of the true COM (measured minus ``com_bias``) to the rest point and the COM
    speed at the last sample.
COM lag
    how much later this run's COM moves forward than a reference run's (CPT in the same
    scenario): the mean difference of the times at which the forward COM position crosses the
    midpoints between consecutive stance ankles (x = 0.05, 0.15, ... m for the benchmark),
    linearly interpolated between samples; > 0 means this run's COM moves later. ``None``
    with fewer than two steps or when a crossing is missing.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from cpmodel.gait import GaitPlan
from cpmodel.polygon import EdgeTable
from cpmodel.simulation import SimulationResult

__all__ = ["RUN_OUTCOME_COLUMNS", "RunMetrics", "RunOutcome", "com_lag", "compute_metrics",
           "phase_polygon_margins", "run_outcome"]


@dataclass(frozen=True)
class RunMetrics:
    """Summary figures of one run (SI units)."""

    rms_cp_error: float
    max_cp_error: float
    rms_cp_error_x: float
    rms_cp_error_y: float
    rms_zmp_tracking_error: float
    max_zmp_tracking_error: float
    min_zmp_margin: float
    min_zmp_cmd_margin: float
    projection_active_fraction: float
    projection_episodes: int
    cp_error_end_of_step: list[float]
    cp_error_mid_step: list[float]
    max_zmp_excursion: float
    rms_zmp_excursion: float
    zmp_cmd_peak_to_peak_x: float
    zmp_cmd_peak_to_peak_y: float
    final_com_error: float
    final_com_speed: float
    com_lag: float | None
    stable: bool

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dict."""
        return asdict(self)

    @property
    def ends_at_rest(self) -> bool:
        """|COM velocity| < 1e-3 m/s and COM within 1e-3 m of the rest point."""
        return self.final_com_speed < 1e-3 and self.final_com_error < 1e-3


def phase_polygon_margins(plan: GaitPlan, t: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Signed distance [m] of ``points[i]`` to the planned support polygon of the phase at
    ``t[i]`` (> 0 inside), vectorised (:func:`cpmodel.polygon.padded_margins`).

    Parameters
    ----------
    plan : GaitPlan
    t : ndarray, shape (N,)
        Times [s] (the phase by :meth:`GaitPlan.phase_index`).
    points : ndarray, shape (N, 2)
        Points [m].
    """
    return _edge_table(plan, np.asarray(t, dtype=float)).margins(np.asarray(points, dtype=float))


#: Edge tables kept (:func:`_edge_table`): a campaign's samples share the plan and time grid.
_EDGE_TABLES_KEPT = 4
_EDGE_TABLES: list[tuple[GaitPlan, np.ndarray, EdgeTable]] = []


def _edge_table(plan: GaitPlan, t: np.ndarray) -> EdgeTable:
    """The :class:`~cpmodel.polygon.EdgeTable` of the plan's phase polygons at the times
    ``t``, reused while the same plan object and equal times come again (the walks of a
    campaign that varies only plant quantities)."""
    for entry in _EDGE_TABLES:
        if entry[0] is plan and entry[1].shape == t.shape and np.array_equal(entry[1], t):
            return entry[2]
    verts, nv = plan.padded_polygons
    table = EdgeTable(verts, nv, plan.phase_index(t))
    _EDGE_TABLES.insert(0, (plan, t.copy(), table))
    del _EDGE_TABLES[_EDGE_TABLES_KEPT:]
    return table


def _margins(points: np.ndarray, result: SimulationResult, rows: slice) -> np.ndarray:
    return phase_polygon_margins(result.plan, result.time[rows], points)


def _crossing_times(x: np.ndarray, t: np.ndarray, levels: np.ndarray) -> np.ndarray | None:
    out = []
    for lvl in levels:
        above = np.nonzero(x >= lvl)[0]
        if len(above) == 0 or above[0] == 0:
            return None
        i = above[0]
        out.append(t[i - 1] + (lvl - x[i - 1]) / (x[i] - x[i - 1]) * (t[i] - t[i - 1]))
    return np.array(out)


def com_lag(result: SimulationResult, reference: SimulationResult) -> float | None:
    """Forward COM time lag of ``result`` behind ``reference`` [s] (see module docstring)."""
    plan = result.plan
    direction = 1.0 if plan.params.step_length >= 0 else -1.0
    xs = plan.footstep_zmp[1:-1, 0]  # stance ankles of the single-support phases
    if len(xs) < 2 or plan.params.step_length == 0:
        return None
    levels = direction * (0.5 * (xs[1:] + xs[:-1]) - plan.com_start[0])
    progress = [direction * (r["com_x"] - _bias(r)[0] - plan.com_start[0])
                for r in (result, reference)]  # fmt: skip
    a = _crossing_times(progress[0], result.time, levels)
    b = _crossing_times(progress[1], reference.time, levels)
    if a is None or b is None:
        return None
    return float(np.mean(a - b))


def _bias(result: SimulationResult) -> np.ndarray:
    plant = result.meta.get("plant")
    bias = getattr(plant, "com_bias", (0.0, 0.0))
    return np.asarray(bias, dtype=float)


def _episodes(active: np.ndarray) -> int:
    a = active.astype(int)
    return int(np.sum(np.diff(np.concatenate([[0], a])) == 1))


@dataclass(frozen=True)
class RunOutcome:
    """The few figures a campaign keeps of a run (the definitions of :class:`RunMetrics`).

    Parameters
    ----------
    max_cp_error : float
        Max CP error [m].
    first_divergence_time : float
        First sample time at which the CP error is not below the divergence limit [s]; NaN
        if never.
    min_zmp_margin : float
        :attr:`RunMetrics.min_zmp_margin` [m].
    final_com_error : float
        :attr:`RunMetrics.final_com_error` [m].
    stable : bool
        :attr:`RunMetrics.stable`.
    """

    max_cp_error: float
    first_divergence_time: float
    min_zmp_margin: float
    final_com_error: float
    stable: bool


def _cp_error(result: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    return result.xy("cp") - result.xy("cp_ref"), _cp_error_norm(result)


def _cp_error_norm(result: SimulationResult) -> np.ndarray:
    """The norm of the CP error per sample (without the (N, 2) array)."""
    dx = result["cp_x"] - result["cp_ref_x"]
    dy = result["cp_y"] - result["cp_ref_y"]
    return np.sqrt(dx * dx + dy * dy)


def _final_com_error(result: SimulationResult) -> float:
    com_true = np.array([result["com_x"][-1], result["com_y"][-1]]) - _bias(result)
    return float(np.linalg.norm(com_true - result.plan.rest_point))


def _min_zmp_margin(result: SimulationResult) -> float:
    return float(np.min(_margins(result.xy("zmp")[1:], result, slice(0, -1))))


def _stable(cp_norm: np.ndarray, divergence_limit: float) -> bool:
    return bool(np.all(np.isfinite(cp_norm))) and float(np.max(cp_norm)) < divergence_limit


#: The columns :func:`run_outcome` reads (besides ``time``): a run may record only these.
RUN_OUTCOME_COLUMNS: tuple[str, ...] = ("cp_x", "cp_y", "cp_ref_x", "cp_ref_y", "com_x", "com_y",
                                        "zmp_x", "zmp_y")


def run_outcome(result: SimulationResult, *, divergence_limit: float = 0.5) -> RunOutcome:
    """:class:`RunOutcome` of a run: the figures of :func:`compute_metrics` a campaign keeps,
    without the others (a fraction of the cost).

    Parameters
    ----------
    result : SimulationResult
    divergence_limit : float
        As :func:`compute_metrics`.
    """
    cp_norm = _cp_error_norm(result)
    over = np.flatnonzero(~(cp_norm < divergence_limit))
    return RunOutcome(
        max_cp_error=float(np.max(cp_norm)),
        first_divergence_time=float(result.time[over[0]]) if over.size else float("nan"),
        min_zmp_margin=_min_zmp_margin(result),
        final_com_error=_final_com_error(result),
        stable=_stable(cp_norm, divergence_limit),
    )


def compute_metrics(
    result: SimulationResult,
    reference: SimulationResult | None = None,
    *,
    divergence_limit: float = 0.5,
) -> RunMetrics:
    """Compute :class:`RunMetrics` of a run.

    Parameters
    ----------
    result : SimulationResult
    reference : SimulationResult, optional
        Run to measure the COM lag against (CPT nominal); ``None`` -> ``com_lag = None``.
    divergence_limit : float
        A CP error above this [m], or non-finite values, marks the run unstable.
    """
    plan = result.plan
    t = result.time
    cp_err, cp_norm = _cp_error(result)
    zmp, zmp_cmd = result.xy("zmp"), result.xy("zmp_cmd")
    track = np.linalg.norm(zmp[1:] - zmp_cmd[:-1], axis=1)
    k = plan.phase_index(t)
    zmp_ideal = plan.zmp_ideal[k]
    exc = np.linalg.norm(zmp_cmd - zmp_ideal, axis=1)
    case = result.columns.get("projection_case")
    active = (case != 1) if case is not None else np.zeros(len(t), dtype=bool)
    eos, mid = [], []
    for ph in plan.phases[:-1]:
        i_end = int(np.searchsorted(t, ph.t_end - 1e-9))
        if i_end < len(t):
            eos.append(float(cp_norm[i_end]))
        if ph.support != 0:
            i_mid = int(np.searchsorted(t, ph.t_start + 0.5 * ph.duration - 1e-9))
            if i_mid < len(t):
                mid.append(float(cp_norm[i_mid]))
    vel = np.array([result["com_vx"][-1], result["com_vy"][-1]])
    return RunMetrics(
        rms_cp_error=float(np.sqrt(np.mean(cp_norm**2))),
        max_cp_error=float(np.max(cp_norm)),
        rms_cp_error_x=float(np.sqrt(np.mean(cp_err[:, 0] ** 2))),
        rms_cp_error_y=float(np.sqrt(np.mean(cp_err[:, 1] ** 2))),
        rms_zmp_tracking_error=float(np.sqrt(np.mean(track**2))),
        max_zmp_tracking_error=float(np.max(track)),
        min_zmp_margin=_min_zmp_margin(result),
        min_zmp_cmd_margin=float(np.min(_margins(zmp_cmd, result, slice(None)))),
        projection_active_fraction=float(np.mean(active)),
        projection_episodes=_episodes(active),
        cp_error_end_of_step=eos,
        cp_error_mid_step=mid,
        max_zmp_excursion=float(np.max(exc)),
        rms_zmp_excursion=float(np.sqrt(np.mean(exc**2))),
        zmp_cmd_peak_to_peak_x=float(np.ptp(zmp_cmd[:, 0] - zmp_ideal[:, 0])),
        zmp_cmd_peak_to_peak_y=float(np.ptp(zmp_cmd[:, 1] - zmp_ideal[:, 1])),
        final_com_error=_final_com_error(result),
        final_com_speed=float(np.linalg.norm(vel)),
        com_lag=None if reference is None else com_lag(result, reference),
        stable=_stable(cp_norm, divergence_limit),
    )
