"""The C footstep parser (fmu/native/cpw_footsteps.c) against the Python one: the same
record table bit for bit, the same plans refused, no crash/hang/out-of-bounds read under
fuzzing (AddressSanitizer + UBSan where the compiler has them), any locale."""

from __future__ import annotations

import ctypes
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from cpmodel import footsteps as fs
from cpmodel.cp_system import PARAMETER_NAMES, build_straight_plan_phase
from cpmodel.errors import InvalidPlanError
from cpmodel.parameters import default_values
from fmu.footsteps_codegen import limits_header, write_footsteps_sources
from tests.fuzz import footsteps as fuzz
from tests.test_footsteps import BAD_JSON, GENERATED, STRAIGHT_CASES

pytestmark = pytest.mark.skipif(fuzz._cc() is None, reason="needs a C compiler")


class _Defaults(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in ("step_width", "step_time",
                "swing_height", "initial_ds_time", "final_ds_time")]  # fmt: skip


class CParser:
    """ctypes binding of ``cpw_footsteps_parse``."""

    def __init__(self, lib: Path) -> None:
        self.lib = ctypes.CDLL(str(lib))
        f = self.lib.cpw_footsteps_parse
        f.restype = ctypes.c_int
        f.argtypes = [ctypes.c_char_p, ctypes.POINTER(_Defaults),
                      ctypes.POINTER(ctypes.c_double), ctypes.c_int,
                      ctypes.POINTER(ctypes.c_int), ctypes.c_char_p, ctypes.c_size_t]  # fmt: skip
        self.f = f

    def parse(
        self, text: str | bytes, d: fs.PlanDefaults | None = None, *, err_len: int = 512
    ) -> tuple[np.ndarray | None, str]:
        d = d or fs.PlanDefaults()
        raw = text.encode() if isinstance(text, str) else text
        cd = _Defaults(d.step_width, d.step_time, d.swing_height, d.initial_ds_time,
                       d.final_ds_time)  # fmt: skip
        n = ctypes.c_int(-1)
        err = ctypes.create_string_buffer(max(err_len, 1))
        if self.f(raw, ctypes.byref(cd), None, 0, ctypes.byref(n), err, err_len):
            return None, err.value.decode()
        rec = np.full((n.value, 10), np.nan)
        ptr = rec.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        rows = ctypes.c_int(-1)
        assert self.f(raw, ctypes.byref(cd), ptr, n.value, ctypes.byref(rows), err,
                      err_len) == 0  # fmt: skip
        assert rows.value == n.value
        return rec, ""


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cpw_footsteps")


@pytest.fixture(scope="module")
def parser(build_dir: Path) -> CParser:
    write_footsteps_sources(build_dir)
    lib = build_dir / "libcpw_footsteps.so"
    # the flags of the native FMUs (fmu/native_build.py), warnings as errors
    cmd = [fuzz._cc(), "-O2", "-std=c99", "-ffp-contract=off", "-fPIC", "-shared", "-Wall",
           "-Wextra", "-Werror", "-pedantic", "-I", str(build_dir), "-o", str(lib),
           str(build_dir / "cpw_footsteps.c"), "-lm"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True)
    return CParser(lib)


@pytest.fixture(scope="module")
def driver(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, bool]:
    return fuzz.build_driver(tmp_path_factory.mktemp("cpw_footsteps_driver"))


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float).view(np.int64)


# ------------------------------------------------------------------------- same tables
OTHER_DEFAULTS = fs.PlanDefaults(step_width=0.27, step_time=0.63, swing_height=0.071,
                                 initial_ds_time=0.45, final_ds_time=1.7)  # fmt: skip


@pytest.mark.parametrize("name", list(GENERATED), ids=list(GENERATED))
@pytest.mark.parametrize("indent", [None, 3])
def test_generated_plans_give_the_same_table(parser: CParser, name: str,
                                             indent: int | None) -> None:  # fmt: skip
    text = GENERATED[name].to_json(indent)
    for d in (fs.PlanDefaults(), OTHER_DEFAULTS):
        rec, err = parser.parse(text, d)
        assert err == ""
        np.testing.assert_array_equal(_bits(rec), _bits(GENERATED[name].records(d)))


@pytest.mark.parametrize("text", fuzz.seed_plans())
def test_hand_written_plans_give_the_same_table(parser: CParser, text: str) -> None:
    for d in (fs.PlanDefaults(), OTHER_DEFAULTS):  # defaults fill what the text leaves out
        rec, err = parser.parse(text, d)
        assert err == ""
        np.testing.assert_array_equal(_bits(rec),
                                      _bits(fs.FootstepPlan.from_json(text).records(d)))


@pytest.mark.parametrize("case", list(STRAIGHT_CASES), ids=list(STRAIGHT_CASES))
def test_c_table_of_the_straight_plan_is_the_plan_source(parser: CParser, case: str) -> None:
    values = {**default_values("CapturePointController"), **STRAIGHT_CASES[case]}
    p = np.array([float(values[n]) for n in PARAMETER_NAMES])
    plan = fs.straight(values["n_steps"], values["step_length"], values["step_width"],
                       "left" if values["first_swing"] else "right",
                       step_time=values["step_time"], swing_height=values["swing_height"],
                       initial_ds_time=values["initial_ds_time"],
                       final_ds_time=values["final_ds_time"])  # fmt: skip
    # the double-support rows carry the swing_height parameter: the defaults of the FMU
    rec, err = parser.parse(plan.to_json(), fs.PlanDefaults.from_parameters(values))
    assert err == ""
    source = build_straight_plan_phase()
    ref = np.array([np.array(source(float(j), p)).ravel() for j in range(len(rec))])
    np.testing.assert_array_equal(_bits(rec), _bits(ref))


def test_number_conversion_is_pythons_float(parser: CParser) -> None:
    rng = np.random.default_rng(7)
    tokens = []
    for _ in range(400):
        x = float(rng.uniform(-1.0, 1.0) * 10.0 ** int(rng.integers(-320, 4)))
        tokens += [repr(x), f"{x:.17e}", f"{x:.20g}", f"{x:.3E}"]
    digits = ["".join(str(int(d)) for d in rng.integers(0, 10, int(rng.integers(1, 40))))
              for _ in range(400)]  # fmt: skip
    tokens += [f"0.{s}" for s in digits] + [f"-1{s[:3]}.{s}e-{len(s)}" for s in digits]
    # halfway cases (round to nearest even: 1 + 2^-53 -> 1, 1 + 3 2^-53 -> 1 + 2^-51), the
    # subnormal edge, underflow, signed zeros
    tokens += ["1.00000000000000011102230246251565404236316680908203125",
               "1.00000000000000033306690738754696212708950042724609375",
               "9007.199254740993", "2.2250738585072011e-308", "4.9406564584124654e-324",
               "2.4703282292062327e-324", "2.4703282292062328e-324", "1e-400", "-0", "-0.0",
               "0.30000000000000004", "9999.999999999999", "-10000"]  # fmt: skip
    steps, side = [], "right"
    for t in tokens:
        steps.append(f'{{"side": "{side}", "x": {t}, "y": 0, "yaw": 0}}')
        side = "left" if side == "right" else "right"
    text = '{"steps": [' + ", ".join(steps) + "]}"
    rec, err = parser.parse(text)
    assert err == ""
    x = np.array([float(t) for t in tokens])
    got = np.where(rec[1:-1, 0] == 2.0, rec[1:-1, 2], rec[1:-1, 5])  # the swing foot's x
    np.testing.assert_array_equal(_bits(got), _bits(x))


# ------------------------------------------------------------------------------- refusals
@pytest.mark.parametrize("case", list(BAD_JSON), ids=list(BAD_JSON))
def test_c_refuses_what_python_refuses(parser: CParser, case: str) -> None:
    text, _ = BAD_JSON[case]
    with pytest.raises(InvalidPlanError) as exc:
        fs.FootstepPlan.from_json(text)
    rec, err = parser.parse(text.encode("utf-8"))
    assert rec is None and err
    if exc.value.name.startswith("steps[") and "." in exc.value.name:
        assert f"`{exc.value.name}`" in err  # the same step and key named
    if "must be in" in str(exc.value):
        assert exc.value.allowed in err  # the same allowed range (generated limits)


def test_small_buffers(parser: CParser) -> None:
    rec, err = parser.parse('{"steps": [', err_len=12)
    assert rec is None and len(err) == 11  # truncated, NUL-terminated
    rec, err = parser.parse("{", err_len=0)
    assert rec is None
    raw = fs.straight(3).to_json().encode()
    cd = _Defaults(0.2, 0.8, 0.05, 0.8, 2.0)
    out = (ctypes.c_double * 40)()
    n = ctypes.c_int(-1)
    e = ctypes.create_string_buffer(200)
    assert parser.f(raw, ctypes.byref(cd), out, 4, ctypes.byref(n), e, 200) == 1
    assert b"the plan has 5 phases, more than max_rows = 4" in e.value
    assert parser.f(None, ctypes.byref(cd), out, 4, ctypes.byref(n), e, 200) == 1


def test_limits_header_is_generated_from_the_python_limits() -> None:
    text = limits_header()
    for key, (r, unit) in fs.LIMITS.items():
        assert f'{{"{key}", {r.low!r}, {r.high!r}, {int(r.low_inclusive)}, ' in text
        assert json.dumps(r.text(unit)) in text
    assert f"#define CPW_FS_MAX_STEPS {fs.MAX_STEPS}" in text


# ----------------------------------------------------------------------------------- fuzz
def test_fuzz_subset_agrees_and_never_crashes(driver: tuple[Path, bool]) -> None:
    exe, sanitized = driver
    if shutil.which("gcc") and not sanitized:
        pytest.fail("gcc is present but the sanitizer build failed")
    cases = fuzz.fuzz_cases(1500, seed=0)
    assert fuzz.check_cases(exe, cases) == []


def test_the_fuzz_checks_can_fail(driver: tuple[Path, bool], monkeypatch, tmp_path) -> None:
    exe, _ = driver
    cases = fuzz.fuzz_cases(40, seed=0)
    monkeypatch.setattr(fuzz, "python_result", lambda case: None)  # a parser refusing all
    assert fuzz.check_cases(exe, cases)
    crash = tmp_path / "crash.sh"
    crash.write_text("#!/bin/sh\nkill -SEGV $$\n")
    crash.chmod(0o755)
    with pytest.raises(RuntimeError, match="driver exit"):
        fuzz.run_driver(crash, cases)


def test_a_comma_locale_changes_nothing(driver: tuple[Path, bool], tmp_path: Path) -> None:
    localedef = shutil.which("localedef")
    if localedef is None:
        pytest.skip("no localedef")
    proc = subprocess.run([localedef, "-i", "de_DE", "-f", "UTF-8",
                           str(tmp_path / "de_DE.UTF-8")], capture_output=True, check=False)
    if not (tmp_path / "de_DE.UTF-8").exists():
        pytest.skip(f"cannot build the de_DE locale: {proc.stderr[-200:]!r}")
    exe, _ = driver
    cases = [t.encode() for t in fuzz.seed_plans()]
    env = {"LOCPATH": str(tmp_path), "LC_ALL": "de_DE.UTF-8"}
    results = fuzz.run_driver(exe, cases, env=env, locale=True)
    assert results[0].error == "decimal_point ,"  # strtod would stop at a '.' here
    for case, res in zip(cases, results[1:], strict=True):
        ref = fuzz.python_result(case)
        np.testing.assert_array_equal(_bits(res.records), _bits(ref))
