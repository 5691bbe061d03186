"""A co-simulation host that needs only fmpy and NumPy (run by tests/test_native_biped.py).

It runs the native ``BipedPlant`` FMU, alone (stance: no controller) or driven by a controller
FMU (the DESIGN.md macro step: plant outputs -> controller inputs -> controller doStep ->
plant inputs -> plant doStep), FMI 2.0 or 3.0, and writes the plant inputs and outputs of
every communication point to an ``.npz``. It imports nothing of cpwalk, CasADi or MuJoCo: the
test runs it with ``python -I`` and a ``sys.path`` of the standard library and fmpy's own
dependencies only, to show the FMUs are Python-free.

Usage: ``python fmpy_only_host.py SPEC.json OUT.npz`` where SPEC holds ``fmi_version``,
``plant`` (FMU path), ``plant_parameters``, ``controller`` (FMU path or null),
``controller_parameters``, ``inputs`` (the plant's input names in
``cpmodel.biped.BIPED_INPUT_NAMES`` order), ``outputs`` (plant outputs to record),
``step`` [s] and ``stop`` [s].
"""

from __future__ import annotations

import json
import sys

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave


class Instance:
    """One FMU instance with name-based get/set (FMI 2.0 or 3.0)."""

    def __init__(self, path: str, name: str, version: int) -> None:
        self.md = read_model_description(path)
        self.version = version
        self.var = {v.name: v for v in self.md.modelVariables}
        cls = FMU2Slave if version == 2 else FMU3Slave
        uid = self.md.guid if version == 2 else self.md.instantiationToken
        self.fmu = cls(guid=uid, unzipDirectory=extract(path),
                       modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        if version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)

    def _kind(self, name: str) -> str:
        t = self.var[name].type
        return {"Real": "r", "Float64": "r", "Integer": "i", "Int32": "i", "Enumeration": "e",
                "Boolean": "b"}[t]

    def set(self, values: dict) -> None:
        f = self.fmu
        for name, value in values.items():
            vr, k = [self.var[name].valueReference], self._kind(name)
            value = float(value) if k == "r" else (bool(value) if k == "b" else int(value))
            if self.version == 2:
                {"r": f.setReal, "i": f.setInteger, "e": f.setInteger,
                 "b": f.setBoolean}[k](vr, [value])
            else:
                {"r": f.setFloat64, "i": f.setInt32, "e": f.setInt64,
                 "b": f.setBoolean}[k](vr, [value])

    def get(self, names: list) -> list:
        f, out = self.fmu, []
        for name in names:
            vr, k = [self.var[name].valueReference], self._kind(name)
            if self.version == 2:
                fn = {"r": f.getReal, "i": f.getInteger, "e": f.getInteger,
                      "b": f.getBoolean}[k]
            else:
                fn = {"r": f.getFloat64, "i": f.getInt32, "e": f.getInt64,
                      "b": f.getBoolean}[k]
            out.append(float(fn(vr)[0]))
        return out

    def do_step(self, t: float, h: float) -> None:
        self.fmu.doStep(t, h)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def main(spec_path: str, out_path: str) -> int:
    spec = json.loads(open(spec_path).read())
    version = int(spec["fmi_version"])
    plant = Instance(spec["plant"], "plant", version)
    plant.set(spec["plant_parameters"])
    plant.fmu.exitInitializationMode()
    ctrl = None
    ins, outs = spec["inputs"], spec["outputs"]
    if spec.get("controller"):
        ctrl = Instance(spec["controller"], "controller", version)
        ctrl.set(spec["controller_parameters"])
        # controller inputs: the plant outputs of equal names
        c_in = [n for n, v in ctrl.var.items() if v.causality == "input" and n in plant.var]
        ctrl.set(dict(zip(c_in, plant.get(c_in), strict=True)))
        ctrl.fmu.exitInitializationMode()
        # plant inputs from the controller outputs of equal names
        p_in = [n for n in ins if n in ctrl.var and ctrl.var[n].causality == "output"]
    h, stop = float(spec["step"]), float(spec["stop"])
    n = round(stop / h)
    u_log = np.empty((n, len(ins)))
    y_log = np.empty((n + 1, len(outs)))
    y_log[0] = plant.get(outs)
    for k in range(n):
        t = k * h
        if ctrl is not None:
            ctrl.set(dict(zip(c_in, plant.get(c_in), strict=True)))
            ctrl.do_step(t, h)
            plant.set(dict(zip(p_in, ctrl.get(p_in), strict=True)))
        u_log[k] = plant.get(ins)  # the inputs as set (readable in FMI 2.0 and 3.0)
        plant.do_step(t, h)
        y_log[k + 1] = plant.get(outs)
    np.savez(out_path, u=u_log, y=y_log)
    if ctrl is not None:
        ctrl.close()
    plant.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
