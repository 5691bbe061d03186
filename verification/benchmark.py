"""The paper's walking benchmark on the LIP (Sec. V-A, Fig. 13): CPT, CPS and preview control.

``run_benchmark`` simulates every (controller, scenario) pair on the same gait plan and the
same plant (:mod:`verification.scenarios`), computes the metrics of
:mod:`verification.metrics`, runs the stability sweeps (dT for CPT, the ZMP lag T for all
three), and writes the CSVs (DESIGN.md schema), ``metrics.json``, the figures and
``report.md``. ``cpwalk bench`` is its command line.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cpmodel.cp_control import ControlMode, CptReference
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitPlan, default_gait
from cpmodel.simulation import SimulationResult, simulate_cp, simulate_preview
from verification.metrics import RunMetrics, compute_metrics
from verification.scenarios import CONTROLLERS, SCENARIOS, Scenario, get_scenario

__all__ = [
    "BenchmarkResult",
    "SweepPoint",
    "check_controllers",
    "run_benchmark",
    "simulate_controller",
    "sweep_dT",
    "sweep_point",
    "sweep_zmp_lag",
]

#: dT values of the CPT sweep [s].
#: A sweep point is stable if the walk stays bounded and ends within this of the rest point [m].
REST_TOLERANCE = 0.01
DT_SWEEP = (0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 0.8)
#: ZMP lag values of the lag sweep [s] (1/omega = 0.2856 s at z_c = 0.8 m).
LAG_SWEEP = (0.0, 0.02, 0.05, 0.08, 0.1, 0.15, 0.2, 0.25, 0.28, 0.29, 0.32)
#: Extra simulated time after the plan in sweeps, so that divergence shows [s].
SWEEP_EXTRA_TIME = 2.0


def check_controllers(names: Iterable[str]) -> list[str]:
    """Validate controller names (``cpt``, ``cps``, ``preview``)."""
    out = []
    for n in names:
        if n not in CONTROLLERS:
            raise InvalidParameterError("controller", n, "one of " + ", ".join(CONTROLLERS))
        out.append(n)
    return out


def simulate_controller(
    controller: str,
    plan: GaitPlan,
    scenario: Scenario,
    *,
    dT: float | None = None,
    cpt_reference: CptReference = CptReference.NEXT_PHASE,
    extra_time: float = 0.0,
) -> SimulationResult:
    """Run one controller on one scenario (in-process)."""
    check_controllers([controller])
    plant = scenario.plant(plan.params.com_height, plan.params.gravity)
    if controller == "preview":
        return simulate_preview(plan, plant=plant, push=scenario.push, extra_time=extra_time)
    mode = ControlMode.CPT if controller == "cpt" else ControlMode.CPS
    return simulate_cp(
        plan,
        mode,
        plant=plant,
        push=scenario.push,
        dT=dT if mode == ControlMode.CPT else None,
        cpt_reference=cpt_reference,
        extra_time=extra_time,
    )


@dataclass(frozen=True)
class SweepPoint:
    """One point of a stability sweep."""

    controller: str
    parameter: str
    value: float
    zmp_lag: float
    stable: bool
    max_cp_error: float
    min_zmp_margin: float
    projection_active_fraction: float
    final_com_error: float

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dict."""
        return self.__dict__.copy()


def sweep_point(
    controller: str, parameter: str, value: float, res: SimulationResult, lag: float
) -> SweepPoint:
    """One point of a sweep from its run: stable if the walk stays bounded and ends at rest
    within 1 cm of the rest point.

    Parameters
    ----------
    controller : str
        "cpt", "cps" or "preview".
    parameter : str
        The swept parameter's name.
    value : float
        Its value.
    res : SimulationResult
        The run.
    lag : float
        The plant's ZMP lag [s].
    """
    m = compute_metrics(res)
    return SweepPoint(
        controller=controller,
        parameter=parameter,
        value=float(value),
        zmp_lag=lag,
        stable=m.stable and m.final_com_error < REST_TOLERANCE,
        max_cp_error=m.max_cp_error,
        min_zmp_margin=m.min_zmp_margin,
        projection_active_fraction=m.projection_active_fraction,
        final_com_error=m.final_com_error,
    )


def sweep_dT(
    plan: GaitPlan, values: Sequence[float] = DT_SWEEP, zmp_lags: Sequence[float] = (0.0, 0.05)
) -> list[SweepPoint]:
    """CPT over ``values`` of dT, on the ideal plant and with ZMP lag."""
    out = []
    for lag in zmp_lags:
        sc = Scenario(f"lag{lag}", f"lag {lag}", zmp_lag=lag)
        for v in values:
            res = simulate_controller("cpt", plan, sc, dT=v, extra_time=SWEEP_EXTRA_TIME)
            out.append(sweep_point("cpt", "dT", v, res, lag))
    return out


def sweep_zmp_lag(
    plan: GaitPlan,
    values: Sequence[float] = LAG_SWEEP,
    controllers: Sequence[str] = CONTROLLERS,
) -> list[SweepPoint]:
    """Every controller over ``values`` of the ZMP lag T."""
    out = []
    for c in controllers:
        for v in values:
            sc = Scenario(f"lag{v}", f"lag {v}", zmp_lag=v)
            res = simulate_controller(c, plan, sc, extra_time=SWEEP_EXTRA_TIME)
            out.append(sweep_point(c, "zmp_lag", v, res, v))
    return out


@dataclass
class BenchmarkResult:
    """All runs, metrics, sweeps and timings of a benchmark."""

    plan: GaitPlan
    runs: dict[tuple[str, str], SimulationResult] = field(default_factory=dict)
    metrics: dict[tuple[str, str], RunMetrics] = field(default_factory=dict)
    timings: dict[tuple[str, str], float] = field(default_factory=dict)
    sweeps: list[SweepPoint] = field(default_factory=list)
    extras: dict[str, object] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)

    def realtime_factor(self, controller: str) -> float:
        """Simulated seconds per wall second of ``controller``, median over its runs."""
        vals = [
            self.runs[k].time[-1] / self.timings[k] for k in self.timings if k[0] == controller
        ]
        return float(np.median(vals)) if vals else float("nan")

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary (``metrics.json``)."""
        return {
            "plan": _plan_summary(self.plan),
            "runs": {
                f"{c}/{s}": {
                    **self.metrics[(c, s)].to_dict(),
                    "wall_time_s": self.timings.get((c, s)),
                    "evaluator": self.runs[(c, s)].meta.get("evaluator"),
                }
                for (c, s) in self.metrics
            },
            "realtime_factor": {
                c: self.realtime_factor(c) for c in sorted({k[0] for k in self.timings})
            },
            "sweeps": [p.to_dict() for p in self.sweeps],
            "extras": self.extras,
        }


def _plan_summary(plan: GaitPlan) -> dict[str, object]:
    p = plan.params
    return {
        "params": {k: getattr(p, k) for k in p.__dataclass_fields__},
        "omega": plan.omega,
        "duration": plan.duration,
        "rest_point": plan.rest_point.tolist(),
        "zmp_margin": plan.zmp_margin,
        "cp_eos": plan.cp_eos.tolist(),
        "zmp_ideal": plan.zmp_ideal.tolist(),
    }


def _timed(fn, *args, **kwargs) -> tuple[SimulationResult, float]:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    res = fn(*args, **kwargs)
    return res, time.perf_counter() - t0


def run_benchmark(
    out_dir: str | Path | None = None,
    *,
    scenarios: Sequence[str] | None = None,
    controllers: Sequence[str] | None = None,
    plan: GaitPlan | None = None,
    sweeps: bool = True,
    figures: bool = True,
    progress: bool = True,
    custom: Scenario | None = None,
) -> BenchmarkResult:
    """Run the benchmark and (if ``out_dir``) write CSVs, metrics.json, figures, report.md.

    Parameters
    ----------
    out_dir : path, optional
        Output directory (created).
    scenarios : sequence of str, optional
        Scenario names (default: all of :data:`~verification.scenarios.SCENARIOS`).
    controllers : sequence of str, optional
        Controller names (default: ``cpt``, ``cps``, ``preview``).
    plan : GaitPlan, optional
        Default: :func:`~cpmodel.gait.default_gait`.
    sweeps : bool
        Also run the dT and lag sweeps.
    custom : Scenario, optional
        An extra scenario (e.g. from ``--zmp-lag``/``--com-bias`` on the command line).
    """
    names = list(scenarios) if scenarios else list(SCENARIOS)
    scs = [get_scenario(n) for n in names]  # validates before anything runs
    if custom is not None:
        scs.append(custom)
    ctrls = check_controllers(controllers if controllers else CONTROLLERS)
    plan = plan if plan is not None else default_gait()
    res = BenchmarkResult(plan=plan)
    jobs = [(c, s) for s in scs for c in ctrls]
    # warm-up (code generation / compilation is not part of the timed runs)
    simulate_controller(ctrls[0], plan, scs[0])
    bar = tqdm(jobs, desc="benchmark", unit="run", disable=not progress)
    for c, s in bar:
        bar.set_postfix_str(f"{c}/{s.name}")
        run, wall = _timed(simulate_controller, c, plan, s)
        res.runs[(c, s.name)] = run
        res.timings[(c, s.name)] = wall
    refs: dict[str, SimulationResult] = {}
    for (c, s), run in res.runs.items():
        if s not in refs:
            ref = res.runs.get(("cpt", s))
            if ref is None:
                sc = next(x for x in scs if x.name == s)
                ref = simulate_controller("cpt", plan, sc)
            refs[s] = ref
        res.metrics[(c, s)] = compute_metrics(run, refs[s])
    # the paper's claim for eq. 12: CPT with the extrapolated reference on the ideal LIP
    extrap = simulate_controller(
        "cpt", plan, SCENARIOS["nominal"], cpt_reference=CptReference.EXTRAPOLATE
    )
    res.runs[("cpt_extrapolate", "nominal")] = extrap
    res.metrics[("cpt_extrapolate", "nominal")] = compute_metrics(
        extrap, refs.get("nominal", extrap)
    )
    res.extras["cpt_extrapolate_max_zmp_deviation"] = float(
        np.max(np.abs(extrap.xy("zmp_cmd") - plan.zmp_ideal[plan.phase_index(extrap.time)]))
    )
    if sweeps:
        steps = [("dT sweep (CPT)", lambda: sweep_dT(plan))]
        steps.append(("lag sweep", lambda: sweep_zmp_lag(plan, controllers=ctrls)))
        for label, fn in tqdm(steps, desc="sweeps", disable=not progress):
            res.sweeps.extend(fn())
            _ = label
    if out_dir is not None:
        write_outputs(res, Path(out_dir), figures=figures)
    return res


def write_outputs(res: BenchmarkResult, out: Path, *, figures: bool = True) -> None:
    """Write CSVs, metrics.json, figures and report.md of a benchmark result."""
    out.mkdir(parents=True, exist_ok=True)
    for (c, s), run in res.runs.items():
        res.files.append(run.to_csv(out / "csv" / f"{c}_{s}.csv"))
    metrics_path = out / "metrics.json"
    metrics_path.write_text(
        json.dumps(res.to_dict(), indent=2, default=_json_default, allow_nan=False)
    )
    res.files.append(metrics_path)
    if figures:
        from verification.bench_figures import write_benchmark_figures

        res.files.extend(write_benchmark_figures(res, out / "figures"))
    from verification.bench_report import write_benchmark_report

    res.files.append(write_benchmark_report(res, out / "report.md"))


def _json_default(obj: object) -> object:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, tuple):
        return list(obj)
    return str(obj)
