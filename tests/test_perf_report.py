"""The bench-perf report's issue-10 lines from given rows (no measurement): the worst call and
a verdict per case against the 10 µs bound."""

from __future__ import annotations

import json
from pathlib import Path

from verification import perf


def _rows() -> list[perf.PerfRow]:
    step = perf._FMU_STEP
    return [
        perf.PerfRow(step, "CPT + LipPlant, benchmark walk: median call", 0.41),
        perf.PerfRow(step, "CPT + LipPlant, benchmark walk: worst call", 9.37,
                     note="at t = 4.800 s"),
        perf.PerfRow(step, "CPT + LipPlant, step_adjustment 2, 150 N push: median call", 2.4),
        perf.PerfRow(step, "CPT + LipPlant, step_adjustment 2, 150 N push: worst call", 16.89,
                     note="at t = 0.800 s"),
        perf.PerfRow(step, "CPT + BipedPlant, benchmark walk: worst call", 10.0,
                     note="at t = 4.800 s"),
        perf.PerfRow(perf._NATIVE, "benchmark walk, CPT: worst period", 9.54,
                     note="at t = 4.800 s (a phase change)"),
    ]


def test_report_gives_the_worst_call_and_a_verdict_per_case(tmp_path: Path) -> None:
    rows = _rows()
    perf._write(tmp_path, rows)
    text = (tmp_path / "perf.md").read_text()
    assert ("- the same, the FMU's own fmi2DoStep in the compiled master: worst call 16.9 µs "
            "(CPT + LipPlant, step_adjustment 2, 150 N push, at t = 0.800 s); median calls: "
            "0.41, 2.40 µs") in text  # fmt: skip
    assert ("  - per case: CPT + LipPlant, benchmark walk 9.4 µs (met); CPT + LipPlant, "
            "step_adjustment 2, 150 N push 16.9 µs (not met); CPT + BipedPlant, benchmark walk "
            "10.0 µs (met)") in text  # fmt: skip
    assert "- native controller <= 10 µs per fmi2DoStep (issue 10): worst period of " \
           "cp_controller 9.5 µs (benchmark walk, CPT, at t = 4.800 s (a phase change))" in text
    assert json.loads((tmp_path / "perf.json").read_text())[1]["us_per_call"] == 9.37
