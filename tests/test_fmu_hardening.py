"""FMU hardening (issue 13): the FMI 2.0 state machine, doStep time and step checks, safe FMU
state (de)serialization and instantiation checks, on every FMU ``cpwalk build --native``
writes (pythonfmu: CapturePointController, PreviewController, LipPlant, BipedPlant; native:
CapturePointController, PreviewController, LipPlant, BipedPlant).

The cases are those of the fuzz suite (:mod:`tests.fuzz.runner`, representative subset);
each group of cases runs in its own worker process, relaunched after a crash or hang (30 s per
case), so a segfault is a failure naming its call sequence, not a dead test session. The full
sweep (every parameter, every bad value and blob, long runs with flat memory) is
``python -m tests.fuzz --all``.

The subset includes the huge values that made initialization hang before the parameter
table had bounded ranges (``n_steps = 2147483647``, ``1e300`` for the first Real parameters):
they are refused at ``fmi2ExitInitializationMode`` now.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("fmpy")

from tests.fuzz.runner import FMU_FILES, cases_for, run_cases
from tests.fuzz.worker import Inst, run_case

pytestmark = [pytest.mark.fmu, pytest.mark.slow]

def _subset(folder: Path, fmu: str) -> list[dict]:
    return cases_for(folder / fmu, full=False)


@pytest.mark.parametrize("fmu", FMU_FILES)
def test_fuzz_subset_never_crashes_hangs_or_is_fatal(fmu_build_dir: Path, fmu: str) -> None:
    cases = _subset(fmu_build_dir, fmu)
    assert len(cases) >= 30  # parameters, inputs, call order, steps, blobs, instances
    failures = run_cases(cases, timeout=30.0)
    assert not failures, "\n".join(f"{f['name']}: {f['detail']}\n  {json.dumps(f['ops'])}"
                                   for f in failures)  # fmt: skip


@pytest.mark.parametrize("fmu", ["CapturePointController.fmu", "native/LipPlant.fmu"])
def test_the_fuzz_checks_can_fail(fmu_build_dir: Path, fmu: str) -> None:
    """A wrong expectation is reported (the checks are not vacuous)."""
    f = str(fmu_build_dir / fmu)
    ok, detail = run_case({"fmu": f, "ops": [
        {"op": "inst"}, {"op": "init"},
        {"op": "step", "t": 0.0, "h": -1.0, "expect": "ok"}]})  # fmt: skip
    assert not ok and "expected OK" in detail
    ok, detail = run_case({"fmu": f, "ops": [
        {"op": "inst"}, {"op": "init"}, {"op": "step", "t": 0.0, "expect": "error"}]})
    assert not ok and "expected fmi2Error" in detail


@pytest.mark.parametrize("fmu", FMU_FILES)
def test_malformed_blob_then_free_instance(fmu_build_dir: Path, fmu: str) -> None:
    """The issue's repro (pythonfmu 0.7.0 segfaulted in fmi2FreeInstance): instantiate,
    initialize, one step, deSerializeFMUstate(b"") -> fmi2Error naming the call, then the
    instance still steps and is freed (in a subprocess: a crash is a failure, not an abort)."""
    ops = [{"op": "inst"}, {"op": "init"}, {"op": "step", "t": 0.0},
           {"op": "getstate"},
           {"op": "serialize"}, {"op": "mangle", "how": "empty"},
           {"op": "deserialize", "expect": "error"}, {"op": "step", "expect": "ok"},
           {"op": "free"}]  # fmt: skip
    case = {"name": f"{fmu}: empty blob", "fmu": str(fmu_build_dir / fmu), "ops": ops}
    assert run_cases([case], timeout=30.0) == []


@pytest.mark.parametrize("fmu", FMU_FILES)
def test_refusals_name_the_call_and_the_state(fmu_build_dir: Path, fmu: str) -> None:
    inst = Inst(str(fmu_build_dir / fmu), "names")
    s = inst.slave
    inst.call("exit", s.exitInitializationMode, expect="error")
    assert "fmi2ExitInitializationMode is not allowed in state Instantiated" in inst.log[-1][1]
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    inst.call("doStep", lambda: s.doStep(0.0, float("nan")), expect="error")
    assert "communicationStepSize must be finite and > 0 s, got nan" in inst.log[-1][1]
    inst.call("doStep", lambda: s.doStep(1.0, 0.001), expect="error")
    assert "currentCommunicationPoint = 1 s but the FMU is at t = 0 s" in inst.log[-1][1]
    s.terminate()
    inst.call("doStep", lambda: s.doStep(0.0, 0.001), expect="error")
    assert "fmi2DoStep is not allowed in state Terminated" in inst.log[-1][1]
    s.fmi2FreeInstance(s.component)


@pytest.mark.parametrize(("fmu", "message"), [
    ("BipedPlant.fmu", "must be <= 1.0 s (the plant's maximum step)"),
    ("native/BipedPlant.fmu", "must be <= 1 s (the model's maximum step)"),
])  # fmt: skip
def test_biped_refuses_a_huge_step_at_once(fmu_build_dir: Path, fmu: str, message: str) -> None:
    inst = Inst(str(fmu_build_dir / fmu), "big")
    s = inst.slave
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    for h in (1e6, 1e300, 1.001):
        inst.call("doStep", lambda h=h: s.doStep(0.0, h), expect="error")
        assert message in inst.log[-1][1]
    inst.call("doStep", lambda: s.doStep(0.0, 1.0), expect="ok")  # the maximum is allowed
    s.fmi2FreeInstance(s.component)
