r"""The paper's walking benchmark on the multibody biped (Sec. V, Fig. 14 vs. Fig. 13).

``cpwalk biped`` runs :func:`run_biped_bench`: the benchmark plan (5 steps of 10 cm, 0.8 s per
step, come to rest) with CPT, CPS and preview control on the MuJoCo biped
(:func:`cpmodel.biped.simulate_biped`), next to the same controllers on the LIP
(the ``LipPlant`` FMU through :func:`fmu.cosim.run_cosim`), and writes ``report.md``,
``metrics.json``, ``figures/*.png`` and ``csv/*.csv`` (DESIGN.md schema).

What is computed
----------------
Metrics
    :func:`verification.metrics.compute_metrics` of every biped run and every LIP run (CP error
    against :math:`\xi_{ref}`, ZMP tracking measured vs. commanded, ZMP margins, end-of-step
    and mid-step CP errors, ZMP amplitude, final state, COM lag behind CPT), plus the
    biped-only figures: landing error of every foot
    (:func:`~verification.biped.landing.landing_errors`),
    max torso tilt, final error of the *true* (simulator) COM.
Swing-leg impact (the encircled details of Fig. 14)
    :func:`~verification.biped.impact.impact_stats`: for every step, how long before the
    planned touchdown :math:`t_e` the swing sole reaches the floor (true sole centre below
    :math:`z = 0`), the mean lateral deviation of the measured from the commanded ZMP
    between that contact and :math:`t_e` (positive: towards the next stance foot, "towards
    the middle"), the peak
    :math:`|p - p_{cmd}|` around the touchdown (:math:`[t_e - 20\,ms, t_e + 50\,ms]`) against
    its RMS in the steady middle of the step, and the largest CP error in the first 0.2 s of
    the next step.
Model-based-design loop (``identification``, ``prediction``)
    1. Identify the biped's ZMP lag :math:`T` of eq. (24), :math:`T\dot p = p_{cmd} - p`,
       from the commanded to the measured ZMP
       (:func:`~verification.biped.identification.identify_zmp_lag`,
       output-error fit, :math:`r^2` of the simulated first-order response).
    2. Feed it into the analytic verification of Sec. IV: the stability margin
       :math:`1/\omega - T` (the loop (26) is stable iff :math:`T < 1/\omega`), the critical
       :math:`dT_{crit} = \frac{2}{\omega}\ln\frac{1+\omega T}{1-\omega T}` (28) against the
       controller's dT, the poles of (26) and the loop margins
       (:mod:`verification.analysis`).
    3. Run the ``LipPlant`` FMU with the identified :math:`T` (and with :math:`T = 0`) under
       the same controller and compare with the biped: RMS difference of the COM and the CP
       (x and y) over the same time window.
    This is done at the default ZMP-feedback gain :math:`k_z = 3` of the biped's
    position-based ZMP controller and, as a sweep, at lower gains down to :math:`k_z = 0`
    (pure feed-forward ZMP control), where the robot falls: a run that falls is identified on
    the first seconds only, :math:`[0, \min(2.4\,s, t_{fall} - 0.5\,s)]` (initial double
    support and the first two steps), and compared with the LIP on the same window.
Push recovery (:mod:`verification.biped.push`)
    For each controller and each :data:`PUSH_CASES` entry, the largest force held for 0.1 s at
    the torso in the middle of a single-support phase that the walking robot survives
    (:func:`~verification.biped.push.find_max_push`: bisection, survival = the whole plan
    plus 1 s without ``fallen``); reported as force and impulse.
    :func:`~verification.biped.push.push_response` then runs every controller under one
    common push (1.5 x CPT's forward limit) and measures how much of the rest of the step
    its commanded and measured ZMP spend at the foot's edge
    (:func:`~verification.biped.impact.zmp_at_edge`).
Rendering (:func:`verification.biped.render.render_biped`)
    A GIF and key frames of a walk, rendered offscreen (EGL/OSMesa) by
    :mod:`cpmodel.biped.render`.

The result is a :class:`~verification.biped.results.BipedBenchResult`; the report and the
figures are written by :mod:`verification.biped.report` and :mod:`verification.biped.figures`.
"""


from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from functools import partial
from pathlib import Path

from tqdm import tqdm

from cpmodel._validation import check_positive
from cpmodel.biped import BipedParameters, biped_gait, simulate_biped
from cpmodel.biped.render import available_backend
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitPlan, default_gait
from cpmodel.simulation import SimulationResult
from fmu.build import build_fmus
from verification.biped.common import CONTROLLERS, check_controllers
from verification.biped.figures import write_biped_figures
from verification.biped.identification import identify_lag
from verification.biped.impact import impact_stats
from verification.biped.landing import walk_summary
from verification.biped.prediction import LipBackend, lip_prediction, run_lip
from verification.biped.push import PUSH_CASES, PushCase, push_case, push_recovery, push_response
from verification.biped.render import render_biped
from verification.biped.report import biped_findings, write_biped_report
from verification.biped.results import BipedBenchResult, jsonable
from verification.campaign.dask_map import dask_map
from verification.metrics import compute_metrics
from verification.push_map import (
    DIRECTIONS,
    ONSETS,
    PushMapSettings,
    push_map_cases,
    write_push_map,
)
from verification.push_map import push_map as compute_push_map

__all__ = ["ZMP_FEEDBACK_SWEEP", "run_biped_bench", "write_biped_outputs"]

#: ZMP-feedback gains k_z of the lag sweep (the first is the biped's default).
ZMP_FEEDBACK_SWEEP: tuple[float, ...] = (3.0, 2.0, 1.0, 0.0)


def run_biped_bench(
    out_dir: str | Path | None = None,
    *,
    quick: bool = False,
    plan: GaitPlan | None = None,
    controllers: Sequence[str] = CONTROLLERS,
    push: bool = True,
    render: bool = True,
    figures: bool = True,
    progress: bool = True,
    lip_backend: LipBackend = "fmu",
    fmu_dir: str | Path | None = None,
    zmp_feedbacks: Sequence[float] | None = None,
    push_tolerance: float | None = None,
    push_cases: Sequence[str | PushCase] | None = None,
    push_workers: int | None = None,
    push_map: bool = False,
    render_controller: str = "cpt",
) -> BipedBenchResult:
    """Run the multibody benchmark and (with ``out_dir``) write its outputs.

    Parameters
    ----------
    out_dir : path, optional
        Output directory: ``report.md``, ``metrics.json``, ``figures/``, ``csv/``,
        ``render/`` (created).
    quick : bool
        Smoke-test size: 0.5 s instead of 1 s after the plan, the k_z sweep only
        (3, 0) and k_z = 0 only for CPT, the push search only for CPT forward with a 20 N
        tolerance below 200 N, a small GIF (160 x 120 px, 8 fps, 3 key frames).
    plan : GaitPlan, optional
        Default :func:`~cpmodel.gait.default_gait` (the paper's benchmark).
    controllers : sequence of str
        Subset of ``cpt``, ``cps``, ``preview``.
    push, render, figures : bool
        Run the push-recovery search / render the GIF / draw the figures.
    progress : bool
        tqdm progress display.
    lip_backend : {"fmu", "inprocess"}
        How the LIP runs are made (:func:`run_lip`); ``"fmu"`` builds the FMUs into
        ``fmu_dir`` if they are missing.
    fmu_dir : path, optional
        Default ``OUT/fmus`` (or a temporary directory without ``out_dir``).
    zmp_feedbacks : sequence of float, optional
        k_z values of the lag sweep (default :data:`ZMP_FEEDBACK_SWEEP`).
    push_tolerance : float, optional
        Bisection tolerance [N] (default 2.5; quick 20).
    push_cases : sequence, optional
        Push cases (default :data:`PUSH_CASES`; quick: ``forward``).
    push_workers : int, optional
        Processes of the push search (default: CPU count).
    push_map : bool
        Also the biped's push-recovery maps (:mod:`verification.push_map`; CPT and CPS, the
        position- and the torque-controlled plant, fixed footholds and location + timing
        adjustment): 8 directions x 4 onsets, grid of 8 up to 400 N, bisection to 5 N
        (quick: 4 directions at mid step, grid of 2, 50 N); about 1 s per simulation,
        20-30 min in full on two cores. Written to ``OUT/push_map/``.
    render_controller : str
        Controller of the rendered walk.
    """
    wall0 = time.perf_counter()
    ctrls = check_controllers(controllers)
    check_controllers([render_controller])
    if render_controller not in ctrls:
        render_controller = ctrls[0]
    if lip_backend not in ("fmu", "inprocess"):
        raise InvalidParameterError("lip_backend", lip_backend, "'fmu' or 'inprocess'")
    kzs = [float(k) for k in (zmp_feedbacks if zmp_feedbacks is not None
                              else ((3.0, 0.0) if quick else ZMP_FEEDBACK_SWEEP))]  # fmt: skip
    default_kz = BipedParameters().zmp_feedback
    for k in kzs:
        BipedParameters(zmp_feedback=k)  # validates
    tol = push_tolerance if push_tolerance is not None else (20.0 if quick else 2.5)
    check_positive(tol, "push_tolerance", "N")
    cases = [push_case(c) for c in (push_cases if push_cases is not None
                                     else (("forward",) if quick else PUSH_CASES))]  # fmt: skip
    plan = plan if plan is not None else default_gait()
    extra = 0.5 if quick else 1.0
    res = BipedBenchResult(plan=plan, quick=quick, lip_backend=lip_backend)
    out = Path(out_dir) if out_dir is not None else None

    tmp = None
    if lip_backend == "fmu":
        if fmu_dir is None:
            if out is not None:
                fmu_dir = out / "fmus"
            else:
                tmp = tempfile.TemporaryDirectory(prefix="cpwalk_biped_fmus_")
                fmu_dir = tmp.name
        _ensure_fmus(Path(fmu_dir), ctrls)

    sweep_jobs = [(c, k) for k in kzs if k != default_kz for c in ctrls
                  if not (quick and c != "cpt")]  # fmt: skip
    stages: list[tuple[str, Callable[[], None]]] = []

    def nominal(c: str) -> Callable[[], None]:
        def run() -> None:
            r = simulate_biped(plan, c, extra_time=extra, record_qpos=(c == render_controller))  # type: ignore[arg-type]
            res.runs[c] = r
            res.sweep_runs[(c, default_kz)] = r

        return run

    def sweep(c: str, k: float) -> Callable[[], None]:
        def run() -> None:
            pp = BipedParameters.for_plan(plan, zmp_feedback=k)
            res.sweep_runs[(c, k)] = simulate_biped(plan, c, params=pp, extra_time=extra,  # type: ignore[arg-type]
                                                    record_qpos=False)  # fmt: skip

        return run

    stages += [(f"biped {c}", nominal(c)) for c in ctrls]
    stages += [(f"biped {c} kz={k:g}", sweep(c, k)) for c, k in sweep_jobs]
    bar = tqdm(stages, desc="biped", unit="run", disable=not progress)
    t0 = time.perf_counter()
    for label, fn in bar:
        bar.set_postfix_str(label)
        fn()
    res.timings["biped_runs"] = time.perf_counter() - t0

    # metrics of the biped runs
    ref = res.runs.get("cpt")
    for c in ctrls:
        r = res.runs[c]
        res.metrics[c] = compute_metrics(r, ref)
        res.biped_extras[c] = walk_summary(r)
        res.impacts[c] = impact_stats(r)

    # MBD loop: identify, analyse, LIP with T_id and T = 0
    t0 = time.perf_counter()
    keys = sorted(res.sweep_runs, key=lambda ck: (-ck[1], CONTROLLERS.index(ck[0])))
    lip_cache: dict[tuple[str, float], SimulationResult] = {}

    def lip(c: str, T: float) -> SimulationResult:
        if (c, T) not in lip_cache:
            lip_cache[(c, T)] = run_lip(c, plan, T, backend=lip_backend, fmu_dir=fmu_dir,  # type: ignore[arg-type]
                                        extra_time=extra)  # fmt: skip
        return lip_cache[(c, T)]

    for c, k in tqdm(keys, desc="ZMP lag + LIP", unit="run", disable=not progress):
        r = res.sweep_runs[(c, k)]
        ident = identify_lag(r)
        res.lags.append(ident)
        T = max(0.0, float(ident.fit.T))
        for label, lag_value in (("Tid", T), ("T0", 0.0)):
            lr = lip(c, lag_value)
            res.predictions.append(lip_prediction(r, lr, t_max=ident.t_max, label=label))
            if k == default_kz:
                res.lip_runs[(c, label)] = lr
    for c in ctrls:
        lip_ref = res.lip_runs.get(("cpt", "T0"))
        res.lip_metrics[c] = compute_metrics(res.lip_runs[(c, "T0")], lip_ref)
        res.lip_tid_metrics[c] = compute_metrics(res.lip_runs[(c, "Tid")],
                                                 res.lip_runs.get(("cpt", "Tid")))  # fmt: skip
    res.timings["zmp_lag_and_lip"] = time.perf_counter() - t0

    cp_ctrls = [c for c in ctrls if c in ("cpt", "cps")]  # the step-adjusting controllers
    if push:
        t0 = time.perf_counter()
        push_ctrls = ctrls[:1] if quick else ctrls
        res.pushes.extend(push_recovery(plan, push_ctrls, cases, tolerance=tol,
                                   high=200.0 if quick else 300.0, workers=push_workers,
                                   progress=progress))  # fmt: skip
        cpt_fwd = [x for x in res.pushes if x.controller == "cpt" and x.case == "forward"]
        if cpt_fwd and not quick:
            common = 1.5 * cpt_fwd[0].force
            for c in tqdm(ctrls, desc="push response", unit="run", disable=not progress):
                res.push_responses.append(push_response(plan, c, "forward", common))  # type: ignore[arg-type]
        if cp_ctrls and not quick and "forward" in [push_case(k).name for k in cases]:
            # push recovery by stepping: the torque-controlled biped, fixed footholds and
            # location + timing (the biped's adjuster settings), forward mid step 2
            res.pushes_stepping.extend(push_recovery(
                GaitPlan.from_parameters(biped_gait(plan.params)), cp_ctrls, ["forward"],
                tolerance=tol, high=400.0, workers=push_workers, progress=progress,
                torque_control=True, step_adjustments=("fixed", "timing")))  # fmt: skip
        res.timings["push_recovery"] = time.perf_counter() - t0

    if push_map and cp_ctrls:
        t0 = time.perf_counter()
        settings = PushMapSettings(gait=plan.params, n_grid=2 if quick else 8,
                                   tolerance=50.0 if quick else 5.0)  # fmt: skip
        map_cases = push_map_cases(("biped", "biped-torque"), cp_ctrls, (0, 2),
                                   angles=DIRECTIONS[::2] if quick else DIRECTIONS,
                                   onsets=(0.5,) if quick else ONSETS)  # fmt: skip
        run_on = partial(dask_map, progress=progress, desc="push map")  # one Dask worker per core
        res = replace(res, push_map=compute_push_map(map_cases, settings, map_fn=run_on))
        res.timings["push_map"] = time.perf_counter() - t0

    if render and out is not None:
        t0 = time.perf_counter()
        if available_backend() is None:
            note = ("not rendered: no headless OpenGL backend (EGL/OSMesa); install "
                    "libegl1 libgl1 libosmesa6")
            res = replace(res, render_note=note)
        else:
            run = res.runs[render_controller]
            kw = ({"fps": 8.0, "width": 160, "height": 120, "n_key_frames": 3} if quick
                  else {"fps": 15.0, "width": 320, "height": 240, "n_key_frames": 6})  # fmt: skip
            rendered = render_biped(run, out / "render", **kw)  # type: ignore[arg-type]
            res = replace(res, render=rendered)
            res.files.extend([rendered.gif, *rendered.key_frames])
        res.timings["render"] = time.perf_counter() - t0

    res.timings["total_before_output"] = time.perf_counter() - wall0
    if out is not None:
        t0 = time.perf_counter()
        write_biped_outputs(res, out, figures=figures)
        if res.push_map is not None:
            write_push_map(res.push_map, out / "push_map", figures=figures)
        res.timings["output"] = time.perf_counter() - t0
        res.timings["total"] = time.perf_counter() - wall0
        # the report carries the final timings
        write_biped_report(res, out / "report.md")
        _write_metrics(res, out / "metrics.json")
    if tmp is not None:
        tmp.cleanup()
    return res


def _ensure_fmus(fmu_dir: Path, controllers: Sequence[str]) -> None:
    models = ["LipPlant"]
    if any(c in ("cpt", "cps") for c in controllers):
        models.append("CapturePointController")
    if "preview" in controllers:
        models.append("PreviewController")
    missing = [m for m in models if not (fmu_dir / f"{m}.fmu").is_file()]
    if missing:
        build_fmus(fmu_dir, missing)


def _write_metrics(res: BipedBenchResult, path: Path) -> Path:
    """``metrics.json``: the result's summary with the report's findings (strict JSON)."""
    data = res.to_dict(findings=jsonable(biped_findings(res)))  # type: ignore[arg-type]
    path.write_text(json.dumps(data, indent=2, allow_nan=False))
    return path


def write_biped_outputs(res: BipedBenchResult, out: Path, *, figures: bool = True) -> None:
    """Write the CSVs, ``metrics.json``, the figures (if ``figures``) and ``report.md`` of
    ``res`` into ``out``; the written paths are appended to ``res.files``."""
    out.mkdir(parents=True, exist_ok=True)
    for c, r in res.runs.items():
        res.files.append(r.to_csv(out / "csv" / f"biped_{c}.csv"))
    for (c, label), r in res.lip_runs.items():
        res.files.append(r.to_csv(out / "csv" / f"lip_{c}_{label}.csv"))
    for (c, k), r in res.sweep_runs.items():
        if k == 0.0 and r is not res.runs.get(c):  # the sweep's end point; others: metrics only
            res.files.append(r.to_csv(out / "csv" / f"biped_{c}_kz{k:g}.csv"))
    path = out / "metrics.json"
    res.files.append(_write_metrics(res, path))
    if figures:
        res.files.extend(write_biped_figures(res, out / "figures"))
    res.files.append(write_biped_report(res, out / "report.md"))
