"""The result object of the multibody biped benchmark (``verification.biped.bench``).

The writers (:mod:`verification.biped.report`, :mod:`verification.biped.figures`) import it;
it imports no writer.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from cpmodel.biped.render import RenderOutput
from cpmodel.gait import GaitPlan
from cpmodel.simulation import SimulationResult
from verification.biped.identification import LagIdentification
from verification.biped.impact import ImpactStats
from verification.biped.prediction import LipPrediction
from verification.biped.push import PushRecovery, PushResponse
from verification.metrics import RunMetrics
from verification.push_map import PushMap

__all__ = ["BipedBenchResult", "jsonable"]


def jsonable(obj: object) -> object:
    """Strict-JSON form: dataclasses/arrays/tuples converted, non-finite floats -> None."""
    if hasattr(obj, "__dataclass_fields__") and not isinstance(obj, type):
        return jsonable(asdict(obj))  # type: ignore[call-overload]
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, bool | int | str) or obj is None:
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, complex):
        return [jsonable(obj.real), jsonable(obj.imag)]
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)



@dataclass(frozen=True)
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
    pushes_stepping: list[PushRecovery] = field(default_factory=list)
    push_responses: list[PushResponse] = field(default_factory=list)
    push_map: PushMap | None = None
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

    def to_dict(self, findings: list[dict[str, object]] | None = None) -> dict[str, object]:
        """Strict-JSON-ready summary (``metrics.json``; non-finite values become null).

        Parameters
        ----------
        findings : list of dict, optional
            The report's findings (:func:`verification.biped.report.biped_findings`), stored
            under ``"findings"``; a result does not compute its own interpretation.
        """
        p = self.plan.params
        lag_rows = []
        for x in self.lags:
            d = asdict(x)
            d["margins"] = x.margins.to_dict()
            d["real_poles"] = x.real_poles
            lag_rows.append(d)
        return jsonable({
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
            "push_recovery_stepping": [asdict(x) for x in self.pushes_stepping],
            "push_response": [asdict(x) for x in self.push_responses],
            "push_map": None if self.push_map is None else self.push_map.to_dict(),
            "findings": [] if findings is None else findings,
            "render": None if self.render is None else {
                "gif": str(self.render.gif), "key_frames": [str(k) for k in self.render.key_frames],
                "backend": self.render.backend, "n_frames": self.render.n_frames},
            "render_note": self.render_note,
            "timings_s": self.timings,
        })  # type: ignore[return-value]  # fmt: skip
