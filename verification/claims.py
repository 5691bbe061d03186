"""Verification claims: one checked statement each (paper equation or figure vs. computation).

A :class:`VerificationClaim` holds the analytic value (closed form of the paper or an own
derivation), the computed value (python-control on the CasADi model, bisection, ...), the
tolerance and whether every element has :math:`|a - c| \\le \\text{tolerance} + \\text{rtol}\\,|a|`
(``rtol = 0`` by default: a maximum-absolute-error check).
Values may be scalars or arrays, real, complex or boolean (booleans compare as 0/1, so a
boolean claim needs tolerance 0). :class:`VerifyResult` collects the claims and the figures of
one ``cpwalk verify`` run. Both serialise to JSON without NaN or infinity tokens: non-finite
floats become the strings ``"nan"``, ``"inf"``, ``"-inf"`` and complex numbers
``{"re": ..., "im": ...}``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["VerificationClaim", "VerifyResult", "json_safe"]


def json_safe(value: Any) -> Any:
    """Convert ``value`` (numbers, arrays, mappings, sequences) to strict-JSON-safe objects."""
    if value is None or isinstance(value, str | bool):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        x = float(value)
        if math.isfinite(x):
            return x
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(value, complex | np.complexfloating):
        z = complex(value)
        return {"re": json_safe(z.real), "im": json_safe(z.imag)}
    if isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()] if value.ndim else json_safe(value.item())
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, Sequence):
        return [json_safe(v) for v in value]
    return str(value)


def _as_array(value: Any) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype == bool:
        return arr.astype(float)
    if np.iscomplexobj(arr):
        return arr.astype(complex)
    return arr.astype(float)


def _frozen(value: Any) -> np.ndarray:
    arr = np.array(value)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class VerificationClaim:
    """One checked statement.

    Attributes
    ----------
    claim_id : str
        Stable identifier, e.g. ``"eq27.poles.grid"``.
    reference : str
        Where the claim comes from, e.g. ``"eq. 27"``, ``"Fig. 11"``, ``"own derivation"``.
    description : str
        What is compared, in one sentence.
    analytic : ndarray
        The value predicted by the closed form (scalar or array).
    computed : ndarray
        The value computed independently (same shape as ``analytic``).
    tolerance : float
        Allowed absolute error (in the unit of the values).
    passed : bool
        Every element has :math:`|a - c| \\le` ``tolerance + rtol * |a|`` (False on shape
        mismatch, empty values or non-finite error).
    detail : str
        Units, grid, why the tolerance is what it is.
    rtol : float
        Additional relative tolerance (0 for a pure absolute-error claim).
    max_error : float
        :math:`\\max|\\text{analytic} - \\text{computed}|` (``inf`` on shape mismatch).
    n_points : int
        Number of compared values.
    """

    claim_id: str
    reference: str
    description: str
    analytic: np.ndarray
    computed: np.ndarray
    tolerance: float
    passed: bool
    detail: str = ""
    rtol: float = 0.0
    max_error: float = 0.0
    n_points: int = 1

    @classmethod
    def from_values(
        cls,
        claim_id: str,
        reference: str,
        description: str,
        analytic: Any,
        computed: Any,
        tolerance: float,
        *,
        rtol: float = 0.0,
        detail: str = "",
    ) -> VerificationClaim:
        """Build a claim and decide ``passed`` from the absolute error.

        ``passed`` is True iff every element satisfies
        :math:`|a - c| \\le \\text{tolerance} + \\text{rtol}\\,|a|` (with the default
        ``rtol = 0``: the maximum absolute error is at most ``tolerance``).

        Parameters
        ----------
        claim_id, reference, description : str
            See the class attributes.
        analytic, computed : scalar or array_like (real, complex or bool)
            Values to compare; shapes must match.
        tolerance : float
            Allowed absolute error, >= 0.
        rtol : float, optional
            Additional allowed error relative to ``|analytic|``, >= 0.
        detail : str, optional
            Free text for the report.
        """
        a, c = _as_array(analytic), _as_array(computed)
        tol, rel = float(tolerance), float(rtol)
        if not (math.isfinite(tol) and tol >= 0.0 and math.isfinite(rel) and rel >= 0.0):
            raise ValueError(f"tolerances must be finite and >= 0, got {tolerance!r}, {rtol!r}")
        passed = False
        if a.shape != c.shape:
            err = math.inf
            detail = f"shape mismatch {a.shape} vs {c.shape}; " + detail
        elif a.size == 0:
            err = math.inf
            detail = "no values to compare; " + detail
        else:
            diff = np.abs(a - c)
            if np.all(np.isfinite(diff)):
                err = float(np.max(diff))
                passed = bool(np.all(diff <= tol + rel * np.abs(a)))
            else:
                err = math.inf
        return cls(
            claim_id=claim_id,
            reference=reference,
            description=description,
            analytic=_frozen(analytic),
            computed=_frozen(computed),
            tolerance=tol,
            rtol=rel,
            passed=passed,
            detail=detail,
            max_error=err,
            n_points=int(max(a.size, 1)),
        )

    def summary_values(self) -> tuple[str, str]:
        """Short text for the report table: the values at the worst point (or the scalars)."""
        a, c = np.asarray(self.analytic), np.asarray(self.computed)
        if a.size <= 1 or a.shape != c.shape:
            return _fmt(a.ravel()[0] if a.size else a), _fmt(c.ravel()[0] if c.size else c)
        diff = np.abs(_as_array(a) - _as_array(c)).ravel()
        diff = np.where(np.isfinite(diff), diff, np.inf)
        i = int(np.argmax(diff))
        return _fmt(a.ravel()[i]), _fmt(c.ravel()[i])

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict of all fields."""
        return {
            "claim_id": self.claim_id,
            "reference": self.reference,
            "description": self.description,
            "analytic": json_safe(np.asarray(self.analytic)),
            "computed": json_safe(np.asarray(self.computed)),
            "tolerance": json_safe(self.tolerance),
            "rtol": json_safe(self.rtol),
            "max_error": json_safe(self.max_error),
            "n_points": self.n_points,
            "passed": self.passed,
            "detail": self.detail,
        }


def _fmt(value: Any) -> str:
    v = np.asarray(value).item() if np.ndim(value) == 0 else value
    if isinstance(v, bool | np.bool_):
        return str(bool(v))
    if isinstance(v, complex):
        if v.imag == 0.0:
            return f"{v.real:.10g}"
        return f"{v.real:.10g}{v.imag:+.10g}j"
    if isinstance(v, float | int):
        return f"{v:.10g}"
    return str(v)


@dataclass(frozen=True)
class VerifyResult:
    """All claims and figures of one verification run.

    Attributes
    ----------
    claims : tuple of VerificationClaim
    figures : tuple of str
        Paths of the written figures.
    notes : tuple of str
        Findings for the report (e.g. disagreements with the paper, with derivation).
    grid : dict
        The documented parameter grid and random-sample settings.
    elapsed : float
        Wall time of the run [s].
    """

    claims: tuple[VerificationClaim, ...]
    figures: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    grid: Mapping[str, Any] = field(default_factory=dict)
    elapsed: float = 0.0

    @property
    def passed(self) -> bool:
        """True if there is at least one claim and every claim passed."""
        return bool(self.claims) and all(c.passed for c in self.claims)

    @property
    def failed(self) -> list[VerificationClaim]:
        """The claims that failed."""
        return [c for c in self.claims if not c.passed]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {
            "passed": self.passed,
            "n_claims": len(self.claims),
            "n_failed": len(self.failed),
            "failed": [c.claim_id for c in self.failed],
            "elapsed_s": json_safe(self.elapsed),
            "grid": json_safe(dict(self.grid)),
            "notes": list(self.notes),
            "figures": list(self.figures),
            "claims": [c.to_dict() for c in self.claims],
        }
