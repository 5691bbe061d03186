r"""The largest survivable disturbance: a grid, then bisection, reported as a bracket.

Survival of a walking robot need not be monotone in the push size once constraints switch
(the tilting avoidance, a step limit, the timing of a touchdown). The search therefore
defines the limit as *the largest value such that every value on a grid below it survives*:

1. evaluate ``survives`` on the grid :math:`v_i = v_{max}\, i / n,\ i = 1 \dots n` from below;
   the first failing grid point :math:`v_j` ends the grid pass (:math:`v_0 = 0` must survive);
2. bisect between the last surviving grid point :math:`v_{j-1}` and :math:`v_j`, keeping a
   surviving lower and a failing upper end, until they are closer than ``tolerance``.

The result is the bracket ``(survived, failed)``: ``survived`` survived and every grid point
below it survived; ``failed`` did not survive (``None`` when even :math:`v_{max}` survived).
Used by the LIP capturability check (:mod:`verification.capturability`), the push maps
(:mod:`verification.push_map`) and the biped push search (:mod:`verification.biped.push`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from cpmodel._validation import check_nonnegative, check_positive, check_positive_int
from cpmodel.errors import InvalidParameterError

__all__ = ["Bracket", "largest_survivable"]


@dataclass(frozen=True)
class Bracket:
    """Result of :func:`largest_survivable`.

    ``survived``: the reported limit (every grid value below it and it survived);
    ``failed``: the smallest failing value found above it (``None``: none up to ``high``);
    ``trials``: the ``(value, survived)`` pairs in evaluation order.
    """

    survived: float
    failed: float | None
    trials: tuple[tuple[float, bool], ...]

    @property
    def width(self) -> float | None:
        """``failed - survived`` (``None`` when nothing failed)."""
        return None if self.failed is None else self.failed - self.survived


def largest_survivable(
    survives: Callable[[float], bool],
    high: float,
    *,
    n_grid: int = 8,
    tolerance: float = 1.0,
    low: float = 0.0,
) -> Bracket:
    """Largest value of a disturbance that survives, grid first, then bisection.

    Parameters
    ----------
    survives : callable
        ``survives(value) -> bool`` for a value in ``[low, high]`` (e.g. a force [N]).
    high : float
        Upper end of the grid (> ``low``).
    n_grid : int
        Number of grid points in ``(low, high]`` (>= 1).
    tolerance : float
        Bisection stops when the bracket is narrower than this (> 0, unit of the value).
    low : float
        Lower end (>= 0); it must survive, else the bracket is ``(low, low)``.

    Returns
    -------
    Bracket
    """
    lo = check_nonnegative(low, "low")
    hi_max = check_positive(high, "high")
    if hi_max <= lo:
        raise InvalidParameterError("high", high, f"> low = {lo:g}")
    n = check_positive_int(n_grid, "n_grid")
    tol = check_positive(tolerance, "tolerance")
    trials: list[tuple[float, bool]] = []

    def run(v: float) -> bool:
        ok = bool(survives(v))
        trials.append((v, ok))
        return ok

    if not run(lo):
        return Bracket(lo, lo, tuple(trials))
    last_ok, first_bad = lo, None
    for i in range(1, n + 1):
        v = lo + (hi_max - lo) * i / n
        if run(v):
            last_ok = v
        else:
            first_bad = v
            break
    if first_bad is None:
        return Bracket(last_ok, None, tuple(trials))
    while first_bad - last_ok > tol:
        mid = 0.5 * (last_ok + first_bad)
        if run(mid):
            last_ok = mid
        else:
            first_bad = mid
    return Bracket(last_ok, first_bad, tuple(trials))
