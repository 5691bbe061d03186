"""verification: analyses and reproductions of the paper (python-control checks, figures,
benchmark, report).

Analytic API (Sec. IV, on state-space models derived from the CasADi expressions):
:func:`closed_loop_poles`, :func:`critical_dT`, :func:`steady_state_com`, the sampled-data
analysis (:func:`discrete_closed_loop`, :func:`discrete_lag_limit`, :func:`discrete_dT_limit`)
and :func:`loop_margins`; CPS as a periodic system (Floquet multipliers of its step map,
beyond the paper): :func:`cps_step_map`, :func:`cps_lag_limit`, :func:`cps_stable_lags`.
:func:`run_verify` writes the claims report (``cpwalk verify``);
:func:`run_benchmark` the LIP benchmark (``cpwalk bench``).
"""

from verification.analysis import (
    ClosedLoopModel,
    DiscreteClosedLoop,
    LoopMargins,
    closed_form_poles,
    closed_form_steady_state_com,
    closed_loop_model,
    closed_loop_poles,
    critical_dT,
    critical_dT_from_poles,
    discrete_closed_loop,
    discrete_closed_loop_poles,
    discrete_dT_limit,
    discrete_lag_limit,
    is_stable,
    loop_margins,
    steady_state_com,
)
from verification.benchmark import BenchmarkResult, run_benchmark
from verification.claims import VerificationClaim, VerifyResult
from verification.cps_stability import (
    CpsStableLags,
    CpsStepMap,
    cps_floquet,
    cps_lag_limit,
    cps_multipliers,
    cps_stable_lags,
    cps_step_map,
)
from verification.metrics import RunMetrics, compute_metrics
from verification.verify import run_verify

__all__ = [
    "BenchmarkResult",
    "ClosedLoopModel",
    "CpsStableLags",
    "CpsStepMap",
    "DiscreteClosedLoop",
    "LoopMargins",
    "RunMetrics",
    "VerificationClaim",
    "VerifyResult",
    "closed_form_poles",
    "closed_form_steady_state_com",
    "closed_loop_model",
    "closed_loop_poles",
    "compute_metrics",
    "cps_floquet",
    "cps_lag_limit",
    "cps_multipliers",
    "cps_stable_lags",
    "cps_step_map",
    "critical_dT",
    "critical_dT_from_poles",
    "discrete_closed_loop",
    "discrete_closed_loop_poles",
    "discrete_dT_limit",
    "discrete_lag_limit",
    "is_stable",
    "loop_margins",
    "run_benchmark",
    "run_verify",
    "steady_state_com",
]
