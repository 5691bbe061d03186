"""System Structure and Parameterization (SSP 1.0) packages of (controller, plant) systems.

:func:`write_ssp` writes an ``.ssp`` (a zip with ``SystemStructure.ssd`` and the FMUs under
``resources/``) describing named components, their connectors, the connections and, per
component, the parameter values (inline ``ssd:ParameterBindings``). Any SSP importer can then
run the system: tests run it in ``fmpy.ssp``, in libcosim (libcosimpy) and in the project's
master: :func:`read_ssp` reads a package this module writes (components, inline parameter
values, connections, default experiment) and :func:`run_ssp` runs it in
:class:`fmu.master.CoSimulation`, recording every output of every component.

FMI 3.0 components: SSP 1.0 predates FMI 3.0 and knows only the FMI 2.0 types, so a
``Float64`` connector is written as ``ssc:Real``, an ``Int32`` as ``ssc:Integer``, and an
``Enumeration`` parameter is bound by its Integer code (``ssv:Integer``; the master sets it
with ``fmi3SetInt64``). The project's master reads and runs such packages, FMI 2.0 and FMI 3.0
components alike; neither ``fmpy.ssp`` nor libcosim (libcosimpy 0.0.6) imports FMI 3.0 FMUs
today.
"""

from __future__ import annotations

import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from fmpy import read_model_description

from cpmodel.errors import InvalidParameterError
from fmu.master import Connection, CoSimResult, CoSimulation, Ordering
from fmu.model_description3 import FMI2_TYPES, FMI3_TYPES

__all__ = ["SSP_TYPES", "SspComponent", "SspSystem", "read_ssp", "run_ssp", "write_ssp"]

#: Variable type of an FMU (FMI 2.0 or 3.0) -> its SSP 1.0 type.
SSP_TYPES: dict[str, str] = {**{t: t for t in FMI3_TYPES}, **FMI2_TYPES}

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
            if v.causality == "independent":
                continue
            if v.type not in SSP_TYPES:
                raise InvalidParameterError(f"{comp.name}.{v.name}", v.type,
                                            "a variable type of SSP 1.0: "
                                            + ", ".join(sorted(SSP_TYPES)))  # fmt: skip
            types[v.name] = SSP_TYPES[v.type]
            if v.causality in ("input", "output"):
                c = ET.SubElement(conns, _q("ssd", "Connector"),
                                  {"name": v.name, "kind": v.causality})  # fmt: skip
                ET.SubElement(c, _q("ssc", types[v.name]))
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


@dataclass(frozen=True)
class SspSystem:
    """A system read from an ``.ssp``: its components (FMU paths in the extraction folder),
    connections and the stop time of its default experiment [s]."""

    name: str
    components: tuple[SspComponent, ...]
    connections: tuple[Connection, ...]
    stop_time: float


_PARSE = {"Real": float, "Integer": int, "Boolean": lambda t: t.strip().lower() == "true"}


def read_ssp(path: str | Path, directory: str | Path) -> SspSystem:
    """Read an SSP 1.0 package (the subset :func:`write_ssp` writes: FMU components with
    inline Real/Integer/Boolean parameter values) and extract its FMUs into ``directory``.

    Raises
    ------
    InvalidParameterError
        Not a zip with ``SystemStructure.ssd``, a component without its FMU in the package,
        a parameter of another type or a binding from a file.
    """
    path = Path(path)
    if not zipfile.is_zipfile(path):
        raise InvalidParameterError("path", str(path), "an .ssp file (a zip)")
    out = Path(directory)
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        if "SystemStructure.ssd" not in names:
            raise InvalidParameterError("path", str(path), "an .ssp with SystemStructure.ssd")
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
        system = root.find("ssd:System", _NS)
        if system is None:
            raise InvalidParameterError("path", str(path), "an SSD with a System")
        comps = []
        for el in system.findall("ssd:Elements/ssd:Component", _NS):
            name, source = el.get("name", ""), el.get("source", "")
            if source not in names:
                raise InvalidParameterError(f"{name}.source", source,
                                            "an FMU inside the package")  # fmt: skip
            fmu = Path(zf.extract(source, out))
            params: dict[str, float | int | bool] = {}
            for pb in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", _NS):
                if pb.get("source"):
                    raise InvalidParameterError(f"{name}.ParameterBinding", pb.get("source"),
                                                "inline parameter values")  # fmt: skip
                for p in pb.findall("ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters/"
                                    "ssv:Parameter", _NS):  # fmt: skip
                    (value,) = list(p)
                    typ = value.tag.rsplit("}", 1)[-1]
                    if typ not in _PARSE:
                        raise InvalidParameterError(f"{name}.{p.get('name')}", typ,
                                                    "Real, Integer or Boolean")  # fmt: skip
                    params[p.get("name", "")] = _PARSE[typ](value.get("value", ""))
            comps.append(SspComponent(name, fmu, params))
        conns = tuple(Connection(c.get("startElement", ""), c.get("startConnector", ""),
                                 c.get("endElement", ""), c.get("endConnector", ""))
                      for c in system.findall("ssd:Connections/ssd:Connection", _NS))  # fmt: skip
        exp = root.find("ssd:DefaultExperiment", _NS)
        stop = float(exp.get("stopTime", "nan")) if exp is not None else float("nan")
    return SspSystem(root.get("name", path.stem), tuple(comps), conns, stop)


def run_ssp(
    path: str | Path,
    *,
    step_size: float = 0.001,
    stop_time: float | None = None,
    ordering: Ordering = "gauss-seidel",
) -> CoSimResult:
    """Run an ``.ssp`` (:func:`read_ssp`) in the project's master.

    Every output of every component is recorded as the column ``component.variable``; the
    components' roles (controllers step first in Gauss-Seidel order) come from their model
    names (:class:`fmu.master.FmuInstance`).

    Parameters
    ----------
    path : path
        The ``.ssp`` file.
    step_size : float
        Communication step [s] (SSP 1.0 has none; the benchmark's is 1 ms).
    stop_time : float, optional
        [s]; default the package's default experiment.
    ordering : {"gauss-seidel", "jacobi"}
        As :class:`fmu.master.CoSimulation`.
    """
    with tempfile.TemporaryDirectory(prefix="cpwalk-ssp-") as tmp:
        sys_ = read_ssp(path, tmp)
        stop = sys_.stop_time if stop_time is None else stop_time
        sim = CoSimulation(step_size, ordering)
        for comp in sys_.components:
            sim.add(comp.name, comp.fmu, comp.parameters)
        for c in sys_.connections:
            sim.connect(c.source, c.output, c.target, c.input)
        sim.record([(f"{name}.{v}", name, v) for name, inst in sim.instances.items()
                    for v in inst.names("output")])  # fmt: skip
        try:
            return sim.run(stop)
        finally:
            sim.close()
