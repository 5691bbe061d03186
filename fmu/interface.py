"""The FMU interface contract (DESIGN.md): one table of variables for every FMU.

Every FMU of cpwalk registers its variables from :data:`VARIABLES` through
:func:`variables_of`; the same table drives the ``modelDescription.xml`` post-processing
(units, descriptions, initial attributes) and the interface documentation
(:func:`markdown_table`). Names are a public contract: any controller FMU connects to any
plant FMU by equal names.

Causalities are per FMU model: ``CapturePointController``, ``PreviewController``,
``LipPlant``, ``BipedPlant``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from cpmodel.errors import InvalidParameterError
from cpmodel.parameters import FMU_MODELS, OMEGA_TIME_MAX, PARAMETERS, RULES, Parameter

__all__ = [
    "CONTROLLER_MODELS",
    "MODEL_NAMES",
    "PLANT_MODELS",
    "UNITS",
    "VARIABLES",
    "Variable",
    "markdown_table",
    "parameter_markdown",
    "variables_of",
]

#: Parameters of the table appended after the signals of issue 10 (the biped): registered
#: after them, so that the value references of every earlier variable stay as they were.
#: Parameters after every signal, at the very end (the BipedPlant's value references before
#: them stay stable).
_TAIL_PARAMETERS = ("stabilizer", "torque_control")
_LATE_PARAMETERS = ("adjust_zmp_margin", "adjust_max_foot_speed", "adjust_max_foot_accel",
                    "adjust_max_time_rate", "adjust_retarget_bandwidth", "contact_timing",
                    "contact_early_window", "contact_max_delay")

Causality = Literal["input", "output", "parameter"]
VarType = Literal["Real", "Integer", "Boolean", "String"]

MODEL_NAMES: tuple[str, ...] = FMU_MODELS
CONTROLLER_MODELS = ("CapturePointController", "PreviewController")
PLANT_MODELS = ("LipPlant", "BipedPlant")

#: Unit definitions written into modelDescription.xml: name -> SI base-unit exponents.
UNITS: dict[str, dict[str, int]] = {
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "kg": {"kg": 1},
    "rad": {"rad": 1},
    "1": {},
}


@dataclass(frozen=True)
class Variable:
    """One FMU variable.

    Parameters
    ----------
    name : str
        FMI name (DESIGN.md).
    type : {"Real", "Integer", "Boolean", "String"}
    unit : str
        A key of :data:`UNITS` ("1" for dimensionless).
    description : str
    causality : dict
        Model name -> causality ("input", "output", "parameter") for the models that have it.
    start : float
        Start value (inputs and parameters: the default; outputs: the value before
        initialization ends). Parameters are fixed during a run and read when
        initialization ends.
    """

    name: str
    type: VarType
    unit: str
    description: str
    causality: dict[str, Causality] = field(default_factory=dict)
    start: float | str = 0.0


_C = ("CapturePointController", "PreviewController")
_CTRL_OUT = {m: "output" for m in _C}
_CTRL_IN = {m: "input" for m in _C}
_PLANTS_OUT = {"LipPlant": "output", "BipedPlant": "output"}


def _both(ctrl: Causality | None, plant: Causality | None, plants: tuple[str, ...] = PLANT_MODELS,
          ctrls: tuple[str, ...] = _C) -> dict[str, Causality]:  # fmt: skip
    out: dict[str, Causality] = {}
    if ctrl:
        out.update({m: ctrl for m in ctrls})
    if plant:
        out.update({m: plant for m in plants})
    return out


VARIABLES: tuple[Variable, ...] = (
    # --- signals ---------------------------------------------------------------------------
    Variable("com_x", "Real", "m", "measured COM position x (true + com_bias_x)",
             _both("input", "output")),
    Variable("com_y", "Real", "m", "measured COM position y (true + com_bias_y)",
             _both("input", "output")),
    Variable("com_vx", "Real", "m/s", "measured COM velocity x", _both("input", "output")),
    Variable("com_vy", "Real", "m/s", "measured COM velocity y", _both("input", "output")),
    Variable("zmp_x", "Real", "m", "measured (real) ZMP x (controller: logged only)",
             _both("input", "output")),
    Variable("zmp_y", "Real", "m", "measured (real) ZMP y (controller: logged only)",
             _both("input", "output")),
    Variable("zmp_cmd_x", "Real", "m", "commanded ZMP x after tilting avoidance (p_p)",
             _both("output", "input")),
    Variable("zmp_cmd_y", "Real", "m", "commanded ZMP y after tilting avoidance (p_p)",
             _both("output", "input")),
    Variable("zmp_des_x", "Real", "m", "ZMP x of the control law before projection (p_d)",
             _both("output", None)),
    Variable("zmp_des_y", "Real", "m", "ZMP y of the control law before projection (p_d)",
             _both("output", None)),
    Variable("cp_x", "Real", "m", "capture point x from the measured COM state (eq. 7)",
             _both("output", "output")),
    Variable("cp_y", "Real", "m", "capture point y from the measured COM state (eq. 7)",
             _both("output", "output")),
    Variable("cp_des_x", "Real", "m", "CP target xi_d x used in eq. 12", _both("output", None)),
    Variable("cp_des_y", "Real", "m", "CP target xi_d y used in eq. 12", _both("output", None)),
    Variable("cp_ref_x", "Real", "m", "ideal reference CP xi_ref(t) x", _both("output", None)),
    Variable("cp_ref_y", "Real", "m", "ideal reference CP xi_ref(t) y", _both("output", None)),
    Variable("dT_now", "Real", "s",
             "dT used at this instant (constant for CPT, saw tooth for CPS, 0 for preview)",
             _both("output", None)),
    *(
        Variable(f"foot_{side}_{ax}", "Real", "m",
                 f"planned {side} foot position {ax} incl. swing trajectory",
                 _both("output", "input", plants=("BipedPlant",)))
        for side in ("left", "right") for ax in "xyz"
    ),
    Variable("support", "Integer", "1", "0 double support, 1 left foot, 2 right foot",
             _both("output", "input", plants=("BipedPlant",))),
    Variable("step_index", "Integer", "1", "current phase of the plan (0 initial double "
             "support, 1..n_steps steps, n_steps + 1 final double support)",
             _both("output", None)),
    Variable("walking_done", "Boolean", "1", "plan finished (final double support reached)",
             _both("output", None)),
    Variable("projection_case", "Integer", "1",
             "tilting avoidance case of Fig. 9 (1 inside, 2 line intersection, 3 min angle)",
             _both("output", None)),
    Variable("push_force_x", "Real", "N", "external force on the COM / torso x",
             _both(None, "input")),
    Variable("push_force_y", "Real", "N", "external force on the COM / torso y",
             _both(None, "input")),
    Variable("fallen", "Boolean", "1", "the robot fell (torso tilt or height limit)",
             {"BipedPlant": "output"}),
    Variable("torso_tilt", "Real", "rad", "true torso tilt: angle of the torso z axis to the "
             "vertical (simulation ground truth, not a sensor)", {"BipedPlant": "output"}),
    # --- parameters: from the one parameter table (cpmodel.parameters, table order) -------
    *(
        Variable(p.name, p.type, p.unit, p.description,
                 {m: "parameter" for m in MODEL_NAMES if m in p.models}, p.default)
        for p in PARAMETERS if any(m in p.models for m in MODEL_NAMES)
        and p.name not in _LATE_PARAMETERS and p.name not in _TAIL_PARAMETERS
    ),
    # --- signals appended after the parameters (issue 15; value references stay stable) ---
    *(
        Variable(f"foot_{side}_yaw", "Real", "rad",
                 f"planned {side} sole yaw about the vertical incl. swing interpolation (0: "
                 "sole x axis along world x; the biped's torso turns to the mean of both feet)",
                 _both("output", "input", plants=("BipedPlant",)))
        for side in ("left", "right")
    ),
    # --- appended (issue 10, the biped): the adjusted step and the plant's touchdown -------
    Variable("next_foot_x", "Real", "m", "landing x of the step being swung (in double "
             "support: of the next step), as adjusted online", {"CapturePointController":
                                                               "output"}),
    Variable("next_foot_y", "Real", "m", "landing y of the step being swung (in double "
             "support: of the next step), as adjusted online", {"CapturePointController":
                                                               "output"}),
    Variable("step_duration", "Real", "s", "duration of the step being swung (in double "
             "support: of the next step), as adjusted online", {"CapturePointController":
                                                               "output"}),
    # parameters appended after the signals above (value references stay stable)
    *(
        Variable(p.name, p.type, p.unit, p.description,
                 {m: "parameter" for m in MODEL_NAMES if m in p.models}, p.default)
        for p in PARAMETERS if p.name in _LATE_PARAMETERS
    ),
    # the plant's touchdown, and the CP controller's input of it (contact_timing); after the
    # parameters above, so that the controller's value references before it stay stable (the
    # BipedPlant has no variable in between: its value references are unchanged)
    *(
        Variable(f"contact_{side}", "Boolean", "1", f"the {side} sole touches the ground: "
                 "normal force of its force-torque sensor above contact_force (off below half "
                 "of it); the CP controller's step timing with contact_timing = 1",
                 {"BipedPlant": "output", "CapturePointController": "input"})
        for side in ("left", "right")
    ),
    # parameters after every signal (the plant's value references before them stay stable)
    *(
        Variable(p.name, p.type, p.unit, p.description,
                 {m: "parameter" for m in MODEL_NAMES if m in p.models}, p.default)
        for p in PARAMETERS if p.name in _TAIL_PARAMETERS
    ),
)  # fmt: skip


def variables_of(model: str) -> list[tuple[Variable, Causality]]:
    """The variables of ``model`` with their causality, in table order."""
    if model not in MODEL_NAMES:
        raise InvalidParameterError("model", model, "one of " + ", ".join(MODEL_NAMES))
    return [(v, v.causality[model]) for v in VARIABLES if model in v.causality]


def markdown_table() -> str:
    """The interface as a Markdown table (for the docs)."""
    lines = ["| name | type | unit | " + " | ".join(MODEL_NAMES) + " | meaning |",
             "|---|---|---|" + "---|" * len(MODEL_NAMES) + "---|"]  # fmt: skip
    for v in VARIABLES:
        cells = [v.causality.get(m, "–") for m in MODEL_NAMES]
        lines.append(f"| `{v.name}` | {v.type} | {v.unit} | " + " | ".join(cells)
                     + f" | {v.description} |")  # fmt: skip
    return "\n".join(lines)


def _range_cell(p: Parameter) -> str:
    if p.choices is not None:
        return ", ".join(f"{c} = {m}" for c, m in p.choices)
    text = p.allowed().removeprefix("in ")
    for model, r in p.model_ranges:
        text += f"; {model}: " + r.text(p.unit).removeprefix("in ")
    return text


def parameter_markdown() -> str:
    """The parameter table (:mod:`cpmodel.parameters`) and its cross rules as Markdown."""
    lines = ["| name | type | unit | default | range / choices | models | meaning |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for p in PARAMETERS:
        lines.append(f"| `{p.name}` | {p.type} | {p.unit} | {p.default!r} | {_range_cell(p)} | "
                     f"{', '.join(p.models)} | {p.description} |")  # fmt: skip
    lines += ["", "Cross-parameter rules, checked in this order after the single ranges (a "
              "parameter a model lacks takes its default):", ""]  # fmt: skip
    for r in RULES:
        if r.kind == "greater":
            rule = f"`{r.subject}` > `{r.other}` ({r.detail})"
        else:
            rule = (f"sqrt(`gravity` / `com_height`) · `{r.subject}` <= {OMEGA_TIME_MAX:g} "
                    f"({r.detail})")  # fmt: skip
        lines.append(f"- `{r.name}`: {rule}; {', '.join(r.models)}")
    return "\n".join(lines)
