"""Fuzz the FMUs that ``cpwalk build --native`` writes; every case in a subprocess group.

Cases (:func:`cases_for`) per FMU: bad parameter values (NaN, +-inf, +-1e300 and the
modelDescription min/max +- epsilon where declared), bad inputs, every out-of-order call,
bad step sizes and communication points, malformed/truncated/corrupted/foreign state blobs,
wrong GUID/type/name, interleaved instances, instances stepped from several threads at once,
reset and FMU-state equivalence, and a long run (memory flat). A case fails on fmi2Fatal, an
fmi2Error without a logged message, an unexpected status, a crash or a hang (``--timeout``
seconds per case); the call sequence is printed.

Cases run in groups in one worker process each (:mod:`tests.fuzz.worker`), which is
relaunched after the case that crashed or hung, so one crash cannot hide another.

Full sweep::

    python -m tests.fuzz --all            # builds the FMUs into a temporary folder
    python -m tests.fuzz --all --fmus DIR # FMUs of `cpwalk build --native --out DIR`
    python -m tests.fuzz --all --fmus DIR --only native/   # a part (FMU path contains TEXT)
"""

from __future__ import annotations

import argparse
import json
import os
import selectors
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from fmpy import read_model_description

__all__ = ["cases_for", "main", "run_cases"]

BAD_REALS = ("nan", "inf", "-inf", 1e300, -1e300)
#: FMU file -> kind; both kinds of `cpwalk build --native`
FMU_FILES = ("CapturePointController.fmu", "PreviewController.fmu", "LipPlant.fmu",
             "BipedPlant.fmu", "native/CapturePointController.fmu",
             "native/PreviewController.fmu", "native/LipPlant.fmu", "native/BipedPlant.fmu")


def _init(**kw: Any) -> dict[str, Any]:
    return {"op": "init", **kw}


def cases_for(fmu: Path, full: bool) -> list[dict[str, Any]]:
    """The fuzz cases of one FMU (``full``: the whole sweep, else a representative subset)."""
    md = read_model_description(str(fmu))
    f = str(fmu)
    name = f"{fmu.parent.name}/{fmu.stem}" if fmu.parent.name == "native" else fmu.stem
    params = [v for v in md.modelVariables if v.causality == "parameter"]
    inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    biped = md.coSimulation.modelIdentifier == "BipedPlant"
    out: list[dict[str, Any]] = []

    def case(label: str, ops: list[dict[str, Any]]) -> None:
        out.append({"name": f"{name}: {label}", "fmu": f, "ops": [{"op": "inst"}, *ops]})

    # --- bad parameters: refused at exitInitializationMode, or accepted; never Fatal/crash
    real_params = [v for v in params if v.type == "Real"]
    chosen = real_params if full else real_params[:3]
    for v in chosen:
        values: list[Any] = list(BAD_REALS if full else ("nan", 1e300))
        for bound in (v.min, v.max):
            if bound is not None:
                b = float(bound)
                values += [b - 1e-9 * max(1.0, abs(b)), b + 1e-9 * max(1.0, abs(b))]
        for x in values:
            case(f"parameter {v.name} = {x}",
                 [_init(params={v.name: x}), {"op": "step", "t": 0.0, "expect": "any"}])
    for v in (p for p in params if p.type == "Integer"):
        for x in ((-1, 2147483647, -2147483648) if full else (2147483647,)):
            case(f"parameter {v.name} = {x}",
                 [_init(params={v.name: x}), {"op": "step", "t": 0.0, "expect": "any"}])
    # --- bad inputs: the step is refused (outputs kept finite) or accepted with finite outputs
    for v in (inputs if full else inputs[:2]):
        for x in (BAD_REALS if full else ("nan", 1e300)):
            exp = "error" if isinstance(x, str) else "any"
            case(f"input {v.name} = {x}", [_init(), {"op": "set", "name": v.name, "value": x},
                                           {"op": "step", "t": 0.0, "expect": exp},
                                           {"op": "finite"}])
    # --- out-of-order calls (each must be fmi2Error with a message, instance usable after)
    order = [
        ("exit before enter", [{"op": "exit", "expect": "error"}]),
        ("doStep before init", [{"op": "step", "t": 0.0, "expect": "error"}]),
        ("enter twice", [{"op": "setup"}, {"op": "enter"}, {"op": "enter", "expect": "error"}]),
        ("setup in init mode", [{"op": "setup"}, {"op": "enter"},
                                {"op": "setup", "expect": "error"}]),
        ("setup after init", [_init(), {"op": "setup", "expect": "error"}]),
        ("enter after init", [_init(), {"op": "enter", "expect": "error"}]),
        ("exit twice", [_init(), {"op": "exit", "expect": "error"}]),
        ("terminate twice", [_init(), {"op": "terminate"},
                             {"op": "terminate", "expect": "error"}]),
        ("doStep after terminate", [_init(), {"op": "terminate"},
                                    {"op": "step", "t": 0.0, "expect": "error"}]),
        ("setReal after terminate", [_init(), {"op": "terminate"},
                                     {"op": "set", "name": inputs[0].name, "value": 0.0,
                                      "expect": "error"}]),
        ("terminate before init", [{"op": "terminate", "expect": "ok"},
                                   {"op": "terminate", "expect": "error"},
                                   {"op": "step", "t": 0.0, "expect": "error"}]),
        ("reset then init again", [_init(), {"op": "step", "t": 0.0}, {"op": "reset"},
                                   _init(expect="ok"), {"op": "step", "t": 0.0, "expect": "ok"}]),
        ("setReal parameter after init", [_init(), {"op": "set", "name": real_params[0].name,
                                                    "value": 1.0, "expect": "error"}]),
    ]
    for label, ops in order:
        case(label, ops)
    # --- step sizes and times
    steps: list[tuple[Any, Any, str]] = [(0.0, 0.0, "error"), (0.0, -0.001, "error"),
                                         (0.0, "nan", "error"), (0.0, "inf", "error"),
                                         ("nan", 0.001, "error"), ("inf", 0.001, "error"),
                                         (1.0, 0.001, "error"), (-1.0, 0.001, "error")]
    if biped:
        steps += [(0.0, 1e6, "error"), (0.0, 1e300, "error"), (0.0, 0.0015, "error")]
    for t, h, exp in steps:
        case(f"doStep({t}, {h})", [_init(), {"op": "step", "t": t, "h": h, "expect": exp},
                                   {"op": "step", "t": 0.0, "expect": "ok"}])
    case("time back after 10 steps", [_init(), {"op": "run", "n": 10},
                                      {"op": "step", "t": 0.0, "expect": "error"},
                                      {"op": "step", "t": -1.0, "expect": "error"},
                                      {"op": "step", "t": 0.02, "expect": "error"},
                                      {"op": "step", "expect": "ok"}])
    # --- FMU state blobs
    for how in (("empty", "truncate", "truncate1", "pad", "flipbit", "flip_payload_end",
                 "random", "json", "crc_fixed_garbage") if full else ("empty", "flipbit", "json")):
        case(f"deserialize {how} blob", [
            _init(), {"op": "run", "n": 3}, {"op": "save_outputs"},
            {"op": "getstate"}, {"op": "serialize"}, {"op": "mangle", "how": how},
            {"op": "deserialize", "expect": "error"}, {"op": "same_outputs"},
            {"op": "step", "expect": "ok"}, {"op": "get", "name": inputs[0].name}])
    case("state round trip restores time and outputs", [
        _init(), {"op": "run", "n": 5}, {"op": "getstate"}, {"op": "serialize"},
        {"op": "run", "n": 5}, {"op": "save_outputs"},
        {"op": "mangle", "how": "pad", "to": "unused"},
        {"op": "deserialize", "blob": "b", "expect": "ok"},
        {"op": "setstate", "slot": "d", "expect": "ok", "time": 0.005},
        {"op": "run", "n": 5}, {"op": "same_outputs"},
        {"op": "step", "t": 0.0, "expect": "error"}])
    case("state from before init restores the state machine", [
        {"op": "getstate"}, _init(), {"op": "run", "n": 2},
        {"op": "setstate", "expect": "ok", "time": 0.0},
        {"op": "step", "t": 0.0, "expect": "error"}, _init(expect="ok"),
        {"op": "step", "t": 0.0, "expect": "ok"}])
    # --- instantiation
    case("wrong GUID", [{"op": "inst", "i": 1, "guid": "{00000000-0000-0000-0000-000000000000}",
                         "expect_null": True}])
    case("model exchange", [{"op": "inst", "i": 1, "type": 0, "expect_null": True}])
    case("empty instance name", [{"op": "inst", "i": 1, "name": "", "expect_null": True}])
    # --- several instances
    n_inst = 3 if biped else 6
    case("interleaved instances equal one alone", [
        *[{"op": "inst", "i": k} for k in range(1, n_inst)],
        *[_init(i=k) for k in range(n_inst)],
        *[{"op": "run", "i": k, "n": 20} for k in range(n_inst)],
        *[{"op": "outputs_equal", "a": 0, "b": k} for k in range(1, n_inst)]])
    case("instances stepped from threads at once", [
        *[{"op": "inst", "i": k} for k in range(1, 4)], *[_init(i=k) for k in range(4)],
        {"op": "threads", "i": 0, "n": 4, "steps": 50 if biped else 300},
        *[{"op": "outputs_equal", "a": 0, "b": k} for k in range(1, 4)]])
    case("reset equivalence", [_init(), {"op": "run", "n": 30}, {"op": "save_outputs"},
                               {"op": "reset"}, _init(), {"op": "run", "n": 30},
                               {"op": "same_outputs"}])
    if full:
        # 100 s simulated (biped: 5 s), or less for the pythonfmu FMUs once 4 + 18 s of wall
        # time are used (0.2-1 ms per step in Python, the PreviewController the slowest), so that
        # the case fits the 30 s limit on a loaded machine; RSS growth <= 4 MB after warm-up
        n_long = 5000 if biped else 100000
        native = fmu.parent.name == "native"
        cap = {} if native else {"max_seconds": 18.0}
        warm = {} if native else {"max_seconds": 4.0}
        case("long run, memory flat", [_init(), {"op": "run", "n": n_long // 5, **warm},
                                       {"op": "memory", "mark": True},
                                       {"op": "run", "n": n_long, **cap}, {"op": "finite"},
                                       {"op": "memory", "max_kb": 4096}])
    return out


#: Time the worker may take to start (imports, the FMU's warm-up instance) [s].
STARTUP_TIMEOUT = 120.0


def _lines(fd: int, sel: selectors.BaseSelector, timeout: float) -> Iterator[str | None]:
    """Lines of the pipe ``fd`` as they arrive; ``None`` once nothing came for ``timeout``
    seconds (:data:`STARTUP_TIMEOUT` before the first line). Reads the file descriptor itself:
    a buffered reader would hold lines that ``select`` no longer reports (the next case's
    ``start`` line), so a slow case would be blamed on the previous one."""
    pending = b""
    wait = max(timeout, STARTUP_TIMEOUT)
    while True:
        while b"\n" in pending:
            line, pending = pending.split(b"\n", 1)
            wait = timeout
            yield line.decode("utf-8", "replace")
        if not sel.select(wait):
            yield None
            return
        data = os.read(fd, 65536)
        if not data:
            return
        pending += data


def run_cases(cases: list[dict[str, Any]], timeout: float = 30.0,
              verbose: bool = False) -> list[dict[str, Any]]:  # fmt: skip
    """Run ``cases`` (grouped per FMU) in worker subprocesses; the failures (with ops)."""
    failures: list[dict[str, Any]] = []
    by_fmu: dict[str, list[dict[str, Any]]] = {}
    for c in cases:
        by_fmu.setdefault(c["fmu"], []).append(c)
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    for group in by_fmu.values():
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
            json.dump(group, fh)
        first = 0
        while first < len(group):
            cmd = [sys.executable, "-m", "tests.fuzz.worker", fh.name, str(first)]
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                    bufsize=0, env=env, cwd=root)  # fmt: skip
            current, finished = first, first
            assert proc.stdout is not None
            sel = selectors.DefaultSelector()
            sel.register(proc.stdout, selectors.EVENT_READ)
            hung = False
            for line in _lines(proc.stdout.fileno(), sel, timeout):
                if line is None:
                    hung = True
                    proc.kill()
                    break
                try:
                    msg = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if "start" in msg:
                    current = msg["start"]
                    continue
                finished = msg["case"] + 1
                c = group[msg["case"]]
                if verbose:
                    print(("ok   " if msg["ok"] else "FAIL ") + c["name"], flush=True)
                if not msg["ok"]:
                    failures.append({"name": c["name"], "detail": msg["detail"], "ops": c["ops"]})
            rc = proc.wait()
            sel.close()
            proc.stdout.close()
            if finished >= len(group):
                if rc != 0:  # crashed at exit (after the last case)
                    failures.append({"name": group[-1]["name"], "ops": group[-1]["ops"],
                                     "detail": f"worker exited with {rc} after the last case"})
                break
            c = group[current]
            why = f"hang (> {timeout} s)" if hung else f"crash (exit status {rc})"
            failures.append({"name": c["name"], "detail": why, "ops": c["ops"]})
            if verbose:
                print(f"FAIL {c['name']}: {why}", flush=True)
            first = current + 1
        os.unlink(fh.name)
    return failures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.fuzz", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--all", action="store_true", help="the full sweep (default: a subset)")
    ap.add_argument("--fmus", type=Path, help="folder of `cpwalk build --native --out DIR`")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds per case")
    ap.add_argument("--only", metavar="TEXT", action="append",
                    help="only the FMU files whose path contains TEXT (repeatable), e.g. "
                         "'native/' or 'PreviewController'")  # fmt: skip
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args(argv)
    start = time.monotonic()
    files = [f for f in FMU_FILES if not args.only or any(o in f for o in args.only)]
    with tempfile.TemporaryDirectory(prefix="cpwalk_fuzz_") as tmp:
        folder = args.fmus
        if folder is None:
            from fmu.build import build_fmus
            from fmu.native_build import build_native_fmus

            folder = Path(tmp)
            build_fmus(folder)
            build_native_fmus(folder)
        cases = [c for f in files if (folder / f).is_file()
                 for c in cases_for(folder / f, args.all)]  # fmt: skip
        failures = run_cases(cases, args.timeout, args.verbose)
    for fl in failures:
        print(f"FAIL {fl['name']}: {fl['detail']}\n  call sequence: {json.dumps(fl['ops'])}")
    print(f"{len(cases)} fuzz cases, {len(failures)} failures, "
          f"{time.monotonic() - start:.0f} s")
    return 1 if failures else 0
