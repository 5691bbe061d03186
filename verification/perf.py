"""The performance suite: every evaluation path measured in one run on this machine.

``cpwalk bench-perf [--out DIR] [--quick]`` measures and writes ``perf.md`` (a table for the
report) and ``perf.json``:

1. one controller evaluation (``cp_controller``, the whole CPT/CPS control period, plan included):
   a plain CasADi ``Function`` call from Python, the same Function through its buffer
   (:class:`~cpmodel.fast.BufferedFunction`), and the generated C through ctypes
   (:class:`~cpmodel.codegen.CtypesFunction`);
2. one co-simulation macro step and the real-time factor of the benchmark walk: the
   in-process fast path (compiled chunked horizon), the pythonfmu pair and the native pair
   through the fmpy master (compiled stepping loop and Python loop), and the native pair in
   libcosim (libcosimpy) when its runner is available;
3. the biped co-simulation (controller FMU + ``BipedPlant``), pythonfmu and native
   controller with the pythonfmu plant, and the all-native pair with its period broken down
   (:mod:`verification.biped.speed`: MuJoCo's steps, IK, estimator, the rest);
4. scaling: wall time against simulated duration (1x, 10x, 100x the benchmark) for the
   in-process fast path and the native pair, with the ratio wall/simulated, which is flat
   for a linear cost;
5. campaigns (:mod:`verification.campaign.bench`): walks per second in-process and through
   the native FMUs on one core, the per-period cost breakdown, and 2 vs 1 Dask workers
   (group ``campaign``: the "x real time" column holds walks per second there);
6. the controller period of the generated code (:func:`period_rows`), ns per period over the
   inputs of the benchmark walk, from a C driver (one loop over the walk's periods per
   Function, built with :func:`~cpmodel.codegen.compile_source`): the whole period before
   (one SX graph: every case of the projection and the polygon's edges every period) and
   after (the projection's outside cases in a short-circuit branch, the edges once per
   phase), checked bit for bit, and its parts (targets, swing feet, eqs. 7 and 12, the
   projection's edges / inside test / outside cases, the plant);
7. the in-process walk (:func:`walk_rows`): the compiled loop with the body before and after,
   on the same inputs (records compared bit for bit), and the whole :func:`simulate_cp`
   call, CPT and CPS.

8. the native controller's model cost per ``fmi2DoStep`` (:func:`controller_step_rows`):
   ``cp_controller`` (advance, step adjustment, period) timed period by period over the
   benchmark walk and a walk with step adjustment and a push: median and worst period, and
   the plan advance alone, warm.

A separate callgrind count of the native CPT + LipPlant pair in the C host (``tests/c_host``,
benchmark walk, 2026-12-17, after the FMU core's checks became inline fast paths): per control
period ~3130 instructions in the two ``fmi2DoStep`` calls, of which the controller's period
(``compute``) ~2570, its output function ``cp_control_output`` ~1990 and that function's
targets (``cp_period_targets``) ~1300; ~500 more for ``fmi2GetReal`` of every output of both
FMUs and ~240 for ``fmi2SetReal`` of the inputs (27.1M instructions in all FMI calls of the
walk, 31.7M before the inline checks).

A machine reference (a fixed pure-Python loop, :func:`_machine_row`) is timed at the start
and at the end: this machine is shared and its speed drifts by ~2x between quiet and busy
phases, so compare that row before comparing the absolute times of two runs.

Groups 6 and 7 measure CPU time of the calling thread (not wall time) and take the minimum
over interleaved rounds: the machine is shared, and a descheduled thread is not the code's
cost.

Only ratios measured in the same run mean anything: absolute times drift on a shared machine.
There are no thresholds here; the targets of the issues are printed next to the numbers.
"""

from __future__ import annotations

import json
import tempfile
import time
import timeit
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from cpmodel.codegen import CtypesFunction, compile_source
from cpmodel.cp_control import ControlMode, build_cp_control_law, build_cps_dT
from cpmodel.cp_system import (
    DERIVED_FIELDS,
    RECORD_FIELDS,
    build_cp_control_output,
    build_cp_controller,
    build_cp_controller_step,
    build_cp_period_targets,
    build_cp_plan_advance,
    build_cp_plan_init,
    build_swing_feet,
    layout,
    plan_row_index,
)
from cpmodel.fast import BufferedFunction
from cpmodel.gait import (
    GaitParameters,
    GaitPlan,
    controller_parameter_values,
    default_gait,
    initial_window,
    parameter_vector,
)
from cpmodel.lip import build_capture_point
from cpmodel.plant import LipPlant, LipPlantParameters, build_lip_plant_output, build_lip_plant_step
from cpmodel.projection import (
    build_polygon_edges,
    build_projection,
    build_projection_inside,
    build_projection_outside,
)
from cpmodel.simulation import PushProfile, build_cp_closed_loop_body, cp_event_loop, simulate_cp

__all__ = ["PerfRow", "controller_step_rows", "period_rows", "run_perf", "walk_rows"]


@dataclass(frozen=True)
class PerfRow:
    """One measurement."""

    group: str
    name: str
    us_per_call: float
    realtime_factor: float | None = None
    note: str = ""


def _median(fn: Callable[[], object], repeat: int, number: int = 1) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return float(np.median(times))


def _controller_rows(repeat: int) -> list[PerfRow]:
    f = build_cp_controller()
    plan = default_gait()
    x = plan.phase_states[2]
    p = parameter_vector(controller_parameter_values(plan.params))
    values = {"x": x, "t": [plan.phases[2].t_start + 0.3], "com": [0.1, -0.02],
              "com_vel": [0.2, -0.1], "p": p, "next_record": plan.next_record(2)}  # fmt: skip
    args = [np.asarray(values[f.name_in(i)], dtype=float) for i in range(f.n_in())]
    dm = [ca.DM(a) for a in args]
    buf = BufferedFunction(f)
    cfn = CtypesFunction(f)
    for i, a in enumerate(args):
        buf.inputs[i][:] = a
        cfn.inputs[i][:] = a
    buf.evaluate()
    cfn.evaluate()
    same = all(np.array_equal(x, y) for x, y in zip(buf.outputs, cfn.outputs, strict=True))
    n = 2000
    return [
        PerfRow("controller evaluation (cp_controller, one period)",
                "CasADi Function call (DM arguments)", 1e6 * _median(lambda: f(*dm), repeat, 200)),
        PerfRow("controller evaluation (cp_controller, one period)", "Function.buffer()",
                1e6 * _median(buf.evaluate, repeat, n)),
        PerfRow("controller evaluation (cp_controller, one period)",
                "generated C through ctypes", 1e6 * _median(cfn.evaluate, repeat, n),
                note="identical outputs to the buffer" if same else "OUTPUTS DIFFER"),
    ]  # fmt: skip


def _inprocess_rows(repeat: int) -> list[PerfRow]:
    """The in-process CPT walk: the controller system F (plan state in the compiled horizon)
    next to the law with the plan's targets sampled beforehand (the path before F)."""
    plan = default_gait()
    plant = LipPlantParameters()
    steps = round(plan.duration / plant.Ts) + 1
    t = plan.time_grid(plant.Ts)
    tg = plan.controller_targets(t, ControlMode.CPT)

    def targets(_t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return tg.cp_desired, tg.dT

    rows = []
    for name, fn in (
        ("in-process: cp_controller (F) + LIP, compiled horizon",
         lambda: simulate_cp(plan, ControlMode.CPT, plant=plant)),
        ("in-process: law + projection on pre-sampled plan targets (before F)",
         lambda: simulate_cp(plan, ControlMode.CPT, plant=plant, targets=targets)),
    ):  # fmt: skip
        wall = _median(fn, repeat)
        rows.append(PerfRow("macro step (CPT + LIP, 1 ms)", name, 1e6 * wall / steps,
                            plan.duration / wall))  # fmt: skip
    return rows


def _cosim_row(name: str, fmu_dir: Path, loop: str, repeat: int, extra: float = 0.0) -> PerfRow:
    from fmu.cosim import build_system

    plan = default_gait()
    plant = LipPlantParameters()
    steps = round((plan.duration + extra) / plant.Ts) + 1

    walls = []
    for _ in range(repeat + 1):  # the first run warms caches (compilation, imports)
        sim = build_system("cpt", fmu_dir, plan=plan, plant=plant)  # extracts the FMUs
        try:
            t0 = time.perf_counter()
            sim.run(plan.duration + extra, loop=loop)  # type: ignore[arg-type]
            walls.append(time.perf_counter() - t0)
        finally:
            sim.close()
    wall = float(np.median(walls[1:]))
    return PerfRow("macro step (CPT + LIP, 1 ms)", name, 1e6 * wall / steps,
                   (plan.duration + extra) / wall,
                   note=f"{steps} steps, incl. instantiation and initialisation")  # fmt: skip


def _breakdown_rows(fmu_dir: Path, label: str, repeat: int) -> list[PerfRow]:
    """Cost of the single FMI calls of a macro step (controller and plant instances)."""
    from fmu.master import FmuInstance, RawFmi2Calls, ValueBatch

    rows = []
    for model in ("CapturePointController", "LipPlant"):
        inst = FmuInstance(model, fmu_dir / f"{model}.fmu")
        inst.instantiate()
        inst.enter_initialization()
        inst.exit_initialization()
        try:
            raw = RawFmi2Calls(inst)
            outs = [v.valueReference for v in inst.variables.values()
                    if v.causality == "output" and v.type == "Real"]  # fmt: skip
            ins = [v.valueReference for v in inst.variables.values()
                   if v.causality == "input" and v.type == "Real"]  # fmt: skip
            get_b, set_b = ValueBatch(raw, "Real", outs), ValueBatch(raw, "Real", ins)
            get_b.read()
            state = {"t": 0.0}

            def step(raw: RawFmi2Calls = raw, state: dict = state) -> None:  # type: ignore[type-arg]
                raw.do_step(state["t"], 1e-3)
                state["t"] += 1e-3

            n = 1000
            rows += [
                PerfRow(f"FMI call cost ({label})", f"{model}: fmi2DoStep",
                        1e6 * _median(step, repeat, n)),
                PerfRow(f"FMI call cost ({label})", f"{model}: fmi2GetReal of {len(outs)} outputs",
                        1e6 * _median(get_b.read, repeat, n)),
                PerfRow(f"FMI call cost ({label})", f"{model}: fmi2SetReal of {len(ins)} inputs",
                        1e6 * _median(set_b.write, repeat, n)),
            ]  # fmt: skip
        finally:
            inst.close()
    return rows


def _biped_rows(fmu_dir: Path, native_dir: Path) -> list[PerfRow]:
    """Controller FMU + BipedPlant FMU through the master (compiled loop), one walk each."""
    import shutil

    from cpmodel.biped import BipedParameters
    from fmu.cosim import run_cosim

    plan = default_gait()
    bp = BipedParameters.for_plan(plan)
    mixed = native_dir / "with_biped"
    mixed.mkdir(exist_ok=True)
    shutil.copy(native_dir / "CapturePointController.fmu", mixed / "CapturePointController.fmu")
    shutil.copy(fmu_dir / "BipedPlant.fmu", mixed / "BipedPlant.fmu")
    rows = []
    for name, controller, where in (
        ("CPT (pythonfmu) + BipedPlant", "cpt", fmu_dir),
        ("preview (pythonfmu) + BipedPlant", "preview", fmu_dir),
        ("CPT (native) + BipedPlant (pythonfmu)", "cpt", mixed),
    ):
        t0 = time.perf_counter()
        res = run_cosim(controller, where, plan=plan, plant=bp, plant_name="biped")
        wall = time.perf_counter() - t0
        steps = len(res.time)
        rows.append(PerfRow("macro step (controller + MuJoCo biped, 1 ms)", name,
                            1e6 * wall / steps, plan.duration / wall,
                            note="incl. instantiation, settling and initialisation"))  # fmt: skip
    return rows


def _native_biped_rows(native_dir: Path, rounds: int) -> list[PerfRow]:
    """The native pair (controller + BipedPlant, no Python) through the compiled master, and
    the plant's period broken down by the C profile of a replay
    (:func:`verification.biped.speed.measure_native_biped`)."""
    from verification.biped.speed import measure_native_biped

    rows = []
    for r in measure_native_biped(native_dir, rounds=rounds):
        name = f"{r.controller.upper()} (native) + BipedPlant (native)"
        rows.append(PerfRow("native biped period (1 ms)", name, r.cosim_us, r.real_time_factor,
                            note=(f"{r.ratio_to_mujoco:.2f}x MuJoCo's steps alone "
                                  f"({r.mujoco_us:.1f} us; target <= 1.3x, >= 30x real time); "
                                  f"IK {r.ik_us:.1f}, estimator {r.estimator_us:.1f}, whole "
                                  f"plant {r.plant_us:.1f} us; replay equal: "
                                  f"{r.max_com_difference == 0.0}")))  # fmt: skip
    return rows


def _libcosim_row(native_dir: Path, repeat: int) -> PerfRow | None:
    try:
        from fmu.libcosim import run_ssp_libcosim
    except ImportError:
        return None
    from fmu.ssp import write_ssp
    from fmu.systems import connections_by_name, system_components

    fmus = {m: native_dir / f"{m}.fmu" for m in ("CapturePointController", "LipPlant")}
    comps = system_components("cpt", fmus)
    ssp = write_ssp(native_dir / "ssp" / "cpt_lip.ssp", "cpt_lip", comps,
                    connections_by_name({c.name: c.fmu for c in comps}), stop_time=8.0)  # fmt: skip
    plan = default_gait()
    stop = plan.duration
    steps = round(stop / 0.001)
    wall = _median(lambda: run_ssp_libcosim(ssp, stop, 0.001, [("plant", "com_x")]), repeat)
    return PerfRow("macro step (CPT + LIP, 1 ms)", "native pair in libcosim (SSP)",
                   1e6 * wall / steps, stop / wall,
                   note="Jacobi (libcosim's fixed step)")  # fmt: skip


def _scaling_rows(native_dir: Path, factors: tuple[int, ...]) -> list[PerfRow]:
    from fmu.cosim import build_system

    plan = default_gait()
    rows = []
    for k in factors:
        extra = (k - 1) * plan.duration
        # median of 3 warm runs: the first run of a size pays the page faults of its arrays
        wall = _median(lambda e=extra: simulate_cp(plan, ControlMode.CPT, extra_time=e), 3)
        sim_t = plan.duration + extra
        rows.append(PerfRow("scaling", f"in-process fast path, {k}x", 1e6 * wall / (sim_t / 1e-3),
                            sim_t / wall, note=f"wall {wall:.3f} s for {sim_t:.1f} s"))  # fmt: skip
        walls = []
        for _ in range(3):
            sim = build_system("cpt", native_dir, plan=plan, plant=LipPlantParameters())
            sim.recorded = sim.recorded[:1]  # scaling: one column keeps memory flat
            t0 = time.perf_counter()
            try:
                sim.run(sim_t, loop="compiled")
            finally:
                sim.close()
            walls.append(time.perf_counter() - t0)
        wall = float(np.median(walls))
        rows.append(PerfRow("scaling", f"native pair, compiled loop, {k}x",
                            1e6 * wall / (sim_t / 1e-3), sim_t / wall,
                            note=f"wall {wall:.3f} s for {sim_t:.1f} s"))  # fmt: skip
    return rows


def _campaign_rows(quick: bool) -> list[PerfRow]:
    """Campaign throughput (:mod:`verification.campaign.bench`): walks per second in the
    "x real time" column, µs per control period in the first."""
    from verification.campaign.bench import measure_campaigns

    return [PerfRow("campaign", m.name, m.us_per_period, m.walks_per_s, m.note)
            for m in measure_campaigns(quick=quick)]  # fmt: skip


def run_perf(out_dir: str | Path, *, quick: bool = False, verbose: bool = True) -> list[PerfRow]:
    """Measure everything, write ``perf.md`` and ``perf.json`` into ``out_dir``."""
    from fmu.build import build_fmus
    from fmu.native_build import build_native_fmus

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    repeat = 3 if quick else 5
    fmu_dir = out / "fmus"
    build_fmus(fmu_dir, ["CapturePointController", "PreviewController", "LipPlant",
                         "BipedPlant"])  # fmt: skip
    build_native_fmus(fmu_dir)
    native = fmu_dir / "native"
    rows = [_machine_row("at the start")]
    rows += _controller_rows(repeat)
    rows += _inprocess_rows(repeat)
    rows.append(_cosim_row("pythonfmu pair, fmpy master, compiled loop", fmu_dir, "compiled",
                           repeat))  # fmt: skip
    rows.append(_cosim_row("pythonfmu pair, fmpy master, Python loop", fmu_dir, "python",
                           max(1, repeat - 2)))  # fmt: skip
    rows.append(_cosim_row("native pair, fmpy master, compiled loop", native, "compiled", repeat))
    rows.append(_cosim_row("native pair, fmpy master, Python loop", native, "python", repeat))
    rows += _breakdown_rows(fmu_dir, "pythonfmu", repeat)
    rows += _breakdown_rows(native, "native", repeat)
    lc = _libcosim_row(native, repeat)
    if lc is not None:
        rows.append(lc)
    rows += _biped_rows(fmu_dir, native)
    rows += _native_biped_rows(native, 2 if quick else 5)
    rows += _scaling_rows(native, (1, 10) if quick else (1, 10, 100))
    rows += _campaign_rows(quick)
    rows += period_rows(repeat)
    rows += walk_rows(repeat)
    rows += controller_step_rows(repeat)
    rows += fmu_step_rows(native, repeat)
    rows.append(_machine_row("at the end"))
    _write(out, rows)
    if verbose:
        print((out / "perf.md").read_text())
    return rows


def _machine_row(when: str) -> PerfRow:
    """The machine's speed now: a fixed pure-Python loop (3e6 additions), the best of 3. On a
    shared machine it drifts (by ~2x here between quiet and busy phases); compare it between
    runs before comparing their absolute times."""
    from verification.campaign.bench import _spin

    best = min(timeit.repeat(lambda: _spin(3_000_000), number=1, repeat=3))
    return PerfRow("machine reference (pure-Python loop, 3e6 additions)", when, 1e6 * best,
                   note="lower is a faster machine phase")


def _write(out: Path, rows: list[PerfRow]) -> None:
    by = {r.name: r for r in rows}
    lines = ["# cpwalk performance (this machine, one run)", "",
             "| group | configuration | µs per call / macro step | x real time | note |",
             "|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        rtf = "–" if r.realtime_factor is None else f"{r.realtime_factor:.0f}"
        lines.append(f"| {r.group} | {r.name} | {r.us_per_call:.3f} | {rtf} | {r.note} |")
    py = by.get("pythonfmu pair, fmpy master, compiled loop")
    nat = by.get("native pair, fmpy master, compiled loop")
    lines += ["", "Targets of the issues, against this run:", ""]
    if py:
        lines.append(f"- pythonfmu pair >= 25x real time: {py.realtime_factor:.0f}x")
    if nat:
        lines.append(f"- native pair >= 200x real time and <= 5 µs per macro step: "
                     f"{nat.realtime_factor:.0f}x, {nat.us_per_call:.2f} µs")  # fmt: skip
    if py and nat:
        lines.append(f"- native pair >= 4x faster than the pythonfmu pair: "
                     f"{py.us_per_call / nat.us_per_call:.0f}x")  # fmt: skip
    bip = by.get("CPT (pythonfmu) + BipedPlant")
    if bip:
        lines.append(f"- controller FMU + BipedPlant >= 3x real time: {bip.realtime_factor:.1f}x "
                     "(CPT)")  # fmt: skip
    ip = by.get("in-process: cp_controller (F) + LIP, compiled horizon")
    before = by.get("in-process: law + projection on pre-sampled plan targets (before F)")
    if ip:
        lines.append(f"- in-process CPT >= 500x real time: {ip.realtime_factor:.0f}x")
    if ip and before:
        lines.append(f"- in-process CPT with the plan inside F vs. the pre-sampled plan "
                     f"(the path before F), same run: {ip.us_per_call / before.us_per_call:.2f}"
                     "x the time per macro step")  # fmt: skip
    period = {m: (by.get(f"{m}: whole period (cp_control_output), before: branch-free SX, "
                         "edges every period"),
                  by.get(f"{m}: whole period (cp_control_output), after: outside cases in a "
                         "branch, edges per phase")) for m in ("CPT", "CPS")}  # fmt: skip
    for m, (pb, pa) in period.items():
        if pb and pa:
            lines.append(f"- {m} control period in generated C, before -> after the projection "
                         f"branch: {pb.us_per_call:.0f} -> {pa.us_per_call:.0f} ns "
                         f"({pb.us_per_call / pa.us_per_call:.2f}x; the campaign moonshot "
                         "of 1000 walks/s is ~150 ns per period for everything)")  # fmt: skip
    for m in ("CPT", "CPS"):
        wb = by.get(f"{m}: compiled loop, before: branch-free body, edges every period")
        wa = by.get(f"{m}: compiled loop, after: outside cases in a branch, edges per phase")
        ws = by.get(f"{m}: simulate_cp (after)")
        if wb and wa and ws:
            lines.append(f"- {m} in-process walk: compiled loop {wb.note.split(' CPU')[0]} -> "
                         f"{wa.note.split(' CPU')[0]} CPU, whole simulate_cp "
                         f"{ws.note.split(' CPU')[0]}")  # fmt: skip
    worst = [r for r in rows if r.group == _NATIVE and r.name.endswith("worst period")]
    if worst:
        w = max(worst, key=lambda r: r.us_per_call)
        lines.append(f"- native controller <= {_PERIOD_TARGET_US:g} µs per fmi2DoStep (issue 10): "
                     "worst period of "
                     f"cp_controller {w.us_per_call:.1f} µs ({w.name.split(':')[0]}, {w.note})")
    calls = [r for r in rows if r.group == _FMU_STEP and r.name.endswith("worst call")]
    if calls:
        w = max(calls, key=lambda r: r.us_per_call)
        lines.append(f"- the same, the FMU's own fmi2DoStep in the compiled master: worst call "
                     f"{w.us_per_call:.1f} µs ({w.name.split(':')[0]}, {w.note}); median "
                     "calls: " + ", ".join(f"{r.us_per_call:.2f}" for r in rows
                                           if r.group == _FMU_STEP
                                           and r.name.endswith("median call")) + " µs")
        lines.append("  - per case: " + "; ".join(
            f"{r.name.removesuffix(': worst call')} {r.us_per_call:.1f} µs "
            f"({'met' if r.us_per_call <= _PERIOD_TARGET_US else 'not met'})"
            for r in calls))  # fmt: skip
    lines += ["", "What dominates: in the pythonfmu pair, the Python slaves (about 2 µs per FMI "
              "call inside pythonfmu's wrapper plus the controller period itself, see the FMI "
              "call costs); in the native pair, the controller's generated arithmetic "
              "(the controller period rows) and the FMU layer's checks (a separate callgrind "
              "count, not remeasured here: see the docstring of verification.perf); in the "
              "Python loop of the master, the ctypes calls and the Python bookkeeping per "
              "macro step; in the biped co-simulation, MuJoCo's two 0.5 ms physics steps "
              "per period, then the whole-body layer in C (one IK Newton step with its "
              "kinematics and Jacobians, the estimator's kinematics, Jacobians and FT-sensor "
              "ZMP: the 'native biped period' rows, measured by the C layer's own profile), "
              "and with pythonfmu the Python slave around it.", ""]  # fmt: skip
    (out / "perf.md").write_text("\n".join(lines))
    (out / "perf.json").write_text(json.dumps([asdict(r) for r in rows], indent=2))


# ------------------------------------------------------------------ the controller period in C
_PERIOD = "controller period, generated C (ns per period, benchmark walk inputs)"
_WALK = "in-process walk (benchmark, compiled loop)"


def _walk_inputs(
    mode: ControlMode, plan: GaitPlan | None = None, push: PushProfile | None = None
) -> dict[str, np.ndarray]:
    """Per-period inputs of the controller's parts over a benchmark walk: the walk of
    :func:`simulate_cp`, its measured COM states fed period by period to ``cp_controller``
    (whose outputs must be the walk's, checked here), one row per period."""
    plan = default_gait() if plan is None else plan
    res = simulate_cp(plan, mode, push=push)
    c = res.columns
    n = len(c["time"])
    xy = {k: np.c_[c[f"{k}_x"], c[f"{k}_y"]] for k in ("com", "zmp", "zmp_cmd", "cp_des")}
    vel = np.c_[c["com_vx"], c["com_vy"]]
    p = parameter_vector(controller_parameter_values(plan.params, mode=mode))
    f = build_cp_controller()
    buf = BufferedFunction(f)
    table = plan.records
    x = np.asarray(build_cp_plan_init()(initial_window(table), p)).ravel()
    outs = {f.name_out(j): np.empty((n, f.numel_out(j))) for j in range(f.n_out())}
    x_in, rows = np.empty((n, len(x))), np.empty((n, len(RECORD_FIELDS)))
    for i in range(n):
        row = table[plan_row_index(int(x[0]), len(table))]
        x_in[i], rows[i] = x, row
        for j, value in enumerate((x, c["time"][i], xy["com"][i], vel[i], p, row)):
            buf.inputs[j][:] = value
        buf.evaluate()
        for j in range(f.n_out()):
            outs[f.name_out(j)][i] = buf.outputs[j]
        x = buf.outputs[0]
    if not (np.array_equal(outs["zmp_cmd"], xy["zmp_cmd"])
            and np.array_equal(outs["cp_desired"], xy["cp_des"])):  # fmt: skip
        raise RuntimeError("cp_controller stepped by hand differs from the walk")
    lay = layout()
    xs = outs["x_next"]  # the state each period's outputs are computed for
    rec0 = xs[:, lay.records][:, : len(RECORD_FIELDS)]
    t_start = xs[:, lay.derived][:, DERIVED_FIELDS.index("t_start")]
    r = {name: i for i, name in enumerate(RECORD_FIELDS)}
    lip = LipPlant(LipPlantParameters(), plan.com_start, np.zeros(2))
    omega = np.sqrt(plan.params.gravity / plan.params.com_height)
    return {
        "x": xs, "t": c["time"][:, None], "com": xy["com"], "com_vel": vel, "p": p,
        "x_in": x_in, "next_record": rows,  # cp_controller's x (before the advance)
        "cp": outs["cp"], "zmp_desired": outs["zmp_desired"], "cp_desired": outs["cp_desired"],
        "dT": outs["dT"], "omega": np.array([omega]), "vertices": xs[:, lay.vertices],
        "n_vertices": xs[:, [lay.n_vertices]], "case": outs["projection_case"][:, 0],
        "edge_directions": xs[:, lay.edges][:, :-1], "tolerance": xs[:, lay.edges][:, -1:],
        # swing_feet
        "support": rec0[:, [r["support"]]], "time_in_phase": np.maximum(c["time"] - t_start,
                                                                         0.0)[:, None],
        "duration": rec0[:, [r["duration"]]], "phase_duration": rec0[:, [r["duration"]]],
        "dT_min": np.array([plan.params.dT_min]), "start": xs[:, lay.feet_start],
        "end": rec0[:, r["left_x"] : r["right_yaw"] + 1],
        "swing_height": rec0[:, [r["swing_height"]]],
        # the LIP plant (ideal, no bias: its state is the columns com, com_vel, zmp)
        "state": np.c_[xy["com"][:, 0], vel[:, 0], xy["zmp"][:, 0], xy["com"][:, 1], vel[:, 1],
                       xy["zmp"][:, 1]],
        "com_bias": np.zeros(2), "zmp_cmd": outs["zmp_cmd"], "push_force": np.zeros((n, 2)),
        "Ad": lip.Ad.ravel(order="F"), "Bd": lip.Bd.ravel(order="F"),
    }  # fmt: skip


class _CBench:
    """Functions generated as C with one timing driver each (a loop over the periods of a
    walk, inputs and outputs advancing per period), compiled by
    :func:`~cpmodel.codegen.compile_source` and called through ctypes."""

    def __init__(self, functions: list[ca.Function]) -> None:
        import ctypes

        gen = ca.CodeGenerator("period_bench.c", {"with_header": False, "casadi_real": "double"})
        for f in functions:
            gen.add(f)
        with tempfile.TemporaryDirectory() as tmp:
            gen.generate(tmp + "/")
            src = Path(tmp, "period_bench.c").read_text()
        for f in functions:
            src += f"""
CASADI_SYMBOL_EXPORT int bench_{f.name()}(long long n, long long reps, const double **in,
    const long long *si, double **out, const long long *so, double *each) {{
  const casadi_real *arg[{f.sz_arg() + 1}];
  casadi_real *res[{f.sz_res() + 1}];
  casadi_int iw[{f.sz_iw() + 1}];
  casadi_real w[{f.sz_w() + 1}];
  struct timespec a, b;
  double ns;
  long long r, i;
  int j;
  for (r = 0; r < reps; ++r) for (i = 0; i < n; ++i) {{
    for (j = 0; j < {f.n_in()}; ++j) arg[j] = in[j] + si[j] * i;
    for (j = 0; j < {f.n_out()}; ++j) res[j] = out[j] + so[j] * i;
    if (each) clock_gettime(CLOCK_MONOTONIC, &a);
    if ({f.name()}(arg, res, iw, w, 0)) return 1;
    if (each) {{ /* each call timed: the minimum over the repetitions */
      clock_gettime(CLOCK_MONOTONIC, &b);
      ns = 1e9 * (double)(b.tv_sec - a.tv_sec) + (double)(b.tv_nsec - a.tv_nsec);
      if (r == 0 || ns < each[i]) each[i] = ns;
    }}
  }}
  return 0;
}}
"""
        self._ctypes = ctypes
        src = "#define _POSIX_C_SOURCE 199309L\n#include <time.h>\n" + src  # clock_gettime
        self._lib = ctypes.CDLL(str(compile_source(src, "period_bench")))
        self._functions = {f.name(): f for f in functions}

    def prepare(
        self, name: str, inputs: dict[str, np.ndarray], rows: np.ndarray | None = None,
        rename: dict[str, str] | None = None,
    ) -> tuple[Callable[..., float], list[np.ndarray], int]:  # fmt: skip
        """``(call, outputs, n)``: ``call(reps)`` runs ``name`` ``reps`` times over the
        ``n`` periods (``rows``: a subset) and returns the CPU time of the calling thread
        [s] (not the wall time: on a shared machine the thread is descheduled now and then);
        ``outputs`` are its outputs per period after a call; ``call(reps, each)`` also
        writes the minimum over the repetitions of each period's call [ns] into ``each``.
        Inputs are taken from ``inputs`` by name (``rename``: input name -> key)."""
        ct = self._ctypes
        f = self._functions[name]
        n_all = len(inputs["t"])
        idx = np.arange(n_all) if rows is None else np.asarray(rows)
        n = len(idx)
        args, strides = [], []
        for j in range(f.n_in()):
            a = np.asarray(inputs[(rename or {}).get(f.name_in(j), f.name_in(j))], dtype=float)
            per_period = a.ndim == 2 and a.shape[0] == n_all
            a = np.ascontiguousarray(a[idx] if per_period else a.ravel())
            if (a.shape[1] if per_period else a.size) != f.numel_in(j):
                raise ValueError(f"{name}: input {f.name_in(j)} has the wrong size")
            args.append(a)
            strides.append(f.numel_in(j) if per_period else 0)
        outs = [np.zeros((n, f.numel_out(j))) for j in range(f.n_out())]
        pd = ct.POINTER(ct.c_double)
        in_p = (pd * len(args))(*[a.ctypes.data_as(pd) for a in args])
        out_p = (pd * len(outs))(*[o.ctypes.data_as(pd) for o in outs])
        si = (ct.c_longlong * len(args))(*strides)
        so = (ct.c_longlong * len(outs))(*[o.shape[1] for o in outs])
        fn = getattr(self._lib, f"bench_{name}")

        keep = (args, outs, in_p, out_p, si, so)  # alive as long as call

        def call(reps: int, each: np.ndarray | None = None, keep: object = keep) -> float:
            t0 = time.thread_time()
            ptr = None if each is None else each.ctypes.data_as(pd)
            if fn(ct.c_longlong(n), ct.c_longlong(reps), in_p, si, out_p, so, ptr) != 0:
                raise RuntimeError(f"{name} returned an error")
            return time.thread_time() - t0

        call(1)
        return call, outs, n


def _interleaved_ns(calls: dict[str, tuple[Callable[[int], float], int]],
                    rounds: int) -> dict[str, float]:  # fmt: skip
    """ns per call of each ``(call, n)``: the minimum over ``rounds`` rounds that run every
    call once in turn (about 10 ms each): the least disturbed sample on a shared machine."""
    reps = {k: max(1, round(0.01 / max(c(1), 1e-6))) for k, (c, _n) in calls.items()}
    best = dict.fromkeys(calls, np.inf)
    for _ in range(rounds):
        for k, (c, n) in calls.items():
            best[k] = min(best[k], 1e9 * c(reps[k]) / (reps[k] * n))
    return best


def _period_before() -> ca.Function:
    """The control period as generated before the projection's branch: one SX Function of
    the same Functions (:func:`~cpmodel.cp_system.build_cp_period_targets`, eqs. 7 and 12,
    the all-cases :func:`~cpmodel.projection.build_projection`), so every case of the
    projection and the polygon's edges are computed every period. Outputs as
    ``cp_control_output`` (compared bit for bit)."""
    lay = layout()
    f = build_cp_control_output()
    x, t = ca.SX.sym("x", lay.size), ca.SX.sym("t")
    com, vel = ca.SX.sym("com", 2), ca.SX.sym("com_vel", 2)
    p = ca.SX.sym("p", f.numel_in(4))
    cp_des, dT, w, cp_ref, fl, fr, support, k, done, foot_next, t_step = (
        build_cp_period_targets()(x, t, p))
    cp = build_capture_point()(com, vel, w)
    p_d = build_cp_control_law()(cp, cp_des, w, dT)
    verts = ca.reshape(x[lay.vertices], 2, lay.max_vertices)
    p_p, case = build_projection()(p_d, cp, cp_des, verts, x[lay.n_vertices])
    outs = [cp, p_d, p_p, case, cp_des, cp_ref, dT, fl, fr, support, k, done, foot_next,
            t_step]
    return ca.Function("cp_control_output_before", [x, t, com, vel, p], outs,
                       f.name_in(), f.name_out(), {"cse": True})  # fmt: skip


def _step_before() -> ca.Function:
    """``cp_controller_step`` before the branch: eqs. 7, 12 and the all-cases projection in
    one SX Function."""
    f = build_cp_controller_step()
    com, vel = ca.SX.sym("com", 2), ca.SX.sym("com_vel", 2)
    cpd, dT, w = ca.SX.sym("cp_desired", 2), ca.SX.sym("dT"), ca.SX.sym("omega")
    verts, nv = ca.SX.sym("vertices", 2, f.size2_in(5)), ca.SX.sym("n_vertices")
    cp = build_capture_point()(com, vel, w)
    p_d = build_cp_control_law()(cp, cpd, w, dT)
    p_p, case = build_projection(f.size2_in(5))(p_d, cp, cpd, verts, nv)
    return ca.Function("cp_controller_step_before", [com, vel, cpd, dT, w, verts, nv],
                       [cp, p_d, p_p, case], f.name_in(), f.name_out())  # fmt: skip


def _body_before() -> ca.Function:
    """The closed-loop body (:func:`~cpmodel.simulation.build_cp_closed_loop_body`) with
    :func:`_period_before` in place of ``cp_control_output``, one SX Function."""
    f = build_cp_closed_loop_body()
    args = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    state, t, push, bias, w, ad, bd, p = args
    plant = ca.reshape(state[:6], 3, 2)
    com, vel, zmp, _cp = build_lip_plant_output()(plant, bias, w)
    y = _period_before()(state[6:], t, com, vel, p)
    nxt = build_lip_plant_step()(plant, y[2], push, ad, bd)
    last = build_cp_control_output().index_out("walking_done")  # CLOSED_LOOP_RECORD's end
    record = ca.vertcat(com, vel, zmp, *y[: last + 1])
    return ca.Function("cp_closed_loop_body_before", args, [ca.vec(nxt), record],
                       f.name_in(), f.name_out(), {"cse": True})  # fmt: skip


def _identical(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    """Bit for bit (``-0.0`` differs from ``0.0``)."""
    return all(x.shape == y.shape and np.array_equal(x.view(np.int64), y.view(np.int64))
               for x, y in zip(a, b, strict=True))  # fmt: skip


def period_rows(repeat: int = 5) -> list[PerfRow]:
    """The controller period of the generated code, before (:func:`_period_before`: every
    case of the projection and the polygon's edges every period) and after (the outside
    cases in a short-circuit branch, the edges per phase), and its parts, over the periods
    of the benchmark walk (CPT; the whole period also for CPS), from one C driver, all
    interleaved in one measurement."""
    control = build_cp_control_output()
    parts = [control, _period_before(), build_cp_controller_step(), _step_before(),
             build_cp_period_targets(), build_swing_feet(), build_cps_dT(),
             build_capture_point(), build_cp_control_law(), build_projection(),
             build_polygon_edges(), build_projection_inside(), build_projection_outside(),
             build_lip_plant_output(), build_lip_plant_step()]  # fmt: skip
    bench = _CBench(parts)
    labels = (
        ("cp_controller_step_before", "law + projection (cp_controller_step), before", False),
        ("cp_controller_step", "law + projection (cp_controller_step), after", False),
        ("cp_period_targets", "targets, eq. 13, feet (cp_period_targets)", False),
        ("swing_feet", "  of which swing feet (swing_feet)", False),
        ("cps_dT", "  of which CPS dT (cps_dT)", False),
        ("capture_point", "eq. 7 (capture_point)", False),
        ("cp_control_law", "eq. 12 (cp_control_law)", False),
        ("project_zmp", "projection, all cases (project_zmp, SX)", False),
        ("polygon_edges", "projection, the polygon's edges (after: per phase; before: every "
                          "period)", False),
        ("project_zmp_inside", "projection, inside test (case 1) on the phase's edges", False),
        ("project_zmp_outside", "projection, outside cases, per call (runs when outside)",
         True),
        ("lip_plant_output", "LIP plant output", False),
        ("lip_plant_step", "LIP plant step", False),
    )  # fmt: skip
    calls, notes = {}, {}
    for mode in (ControlMode.CPT, ControlMode.CPS):
        inputs = _walk_inputs(mode)
        m = mode.name
        outside = np.flatnonzero(inputs["case"] != 1.0)
        notes[m] = f"{len(outside)} of {len(inputs['t'])} periods outside the polygon"
        after, out_a, n = bench.prepare(control.name(), inputs)
        before, out_b, _ = bench.prepare("cp_control_output_before", inputs)
        calls[f"{m} after"], calls[f"{m} before"] = (after, n), (before, n)
        notes[f"{m} same"] = _identical(out_a, out_b)
        if mode is ControlMode.CPT:
            for name, _label, sub in labels:
                if not sub or len(outside):
                    c, _o, k = bench.prepare(name, inputs, outside if sub else None)
                    calls[name] = (c, k)
    ns = _interleaved_ns(calls, rounds=3 * repeat)
    rows: list[PerfRow] = []
    for m in ("CPT", "CPS"):
        same = "identical outputs" if notes[f"{m} same"] else "OUTPUTS DIFFER"
        b, a = ns[f"{m} before"], ns[f"{m} after"]
        rows += [PerfRow(_PERIOD, f"{m}: whole period (cp_control_output), before: branch-free "
                                  "SX, edges every period", b, note=notes[m]),
                 PerfRow(_PERIOD, f"{m}: whole period (cp_control_output), after: outside "
                                  "cases in a branch, edges per phase", a,
                         note=f"{b / a:.2f}x faster; {same} bit for bit")]  # fmt: skip
    rows += [PerfRow(_PERIOD, f"CPT: {label}", ns[name], note=notes["CPT"] if sub else "")
             for name, label, sub in labels if name in ns]  # fmt: skip
    return rows


def walk_rows(repeat: int = 5) -> list[PerfRow]:
    """The in-process benchmark walk (:func:`simulate_cp`, CPT and CPS): the compiled loop
    with the body before the branch (:func:`_body_before`) and with the branch (after) on
    the same inputs, interleaved, and the whole ``simulate_cp`` call (after). CPU time of
    the thread, the minimum of ``3 * repeat`` runs."""
    plan = default_gait()
    pp = LipPlantParameters()
    t = plan.time_grid(pp.Ts)
    n = len(t)
    lip = LipPlant(pp, plan.com_start, np.zeros(2))
    table = plan.records
    loops = {"before: branch-free body, edges every period": cp_event_loop(_body_before()),
             "after: outside cases in a branch, edges per phase": cp_event_loop()}  # fmt: skip

    def cpu(fn: Callable[[], object]) -> float:
        t0 = time.thread_time()
        fn()
        return time.thread_time() - t0

    rows = []
    for mode in (ControlMode.CPT, ControlMode.CPS):
        p = parameter_vector(controller_parameter_values(plan.params, mode=mode))
        x0 = np.asarray(build_cp_plan_init()(initial_window(table), p)).ravel()
        state0 = np.concatenate([lip.state.ravel(order="F"), x0])
        args = (t.reshape(n, 1), np.zeros((n, 2)), np.zeros(2), pp.omega,
                lip.Ad.ravel(order="F"), lip.Bd.ravel(order="F"), p)  # fmt: skip
        runs: dict[str, Callable[[], object]] = {
            label: (lambda lp=loop, s0=state0, a=args: lp(n, s0, *a, table=table))
            for label, loop in loops.items()
        }
        runs["simulate_cp (after)"] = lambda md=mode: simulate_cp(plan, md, plant=pp)
        before, after = (loop(n, state0, *args, table=table) for loop in loops.values())
        same = _identical(list(before), list(after))
        best = dict.fromkeys(runs, np.inf)
        for _ in range(3 * repeat):
            for label, run in runs.items():
                best[label] = min(best[label], cpu(run))
        for label, wall in best.items():
            note = f"{1e3 * wall:.3f} ms CPU per walk ({1 / wall:.0f} walks/s), {n} periods"
            if label.startswith("after"):
                note += f"; {best[next(iter(loops))] / wall:.2f}x faster; records " + (
                    "identical bit for bit" if same else "DIFFER")
            rows.append(PerfRow(_WALK, f"{mode.name}: " + (label if label.startswith("simulate")
                                                           else f"compiled loop, {label}"),
                                1e6 * wall / n, plan.duration / wall, note))  # fmt: skip
    return rows


_NATIVE = "native controller model per fmi2DoStep (cp_controller, generated C, per period)"
#: Issue 10's bound on the native controller FMU's fmi2DoStep in the worst case [µs].
_PERIOD_TARGET_US = 10.0
_FMU_STEP = ("native CapturePointController.fmu, fmi2DoStep in the compiled master "
             "(each call timed)")


def fmu_step_rows(native_dir: Path, repeat: int = 5) -> list[PerfRow]:
    """Every ``fmi2DoStep`` of the native ``CapturePointController.fmu`` timed on its own
    (``CoSimulation.run(time_steps=True)``: ``CLOCK_MONOTONIC`` around the call in the
    compiled master), against the native ``LipPlant`` and ``BipedPlant``: the benchmark walk
    and walks with ``step_adjustment`` = 2 and a push (0.1 s; 150 N on the LIP, 50 N on the
    biped, 250 N on the biped with torque control: pushes they survive), CPT and CPS. Each
    call's time is the minimum over ``repeat`` identical runs (deterministic: the same calls
    with the same inputs), so a preempted call does not count; the row gives the median and
    the worst call (issue 10's target: <= 10 µs). Unlike :func:`controller_step_rows` this
    is the FMU's own call, with its bookkeeping, in a master loop whose plant runs between
    the calls."""
    from cpmodel.biped import BipedParameters, biped_gait
    from fmu.cosim import run_cosim

    lip_push = PushProfile((150.0, 40.0), 2.1, 0.1)
    rows = []
    cases = (("lip", lip_push), ("biped", PushProfile((50.0, 0.0), 2.0, 0.1)),
             ("biped-torque", PushProfile((250.0, 0.0), 2.0, 0.1)))
    for case, push in cases:
        plant_name = "lip" if case == "lip" else "biped"
        for mode in ("cpt", "cps"):
            for adjusted in (False, True):
                gait = GaitParameters(step_adjustment="timing" if adjusted else "fixed")
                plan = GaitPlan.from_parameters(biped_gait(gait) if plant_name == "biped"
                                                else gait)  # fmt: skip
                plant: LipPlantParameters | BipedParameters = (
                    BipedParameters.for_plan(plan, torque_control=case == "biped-torque")
                    if plant_name == "biped" else LipPlantParameters())  # fmt: skip
                best = None
                for _ in range(repeat):
                    res = run_cosim(mode, native_dir, plan=plan, plant=plant,
                                    push=push if adjusted else None, plant_name=plant_name,
                                    time_steps=True)  # fmt: skip
                    each = np.asarray(res.meta["do_step_ns"]["controller"])  # type: ignore[index]
                    best = each if best is None else np.minimum(best, each)
                assert best is not None
                k = int(np.argmax(best))
                what = (f"step_adjustment 2, {push.force[0]:.0f} N push" if adjusted
                        else "benchmark walk")  # fmt: skip
                label = mode.upper() + {"lip": " + LipPlant", "biped": " + BipedPlant",
                                        "biped-torque": " + BipedPlant (torque_control)"}[case]
                rows.append(PerfRow(_FMU_STEP, f"{label}, {what}: median call",
                                    float(np.median(best)) / 1e3))  # fmt: skip
                rows.append(PerfRow(_FMU_STEP, f"{label}, {what}: worst call", best[k] / 1e3,
                                    note=f"at t = {res.time[k]:.3f} s; next worst "
                                         f"{np.sort(best)[-2] / 1e3:.2f} µs"))  # fmt: skip
    return rows


def controller_step_rows(repeat: int = 5) -> list[PerfRow]:
    """The per-period cost of ``cp_controller`` (:func:`~cpmodel.cp_system.build_cp_controller`:
    plan advance, step adjustment and the period; the generated code the native
    ``CapturePointController`` runs in each ``fmi2DoStep`` that changes its state, without the
    FMI bookkeeping; in a held period, :func:`~cpmodel.cp_system.build_cp_state_hold`, the FMU
    runs ``cp_control_output`` alone, so the median here is an upper bound of the FMU's):
    every period timed on its own (the minimum over ``3 * repeat`` runs of the walk, so a
    preempted call does not count), median and worst case, over the benchmark walk (CPT,
    CPS) and a walk with ``step_adjustment`` = 2 (location and timing) and a 150 N push
    (issue 10's target: <= 10 µs per fmi2DoStep)."""
    f, advance = build_cp_controller(), build_cp_plan_advance()
    bench = _CBench([f, advance])
    push = PushProfile((150.0, 40.0), 2.1, 0.1)
    rows = []
    for label, mode, plan, pp in (
        ("benchmark walk, CPT", ControlMode.CPT, default_gait(), None),
        ("benchmark walk, CPS", ControlMode.CPS, default_gait(), None),
        ("step_adjustment 2, 150 N push, CPT", ControlMode.CPT,
         default_gait(step_adjustment="timing"), push),
        ("step_adjustment 2, 150 N push, CPS", ControlMode.CPS,
         default_gait(step_adjustment="timing"), push),
    ):  # fmt: skip
        inputs = _walk_inputs(mode, plan, pp)
        call, outs, n = bench.prepare(f.name(), inputs, rename={"x": "x_in"})
        each = np.zeros(n)
        call(3 * repeat, each)
        if not np.array_equal(outs[0], inputs["x"]):
            raise RuntimeError("cp_controller in the C driver differs from the walk")
        k = int(np.argmax(each))
        x_in = inputs["x_in"]
        adjusted = float(np.count_nonzero(np.any(outs[0] != x_in, axis=1)))
        where = ("a phase change" if outs[0][k, 0] != x_in[k, 0] else
                 "a step adjustment" if np.any(outs[0][k] != x_in[k]) else "a plain period")
        plain = np.all(outs[0] == x_in, axis=1)
        rows.append(PerfRow(_NATIVE, f"{label}: median period", float(np.median(each)) / 1e3,
                            note=f"{adjusted:.0f} of {n} periods change the state (advance or "
                                 "adjustment); worst of the others "
                                 f"{np.max(each[plain]) / 1e3:.2f} µs"))  # fmt: skip
        rows.append(PerfRow(_NATIVE, f"{label}: worst period", each[k] / 1e3,
                            note=f"at t = {inputs['t'][k, 0]:.3f} s ({where})"))  # fmt: skip
        changes = np.flatnonzero(outs[0][:, 0] != x_in[:, 0])
        if label.startswith("benchmark walk, CPT") and len(changes):
            # the phase changes' plan advance alone, called again and again: warm caches
            call_a, _o, k_a = bench.prepare(advance.name(), inputs, changes,
                                            rename={"x": "x_in"})  # fmt: skip
            warm = np.zeros(k_a)
            call_a(20 * repeat, warm)
            rows.append(PerfRow(_NATIVE, f"{label}: plan advance alone, warm (cp_plan_advance)",
                                float(np.max(warm)) / 1e3,
                                note="worst of the phase changes; in a walk it runs once per "
                                     "phase, its generated code cold in the caches"))  # fmt: skip
    return rows
