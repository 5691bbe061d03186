"""The one exception module of cpwalk.

Every error cpwalk raises on purpose derives from :class:`CPWalkError`. Leaves also subclass
the matching builtin, so ``except ValueError`` keeps working for callers that do not know
cpwalk.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = [
    "CPWalkError",
    "CampaignEnvironmentError",
    "CompilerUnavailableError",
    "FMUBuildError",
    "FMUCallError",
    "InvalidParameterError",
    "InvalidPlanError",
    "InvalidPolygonError",
    "SimulationError",
]


class CPWalkError(Exception):
    """Root of all cpwalk errors."""


class InvalidParameterError(CPWalkError, ValueError):
    """A parameter or argument is out of its allowed range, non-finite or of the wrong shape.

    Parameters
    ----------
    name : str
        Name of the offending parameter, as the user spelled it.
    value : Any
        The offending value (kept on the exception as ``.value``).
    allowed : str
        Human-readable allowed range, e.g. ``"> 0 m"``.
    detail : str, optional
        Extra explanation appended to the message.
    """

    def __init__(self, name: str, value: Any, allowed: str, detail: str = "") -> None:
        self.name = name
        self.value = value
        self.allowed = allowed
        msg = f"`{name}` must be {allowed}, got {_short(value)}"
        if detail:
            msg += f" ({detail})"
        super().__init__(msg)


class InvalidPolygonError(InvalidParameterError):
    """A support polygon has fewer than 3 vertices, is degenerate or is not convex."""


class InvalidPlanError(InvalidParameterError):
    """A gait plan cannot be realised (e.g. ``step_time <= dT_min``, overlapping feet)."""


class SimulationError(CPWalkError, RuntimeError):
    """A simulation could not be carried out (e.g. it produced non-finite values)."""


class CompilerUnavailableError(CPWalkError, RuntimeError):
    """No working C compiler was found (set ``$CC``), or compiling failed."""


class FMUBuildError(CPWalkError, RuntimeError):
    """Building, post-processing or validating an FMU failed.

    Parameters
    ----------
    model : str
        The FMU model.
    problems : sequence of str
        What went wrong (e.g. fmpy's validation problems), kept as ``.problems``.
    """

    def __init__(self, model: str, problems: Sequence[str]) -> None:
        self.model = model
        self.problems = list(problems)
        super().__init__(f"FMU {model}: " + "; ".join(self.problems))


class CampaignEnvironmentError(CPWalkError, RuntimeError):
    """A worker cannot run the campaign as the client would (version, sources, compiler), or
    no worker is left to run it."""


class FMUCallError(CPWalkError, RuntimeError):
    """An FMI call returned a status other than OK/warning.

    Parameters
    ----------
    instance : str
        Name of the FMU instance.
    call : str
        The FMI function that failed, e.g. ``"fmi2DoStep"``.
    time : float
        Communication time at which it failed [s].
    status : int
        The FMI status code.
    log : str, optional
        Messages the FMU logged.
    """

    def __init__(self, instance: str, call: str, time: float, status: int, log: str = "") -> None:
        self.instance = instance
        self.call = call
        self.time = time
        self.status = status
        self.log = log
        msg = f"FMU instance '{instance}': {call} returned status {status} at t = {time:.6g} s"
        if log:
            msg += f"; log: {log}"
        super().__init__(msg)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
