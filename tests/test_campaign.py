"""Robustness campaigns (verification.campaign): spec validation, sampling, the Dask runner
(1 vs 2 workers, a killed worker, a hanging sample, --resume), the report's statistics."""

from __future__ import annotations

import math
import os
import signal
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from cpmodel.errors import InvalidParameterError
from verification.campaign import load_spec, parse_spec, run_campaign, sample_values
from verification.campaign.report import _analytic_sentence, logistic_influence, wilson_interval
from verification.campaign.runner import CampaignEnvironmentError, _check_workers
from verification.campaign.tasks import outcome, run_sample, worker_environment
from verification.cli import main

BASE = {"controller": "cpt", "plant": "lip", "backend": "inprocess", "samples": 3, "seed": 5}
#: A small in-process campaign: a lag grid (both outcomes), a drawn bias and push, a
#: drawn delay (integer choice), noise with per-sample seeds. 12 samples.
SMALL = {**BASE, "samples": 3, "chunk_size": 2,
         "vary": {"zmp_lag": {"grid": [0.0, 0.12]}, "com_bias_x": {"uniform": [-0.01, 0.01]},
                  "push_fx": {"normal": [30.0, 10.0]}, "control_delay": {"choice": [0, 1]},
                  "step_time": {"grid": [0.7, 0.8]}},
         "fixed": {"com_noise_std": 0.0005}}  # fmt: skip


def _spec(**over):  # type: ignore[no-untyped-def]
    return parse_spec({**BASE, "vary": {"zmp_lag": {"uniform": [0.0, 0.1]}}, **over})


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"vary": {"zmp_lagg": {"grid": [0.1]}}}, "zmp_lagg.*unknown name"),
        ({"vary": {"zmp_lag": {"grid": []}}}, "vary.zmp_lag.grid.*non-empty"),
        ({"vary": {"zmp_lag": {"uniform": [0.1, 0.05]}}}, "lo < hi"),
        ({"vary": {"zmp_lag": {"uniform": [0.1, 0.1]}}}, "lo < hi"),
        ({"vary": {"com_bias_x": {"normal": [0.0, -0.01]}}}, "std >= 0"),
        ({"vary": {"zmp_lag": {"uniform": [0.0, 2.0]}}}, "zmp_lag.*in \\[0, 1\\]"),
        ({"vary": {"zmp_lag": {"grid": [0.1], "uniform": [0, 1]}}}, "exactly one"),
        ({"vary": {"n_steps": {"uniform": [1, 3]}}}, "choice or grid"),
        ({"vary": {"mass": {"grid": [50.0]}}, "plant": "biped", "backend": "fmu"},
         "mass.*has no such parameter"),
        ({"vary": {"zmp_lag": {"grid": [0.1]}}, "plant": "biped", "backend": "fmu"},
         "zmp_lag.*has no such parameter"),
        ({"vary": {"com_noise_std": {"grid": [0.001]}}, "controller": "preview"},
         "controller.*cpt or cps with noise"),
        ({"vary": {"zmp_lag": {"grid": [0.1]}}, "plant": "biped"}, "backend.*'fmu'"),
        ({"vary": {"zmp_lag": {"grid": [0.1]}}, "controller": "kajita"}, "controller"),
        ({"vary": {"zmp_lag": {"grid": [0.1]}}, "samplez": 3}, "samplez.*unknown key"),
        ({"vary": {"zmp_lag": {"grid": [0.1]}}, "plan": "/nonexistent/steps.json"}, "steps.json"),
        ({"vary": {"n_steps": {"grid": [2]}}, "plan": {"steps": []}}, "n_steps.*with a plan"),
        ({"vary": {"zmp_lag": {"grid": [0.1]}}, "plan": {"steps": [{"side": "left"}]}},
         "steps\\[0\\]"),
        ({"vary": {"zmp_lag": {"grid": [0.1]}}, "samples": 0}, "samples"),
        ({"vary": {"push_fx": {"grid": [2e4]}}}, "push_fx"),
        ({"vary": {"zmp_lag": {"grid": [0.1]}}, "fixed": {"zmp_lag": 0.1}}, "not both"),
        ({"vary": {}}, "at least one"),
    ],
    ids=["unknown", "empty_grid", "lo_gt_hi", "lo_eq_hi", "neg_std", "out_of_table_range",
         "two_kinds", "uniform_integer", "biped_mass", "biped_lag", "noise_preview_inprocess",
         "biped_inproc",
         "bad_controller", "unknown_key", "plan_file", "plan_and_n_steps", "bad_plan",
         "zero_samples", "push_range", "both",
         "empty_vary"],
)
def test_bad_specs_are_refused_with_names(data: dict, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        parse_spec({**BASE, **data})


def test_bad_spec_file_exits_2_before_running(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    spec = tmp_path / "bad.toml"
    spec.write_text('controller = "cpt"\nplant = "lip"\nbackend = "inprocess"\nsamples = 2\n'
                    'seed = 1\n[vary.zmp_lag]\nuniform = [0.2, 0.1]\n')  # fmt: skip
    assert main(["campaign", str(spec), "--out", str(tmp_path / "out")]) == 2
    assert "lo < hi" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_example_specs_are_valid() -> None:
    root = Path(__file__).resolve().parents[1] / "examples" / "campaigns"
    specs = sorted(root.glob("*.toml"))
    assert len(specs) >= 3
    for path in specs:
        load_spec(path)


def test_sampling_is_a_function_of_seed_and_index() -> None:
    spec = parse_spec(SMALL)
    assert spec.n_samples == 3 * 2 * 2
    forward = [sample_values(spec, i) for i in range(spec.n_samples)]
    backward = [sample_values(spec, i) for i in reversed(range(spec.n_samples))][::-1]
    assert forward == backward
    # grid point g = i // samples, last axis fastest
    assert [(v["zmp_lag"], v["step_time"]) for v in forward[::3]] == [
        (0.0, 0.7), (0.0, 0.8), (0.12, 0.7), (0.12, 0.8)]  # fmt: skip
    seeds = {v["noise_seed"] for v in forward}
    assert len(seeds) == spec.n_samples  # each sample its own noise
    other = parse_spec({**SMALL, "seed": 6})
    assert sample_values(other, 0)["com_bias_x"] != forward[0]["com_bias_x"]


def test_invalid_draw_is_a_recorded_error() -> None:
    spec = parse_spec({**BASE, "samples": 40, "vary": {"zmp_lag": {"normal": [0.0, 0.05]}}})
    i = next(i for i in range(40) if sample_values(spec, i)["zmp_lag"] < 0)
    row = run_sample(spec, i)
    assert row["error"].startswith("InvalidParameterError") and "zmp_lag" in row["error"]
    assert math.isnan(row["max_cp_error"])


def test_a_footstep_plan_walks_in_every_sample(tmp_path: Path) -> None:
    """The spec's `plan` (a file beside the spec): every sample walks it; the result equals
    simulate_cp on the same plan (no perturbation: the same compiled loop)."""
    from cpmodel import footsteps as F
    from cpmodel.gait import GaitPlan
    from cpmodel.simulation import simulate_cp

    (tmp_path / "turn.json").write_text(F.turn_in_place(1.0).to_json())
    spec_path = tmp_path / "turn.toml"
    spec_path.write_text('controller = "cps"\nplant = "lip"\nbackend = "inprocess"\n'
                         'samples = 1\nseed = 3\nplan = "turn.json"\n'
                         '[vary.zmp_lag]\ngrid = [0.0]\n')  # fmt: skip
    spec = load_spec(spec_path)
    row = run_sample(spec, 0)
    assert row["error"] == "" and not row["fell"]
    ref = simulate_cp(GaitPlan.from_footsteps(F.turn_in_place(1.0)), 1,
                      extra_time=spec.extra_time)  # fmt: skip
    assert row["max_cp_error"] == outcome(spec, ref)["max_cp_error"]
    straight = run_sample(parse_spec({**BASE, "controller": "cps",
                                      "vary": {"zmp_lag": {"grid": [0.0]}}}), 0)  # fmt: skip
    assert straight["max_cp_error"] != row["max_cp_error"]  # the plan did reach the sample


def test_wilson_interval_known_values() -> None:
    # reference values: Wilson (1927) score interval, z = 1.96 (e.g. statsmodels proportion_confint)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.27753, abs=1e-5)
    lo, hi = wilson_interval(5, 10)
    assert (lo, hi) == pytest.approx((0.23659, 0.76341), abs=1e-5)


def test_logistic_influence_ranks_the_active_quantity() -> None:
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (400, 3))
    y = (rng.uniform(size=400) < 1 / (1 + np.exp(-(4 * X[:, 1] - 1)))).astype(float)
    ranking = logistic_influence(X, y, ["a", "b", "c"])
    assert ranking[0].name == "b" and ranking[0].low > 0
    # the inactive ones: intervals include zero
    assert all(i.low < 0 < i.high for i in ranking[1:])


def test_analytic_sentence_follows_the_numbers() -> None:
    a = {"what": "x", "limit": 0.2825, "first_fail": 0.285, "last_safe": 0.28,
         "diverged_at_first": 3, "fell_at_first": 3, "max_lag": 0.3}
    assert "contains the limit" in _analytic_sentence(a)
    b = {**a, "first_fail": 0.27, "last_safe": 0.26}
    assert "below the limit" in _analytic_sentence(b) and "diverged" in _analytic_sentence(b)
    assert "above the limit" in _analytic_sentence({**a, "first_fail": 0.3, "last_safe": 0.29})


class _FakeClient:
    def __init__(self, env: dict) -> None:
        self.env = env

    def run(self, fn):  # type: ignore[no-untyped-def]
        return {"tcp://w1": self.env}


def test_worker_with_other_sources_or_no_compiler_is_refused() -> None:
    spec = parse_spec(SMALL)
    env = worker_environment()
    assert _check_workers(_FakeClient(env), spec) == 1
    with pytest.raises(CampaignEnvironmentError, match="code"):
        _check_workers(_FakeClient({**env, "code": "0" * 64}), spec)
    with pytest.raises(CampaignEnvironmentError, match="C compiler"):
        _check_workers(_FakeClient({**env, "compiler": False}), spec)


def _table(out: Path):  # type: ignore[no-untyped-def]
    t = pq.read_table(out / "results.parquet")
    return t.drop(["wall_time"]).to_pylist()


def _same(a: list[dict], b: list[dict]) -> bool:
    """Equal rows, NaN equal to NaN."""
    def norm(r: dict) -> dict:
        return {k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
    return [norm(r) for r in a] == [norm(r) for r in b]


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("campaign") / "w1"
    run_campaign(parse_spec(SMALL), out, workers=1, progress=False, log=lambda s: None)
    return out


def test_one_and_two_workers_give_identical_tables(one_worker: Path, tmp_path: Path) -> None:
    run = run_campaign(parse_spec(SMALL), tmp_path / "w2", workers=2, progress=False,
                       log=lambda s: None)  # fmt: skip
    assert run.workers == 2
    a, b = _table(one_worker), _table(tmp_path / "w2")
    assert [r["sample"] for r in a] == list(range(12))
    assert _same(a, b)
    assert all(r["error"] == "" for r in a)
    assert {r["fell"] for r in a} == {False, True}  # the grid spans both outcomes
    assert (one_worker / "report.md").read_text().count("Failure probability") >= 1


def test_killed_worker_loses_nothing(one_worker: Path, tmp_path: Path) -> None:
    killed = []

    def kill(client, n_done: int) -> None:  # type: ignore[no-untyped-def]
        if not killed:
            pids = sorted(client.run(os.getpid).values())
            os.kill(pids[-1], signal.SIGKILL)  # while the other tasks run
            killed.append(pids[-1])

    spec = parse_spec({**SMALL, "chunk_size": 1})
    run_campaign(spec, tmp_path / "k", workers=2, progress=False, on_result=kill,
                 log=lambda s: None)  # fmt: skip
    assert killed
    rows = _table(tmp_path / "k")
    assert [r["sample"] for r in rows] == list(range(12))  # every sample exactly once
    assert _same(rows, _table(one_worker))


def test_campaign_without_workers_stops_with_a_message(tmp_path: Path) -> None:
    """Every worker leaves the cluster mid-campaign (scaled to 0, nothing restarts them): the
    runner stops after no_worker_timeout with the way out instead of waiting for ever, and
    keeps the finished samples for --resume."""
    from dask.distributed import LocalCluster

    from verification.campaign.runner import CampaignEnvironmentError

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:  # fmt: skip
        def leave(client, n_done: int) -> None:  # type: ignore[no-untyped-def]
            cluster.scale(0)

        spec = parse_spec({**SMALL, "chunk_size": 1})
        t0 = time.monotonic()
        with pytest.raises(CampaignEnvironmentError, match=r"no worker .* 2 s.*--resume"):
            run_campaign(spec, tmp_path / "gone", scheduler=cluster.scheduler_address,
                         progress=False, on_result=leave, log=lambda s: None,
                         no_worker_timeout=2.0)  # fmt: skip
        assert time.monotonic() - t0 < 120
    assert list((tmp_path / "gone" / "chunks").glob("*"))  # the finished samples are kept


@pytest.mark.slow
def test_crashing_and_hanging_samples_are_recorded(tmp_path: Path) -> None:
    """A sample that segfaults its worker and one that hangs (the watchdog ends its worker
    after time_limit) are recorded with their error after max_tries; the others have their
    rows, equal to running them alone; the campaign ends. Runs on a cluster of our own through
    --scheduler (the fault plugin must be registered before the campaign starts)."""
    import dask
    from campaign_faults import FaultPlugin
    from distributed import Client, LocalCluster

    from verification.campaign.runner import EMBEDDED_CONFIG

    spec = parse_spec({**BASE, "samples": 6, "chunk_size": 3, "time_limit": 3.0,
                       "max_tries": 2, "vary": {"zmp_lag": {"uniform": [0.0, 0.05]}}})  # fmt: skip
    with dask.config.set(EMBEDDED_CONFIG):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=":0")  # fmt: skip
    try:
        with Client(cluster) as client:
            client.register_plugin(FaultPlugin(crash=(1,), hang=(4,)))
            run = run_campaign(spec, tmp_path / "f", scheduler=cluster.scheduler_address,
                               progress=False, report=False, log=lambda s: None)  # fmt: skip
    finally:
        cluster.close()
    rows = _table(tmp_path / "f")
    assert [r["sample"] for r in rows] == list(range(6))
    assert run.failed_tasks >= 2 * (1 + spec.max_tries)  # both chunks, then each try
    for r in rows:
        if r["sample"] in (1, 4):
            assert r["error"].startswith("WorkerDied: ") and "in each of 2 tries" in r["error"]
            assert math.isnan(r["max_cp_error"])
        else:
            alone = run_sample(spec, r["sample"])
            assert r["error"] == "" and r["max_cp_error"] == alone["max_cp_error"]


def test_resume_runs_only_the_missing_samples(one_worker: Path, tmp_path: Path) -> None:
    import shutil

    out = tmp_path / "r"
    shutil.copytree(one_worker, out)
    chunks = sorted((out / "chunks").glob("*.parquet"))
    lost = pq.read_table(chunks[1]).column("sample").to_pylist()
    chunks[1].unlink()
    (out / "results.parquet").unlink()
    spec = parse_spec(SMALL)
    with pytest.raises(InvalidParameterError, match="--resume"):
        run_campaign(spec, out, workers=1, progress=False, log=lambda s: None)
    run = run_campaign(spec, out, workers=1, resume=True, progress=False, log=lambda s: None)
    assert run.ran == len(lost)
    assert _same(_table(out), _table(one_worker))
    other = parse_spec({**SMALL, "seed": 99})
    with pytest.raises(InvalidParameterError, match="another campaign"):
        run_campaign(other, out, resume=True, workers=1, progress=False, log=lambda s: None)


@pytest.mark.fmu
def test_fmu_backends_agree_with_inprocess(fmu_dir: Path, native_fmu_dir: Path) -> None:
    """The same samples (lag, bias, push, model error) through the pythonfmu and the native
    FMUs and in-process: same fall flag, max CP error to round-off."""
    data = {**BASE, "samples": 2,
            "vary": {"zmp_lag": {"grid": [0.02, 0.12]}, "com_bias_x": {"uniform": [-0.01, 0.01]},
                     "push_fy": {"uniform": [-30.0, 30.0]}},
            "fixed": {"plant.com_height": 0.83}}  # fmt: skip
    inproc = parse_spec(data)
    for backend, folder in (("fmu", fmu_dir), ("native", native_fmu_dir)):
        spec = parse_spec({**data, "backend": backend})
        for i in (0, 3):
            a, b = run_sample(inproc, i), run_sample(spec, i, folder)
            assert a["error"] == b["error"] == ""
            assert a["fell"] == b["fell"]
            # FMU vs in-process: the same generated arithmetic (README: < 2e-15 m); a
            # diverged walk amplifies round-off with its growth, so relative
            assert b["max_cp_error"] == pytest.approx(a["max_cp_error"], rel=1e-9, abs=1e-12)


def test_batched_outcomes_equal_the_recorded_runs() -> None:
    """The batch path (many walks per C call, the outcome accumulated in the loop) against
    run_outcome on the recorded columns of simulate_cp_perturbed (NumPy): noise, delays 0-2
    in one batch, pushes up to a fall, model error, CPT and CPS, step adjustment. Measured:
    equal, or one ulp apart (the norms are rounded in other orders)."""
    from cpmodel.cp_control import ControlMode
    from cpmodel.gait import default_gait
    from cpmodel.perturbed import PlantPerturbation, simulate_cp_perturbed
    from cpmodel.plant import LipPlantParameters
    from cpmodel.simulation import PushProfile
    from verification.campaign.batch import BatchWalk, run_batch
    from verification.metrics import run_outcome

    walks = []
    for i in range(6):
        plan = default_gait(n_steps=4, step_time=0.7 + 0.02 * i,
                            step_adjustment="location" if i == 4 else "fixed")  # fmt: skip
        push = PushProfile((45.0 * i, -10.0 * i), 1.6, 0.1) if i else None
        walks.append(BatchWalk(
            plan, ControlMode(i % 2), LipPlantParameters(zmp_lag=0.01 * i,
                                                         com_height=0.78 + 0.01 * i),
            PlantPerturbation(com_noise_std=0.0005 * (i % 3), noise_seed=i,
                              control_delay=i % 3), push, 1.0))  # fmt: skip
    results = run_batch(walks, 0.5)
    fell = []
    for w, (got, end) in zip(walks, results, strict=True):
        r = simulate_cp_perturbed(w.plan, w.mode, plant=w.plant, perturbation=w.perturbation,
                                  push=w.push, extra_time=w.extra_time)  # fmt: skip
        want = run_outcome(r, divergence_limit=0.5)
        assert not isinstance(got, str) and end == r.time[-1]
        assert got.stable == want.stable
        for name in ("max_cp_error", "min_zmp_margin", "final_com_error"):
            assert getattr(got, name) == pytest.approx(getattr(want, name), rel=4e-16, abs=0)
        assert got.first_divergence_time == want.first_divergence_time or (
            math.isnan(got.first_divergence_time) and math.isnan(want.first_divergence_time))
        fell.append(not got.stable)
    assert fell[-1] and not fell[0]  # the strongest push diverges, the unpushed walk not


@pytest.mark.fmu
def test_native_preview_campaign_agrees_with_inprocess(native_fmu_dir: Path) -> None:
    """The native PreviewController runs in campaigns: same fall flag as in process; the max
    CP error to 1e-14 relative (measured 3.9e-16 and 0: both take their gains from the same
    generated SDA solution, and the FMU runs the generated C of the in-process Functions)."""
    data = {**BASE, "controller": "preview", "samples": 2,
            "vary": {"zmp_lag": {"uniform": [0.0, 0.05]}}}  # fmt: skip
    a, b = parse_spec(data), parse_spec({**data, "backend": "native"})
    for i in range(2):
        ra, rb = run_sample(a, i), run_sample(b, i, native_fmu_dir)
        assert ra["error"] == rb["error"] == "" and ra["fell"] == rb["fell"]
        assert rb["max_cp_error"] == pytest.approx(ra["max_cp_error"], rel=1e-14)


@pytest.mark.mujoco
@pytest.mark.slow
def test_native_biped_campaign_equals_the_pythonfmu_one(fmu_dir: Path,
                                                        native_fmu_dir: Path) -> None:  # fmt: skip
    """The biped runs in campaigns on the native BipedPlant too: a pushed sample through the
    native FMUs gives the pythonfmu backend's row (both plants run the one C layer, the
    controllers the same generated C): fall flag and outcomes bit for bit."""
    data = {**BASE, "controller": "cps", "plant": "biped", "samples": 1,
            "vary": {"push_fx": {"uniform": [20.0, 60.0]}},
            "fixed": {"push_t0": 2.0, "push_duration": 0.1}}  # fmt: skip
    a = run_sample(parse_spec({**data, "backend": "fmu"}), 0, fmu_dir)
    b = run_sample(parse_spec({**data, "backend": "native"}), 0, native_fmu_dir)
    assert a["error"] == b["error"] == ""
    for key in ("fell", "fall_time", "max_cp_error", "final_com_error", "min_zmp_margin"):
        assert a[key] == b[key] or (a[key] != a[key] and b[key] != b[key]), key


@pytest.mark.fmu
@pytest.mark.parametrize("backend", ["native", "inprocess"])
def test_report_python_lines_rerun_the_samples(tmp_path: Path, backend: str) -> None:
    """The Python re-run line of every worst sample in report.md, run as printed from the
    campaign's folder in a fresh interpreter, gives that sample's row of the table (the FMU
    backends read the campaign's own FMUs in ``fmus/``)."""
    import re
    import subprocess
    import sys

    data = {**BASE, "backend": backend, "samples": 3,
            "vary": {"push_fx": {"uniform": [60.0, 400.0]}, "zmp_lag": {"uniform": [0.0, 0.05]}},
            "fixed": {"push_t0": 2.0, "push_duration": 0.1}}  # fmt: skip
    out = tmp_path / backend
    run_campaign(parse_spec(data), out, workers=1, progress=False, log=lambda s: None)
    rows = {r["sample"]: r for r in _table(out)}
    lines = re.findall(r"`python -c \"(.+?)\"`", (out / "report.md").read_text())
    assert len(lines) == 3
    for code in lines:
        done = subprocess.run([sys.executable, "-c", code], cwd=out, capture_output=True,
                              text=True, timeout=300, check=True)  # fmt: skip
        row = eval(done.stdout, {"nan": math.nan})  # the printed dict
        assert row["error"] == "", row["error"]
        row.pop("wall_time")
        assert _same([row], [rows[row["sample"]]])


def test_report_cosim_line_only_for_the_system_cosim_runs() -> None:
    """`cpwalk cosim` always has the support polygon: a campaign without it gets the Python
    line only (its cosim line would re-run another system)."""
    from verification.campaign.report import _rerun

    data = {**BASE, "vary": {"zmp_lag": {"grid": [0.1, 0.2]}}}
    for polygon, cosim in ((True, True), (False, False)):
        spec = parse_spec({**data, "support_polygon": polygon})
        line = _rerun(spec, sample_values(spec, 1), 1)
        assert line.startswith("`cpwalk cosim") == cosim
        assert "run_sample(load_spec('spec.toml'), 1)" in line


def test_spec_given_as_a_mapping_has_its_toml_text() -> None:
    """A spec parsed from a mapping (a campaign run from Python) gets a TOML text that parses
    back to the same spec (``DIR/spec.toml``, which the report's re-run lines load)."""
    import tomllib

    data = {**BASE, "support_polygon": True, "extra_time": 1.5,
            "vary": {"plant.com_height": {"uniform": [0.7, 0.9]},
                     "zmp_lag": {"grid": [0.0, 0.05]}, "control_delay": {"choice": [0, 2]}},
            "fixed": {"push_fx": 40.0, "push_t0": 2.0}}  # fmt: skip
    spec = parse_spec(data)
    assert tomllib.loads(spec.source) == data
    assert parse_spec(tomllib.loads(spec.source)).digest == spec.digest
    # values computed with NumPy (floats) are written as TOML numbers
    numpy_data = {**data, "vary": {"zmp_lag": {"uniform": [np.float64(0.0), np.float64(0.05)]}}}
    assert tomllib.loads(parse_spec(numpy_data).source)["vary"]["zmp_lag"]["uniform"] == [
        0.0, 0.05]


def test_biped_plant_parameters_reach_the_plant(tmp_path: Path) -> None:
    """Every BipedPlant parameter of a biped campaign reaches the plant of its samples (the
    Boolean switches and the COM bias; before, all but the bias were dropped silently), and
    a varied Boolean is a Boolean column of the results (it was refused by the writer)."""
    import pyarrow as pa

    from verification.campaign.results import schema, write_chunk
    from verification.campaign.tasks import build_system

    spec = parse_spec({**BASE, "controller": "cps", "plant": "biped", "backend": "native",
                       "vary": {"torque_control": {"grid": [False, True]}},
                       "fixed": {"stabilizer": False, "com_bias_x": 0.004}})  # fmt: skip
    for on in (False, True):
        values = {"torque_control": on, "stabilizer": False, "com_bias_x": 0.004}
        plant = build_system(spec, values).plant
        assert plant.torque_control is on
        assert plant.stabilizer is False
        assert plant.com_bias == (0.004, 0.0)
    assert schema(spec).field("torque_control").type == pa.bool_()
    row = {"sample": 0, "torque_control": True, "fell": False, "fall_time": float("nan"),
           "max_cp_error": 0.01, "final_com_error": 0.0, "min_zmp_margin": 0.0, "error": "",
           "wall_time": 1.0}  # fmt: skip
    table = pq.read_table(write_chunk(tmp_path, spec, [row]))
    assert table.column("torque_control").to_pylist() == [True]


def test_biped_plant_of_refuses_what_is_no_plant_parameter() -> None:
    from cpmodel.gait import default_gait
    from fmu.cosim import biped_plant_of

    with pytest.raises(InvalidParameterError, match=r"zmp_lag.*a BipedPlant FMU parameter"):
        biped_plant_of(default_gait(), {"zmp_lag": 0.1})
    with pytest.raises(InvalidParameterError, match="step_width"):  # the plant's own range
        biped_plant_of(default_gait(), {"step_width": 0.9})
