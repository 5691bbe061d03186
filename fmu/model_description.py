"""The one ``modelDescription.xml`` writer of the cpwalk FMUs (pythonfmu and native).

:func:`model_description` writes the whole document from the interface table
(:func:`fmu.interface.variables_of`: names, value references = positions, causalities, types,
units, descriptions, start values) and the parameter table (:mod:`cpmodel.parameters`:
``min``/``max`` of the parameters whose range has inclusive bounds in that model, and of
choice parameters with contiguous codes), with ``<UnitDefinitions>`` (:data:`UNITS`),
``<DefaultExperiment>`` (:func:`default_experiment`) and a consistent ``<ModelStructure>``
(outputs ``initial="calculated"``, listed as ``<InitialUnknowns>``, no direct dependency on
the inputs: an output changes only in ``doStep``). The builders pass only what differs per
kind: the header and ``<CoSimulation>`` attributes, the log categories, the source files
(native) and the variability of the Real outputs.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from functools import cache
from xml.etree import ElementTree as ET

from cpmodel.gait import default_gait
from cpmodel.parameters import Parameter, parameters_of
from fmu.interface import UNITS, Variable, variables_of

__all__ = [
    "BASE_UNITS",
    "DEFAULT_STEP_SIZE",
    "FINAL_REST_TIME",
    "add_common_elements",
    "default_experiment",
    "model_description",
    "parameter_bounds",
    "start_text",
    "variability_attributes",
]

#: Standing time after the default plan in the default experiment [s].
FINAL_REST_TIME = 1.2
#: Communication step of the default experiment [s] (the control period Ts).
DEFAULT_STEP_SIZE = 0.001
#: FMI 2.0 ``BaseUnit`` attributes.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@cache
def default_experiment() -> tuple[float, float, float]:
    """``(start, stop, step)`` [s] of the FMUs' default experiment: the default plan
    (DESIGN.md benchmark) plus :data:`FINAL_REST_TIME` of standing, at the control period."""
    stop = round(default_gait().duration + FINAL_REST_TIME, 9)
    return 0.0, stop, DEFAULT_STEP_SIZE


def _number(p: Parameter, x: float) -> str:
    return repr(float(x)) if p.type == "Real" else str(int(x))


def parameter_bounds(p: Parameter, model: str) -> dict[str, str]:
    """``min``/``max`` attributes of ``p`` in ``model`` (only bounds that are allowed)."""
    if p.choices is not None:
        codes = sorted(c for c, _ in p.choices)
        if codes == list(range(codes[0], codes[-1] + 1)):
            return {"min": str(codes[0]), "max": str(codes[-1])}
        return {}
    r = p.range_of(model)
    out: dict[str, str] = {}
    if r is not None and r.low_inclusive:
        out["min"] = _number(p, r.low)
    if r is not None and r.high_inclusive:
        out["max"] = _number(p, r.high)
    return out


def add_common_elements(root: ET.Element, log_categories: Sequence[tuple[str, str]],
                        between: Callable[[ET.Element], None] | None = None) -> None:
    """Append ``<UnitDefinitions>`` (:data:`fmu.interface.UNITS`), then what ``between``
    adds (FMI 3.0: the ``<TypeDefinitions>``), ``<LogCategories>`` and the
    ``<DefaultExperiment>`` to ``root`` (both FMI versions' writers).

    Parameters
    ----------
    root : Element
        ``<fmiModelDescription>``.
    log_categories : sequence of (str, str)
        ``(name, description)`` of each ``<Category>``.
    between : callable, optional
        Adds the elements that come after the units.
    """
    units = ET.SubElement(root, "UnitDefinitions")
    for name, exponents in UNITS.items():
        unit = ET.SubElement(units, "Unit", {"name": name})
        ET.SubElement(unit, "BaseUnit", {k: str(exponents[k]) for k in BASE_UNITS
                                         if exponents.get(k, 0) != 0})  # fmt: skip
    if between is not None:
        between(root)
    cats = ET.SubElement(root, "LogCategories")
    for name, text in log_categories:
        ET.SubElement(cats, "Category", {"name": name, "description": text})
    start, stop, step = default_experiment()
    ET.SubElement(root, "DefaultExperiment", {"startTime": repr(start), "stopTime": repr(stop),
                                              "stepSize": repr(step)})  # fmt: skip


def variability_attributes(var: Variable, causality: str,
                           real_output_variability: str) -> dict[str, str]:  # fmt: skip
    """``variability`` (and ``initial`` of an output) of ``var`` in both FMI versions: fixed
    parameters, continuous Real inputs, outputs ``real_output_variability`` (Real) or
    discrete, calculated.

    Parameters
    ----------
    var : Variable
    causality : {"parameter", "input", "output"}
    real_output_variability : {"discrete", "continuous"}
    """
    if causality == "parameter":
        return {"variability": "fixed"}
    if causality == "input":
        return {"variability": "continuous" if var.type == "Real" else "discrete"}
    return {"variability": real_output_variability if var.type == "Real" else "discrete",
            "initial": "calculated"}


def start_text(var: Variable) -> str:
    """The ``start`` attribute text of ``var``'s start value (both FMI versions' writers).

    Parameters
    ----------
    var : Variable
    """
    if var.type == "Real":
        return repr(float(var.start))
    if var.type == "Integer":
        return str(int(var.start))
    if var.type == "String":
        return str(var.start)
    return "true" if var.start else "false"


def model_description(
    model: str,
    *,
    header: Mapping[str, str],
    cosimulation: Mapping[str, str],
    log_categories: Sequence[tuple[str, str]],
    real_output_variability: str,
    source_files: Iterable[str] = (),
    start_values: Mapping[str, str] | None = None,
) -> bytes:
    """``modelDescription.xml`` (UTF-8) of ``model``.

    Parameters
    ----------
    model : str
        Interface model name (:data:`fmu.interface.MODEL_NAMES`).
    header : mapping
        Attributes of ``<fmiModelDescription>`` besides ``fmiVersion`` (``modelName``,
        ``guid``, ``description``, ...).
    cosimulation : mapping
        Attributes of ``<CoSimulation>`` (``modelIdentifier`` and the capabilities).
    log_categories : sequence of (str, str)
        ``(name, description)`` of each ``<Category>``.
    real_output_variability : {"discrete", "continuous"}
        Variability of the Real outputs (sampled-data controllers: discrete).
    source_files : iterable of str
        ``<SourceFiles>`` of ``<CoSimulation>`` (native FMUs).
    start_values : mapping, optional
        Name -> ``start`` attribute of inputs whose start is not the table's (the slave sets
        it, e.g. the BipedPlant's foot inputs at its initial stance).
    """
    root = ET.Element("fmiModelDescription", {"fmiVersion": "2.0", **header})
    cs = ET.SubElement(root, "CoSimulation", dict(cosimulation))
    files = list(source_files)
    if files:
        src = ET.SubElement(cs, "SourceFiles")
        for name in files:
            ET.SubElement(src, "File", {"name": name})
    add_common_elements(root, log_categories)
    table = {p.name: p for p in parameters_of(model)}
    mv = ET.SubElement(root, "ModelVariables")
    outputs: list[int] = []
    for vr, (var, causality) in enumerate(variables_of(model)):
        attrs = {"name": var.name, "valueReference": str(vr), "description": var.description,
                 "causality": causality}  # fmt: skip
        attrs.update(variability_attributes(var, causality, real_output_variability))
        typed: dict[str, str] = {}
        if causality == "parameter":
            typed.update(parameter_bounds(table[var.name], model))
        elif causality == "output":
            outputs.append(vr + 1)
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        if var.type == "Real":
            typed["unit"] = var.unit
        if causality != "output":
            typed["start"] = (start_values or {}).get(var.name, start_text(var))
        ET.SubElement(sv, var.type, typed)
    structure = ET.SubElement(root, "ModelStructure")
    if outputs:
        out_el = ET.SubElement(structure, "Outputs")
        init_el = ET.SubElement(structure, "InitialUnknowns")
        for index in outputs:
            ET.SubElement(out_el, "Unknown", {"index": str(index), "dependencies": "",
                                              "dependenciesKind": ""})  # fmt: skip
            ET.SubElement(init_el, "Unknown", {"index": str(index)})
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
