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
   controller;
4. scaling: wall time against simulated duration (1x, 10x, 100x the benchmark) for the
   in-process fast path and the native pair, with the ratio wall/simulated, which is flat
   for a linear cost;
5. campaigns (:mod:`verification.campaign.bench`): walks per second in-process and through
   the native FMUs on one core, the per-period cost breakdown, and 2 vs 1 Dask workers
   (group ``campaign``: the "x real time" column holds walks per second there).

Only ratios measured in the same run mean anything: absolute times drift on a shared machine.
There are no thresholds here; the targets of the issues are printed next to the numbers.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from cpmodel.codegen import CtypesFunction
from cpmodel.cp_control import ControlMode
from cpmodel.cp_system import build_cp_controller
from cpmodel.fast import BufferedFunction
from cpmodel.gait import controller_parameter_values, default_gait, parameter_vector
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import simulate_cp

__all__ = ["PerfRow", "run_perf"]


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
        ("CPT (native) + BipedPlant", "cpt", mixed),
    ):
        t0 = time.perf_counter()
        res = run_cosim(controller, where, plan=plan, plant=bp, plant_name="biped")
        wall = time.perf_counter() - t0
        steps = len(res.time)
        rows.append(PerfRow("macro step (controller + MuJoCo biped, 1 ms)", name,
                            1e6 * wall / steps, plan.duration / wall,
                            note="incl. instantiation, settling and initialisation"))  # fmt: skip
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
    rows = _controller_rows(repeat)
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
    rows += _scaling_rows(native, (1, 10) if quick else (1, 10, 100))
    rows += _campaign_rows(quick)
    _write(out, rows)
    if verbose:
        print((out / "perf.md").read_text())
    return rows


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
    lines += ["", "What dominates: in the pythonfmu pair, the Python slaves (about 2 µs per FMI "
              "call inside pythonfmu's wrapper plus the controller period itself, see the FMI "
              "call costs); in the native pair, the FMI calls themselves; in the Python loop "
              "of the master, the ctypes calls and the Python bookkeeping per macro step; in "
              "the biped co-simulation, the plant's whole-body layer (IK Newton step ~43 µs, "
              "state estimation ~39 µs, two MuJoCo steps of 0.5 ms ~25 µs, Python bookkeeping "
              "~25 µs per 1 ms period: a separate cProfile of BipedPlant.step, not "
              "remeasured here).", ""]  # fmt: skip
    (out / "perf.md").write_text("\n".join(lines))
    (out / "perf.json").write_text(json.dumps([asdict(r) for r in rows], indent=2))
