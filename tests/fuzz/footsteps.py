"""Fuzz the C footstep parser (``fmu/native/cpw_footsteps.c``) against the Python one.

Cases (:func:`fuzz_cases`, seeded): valid plans of every generator and hand-written ones,
and their random mutations (bytes flipped, inserted, deleted, duplicated spans), truncations
at every kind of position, deep nesting, huge and tiny numbers, long numbers and strings,
invalid UTF-8 and escapes. Every case runs through a driver executable built with
``-fsanitize=address,undefined`` (when the compiler supports it; plain otherwise), which
copies each text into a heap block of exactly its length + 1, so a read past the text aborts
the run. A case fails if the driver crashes, hangs (``timeout``), reports a sanitizer error,
or disagrees with :meth:`cpmodel.footsteps.FootstepPlan.from_json` (accept/reject, and the
record table bit for bit when both accept).

CI runs a representative part (``tests/test_footsteps_c.py``); the larger sweep::

    python -m tests.fuzz.footsteps --cases 20000 --seed 1
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cpmodel import footsteps as fs
from cpmodel.errors import InvalidPlanError
from fmu.footsteps_codegen import write_footsteps_sources

__all__ = ["DriverResult", "build_driver", "fuzz_cases", "main", "python_result", "run_driver",
           "seed_plans"]  # fmt: skip

_DRIVER = Path(__file__).with_name("footsteps_driver.c")
_SAN = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]


def _cc() -> str | None:
    return shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")


def build_driver(directory: Path, *, sanitize: bool = True) -> tuple[Path, bool]:
    """Compile the driver with the parser into ``directory``; returns (executable, whether
    it carries the sanitizers)."""
    cc = _cc()
    if cc is None:
        raise RuntimeError("no C compiler")
    write_footsteps_sources(directory)
    exe = directory / "footsteps_driver"
    base = [cc, "-O1", "-g", "-std=c99", "-Wall", "-Wextra", "-I", str(directory),
            str(_DRIVER), str(directory / "cpw_footsteps.c"), "-o", str(exe), "-lm"]  # fmt: skip
    if sanitize:
        proc = subprocess.run(base[:1] + _SAN + base[1:], capture_output=True, text=True,
                              check=False)  # fmt: skip
        if proc.returncode == 0:
            return exe, True
    proc = subprocess.run(base, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr)
    return exe, False


@dataclass(frozen=True)
class DriverResult:
    """One case as the C parser saw it: ``records`` (accepted) or ``error``."""

    records: np.ndarray | None
    error: str | None


def run_driver(
    exe: Path, cases: list[bytes], timeout: float = 120.0, *, env: dict[str, str] | None = None,
    locale: bool = False,
) -> list[DriverResult]:
    """Run all ``cases`` through the driver (one process); ``locale``: under the locale of
    ``env`` (the first result's ``error`` is then ``"decimal_point <text>"``).

    Raises
    ------
    RuntimeError
        The driver crashed, hung or a sanitizer reported (with its stderr).
    """
    data = b"".join(struct.pack("<I", len(c)) + c for c in cases)
    env = {**os.environ, **(env or {}), "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=1",
           "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1"}  # fmt: skip
    try:
        proc = subprocess.run([str(exe), *(["--locale"] if locale else [])], input=data,
                              capture_output=True, timeout=timeout, env=env, check=False)
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"the driver hung (> {timeout} s)") from None
    lines = proc.stdout.decode("utf-8", "replace").splitlines()
    if proc.returncode != 0 or len(lines) != len(cases) + locale or proc.stderr:
        last = len(lines)
        raise RuntimeError(f"driver exit {proc.returncode} after {last} of {len(cases)} "
                           f"cases (case {last}: {cases[min(last, len(cases) - 1)][:200]!r}); "
                           f"stderr: {proc.stderr.decode('utf-8', 'replace')[-3000:]}")
    out = []
    for line in lines:
        if line.startswith("decimal_point "):
            out.append(DriverResult(None, line))
        elif line.startswith("ok "):
            parts = line.split()
            rows = int(parts[1])
            # %a under a comma locale prints 0x1,8p+0
            vals = np.array([float.fromhex(v.replace(",", ".")) for v in parts[2:]])
            vals = vals.reshape(rows, 10)
            out.append(DriverResult(vals, None))
        else:
            out.append(DriverResult(None, line.removeprefix("error ")))
    return out


def python_result(case: bytes) -> np.ndarray | None:
    """The Python parser's table of ``case`` (the text up to its first NUL, as C sees it),
    or None if it rejects it."""
    text = case.split(b"\0", 1)[0]
    try:
        return fs.FootstepPlan.from_json(text.decode("utf-8")).records()
    except (InvalidPlanError, UnicodeDecodeError):
        return None


def seed_plans() -> list[str]:
    """Valid plans: the generators and hand-written JSON (whitespace, escapes, exponents)."""
    plans = [fs.straight(), fs.straight(3, -0.1, first_swing="left"), fs.straight(0),
             fs.arc(1.0, 6), fs.arc(0.6, 5, turn="right", step_time=0.7),
             fs.turn_in_place(1.2), fs.turn_in_place(-0.7, 0.2, swing_height=0.03),
             fs.side_steps(2, 0.1), fs.side_steps(1, 0.05, "right"), fs.backward(3, 0.08)]
    texts = [p.to_json() for p in plans] + [plans[3].to_json(indent=2)]
    texts += [
        '{"steps": []}',
        ' \t\r\n{ "steps" : [ ] , "final_ds_time" : 1E0 } \n',
        '{"initial_ds_time": 0.5, "final_ds_time": 2, "start": {"right": [0, -0.1, -0.0], '
        '"left": [-0.0, 0.1, 0]}, "steps": [{"side": "left", "x": 1e-1, "y": 0.1, '
        '"yaw": 0.0, "ds_time": 0.25, "step_time": 0.9, "swing_height": 0}, {"side": '
        '"right", "x": 2.5E-1, "y": -1.0e-1, "yaw": -0.0, "ds_time": 0}]}',
        '{"st\\u0065ps": [{"\\u0073ide": "\\u0072ight", "x": 0.1, "y": -0.1, "yaw": 1e-320},'
        ' {"side": "l\\u0065ft", "x": 0.2000000000000000111, "y": 0.1, "yaw": 5e-324}]}',
        '{"steps": [{"yaw": 0.3, "y": 0.1, "x": 0.12345678901234567890123, "side": "left"}]}',
    ]
    return texts


_TOKENS = [b"{", b"}", b"[", b"]", b",", b":", b'"', b"\\", b"\\u", b"\\ud800", b"-", b"0",
           b"1e400", b"-1e400", b"1e-400", b"NaN", b"Infinity", b"-Infinity", b"true", b"null",
           b" ", b"\x00", b"\xff", b"\xc3\xa9", b"\xed\xa0\x80", b"\xf4\x90\x80\x80", b".",
           b"e", b"E+", b'"side"', b'"left"', b'"right"', b'"x"', b'"steps"', b'"start"',
           b"9" * 80, b"0." + b"3" * 70, b"1" * 400, b"\t", b"\x1f"]  # fmt: skip


def _mutate(rng: np.random.Generator, text: bytes) -> bytes:
    b = bytearray(text)
    for _ in range(int(rng.integers(1, 4))):
        op = int(rng.integers(0, 6))
        pos = int(rng.integers(0, len(b) + 1))
        if op == 0 and b:  # flip a byte
            b[min(pos, len(b) - 1)] = int(rng.integers(0, 256))
        elif op == 1:  # insert a token
            b[pos:pos] = _TOKENS[int(rng.integers(0, len(_TOKENS)))]
        elif op == 2 and b:  # delete a span
            b[pos : pos + int(rng.integers(1, 8))] = b""
        elif op == 3 and b:  # duplicate a span
            end = min(len(b), pos + int(rng.integers(1, 40)))
            b[pos:pos] = b[pos:end]
        elif op == 4:  # truncate
            del b[pos:]
        else:  # replace a digit run's neighbour by an exponent
            b[pos:pos] = b"e" + str(int(rng.integers(-400, 400))).encode()
    return bytes(b)


def _number_text(rng: np.random.Generator) -> str:
    """A JSON number in one of many spellings (in and out of the format's ranges)."""
    kind = int(rng.integers(0, 8))
    x = float(rng.normal() * 10.0 ** int(rng.integers(-3, 6)))
    if kind == 0:
        return repr(x)
    if kind == 1:
        return f"{x:.17e}"
    if kind == 2:
        return f"{x:.25E}".replace("E", "e+") if x > 0 else f"{x:.3e}"
    if kind == 3:
        return str(int(rng.integers(-100, 100)))
    if kind == 4:
        return rng.choice(["-0.0", "0", "-0", "0e0", "5e-324", "1e-400", "2.2250738585072011e-308",
                           "60", "60.000000000000001", "1e4", "10000.000000000002", "1000",
                           "-1000.0000000000001", "0.1e1", "1E+2"])
    if kind == 5:
        return "0." + "".join(str(int(d)) for d in rng.integers(0, 10, int(rng.integers(1, 63))))
    if kind == 6:
        return repr(float(rng.uniform(-1.0, 1.0)))
    return repr(float(rng.uniform(0.0, 3.0)))


def _structured(rng: np.random.Generator, text: str) -> bytes:
    """A valid JSON document near a valid plan: values respelled or changed, keys dropped
    or added, sides swapped, random whitespace."""
    data = json.loads(text)
    steps = data.get("steps", [])
    for _ in range(int(rng.integers(1, 4))):
        op = int(rng.integers(0, 6))
        if op <= 1 and steps:  # change a number of a step
            s = steps[int(rng.integers(0, len(steps)))]
            key = str(rng.choice(["x", "y", "yaw", "step_time", "swing_height", "ds_time"]))
            s[key] = _Raw(_number_text(rng))
        elif op == 2 and steps:  # drop a key
            s = steps[int(rng.integers(0, len(steps)))]
            if s:
                s.pop(str(rng.choice(list(s))))
        elif op == 3 and steps:  # swap a side
            s = steps[int(rng.integers(0, len(steps)))]
            s["side"] = "left" if s.get("side") == "right" else "right"
        elif op == 4:
            key = str(rng.choice(["initial_ds_time", "final_ds_time"]))
            data[key] = _Raw(_number_text(rng))
        else:
            data["start"] = {"left": [_Raw(_number_text(rng)) for _ in range(3)],
                             "right": [_Raw(_number_text(rng)) for _ in range(3)]}
    sep = [" ", "", "\n  ", "\t"][int(rng.integers(0, 4))]
    return _dumps(data, sep).encode()


class _Raw(str):
    """A number token written as is."""


def _dumps(v: object, sep: str) -> str:
    if isinstance(v, _Raw):
        return str(v)
    if isinstance(v, dict):
        return "{" + ("," + sep).join(f"{json.dumps(k)}{sep}:{sep}{_dumps(x, sep)}"
                                      for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + sep + ("," + sep).join(_dumps(x, sep) for x in v) + sep + "]"
    return json.dumps(v)


def fuzz_cases(n: int, seed: int = 0) -> list[bytes]:
    """``n`` cases (the seeds, their truncations and mutations, and structural extremes)."""
    rng = np.random.default_rng(seed)
    seeds = [t.encode() for t in seed_plans()]
    cases: list[bytes] = list(seeds)
    cases += [b"", b"{", b"[" * 100000, b'{"steps":' + b"[" * 5000 + b"]" * 5000 + b"}",
              b'{"steps": [' + b'{"side": "left", "x": 0, "y": 0.1, "yaw": 0}, ' * 2 + b"]}",
              b'{"steps": [], "x": "' + b"a" * 100000 + b'"}',
              b'{"' + b"k" * 5000 + b'": 1}', b'{"steps": [], "initial_ds_time": '
              + b"1" * 65 + b"}", b'{"steps": [], "initial_ds_time": ' + b"1" * 64 + b"}",
              b'\xef\xbb\xbf{"steps": []}', b'{"steps": []}\x00trailing',
              b'{"steps": [], "steps": []}']  # fmt: skip
    for s in seeds[:4]:  # every truncation of a few seeds
        cases += [s[:k] for k in range(len(s))]
    texts = seed_plans()
    while len(cases) < n:
        k = int(rng.integers(0, len(seeds)))
        if rng.random() < 0.5:
            cases.append(_mutate(rng, seeds[k]))
        else:
            cases.append(_structured(rng, texts[k]))
    return cases[:n] if n >= len(seeds) else cases


def check_cases(exe: Path, cases: list[bytes], timeout: float = 600.0) -> list[str]:
    """Run the cases; the list of disagreements (empty: C and Python agree on all)."""
    results = run_driver(exe, cases, timeout)
    problems = []
    for case, res in zip(cases, results, strict=True):
        ref = python_result(case)
        if (ref is None) != (res.records is None):
            problems.append(f"{case[:120]!r}: Python {'rejects' if ref is None else 'accepts'}"
                            f", C {res.error or 'accepts'}")
        elif ref is not None and not np.array_equal(ref.view(np.int64),
                                                    res.records.view(np.int64)):  # type: ignore[union-attr]
            problems.append(f"{case[:120]!r}: the tables differ")
    return problems


def main(argv: list[str] | None = None) -> int:
    """``python -m tests.fuzz.footsteps [--cases N] [--seed S]``: exit 1 on a problem."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0])
    ap.add_argument("--cases", type=int, default=20000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=1800.0)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        exe, sanitized = build_driver(Path(tmp))
        cases = fuzz_cases(args.cases, args.seed)
        problems = check_cases(exe, cases, args.timeout)
    print(f"{len(cases)} cases, sanitizers {'on' if sanitized else 'off'}: "
          f"{len(problems)} problems")
    for p in problems[:50]:
        print("  " + p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
