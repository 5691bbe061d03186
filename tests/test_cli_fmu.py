"""`cpwalk build` and `cpwalk cosim` end to end (the FMU path of the command line)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from cpmodel.cp_control import ControlMode
from cpmodel.gait import default_gait
from cpmodel.simulation import CSV_COLUMNS, simulate_cp
from verification.cli import main
from verification.scenarios import SCENARIOS

pytestmark = pytest.mark.fmu


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli_fmus")
    assert main(["build", "--out", str(out)]) == 0
    return out


def test_build_writes_fmus_and_ssps(built: Path) -> None:
    for name in ("CapturePointController", "PreviewController", "LipPlant"):
        assert (built / f"{name}.fmu").is_file()
    for name in ("cpt_lip", "cps_lip", "preview_lip"):
        assert (built / f"{name}.ssp").is_file()
    assert (built / "BipedPlant.fmu").is_file()  # and its systems
    for name in ("cpt_biped", "cps_biped", "preview_biped", "cpt_biped_push", "cps_biped_push"):
        assert (built / f"{name}.ssp").is_file()


def test_cosim_writes_the_schema_and_matches_in_process(built: Path, tmp_path: Path) -> None:
    out = tmp_path / "cosim"
    rc = main(["cosim", "--controller", "cps", "--plant", "lip", "--scenario", "lag",
               "--fmu-dir", str(built), "--out", str(out), "--quiet"])  # fmt: skip
    assert rc == 0
    path = out / "cps_lip_lag.csv"
    with path.open() as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert tuple(header[: len(CSV_COLUMNS)]) == CSV_COLUMNS  # DESIGN.md order first
    data = np.array(rows[1:], dtype=float)
    plan = default_gait()
    ref = simulate_cp(plan, ControlMode.CPS, plant=SCENARIOS["lag"].plant())
    assert data.shape[0] == len(ref.time)  # one row per control period
    for j, name in enumerate(header):
        if name in ref.columns:
            # the CSV stores repr() of every float: round trip exact; FMU vs in-process to
            # round-off of the same operations (1e-12 m is far above the 1e-15 observed)
            assert np.max(np.abs(data[:, j] - ref.columns[name])) < 1e-12, name
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["cps_lip_lag"]["final_com_error"] < 1e-3
    assert (out / "fig13_cps_lip_lag.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--zmp-lag", "-0.1"], "zmp_lag"),
        (["--zmp-lag", "5"], "zmp_lag"),
        (["--com-bias", "0.9", "0"], "com_bias"),
        (["--scenario", "bogus"], "scenario"),
        (["--com-noise", "-0.01"], "com_noise_std"),
        (["--com-vel-noise", "nan"], "com_vel_noise_std"),
        (["--control-delay", "-1"], "control_delay"),
        (["--extra-time", "-1"], "--extra-time"),
        (["--extra-time", "100"], "--extra-time"),
        (["--contact-timing"], "`--contact-timing` must be used with --plant biped"),
        (["--torque-control"], "`--torque-control` must be used with --plant biped"),
        (["--controller", "preview", "--step-adjustment", "timing"], "`--controller` must be"),
    ],
    ids=["negative-lag", "huge-lag", "huge-bias", "unknown-scenario", "negative-noise",
         "nan-vel-noise", "negative-delay", "negative-extra-time", "huge-extra-time",
         "contact-timing-on-the-lip", "torque-control-on-the-lip", "adjusting-preview"],
)
def test_cosim_bad_arguments_fail_before_running(
    built: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], needle: str
) -> None:
    rc = main(["cosim", "--controller", "cpt", "--fmu-dir", str(built), "--out",
               str(tmp_path), "--quiet", *args])  # fmt: skip
    assert rc == 2
    assert needle in capsys.readouterr().err
    assert not list(tmp_path.glob("*.csv"))  # nothing ran


def test_cosim_with_step_adjustment_is_the_in_process_walk(built: Path, tmp_path: Path) -> None:
    """``--step-adjustment timing`` with a push: the FMU walk is the in-process one with the
    same plan (to round-off) and the push moved the landing of the pushed step."""
    from cpmodel.gait import GaitParameters, GaitPlan
    from cpmodel.plant import LipPlantParameters
    from cpmodel.simulation import PushProfile

    out = tmp_path / "adjusted"
    rc = main(["cosim", "--controller", "cps", "--step-adjustment", "timing", "--push", "150",
               "40", "2.1", "0.1", "--fmu-dir", str(built), "--out", str(out), "--quiet"])
    assert rc == 0
    with (out / "cps_lip_nominal.csv").open() as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    plan = GaitPlan.from_parameters(GaitParameters(step_adjustment="timing"))
    ref = simulate_cp(plan, ControlMode.CPS, plant=LipPlantParameters(),
                      push=PushProfile((150.0, 40.0), 2.1, 0.1))  # fmt: skip
    fixed = simulate_cp(default_gait(), ControlMode.CPS, plant=LipPlantParameters(),
                        push=PushProfile((150.0, 40.0), 2.1, 0.1))  # fmt: skip
    for j, name in enumerate(header):
        if name in ref.columns:
            assert np.max(np.abs(data[:, j] - ref.columns[name])) < 1e-12, name
    moved = np.max(np.abs(ref.columns["foot_left_x"] - fixed.columns["foot_left_x"]))
    assert moved > 0.01  # [m] the adjuster moved a foothold
