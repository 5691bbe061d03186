"""Validation helpers used at the door of every public constructor and function.

All messages read the same: "`com_height` must be > 0 m, got -0.1".
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cpmodel.errors import InvalidParameterError

__all__ = [
    "check_finite",
    "check_in_range",
    "check_nonnegative",
    "check_points",
    "check_positive",
    "check_positive_int",
]


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def check_finite(value: Any, name: str) -> float:
    """Return ``value`` as a finite float or raise :class:`InvalidParameterError`."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "a finite real number") from None
    if isinstance(value, bool) or not math.isfinite(x):
        raise InvalidParameterError(name, value, "a finite real number")
    return x


def check_positive(value: Any, name: str, unit: str = "") -> float:
    """Return ``value`` as a float > 0 or raise."""
    x = check_finite(value, name)
    if not x > 0.0:
        raise InvalidParameterError(name, value, f"> 0{_unit(unit)}")
    return x


def check_nonnegative(value: Any, name: str, unit: str = "") -> float:
    """Return ``value`` as a float >= 0 or raise."""
    x = check_finite(value, name)
    if not x >= 0.0:
        raise InvalidParameterError(name, value, f">= 0{_unit(unit)}")
    return x


def check_in_range(
    value: Any,
    name: str,
    low: float,
    high: float,
    unit: str = "",
    *,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
) -> float:
    """Return ``value`` as a float in the interval or raise, naming the interval."""
    x = check_finite(value, name)
    ok_low = x >= low if low_inclusive else x > low
    ok_high = x <= high if high_inclusive else x < high
    if not (ok_low and ok_high):
        lb = "[" if low_inclusive else "("
        hb = "]" if high_inclusive else ")"
        raise InvalidParameterError(name, value, f"in {lb}{low:g}, {high:g}{hb}{_unit(unit)}")
    return x


def check_positive_int(value: Any, name: str, *, allow_zero: bool = False) -> int:
    """Return ``value`` as an int > 0 (or >= 0) or raise."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InvalidParameterError(name, value, "an integer")
    n = int(value)
    if n < 0 or (n == 0 and not allow_zero):
        raise InvalidParameterError(name, value, ">= 0" if allow_zero else ">= 1")
    return n


def check_points(value: Any, name: str, dim: int = 2) -> tuple[np.ndarray, bool]:
    """Validate an array of points of shape ``(dim,)`` or ``(N, dim)``.

    Returns
    -------
    points : ndarray, shape (N, dim)
        Finite float64 copy, always 2-D.
    single : bool
        True if the input was a single point of shape ``(dim,)``.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            name, value, f"an array of shape ({dim},) or (N, {dim})"
        ) from None
    if arr.ndim == 1 and arr.shape[0] == dim:
        single = True
        arr = arr.reshape(1, dim)
    elif arr.ndim == 2 and arr.shape[1] == dim and arr.shape[0] >= 1:
        single = False
    else:
        raise InvalidParameterError(
            name, value, f"an array of shape ({dim},) or (N, {dim})", f"shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, "finite (no NaN or inf)")
    return arr, single
