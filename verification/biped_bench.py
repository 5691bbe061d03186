"""Deprecated alias of :mod:`verification.biped` (removed in the next release).

The benchmark moved to :mod:`verification.biped.bench` (runner), ``.results``, ``.report``,
``.identification``, ``.prediction``, ``.impact``, ``.push``, ``.landing`` and ``.render``.
"""

import warnings

from verification.biped.bench import ZMP_FEEDBACK_SWEEP, run_biped_bench
from verification.biped.common import CONTROLLERS, biped_mass
from verification.biped.identification import (
    FALLEN_WINDOW,
    LagIdentification,
    first_order_zmp,
    identification_window,
    identify_lag,
)
from verification.biped.impact import ImpactStats, impact_stats, zmp_at_edge
from verification.biped.prediction import LipPrediction, lip_prediction, run_lip
from verification.biped.push import (
    PUSH_CASES,
    PushCase,
    PushRecovery,
    PushResponse,
    push_recovery,
    push_response,
)
from verification.biped.render import render_biped
from verification.biped.report import biped_findings, write_biped_report
from verification.biped.results import BipedBenchResult

__all__ = [
    "CONTROLLERS",
    "FALLEN_WINDOW",
    "PUSH_CASES",
    "ZMP_FEEDBACK_SWEEP",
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

warnings.warn(
    "verification.biped_bench is deprecated; import from verification.biped.* instead",
    DeprecationWarning,
    stacklevel=2,
)
