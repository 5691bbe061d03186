r"""The paper's walking benchmark on the multibody biped (Sec. V, Fig. 14 vs. Fig. 13).

``cpwalk biped`` runs :func:`run_biped_bench`: the benchmark plan (5 steps of 10 cm, 0.8 s per
step, come to rest) with CPT, CPS and preview control on the MuJoCo biped
(:func:`cpmodel.biped.simulate_biped`), next to the same controllers on the LIP
(the ``LipPlant`` FMU through :func:`fmu.cosim.run_cosim`), and writes ``report.md``,
``metrics.json``, ``figures/*.png`` and ``csv/*.csv`` (DESIGN.md schema).

What is computed
----------------
Metrics
    :func:`verification.metrics.compute_metrics` of every biped run and every LIP run (CP error
    against :math:`\xi_{ref}`, ZMP tracking measured vs. commanded, ZMP margins, end-of-step
    and mid-step CP errors, ZMP amplitude, final state, COM lag behind CPT), plus the
    biped-only figures: landing error of every foot (:func:`cpmodel.biped.landing_errors`),
    max torso tilt, final error of the *true* (simulator) COM.
Swing-leg impact (the encircled details of Fig. 14)
    :func:`impact_stats`: for every step, how long before the planned touchdown :math:`t_e`
    the swing sole reaches the floor (true sole centre below :math:`z = 0`), the mean
    lateral deviation of the measured from the commanded ZMP between that contact and
    :math:`t_e` (positive: towards the next stance foot, "towards the middle"), the peak
    :math:`|p - p_{cmd}|` around the touchdown (:math:`[t_e - 20\,ms, t_e + 50\,ms]`) against
    its RMS in the steady middle of the step, and the largest CP error in the first 0.2 s of
    the next step.
Model-based-design loop (:func:`identify_lag`, :func:`lip_prediction`)
    1. Identify the biped's ZMP lag :math:`T` of eq. (24), :math:`T\dot p = p_{cmd} - p`,
       from the commanded to the measured ZMP (:func:`cpmodel.biped.identify_zmp_lag`,
       output-error fit, :math:`r^2` of the simulated first-order response).
    2. Feed it into the analytic verification of Sec. IV: the stability margin
       :math:`1/\omega - T` (the loop (26) is stable iff :math:`T < 1/\omega`), the critical
       :math:`dT_{crit} = \frac{2}{\omega}\ln\frac{1+\omega T}{1-\omega T}` (28) against the
       controller's dT, the poles of (26) and the loop margins
       (:mod:`verification.analysis`).
    3. Run the ``LipPlant`` FMU with the identified :math:`T` (and with :math:`T = 0`) under
       the same controller and compare with the biped: RMS difference of the COM and the CP
       (x and y) over the same time window.
    This is done at the default ZMP-feedback gain :math:`k_z = 3` of the biped's
    position-based ZMP controller and, as a sweep, at lower gains down to :math:`k_z = 0`
    (pure feed-forward ZMP control), where the robot falls: a run that falls is identified on
    the first seconds only, :math:`[0, \min(2.4\,s, t_{fall} - 0.5\,s)]` (initial double
    support and the first two steps), and compared with the LIP on the same window.
Push recovery (:func:`push_recovery`)
    For each controller and each :data:`PUSH_CASES` entry, the largest force held for 0.1 s at
    the torso in the middle of a single-support phase that the walking robot survives
    (:func:`cpmodel.biped.find_max_push`: bisection, survival = the whole plan plus 1 s
    without ``fallen``); reported as force and impulse.
    :func:`push_response` then runs every controller under one common push (1.5 x CPT's
    forward limit) and measures how much of the rest of the step its commanded and measured
    ZMP spend at the foot's edge (:func:`zmp_at_edge`), which explains the ranking.
Rendering (:func:`render_biped`)
    A GIF and key frames of a walk, rendered offscreen (EGL/OSMesa) by
    :mod:`cpmodel.render`.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from tqdm import tqdm

from cpmodel._validation import check_nonnegative, check_positive, check_positive_int
from cpmodel.biped import (
    BipedParameters,
    ZmpLagFit,
    find_max_push,
    identify_zmp_lag,
    landing_errors,
    load_biped_model,
    simulate_biped,
)
from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitParameters, GaitPlan, Support, default_gait
from cpmodel.plant import LipPlantParameters
from cpmodel.polygon import polygon_margin
from cpmodel.render import Camera, RenderOutput
from cpmodel.simulation import PushProfile, SimulationResult, simulate_cp, simulate_preview
from verification.analysis import (
    LoopMargins,
    closed_loop_poles,
    critical_dT,
    is_stable,
    loop_margins,
)
from verification.metrics import RunMetrics, compute_metrics

__all__ = [
    "CONTROLLERS",
    "FALLEN_WINDOW",
    "PUSH_CASES",
    "BipedBenchResult",
    "ImpactStats",
    "LagIdentification",
    "LipPrediction",
    "PushCase",
    "PushRecovery",
    "PushResponse",
    "biped_findings",
    "biped_mass",
    "first_order_zmp",
    "identification_window",
    "identify_lag",
    "impact_stats",
    "lip_prediction",
    "push_recovery",
    "push_response",
    "render_biped",
    "run_biped_bench",
    "run_lip",
    "write_biped_report",
    "zmp_at_edge",
]

ControllerName = Literal["cpt", "cps", "preview"]
LipBackend = Literal["fmu", "inprocess"]

#: The benchmark controllers, in the column order of Figs. 13/14.
CONTROLLERS: tuple[str, ...] = ("cpt", "cps", "preview")
#: Identification window of a run that falls: at most this long from t = 0 [s] (initial
#: double support and the first two steps of the benchmark plan) ...
FALLEN_WINDOW = 2.4
#: ... and ending at least this long before the fall [s].
FALL_GUARD = 0.5
#: ZMP-feedback gains k_z of the lag sweep (the first is the biped's default).
ZMP_FEEDBACK_SWEEP: tuple[float, ...] = (3.0, 2.0, 1.0, 0.0)
#: Length of the push [s] (the issue: "force impulse over 0.1 s").
PUSH_DURATION = 0.1
#: Window after a step start in which the impact's effect on the CP is measured [s].
IMPACT_CP_WINDOW = 0.2


# ------------------------------------------------------------------------------ helpers
def _check_controllers(names: Iterable[str]) -> list[str]:
    out = []
    for n in names:
        if n not in CONTROLLERS:
            raise InvalidParameterError("controller", n, "one of " + ", ".join(CONTROLLERS))
        out.append(n)
    if not out:
        raise InvalidParameterError("controllers", list(out), "at least one of cpt, cps, preview")
    return out


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a)))) if a.size else float("nan")


def biped_mass() -> float:
    """Total mass of the reference biped [kg] (sum of the MJCF body masses)."""
    return float(np.sum(load_biped_model().body_mass))


def _leg_mass() -> float:
    """Mass of one leg of the reference biped [kg] (subtree of the left hip yaw link)."""
    m = load_biped_model()
    return float(m.body_subtreemass[m.body("l_hip_yaw_link").id])


def _jsonable(obj: object) -> object:
    """Strict-JSON form: dataclasses/arrays/tuples converted, non-finite floats -> None."""
    if hasattr(obj, "__dataclass_fields__") and not isinstance(obj, type):
        return _jsonable(asdict(obj))  # type: ignore[call-overload]
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, bool | int | str) or obj is None:
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, complex):
        return [_jsonable(obj.real), _jsonable(obj.imag)]
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


# ------------------------------------------------------------------------------ LIP runs
def run_lip(
    controller: ControllerName,
    plan: GaitPlan,
    zmp_lag: float = 0.0,
    *,
    backend: LipBackend = "fmu",
    fmu_dir: str | Path | None = None,
    extra_time: float = 0.0,
    mass: float | None = None,
) -> SimulationResult:
    """One controller on the LIP with ZMP lag ``zmp_lag`` [s] (eq. 24).

    Parameters
    ----------
    controller : {"cpt", "cps", "preview"}
    plan : GaitPlan
    zmp_lag : float
        T [s], in [0, 1].
    backend : {"fmu", "inprocess"}
        ``"fmu"``: the ``LipPlant`` FMU with the controller FMU through
        :func:`fmu.cosim.run_cosim` (needs ``fmu_dir`` with the built FMUs);
        ``"inprocess"``: :func:`cpmodel.simulation.simulate_cp` / ``simulate_preview``
        (the same computation, equal to round-off).
    fmu_dir : path, optional
        Directory of ``CapturePointController.fmu``, ``PreviewController.fmu`` and
        ``LipPlant.fmu`` (backend ``"fmu"``).
    extra_time : float
        Simulated time after the plan [s].
    mass : float, optional
        Plant mass [kg] (only scales pushes); default :func:`biped_mass`.
    """
    _check_controllers([controller])
    check_nonnegative(extra_time, "extra_time", "s")
    p = plan.params
    plant = LipPlantParameters(com_height=p.com_height, gravity=p.gravity, zmp_lag=float(zmp_lag),
                               mass=biped_mass() if mass is None else mass)  # fmt: skip
    if backend == "fmu":
        if fmu_dir is None:
            raise InvalidParameterError("fmu_dir", None, "a directory with the built FMUs")
        from fmu.cosim import run_cosim

        return run_cosim(controller, fmu_dir, plan=plan, plant=plant, extra_time=extra_time)
    if backend != "inprocess":
        raise InvalidParameterError("backend", backend, "'fmu' or 'inprocess'")
    if controller == "preview":
        return simulate_preview(plan, plant=plant, extra_time=extra_time)
    mode = ControlMode.CPT if controller == "cpt" else ControlMode.CPS
    return simulate_cp(plan, mode, plant=plant, extra_time=extra_time)


# ------------------------------------------------------------------------------ MBD loop
def first_order_zmp(cmd: np.ndarray, p0: float, T: float, Ts: float) -> np.ndarray:
    r"""Response of the ZMP lag (24) to a held command, by the exact ZOH recurrence.

    .. math:: p_{k+1} = a\,p_k + (1 - a)\,p_{cmd,k}, \quad a = e^{-T_s/T}, \quad p_0 = p0

    (``T = 0``: :math:`p_{k+1} = p_{cmd,k}`). ``cmd`` [m], ``T`` and ``Ts`` [s].
    """
    c = np.asarray(cmd, dtype=float)
    a = math.exp(-Ts / T) if T > 0.0 else 0.0
    out = np.empty_like(c)
    p = float(p0)
    for k in range(len(c)):
        out[k] = p
        p = a * p + (1.0 - a) * c[k]
    return out


@dataclass(frozen=True)
class LagIdentification:
    """Identified ZMP lag of one biped run and what the analysis of Sec. IV makes of it.

    Attributes
    ----------
    controller : str
    zmp_feedback : float
        ZMP-error gain :math:`k_z` of the biped's ZMP controller [-].
    t_min, t_max : float
        Identification window [s].
    fall_time : float or None
        When the biped fell [s] (None: it walked).
    fit : ZmpLagFit
        The first-order fit (``T``, per-axis ``T_x``/``T_y`` [s], ``r_squared``,
        ``rms_residual`` [m]).
    omega : float
        LIP frequency [1/s].
    dT : float
        dT of the CP law the analysis is evaluated at [s] (CPT's dT; CPS: its ``dT_min``,
        the highest-gain end of its range; preview: CPT's dT, for comparison).
    lag_limit : float
        :math:`1/\\omega` [s]: the loop (26) is stable iff :math:`T < 1/\\omega`.
    lag_margin : float
        :math:`1/\\omega - T` [s].
    dT_crit : float
        Eq. (28) at the identified T [s]; the poles of (26) are real iff dT > dT_crit.
    poles : list of (float, float)
        (Re, Im) of the poles of (26) (or (15) if T = 0) at (omega, dT, T) [1/s].
    stable : bool
        :func:`verification.analysis.is_stable` at (omega, dT, T).
    margins : LoopMargins
        :func:`verification.analysis.loop_margins` at (omega, dT, T).
    """

    controller: str
    zmp_feedback: float
    t_min: float
    t_max: float
    fall_time: float | None
    fit: ZmpLagFit
    omega: float
    dT: float
    lag_limit: float
    lag_margin: float
    dT_crit: float
    poles: list[tuple[float, float]]
    stable: bool
    margins: LoopMargins

    @property
    def real_poles(self) -> bool:
        """dT > dT_crit: no overshoot of the CP and ZMP (Sec. IV)."""
        return self.dT > self.dT_crit


def identification_window(run: SimulationResult) -> tuple[float, float]:
    """``(t_min, t_max)`` used to identify the lag of ``run`` [s].

    The whole run if the robot walked; else :math:`[0, \\min(` :data:`FALLEN_WINDOW`
    :math:`, t_{fall} -` ``FALL_GUARD`` :math:`)]`, the first seconds before the fall.
    """
    fall = run.meta.get("fall_time")
    if fall is None:
        return 0.0, float(run.time[-1])
    return 0.0, float(min(FALLEN_WINDOW, float(fall) - FALL_GUARD))  # type: ignore[arg-type]


def identify_lag(
    run: SimulationResult,
    *,
    t_min: float | None = None,
    t_max: float | None = None,
    dT: float | None = None,
) -> LagIdentification:
    """Identify the ZMP lag of a biped run and evaluate the CP loop (26) with it.

    Parameters
    ----------
    run : SimulationResult
        A :func:`~cpmodel.biped.simulate_biped` run.
    t_min, t_max : float, optional
        Window [s]; default :func:`identification_window`.
    dT : float, optional
        dT of the analysed CP law [s]; default CPT's ``dT`` (CPS: ``dT_min``) of the plan.
    """
    w0, w1 = identification_window(run)
    a = w0 if t_min is None else float(t_min)
    b = w1 if t_max is None else float(t_max)
    fit = identify_zmp_lag(run, t_min=a, t_max=b)
    p = run.plan.params
    omega = run.plan.omega
    d = (p.dT_min if run.controller.lower() == "cps" else p.dT) if dT is None else float(dT)
    check_positive(d, "dT", "s")
    T = max(0.0, float(fit.T))
    plant = run.meta.get("plant")
    kz = float(getattr(plant, "zmp_feedback", float("nan")))
    fall = run.meta.get("fall_time")
    poles = closed_loop_poles(omega, d, T)
    return LagIdentification(
        controller=run.controller.lower(), zmp_feedback=kz, t_min=a, t_max=b,
        fall_time=None if fall is None else float(fall),  # type: ignore[arg-type]
        fit=fit, omega=omega, dT=d, lag_limit=1.0 / omega, lag_margin=1.0 / omega - T,
        dT_crit=critical_dT(omega, T),
        poles=[(float(z.real), float(z.imag)) for z in poles],
        stable=is_stable(omega, d, T), margins=loop_margins(omega, d, T),
    )  # fmt: skip


@dataclass(frozen=True)
class LipPrediction:
    """How well the LIP (``LipPlant`` FMU) with lag ``zmp_lag`` predicts a biped run.

    RMS [m] of biped minus LIP over ``[0, t_max]``, of the COM (the biped's estimated COM,
    what the controller sees, ``com_*``; and the simulator's true COM, ``true_com_*``) and
    the CP, per axis and as the Euclidean norm; ``max_*`` are the largest Euclidean
    differences [m].
    """

    controller: str
    zmp_feedback: float
    zmp_lag: float
    label: str
    t_max: float
    rms_com_x: float
    rms_com_y: float
    rms_cp_x: float
    rms_cp_y: float
    rms_com: float
    rms_cp: float
    rms_true_com: float
    max_com: float
    max_cp: float


def lip_prediction(
    biped: SimulationResult, lip: SimulationResult, *, t_max: float | None = None,
    label: str = "",
) -> LipPrediction:  # fmt: skip
    """Compare a biped run with a LIP run of the same controller and plan (see
    :class:`LipPrediction`); both must share the time grid (the shorter run sets the end)."""
    n = min(len(biped.time), len(lip.time))
    if n < 2 or not np.allclose(biped.time[:n], lip.time[:n], atol=1e-9):
        raise InvalidParameterError("lip", lip.controller, "a run on the biped run's time grid")
    end = float(biped.time[n - 1]) if t_max is None else float(t_max)
    sel = biped.time[:n] <= end + 1e-9
    d_com = (biped.xy("com")[:n] - lip.xy("com")[:n])[sel]
    d_cp = (biped.xy("cp")[:n] - lip.xy("cp")[:n])[sel]
    if "com_true_x" in biped.columns:
        true = np.column_stack([biped["com_true_x"], biped["com_true_y"]])[:n][sel]
        d_true = true - lip.xy("com")[:n][sel]
    else:
        d_true = d_com
    lag = float(getattr(lip.meta.get("plant"), "zmp_lag", float("nan")))
    kz = float(getattr(biped.meta.get("plant"), "zmp_feedback", float("nan")))
    return LipPrediction(
        controller=biped.controller.lower(), zmp_feedback=kz, zmp_lag=lag, label=label,
        t_max=end, rms_com_x=_rms(d_com[:, 0]), rms_com_y=_rms(d_com[:, 1]),
        rms_cp_x=_rms(d_cp[:, 0]), rms_cp_y=_rms(d_cp[:, 1]),
        rms_com=_rms(np.linalg.norm(d_com, axis=1)), rms_cp=_rms(np.linalg.norm(d_cp, axis=1)),
        rms_true_com=_rms(np.linalg.norm(d_true, axis=1)),
        max_com=float(np.max(np.linalg.norm(d_com, axis=1))),
        max_cp=float(np.max(np.linalg.norm(d_cp, axis=1))),
    )  # fmt: skip


# ------------------------------------------------------------------------------ impacts
def _polygon_margins(run: SimulationResult, name: str) -> np.ndarray:
    """Signed distance [m] of ``name_x/y`` to the planned support polygon at each sample."""
    plan, t = run.plan, run.time
    k = plan.phase_index(t)
    pts = run.xy(name)
    out = np.full(len(t), np.inf)
    for i, ph in enumerate(plan.phases):
        rows = k == i
        if np.any(rows):
            out[rows] = polygon_margin(pts[rows], ph.polygon)
    return out


def _touchdown_windows(run: SimulationResult) -> np.ndarray:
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
    sel = (t >= t_start) & (t < t_end) & ~_touchdown_windows(run)
    if not np.any(sel):
        return 0.0, 0.0
    clipped = _polygon_margins(run, "zmp_cmd")[sel] < 1e-6  # on the edge (or beyond)
    meas = _polygon_margins(run, "zmp")[sel] < tolerance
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
    margin = np.where(_touchdown_windows(run), np.inf, _polygon_margins(run, "zmp"))
    return ImpactStats(
        controller=run.controller.lower(), contact_lead=lead, zmp_toward_middle=toward,
        zmp_peak_x=peak_x, zmp_peak_y=peak_y,
        zmp_rms_mid_x=_rms(dev[mid, 0]), zmp_rms_mid_y=_rms(dev[mid, 1]),
        cp_error_after_step=after, zmp_margin_away=float(np.min(margin)),
    )  # fmt: skip


# ------------------------------------------------------------------------------ pushes
@dataclass(frozen=True)
class PushCase:
    """A push of the search: ``direction`` axis (+x or +y) in the middle of ``phase``."""

    name: str
    direction: Literal["x", "y"]
    phase: int
    description: str


#: The push cases of the report (phase indices of the benchmark plan: 2 = right support of
#: step 2, 3 = left support of step 3).
PUSH_CASES: tuple[PushCase, ...] = (
    PushCase("forward", "x", 2, "+x (forward), right-foot support (step 2)"),
    PushCase("sideways_to_swing", "y", 2,
             "+y (sideways, towards the swing foot), right-foot support (step 2)"),
    PushCase("sideways_outward", "y", 3,
             "+y (sideways, outwards over the stance foot), left-foot support (step 3)"),
)  # fmt: skip


@dataclass(frozen=True)
class PushRecovery:
    """Result of one push search.

    ``force`` [N] is the largest force held over ``duration`` [s] from ``t_start`` [s] that
    the robot survived, ``first_failing`` the smallest force it did not survive (None if
    even ``high`` was survived), ``impulse = force * duration`` [N s]; ``trials`` the
    ``(force, survived)`` pairs in search order; ``wall_time`` [s].
    """

    controller: str
    case: str
    direction: str
    description: str
    t_start: float
    duration: float
    force: float
    first_failing: float | None
    impulse: float
    tolerance: float
    trials: list[tuple[float, bool]]
    wall_time: float


def _push_case(name: str | PushCase) -> PushCase:
    if isinstance(name, PushCase):
        return name
    for c in PUSH_CASES:
        if c.name == name:
            return c
    names = ", ".join(c.name for c in PUSH_CASES)
    raise InvalidParameterError("push case", name, f"one of {names}")


def _push_job(
    params: GaitParameters, controller: str, case: PushCase, tolerance: float, high: float,
) -> PushRecovery:  # fmt: skip
    plan = GaitPlan.from_parameters(params)
    if case.phase >= plan.n_phases - 1 or plan.phases[case.phase].support == Support.DOUBLE:
        raise InvalidParameterError(
            "push case", case.name, f"a single-support phase of the plan (phase {case.phase})"
        )
    ph = plan.phases[case.phase]
    t0 = ph.t_start + 0.5 * ph.duration - 0.5 * PUSH_DURATION
    wall = time.perf_counter()
    force, trials = find_max_push(
        plan, controller, direction=case.direction, t_start=t0,  # type: ignore[arg-type]
        duration=PUSH_DURATION, high=high, tolerance=tolerance,
    )  # fmt: skip
    failing = [f for f, ok in trials if not ok and f > force]
    return PushRecovery(
        controller=controller, case=case.name, direction=case.direction,
        description=case.description, t_start=t0, duration=PUSH_DURATION, force=float(force),
        first_failing=min(failing) if failing else None, impulse=float(force) * PUSH_DURATION,
        tolerance=tolerance, trials=[(float(f), bool(ok)) for f, ok in trials],
        wall_time=time.perf_counter() - wall,
    )  # fmt: skip


def push_recovery(
    plan: GaitPlan | None = None,
    controllers: Sequence[str] = CONTROLLERS,
    cases: Sequence[str | PushCase] = PUSH_CASES,
    *,
    tolerance: float = 2.5,
    high: float = 400.0,
    workers: int | None = None,
    progress: bool = False,
) -> list[PushRecovery]:
    """Largest survivable push for every (controller, case), by bisection.

    Parameters
    ----------
    plan : GaitPlan, optional
        Default :func:`~cpmodel.gait.default_gait`.
    controllers : sequence of str
    cases : sequence of str or PushCase
        Names of :data:`PUSH_CASES` or custom cases.
    tolerance : float
        Bisection tolerance on the force [N].
    high : float
        Upper end of the search [N] (the lower end is 0 N).
    workers : int, optional
        Parallel processes (default: the number of CPUs, at most the number of searches);
        1 runs in this process.
    progress : bool
        tqdm progress bar.
    """
    plan = plan if plan is not None else default_gait()
    ctrls = _check_controllers(controllers)
    cs = [_push_case(c) for c in cases]
    tol = check_positive(tolerance, "tolerance", "N")
    hi = check_positive(high, "high", "N")
    jobs = [(c, k) for k in cs for c in ctrls]
    n_work = min(len(jobs), os.cpu_count() or 1) if workers is None else workers
    check_positive_int(n_work, "workers")
    bar = tqdm(total=len(jobs), desc="push recovery", unit="search", disable=not progress)
    out: dict[tuple[str, str], PushRecovery] = {}
    try:
        if n_work == 1:
            for c, k in jobs:
                bar.set_postfix_str(f"{c}/{k.name}")
                out[(c, k.name)] = _push_job(plan.params, c, k, tol, hi)
                bar.update()
        else:
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=n_work, mp_context=ctx) as pool:
                futs = {pool.submit(_push_job, plan.params, c, k, tol, hi): (c, k.name)
                        for c, k in jobs}  # fmt: skip
                for fut in as_completed(futs):
                    out[futs[fut]] = fut.result()
                    bar.set_postfix_str("/".join(futs[fut]))
                    bar.update()
    finally:
        bar.close()
    return [out[(c, k.name)] for c, k in jobs]


@dataclass(frozen=True)
class PushResponse:
    """One controller under one push of a common size (why some controllers fall earlier).

    Over the rest of the pushed phase (push start to phase end, touchdown windows
    excluded): ``cmd_at_edge`` share of samples with the commanded ZMP clipped to the foot's
    edge, ``meas_at_edge`` share with the measured ZMP within 5 mm of the edge;
    ``cp_error_at_step_end`` [m] the CP error at the end of the phase; ``fall_time`` [s].
    """

    controller: str
    case: str
    force: float
    fallen: bool
    fall_time: float | None
    cmd_at_edge: float
    meas_at_edge: float
    cp_error_at_step_end: float


def push_response(
    plan: GaitPlan, controller: ControllerName, case: str | PushCase, force: float
) -> PushResponse:
    """Simulate ``controller`` under the push ``case`` with ``force`` [N] for 0.1 s and measure
    how much of the rest of the step its ZMP spends at the foot's edge (:class:`PushResponse`)."""
    k = _push_case(case)
    _check_controllers([controller])
    ph = plan.phases[k.phase]
    t0 = ph.t_start + 0.5 * ph.duration - 0.5 * PUSH_DURATION
    f = (force, 0.0) if k.direction == "x" else (0.0, force)
    run = simulate_biped(plan, controller, push=PushProfile(f, t0, PUSH_DURATION),
                         extra_time=1.0, record_qpos=False)  # fmt: skip
    cmd, meas = zmp_at_edge(run, t0, ph.t_end)
    err = np.linalg.norm(run.xy("cp") - run.xy("cp_ref"), axis=1)
    i_end = min(int(np.searchsorted(run.time, ph.t_end - 1e-9)), len(err) - 1)
    fall = run.meta.get("fall_time")
    return PushResponse(
        controller=controller, case=k.name, force=float(force), fallen=bool(run.meta["fallen"]),
        fall_time=None if fall is None else float(fall),  # type: ignore[arg-type]
        cmd_at_edge=cmd, meas_at_edge=meas, cp_error_at_step_end=float(err[i_end]),
    )  # fmt: skip


# ------------------------------------------------------------------------------ rendering
def _key_times(run: SimulationResult, n: int) -> np.ndarray:
    """Start, the middles of the single-support phases, the end (``n`` of them, spread)."""
    t = run.time
    mids = [ph.t_start + 0.5 * ph.duration for ph in run.plan.phases
            if ph.support != Support.DOUBLE and ph.t_start + 0.5 * ph.duration < t[-1]]  # fmt: skip
    cand = [float(t[0]), *mids, float(t[-1])]
    if len(cand) <= n:
        return np.array(cand)
    idx = np.unique(np.linspace(0, len(cand) - 1, n).round().astype(int))
    return np.array([cand[i] for i in idx])


def render_biped(
    run: SimulationResult,
    directory: str | Path,
    *,
    fps: float = 15.0,
    width: int = 320,
    height: int = 240,
    camera: Camera = "front_oblique",
    n_key_frames: int = 6,
    prefix: str | None = None,
) -> RenderOutput:
    """GIF and key-frame PNGs of a biped run, rendered offscreen (:mod:`cpmodel.render`).

    Frames are the run's ``qpos`` subsampled to ``fps`` [1/s]; the key frames are the start,
    the middle of single-support phases and the end (``n_key_frames`` in all). Files:
    ``<prefix>.gif`` and ``<prefix>_t<ms>ms.png`` in ``directory`` (``prefix`` default
    ``biped_<controller>``).
    """
    from cpmodel.render import available_backend, render_frames, write_gif, write_key_frames

    qpos = run.meta.get("qpos")
    if qpos is None:
        raise InvalidParameterError("run", run.controller,
                                    "a simulate_biped run with record_qpos=True")  # fmt: skip
    q = np.asarray(qpos)
    f = check_positive(fps, "fps", "1/s")
    n_key = check_positive_int(n_key_frames, "n_key_frames")
    step = max(1, round(1.0 / (f * run.Ts)))
    idx = np.arange(0, len(run.time), step)
    keys = _key_times(run, n_key)
    kidx = np.searchsorted(run.time, keys - 1e-9).clip(0, len(run.time) - 1)
    backend = available_backend()
    frames = render_frames(np.vstack([q[idx], q[kidx]]), width=width, height=height,
                           camera=camera, backend=backend)  # fmt: skip
    name = prefix or f"biped_{run.controller.lower()}"
    out = Path(directory)
    gif = write_gif(frames[: len(idx)], out / f"{name}.gif", fps=1.0 / (step * run.Ts))
    pngs = write_key_frames(frames[len(idx) :], run.time[kidx], out, prefix=name)
    return RenderOutput(gif=gif, key_frames=pngs, backend=str(backend), n_frames=len(idx))


# ------------------------------------------------------------------------------ the bench
@dataclass
class BipedBenchResult:
    """Everything :func:`run_biped_bench` computed.

    ``runs``: biped runs at the default ZMP feedback, by controller; ``lip_runs``: LIP runs
    by (controller, label) with label ``"T0"`` (ideal, the Fig. 13 reference) and ``"Tid"``
    (identified lag); ``sweep_runs``: biped runs by (controller, k_z) of the lag sweep
    (including the default gain); ``metrics`` / ``lip_metrics``: by controller (the LIP one
    of the ``"T0"`` runs); ``biped_extras``: landing errors, tilt, true final COM, speed.
    """

    plan: GaitPlan
    quick: bool = False
    runs: dict[str, SimulationResult] = field(default_factory=dict)
    lip_runs: dict[tuple[str, str], SimulationResult] = field(default_factory=dict)
    sweep_runs: dict[tuple[str, float], SimulationResult] = field(default_factory=dict)
    metrics: dict[str, RunMetrics] = field(default_factory=dict)
    lip_metrics: dict[str, RunMetrics] = field(default_factory=dict)
    lip_tid_metrics: dict[str, RunMetrics] = field(default_factory=dict)
    biped_extras: dict[str, dict[str, object]] = field(default_factory=dict)
    impacts: dict[str, ImpactStats] = field(default_factory=dict)
    lags: list[LagIdentification] = field(default_factory=list)
    predictions: list[LipPrediction] = field(default_factory=list)
    pushes: list[PushRecovery] = field(default_factory=list)
    push_responses: list[PushResponse] = field(default_factory=list)
    render: RenderOutput | None = None
    render_note: str = ""
    lip_backend: str = "fmu"
    timings: dict[str, float] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)

    def lag(self, controller: str, zmp_feedback: float) -> LagIdentification:
        """The identification of (controller, k_z)."""
        for x in self.lags:
            if x.controller == controller and x.zmp_feedback == zmp_feedback:
                return x
        raise KeyError((controller, zmp_feedback))

    def prediction(self, controller: str, zmp_feedback: float, label: str) -> LipPrediction:
        """The LIP prediction of (controller, k_z, ``"Tid"``/``"T0"``)."""
        for x in self.predictions:
            if (x.controller, x.zmp_feedback, x.label) == (controller, zmp_feedback, label):
                return x
        raise KeyError((controller, zmp_feedback, label))

    def to_dict(self) -> dict[str, object]:
        """Strict-JSON-ready summary (``metrics.json``; non-finite values become null)."""
        p = self.plan.params
        lag_rows = []
        for x in self.lags:
            d = asdict(x)
            d["margins"] = x.margins.to_dict()
            d["real_poles"] = x.real_poles
            lag_rows.append(d)
        return _jsonable({
            "plan": {k: getattr(p, k) for k in p.__dataclass_fields__},
            "omega": self.plan.omega,
            "quick": self.quick,
            "lip_backend": self.lip_backend,
            "biped": {c: {**m.to_dict(), **self.biped_extras.get(c, {})}
                      for c, m in self.metrics.items()},
            "lip": {c: m.to_dict() for c, m in self.lip_metrics.items()},
            "lip_identified_lag": {c: m.to_dict() for c, m in self.lip_tid_metrics.items()},
            "impacts": {c: asdict(s) for c, s in self.impacts.items()},
            "zmp_lag_identification": lag_rows,
            "lip_prediction": [asdict(x) for x in self.predictions],
            "push_recovery": [asdict(x) for x in self.pushes],
            "push_response": [asdict(x) for x in self.push_responses],
            "findings": biped_findings(self),
            "render": None if self.render is None else {
                "gif": str(self.render.gif), "key_frames": [str(k) for k in self.render.key_frames],
                "backend": self.render.backend, "n_frames": self.render.n_frames},
            "render_note": self.render_note,
            "timings_s": self.timings,
        })  # type: ignore[return-value]  # fmt: skip


def _biped_extras(run: SimulationResult) -> dict[str, object]:
    land = landing_errors(run)
    true_final = np.array([run["com_true_x"][-1], run["com_true_y"][-1]])
    return {
        "fallen": bool(run.meta.get("fallen")),
        "fall_time": run.meta.get("fall_time"),
        "landing_errors": land.tolist(),
        "max_landing_error": float(np.max(land)) if land.size else None,
        "max_torso_tilt_deg": float(np.degrees(np.max(run["torso_tilt"]))),
        "final_true_com_error": float(np.linalg.norm(true_final - run.plan.rest_point)),
        "max_com_estimate_error": float(np.max(np.hypot(run["com_x"] - run["com_true_x"],
                                                         run["com_y"] - run["com_true_y"]))),
        "wall_time_s": run.meta.get("wall_time"),
        "real_time_factor": run.meta.get("real_time_factor"),
    }  # fmt: skip


def run_biped_bench(
    out_dir: str | Path | None = None,
    *,
    quick: bool = False,
    plan: GaitPlan | None = None,
    controllers: Sequence[str] = CONTROLLERS,
    push: bool = True,
    render: bool = True,
    figures: bool = True,
    progress: bool = True,
    lip_backend: LipBackend = "fmu",
    fmu_dir: str | Path | None = None,
    zmp_feedbacks: Sequence[float] | None = None,
    push_tolerance: float | None = None,
    push_cases: Sequence[str | PushCase] | None = None,
    push_workers: int | None = None,
    render_controller: str = "cpt",
) -> BipedBenchResult:
    """Run the multibody benchmark and (with ``out_dir``) write its outputs.

    Parameters
    ----------
    out_dir : path, optional
        Output directory: ``report.md``, ``metrics.json``, ``figures/``, ``csv/``,
        ``render/`` (created).
    quick : bool
        Smoke-test size: 0.5 s instead of 1 s after the plan, the k_z sweep only
        (3, 0) and k_z = 0 only for CPT, the push search only for CPT forward with a 20 N
        tolerance below 200 N, a small GIF (160 x 120 px, 8 fps, 3 key frames).
    plan : GaitPlan, optional
        Default :func:`~cpmodel.gait.default_gait` (the paper's benchmark).
    controllers : sequence of str
        Subset of ``cpt``, ``cps``, ``preview``.
    push, render, figures : bool
        Run the push-recovery search / render the GIF / draw the figures.
    progress : bool
        tqdm progress display.
    lip_backend : {"fmu", "inprocess"}
        How the LIP runs are made (:func:`run_lip`); ``"fmu"`` builds the FMUs into
        ``fmu_dir`` if they are missing.
    fmu_dir : path, optional
        Default ``OUT/fmus`` (or a temporary directory without ``out_dir``).
    zmp_feedbacks : sequence of float, optional
        k_z values of the lag sweep (default :data:`ZMP_FEEDBACK_SWEEP`).
    push_tolerance : float, optional
        Bisection tolerance [N] (default 2.5; quick 20).
    push_cases : sequence, optional
        Push cases (default :data:`PUSH_CASES`; quick: ``forward``).
    push_workers : int, optional
        Processes of the push search (default: CPU count).
    render_controller : str
        Controller of the rendered walk.
    """
    wall0 = time.perf_counter()
    ctrls = _check_controllers(controllers)
    _check_controllers([render_controller])
    if render_controller not in ctrls:
        render_controller = ctrls[0]
    if lip_backend not in ("fmu", "inprocess"):
        raise InvalidParameterError("lip_backend", lip_backend, "'fmu' or 'inprocess'")
    kzs = [float(k) for k in (zmp_feedbacks if zmp_feedbacks is not None
                              else ((3.0, 0.0) if quick else ZMP_FEEDBACK_SWEEP))]  # fmt: skip
    default_kz = BipedParameters().zmp_feedback
    for k in kzs:
        BipedParameters(zmp_feedback=k)  # validates
    tol = push_tolerance if push_tolerance is not None else (20.0 if quick else 2.5)
    check_positive(tol, "push_tolerance", "N")
    cases = [_push_case(c) for c in (push_cases if push_cases is not None
                                     else (("forward",) if quick else PUSH_CASES))]  # fmt: skip
    plan = plan if plan is not None else default_gait()
    extra = 0.5 if quick else 1.0
    res = BipedBenchResult(plan=plan, quick=quick, lip_backend=lip_backend)
    out = Path(out_dir) if out_dir is not None else None

    tmp = None
    if lip_backend == "fmu":
        if fmu_dir is None:
            if out is not None:
                fmu_dir = out / "fmus"
            else:
                import tempfile

                tmp = tempfile.TemporaryDirectory(prefix="cpwalk_biped_fmus_")
                fmu_dir = tmp.name
        _ensure_fmus(Path(fmu_dir), ctrls)

    sweep_jobs = [(c, k) for k in kzs if k != default_kz for c in ctrls
                  if not (quick and c != "cpt")]  # fmt: skip
    stages: list[tuple[str, Callable[[], None]]] = []

    def nominal(c: str) -> Callable[[], None]:
        def run() -> None:
            r = simulate_biped(plan, c, extra_time=extra, record_qpos=(c == render_controller))  # type: ignore[arg-type]
            res.runs[c] = r
            res.sweep_runs[(c, default_kz)] = r

        return run

    def sweep(c: str, k: float) -> Callable[[], None]:
        def run() -> None:
            pp = BipedParameters.for_plan(plan, zmp_feedback=k)
            res.sweep_runs[(c, k)] = simulate_biped(plan, c, params=pp, extra_time=extra,  # type: ignore[arg-type]
                                                    record_qpos=False)  # fmt: skip

        return run

    stages += [(f"biped {c}", nominal(c)) for c in ctrls]
    stages += [(f"biped {c} kz={k:g}", sweep(c, k)) for c, k in sweep_jobs]
    bar = tqdm(stages, desc="biped", unit="run", disable=not progress)
    t0 = time.perf_counter()
    for label, fn in bar:
        bar.set_postfix_str(label)
        fn()
    res.timings["biped_runs"] = time.perf_counter() - t0

    # metrics of the biped runs
    ref = res.runs.get("cpt")
    for c in ctrls:
        r = res.runs[c]
        res.metrics[c] = compute_metrics(r, ref)
        res.biped_extras[c] = _biped_extras(r)
        res.impacts[c] = impact_stats(r)

    # MBD loop: identify, analyse, LIP with T_id and T = 0
    t0 = time.perf_counter()
    keys = sorted(res.sweep_runs, key=lambda ck: (-ck[1], CONTROLLERS.index(ck[0])))
    lip_cache: dict[tuple[str, float], SimulationResult] = {}

    def lip(c: str, T: float) -> SimulationResult:
        if (c, T) not in lip_cache:
            lip_cache[(c, T)] = run_lip(c, plan, T, backend=lip_backend, fmu_dir=fmu_dir,  # type: ignore[arg-type]
                                        extra_time=extra)  # fmt: skip
        return lip_cache[(c, T)]

    for c, k in tqdm(keys, desc="ZMP lag + LIP", unit="run", disable=not progress):
        r = res.sweep_runs[(c, k)]
        ident = identify_lag(r)
        res.lags.append(ident)
        T = max(0.0, float(ident.fit.T))
        for label, lag_value in (("Tid", T), ("T0", 0.0)):
            lr = lip(c, lag_value)
            res.predictions.append(lip_prediction(r, lr, t_max=ident.t_max, label=label))
            if k == default_kz:
                res.lip_runs[(c, label)] = lr
    for c in ctrls:
        lip_ref = res.lip_runs.get(("cpt", "T0"))
        res.lip_metrics[c] = compute_metrics(res.lip_runs[(c, "T0")], lip_ref)
        res.lip_tid_metrics[c] = compute_metrics(res.lip_runs[(c, "Tid")],
                                                 res.lip_runs.get(("cpt", "Tid")))  # fmt: skip
    res.timings["zmp_lag_and_lip"] = time.perf_counter() - t0

    if push:
        t0 = time.perf_counter()
        push_ctrls = ctrls[:1] if quick else ctrls
        res.pushes = push_recovery(plan, push_ctrls, cases, tolerance=tol,
                                   high=200.0 if quick else 300.0, workers=push_workers,
                                   progress=progress)  # fmt: skip
        cpt_fwd = [x for x in res.pushes if x.controller == "cpt" and x.case == "forward"]
        if cpt_fwd and not quick:
            common = 1.5 * cpt_fwd[0].force
            for c in tqdm(ctrls, desc="push response", unit="run", disable=not progress):
                res.push_responses.append(push_response(plan, c, "forward", common))  # type: ignore[arg-type]
        res.timings["push_recovery"] = time.perf_counter() - t0

    if render and out is not None:
        t0 = time.perf_counter()
        from cpmodel.render import available_backend

        if available_backend() is None:
            res.render_note = ("not rendered: no headless OpenGL backend (EGL/OSMesa); install "
                               "libegl1 libgl1 libosmesa6")  # fmt: skip
        else:
            run = res.runs[render_controller]
            kw = ({"fps": 8.0, "width": 160, "height": 120, "n_key_frames": 3} if quick
                  else {"fps": 15.0, "width": 320, "height": 240, "n_key_frames": 6})  # fmt: skip
            res.render = render_biped(run, out / "render", **kw)  # type: ignore[arg-type]
            res.files += [res.render.gif, *res.render.key_frames]
        res.timings["render"] = time.perf_counter() - t0

    res.timings["total_before_output"] = time.perf_counter() - wall0
    if out is not None:
        t0 = time.perf_counter()
        _write_outputs(res, out, figures=figures)
        res.timings["output"] = time.perf_counter() - t0
        res.timings["total"] = time.perf_counter() - wall0
        # the report carries the final timings
        write_biped_report(res, out / "report.md")
        (out / "metrics.json").write_text(json.dumps(res.to_dict(), indent=2, allow_nan=False))
    if tmp is not None:
        tmp.cleanup()
    return res


def _ensure_fmus(fmu_dir: Path, controllers: Sequence[str]) -> None:
    models = ["LipPlant"]
    if any(c in ("cpt", "cps") for c in controllers):
        models.append("CapturePointController")
    if "preview" in controllers:
        models.append("PreviewController")
    missing = [m for m in models if not (fmu_dir / f"{m}.fmu").is_file()]
    if missing:
        from fmu.build import build_fmus

        build_fmus(fmu_dir, missing)


def _write_outputs(res: BipedBenchResult, out: Path, *, figures: bool) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for c, r in res.runs.items():
        res.files.append(r.to_csv(out / "csv" / f"biped_{c}.csv"))
    for (c, label), r in res.lip_runs.items():
        res.files.append(r.to_csv(out / "csv" / f"lip_{c}_{label}.csv"))
    for (c, k), r in res.sweep_runs.items():
        if k == 0.0 and r is not res.runs.get(c):  # the sweep's end point; others: metrics only
            res.files.append(r.to_csv(out / "csv" / f"biped_{c}_kz{k:g}.csv"))
    path = out / "metrics.json"
    path.write_text(json.dumps(res.to_dict(), indent=2, allow_nan=False))
    res.files.append(path)
    if figures:
        from verification.biped_figures import write_biped_figures

        res.files.extend(write_biped_figures(res, out / "figures"))
    res.files.append(write_biped_report(res, out / "report.md"))


# ------------------------------------------------------------------------------ findings
def _mm(x: float | None, digits: int = 2) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{1e3 * x:.{digits}f}"


def _mean(v: Sequence[float]) -> float | None:
    return float(np.mean(v)) if len(v) else None


def _verdict(ok: bool | None) -> str:
    return "n/a" if ok is None else ("yes" if ok else "**no**")


def _errors_before_saturation(run: SimulationResult) -> list[float]:
    """CP error at ``t_end - dT_min`` of every single-support phase (before CPS's dT
    saturates at ``dT_min``) [m]."""
    err = np.linalg.norm(run.xy("cp") - run.xy("cp_ref"), axis=1)
    d_min = run.plan.params.dT_min
    idx = [int(np.searchsorted(run.time, ph.t_end - d_min - 1e-9))
           for ph in run.plan.phases[1:-1] if ph.support != Support.DOUBLE]  # fmt: skip
    return [float(err[i]) for i in idx if i < len(err)]


def biped_findings(res: BipedBenchResult) -> list[dict[str, object]]:
    """The paper's Sec. V findings, checked on the LIP (Fig. 13 analogue) and on the biped
    (Fig. 14 analogue); each with ``claim``, ``lip`` / ``biped`` (True, False or None = not
    applicable) and ``numbers``."""
    if not all(c in res.metrics for c in CONTROLLERS) or res.plan.params.n_steps < 2:
        return []
    out: list[dict[str, object]] = []
    sets = {"lip": res.lip_metrics, "biped": res.metrics}

    def add(claim: str, fn: Callable[[dict[str, RunMetrics]], tuple[bool | None, str]],
            biped_only: bool = False) -> None:  # fmt: skip
        row: dict[str, object] = {"claim": claim}
        nums = []
        for name, m in sets.items():
            if biped_only and name == "lip":
                row[name] = None
                continue
            ok, text = fn(m)
            row[name] = ok
            nums.append(f"{name}: {text}")
        row["numbers"] = "; ".join(nums)
        out.append(row)

    def delayed(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        lp, lc = m["preview"].com_lag, m["cps"].com_lag
        if lp is None:
            return None, "COM lag undefined"
        return lp > 0, (f"COM lag behind CPT: preview {1e3 * lp:.0f} ms, CPS "
                        f"{'–' if lc is None else f'{1e3 * lc:.0f}'} ms")  # fmt: skip

    add("the preview controller's action is delayed with respect to the CP controllers", delayed)

    def best(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        b = min(CONTROLLERS, key=lambda c: m[c].rms_cp_error)
        return b == "cpt", ("RMS CP error CPT / CPS / preview " + " / ".join(
            _mm(m[c].rms_cp_error) for c in CONTROLLERS) + " mm")  # fmt: skip

    add("CPT tracks the reference best (smallest RMS CP error)", best)

    def mid(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        a, b = _mean(m["cps"].cp_error_mid_step), _mean(m["cpt"].cp_error_mid_step)
        if a is None or b is None:
            return None, "no steps"
        return a > b, f"mean mid-step CP error CPS {_mm(a)} vs CPT {_mm(b)} mm"

    add("CPS deviates more than CPT mid-step", mid)

    def eos(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        e, d = _mean(m["cps"].cp_error_end_of_step), _mean(m["cps"].cp_error_mid_step)
        if e is None or d is None:
            return None, "no steps"
        run = res.runs["cps"] if m is res.metrics else res.lip_runs.get(("cps", "T0"))
        before = _mean(_errors_before_saturation(run)) if run is not None else None
        return e < d, (f"CPS mean CP error end-of-step {_mm(e)} vs mid-step {_mm(d)} mm "
                       f"(just before dT saturates, dT_min before the step end: {_mm(before)} "
                       "mm)")  # fmt: skip

    add("CPS ends each step close to the reference (end-of-step error < mid-step error)", eos)

    def amp(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        a = {c: m[c].zmp_cmd_peak_to_peak_x + m[c].zmp_cmd_peak_to_peak_y for c in CONTROLLERS}
        ax = {c: m[c].zmp_cmd_peak_to_peak_x for c in CONTROLLERS}
        return a["cpt"] > a["cps"], (
            "peak-to-peak of p_cmd - p_ideal x+y CPT / CPS / preview "
            + " / ".join(_mm(a[c], 1) for c in CONTROLLERS)
            + " mm (x alone " + " / ".join(_mm(ax[c], 1) for c in CONTROLLERS) + " mm)")

    add("CPT has the larger ZMP amplitude than CPS (higher gains), especially in x", amp)

    def track(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        v = {c: m[c].rms_zmp_tracking_error for c in CONTROLLERS}
        text = ("RMS |p - p_cmd| CPT / CPS / preview "
                + " / ".join(_mm(v[c]) for c in CONTROLLERS) + " mm")  # fmt: skip
        if max(v.values()) < 1e-9:
            return None, text + " (ideal ZMP: no tracking error)"
        return v["preview"] > max(v["cpt"], v["cps"]), text

    add("the preview controller has larger ZMP tracking errors than the CP controllers", track)

    def xy(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        x, y = m["cps"].rms_cp_error_x, m["cps"].rms_cp_error_y
        return x > y, f"CPS RMS CP error x {_mm(x)} vs y {_mm(y)} mm"

    add("CPS: CP errors in x (sagittal, swing legs) larger than in y", xy)

    im = res.impacts

    def impact(_m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        lead = {c: _mean(im[c].contact_lead) or 0.0 for c in CONTROLLERS}
        tw = {c: _mean(im[c].zmp_toward_middle) or 0.0 for c in CONTROLLERS}
        pk = {c: max(im[c].zmp_peak_y or [0.0]) for c in CONTROLLERS}
        rm = {c: im[c].zmp_rms_mid_y for c in CONTROLLERS}
        ok = all(lead[c] > 0 and pk[c] > 3 * rm[c] for c in CONTROLLERS)
        return ok, (
            "swing sole on the floor before the planned touchdown by "
            + " / ".join(f"{1e3 * lead[c]:.0f}" for c in CONTROLLERS)
            + " ms (CPT / CPS / preview); mean measured-minus-commanded y ZMP towards the "
            "middle in that interval " + " / ".join(_mm(tw[c], 1) for c in CONTROLLERS)
            + " mm; peak |p_y - p_cmd,y| around touchdown "
            + " / ".join(_mm(pk[c], 0) for c in CONTROLLERS) + " mm vs mid-step RMS "
            + " / ".join(_mm(rm[c], 1) for c in CONTROLLERS) + " mm")

    add("Fig. 14: the (premature) swing-leg impact moves the measured y ZMP rapidly towards "
        "the middle while the commanded ZMP is still outside", impact, biped_only=True)

    def disturbed(_m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        a = {c: _mean(im[c].cp_error_after_step) or 0.0 for c in CONTROLLERS}
        return a["cps"] > a["cpt"], (
            f"mean max CP error in the first {1e3 * IMPACT_CP_WINDOW:.0f} ms of a step "
            "CPT / CPS / preview " + " / ".join(_mm(a[c], 1) for c in CONTROLLERS) + " mm"
            + ("; CPT is not the least disturbed" if min(a, key=a.__getitem__) != "cpt" else ""))

    add("Fig. 14: CPS (low gains early in a step) is disturbed more by the impact than CPT",
        disturbed, biped_only=True)  # fmt: skip
    cases = list(dict.fromkeys(x.case for x in res.pushes))
    if cases and all(any(x.controller == c and x.case == k for x in res.pushes)
                     for c in CONTROLLERS for k in cases):  # fmt: skip

        def robust(_m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
            force = {(x.controller, x.case): x.force for x in res.pushes}
            ok = all(force[("cpt", k)] >= max(force[(c, k)] for c in CONTROLLERS) for k in cases)
            return ok, "largest survived push CPT / CPS / preview: " + "; ".join(
                f"{k.replace('_', ' ')} " + " / ".join(f"{force[(c, k)]:.1f}" for c in CONTROLLERS)
                + " N" for k in cases)

        add("CPT shows the most robust behaviour (here: the largest survivable push)", robust,
            biped_only=True)  # fmt: skip
    return out


# ------------------------------------------------------------------------------ report
def write_biped_report(res: BipedBenchResult, path: str | Path) -> Path:
    """Write ``report.md`` of a :class:`BipedBenchResult`."""
    path = Path(path)
    plan, p = res.plan, res.plan.params
    ctrls = [c for c in CONTROLLERS if c in res.metrics]
    kz0 = BipedParameters().zmp_feedback
    L: list[str] = ["# cpwalk multibody biped benchmark (paper Sec. V, Fig. 14 vs. Fig. 13)", ""]
    L += [
        f"Plan: {p.n_steps} steps of {p.step_length} m, {p.step_time} s per step, step width "
        f"{p.step_width} m, z_c = {p.com_height} m (ω = {plan.omega:.4f} 1/s, 1/ω = "
        f"{1 / plan.omega:.4f} s), CPT dT = {p.dT} s, CPS dT_min = {p.dT_min} s, preview 1.6 s. "
        f"Biped: MuJoCo, {biped_mass():.1f} kg, 12 position-servoed joints, FT-sensor ZMP, "
        f"kinematic COM estimate, position-based ZMP controller with ZMP feedback k_z = {kz0:g} "
        "(`cpmodel/biped.py`). LIP: the `LipPlant` FMU "
        + ("through the fmpy master (`fmu.cosim.run_cosim`)" if res.lip_backend == "fmu"
           else "in process (`cpmodel.simulation`)")
        + f". Control period 1 ms; {'quick mode (smoke test); ' if res.quick else ''}"
        f"{res.runs[ctrls[0]].time[-1] - plan.duration:.1f} s simulated after the plan.",
        "",
    ]  # fmt: skip
    # ---------------------------------------------------------------- metrics
    L += ["## Metrics: biped vs. LIP", "",
          "Definitions: `verification/metrics.py` (CP error against ξ_ref; ZMP tracking = "
          "measured ZMP vs. the command held over the previous period; margins to the current "
          "support polygon, measured / commanded ZMP; COM lag behind CPT on the same plant). "
          "Lengths in mm. The LIP runs are the ideal LIP (T = 0), i.e. Fig. 13 of the "
          "LIP benchmark.", "",
          "| controller | plant | RMS CP | max CP | RMS CP x / y | RMS ZMP track | max ZMP track "
          "| min margin meas / cmd | mean CP end-of-step | mean CP mid-step | ZMP p-p x / y | "
          "final COM err (est / true) | final speed [mm/s] | COM lag [ms] | max tilt [deg] | "
          "max landing err |", "|" + "---|" * 16]  # fmt: skip
    for c in ctrls:
        for plant, m in (("LIP", res.lip_metrics.get(c)), ("biped", res.metrics.get(c))):
            if m is None:
                continue
            ex = res.biped_extras.get(c, {}) if plant == "biped" else {}
            true_err = ex.get("final_true_com_error")
            tilt = ex.get("max_torso_tilt_deg")
            land = ex.get("max_landing_error")
            L.append(
                f"| {c} | {plant} | {_mm(m.rms_cp_error)} | {_mm(m.max_cp_error)} | "
                f"{_mm(m.rms_cp_error_x)} / {_mm(m.rms_cp_error_y)} | "
                f"{_mm(m.rms_zmp_tracking_error)} | {_mm(m.max_zmp_tracking_error)} | "
                f"{_mm(m.min_zmp_margin)} / {_mm(m.min_zmp_cmd_margin)} | "
                f"{_mm(_mean(m.cp_error_end_of_step))} | {_mm(_mean(m.cp_error_mid_step))} | "
                f"{_mm(m.zmp_cmd_peak_to_peak_x, 1)} / {_mm(m.zmp_cmd_peak_to_peak_y, 1)} | "
                f"{_mm(m.final_com_error)} / "
                f"{_mm(true_err) if isinstance(true_err, float) else '–'} | "  # type: ignore[arg-type]
                f"{1e3 * m.final_com_speed:.3f} | "
                f"{'–' if m.com_lag is None else f'{1e3 * m.com_lag:.0f}'} | "
                f"{f'{tilt:.2f}' if isinstance(tilt, float) else '–'} | "
                f"{_mm(land) if isinstance(land, float) else '–'} |"  # type: ignore[arg-type]
            )
    L.append("")
    for c in ctrls:
        ex = res.biped_extras[c]
        fate = f"**fell** at {ex['fall_time']} s" if ex["fallen"] else "walked"
        L.append(f"- biped {c}: {fate}"
                 f", landing errors {', '.join(_mm(v) for v in ex['landing_errors'])} mm, "  # type: ignore[attr-defined]
                 f"COM estimate within {_mm(ex['max_com_estimate_error'])} mm of the true COM, "  # type: ignore[arg-type]
                 f"{ex['real_time_factor']:.1f}x real time.")  # fmt: skip
    L += ["", "![Fig. 13 (LIP) vs. Fig. 14 (biped)](figures/fig13_vs_fig14.png)", "",
          "![Fig. 14 analogue: the biped](figures/fig14_biped.png)", ""]  # fmt: skip
    # ---------------------------------------------------------------- findings
    L += ["## The paper's findings (Sec. V) on the LIP and on the multibody robot", "",
          "| finding | LIP (Fig. 13) | biped (Fig. 14) |", "|---|---|---|"]  # fmt: skip
    found = biped_findings(res)
    for f in found:
        L.append(f"| {f['claim']} | {_verdict(f['lip'])} | {_verdict(f['biped'])} |")  # type: ignore[arg-type]
    L.append("")
    for f in found:
        L.append(f"- {f['claim']}: {f['numbers']}.")
    if not found:
        L.append("(needs all three controllers and at least two steps)")
    L += ["", *(_discussion(res) if found else []), ""]
    L += ["![ZMP at the swing-leg impact](figures/zmp_impact.png)", ""]
    # ---------------------------------------------------------------- MBD loop
    L += _mbd_section(res)
    # ---------------------------------------------------------------- pushes
    L += ["## Push recovery", ""]
    if res.pushes:
        L += [f"Largest force held for {1e3 * PUSH_DURATION:.0f} ms at the torso COM, centred "
              "in the middle of a single-support phase, that the walking robot survives "
              "(the whole plan plus 1 s without a fall: torso tilt > 30° or COM below half "
              "its height); bisection from 0 N (`cpmodel.biped.find_max_push`). The footholds "
              "are fixed (no step adjustment): the CP controllers can only use the ZMP "
              "inside the current foot.", "",
              "| controller | push | survives [N] | falls at [N] | impulse [N s] | "
              "Δv of the COM [m/s] | ΔCP [mm] | trials |", "|" + "---|" * 8]  # fmt: skip
        mass = biped_mass()
        for x in res.pushes:
            dv = x.impulse / mass
            L.append(f"| {x.controller} | {x.description} | {x.force:.1f} | "
                     f"{'–' if x.first_failing is None else f'{x.first_failing:.1f}'} | "
                     f"{x.impulse:.2f} | {dv:.3f} | {1e3 * dv / plan.omega:.0f} | "
                     f"{len(x.trials)} |")  # fmt: skip
        L += ["", f"Bisection tolerance {res.pushes[0].tolerance:g} N. Δv = impulse / "
              f"{mass:.1f} kg; ΔCP = Δv/ω, the jump of the capture point the push causes.", ""]
        L += _push_discussion(res)
        L += ["![push recovery](figures/push_recovery.png)", ""]
    else:
        L += ["(not run: `--no-push`)", ""]
    # ---------------------------------------------------------------- render
    L += ["## Rendering", ""]
    if res.render is not None:
        rel = [f.relative_to(path.parent) if f.is_relative_to(path.parent) else f
               for f in (res.render.gif, *res.render.key_frames)]
        L += [f"Offscreen ({res.render.backend}), {res.render.n_frames} frames: "
              f"`{rel[0]}`; key frames " + ", ".join(f"`{r}`" for r in rel[1:]) + ".", "",
              f"![walking biped]({rel[0]})", ""]  # fmt: skip
    else:
        L += [res.render_note or "(not rendered: `--no-render`)", ""]
    # ---------------------------------------------------------------- timings
    L += ["## Runtime", ""]
    for k, v in res.timings.items():
        L.append(f"- {k}: {v:.1f} s")
    L += ["", "## Figures", ""]
    for f in res.files:
        if f.suffix == ".png" and f.parent.name == "figures":
            L.append(f"- `figures/{f.name}`")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(L) + "\n")
    return path


def _push_discussion(res: BipedBenchResult) -> list[str]:
    best = {}
    for k in dict.fromkeys(x.case for x in res.pushes):
        rows = [x for x in res.pushes if x.case == k]
        best[k] = max(rows, key=lambda x: x.force)
    L = ["- Most robust per push: " + ", ".join(f"{k.replace('_', ' ')}: {v.controller} "
                                                f"({v.force:.1f} N)" for k, v in best.items())
         + "."]  # fmt: skip
    if res.push_responses:
        f = res.push_responses[0].force
        L.append(
            f"- Why, at a common forward push of {f:.1f} N (1.5 x CPT's limit), over the rest of "
            "the pushed step: " + "; ".join(
                f"{x.controller} {'falls at ' + f'{x.fall_time:.2f} s' if x.fallen else 'survives'}"
                f", commanded ZMP clipped to the foot edge {100 * x.cmd_at_edge:.0f} % and "
                f"measured ZMP within 5 mm of the edge {100 * x.meas_at_edge:.0f} % of the time, "
                f"CP error at the step end {_mm(x.cp_error_at_step_end, 1)} mm"
                for x in res.push_responses)
            + ". CPT's high constant gain (K = 1/(1 - e^(-ω dT)) = "
            f"{1 / -math.expm1(-res.plan.omega * res.plan.params.dT):.1f}) asks to remove the CP "
            "error within dT = 50 ms, so after a push its command saturates at the foot edge "
            "and the foot rolls; CPS spreads the correction over the remaining step time "
            "(low gain early in the step), keeps its command inside the foot and leaves the "
            "measured ZMP at the edge less often. This is the "
            "paper's argument for CPS in push recovery (Sec. VI), but it contradicts its "
            "experimental finding that CPT is the most robust (there: against the swing-leg "
            "impact and modelling errors, with the real robot's compliance)."
        )
    L.append("")
    return L


def _discussion(res: BipedBenchResult) -> list[str]:
    """Interpretation of the findings, with the numbers it rests on."""
    m, lm, im = res.metrics, res.lip_metrics, res.impacts
    ratio = {c: m[c].rms_cp_error / max(lm[c].rms_cp_error, 1e-12) for c in CONTROLLERS}
    out = [
        "Discussion:",
        "",
        "- Multibody effects: the RMS CP error grows from the LIP to the biped by a factor "
        + ", ".join(f"{c} {ratio[c]:.1f}" for c in CONTROLLERS)
        + ". On the LIP the errors come only from the phase transitions; on the biped the "
        "swing leg's inertia and the impacts perturb the ZMP (measured vs. commanded RMS "
        + ", ".join(f"{c} {_mm(m[c].rms_zmp_tracking_error, 1)}" for c in CONTROLLERS)
        + " mm), which the CP feedback has to compensate.",
        f"- Swing-leg impact: the open-loop swing trajectory ends with a slow descent (lift "
        "h·64 s³(1-s)³), so the stiff but not perfect servos put the sole on the floor "
        f"{1e3 * float(np.mean([_mean(im[c].contact_lead) or 0 for c in CONTROLLERS])):.0f} ms "
        "before the planned touchdown, as in the paper's experiment, where the premature "
        "impact is caused by tracking errors and elastic deflections. The measured ZMP then "
        "moves towards the new foot while the command stays on the stance foot, and jumps "
        "at the touchdown by up to "
        f"{_mm(max(max(im[c].zmp_peak_y or [0.0]) for c in CONTROLLERS), 0)} mm (y) / "
        f"{_mm(max(max(im[c].zmp_peak_x or [0.0]) for c in CONTROLLERS), 0)} mm (x). "
        "This is also why the measured ZMP's margin to the *planned* support polygon is "
        "negative in the table above (min "
        + " / ".join(_mm(m[c].min_zmp_margin, 0) for c in CONTROLLERS)
        + " mm): in those ~40 ms the swing foot already carries load while the plan still "
        "says single support. Outside the touchdown windows [t_e − 60 ms, t_e + 30 ms] "
        "the measured ZMP stays inside the planned polygon by at least "
        + " / ".join(_mm(im[c].zmp_margin_away, 1) for c in CONTROLLERS)
        + " mm (CPT / CPS / preview).",
    ]
    f = {str(x["claim"]): x for x in biped_findings(res)}
    misses = [k for k, v in f.items() if v.get("biped") is False]
    if misses:
        out.append("- Discrepancies with the paper on the biped: " + "; ".join(misses) + ".")
    tr = {c: m[c].rms_zmp_tracking_error for c in CONTROLLERS}
    if tr["preview"] <= max(tr["cpt"], tr["cps"]):
        out.append(
            "- ZMP tracking: here the preview controller's command is the smoothest (its ZMP "
            "follows the pattern generator's jerk-limited trajectory), so the biped's inner "
            "ZMP loop tracks it best; CPT's high-gain command (the largest ZMP oscillations, "
            "as in the paper's experiment) is tracked worst. The paper's larger preview ZMP "
            "errors came from its ZMP/COM stabiliser of [5] on the real robot, whose "
            "competing ZMP and COM goals are not modelled by our stabiliser on a stiff, "
            "well-sensed plant."
        )
    cx, cy = m["cps"].rms_cp_error_x, m["cps"].rms_cp_error_y
    if cx <= cy:
        out.append(
            f"- CPS x vs. y: the paper's CPS errors were larger in x (swing legs accelerated "
            f"in the sagittal plane); here x {_mm(cx)} mm < y {_mm(cy)} mm on the biped, as on "
            f"the LIP (x {_mm(lm['cps'].rms_cp_error_x)} / y {_mm(lm['cps'].rms_cp_error_y)} "
            "mm): the y error comes from the phase transitions (the lateral CP reverses at "
            f"every step), and our swing legs ({_leg_mass():.1f} kg of {biped_mass():.1f} kg "
            "each) disturb x only by a "
            f"factor {cx / max(lm['cps'].rms_cp_error_x, 1e-12):.2f} of the LIP error."
        )
    eos_b = _mean(m["cps"].cp_error_end_of_step) or 0.0
    mid_b = _mean(m["cps"].cp_error_mid_step) or 0.0
    if eos_b >= mid_b:
        out.append(
            "- CPS end of step: as on the LIP, the CPS error at the very end of a step is not "
            "smaller than mid-step: with dT saturated at dT_min = 50 ms the CP cannot reach "
            "ξ_eos in the last 50 ms (the error to ξ_eos decays only to ~40 % there), and on "
            "the biped the premature touchdown ~40 ms before the end adds its ZMP jump. Just "
            "before the saturation the CPS error is "
            f"{_mm(_mean(_errors_before_saturation(res.runs['cps'])))} mm on the biped."
        )
    return out


def _mbd_section(res: BipedBenchResult) -> list[str]:
    kz0 = BipedParameters().zmp_feedback
    w = res.plan.omega
    L = ["## Model-based-design loop: identified ZMP lag → analysis → LIP prediction", ""]
    L += [
        "1. Identification: first-order lag T ṗ = p_cmd − p (eq. 24) from the commanded to "
        "the measured ZMP, output-error fit of both axes (`cpmodel.biped.identify_zmp_lag`); "
        "r² of the simulated first-order response against the measured ZMP.",
        f"2. Analysis (Sec. IV, `verification.analysis`): stable iff T < 1/ω = {1 / w:.4f} s "
        "(margin 1/ω − T), dT_crit of eq. (28) vs. the law's dT (real poles, no overshoot, "
        "iff dT > dT_crit), poles of (26), phase and delay margin of the loop broken at the ZMP "
        "command.",
        "3. Prediction: the `LipPlant` FMU with the identified T (and with T = 0) under the "
        "same controller and plan; RMS of biped minus LIP over the identification window "
        "(COM: the biped's estimate, which the controller sees; 'true' = simulator COM).",
        "",
        f"Runs that fall are identified on the first seconds only: [0, min({FALLEN_WINDOW} s, "
        f"t_fall − {FALL_GUARD} s)], the initial double support and the first two steps.",
        "",
        "| controller | k_z | walked? | window [s] | T [ms] | T_x / T_y [ms] | r² | residual "
        "RMS [mm] | 1/ω − T [s] | dT [s] | dT_crit [ms] | poles of (26) [1/s] | PM [deg] | "
        "delay margin [ms] |",
        "|" + "---|" * 14,
    ]
    for x in res.lags:
        poles = ", ".join(f"{re:.3g}{im:+.3g}j" if abs(im) > 1e-9 else f"{re:.3g}"
                          for re, im in x.poles)  # fmt: skip
        walked = "yes" if x.fall_time is None else f"fell at {x.fall_time:.2f} s"
        L.append(
            f"| {x.controller} | {x.zmp_feedback:g} | {walked} | {x.t_min:.1f}–{x.t_max:.1f} | "
            f"{1e3 * x.fit.T:.3f} | {1e3 * x.fit.T_x:.3f} / {1e3 * x.fit.T_y:.3f} | "
            f"{x.fit.r_squared:.4f} | {_mm(x.fit.rms_residual, 1)} | {x.lag_margin:.4f} | "
            f"{x.dT:g} | {1e3 * x.dT_crit:.2f} | {poles} | {x.margins.phase_margin:.1f} | "
            f"{1e3 * x.margins.delay_margin:.0f} |"
        )
    L += ["", "LIP prediction of the biped (RMS of biped − LIP, mm):", "",
          "| controller | k_z | window [s] | LIP lag | COM x | COM y | CP x | CP y | COM | CP | "
          "true COM | max COM | max CP |", "|" + "---|" * 13]  # fmt: skip
    for x in res.predictions:
        lab = f"T_id = {1e3 * x.zmp_lag:.2f} ms" if x.label == "Tid" else "T = 0"
        L.append(
            f"| {x.controller} | {x.zmp_feedback:g} | 0–{x.t_max:.1f} | {lab} | "
            f"{_mm(x.rms_com_x)} | {_mm(x.rms_com_y)} | {_mm(x.rms_cp_x)} | {_mm(x.rms_cp_y)} | "
            f"{_mm(x.rms_com)} | {_mm(x.rms_cp)} | {_mm(x.rms_true_com)} | {_mm(x.max_com)} | "
            f"{_mm(x.max_cp)} |"
        )
    L.append("")
    # interpretation, computed
    nominal = [x for x in res.lags if x.zmp_feedback == kz0]
    if nominal:
        Ts = [x.fit.T for x in nominal]
        r2 = [x.fit.r_squared for x in nominal]
        better = []
        for x in nominal:
            try:
                a = res.prediction(x.controller, kz0, "Tid").rms_cp
                b = res.prediction(x.controller, kz0, "T0").rms_cp
            except KeyError:
                continue
            better.append((x.controller, a, b))
        L.append(
            f"- At the default k_z = {kz0:g} the biped's inner ZMP loop is nearly lag-free: "
            f"T = {1e3 * min(Ts):.2f}–{1e3 * max(Ts):.2f} ms (r² {min(r2):.4f}–{max(r2):.4f}); "
            f"ωT ≤ {w * max(Ts):.4f}, far inside the stability limit T < 1/ω, and dT_crit = "
            f"{1e3 * max(x.dT_crit for x in nominal):.2f} ms ≈ 4T ≪ dT = 50 ms: real poles, "
            "no CP overshoot from the lag. The residual (r² < 1) is not lag but the "
            "multibody ZMP disturbance (impacts, swing leg) that a first-order lag cannot "
            "describe."
        )
        if better:
            L.append(
                "- The LIP predicts the biped's COM and CP to within a few millimetres; the "
                "identified lag changes the prediction only marginally (RMS CP error with T_id "
                "vs. T = 0: " + ", ".join(f"{c} {_mm(a)} vs {_mm(b)} mm" for c, a, b in better)
                + "): with a lag this small the remaining model error is the multibody "
                "dynamics, not the lag."
            )
    low = [x for x in res.lags if x.zmp_feedback != kz0]
    for x in low:
        try:
            a = res.prediction(x.controller, x.zmp_feedback, "Tid")
            b = res.prediction(x.controller, x.zmp_feedback, "T0")
        except KeyError:
            continue
        if x.fall_time is None:
            fate = "walks"
        else:
            run = res.sweep_runs[(x.controller, x.zmp_feedback)]
            cmd, meas = zmp_at_edge(run, x.fall_time - 1.0, x.fall_time)
            fate = (f"falls at {x.fall_time:.2f} s"
                    + (" although the linear loop (26) with the identified lag is stable"
                       if x.stable else "")
                    + f"; in the last second before the fall the measured ZMP is within 5 mm "
                    f"of the foot edge {100 * meas:.0f} % of the time (commanded ZMP clipped "
                    f"{100 * cmd:.0f} %)")  # fmt: skip
        L.append(
            f"- k_z = {x.zmp_feedback:g}, {x.controller}: T = {1e3 * x.fit.T:.1f} ms with r² = "
            f"{x.fit.r_squared:.3f} on {x.t_min:.1f}–{x.t_max:.1f} s; dT_crit = "
            f"{1e3 * x.dT_crit:.0f} ms {'>' if x.dT_crit > x.dT else '<'} dT = {1e3 * x.dT:.0f} ms "
            f"({'complex' if x.dT_crit > x.dT else 'real'} poles); the robot {fate}. LIP "
            f"prediction RMS CP {_mm(a.rms_cp, 1)} mm with T_id vs {_mm(b.rms_cp, 1)} mm with "
            "T = 0."
        )
    if low:
        L.append(
            "- Without (or with weak) ZMP feedback the position-controlled robot's ZMP error "
            "is large and only partly a lag (low r²): the multibody dynamics (legs' inertia, "
            "impacts) make the real ZMP deviate from the LIP ZMP of the desired COM motion, "
            "and the measured ZMP runs into the foot's edge, where the foot rolls. The LIP "
            "with one lag parameter cannot represent that (its ZMP is unbounded and its "
            "stability only needs T < 1/ω), so it does not predict the fall; the identified "
            "lag is a design input only where r² is high, which is what the ZMP feedback "
            "of the inner loop provides."
        )
    L += ["", "![ZMP lag fit](figures/zmp_lag_fit.png)", "",
          "![LIP prediction of the biped](figures/lip_prediction.png)", ""]  # fmt: skip
    return L
