"""System Structure and Parameterization (SSP 1.0) packages of (controller, plant) systems.

:func:`write_ssp` writes an ``.ssp`` (a zip with ``SystemStructure.ssd`` and the FMUs under
``resources/``) describing named components, their connectors, the connections and, per
component, the parameter values (inline ``ssd:ParameterBindings``). Any SSP importer can then
run the system: tests run it in ``fmpy.ssp`` and in libcosim (libcosimpy).
"""

from __future__ import annotations

import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from fmpy import read_model_description

from fmu.master import Connection

__all__ = ["SspComponent", "write_ssp"]

_NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}


@dataclass(frozen=True)
class SspComponent:
    """A component of the system: an FMU file and its parameter values."""

    name: str
    fmu: Path
    parameters: Mapping[str, float | int | bool] = field(default_factory=dict)


def _q(prefix: str, tag: str) -> str:
    return f"{{{_NS[prefix]}}}{tag}"


def write_ssp(
    path: str | Path,
    name: str,
    components: Sequence[SspComponent],
    connections: Sequence[Connection],
    *,
    stop_time: float,
) -> Path:
    """Write an SSP 1.0 package.

    Parameters
    ----------
    path : path
        Output ``.ssp`` file.
    name : str
        System name.
    components : sequence of SspComponent
    connections : sequence of Connection
        ``source.output -> target.input`` by component and variable names.
    stop_time : float
        Stop time of the default experiment [s]. SSP 1.0 has no step size there: importers
        take the communication step from the caller (1 ms for the benchmark).
    """
    for k, v in _NS.items():
        ET.register_namespace(k, v)
    root = ET.Element(_q("ssd", "SystemStructureDescription"), {"version": "1.0", "name": name})
    system = ET.SubElement(root, _q("ssd", "System"), {"name": name})
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    for comp in components:
        md = read_model_description(str(comp.fmu))
        el = ET.SubElement(elements, _q("ssd", "Component"), {
            "name": comp.name,
            "source": f"resources/{Path(comp.fmu).name}",
            "type": "application/x-fmu-sharedlibrary",
        })  # fmt: skip
        conns = ET.SubElement(el, _q("ssd", "Connectors"))
        types = {}
        for v in md.modelVariables:
            types[v.name] = v.type
            if v.causality in ("input", "output"):
                c = ET.SubElement(conns, _q("ssd", "Connector"),
                                  {"name": v.name, "kind": v.causality})  # fmt: skip
                ET.SubElement(c, _q("ssc", v.type))
        if comp.parameters:
            pb = ET.SubElement(ET.SubElement(el, _q("ssd", "ParameterBindings")),
                               _q("ssd", "ParameterBinding"))  # fmt: skip
            pv = ET.SubElement(pb, _q("ssd", "ParameterValues"))
            ps = ET.SubElement(pv, _q("ssv", "ParameterSet"),
                               {"version": "1.0", "name": f"{comp.name}_parameters"})  # fmt: skip
            params = ET.SubElement(ps, _q("ssv", "Parameters"))
            for pname, value in comp.parameters.items():
                typ = types.get(pname)
                if typ is None:
                    from cpmodel.errors import InvalidParameterError

                    raise InvalidParameterError(
                        f"{comp.name}.{pname}", value, "a variable of " + md.modelName
                    )
                p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": pname})
                text = str(bool(value)).lower() if typ == "Boolean" else (
                    str(int(value)) if typ == "Integer" else repr(float(value)))  # fmt: skip
                ET.SubElement(p, _q("ssv", typ), {"value": text})
    cx = ET.SubElement(system, _q("ssd", "Connections"))
    for c in connections:
        ET.SubElement(cx, _q("ssd", "Connection"), {
            "startElement": c.source, "startConnector": c.output,
            "endElement": c.target, "endConnector": c.input,
        })  # fmt: skip
    ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                  {"startTime": "0.0", "stopTime": repr(float(stop_time))})  # fmt: skip
    xml = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", xml)
        for comp in components:
            zf.write(comp.fmu, f"resources/{Path(comp.fmu).name}")
    return path
