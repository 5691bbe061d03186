r"""Identification of the biped's ZMP lag (eq. 24) and what the analysis of Sec. IV makes of it.

1. :func:`identify_zmp_lag`: output-error fit of the first-order lag :math:`T\dot p = p_{cmd} - p`
   from the commanded to the measured ZMP (:func:`first_order_zmp`, bounded scalar search),
   :math:`r^2` of the simulated first-order response.
2. :func:`identify_lag`: the fit on a run's window (:func:`identification_window`) fed into
   :mod:`verification.analysis`: margin :math:`1/\omega - T`, :math:`dT_{crit}` (28), the
   poles of (26), the loop margins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from cpmodel._validation import check_positive
from cpmodel.errors import InvalidParameterError
from cpmodel.plant import zmp_lag_response
from cpmodel.simulation import SimulationResult
from verification.analysis import (
    LoopMargins,
    closed_loop_poles,
    critical_dT,
    is_stable,
    loop_margins,
)

__all__ = [
    "FALLEN_WINDOW",
    "FALL_GUARD",
    "LagIdentification",
    "ZmpLagFit",
    "first_order_zmp",
    "identification_window",
    "identify_lag",
    "identify_zmp_lag",
]

#: Identification window of a run that falls: at most this long from t = 0 [s] (initial
#: double support and the first two steps of the benchmark plan) ...
FALLEN_WINDOW = 2.4
#: ... and ending at least this long before the fall [s].
FALL_GUARD = 0.5


def first_order_zmp(cmd: np.ndarray, p0: float, T: float, Ts: float) -> np.ndarray:
    r"""Response of the ZMP lag (24) to a held command, by the exact ZOH recurrence.

    .. math:: p_{k+1} = a\,p_k + (1 - a)\,p_{cmd,k}, \quad a = e^{-T_s/T}, \quad p_0 = p0

    (``T = 0``: :math:`p_{k+1} = p_{cmd,k}`): :func:`cpmodel.plant.zmp_lag_response`, the
    plant's own ZMP-lag step (one definition), used by the identification and the figures.

    Parameters
    ----------
    cmd : ndarray, shape (N,)
        Commanded ZMP, held over each sample [m].
    p0 : float
        ZMP at the first sample [m].
    T : float
        Lag of eq. (24) [s], >= 0.
    Ts : float
        Sample time [s].

    Returns
    -------
    ndarray, shape (N,)
        The ZMP at the samples [m].
    """
    return zmp_lag_response(cmd, p0, T, Ts)


@dataclass(frozen=True)
class ZmpLagFit:
    """First-order fit :math:`T\\dot p = p_{cmd} - p` (eq. 24) of a run's ZMP.

    ``T`` is fitted on both axes jointly, ``T_x``/``T_y`` per axis [s]; ``r_squared`` is the
    coefficient of determination of the simulated first-order response against the measured
    ZMP (both axes pooled), ``rms_residual`` [m] its RMS error, ``n_samples`` per axis.
    """

    T: float
    T_x: float
    T_y: float
    r_squared: float
    rms_residual: float
    n_samples: int


def identify_zmp_lag(
    result: SimulationResult, *, t_min: float = 0.0, t_max: float | None = None,
    max_lag: float = 0.5,
) -> ZmpLagFit:  # fmt: skip
    """Identify the ZMP lag :math:`T` of eq. (24) from a run: commanded -> measured ZMP.

    Output-error fit: the first-order ZOH model :math:`p_{k+1} = a p_k + (1 - a) p_{cmd,k}`,
    :math:`a = e^{-T_s/T}`, started at the measured :math:`p` at ``t_min``, is simulated
    from the recorded command and :math:`T \\in [0, \\text{max\\_lag}]` minimises the
    sum of squared errors to the measured ZMP over ``[t_min, t_max]`` (bounded scalar search).
    """
    t = result.time
    hi = t[-1] if t_max is None else t_max
    sel = (t >= t_min) & (t <= hi)
    if int(np.sum(sel)) < 10:
        raise InvalidParameterError("t_min/t_max", (t_min, t_max), "a window of >= 10 samples")
    ts = result.Ts
    data = [(result[f"zmp_cmd_{ax}"][sel], result[f"zmp_{ax}"][sel]) for ax in "xy"]

    def sse(T: float, axes: list[tuple[np.ndarray, np.ndarray]]) -> float:
        return float(sum(np.sum((first_order_zmp(c, p[0], T, ts) - p) ** 2) for c, p in axes))

    def fit(axes: list[tuple[np.ndarray, np.ndarray]]) -> float:
        r = minimize_scalar(lambda T: sse(T, axes), bounds=(0.0, max_lag), method="bounded",
                            options={"xatol": 1e-5})  # fmt: skip
        return float(r.x)

    T = fit(data)
    ss_res = sse(T, data)
    ss_tot = float(sum(np.sum((p - p.mean()) ** 2) for _c, p in data))
    n = len(data[0][1])
    return ZmpLagFit(
        T=T, T_x=fit(data[:1]), T_y=fit(data[1:]),
        r_squared=1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan"),
        rms_residual=math.sqrt(ss_res / (2 * n)), n_samples=n,
    )  # fmt: skip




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
