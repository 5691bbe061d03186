"""Measurement noise and computation delay through the FMUs (the master's perturbed
connections, :meth:`fmu.master.CoSimulation.perturb`, applied by :func:`fmu.cosim.run_cosim`).

Checked against independent computations:

1. The in-process perturbed loop (:func:`cpmodel.perturbed.simulate_cp_perturbed`, one
   CasADi-generated loop with the noise input and the FIFO in its state) and the FMU
   co-simulation (controller FMU + ``LipPlant`` FMU, the noise added and the commands delayed
   by the master) give the same trajectories: measured bit for bit on the native FMUs and to
   2.2e-16 m on the pythonfmu ones (the equivalence bound of tests/test_cosim_equivalence.py).
2. The master's Python and compiled loops apply a perturbation alike (bit for bit), and a
   delay of d steps shifts the plant's recorded input by exactly d rows of the controller's
   output, with the given initial value before.
3. The campaigns: a noisy, delayed campaign on the native backend gives the rows of the same
   campaign in-process; the preview controller and the biped now take noise and delay too.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import default_gait
from cpmodel.perturbed import PlantPerturbation, simulate_cp_perturbed
from cpmodel.plant import LipPlantParameters
from fmu.cosim import build_system, run_cosim
from verification.campaign import parse_spec
from verification.campaign.tasks import run_sample

pytestmark = pytest.mark.fmu

#: FMU vs in-process (tests/test_cosim_equivalence.py EQUIV_TOL, the pythonfmu FMUs): both
#: evaluate the same generated Functions in float64. Measured: 0.0 on the native FMUs.
EQUIV_TOL = 2e-15
_COLUMNS = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "zmp_cmd_x", "zmp_cmd_y",
            "cp_x", "cp_y", "cp_ref_x", "cp_ref_y", "cp_des_x", "cp_des_y")
_CASES = {
    "noise+delay3+lag+bias": (LipPlantParameters(zmp_lag=0.02, com_bias=(0.01, -0.005)),
                              PlantPerturbation(com_noise_std=0.002, com_vel_noise_std=0.01,
                                                noise_seed=5, control_delay=3)),
    "delay2": (LipPlantParameters(), PlantPerturbation(control_delay=2)),
    "noise": (LipPlantParameters(zmp_lag=0.01), PlantPerturbation(com_noise_std=0.001,
                                                                  noise_seed=1)),
}  # fmt: skip


def _max_diff(a, b) -> float:  # type: ignore[no-untyped-def]
    return max(float(np.max(np.abs(np.asarray(a[c]) - np.asarray(b[c])))) for c in _COLUMNS)


@pytest.mark.parametrize("backend", ["native", "pythonfmu"])
@pytest.mark.parametrize("mode", [ControlMode.CPT, ControlMode.CPS], ids=["cpt", "cps"])
@pytest.mark.parametrize("case", list(_CASES))
def test_perturbed_fmus_equal_in_process(fmu_dir: Path, native_fmu_dir: Path, backend: str,
                                         mode: ControlMode, case: str) -> None:  # fmt: skip
    plan = default_gait()
    plant, pert = _CASES[case]
    plant = LipPlantParameters(**{**plant.__dict__, "com_height": plan.params.com_height})
    a = simulate_cp_perturbed(plan, mode, plant=plant, perturbation=pert)
    where = native_fmu_dir if backend == "native" else fmu_dir
    b = run_cosim(mode.name.lower(), where, plan=plan, plant=plant, perturbation=pert)
    assert len(a.time) == len(b.time)
    err = _max_diff(a, b)
    assert err <= (0.0 if backend == "native" else EQUIV_TOL), err
    np.testing.assert_array_equal(a["step_index"], b["step_index"])
    # the perturbation matters: the unperturbed FMU run is another trajectory
    c = run_cosim(mode.name.lower(), where, plan=plan, plant=plant)
    assert _max_diff(a, c) > 1e-5


def _system(native_fmu_dir: Path, delay: int, offset: np.ndarray | None, initial):  # type: ignore[no-untyped-def]
    plan = default_gait()
    sim = build_system("cpt", native_fmu_dir, plan=plan, plant=LipPlantParameters())
    sim.record([("cmd_in", "plant", "zmp_cmd_x"), ("com_in", "controller", "com_x")])
    if delay:
        sim.perturb("plant", "zmp_cmd_x", delay=delay, initial=initial)
    if offset is not None:
        sim.perturb("controller", "com_x", offset=offset)
    return sim


@pytest.mark.parametrize("loop", ["python", "compiled"])
def test_delay_and_offset_semantics(native_fmu_dir: Path, loop: str) -> None:
    """The plant's zmp_cmd_x is the controller's output d rows earlier (the given initial
    value in the first d rows); the controller's com_x input is the plant's output plus the
    offset of the row."""
    n = 1001
    offset = np.linspace(-1e-3, 1e-3, n)
    sim = _system(native_fmu_dir, 4, offset, 0.125)
    try:
        r = sim.run(1.0, loop=loop).columns
    finally:
        sim.close()
    np.testing.assert_array_equal(r["cmd_in"][:4], 0.125)
    np.testing.assert_array_equal(r["cmd_in"][4:], r["zmp_cmd_x"][:-4])
    np.testing.assert_array_equal(r["com_in"], r["com_x"] + offset)


def test_python_and_compiled_loops_perturb_alike(native_fmu_dir: Path) -> None:
    n = 1001
    offset = np.random.default_rng(3).normal(0.0, 1e-3, n)
    runs = []
    for loop in ("python", "compiled"):
        sim = _system(native_fmu_dir, 2, offset, ("plant", "zmp_x"))
        try:
            runs.append(sim.run(1.0, loop=loop).columns)
        finally:
            sim.close()
    for name, col in runs[0].items():
        np.testing.assert_array_equal(col, runs[1][name], err_msg=name)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"input": "push_force_x", "delay": 1}, "a connected input"),
        ({"input": "zmp_cmd_x", "delay": -1}, "delay.*in \\[0, 100000\\]"),
        ({"input": "zmp_cmd_x", "delay": 1.5}, "delay.*integer"),
        ({"input": "zmp_cmd_x", "initial": float("nan"), "delay": 1}, "initial.*finite"),
        ({"input": "zmp_cmd_x", "offset": [np.nan]}, "offset.*finite"),
        ({"input": "nope", "delay": 1}, "nope"),
    ],
    ids=["unconnected", "negative_delay", "fractional_delay", "nan_initial", "nan_offset",
         "unknown"],
)
def test_bad_perturbation_is_named(native_fmu_dir: Path, kw: dict, match: str) -> None:
    sim = build_system("cpt", native_fmu_dir, plan=default_gait(), plant=LipPlantParameters())
    try:
        with pytest.raises(InvalidParameterError, match=match):
            sim.perturb("plant", **kw)
    finally:
        sim.close()


def test_short_offset_is_refused_before_running(native_fmu_dir: Path) -> None:
    sim = _system(native_fmu_dir, 0, np.zeros(10), None)
    try:
        with pytest.raises(InvalidParameterError, match="at least 1001"):
            sim.run(1.0)
    finally:
        sim.close()


_NOISY = {"controller": "cpt", "plant": "lip", "samples": 3, "seed": 11, "extra_time": 0.5,
          "vary": {"zmp_lag": {"uniform": [0.0, 0.06]}, "control_delay": {"choice": [0, 2, 4]}},
          "fixed": {"com_noise_std": 0.001, "com_vel_noise_std": 0.005}}  # fmt: skip


def test_noisy_campaign_rows_equal_across_backends(native_fmu_dir: Path) -> None:
    """The same noisy, delayed samples in-process and through the native FMUs give the same
    outcome (every column but wall_time)."""
    rows = {}
    for backend in ("inprocess", "native"):
        spec = parse_spec({**_NOISY, "backend": backend})
        rows[backend] = [run_sample(spec, i, native_fmu_dir) for i in range(spec.n_samples)]
    for a, b in zip(rows["inprocess"], rows["native"], strict=True):
        assert a["error"] == b["error"] == ""
        assert set(a) == set(b)
        for key in set(a) - {"wall_time"}:
            same = a[key] == b[key] or (a[key] != a[key] and b[key] != b[key])  # NaN == NaN
            assert same, (key, a[key], b[key])
    assert {r["control_delay"] for r in rows["native"]} != {0}  # delays were drawn


@pytest.mark.parametrize("controller", ["preview", "cps"])
def test_preview_and_biped_take_noise_and_delay(native_fmu_dir: Path, controller: str) -> None:
    """Noise and delay on the systems without an in-process perturbed loop: the preview
    controller on the LIP, and the biped (native), run and differ from the nominal walk."""
    plan = default_gait()
    pert = PlantPerturbation(com_noise_std=0.0005, com_vel_noise_std=0.002, noise_seed=2,
                             control_delay=2)
    if controller == "preview":
        plant, name = LipPlantParameters(com_height=plan.params.com_height), "lip"
    else:
        from cpmodel.biped import BipedParameters

        plant, name = BipedParameters.for_plan(plan), "biped"
    a = run_cosim(controller, native_fmu_dir, plan=plan, plant=plant, plant_name=name,
                  perturbation=pert)  # fmt: skip
    b = run_cosim(controller, native_fmu_dir, plan=plan, plant=plant, plant_name=name)
    assert np.all(np.isfinite(a["cp_x"]))
    assert 1e-5 < float(np.max(np.abs(a["cp_x"] - b["cp_x"]))) < 0.05
    if name == "biped":
        assert not a.meta["fallen"]


def test_report_command_reruns_a_noisy_sample_through_the_fmus(fmu_dir: Path,
                                                               tmp_path: Path) -> None:
    """The report's `cpwalk cosim` line of a noisy, delayed, pushed in-process sample re-runs
    it through the (pythonfmu) FMUs: the same max CP error and final COM error (to the
    FMU-vs-in-process bound)."""
    import json
    import shlex

    from verification.campaign.report import _rerun
    from verification.campaign.sampling import sample_values
    from verification.cli import main

    spec = parse_spec({**_NOISY, "backend": "inprocess", "vary": {
        **_NOISY["vary"], "push_fx": {"uniform": [10.0, 40.0]}}, "fixed": {
        **_NOISY["fixed"], "push_t0": 2.0, "push_duration": 0.1}})  # fmt: skip
    i = 1
    row = run_sample(spec, i)
    line = _rerun(spec, sample_values(spec, i), i)
    assert line.startswith("`cpwalk cosim ")
    argv = shlex.split(line[1:line.index("`", 1)])[1:]
    for flag in ("--control-delay", "--com-noise", "--noise-seed", "--extra-time", "--push"):
        assert flag in argv, flag
    out = tmp_path / "rerun"
    assert main([*argv, "--fmu-dir", str(fmu_dir), "--out", str(out), "--quiet"]) == 0
    (m,) = json.loads((out / "metrics.json").read_text()).values()
    assert abs(m["max_cp_error"] - row["max_cp_error"]) <= 1e-12
    assert abs(m["final_com_error"] - row["final_com_error"]) <= 1e-12
