"""Fuzz worker: runs a list of FMU call sequences in this process, one JSON line per case.

Run by :mod:`tests.fuzz.runner` as ``python -m tests.fuzz.worker CASES.json FIRST``: it prints
``{"start": i}`` before case ``i`` and ``{"case": i, "ok": ..., "detail": ...}`` after it
(flushed), so the runner knows which case a crash or hang happened in and relaunches the
worker after it. A case is a dict ``{"name", "fmu", "ops": [...]}``; each op is a dict with
``"op"`` and its arguments (see :func:`_run_op`) and an optional ``"expect"``: ``"ok"``,
``"error"`` (fmi2Error with a logged error message) or ``"any"`` (default: OK or fmi2Error).
Whatever is expected, fmi2Fatal, an fmi2Error without a logged message, a crash or a hang
fails the case.
"""

from __future__ import annotations

import json
import math
import random
import resource
import sys
import threading
import time
import zlib
from ctypes import byref, c_char, c_size_t, c_void_p
from pathlib import Path
from typing import Any

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi2 import calloc as _calloc
from fmpy.fmi2 import free as _free
from fmpy.logging import addLoggerProxy

_UNZIP: dict[str, str] = {}
_KEEP: list[Any] = []  # callbacks must outlive instances


class CaseFailure(Exception):
    """The case found a defect."""


def _num(x: Any) -> float:
    return float(x) if not isinstance(x, str) else float(x.replace("1e9999", "inf"))


class Inst:
    """One instance (fmpy FMU2Slave) with its log."""

    def __init__(self, fmu: str, name: str = "fuzz", guid: str | None = None,
                 fmu_type: int = 1, logging: bool = False) -> None:  # fmt: skip
        if fmu not in _UNZIP:
            _UNZIP[fmu] = extract(fmu)
        self.md = read_model_description(_UNZIP[fmu])
        self.var = {v.name: v for v in self.md.modelVariables}
        self.log: list[tuple[int, str]] = []
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=_UNZIP[fmu],
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=name)  # fmt: skip
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_free)
        addLoggerProxy(byref(cb))
        _KEEP.append(cb)
        self.cb = cb
        resources = Path(_UNZIP[fmu], "resources").as_uri()
        self.slave.component = self.slave.fmi2Instantiate(
            name.encode(), fmu_type, (guid if guid is not None else self.md.guid).encode(),
            resources.encode(), byref(cb), 0, 1 if logging else 0)
        self.ok = bool(self.slave.component)
        self.time = 0.0
        self.states: dict[str, Any] = {}

    def _logger(self, env: Any, name: Any, status: int, category: Any, message: bytes) -> None:
        self.log.append((int(status), message.decode(errors="replace")))

    def call(self, what: str, fn: Any, *args: Any, expect: str = "any") -> Any:
        n = len(self.log)
        status, result = 0, None
        try:
            result = fn(*args)
        except FMICallException as exc:
            status = int(exc.status)
        errors = [m for s, m in self.log[n:] if s >= 3]
        if status >= 4:
            raise CaseFailure(f"{what} returned fmi2Fatal; log: {errors}")
        if status == 3 and not errors:
            raise CaseFailure(f"{what} returned fmi2Error without a logged message")
        if status == 2:
            raise CaseFailure(f"{what} returned fmi2Discard (expected OK or fmi2Error)")
        if expect == "error" and status != 3:
            raise CaseFailure(f"{what} returned {status}, expected fmi2Error")
        if expect == "ok" and status != 0:
            raise CaseFailure(f"{what} returned {status}, expected OK; log: {errors}")
        return status, result

    def vr(self, name: str) -> Any:
        return self.var[name]

    def real_outputs(self) -> list[str]:
        return [v.name for v in self.md.modelVariables
                if v.causality == "output" and v.type == "Real"]  # fmt: skip


def _mangle(blob: bytes, kind: str, rng: random.Random) -> bytes:
    if kind == "empty":
        return b""
    if kind == "truncate":
        return blob[: len(blob) // 2]
    if kind == "truncate1":
        return blob[:-1]
    if kind == "pad":
        return blob + b"\0"
    if kind == "flipbit":
        b = bytearray(blob)
        i = rng.randrange(len(b))
        b[i] ^= 1 << rng.randrange(8)
        return bytes(b)
    if kind == "flip_payload_end":
        b = bytearray(blob)
        b[-2] ^= 0x10
        return bytes(b)
    if kind == "random":
        return bytes(rng.randrange(256) for _ in range(len(blob)))
    if kind == "json":
        return b'{"model_name": "x"}'
    if kind == "crc_fixed_garbage":  # valid-looking checksum over a garbage payload
        return zlib.compress(blob)
    raise ValueError(kind)


def _run_op(insts: dict[int, Inst], blobs: dict[str, bytes], case: dict[str, Any],
            op: dict[str, Any], rng: random.Random) -> None:  # fmt: skip
    kind = op["op"]
    expect = op.get("expect", "any")
    i = op.get("i", 0)
    if kind == "inst":
        inst = Inst(case["fmu"], op.get("name", f"fuzz{i}"), op.get("guid"), op.get("type", 1),
                    op.get("logging", False))
        if op.get("expect_null"):
            if inst.ok:
                raise CaseFailure(f"fmi2Instantiate({op}) returned an instance")
            if not [m for s, m in inst.log if s >= 3]:
                raise CaseFailure(f"fmi2Instantiate({op}) refused without a logged error")
            return
        if not inst.ok:
            raise CaseFailure(f"fmi2Instantiate failed: {inst.log}")
        insts[i] = inst
        return
    inst = insts[i]
    s = inst.slave
    if kind == "setup":
        inst.call("setupExperiment", lambda: s.setupExperiment(startTime=_num(op.get("t", 0.0))),
                  expect=expect)
    elif kind == "enter":
        inst.call("enterInitializationMode", s.enterInitializationMode, expect=expect)
    elif kind == "exit":
        inst.call("exitInitializationMode", s.exitInitializationMode, expect=expect)
    elif kind == "init":
        inst.call("setupExperiment", lambda: s.setupExperiment(startTime=0.0), expect="ok")
        inst.call("enterInitializationMode", s.enterInitializationMode, expect="ok")
        for name, value in op.get("params", {}).items():
            _set(inst, name, value, "any")
        inst.call("exitInitializationMode", s.exitInitializationMode, expect=expect)
        inst.time = 0.0
    elif kind == "terminate":
        inst.call("terminate", s.terminate, expect=expect)
    elif kind == "reset":
        inst.call("reset", s.reset, expect=expect)
        inst.time = 0.0
    elif kind == "free":
        s.fmi2FreeInstance(s.component)
        del insts[i]
    elif kind == "set":
        _set(inst, op["name"], op["value"], expect)
    elif kind == "get":
        v = inst.vr(op["name"])
        fn = {"Real": s.getReal, "Integer": s.getInteger, "Boolean": s.getBoolean}[v.type]
        inst.call(f"get{v.type}({op['name']})", lambda: fn([v.valueReference]), expect=expect)
    elif kind == "step":
        t = _num(op["t"]) if "t" in op else inst.time
        h = _num(op.get("h", 0.001))
        status, _ = inst.call(f"doStep({t!r}, {h!r})", lambda: s.doStep(t, h), expect=expect)
        if status == 0:
            inst.time = t + h
    elif kind == "run":  # n steps of h, or fewer once "max_seconds" of wall time are used
        h = op.get("h", 0.001)
        deadline = time.monotonic() + op.get("max_seconds", math.inf)
        for k in range(op["n"]):
            t = inst.time
            inst.call(f"doStep({t!r}, {h!r})", lambda t=t: s.doStep(t, h), expect="ok")
            inst.time = t + h
            if k % 1000 == 999 and time.monotonic() > deadline:
                break
    elif kind == "finite":  # every Real output finite
        names = inst.real_outputs()
        _, values = inst.call("getReal(outputs)",
                              lambda: s.getReal([inst.vr(n).valueReference for n in names]),
                              expect="ok")  # fmt: skip
        bad = [(n, x) for n, x in zip(names, values, strict=True) if not math.isfinite(x)]
        if bad:
            raise CaseFailure(f"non-finite outputs {bad}")
    elif kind == "getstate":
        _, st = inst.call("getFMUstate", s.getFMUstate, expect=expect)
        inst.states[op.get("slot", "a")] = st
    elif kind == "setstate":
        inst.call("setFMUstate", lambda: s.setFMUstate(inst.states[op.get("slot", "a")]),
                  expect=expect)
        inst.time = op.get("time", inst.time)
    elif kind == "freestate":
        inst.call("freeFMUstate", lambda: s.freeFMUstate(inst.states.pop(op.get("slot", "a"))),
                  expect=expect)
    elif kind == "serialize":
        _, blob = inst.call("serializeFMUstate",
                            lambda: s.serializeFMUstate(inst.states[op.get("slot", "a")]),
                            expect="ok")  # fmt: skip
        blobs[op.get("blob", "b")] = bytes(blob)
    elif kind == "mangle":
        blobs[op.get("to", "m")] = _mangle(blobs[op.get("blob", "b")], op["how"], rng)
    elif kind == "deserialize":
        blob = blobs[op.get("blob", "m")]

        def de() -> Any:
            buf = (c_char * max(len(blob), 1)).from_buffer_copy(blob or b"\0")
            state = c_void_p()
            s.fmi2DeSerializeFMUstate(s.component, buf, c_size_t(len(blob)), byref(state))
            return state

        _, st = inst.call("deSerializeFMUstate", de, expect=expect)
        if st is not None:
            inst.states[op.get("slot", "d")] = st
    elif kind == "outputs_equal":  # outputs of two instances (or saved) equal bitwise
        a, b = insts[op["a"]], insts[op["b"]]
        names = a.real_outputs()
        va = a.slave.getReal([a.vr(n).valueReference for n in names])
        vb = b.slave.getReal([b.vr(n).valueReference for n in names])
        if list(va) != list(vb):
            diff = [(n, x, y) for n, x, y in zip(names, va, vb, strict=True) if x != y]
            raise CaseFailure(f"instances {op['a']} and {op['b']} differ: {diff[:4]}")
    elif kind == "save_outputs":
        names = inst.real_outputs()
        inst.states["__out_" + op.get("slot", "o")] = list(
            s.getReal([inst.vr(n).valueReference for n in names]))
    elif kind == "same_outputs":
        names = inst.real_outputs()
        now = list(s.getReal([inst.vr(n).valueReference for n in names]))
        ref = inst.states["__out_" + op.get("slot", "o")]
        if now != ref:
            diff = [(n, x, y) for n, x, y in zip(names, now, ref, strict=True) if x != y]
            raise CaseFailure(f"outputs differ from the saved ones: {diff[:4]}")
    elif kind == "threads":  # the instances i..i+n-1 stepped at once from n threads
        ids = list(range(i, i + op["n"]))
        errors: list[str] = []

        def work(k: int) -> None:
            try:
                _run_op(insts, blobs, case, {"op": "run", "i": k, "n": op["steps"]}, rng)
            except Exception as exc:
                errors.append(f"thread {k}: {exc}")

        threads = [threading.Thread(target=work, args=(k,)) for k in ids]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        if errors:
            raise CaseFailure("; ".join(errors))
    elif kind == "memory":  # max RSS growth [kB] since the last "memory" op with mark
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        if op.get("mark"):
            inst.states["__rss"] = rss
        else:
            grown = rss - inst.states["__rss"]
            if grown > op["max_kb"]:
                raise CaseFailure(f"max RSS grew by {grown} kB (> {op['max_kb']} kB)")
    else:
        raise ValueError(f"unknown op {kind}")


def _set(inst: Inst, name: str, value: Any, expect: str) -> None:
    v = inst.vr(name)
    s = inst.slave
    if v.type == "Real":
        x = _num(value)
        inst.call(f"setReal({name} = {x!r})", lambda: s.setReal([v.valueReference], [x]),
                  expect=expect)
    elif v.type == "Integer":
        n = int(value)
        inst.call(f"setInteger({name} = {n})", lambda: s.setInteger([v.valueReference], [n]),
                  expect=expect)
    else:
        inst.call(f"setBoolean({name})", lambda: s.setBoolean([v.valueReference], [bool(value)]),
                  expect=expect)


def run_case(case: dict[str, Any]) -> tuple[bool, str]:
    """Run one case; (ok, detail)."""
    insts: dict[int, Inst] = {}
    blobs: dict[str, bytes] = {}
    rng = random.Random(case.get("seed", 0))
    done = 0
    try:
        for done, op in enumerate(case["ops"]):  # noqa: B007
            _run_op(insts, blobs, case, op, rng)
        return True, ""
    except CaseFailure as exc:
        return False, f"op {done} {case['ops'][done]}: {exc}"
    finally:
        for inst in list(insts.values()):  # fmi2FreeInstance must not crash either
            inst.slave.fmi2FreeInstance(inst.slave.component)


def main(argv: list[str]) -> int:
    cases = json.loads(Path(argv[0]).read_text())
    first = int(argv[1]) if len(argv) > 1 else 0
    if first < len(cases):
        # warm-up, not a case: the first instance of a pythonfmu FMU imports the slave's
        # modules (cpmodel, CasADi, ...: seconds on a loaded machine), which would count
        # against the first case's time limit; a crash or hang here is blamed on case `first`
        run_case({"fmu": cases[first]["fmu"], "ops": [{"op": "inst"}, {"op": "init"}]})
    for k in range(first, len(cases)):
        print(json.dumps({"start": k}), flush=True)
        ok, detail = run_case(cases[k])
        print(json.dumps({"case": k, "ok": ok, "detail": detail}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

