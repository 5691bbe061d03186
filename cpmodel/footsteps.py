r"""Footstep plans: the JSON/TOML format, validation, the phase-record table, the plan rules
and generators of the common walks (issue 15).

A footstep plan is an ordered list of steps, each naming the swing foot and its new foothold
``(x, y, yaw)`` in the world frame [m, m, rad]; the controller walks it as a **table of phase
records** (:data:`cpmodel.cp_system.RECORD_FIELDS`: ``support, duration, left_x, left_y,
left_yaw, right_x, right_y, right_yaw, swing_height, final``; the feet are those at the *end*
of the phase; support 0 = double, 1 = left foot stance, 2 = right foot stance):

* row 0: the initial double support (``initial_ds_time``, the start stance);
* per step, in order: if its ``ds_time`` > 0 a double support of that duration (feet
  unchanged), then the single support (support: the stance foot, duration ``step_time``, the
  swing foot at its new foothold, the step's ``swing_height``);
* the last row: the final double support (``final_ds_time``, the final feet, ``final`` = 1).

Double-support rows carry the default ``swing_height``. The host feeds row :math:`k + W`
(:data:`cpmodel.cp_system.WINDOW`) at each phase change, the last row repeated past the end.
:func:`straight` reproduces the straight plan of the paper's benchmark
(:func:`cpmodel.cp_system.build_straight_plan_phase`) bit for bit.

The format (public contract; ``docs/footsteps.md``)::

    {"initial_ds_time": 0.8, "final_ds_time": 2.0,
     "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
     "steps": [{"side": "right", "x": 0.1, "y": -0.1, "yaw": 0.0,
                "step_time": 0.8, "swing_height": 0.05, "ds_time": 0.0}, ...]}

``steps`` and, per step, ``side``, ``x``, ``y``, ``yaw`` are required; the others default
to the scalar parameters (:class:`PlanDefaults`: ``step_time``, ``swing_height``,
``initial_ds_time``, ``final_ds_time`` of :mod:`cpmodel.parameters`; ``ds_time`` 0; ``start``:
feet at :math:`x = 0`, :math:`y = \pm` ``step_width``/2, yaw 0). Steps alternate feet (the
first step's side is free). Numbers are JSON numbers (no NaN/Infinity; integers allowed);
unknown or duplicate keys, wrong types and out-of-range values are errors
(:class:`~cpmodel.errors.InvalidPlanError` naming the step and the key). Bounds
(:data:`LIMITS`): positions within ±10⁴ m, :math:`|yaw| \le` :data:`MAX_YAW` = 10³ rad (yaw
is not wrapped: the swing interpolates it, so a plan keeps it continuous), durations in the
ranges of the parameter table, ``ds_time`` in [0, 60] s, at most 10⁴ steps, at most
:data:`MAX_TEXT_BYTES` bytes of UTF-8 text, numbers of at most :data:`MAX_NUMBER_LENGTH`
characters. TOML files with the same keys are accepted too (:meth:`FootstepPlan.from_toml`).

Feasibility (:func:`check_plan`) evaluates the one rule Function :func:`build_footstep_rules`
per step (the same Function is generated as C for the FMUs): reach, lateral offset (no leg
crossing), relative yaw, no foot overlap, step-time limits; plus the parameter table's
duration rules (:data:`cpmodel.parameters.RULES`) for every phase duration.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any, Literal

import casadi as ca
import numpy as np

from cpmodel.cp_system import RECORD_FIELDS
from cpmodel.errors import InvalidParameterError, InvalidPlanError
from cpmodel.parameters import (
    Range,
    check_parameter,
    check_parameters,
    default_values,
    parameter,
)

__all__ = [
    "LIMITS",
    "LIMIT_NAMES",
    "MAX_NUMBER_LENGTH",
    "MAX_STEPS",
    "MAX_TEXT_BYTES",
    "MAX_YAW",
    "RULE_NAMES",
    "Footstep",
    "FootstepPlan",
    "PlanDefaults",
    "arc",
    "backward",
    "build_footstep_rules",
    "check_plan",
    "side_steps",
    "straight",
    "turn_in_place",
]

Side = Literal["left", "right"]

#: Largest number of steps of a plan (the table's ``n_steps`` range).
MAX_STEPS = int(parameter("n_steps").range.high)  # type: ignore[union-attr]
#: Largest |yaw| of a foothold [rad] (not wrapped; ~160 turns).
MAX_YAW = 1e3
#: Largest plan text, UTF-8 bytes (10^4 steps of ~150 characters fit 4 times over).
MAX_TEXT_BYTES = 1 << 22
#: Longest JSON number token [characters].
MAX_NUMBER_LENGTH = 64

_POSITION = Range(-1e4, 1e4)
_YAW = Range(-MAX_YAW, MAX_YAW)
#: Key -> (allowed range, unit) of every number of the format (durations: the table's).
LIMITS: dict[str, tuple[Range, str]] = {
    "x": (_POSITION, "m"),
    "y": (_POSITION, "m"),
    "yaw": (_YAW, "rad"),
    "step_time": (parameter("step_time").range, "s"),  # type: ignore[dict-item]
    "swing_height": (parameter("swing_height").range, "m"),  # type: ignore[dict-item]
    "ds_time": (Range(0.0, parameter("step_time").range.high), "s"),  # type: ignore[union-attr]
    "initial_ds_time": (parameter("initial_ds_time").range, "s"),  # type: ignore[dict-item]
    "final_ds_time": (parameter("final_ds_time").range, "s"),  # type: ignore[dict-item]
}
_TOP_KEYS = ("initial_ds_time", "final_ds_time", "start", "steps")
_STEP_KEYS = ("side", "x", "y", "yaw", "step_time", "swing_height", "ds_time")
_REQUIRED_STEP_KEYS = ("side", "x", "y", "yaw")
_POSE_KEYS = ("x", "y", "yaw")

Pose = tuple[float, float, float]


# ----------------------------------------------------------------------------- validation
def _number(value: Any, name: str, key: str) -> float:
    """A finite number in the range of ``key`` (bool is no number)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise InvalidPlanError(name, value, "a number")
    try:
        x = float(value)
    except OverflowError:
        raise InvalidPlanError(name, value, "a finite number") from None
    if not math.isfinite(x):
        raise InvalidPlanError(name, value, "a finite number")
    r, unit = LIMITS[key]
    if not r.contains(x):
        raise InvalidPlanError(name, value, r.text(unit))
    return x


def _pose(value: Any, name: str) -> Pose:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise InvalidPlanError(name, value, "a list [x, y, yaw] of 3 numbers")
    return tuple(_number(v, f"{name}[{i}]", k) for i, (v, k) in  # type: ignore[return-value]
                 enumerate(zip(value, _POSE_KEYS, strict=True)))  # fmt: skip


def _optional(value: float | None, name: str, key: str) -> float | None:
    return None if value is None else _number(value, name, key)


@dataclass(frozen=True)
class Footstep:
    """One step: the swing foot ``side`` lands at ``(x, y, yaw)`` (world frame).

    Parameters
    ----------
    side : {"left", "right"}
        The swing foot.
    x, y : float
        New foothold [m].
    yaw : float
        New foot yaw [rad] (not wrapped).
    step_time : float, optional
        Single-support duration [s] (default: the parameter ``step_time``).
    swing_height : float, optional
        Peak foot lift [m] (default: the parameter ``swing_height``).
    ds_time : float, optional
        Double support before the step [s] (default 0: none).
    """

    side: Side
    x: float
    y: float
    yaw: float
    step_time: float | None = None
    swing_height: float | None = None
    ds_time: float | None = None

    def _validated(self, index: int) -> Footstep:
        name = f"steps[{index}]"
        if self.side not in ("left", "right"):
            raise InvalidPlanError(f"{name}.side", self.side, "'left' or 'right'")
        vals = {k: _number(getattr(self, k), f"{name}.{k}", k) for k in _POSE_KEYS}
        opts = {k: _optional(getattr(self, k), f"{name}.{k}", k)
                for k in ("step_time", "swing_height", "ds_time")}  # fmt: skip
        return Footstep(self.side, **vals, **opts)  # type: ignore[arg-type]


@dataclass(frozen=True)
class PlanDefaults:
    """The scalar parameters a plan's missing keys default to (the parameter table's).

    Parameters
    ----------
    step_width : float
        Start stance: feet at :math:`y = \\pm` ``step_width``/2 [m].
    step_time, swing_height, initial_ds_time, final_ds_time : float
        [s], [m], [s], [s].
    """

    step_width: float = float(parameter("step_width").default)
    step_time: float = float(parameter("step_time").default)
    swing_height: float = float(parameter("swing_height").default)
    initial_ds_time: float = float(parameter("initial_ds_time").default)
    final_ds_time: float = float(parameter("final_ds_time").default)

    def __post_init__(self) -> None:
        for name in ("step_width", "step_time", "swing_height", "initial_ds_time",
                     "final_ds_time"):  # fmt: skip
            check_parameter(name, getattr(self, name))

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any] | None = None) -> PlanDefaults:
        """The defaults from parameter values (table names; missing: table defaults)."""
        values = values or {}
        return cls(**{k: float(values[k]) for k in ("step_width", "step_time",
                      "swing_height", "initial_ds_time", "final_ds_time") if k in values})


@dataclass(frozen=True)
class FootstepPlan:
    """A footstep plan (validated on construction).

    Parameters
    ----------
    steps : tuple of Footstep
        In order; sides alternate.
    initial_ds_time, final_ds_time : float, optional
        [s] (default: the parameters of the same names).
    start : tuple of two (x, y, yaw), optional
        Start feet (left, right) [m, m, rad] (default: :class:`PlanDefaults`'s stance).
    """

    steps: tuple[Footstep, ...]
    initial_ds_time: float | None = None
    final_ds_time: float | None = None
    start: tuple[Pose, Pose] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.steps, tuple | list):
            raise InvalidPlanError("steps", self.steps, "a list of steps")
        if len(self.steps) > MAX_STEPS:
            raise InvalidPlanError("steps", f"{len(self.steps)} steps",
                                   f"at most {MAX_STEPS} steps")  # fmt: skip
        steps = []
        for i, s in enumerate(self.steps):
            if not isinstance(s, Footstep):
                raise InvalidPlanError(f"steps[{i}]", s, "a Footstep")
            steps.append(s._validated(i))
            if i > 0 and steps[i].side == steps[i - 1].side:
                other = "left" if s.side == "right" else "right"
                raise InvalidPlanError(f"steps[{i}].side", s.side, repr(other),
                                       f"steps alternate feet; steps[{i - 1}] swings the "
                                       f"{s.side} foot too")  # fmt: skip
        object.__setattr__(self, "steps", tuple(steps))
        for k in ("initial_ds_time", "final_ds_time"):
            object.__setattr__(self, k, _optional(getattr(self, k), k, k))
        if self.start is not None:
            if not isinstance(self.start, tuple | list) or len(self.start) != 2:
                raise InvalidPlanError("start", self.start, "(left, right) poses")
            object.__setattr__(self, "start", (_pose(self.start[0], "start.left"),
                                               _pose(self.start[1], "start.right")))

    # ----------------------------------------------------------------- reading
    @classmethod
    def from_dict(cls, data: Any) -> FootstepPlan:
        """The plan of a parsed JSON/TOML document (strict: unknown keys, wrong types)."""
        if not isinstance(data, dict):
            raise InvalidPlanError("plan", data, "an object with the key 'steps'")
        for key in data:
            if key not in _TOP_KEYS:
                raise InvalidPlanError(str(key), data[key], "a key of a footstep plan ("
                                       + ", ".join(_TOP_KEYS) + ")", "unknown key")
        if "steps" not in data:
            raise InvalidPlanError("steps", None, "given (a list of steps)", "missing key")
        raw = data["steps"]
        if not isinstance(raw, list):
            raise InvalidPlanError("steps", raw, "a list of steps")
        if len(raw) > MAX_STEPS:
            raise InvalidPlanError("steps", f"{len(raw)} steps", f"at most {MAX_STEPS} steps")
        steps = []
        for i, s in enumerate(raw):
            name = f"steps[{i}]"
            if not isinstance(s, dict):
                raise InvalidPlanError(name, s, "an object (a step)")
            for key in s:
                if key not in _STEP_KEYS:
                    raise InvalidPlanError(f"{name}.{key}", s[key], "a key of a step ("
                                           + ", ".join(_STEP_KEYS) + ")", "unknown key")
            for key in _REQUIRED_STEP_KEYS:
                if key not in s:
                    raise InvalidPlanError(f"{name}.{key}", None, "given", "missing key")
            if not isinstance(s["side"], str) or s["side"] not in ("left", "right"):
                raise InvalidPlanError(f"{name}.side", s["side"], "'left' or 'right'")
            vals = {k: _number(s[k], f"{name}.{k}", k) for k in _STEP_KEYS[1:] if k in s}
            steps.append(Footstep(s["side"], **vals))
        start = None
        if "start" in data:
            st = data["start"]
            if not isinstance(st, dict):
                raise InvalidPlanError("start", st, "an object {left: [x, y, yaw], right: ...}")
            for key in st:
                if key not in ("left", "right"):
                    raise InvalidPlanError(f"start.{key}", st[key], "'left' or 'right'",
                                           "unknown key")  # fmt: skip
            for key in ("left", "right"):
                if key not in st:
                    raise InvalidPlanError(f"start.{key}", None, "given", "missing key")
            start = (_pose(st["left"], "start.left"), _pose(st["right"], "start.right"))
        ds = {k: _number(data[k], k, k) for k in ("initial_ds_time", "final_ds_time")
              if k in data}  # fmt: skip
        return cls(tuple(steps), start=start, **ds)

    @classmethod
    def from_json(cls, text: str) -> FootstepPlan:
        """Parse the JSON format (strict JSON: no NaN/Infinity, no duplicate keys).

        Raises
        ------
        InvalidPlanError
            Malformed JSON, or a plan that breaks a rule of the format (named).
        """
        if not isinstance(text, str):
            raise InvalidPlanError("footsteps", text, "a JSON text (str)")
        n_bytes = len(text.encode("utf-8", "surrogatepass"))
        if n_bytes > MAX_TEXT_BYTES:
            raise InvalidPlanError("footsteps", f"{n_bytes} bytes",
                                   f"at most {MAX_TEXT_BYTES} bytes")  # fmt: skip
        try:
            data = json.loads(text, object_pairs_hook=_no_duplicates,
                              parse_constant=_no_constant, parse_float=_json_number,
                              parse_int=_json_number)  # fmt: skip
        except json.JSONDecodeError as exc:
            raise InvalidPlanError("footsteps", _excerpt(text, exc.pos), "valid JSON",
                                   f"{exc.msg} at line {exc.lineno} column {exc.colno}"
                                   ) from None
        except RecursionError:
            raise InvalidPlanError("footsteps", "deeply nested JSON", "a footstep plan",
                                   "nesting too deep") from None
        return cls.from_dict(data)

    @classmethod
    def from_toml(cls, text: str) -> FootstepPlan:
        """Parse a TOML plan (the same keys; ``[start]``, ``[[steps]]`` tables)."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InvalidPlanError("footsteps", "TOML text", "valid TOML", str(exc)) from None
        return cls.from_dict(data)

    @classmethod
    def from_file(cls, path: str | Path) -> FootstepPlan:
        """Read a plan file: TOML if it ends in ``.toml``, else JSON (UTF-8)."""
        p = Path(path)
        try:
            raw = p.read_bytes()
        except OSError as exc:
            raise InvalidParameterError("path", str(path), "a readable file", str(exc)) from None
        if len(raw) > MAX_TEXT_BYTES:
            raise InvalidPlanError("footsteps", f"{len(raw)} bytes",
                                   f"at most {MAX_TEXT_BYTES} bytes")  # fmt: skip
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InvalidPlanError("footsteps", str(path), "UTF-8 text", str(exc)) from None
        if p.suffix.lower() == ".toml":
            return cls.from_toml(text)
        return cls.from_json(text)

    # ----------------------------------------------------------------- writing
    def to_dict(self) -> dict[str, Any]:
        """The plan as the JSON document (keys left at their defaults omitted)."""
        out: dict[str, Any] = {}
        for k in ("initial_ds_time", "final_ds_time"):
            if getattr(self, k) is not None:
                out[k] = getattr(self, k)
        if self.start is not None:
            out["start"] = {"left": list(self.start[0]), "right": list(self.start[1])}
        out["steps"] = [{k: getattr(s, k) for k in _STEP_KEYS if getattr(s, k) is not None}
                        for s in self.steps]  # fmt: skip
        return out

    def to_json(self, indent: int | None = None) -> str:
        """The JSON text (floats in their shortest round-trip form: parses back exactly)."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    # ----------------------------------------------------------------- the table
    def start_feet(self, defaults: PlanDefaults | None = None) -> tuple[Pose, Pose]:
        """The start feet (left, right) [m, m, rad]."""
        d = defaults or PlanDefaults()
        if self.start is not None:
            return self.start
        half = 0.5 * d.step_width
        return (0.0, half, 0.0), (0.0, -half, 0.0)

    def feet_after(self, defaults: PlanDefaults | None = None) -> list[tuple[Pose, Pose]]:
        """The feet (left, right) before the first step and after each step."""
        left, right = self.start_feet(defaults)
        out = [(left, right)]
        for s in self.steps:
            if s.side == "left":
                left = (s.x, s.y, s.yaw)
            else:
                right = (s.x, s.y, s.yaw)
            out.append((left, right))
        return out

    def records(self, defaults: PlanDefaults | None = None) -> np.ndarray:
        """The table of phase records, shape ``(n_phases, 10)`` (module docstring).

        Parameters
        ----------
        defaults : PlanDefaults, optional
            Values of the keys the plan leaves out (default: the parameter table's).
        """
        d = defaults or PlanDefaults()
        h = d.swing_height
        feet = self.feet_after(d)

        def row(support: float, duration: float, lr: tuple[Pose, Pose], lift: float,
                final: float) -> list[float]:  # fmt: skip
            return [support, duration, *lr[0], *lr[1], lift, final]

        ids = d.initial_ds_time if self.initial_ds_time is None else self.initial_ds_time
        rows = [row(0.0, ids, feet[0], h, 0.0)]
        for i, s in enumerate(self.steps):
            if s.ds_time is not None and s.ds_time > 0.0:
                rows.append(row(0.0, s.ds_time, feet[i], h, 0.0))
            support = 2.0 if s.side == "left" else 1.0
            rows.append(row(support, d.step_time if s.step_time is None else s.step_time,
                            feet[i + 1], h if s.swing_height is None else s.swing_height, 0.0))
        fds = d.final_ds_time if self.final_ds_time is None else self.final_ds_time
        rows.append(row(0.0, fds, feet[-1], h, 1.0))
        out = np.array(rows, dtype=float)
        assert out.shape[1] == len(RECORD_FIELDS)
        return out


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise InvalidPlanError(k, v, "given once", "duplicate key")
        out[k] = v
    return out


def _no_constant(name: str) -> float:
    raise InvalidPlanError("footsteps", name, "a finite JSON number", "not JSON")


def _json_number(token: str) -> float:
    if len(token) > MAX_NUMBER_LENGTH:
        raise InvalidPlanError("footsteps", token, f"a number of at most {MAX_NUMBER_LENGTH} "
                               "characters")  # fmt: skip
    return float(token)


def _excerpt(text: str, pos: int) -> str:
    return text[max(0, pos - 20) : pos + 20]


# ------------------------------------------------------------------------------- the rules
#: The rules of :func:`build_footstep_rules`, in the order of its output ``margins``
#: (a rule holds iff its margin >= 0).
RULE_NAMES: tuple[str, ...] = (
    "max_step_length", "min_step_width", "max_step_width", "max_step_yaw",
    "max_step_yaw_before", "no_overlap", "no_overlap_swing", "min_step_time", "max_step_time",
)  # fmt: skip
#: Blend values h of the swing path sampled by the no-overlap rule during the swing.
_SWING_SAMPLES = (0.25, 0.5, 0.75)


def _rot_T(yaw: ca.SX, v: ca.SX) -> ca.SX:
    """``v`` in a frame rotated by ``yaw`` (R(yaw)^T v)."""
    c, s = ca.cos(yaw), ca.sin(yaw)
    return ca.vertcat(c * v[0] + s * v[1], -s * v[0] + c * v[1])


def _sat_gap(a: ca.SX, b: ca.SX, length: ca.SX, width: ca.SX) -> ca.SX:
    """Separating-axis gap of two rectangles (x, y, yaw), > 0: disjoint (a lower bound of
    their distance), <= 0: overlapping or touching."""
    d = b[:2] - a[:2]
    hl, hw = 0.5 * length, 0.5 * width
    axes = []
    for f in (a, b):
        c, s = ca.cos(f[2]), ca.sin(f[2])
        axes += [ca.vertcat(c, s), ca.vertcat(-s, c)]
    gaps = []
    for n in axes:
        extent = 0
        for f in (a, b):
            c, s = ca.cos(f[2]), ca.sin(f[2])
            extent = extent + hl * ca.fabs(c * n[0] + s * n[1]) + hw * ca.fabs(-s * n[0]
                                                                                + c * n[1])
        gaps.append(ca.fabs(d[0] * n[0] + d[1] * n[1]) - extent)
    return ca.mmax(ca.vertcat(*gaps))


@cache
def build_footstep_rules() -> ca.Function:
    r"""The feasibility measures of one step, and its rule margins (>= 0: the rule holds).

    ``(stance, swing_before, swing_after, swing_left, step_time, limits, foot_length,
    foot_width) -> (step_length, step_lateral, yaw_after, yaw_before, gap, swing_gap,
    margins)``; feet are ``(x, y, yaw)`` [m, m, rad], ``swing_left`` 1 if the left foot
    swings, ``limits`` = (``max_step_length``, ``min_step_width``, ``max_step_width``,
    ``min_step_time``, ``max_step_time``, ``max_step_yaw``).

    * ``step_length``, ``step_lateral``: the landing foot in the stance foot's frame,
      :math:`R(\psi_s)^T (p_{after} - p_s)`, lateral signed to the swing foot's own side
      (+y for the left foot): :math:`|l| \le l_{max}`,
      :math:`w_{min} \le w \le w_{max}` (no leg crossing);
    * ``yaw_after``, ``yaw_before``: :math:`\psi - \psi_s` of the swing foot at touch-down
      and lift-off (not wrapped: the swing interpolates the yaw, so the hip turns through
      every value in between), :math:`|\cdot| \le \psi_{max}`;
    * ``gap``: separating-axis gap of the stance and landing soles (rectangles
      ``foot_length`` x ``foot_width`` centred at the ankles), ``swing_gap``: its minimum
      over the swing path at the blend values :data:`_SWING_SAMPLES` (position and yaw as
      :func:`cpmodel.cp_system.build_swing_feet`): :math:`\ge 0` (touching allowed);
    * ``step_time`` within :math:`[t_{min}, t_{max}]`.

    ``margins`` lists the rules in the order :data:`RULE_NAMES`.
    """
    stance, before, after = ca.SX.sym("stance", 3), ca.SX.sym("swing_before", 3), ca.SX.sym(
        "swing_after", 3)
    left, t_step = ca.SX.sym("swing_left"), ca.SX.sym("step_time")
    lim = ca.SX.sym("limits", 6)
    length, width = ca.SX.sym("foot_length"), ca.SX.sym("foot_width")
    rel = _rot_T(stance[2], after[:2] - stance[:2])
    forward = rel[0]
    lateral = ca.if_else(left > 0.5, rel[1], -rel[1])
    yaw_after = after[2] - stance[2]
    yaw_before = before[2] - stance[2]
    gap = _sat_gap(stance, after, length, width)
    swing = []
    for h in _SWING_SAMPLES:
        swing.append(_sat_gap(stance, before + h * (after - before), length, width))
    swing_gap = ca.mmin(ca.vertcat(*swing))
    max_len, min_w, max_w, min_t, max_t, max_yaw = (lim[i] for i in range(6))
    margins = ca.vertcat(
        max_len - ca.fabs(forward), lateral - min_w, max_w - lateral,
        max_yaw - ca.fabs(yaw_after), max_yaw - ca.fabs(yaw_before), gap, swing_gap,
        t_step - min_t, max_t - t_step,
    )  # fmt: skip
    return ca.Function(
        "footstep_rules",
        [stance, before, after, left, t_step, lim, length, width],
        [forward, lateral, yaw_after, yaw_before, gap, swing_gap, margins],
        ["stance", "swing_before", "swing_after", "swing_left", "step_time", "limits",
         "foot_length", "foot_width"],
        ["step_length", "step_lateral", "yaw_after", "yaw_before", "gap", "swing_gap",
         "margins"],
    )  # fmt: skip


#: The ``limits`` input of :func:`build_footstep_rules`, in order.
LIMIT_NAMES = ("max_step_length", "min_step_width", "max_step_width", "min_step_time",
                "max_step_time", "max_step_yaw")  # fmt: skip
#: rule -> (measure shown, limit shown: a limit name, "0" or "")
_RULE_TEXT = {
    "max_step_length": ("|step length| in the stance frame", "<= max_step_length = {} m"),
    "min_step_width": ("lateral offset in the stance frame", ">= min_step_width = {} m"),
    "max_step_width": ("lateral offset in the stance frame", "<= max_step_width = {} m"),
    "max_step_yaw": ("|yaw - stance yaw| at touch-down", "<= max_step_yaw = {} rad"),
    "max_step_yaw_before": ("|yaw - stance yaw| at lift-off", "<= max_step_yaw = {} rad"),
    "no_overlap": ("separating gap of the soles", ">= 0 m (the soles overlap)"),
    "no_overlap_swing": ("separating gap of the soles during the swing",
                         ">= 0 m (the soles overlap)"),
    "min_step_time": ("step_time", ">= min_step_time = {} s"),
    "max_step_time": ("step_time", "<= max_step_time = {} s"),
}


def _controller_values(params: Mapping[str, Any] | None) -> dict[str, Any]:
    """Validated controller parameter values (missing: table defaults)."""
    model = "CapturePointController"
    values = dict(params or {})
    check_parameters(values, model)
    out: dict[str, Any] = default_values(model)
    out.update(values)
    return out


def check_plan(plan: FootstepPlan, params: Mapping[str, Any] | None = None) -> None:
    """Check a plan's feasibility: :func:`build_footstep_rules` per step, and the parameter
    table's duration rules (> ``dT_min``, :math:`\\omega t \\le 600`) for every phase.

    Parameters
    ----------
    plan : FootstepPlan
    params : mapping, optional
        Controller parameter values (table names, :mod:`cpmodel.parameters`; missing ones
        take the table defaults): the limits, ``foot_length``, ``foot_width``, the
        defaults of the plan's missing keys, ``dT_min``, ``gravity``, ``com_height``.

    Raises
    ------
    InvalidPlanError
        The first violated rule, naming the step (``steps[i]``), the rule, the value and
        the limit.
    InvalidParameterError
        ``params`` is invalid.
    """
    if not isinstance(plan, FootstepPlan):
        raise InvalidParameterError("plan", plan, "a FootstepPlan")
    values = _controller_values(params)
    d = PlanDefaults.from_parameters(values)
    table = plan.records(d)
    # durations: the table's rules (step_time > dT_min, omega t <= 600, ...)
    base = {k: values[k] for k in ("gravity", "com_height", "dT_min")}
    seen: set[tuple[str, float]] = set()
    phase_of = _phase_names(plan)
    for j, duration in enumerate(table[:, 1]):
        key = "step_time" if table[j, 0] > 0.5 else ("final_ds_time" if j == len(table) - 1
                                                      else "initial_ds_time")  # fmt: skip
        if (key, float(duration)) in seen:
            continue
        try:
            check_parameters({**base, key: float(duration)}, "CapturePointController")
        except InvalidParameterError as exc:
            # the rule of `key` (the table's), told for this phase's duration
            msg = str(exc)
            tail = msg[msg.find(", got ") :]
            detail = tail[tail.find(" (") + 2 : -1] if " (" in tail else ""
            raise InvalidPlanError(f"{phase_of[j]} duration", exc.value, exc.allowed,
                                   detail) from None
        seen.add((key, float(duration)))
    if not plan.steps:
        return
    rules = build_footstep_rules()
    feet = plan.feet_after(d)
    n = len(plan.steps)
    stance = np.empty((3, n))
    before = np.empty((3, n))
    after = np.empty((3, n))
    left = np.empty(n)
    t_step = np.empty(n)
    for i, s in enumerate(plan.steps):
        lf, rf = feet[i]
        is_left = s.side == "left"
        stance[:, i] = rf if is_left else lf
        before[:, i] = lf if is_left else rf
        after[:, i] = feet[i + 1][0] if is_left else feet[i + 1][1]
        left[i] = 1.0 if is_left else 0.0
        t_step[i] = d.step_time if s.step_time is None else s.step_time
    lim = np.array([float(values[k]) for k in LIMIT_NAMES])
    out = rules.map(n)(stance, before, after, left, t_step, np.tile(lim[:, None], (1, n)),
                       float(values["foot_length"]), float(values["foot_width"]))
    margins = np.array(out[-1])  # (n_rules, n)
    measures = {
        "max_step_length": np.abs(np.array(out[0]).ravel()),
        "min_step_width": np.array(out[1]).ravel(),
        "max_step_width": np.array(out[1]).ravel(),
        "max_step_yaw": np.abs(np.array(out[2]).ravel()),
        "max_step_yaw_before": np.abs(np.array(out[3]).ravel()),
        "no_overlap": np.array(out[4]).ravel(),
        "no_overlap_swing": np.array(out[5]).ravel(),
        "min_step_time": t_step,
        "max_step_time": t_step,
    }
    bad = np.argwhere(~(margins >= 0.0))  # NaN counts as a violation
    if bad.size == 0:
        return
    i = int(bad[:, 1].min())
    r = int(bad[bad[:, 1] == i, 0].min())
    rule = RULE_NAMES[r]
    what, limit = _RULE_TEXT[rule]
    limit_name = {"max_step_yaw_before": "max_step_yaw"}.get(rule, rule)
    limit_text = limit.format(f"{float(values[limit_name]):g}") if "{}" in limit else limit
    raise InvalidPlanError(f"steps[{i}]", float(measures[rule][i]), limit_text,
                           f"rule {rule}: {what}; {plan.steps[i].side} foot to "
                           f"({plan.steps[i].x:g}, {plan.steps[i].y:g}, {plan.steps[i].yaw:g})")


def _phase_names(plan: FootstepPlan) -> list[str]:
    """Name of each row of the record table (for messages)."""
    names = ["initial_ds_time"]
    for i, s in enumerate(plan.steps):
        if s.ds_time is not None and s.ds_time > 0.0:
            names.append(f"steps[{i}].ds_time")
        names.append(f"steps[{i}].step_time")
    names.append("final_ds_time")
    return names


# -------------------------------------------------------------------------------- generators
def _common(step_time: float | None, swing_height: float | None) -> dict[str, Any]:
    return {"step_time": step_time, "swing_height": swing_height}


def _side(first_swing: Side, i: int) -> Side:
    if first_swing not in ("left", "right"):
        raise InvalidParameterError("first_swing", first_swing, "'left' or 'right'")
    other: Side = "left" if first_swing == "right" else "right"
    return first_swing if i % 2 == 0 else other


def straight(
    n_steps: int = 5,
    step_length: float = 0.10,
    step_width: float = 0.20,
    first_swing: Side = "right",
    *,
    step_time: float = 0.8,
    swing_height: float = 0.05,
    initial_ds_time: float = 0.8,
    final_ds_time: float = 2.0,
) -> FootstepPlan:
    """The straight plan of the paper's benchmark (defaults: DESIGN.md), bit for bit the
    records of :func:`cpmodel.cp_system.build_straight_plan_phase`.

    Step :math:`i` (1-based) puts the swing foot at :math:`x = i L` on its own side
    (:math:`y = \\pm w/2`); the feet start at :math:`x = 0 \\cdot L`. No closing step: the
    last two footholds are ``step_length`` apart (the paper's benchmark).

    Parameters
    ----------
    n_steps : int
        Number of steps (0 .. 10^4).
    step_length : float
        [m] (negative: backward).
    step_width : float
        Lateral distance of the feet centres [m].
    first_swing : {"right", "left"}
    step_time, swing_height, initial_ds_time, final_ds_time : float
        [s], [m], [s], [s].
    """
    n = check_parameter("n_steps", n_steps)
    length = check_parameter("step_length", step_length)
    half = 0.5 * check_parameter("step_width", step_width)
    x0 = 0.0 * length
    steps = []
    for i in range(1, n + 1):
        side = _side(first_swing, i - 1)
        steps.append(Footstep(side, float(i) * length, half if side == "left" else -half, 0.0,
                              step_time, swing_height))
    return FootstepPlan(tuple(steps), initial_ds_time, final_ds_time,
                        ((x0, half, 0.0), (x0, -half, 0.0)))


def _closing(steps: list[Footstep], feet: dict[str, Pose], half: float, first: Side,
             **common: Any) -> None:  # fmt: skip
    """Append the step that puts the trailing foot beside the last one, parallel."""
    last = steps[-1].side if steps else ("left" if first == "right" else "right")
    mover: Side = "left" if last == "right" else "right"
    x, y, yaw = feet[last]
    sign = 1.0 if mover == "left" else -1.0  # the mover's side of the last foot
    px = x - math.sin(yaw) * (sign * 2.0 * half)
    py = y + math.cos(yaw) * (sign * 2.0 * half)
    steps.append(Footstep(mover, px, py, yaw, **common))
    feet[mover] = (px, py, yaw)


def _pose_on_frame(cx: float, cy: float, yaw: float, lateral: float) -> Pose:
    """The point ``lateral`` to the left of (cx, cy) in the frame of heading ``yaw``."""
    return (cx - math.sin(yaw) * lateral, cy + math.cos(yaw) * lateral, yaw)


def arc(
    radius: float,
    n_steps: int,
    step_length: float = 0.10,
    turn: Side = "left",
    *,
    step_width: float = 0.20,
    first_swing: Side | None = None,
    step_time: float | None = None,
    swing_height: float | None = None,
) -> FootstepPlan:
    r"""Walk forward on a circle of ``radius`` (the path of the midpoint of the feet).

    The robot starts in the default stance (heading +x) and turns ``turn`` around the centre
    :math:`(0, \pm R)`; step :math:`i` advances the heading by :math:`\Delta\psi = L / R` and
    puts the swing foot at lateral :math:`\pm w/2` of the path point at heading
    :math:`i\,\Delta\psi`, with that yaw; a closing step puts the feet side by side.
    The first swing foot is the outer one by default (the inner foot's first step would
    leave it behind).

    Parameters
    ----------
    radius : float
        Path radius [m] (> ``step_width``/2).
    n_steps : int
        Steps before the closing step (>= 1).
    step_length : float
        Arc length per step along the path [m] (> 0).
    turn : {"left", "right"}
    step_width, step_time, swing_height : float
    first_swing : {"left", "right"}, optional
    """
    n = check_parameter("n_steps", n_steps)
    if n < 1:
        raise InvalidParameterError("n_steps", n_steps, ">= 1")
    half = 0.5 * check_parameter("step_width", step_width)
    r = _positive(radius, "radius", "m")
    if not r > half:
        raise InvalidParameterError("radius", radius, f"> step_width / 2 = {half:g} m")
    length = _positive(step_length, "step_length", "m")
    if turn not in ("left", "right"):
        raise InvalidParameterError("turn", turn, "'left' or 'right'")
    sign = 1.0 if turn == "left" else -1.0
    first: Side = first_swing or ("right" if turn == "left" else "left")
    dpsi = sign * length / r
    cy = sign * r  # centre (0, cy)
    feet: dict[str, Pose] = {"left": (0.0, half, 0.0), "right": (0.0, -half, 0.0)}
    steps: list[Footstep] = []
    common = _common(step_time, swing_height)
    for i in range(1, n + 1):
        side = _side(first, i - 1)
        psi = i * dpsi
        # the path point at heading psi: the start rotated by psi about the centre (0, cy)
        px, py = cy * math.sin(psi), cy - cy * math.cos(psi)
        pose = _pose_on_frame(px, py, psi, half if side == "left" else -half)
        steps.append(Footstep(side, *pose, **common))
        feet[side] = pose
    _closing(steps, feet, half, first, **common)
    return FootstepPlan(tuple(steps), start=((0.0, half, 0.0), (0.0, -half, 0.0)))


def _positive(value: Any, name: str, unit: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "a finite real number") from None
    if isinstance(value, bool) or not math.isfinite(x) or not x > 0.0:
        raise InvalidParameterError(name, value, f"> 0 {unit}")
    return x


def turn_in_place(
    angle: float,
    max_yaw_step: float = 0.3,
    *,
    step_width: float = 0.20,
    step_time: float | None = None,
    swing_height: float | None = None,
) -> FootstepPlan:
    r"""Turn on the spot by ``angle`` [rad] (> 0: left) about the midpoint of the feet.

    Pairs of steps: the foot on the turning side first rotates by at most ``max_yaw_step``
    (:math:`\Delta\psi = \mathrm{angle} / \lceil |\mathrm{angle}| / \Delta_{max} \rceil`) to
    its place at lateral :math:`\pm w/2` in the new heading, then the other foot joins it,
    side by side and parallel: the walk ends at rest with the feet side by side.

    Parameters
    ----------
    angle : float
        Total turn [rad] (|angle| <= MAX_YAW).
    max_yaw_step : float
        Largest yaw change per pair of steps [rad] (> 0).
    step_width, step_time, swing_height : float
    """
    a = float(angle)
    if isinstance(angle, bool) or not math.isfinite(a) or abs(a) > MAX_YAW:
        raise InvalidParameterError("angle", angle, f"in [-{MAX_YAW:g}, {MAX_YAW:g}] rad")
    dmax = _positive(max_yaw_step, "max_yaw_step", "rad")
    half = 0.5 * check_parameter("step_width", step_width)
    n = math.ceil(abs(a) / dmax) if a != 0.0 else 0
    common = _common(step_time, swing_height)
    lead: Side = "left" if a >= 0.0 else "right"
    trail: Side = "right" if lead == "left" else "left"
    steps: list[Footstep] = []
    for k in range(1, n + 1):
        psi = a * k / n
        for side in (lead, trail):
            pose = _pose_on_frame(0.0, 0.0, psi, half if side == "left" else -half)
            steps.append(Footstep(side, *pose, **common))
    return FootstepPlan(tuple(steps), start=((0.0, half, 0.0), (0.0, -half, 0.0)))


def side_steps(
    n: int,
    distance: float,
    direction: Side = "left",
    *,
    step_width: float = 0.20,
    step_time: float | None = None,
    swing_height: float | None = None,
) -> FootstepPlan:
    """``n`` side steps of ``distance`` [m] each to ``direction``: the leading foot steps out
    by ``distance``, the trailing foot follows to the stance width (``2 n`` steps, ending side
    by side).

    Parameters
    ----------
    n : int
        Number of side steps (>= 1).
    distance : float
        Lateral travel per side step [m] (> 0).
    direction : {"left", "right"}
    step_width, step_time, swing_height : float
    """
    k = check_parameter("n_steps", n)
    if k < 1 or 2 * k > MAX_STEPS:
        raise InvalidParameterError("n", n, f"in [1, {MAX_STEPS // 2}]")
    dist = _positive(distance, "distance", "m")
    if direction not in ("left", "right"):
        raise InvalidParameterError("direction", direction, "'left' or 'right'")
    half = 0.5 * check_parameter("step_width", step_width)
    sign = 1.0 if direction == "left" else -1.0
    lead: Side = direction
    trail: Side = "right" if lead == "left" else "left"
    common = _common(step_time, swing_height)
    steps = []
    for i in range(1, k + 1):
        centre = sign * i * dist
        steps.append(Footstep(lead, 0.0, centre + sign * half, 0.0, **common))
        steps.append(Footstep(trail, 0.0, centre - sign * half, 0.0, **common))
    return FootstepPlan(tuple(steps), start=((0.0, half, 0.0), (0.0, -half, 0.0)))


def backward(
    n: int,
    step_length: float = 0.10,
    *,
    step_width: float = 0.20,
    first_swing: Side = "right",
    step_time: float | None = None,
    swing_height: float | None = None,
) -> FootstepPlan:
    """``n`` backward steps of ``step_length`` [m] (> 0, the distance moved back), then a
    closing step that puts the feet side by side.

    Parameters
    ----------
    n : int
        Steps before the closing step (>= 1).
    step_length : float
        [m] (> 0).
    step_width, step_time, swing_height : float
    first_swing : {"right", "left"}
    """
    k = check_parameter("n_steps", n)
    if k < 1 or k + 1 > MAX_STEPS:
        raise InvalidParameterError("n", n, f"in [1, {MAX_STEPS - 1}]")
    length = _positive(step_length, "step_length", "m")
    half = 0.5 * check_parameter("step_width", step_width)
    common = _common(step_time, swing_height)
    feet: dict[str, Pose] = {"left": (0.0, half, 0.0), "right": (0.0, -half, 0.0)}
    steps: list[Footstep] = []
    for i in range(1, k + 1):
        side = _side(first_swing, i - 1)
        pose = (-i * length, half if side == "left" else -half, 0.0)
        steps.append(Footstep(side, *pose, **common))
        feet[side] = pose
    _closing(steps, feet, half, first_swing, **common)
    return FootstepPlan(tuple(steps), start=((0.0, half, 0.0), (0.0, -half, 0.0)))
