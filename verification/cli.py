"""``cpwalk``: the command line of cpwalk.

Subcommands
-----------
``cpwalk verify [--out DIR] [--quick]``
    Analytic verification of Sec. II-IV with python-control: ``report.md``, ``report.json``,
    figures (Fig. 11, Fig. 12, sampled-data analysis). Exits 1 if a claim fails.
``cpwalk bench [--out DIR] [--scenario NAME ...] [--controller NAME ...] [options]``
    The LIP walking benchmark of Sec. V-A (CPT, CPS, preview): CSVs, ``metrics.json``,
    figures, ``report.md``.
``cpwalk bench-speed``
    Speed of the in-process simulations (simulated seconds per wall second).
``cpwalk bench-perf [--out DIR] [--quick]``
    The performance suite: controller evaluation paths, macro steps of every co-simulation
    path, scaling; ``perf.md`` and ``perf.json``.
``cpwalk build [--out DIR] [--native [--fmi-version 2|3 ...] [--win64 auto|yes|no]]``
    Build and validate the FMUs (default ``build/fmus/``) and an ``.ssp`` per
    (controller, plant) system; ``--native``: also the native FMUs, FMI 2.0 into
    ``OUT/native`` (default) and/or FMI 3.0 into ``OUT/native3``, each folder with its SSPs;
    they also carry Windows DLLs when the mingw-w64 cross compiler is installed
    (``--win64 auto``), always (``yes``) or never (``no``).
``cpwalk biped [--out DIR] [--quick] [--no-push] [--no-render]``
    The benchmark on the multibody biped next to the LIP (Fig. 14 vs. Fig. 13): metrics,
    swing-leg impact, identified ZMP lag -> analysis -> LipPlant prediction, push recovery,
    GIF; ``report.md``, ``metrics.json``, figures, CSVs. Exits 1 if the biped falls with a
    controller at the default ZMP feedback.
``cpwalk render [--out DIR] [--controller cpt|cps|preview] [--camera NAME]``
    GIF and key-frame PNGs of the walking biped, rendered offscreen (EGL or OSMesa).
``cpwalk push-map [--out DIR] [--quick] [--plant P ...] [--controller C ...] [--adjustment A ...]``
``    [--workers N] [--scheduler ADDRESS]``
    Push-recovery maps: the largest survivable 0.1 s push over 8 directions x push onsets,
    per plant, controller and step adjustment, the cases on Dask (an embedded cluster, or any
    scheduler by address); ``push_map.md`` (table), ``push_map.json``, polar plots and heat
    maps.
``cpwalk cosim --controller cpt|cps|preview --plant lip|biped [options]``
    The benchmark through the FMUs with the fmpy master: CSV, ``metrics.json``, figures
    (``--fmi-version 3``: the native FMI 3.0 FMUs of ``FMU_DIR/native3``;
    ``--step-adjustment``, ``--contact-timing``: issue 10's step adjustment and touchdown
    timing; ``--torque-control``: the biped's torque-controlled balance).
``cpwalk campaign SPEC.toml --out DIR [--scheduler ADDRESS] [--workers N] [--resume]``
    A robustness campaign on Dask distributed (:mod:`verification.campaign`):
    ``results.parquet`` (one row per sample) and ``report.md`` with figures.

Errors in the arguments (unknown names, values out of range, impossible plans) are reported
before anything runs, with exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from cpmodel.errors import CPWalkError

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cpwalk",
        description="Capture Point walking control (Englsberger et al. 2011): model-based "
        "design with CasADi, python-control and FMI.",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    v = sub.add_parser("verify", help="analytic verification (eqs. 15-31, Figs. 11-12)")
    v.add_argument("--out", type=Path, default=Path("build/verify"), help="output directory")
    v.add_argument("--quick", action="store_true", help="smaller grid (for smoke tests)")

    b = sub.add_parser("bench", help="LIP walking benchmark (Sec. V-A, Fig. 13)")
    b.add_argument("--out", type=Path, default=Path("build/bench"), help="output directory")
    b.add_argument("--scenario", nargs="+", metavar="NAME", help="scenario names (default all)")
    b.add_argument("--controller", nargs="+", metavar="NAME",
                   help="controllers: cpt cps preview (default all)")  # fmt: skip
    b.add_argument("--zmp-lag", type=float, metavar="T",
                   help="add a 'custom' scenario with this ZMP lag [s]")  # fmt: skip
    b.add_argument("--com-bias", type=float, nargs=2, metavar=("X", "Y"),
                   help="add a 'custom' scenario with this COM bias [m]")  # fmt: skip
    b.add_argument("--plan", type=Path, metavar="FILE",
                   help="footstep plan (JSON or TOML, docs/footsteps.md) instead of the straight "
                        "plan of --n-steps/--step-length")  # fmt: skip
    b.add_argument("--n-steps", type=int, help="number of steps (default 5)")
    b.add_argument("--step-length", type=float, help="step length [m] (default 0.10)")
    b.add_argument("--step-time", type=float, help="step time [s] (default 0.8)")
    b.add_argument("--step-width", type=float, help="step width [m] (default 0.20)")
    b.add_argument("--dT", type=float, help="CPT dT [s] (default 0.05)")
    b.add_argument("--dT-min", type=float, help="CPS dT_min [s] (default 0.05)")
    b.add_argument("--eos-method", choices=("offset", "recursion"), help="ξ_eos placement")
    b.add_argument("--no-sweeps", action="store_true", help="skip the dT and lag sweeps")
    b.add_argument("--no-figures", action="store_true", help="skip the figures")
    b.add_argument("--quiet", action="store_true", help="no progress display")

    s = sub.add_parser("bench-speed", help="speed of the in-process simulations")
    s.add_argument("--repeat", type=int, default=5, help="timed repetitions per controller")

    pf = sub.add_parser("bench-perf", help="the performance suite (all evaluation paths)")
    pf.add_argument("--out", type=Path, default=Path("build/perf"), help="output directory")
    pf.add_argument("--quick", action="store_true", help="fewer repetitions, 1x/10x scaling")

    bu = sub.add_parser("build", help="build and validate the FMUs and SSP files")
    bu.add_argument("--out", type=Path, default=Path("build/fmus"), help="output directory")
    bu.add_argument("--native", action="store_true",
                    help="also build the Python-free native FMUs (CasADi-generated C) into "
                    "OUT/native (FMI 2.0) or OUT/native3 (FMI 3.0)")  # fmt: skip
    bu.add_argument("--fmi-version", type=int, nargs="+", choices=(2, 3), default=None,
                    metavar="{2,3}",
                    help="FMI version(s) of the native FMUs (default 2; `2 3` builds both)")
    bu.add_argument("--win64", choices=("auto", "yes", "no"), default="auto",
                    help="native FMUs: also cross-compile the Windows DLLs with mingw-w64 "
                    "(auto: if x86_64-w64-mingw32-gcc is installed)")  # fmt: skip

    bp = sub.add_parser("biped", help="multibody biped benchmark (Sec. V, Fig. 14 vs. 13)")
    bp.add_argument("--out", type=Path, default=Path("build/biped"), help="output directory")
    bp.add_argument("--quick", action="store_true", help="smoke-test size")
    bp.add_argument("--no-push", action="store_true", help="skip the push-recovery search")
    bp.add_argument("--no-render", action="store_true", help="skip the GIF and key frames")
    bp.add_argument("--push-map", action="store_true",
                    help="also the biped's push-recovery maps, position and torque control, "
                         "fixed and adjusted footholds (slow: 20-30 min)")
    bp.add_argument("--quiet", action="store_true", help="no progress display")

    pm = sub.add_parser("push-map", help="push-recovery maps (direction x onset)")
    pm.add_argument("--out", type=Path, default=Path("build/push_map"), help="output directory")
    pm.add_argument("--quick", action="store_true",
                    help="coarse search (4 grid points, 25 N tolerance)")
    pm.add_argument("--plant", nargs="+", default=["lip"],
                    choices=["lip", "biped", "biped-torque"],
                    help="plants (a biped simulation costs about 1 s)")
    pm.add_argument("--controller", nargs="+", default=["cpt", "cps"], choices=["cpt", "cps"])
    pm.add_argument("--adjustment", nargs="+", type=int, default=[0],
                    help="step_adjustment values (0 fixed footholds, 1 location, 2 + timing)")
    pm.add_argument("--onsets", nargs="+", type=float, default=None,
                    help="push onsets as fractions of the pushed step (default 0 .25 .5 .75)")
    pm.add_argument("--no-figures", action="store_true", help="skip the figures")
    pm.add_argument("--workers", type=int, default=None,
                    help="Dask workers of the embedded cluster (default: the cores; 1: this "
                         "process)")
    pm.add_argument("--scheduler", default=None,
                    help="address of a Dask scheduler (tcp://host:8786) to run the cases on")
    pm.add_argument("--quiet", action="store_true", help="no progress display")

    rd = sub.add_parser("render", help="GIF and key frames of the walking biped (offscreen)")
    rd.add_argument("--out", type=Path, default=Path("build/render"), help="output directory")
    rd.add_argument("--controller", default="cpt", choices=("cpt", "cps", "preview"))
    rd.add_argument("--camera", default="front_oblique", choices=("front_oblique", "side"))
    rd.add_argument("--plan", type=Path, metavar="FILE",
                    help="footstep plan (JSON or TOML, docs/footsteps.md; default: the "
                         "straight benchmark plan)")  # fmt: skip

    c = sub.add_parser("cosim", help="benchmark through the FMUs (fmpy master)")
    c.add_argument("--controller", required=True, choices=("cpt", "cps", "preview"))
    c.add_argument("--plant", default="lip", choices=("lip", "biped"))
    c.add_argument("--scenario", default="nominal", help="benchmark scenario (default nominal)")
    c.add_argument("--plan", type=Path, metavar="FILE",
                   help="footstep plan (JSON or TOML, docs/footsteps.md; default: the straight "
                        "benchmark plan)")  # fmt: skip
    c.add_argument("--zmp-lag", type=float, metavar="T", help="override the ZMP lag [s]")
    c.add_argument("--com-bias", type=float, nargs=2, metavar=("X", "Y"),
                   help="override the COM bias [m]")  # fmt: skip
    c.add_argument("--push", type=float, nargs=4, metavar=("FX", "FY", "T0", "DURATION"),
                   help="push force [N] from T0 for DURATION [s]")  # fmt: skip
    c.add_argument("--step-adjustment", default="fixed", choices=("fixed", "location", "timing"),
                   help="online step adjustment (CPT/CPS): fixed footholds (the paper, "
                        "default), the next foothold, or foothold and step time; with "
                        "--plant biped the biped's adjuster settings "
                        "(cpmodel.biped.BIPED_ADJUST_PARAMETERS)")  # fmt: skip
    c.add_argument("--torque-control", action="store_true",
                   help="the biped balances by torque control of its stance legs (the "
                        "BipedPlant parameter torque_control; --plant biped only)")  # fmt: skip
    c.add_argument("--contact-timing", action="store_true",
                   help="end or hold each step at the biped's measured touchdown "
                        "(contact_left/right; --plant biped only)")  # fmt: skip
    c.add_argument("--com-noise", type=float, metavar="STD", default=0.0,
                   help="measurement noise on the COM the controller reads, std per axis [m]")
    c.add_argument("--com-vel-noise", type=float, metavar="STD", default=0.0,
                   help="measurement noise on the COM velocity, std per axis [m/s]")
    c.add_argument("--noise-seed", type=int, metavar="N", default=0,
                   help="seed of the noise (cpmodel.perturbed.measurement_noise; default 0)")
    c.add_argument("--control-delay", type=int, metavar="K", default=0,
                   help="computation delay: every command reaches the plant K periods late")
    c.add_argument("--extra-time", type=float, metavar="T", default=0.0,
                   help="simulate T s past the plan's end (default 0)")
    c.add_argument("--ordering", default="gauss-seidel", choices=("gauss-seidel", "jacobi"))
    c.add_argument("--fmu-dir", type=Path, default=Path("build/fmus"),
                   help="where the FMUs are (built there if missing)")  # fmt: skip
    c.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                   help="3: the native FMI 3.0 FMUs in FMU_DIR/native3 (built there if "
                        "missing); 2 (default): the FMUs in FMU_DIR")
    c.add_argument("--out", type=Path, default=Path("build/cosim"), help="output directory")
    c.add_argument("--quiet", action="store_true", help="no progress display")

    cg = sub.add_parser("campaign", help="robustness campaign on Dask (results.parquet, "
                        "report.md)")  # fmt: skip
    cg.add_argument("spec", type=Path, metavar="SPEC.toml", help="campaign specification")
    cg.add_argument("--out", type=Path, required=True, help="campaign directory")
    cg.add_argument("--scheduler", metavar="ADDRESS",
                    help="a Dask scheduler (tcp://host:8786); default: an embedded "
                    "LocalCluster")  # fmt: skip
    cg.add_argument("--workers", type=int, metavar="N",
                    help="workers of the embedded cluster (default: the cores)")  # fmt: skip
    cg.add_argument("--resume", action="store_true", help="run only the missing samples")
    cg.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _cmd_campaign(args: argparse.Namespace) -> int:
    from cpmodel.errors import InvalidParameterError
    from verification.campaign import load_spec, run_campaign

    spec = load_spec(args.spec)  # every spec error before anything runs (exit 2)
    if args.workers is not None and args.workers < 1:
        raise InvalidParameterError("--workers", args.workers, "an integer >= 1")
    run = run_campaign(spec, args.out, scheduler=args.scheduler, workers=args.workers,
                       resume=args.resume, progress=not args.quiet)  # fmt: skip
    print(f"cpwalk campaign: {run.ran} samples run in {run.wall_time:.1f} s "
          f"({run.ran / run.wall_time if run.wall_time > 0 else 0:.1f} samples/s on "
          f"{run.workers} workers); {run.out / 'results.parquet'}, {run.out / 'report.md'}")
    return 0


def _plan_from_args(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from cpmodel.errors import InvalidParameterError
    from cpmodel.footsteps import FootstepPlan
    from cpmodel.gait import GaitParameters, GaitPlan, default_gait

    keys = {
        "n_steps": args.n_steps,
        "step_length": args.step_length,
        "step_time": args.step_time,
        "step_width": args.step_width,
        "dT": args.dT,
        "dT_min": args.dT_min,
        "eos_method": args.eos_method,
    }
    given = {k: v for k, v in keys.items() if v is not None}
    if args.plan is None:
        return default_gait(**given)
    for name in ("n_steps", "step_length"):
        if name in given:
            raise InvalidParameterError(f"--{name.replace('_', '-')}", given[name],
                                        "omitted with --plan", "the plan has its own steps")
    return GaitPlan.from_footsteps(FootstepPlan.from_file(args.plan), GaitParameters(**given))


def _cmd_verify(args: argparse.Namespace) -> int:
    from verification.verify import run_verify

    result = run_verify(args.out, quick=args.quick)
    n_fail = len(result.failed)
    print(f"cpwalk verify: {len(result.claims) - n_fail} of {len(result.claims)} claims pass; "
          f"report in {args.out / 'report.md'}")  # fmt: skip
    for c in result.failed:
        print(f"  FAIL {c.claim_id} ({c.reference}): computed {c.computed} vs {c.analytic}")
    return 0 if result.passed else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    from verification.benchmark import check_controllers, run_benchmark
    from verification.scenarios import Scenario, get_scenario

    plan = _plan_from_args(args)
    for name in args.scenario or []:
        get_scenario(name)
    check_controllers(args.controller or [])
    custom = None
    if args.zmp_lag is not None or args.com_bias is not None:
        custom = Scenario(
            "custom",
            "from the command line",
            zmp_lag=args.zmp_lag or 0.0,
            com_bias=tuple(args.com_bias) if args.com_bias else (0.0, 0.0),
        )
        custom.plant(plan.params.com_height, plan.params.gravity)  # validates the values
    res = run_benchmark(
        args.out,
        scenarios=args.scenario,
        controllers=args.controller,
        plan=plan,
        sweeps=not args.no_sweeps,
        figures=not args.no_figures,
        progress=not args.quiet,
        custom=custom,
    )
    print(f"cpwalk bench: {len(res.runs)} runs; report in {args.out / 'report.md'}")
    for c in sorted({k[0] for k in res.timings}):
        print(f"  {c}: {res.realtime_factor(c):.0f}x real time")
    return 0


def _cmd_bench_speed(args: argparse.Namespace) -> int:
    from verification.speed import run_speed_benchmark

    run_speed_benchmark(repeat=args.repeat)
    return 0


def _cmd_bench_perf(args: argparse.Namespace) -> int:
    from verification.perf import run_perf

    run_perf(args.out, quick=args.quick)
    return 0


def _cmd_build(args: argparse.Namespace) -> int:
    from cpmodel.errors import InvalidParameterError
    from fmu.build import build_fmus
    from fmu.systems import write_system_ssps

    if args.fmi_version is not None and not args.native:
        raise InvalidParameterError("--fmi-version", args.fmi_version, "used with --native",
                                    "it selects the version of the native FMUs")  # fmt: skip
    if args.win64 != "auto" and not args.native:
        raise InvalidParameterError("--win64", args.win64, "used with --native",
                                    "it selects the Windows DLLs of the native FMUs")  # fmt: skip
    fmus = build_fmus(args.out)
    for model, path in fmus.items():
        print(f"  {model}: {path} (validated)")
    for path in write_system_ssps(args.out, fmus):
        print(f"  SSP: {path}")
    n = len(fmus)
    for version in sorted(set(args.fmi_version or [2])) if args.native else []:
        from fmpy.validation import validate_fmu

        from fmu.native_build import build_native_fmus, native_dir

        win64 = {"auto": None, "yes": True, "no": False}[args.win64]
        native = build_native_fmus(args.out, fmi_version=version, win64=win64)
        for model, path in native.items():
            problems = validate_fmu(str(path))
            if problems:
                raise InvalidParameterError(f"{model}.fmu", str(path), "a valid FMU",
                                            "; ".join(problems))  # fmt: skip
            print(f"  native FMI {version}.0 {model}: {path} (validated)")
            n += 1
        for path in write_system_ssps(native_dir(args.out, version), native):
            print(f"  SSP: {path}")
    print(f"cpwalk build: {n} FMUs in {args.out}")
    return 0


def _cmd_cosim(args: argparse.Namespace) -> int:
    import json
    from dataclasses import replace

    from cpmodel.errors import InvalidParameterError
    from cpmodel.footsteps import FootstepPlan
    from cpmodel.gait import GaitParameters, GaitPlan
    from cpmodel.simulation import PushProfile
    from fmu.build import build_fmus
    from fmu.cosim import run_cosim
    from verification.bench_figures import plot_fig13, plot_top_view
    from verification.metrics import compute_metrics
    from verification.scenarios import get_scenario

    if args.contact_timing and args.plant != "biped":
        raise InvalidParameterError("--contact-timing", True, "used with --plant biped",
                                    "the LIP has no touchdown outputs, so every step would "
                                    "be held")  # fmt: skip
    if args.controller == "preview" and (args.step_adjustment != "fixed" or args.contact_timing):
        raise InvalidParameterError("--controller", args.controller, "cpt or cps with "
                                    "--step-adjustment or --contact-timing",
                                    "the preview controller walks fixed footholds")  # fmt: skip
    gait = GaitParameters(step_adjustment=args.step_adjustment,
                          contact_timing="contact" if args.contact_timing else "plan")
    if args.plant == "biped":
        from cpmodel.biped import biped_gait

        gait = biped_gait(gait)
    plan = GaitPlan.from_parameters(gait)
    if args.plan is not None:
        plan = GaitPlan.from_footsteps(FootstepPlan.from_file(args.plan), gait)
    sc = get_scenario(args.scenario)
    if args.zmp_lag is not None:
        sc = replace(sc, zmp_lag=args.zmp_lag)
    if args.com_bias is not None:
        sc = replace(sc, com_bias=tuple(args.com_bias))
    if args.push is not None:
        fx, fy, t0, dur = args.push
        sc = replace(sc, push=PushProfile((fx, fy), t0, dur))
    plant = sc.plant(plan.params.com_height, plan.params.gravity)  # validates T and bias
    from cpmodel.perturbed import PlantPerturbation

    perturbation = PlantPerturbation(com_noise_std=args.com_noise,
                                     com_vel_noise_std=args.com_vel_noise,
                                     noise_seed=args.noise_seed,
                                     control_delay=args.control_delay)  # validates the ranges
    from verification.campaign.spec import MAX_EXTRA_TIME

    if not (0.0 <= args.extra_time <= MAX_EXTRA_TIME):
        raise InvalidParameterError("--extra-time", args.extra_time,
                                    f"in [0, {MAX_EXTRA_TIME:g}] s")  # fmt: skip
    plant_fmu = "LipPlant"
    if args.plant == "biped":
        from cpmodel.biped import BipedParameters

        if sc.zmp_lag != 0.0:
            raise InvalidParameterError("zmp_lag", sc.zmp_lag, "0 with --plant biped",
                                        "the biped's ZMP lag is its own dynamics")  # fmt: skip
        plant = BipedParameters.for_plan(plan, com_bias=sc.com_bias,
                                         torque_control=args.torque_control)  # fmt: skip
        plant_fmu = "BipedPlant"
    elif args.torque_control:
        raise InvalidParameterError("--torque-control", True, "used with --plant biped",
                                    "the LIP has no legs")  # fmt: skip
    needed = ("CapturePointController" if args.controller != "preview" else "PreviewController",
              plant_fmu)  # fmt: skip
    fmu_dir = args.fmu_dir
    if args.fmi_version == 3:
        from fmu.native_build import build_native_fmus, native_dir

        fmu_dir = native_dir(args.fmu_dir, 3)
        if not all((fmu_dir / f"{m}.fmu").is_file() for m in needed):
            print(f"building the native FMI 3.0 FMUs into {fmu_dir}")
            build_native_fmus(args.fmu_dir, needed, fmi_version=3)
    elif not all((fmu_dir / f"{m}.fmu").is_file() for m in needed):
        print(f"building the FMUs into {fmu_dir}")
        build_fmus(fmu_dir)
    res = run_cosim(args.controller, fmu_dir, plan=plan, plant=plant, push=sc.push,
                    plant_name=args.plant, ordering=args.ordering, progress=not args.quiet,
                    extra_time=args.extra_time, perturbation=perturbation)  # fmt: skip
    out = args.out
    tag = f"{args.controller}_{args.plant}_{sc.name}"
    csv_path = res.to_csv(out / f"{tag}.csv")
    m = compute_metrics(res)
    (out / "metrics.json").write_text(json.dumps({tag: m.to_dict()}, indent=2))
    plot_fig13({args.controller: res}, f"co-simulation {tag} ({args.ordering})",
               out / f"fig13_{tag}.png")  # fmt: skip
    plot_top_view({args.controller: res}, f"top view {tag}", out / f"top_{tag}.png")
    print(f"cpwalk cosim: {csv_path}; max CP error {1e3 * m.max_cp_error:.2f} mm, final COM "
          f"error {1e3 * m.final_com_error:.2f} mm")  # fmt: skip
    return 0


def _cmd_biped(args: argparse.Namespace) -> int:
    import time

    from verification.biped.bench import run_biped_bench
    from verification.biped.push import ADJUSTMENT_LABELS

    t0 = time.perf_counter()
    res = run_biped_bench(args.out, quick=args.quick, push=not args.no_push,
                          render=not args.no_render, progress=not args.quiet,
                          push_map=args.push_map)  # fmt: skip
    print(f"cpwalk biped: report in {args.out / 'report.md'} ({time.perf_counter() - t0:.0f} s)")
    for x in res.lags:
        print(f"  {x.controller} k_z={x.zmp_feedback:g}: ZMP lag T = {1e3 * x.fit.T:.3f} ms, "
              f"r2 = {x.fit.r_squared:.4f}, dT_crit = {1e3 * x.dT_crit:.2f} ms")  # fmt: skip
    for p in res.pushes:
        print(f"  push {p.controller}/{p.case}: survives {p.force:.1f} N for {p.duration:g} s")
    for p in res.pushes_stepping:
        print(f"  push {p.controller}/{p.case}, torque control, "
              f"{ADJUSTMENT_LABELS[p.step_adjustment]}: "
              f"survives {p.force:.1f} N for {p.duration:g} s")
    if res.render is not None:
        print(f"  render: {res.render.gif}")
    fell = [c for c, ex in res.biped_extras.items() if ex["fallen"]]
    for c in fell:
        print(f"  FAIL: the biped fell with {c} at the default ZMP feedback")
    return 1 if fell else 0


def _cmd_push_map(args: argparse.Namespace) -> int:
    import time
    from functools import partial

    from cpmodel.gait import GaitPlan
    from verification.campaign.dask_map import dask_map
    from verification.push_map import (
        ONSETS,
        PushMapSettings,
        adjusted_plan,
        push_map,
        push_map_cases,
        write_push_map,
    )

    settings = PushMapSettings(n_grid=4, tolerance=25.0) if args.quick else PushMapSettings()
    plan = GaitPlan.from_parameters(settings.gait)
    for a in args.adjustment:  # refuse unknown / unavailable adjustments before running
        adjusted_plan(plan, a)
    cases = push_map_cases(args.plant, args.controller, args.adjustment,
                           onsets=ONSETS if args.onsets is None else args.onsets)  # fmt: skip
    t0 = time.perf_counter()
    run_on = partial(dask_map, workers=args.workers, scheduler=args.scheduler,
                     progress=not args.quiet, desc="push map")  # fmt: skip
    pm = push_map(cases, settings, map_fn=run_on)
    path = write_push_map(pm, args.out, figures=not args.no_figures)
    print(f"cpwalk push-map: {len(cases)} cases in {time.perf_counter() - t0:.1f} s; "
          f"report in {path}")  # fmt: skip
    for g in pm.groups():
        _, _, f = pm.grid(g)
        print(f"  {g[0]} {g[1]} adj={g[2]}: {f.min():.0f} .. {f.max():.0f} N")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    from cpmodel.biped import simulate_biped
    from cpmodel.footsteps import FootstepPlan
    from cpmodel.gait import GaitPlan, default_gait
    from verification.biped.render import render_biped

    plan = (default_gait() if args.plan is None
            else GaitPlan.from_footsteps(FootstepPlan.from_file(args.plan)))  # fmt: skip
    run = simulate_biped(plan, args.controller, extra_time=1.0)
    out = render_biped(run, args.out, camera=args.camera)
    print(f"cpwalk render: {out.gif} ({out.n_frames} frames, {out.backend}); key frames:")
    for p in out.key_frames:
        print(f"  {p}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cpwalk`` console script."""
    args = _parser().parse_args(argv)
    handlers = {"verify": _cmd_verify, "bench": _cmd_bench, "bench-speed": _cmd_bench_speed,
                "bench-perf": _cmd_bench_perf, "build": _cmd_build,
                "cosim": _cmd_cosim, "biped": _cmd_biped, "render": _cmd_render,
                "push-map": _cmd_push_map, "campaign": _cmd_campaign}  # fmt: skip
    try:
        return handlers[args.command](args)
    except CPWalkError as exc:
        print(f"cpwalk {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
