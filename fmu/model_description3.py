"""The FMI 3.0 ``modelDescription.xml`` of the native cpwalk FMUs.

:func:`model_description3` writes the FMI 3.0 document from the same tables as the FMI 2.0
writer :func:`fmu.model_description.model_description` (the interface table
:func:`fmu.interface.variables_of`, the parameter table :mod:`cpmodel.parameters`, the units
:data:`fmu.interface.UNITS`, the default experiment), so both versions have the same names,
value references, descriptions, units and start values:

* Real -> ``<Float64>``, Integer -> ``<Int32>``, Boolean -> ``<Boolean>``, String ->
  ``<String>`` (with ``<Start value=""/>``);
* an Integer parameter with a fixed set of values (``choices`` in the parameter table, e.g.
  ``mode``, ``step_adjustment``) -> ``<Enumeration declaredType="<name>_choice">`` with an
  ``<EnumerationType>`` in ``<TypeDefinitions>`` whose items are the choices (an importer
  reads and sets it with ``fmi3GetInt64``/``fmi3SetInt64``);
* the independent variable ``time`` (FMI 3.0 needs exactly one) with the value reference
  after the table's (:func:`time_value_reference`), so the table's stay those of FMI 2.0;
* ``<ModelStructure>``: every output as ``<Output>`` with no direct dependency on the inputs
  (``dependencies=""``: in Step Mode an output changes only in ``doStep``) and as
  ``<InitialUnknown>`` without a dependency list (it depends on all: in Initialization Mode
  the outputs are computed from the current parameters and inputs).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from xml.etree import ElementTree as ET

from cpmodel.parameters import Parameter, parameters_of
from fmu.interface import variables_of
from fmu.model_description import (
    add_common_elements,
    parameter_bounds,
    start_text,
    variability_attributes,
)

__all__ = ["FMI2_TYPES", "FMI3_TYPES", "enumeration_type_name", "model_description3",
           "time_value_reference"]

#: FMI 2.0 type -> FMI 3.0 element of a non-choice variable.
FMI3_TYPES: dict[str, str] = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean",
                              "String": "String"}  # fmt: skip
#: FMI 3.0 element -> FMI 2.0 type (the inverse, and a choice parameter's Enumeration is an
#: Integer): how the master and the SSP writer treat an FMI 3.0 variable.
FMI2_TYPES: dict[str, str] = {**{v: k for k, v in FMI3_TYPES.items()}, "Enumeration": "Integer"}


def time_value_reference(model: str) -> int:
    """Value reference of the independent variable ``time`` of ``model``'s FMI 3.0 FMU (one
    past the interface table's, ``CPW_VR_TIME`` in ``fmu/native/fmi3_cosim.h``).

    Parameters
    ----------
    model : str
        Interface model name (:data:`fmu.interface.MODEL_NAMES`).
    """
    return len(variables_of(model))


def enumeration_type_name(p: Parameter) -> str:
    """Name of the ``<EnumerationType>`` of the choice parameter ``p``.

    Parameters
    ----------
    p : Parameter
        A parameter of the table with ``choices``.
    """
    return f"{p.name}_choice"


def _item_name(meaning: str) -> str:
    return meaning.replace(" ", "_")


def model_description3(
    model: str,
    *,
    header: Mapping[str, str],
    cosimulation: Mapping[str, str],
    log_categories: Sequence[tuple[str, str]],
    real_output_variability: str,
    start_values: Mapping[str, str] | None = None,
) -> bytes:
    """FMI 3.0 ``modelDescription.xml`` (UTF-8) of ``model``.

    Parameters
    ----------
    model : str
        Interface model name (:data:`fmu.interface.MODEL_NAMES`).
    header : mapping
        Attributes of ``<fmiModelDescription>`` besides ``fmiVersion`` (``modelName``,
        ``instantiationToken``, ``description``, ...).
    cosimulation : mapping
        Attributes of ``<CoSimulation>`` (``modelIdentifier`` and the capabilities).
    log_categories : sequence of (str, str)
        ``(name, description)`` of each ``<Category>``.
    real_output_variability : {"discrete", "continuous"}
        Variability of the Float64 outputs (sampled-data controllers: discrete).
    start_values : mapping, optional
        Name -> ``start`` attribute of inputs whose start is not the table's (the
        BipedPlant's foot inputs at its initial stance), as in
        :func:`fmu.model_description.model_description`.
    """
    variables = variables_of(model)
    table = {p.name: p for p in parameters_of(model)}
    choices = [table[v.name] for v, cz in variables
               if cz == "parameter" and table[v.name].choices is not None]  # fmt: skip
    root = ET.Element("fmiModelDescription", {"fmiVersion": "3.0", **header})
    ET.SubElement(root, "CoSimulation", dict(cosimulation))

    def type_definitions(parent: ET.Element) -> None:
        if not choices:
            return
        types = ET.SubElement(parent, "TypeDefinitions")
        for p in choices:
            et = ET.SubElement(types, "EnumerationType", {"name": enumeration_type_name(p),
                                                          "description": p.description})
            for code, meaning in p.choices or ():
                ET.SubElement(et, "Item", {"name": _item_name(meaning), "value": str(code)})

    add_common_elements(root, log_categories, type_definitions)
    mv = ET.SubElement(root, "ModelVariables")
    outputs: list[int] = []
    for vr, (var, causality) in enumerate(variables):
        p = table.get(var.name) if causality == "parameter" else None
        is_choice = p is not None and p.choices is not None
        element = "Enumeration" if is_choice else FMI3_TYPES[var.type]
        attrs = {"name": var.name, "valueReference": str(vr), "description": var.description,
                 "causality": causality}  # fmt: skip
        if is_choice:
            attrs["declaredType"] = enumeration_type_name(p)  # type: ignore[arg-type]
        attrs.update(variability_attributes(var, causality, real_output_variability))
        if causality == "parameter" and not is_choice:
            attrs.update(parameter_bounds(p, model))  # type: ignore[arg-type]
        elif causality == "output":
            outputs.append(vr)
        if var.type == "Real":
            attrs["unit"] = var.unit
        if causality != "output" and var.type != "String":
            attrs["start"] = (start_values or {}).get(var.name, start_text(var))
        el = ET.SubElement(mv, element, attrs)
        if causality != "output" and var.type == "String":
            ET.SubElement(el, "Start", {"value": str(var.start)})
    ET.SubElement(mv, "Float64", {
        "name": "time", "valueReference": str(time_value_reference(model)),
        "description": "simulation time (the FMU's communication time)",
        "causality": "independent", "variability": "continuous", "unit": "s",
    })  # fmt: skip
    structure = ET.SubElement(root, "ModelStructure")
    for vr in outputs:
        ET.SubElement(structure, "Output", {"valueReference": str(vr), "dependencies": "",
                                            "dependenciesKind": ""})  # fmt: skip
    for vr in outputs:  # no dependencies attribute: an initial output depends on all
        ET.SubElement(structure, "InitialUnknown", {"valueReference": str(vr)})
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
