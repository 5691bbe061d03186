r"""The one parameter table of cpwalk: every parameter of every model, its range and its rules.

Each :class:`Parameter` gives name, type, unit, default, allowed range (or, for Integer choice
parameters, the choices), description, the models that have it and, where a model needs it, a
narrower range for that model. The cross-parameter rules (:data:`RULES`) are written here once
too. Everything that validates parameters uses this module:

* the Python dataclasses :class:`cpmodel.gait.GaitParameters` and
  :class:`cpmodel.plant.LipPlantParameters` (their ``__post_init__``),
* the pythonfmu slaves (:mod:`fmu.slaves`), which check their FMU parameters with
  :func:`check_parameters` when initialization ends,
* the native FMUs, whose C validation ``cpw_validate_parameters`` is generated from this table
  by :mod:`fmu.param_codegen` (messages byte-identical to :func:`check_parameters`),
* ``fmu/interface.py`` (units, defaults, descriptions and causality of the FMU parameters),
  ``modelDescription.xml`` (``min``/``max``) and ``docs/fmu_interface.md``.

Models: the FMU models :data:`FMU_MODELS` and the dataclasses :data:`DATACLASS_MODELS`. In a
dataclass a choice parameter holds its meaning (``first_swing="left"``), a pair field such as
``cp_offset`` holds two table parameters (``cp_offset_forward``, ``cp_offset_inward``); in an
FMU every parameter is a scalar and a choice is its Integer code.

Physical bounds (issue 13): COM height in (0.1, 5] m, gravity in [0.1, 100] m/s², mass in
(0, 10⁴] kg, durations at most 60 s (``dT``, ``dT_min``: (0, 10] s, see
:data:`cpmodel.gait.MAX_DT`), at most 10⁴ steps, positions and lengths within ±10⁴ m (tighter
rules kept where they exist: ``step_length`` in (-1.5, 1.5) m, ``com_bias`` within ±0.5 m,
``zmp_lag`` in [0, 1] s). Two lower bounds are physical rather than 0, because values near 0
break the arithmetic: ``gravity`` >= 0.1 m/s² (g -> 0 makes the plan's ideal ZMPs overflow)
and soles of at least 1 mm (thinner gives degenerate support polygons). Pushes (inputs,
±10⁴ N) are checked by the plants.

Cross rule on derived quantities: with :math:`\omega = \sqrt{g / z_c}`, every duration
:math:`t` of the plan (and the plant's ``Ts``) must satisfy
:math:`\omega t \le` :data:`OMEGA_TIME_MAX` = 600, so :math:`e^{\omega t} \le 3.8\cdot10^{260}`
and its products with positions (≤ 10⁴ m) and with further factors of the same size stay
far below the overflow at 1.8·10³⁰⁸ (eq. (12)/(13), the backward recursion, the ZOH step).
``dT`` and ``dT_min`` need no rule: their range and those of ``gravity`` and ``com_height``
bound :math:`\omega\,dT \le \sqrt{100/0.1}\cdot 10 = 316`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from dataclasses import fields as dataclass_fields_of
from typing import Any, Literal

import numpy as np

from cpmodel.errors import InvalidParameterError, InvalidPlanError

__all__ = [
    "DATACLASS_MODELS",
    "FMU_MODELS",
    "MAX_TEXT_LENGTH",
    "MODELS",
    "OMEGA_TIME_MAX",
    "PARAMETERS",
    "RULES",
    "Parameter",
    "Range",
    "Rule",
    "check_parameter",
    "check_parameters",
    "dataclass_fields",
    "dataclass_values",
    "default_values",
    "fmu_values",
    "parameter",
    "parameters_of",
    "rules_of",
]

ParamType = Literal["Real", "Integer", "Boolean", "String"]

#: FMU models (fmu.interface.MODEL_NAMES).
FMU_MODELS: tuple[str, ...] = ("CapturePointController", "PreviewController", "LipPlant",
                               "BipedPlant")  # fmt: skip
#: Python dataclasses validated through the table.
DATACLASS_MODELS: tuple[str, ...] = ("GaitParameters", "LipPlantParameters", "PlantPerturbation")
#: Every model of the table.
MODELS: tuple[str, ...] = FMU_MODELS + DATACLASS_MODELS

#: Upper limit of omega * duration [-]: e^600 = 3.8e260 leaves a factor 1e47 before overflow.
OMEGA_TIME_MAX = 600.0
#: Longest String parameter value [characters] (a footstep plan of 10^4 steps written with
#: 17 significant digits per number needs about 1.6 MB).
MAX_TEXT_LENGTH = 4_000_000

#: Units as written in messages (the table's unit keys are those of fmu.interface.UNITS).
_UNIT_TEXT = {"m/s2": "m/s^2", "1": ""}


@dataclass(frozen=True)
class Range:
    """An interval ``low .. high`` with inclusive/exclusive ends.

    Parameters
    ----------
    low, high : float
        Bounds (finite).
    low_inclusive, high_inclusive : bool
        Whether the bound itself is allowed.
    """

    low: float
    high: float
    low_inclusive: bool = True
    high_inclusive: bool = True

    def contains(self, x: float) -> bool:
        """Whether ``x`` lies in the interval (False for NaN)."""
        ok_low = x >= self.low if self.low_inclusive else x > self.low
        ok_high = x <= self.high if self.high_inclusive else x < self.high
        return bool(ok_low and ok_high)

    def text(self, unit: str = "") -> str:
        """``"in (0, 10] s"``: the allowed-range text of messages."""
        lb = "[" if self.low_inclusive else "("
        hb = "]" if self.high_inclusive else ")"
        u = _UNIT_TEXT.get(unit, unit)
        return f"in {lb}{self.low:g}, {self.high:g}{hb}" + (f" {u}" if u else "")


@dataclass(frozen=True)
class Parameter:
    """One parameter of the table.

    Parameters
    ----------
    name : str
        Table (and FMU) name.
    type : {"Real", "Integer", "Boolean", "String"}
    unit : str
        A key of :data:`fmu.interface.UNITS` ("1": dimensionless).
    default : float or int or bool or str
        Default value (choices: the Integer code).
    description : str
    models : tuple of str
        The models (:data:`MODELS`) that have it.
    range : Range, optional
        Allowed values (Real and non-choice Integer parameters).
    choices : tuple of (int, str), optional
        Integer code -> meaning (also the value of the dataclass field, e.g. ``"left"``).
    model_ranges : tuple of (str, Range)
        Narrower ranges of some models.
    field : tuple of (str, int or None), optional
        The dataclass field holding it and its index in a pair field (None: scalar field);
        default: the field of the same name.
    plan_range : bool
        A value outside the range makes the plan unrealisable: raise
        :class:`~cpmodel.errors.InvalidPlanError` (e.g. ``step_length``), else
        InvalidParameterError.
    """

    name: str
    type: ParamType
    unit: str
    default: float | int | bool | str
    description: str
    models: tuple[str, ...]
    range: Range | None = None
    choices: tuple[tuple[int, str], ...] | None = None
    model_ranges: tuple[tuple[str, Range], ...] = ()
    field: tuple[str, int | None] | None = None
    plan_range: bool = False

    def range_of(self, model: str | None = None) -> Range | None:
        """The range that applies in ``model`` (None: the table's general range)."""
        for m, r in self.model_ranges:
            if m == model:
                return r
        return self.range

    @property
    def field_name(self) -> str:
        """Name of the dataclass field holding the parameter."""
        return self.field[0] if self.field else self.name

    @property
    def field_index(self) -> int | None:
        """Index in a pair field (None: scalar field)."""
        return self.field[1] if self.field else None

    def allowed(self, model: str | None = None) -> str:
        """Allowed-values text of messages (choices as codes; see :func:`check_parameter`)."""
        if self.choices is not None:
            if model in DATACLASS_MODELS:
                return " or ".join(repr(m) for _, m in self.choices)
            return " or ".join(f"{c} ({m})" for c, m in self.choices)
        r = self.range_of(model)
        if r is None:
            return {"Real": "a finite real number", "Integer": "an integer",
                    "Boolean": "a boolean",
                    "String": f"a text of at most {MAX_TEXT_LENGTH} characters"}[self.type]
        return r.text(self.unit if self.type == "Real" else "1")


_CTRL = ("CapturePointController", "PreviewController")
_CP = ("CapturePointController",)
_GAIT = ("GaitParameters",)
_PLAN = (*_CTRL, *_GAIT)
_WALK = (*_PLAN, "BipedPlant")
_ALL = MODELS
_LIP = ("LipPlant", "LipPlantParameters")
_LIMITS = (*_CTRL, *_GAIT)  # plan limits (footstep plans) and step-adjustment limits
_ADJ = (*_CP, *_GAIT)
_PERTURB = ("PlantPerturbation",)  # in-process only (cpmodel.perturbed); no FMU has them yet


def _lo_open(low: float, high: float) -> Range:
    return Range(low, high, low_inclusive=False)


_LENGTH = _lo_open(0.0, 1e4)  # [m] a positive length
_SOLE = Range(1e-3, 1e4)  # [m] a sole below 1 mm gives degenerate support polygons
_POSITION = Range(-1e4, 1e4)  # [m]
_DURATION = _lo_open(0.0, 60.0)  # [s]
_BIPED = "BipedPlant"

#: The table, in FMU order (value references follow it through fmu/interface.py; new
#: parameters are appended, never inserted).
PARAMETERS: tuple[Parameter, ...] = (
    Parameter("com_height", "Real", "m", 0.8, "constant COM height z_c",
              (*_ALL,), _lo_open(0.1, 5.0),
              # the MuJoCo biped's IK reaches these nominal heights (cpmodel.biped)
              model_ranges=((_BIPED, Range(0.70, 0.86)),)),
    Parameter("gravity", "Real", "m/s2", 9.81, "gravitational acceleration",
              # from a small moon to 10 g (g -> 0 makes the plan's ideal ZMPs overflow)
              (*_ALL,), Range(0.1, 100.0),
              model_ranges=((_BIPED, _lo_open(0.0, 30.0)),)),  # cpmodel.biped.BipedParameters
    Parameter("mode", "Integer", "1", 0, "0 = CP tracking control (CPT), 1 = CP end-of-step "
              "(CPS)", _CP, choices=((0, "CPT"), (1, "CPS"))),
    Parameter("cpt_reference", "Integer", "1", 0, "CPT target past a phase end: 0 = ideal CP "
              "of the next phase, 1 = extrapolate the current phase", _CP,
              choices=((0, "next phase"), (1, "extrapolate"))),
    Parameter("dT", "Real", "s", 0.05, "CPT: constant time to reach xi_d", (*_CP, *_GAIT),
              _lo_open(0.0, 10.0)),
    Parameter("dT_min", "Real", "s", 0.05, "CPS: lower saturation of dT", (*_CP, *_GAIT),
              _lo_open(0.0, 10.0)),
    Parameter("step_length", "Real", "m", 0.10, "forward advance per step", _PLAN,
              Range(-1.5, 1.5, low_inclusive=False, high_inclusive=False), plan_range=True),
    Parameter("step_width", "Real", "m", 0.20, "lateral distance of the feet centres", _WALK,
              _LENGTH,
              # the biped's initial stance (cpmodel.biped.BipedParameters.stance_width)
              model_ranges=((_BIPED, Range(0.14, 0.40)),)),
    Parameter("step_time", "Real", "s", 0.8, "duration of a single-support step", _PLAN,
              _DURATION),
    Parameter("n_steps", "Integer", "1", 5, "number of steps", _PLAN, Range(0, 10000)),
    Parameter("foot_length", "Real", "m", 0.22, "sole length (x)", _WALK, _SOLE,
              model_ranges=((_BIPED, Range(0.22, 0.22)),)),  # the MJCF sole is fixed
    Parameter("foot_width", "Real", "m", 0.12, "sole width (y)", _WALK, _SOLE,
              model_ranges=((_BIPED, Range(0.12, 0.12)),)),
    Parameter("initial_ds_time", "Real", "s", 0.8, "initial double-support duration", _PLAN,
              _DURATION),
    Parameter("final_ds_time", "Real", "s", 2.0, "final double-support (standing) duration",
              _PLAN, _DURATION),
    Parameter("swing_height", "Real", "m", 0.05, "peak swing-foot lift", _PLAN,
              Range(0.0, 1e4)),
    Parameter("eos_method", "Integer", "1", 0, "xi_eos placement: 0 = constant offset "
              "(paper), 1 = backward recursion to ZMP anchors", _PLAN,
              choices=((0, "offset"), (1, "recursion"))),
    Parameter("preview_horizon", "Real", "s", 1.6, "preview time of the pattern generator",
              ("PreviewController",), Range(0.005, 10.0)),  # 5 ms pattern grid .. O(N^2) gains
    Parameter("zmp_lag", "Real", "s", 0.0, "first-order ZMP lag T (eq. 24); 0 = ideal", _LIP,
              Range(0.0, 1.0)),  # cpmodel.plant.MAX_ZMP_LAG: beyond, nothing walks
    Parameter("com_bias_x", "Real", "m", 0.0, "COM measurement error x (eq. 16)",
              ("LipPlant", "BipedPlant", "LipPlantParameters"), Range(-0.5, 0.5),
              field=("com_bias", 0)),
    Parameter("com_bias_y", "Real", "m", 0.0, "COM measurement error y (eq. 16)",
              ("LipPlant", "BipedPlant", "LipPlantParameters"), Range(-0.5, 0.5),
              field=("com_bias", 1)),
    Parameter("mass", "Real", "kg", 50.0, "robot mass", _LIP, _lo_open(0.0, 1e4)),
    Parameter("com0_x", "Real", "m", 0.0, "initial true COM position x", ("LipPlant",),
              _POSITION),
    Parameter("com0_y", "Real", "m", 0.0, "initial true COM position y", ("LipPlant",),
              _POSITION),
    Parameter("com_vx0", "Real", "m/s", 0.0, "initial COM velocity x", ("LipPlant",),
              Range(-100.0, 100.0)),
    Parameter("com_vy0", "Real", "m/s", 0.0, "initial COM velocity y", ("LipPlant",),
              Range(-100.0, 100.0)),
    # --- appended (issue 9): the plan parameters the FMUs lacked ---------------------------
    Parameter("first_swing", "Integer", "1", 0, "foot that swings first: 0 = right, 1 = left",
              _PLAN, choices=((0, "right"), (1, "left"))),
    Parameter("cp_offset_forward", "Real", "m", 0.01, "eos_method 0: offset of xi_eos from "
              "the next stance ankle, forward", _PLAN, _POSITION, field=("cp_offset", 0)),
    Parameter("cp_offset_inward", "Real", "m", 0.01, "eos_method 0: offset of xi_eos from the "
              "next stance ankle, inward", _PLAN, _POSITION, field=("cp_offset", 1)),
    Parameter("zmp_anchor_forward", "Real", "m", 0.0, "eos_method 1: offset of the anchored "
              "ideal ZMP from the stance ankle, forward", _PLAN, _POSITION,
              field=("zmp_anchor_offset", 0)),
    Parameter("zmp_anchor_inward", "Real", "m", 0.0, "eos_method 1: offset of the anchored "
              "ideal ZMP from the stance ankle, inward", _PLAN, _POSITION,
              field=("zmp_anchor_offset", 1)),
    # --- appended (issue 15): limits of a footstep plan (cpmodel.footsteps.check_plan) -----
    # conservative for the 12-DoF biped of cpmodel.biped (leg ~0.8 m, soles 0.22 x 0.12 m);
    # max_step_yaw 0.4 rad is a conservative hip-yaw bound pending the measured joint range
    Parameter("max_step_length", "Real", "m", 0.40, "largest forward/backward offset of a "
              "landing foot from the stance foot, in the stance foot's frame", _LIMITS,
              Range(0.0, 1.5, low_inclusive=False)),
    Parameter("min_step_width", "Real", "m", 0.14, "smallest lateral offset of a landing foot "
              "from the stance foot (to its own side, stance frame; no leg crossing)", _LIMITS,
              _lo_open(0.0, 1e4)),
    Parameter("max_step_width", "Real", "m", 0.40, "largest lateral offset of a landing foot "
              "from the stance foot (stance frame)", _LIMITS, _lo_open(0.0, 1e4)),
    Parameter("min_step_time", "Real", "s", 0.4, "shortest single-support step of a plan",
              _LIMITS, _DURATION),
    Parameter("max_step_time", "Real", "s", 5.0, "longest single-support step of a plan",
              _LIMITS, _DURATION),
    Parameter("max_step_yaw", "Real", "rad", 0.4, "largest yaw of a foot relative to the "
              "stance foot (hip yaw per step)", _LIMITS, Range(0.0, 1.5, low_inclusive=False)),
    # --- appended (issue 15): footstep plans ----------------------------------------------
    Parameter("footsteps", "String", "1", "", "footstep plan as JSON text (docs/footsteps.md); "
              "empty: the straight plan of n_steps, step_length, step_width, ...", _CTRL),
    # --- appended (issue 10): online step adjustment (cpmodel.step_adjust) ---------------
    Parameter("step_adjustment", "Integer", "1", 0, "online step adjustment: 0 = fixed "
              "footholds (the paper), 1 = location, 2 = location and timing", _ADJ,
              choices=((0, "fixed"), (1, "location"), (2, "timing"))),
    Parameter("adjust_weight_step", "Real", "1", 1.0, "step adjuster: weight w_u of the "
              "foothold change", _ADJ, Range(1e-6, 1e6)),
    Parameter("adjust_weight_offset", "Real", "1", 10.0, "step adjuster: weight w_b of the "
              "end-of-step CP offset change", _ADJ, Range(1e-6, 1e6)),
    Parameter("adjust_weight_time", "Real", "1", 0.1, "step adjuster: weight w_sigma of the "
              "step-time change (sigma = e^(omega (T - T_n)))", _ADJ, Range(1e-6, 1e6)),
    Parameter("adjust_deadband", "Real", "m", 0.005, "step adjuster: predicted CP error below "
              "which no foothold moves", _ADJ, Range(0.0, 1.0)),
    Parameter("adjust_lock_time", "Real", "s", 0.1, "step adjuster: the last part of a swing "
              "in which the foothold is frozen, and the shortest remaining swing", _ADJ,
              Range(0.0, 10.0)),
    # --- appended (issue 10, the biped): what the ankle holds and how fast a swing re-targets
    Parameter("adjust_zmp_margin", "Real", "m", 0.0, "step adjuster: the ZMP the ankle is "
              "assumed to hold stays this far inside the stance sole's edges (a real foot "
              "tips at the edge; the biped: cpmodel.biped.BIPED_ADJUST_PARAMETERS)", _ADJ,
              Range(0.0, 1.0)),
    Parameter("adjust_max_foot_speed", "Real", "m/s", 1000.0, "step adjuster: largest speed "
              "of the re-targeted landing (the swing foot's extra speed; the biped's legs: "
              "cpmodel.biped.BIPED_ADJUST_PARAMETERS)", _ADJ,
              Range(0.0, 1e6, low_inclusive=False)),
    Parameter("adjust_max_foot_accel", "Real", "m/s2", 1e6, "step adjuster: largest "
              "acceleration of the re-targeted landing", _ADJ,
              Range(0.0, 1e9, low_inclusive=False)),
    Parameter("adjust_max_time_rate", "Real", "1", 1000.0, "step adjuster: largest rate of "
              "change of the step duration (1: the swing's phase never goes back)", _ADJ,
              Range(0.0, 1e6, low_inclusive=False)),
    Parameter("adjust_retarget_bandwidth", "Real", "1/s", 0.0, "step adjuster: bandwidth of "
              "the critically damped filter the re-targeted landing follows the adjuster's "
              "target with (0: no filter, the target itself)", _ADJ, Range(0.0, 1e4)),
    # --- appended (issue 10, the biped): the measured touchdown closes the step timing ------
    Parameter("contact_timing", "Integer", "1", 0, "step timing: 0 = the plan's (and the "
              "adjuster's) step durations; 1 = the swing foot's touchdown (inputs "
              "contact_left/right, e.g. BipedPlant's force-torque sensors) ends a step up to "
              "contact_early_window before its end, and a step whose foot has not touched down "
              "is held, at most contact_max_delay past its planned duration", _ADJ,
              choices=((0, "plan"), (1, "contact"))),
    Parameter("contact_early_window", "Real", "s", 0.02, "contact timing: a touchdown this "
              "long before a step's end ends it", _ADJ, Range(0.0, 1.0)),
    Parameter("contact_max_delay", "Real", "s", 0.1, "contact timing: longest hold of a step "
              "past its planned duration while its foot has not touched down", _ADJ,
              Range(0.0, 1.0)),
    # --- dataclass-only -------------------------------------------------------------------
    Parameter("Ts", "Real", "s", 0.001, "control period of the in-process plant (the FMUs "
              "take the communication step instead)", ("LipPlantParameters",), _DURATION),
    # --- appended (issue 11): perturbations of robustness campaigns (cpmodel.perturbed) -----
    Parameter("com_noise_std", "Real", "m", 0.0, "standard deviation of the white Gaussian "
              "noise on the measured COM position (per axis, per control period); 0 = none",
              _PERTURB, Range(0.0, 0.5)),
    Parameter("com_vel_noise_std", "Real", "m/s", 0.0, "standard deviation of the white "
              "Gaussian noise on the measured COM velocity (per axis, per control period)",
              _PERTURB, Range(0.0, 10.0)),
    Parameter("noise_seed", "Integer", "1", 0, "seed of the measurement noise "
              "(numpy.random.default_rng)", _PERTURB, Range(0, 2**31 - 1)),
    Parameter("control_delay", "Integer", "1", 0, "computation delay: the plant applies the "
              "ZMP command computed this many control periods earlier", _PERTURB,
              Range(0, 1000)),
    # --- appended (issue 10, the biped): the plant's stabilizer switch ----------------------
    Parameter("stabilizer", "Boolean", "1", True, "the biped's stabilizer: foot flattening, "
              "the loaded soles' measured tilt fed back to their ankle set points "
              "(cpmodel.biped.plant, Stabilizer); false = the plant without it", (_BIPED,)),
    # --- appended (issue 10, the biped): torque control of the stance legs ------------------
    Parameter("torque_control", "Boolean", "1", False, "the biped's balance by torque "
              "control: the contact wrench of the commanded ZMP, its centre of pressure kept "
              "inside the soles, as joint torques of the stance legs (cpmodel.biped.plant, "
              "Torque control); false = the IK's joint set points on stiff servos",
              (_BIPED,)),
)  # fmt: skip


@dataclass(frozen=True)
class Rule:
    """A cross-parameter rule.

    Parameters
    ----------
    name : str
        Rule name.
    kind : {"greater", "omega_time"}
        ``"greater"``: ``subject > other`` (message ``"> other = <value> <unit>"``);
        ``"omega_time"``: ``sqrt(gravity / com_height) * subject <= OMEGA_TIME_MAX``.
    subject : str
        The parameter the message names.
    other : str
        ``"greater"``: the parameter it must exceed.
    detail : str
        Explanation appended to the message.
    models : tuple of str
        Models the rule applies to (values of parameters a model lacks: table defaults).
    plan : bool
        Raise :class:`~cpmodel.errors.InvalidPlanError` (else InvalidParameterError).
    """

    name: str
    kind: Literal["greater", "omega_time"]
    subject: str
    other: str = ""
    detail: str = ""
    models: tuple[str, ...] = ()
    plan: bool = True


def _greater_rules() -> tuple[Rule, ...]:
    feet = Rule("feet_apart", "greater", "step_width", "foot_width", "the feet would overlap",
                _WALK)
    # the preview controller's plan is a GaitParameters with the default dT_min
    dts = tuple(Rule(f"{d}_after_dT_min", "greater", d, "dT_min",
                     "CPS needs time to saturate dT", _PLAN)
                for d in ("step_time", "initial_ds_time", "final_ds_time"))  # fmt: skip
    limits = tuple(Rule(f"{hi}_above_{lo}", "greater", hi, lo, "the allowed interval would be "
                        "empty", _LIMITS)
                   for hi, lo in (("max_step_width", "min_step_width"),
                                  ("max_step_time", "min_step_time")))  # fmt: skip
    return (feet, *dts, *limits)


def _omega_rules() -> tuple[Rule, ...]:
    plan = tuple(Rule(f"omega_{d}", "omega_time", d, detail="e^(omega t) must stay finite",
                      models=_PLAN)
                 for d in ("step_time", "initial_ds_time", "final_ds_time"))  # fmt: skip
    # the step adjuster's sigma = e^(omega (T - T_n)) at T = max_step_time
    adj = Rule("omega_max_step_time", "omega_time", "max_step_time",
               detail="e^(omega t) must stay finite", models=_ADJ)
    ts = Rule("omega_Ts", "omega_time", "Ts", detail="e^(omega t) must stay finite",
              models=("LipPlantParameters",), plan=False)
    # dT, dT_min need no rule: omega <= sqrt(100 / 0.1) = 31.6 1/s and dT <= 10 s give
    # omega dT <= 316 from the single ranges
    return (*plan, adj, ts)


#: The cross-parameter rules, checked in this order after every single check.
RULES: tuple[Rule, ...] = (*_greater_rules(), *_omega_rules())

_BY_NAME: dict[str, Parameter] = {p.name: p for p in PARAMETERS}
_PARAMETERS_OF = {m: tuple(p for p in PARAMETERS if m in p.models) for m in MODELS}
_RULES_OF = {m: tuple(r for r in RULES if m in r.models) for m in MODELS}
_DEFAULTS = {p.name: p.default for p in PARAMETERS}


def _check_model(model: str | None) -> None:
    if model is not None and model not in MODELS:
        raise InvalidParameterError("model", model, "one of " + ", ".join(MODELS))


def parameter(name: str) -> Parameter:
    """The table entry ``name`` (InvalidParameterError if there is none)."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise InvalidParameterError("name", name, "a parameter of cpmodel.parameters") from None


def parameters_of(model: str) -> tuple[Parameter, ...]:
    """The parameters of ``model``, in table order."""
    _check_model(model)
    return _PARAMETERS_OF[model]


def rules_of(model: str) -> tuple[Rule, ...]:
    """The cross rules that apply to ``model``, in order."""
    _check_model(model)
    return _RULES_OF[model]


def default_values(model: str) -> dict[str, float | int | bool]:
    """Parameter name -> default of ``model``."""
    return {p.name: p.default for p in parameters_of(model)}


def check_parameter(name: str, value: Any, model: str | None = None) -> Any:
    """Validate one parameter value against the table (the range of ``model`` if it has one).

    Parameters
    ----------
    name : str
        Table name.
    value : object
        Real: a finite number; Integer: an int (not bool); choices: one of the codes (in a
        dataclass model: one of the meanings, e.g. ``"left"``); Boolean: a bool.
    model : str, optional
        The model whose range applies (default: the table's general range).

    Returns
    -------
    float or int or bool or str
        The value as float (Real), int (Integer), bool (Boolean) or the meaning (a choice of
        a dataclass model).

    Raises
    ------
    InvalidParameterError
        Named, with the allowed range, e.g. "`dT` must be in (0, 10] s, got 50".
    """
    _check_model(model)
    p = parameter(name)
    if p.choices is not None and model in DATACLASS_MODELS:
        if not isinstance(value, str) or value not in {m for _, m in p.choices}:
            raise InvalidParameterError(name, value, p.allowed(model))
        return value
    if p.type == "String":
        if not isinstance(value, str) or len(value) > MAX_TEXT_LENGTH:
            raise InvalidParameterError(name, value if not isinstance(value, str) else
                                        f"a text of {len(value)} characters",
                                        p.allowed(model))  # fmt: skip
        return value
    if p.type == "Boolean":
        if not isinstance(value, bool | np.bool_):
            raise InvalidParameterError(name, value, "a boolean")
        return bool(value)
    if p.type == "Integer":
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise InvalidParameterError(name, value, "an integer")
        n = int(value)
        if p.choices is not None:
            if n not in {c for c, _ in p.choices}:
                raise InvalidParameterError(name, value, p.allowed(model))
            return n
        r = p.range_of(model)
        if r is not None and not r.contains(n):
            raise InvalidParameterError(name, value, p.allowed(model))
        return n
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "a finite real number") from None
    if isinstance(value, bool | np.bool_) or not math.isfinite(x):
        raise InvalidParameterError(name, value, "a finite real number")
    r = p.range_of(model)
    if r is not None and not r.contains(x):
        raise (InvalidPlanError if p.plan_range else InvalidParameterError)(
            name, value, p.allowed(model))
    return x


def _omega(values: Mapping[str, Any]) -> float:
    return math.sqrt(float(values["gravity"]) / float(values["com_height"]))


def _check_rule(rule: Rule, values: Mapping[str, Any]) -> None:
    error = InvalidPlanError if rule.plan else InvalidParameterError
    x = float(values[rule.subject])
    unit = _UNIT_TEXT.get(parameter(rule.subject).unit, parameter(rule.subject).unit)
    if rule.kind == "greater":
        y = float(values[rule.other])
        if not x > y:
            raise error(rule.subject, values[rule.subject],
                        f"> {rule.other} = {y:g} {unit}", rule.detail)  # fmt: skip
        return
    w = _omega(values)
    if w * x > OMEGA_TIME_MAX:
        raise error(rule.subject, values[rule.subject],
                    f"<= {OMEGA_TIME_MAX:g} / omega = {OMEGA_TIME_MAX / w:g} {unit}",
                    f"omega = sqrt(gravity / com_height) = {w:g} 1/s; {rule.detail}")  # fmt: skip


def check_parameters(values: Mapping[str, object], model: str) -> None:
    """Validate the parameters of ``model``: every single check in table order, then the rules.

    Parameters
    ----------
    values : mapping
        Table name -> value (dataclass models: choices as meanings). Parameters of ``model``
        that are missing take their defaults. In a dataclass model an error of a pair member
        names the pair field (``com_bias``, with the pair as value), as the user spelled it.
    model : str
        A model of :data:`MODELS`.

    Raises
    ------
    InvalidParameterError
        The first failing single check (named), or a name that is no parameter of ``model``.
    InvalidPlanError
        The first failing plan rule (e.g. ``step_time <= dT_min``, overlapping feet).
    """
    params = parameters_of(model)
    known = {p.name for p in params}
    for name in values:
        if name not in known:
            raise InvalidParameterError(name, values[name], f"a parameter of {model}",
                                        "unknown parameter")  # fmt: skip
    checked: dict[str, Any] = dict(_DEFAULTS)
    for p in params:
        if p.name in values:
            try:
                checked[p.name] = check_parameter(p.name, values[p.name], model)
            except InvalidParameterError as exc:
                if model in DATACLASS_MODELS and p.field_index is not None:
                    # name what the user spelled: the pair field, with the pair
                    pair = tuple(values.get(q.name) for q in params if q.field_name == p.field_name)
                    raise InvalidParameterError(p.field_name, pair, exc.allowed) from None
                raise
    for rule in rules_of(model):
        _check_rule(rule, checked)


def dataclass_values(obj: Any) -> dict[str, Any]:
    """Table name -> value of a dataclass of :data:`DATACLASS_MODELS` (pairs split).

    Raises
    ------
    InvalidParameterError
        A pair field is not a pair, e.g. "`cp_offset` must be a pair (forward, inward) in m".
    """
    model = type(obj).__name__
    _check_model(model)
    present = {f.name for f in dataclass_fields_of(obj)}
    out: dict[str, Any] = {}
    pairs_checked: set[str] = set()
    for p in parameters_of(model):
        if p.field_name not in present:
            continue
        value = getattr(obj, p.field_name)
        if p.field_index is None:
            out[p.name] = value
            continue
        if p.field_name not in pairs_checked:
            if not isinstance(value, tuple | list | np.ndarray) or len(value) != 2:
                raise InvalidParameterError(p.field_name, value, _pair_text(p.field_name))
            pairs_checked.add(p.field_name)
        out[p.name] = value[p.field_index]
    return out


def _pair_text(field_name: str) -> str:
    members = [p for p in PARAMETERS if p.field_name == field_name]
    labels = ", ".join(p.name.rsplit("_", 1)[1] for p in members)
    unit = _UNIT_TEXT.get(members[0].unit, members[0].unit)
    return f"a pair ({labels}) in {unit}"


def dataclass_fields(model: str, values: Mapping[str, Any]) -> dict[str, Any]:
    """Keyword arguments of the dataclass ``model`` from FMU values (table names).

    Choice codes become their meanings (checked first: a bad code raises
    InvalidParameterError naming the choices), pair members are joined into their field.
    Only the names given are mapped.
    """
    if model not in DATACLASS_MODELS:
        raise InvalidParameterError("model", model, "one of " + ", ".join(DATACLASS_MODELS))
    out: dict[str, Any] = {}
    pairs: dict[str, list[Any]] = {}
    for name, value in values.items():
        p = parameter(name)
        if model not in p.models:
            raise InvalidParameterError(name, value, f"a parameter of {model}")
        if p.choices is not None:
            code = check_parameter(name, value)
            out[p.field_name] = dict(p.choices)[code]
        elif p.field_index is None:
            out[p.field_name] = value
        else:
            pairs.setdefault(p.field_name, [None, None])[p.field_index] = value
    for name, pair in pairs.items():
        out[name] = tuple(pair)
    return out


def _fmu_value(p: Parameter, value: Any) -> Any:
    """The FMU value of a dataclass value (choices: the code)."""
    if p.choices is not None:
        return {m: c for c, m in p.choices}[value]
    return value


def fmu_values(obj: Any) -> dict[str, Any]:
    """Table name -> FMU value of a validated dataclass (choices as Integer codes)."""
    return {name: _fmu_value(parameter(name), v) for name, v in dataclass_values(obj).items()}

