"""The report of the multibody biped benchmark (``report.md``) and its findings, computed from
a :class:`~verification.biped.results.BipedBenchResult`."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from cpmodel.biped import BipedParameters, load_biped_model
from cpmodel.cp_control import cp_gain
from cpmodel.gait import Support
from cpmodel.simulation import SimulationResult
from verification.bench_figures import PREVIEW_HORIZON
from verification.bench_report import MISSING, saturated_decay
from verification.biped.common import CONTROLLERS, biped_mass, leg_mass
from verification.biped.identification import FALL_GUARD, FALLEN_WINDOW
from verification.biped.impact import IMPACT_CP_WINDOW, zmp_at_edge
from verification.biped.push import ADJUSTMENT_LABELS, PUSH_DURATION
from verification.biped.results import BipedBenchResult
from verification.metrics import RunMetrics
from verification.push_map import push_map_table

__all__ = ["biped_findings", "write_biped_report"]


def _mm(x: float | None, digits: int = 2) -> str:
    return MISSING if x is None or not math.isfinite(x) else f"{1e3 * x:.{digits}f}"


def _rms_cp_text(x: float | None) -> str:
    """An RMS CP error of a LIP prediction [m] as text; 1 m or more is a prediction that
    diverged (its LIP loop is unstable), not an error size."""
    if x is not None and math.isfinite(x) and x >= 1.0:
        return "diverging (above 1 m)"
    return f"{_mm(x, 1)} mm"


def _mean(v: Sequence[float]) -> float | None:
    return float(np.mean(v)) if len(v) else None


def _verdict(ok: bool | None) -> str:
    return "n/a" if ok is None else ("yes" if ok else "**no**")


def command_roughness(run: SimulationResult) -> float:
    """RMS of the sample-to-sample change of the commanded ZMP (both axes) [m]."""
    d = np.diff(run.xy("zmp_cmd"), axis=0)
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1)))) if len(d) else float("nan")


def _errors_before_saturation(run: SimulationResult) -> list[float]:
    """CP error at ``t_end - dT_min`` of every single-support phase (before CPS's dT
    saturates at ``dT_min``) [m]."""
    err = np.linalg.norm(run.xy("cp") - run.xy("cp_ref"), axis=1)
    d_min = run.plan.params.dT_min
    idx = [int(np.searchsorted(run.time, ph.t_end - d_min - 1e-9))
           for ph in run.plan.phases[1:-1] if ph.support != Support.DOUBLE]  # fmt: skip
    return [float(err[i]) for i in idx if i < len(err)]


def biped_findings(res: BipedBenchResult) -> list[dict[str, object]]:
    """The paper's Sec. V findings, checked on the LIP (Fig. 13 analogue) and on the biped
    (Fig. 14 analogue); each with ``claim``, ``lip`` / ``biped`` (True, False or None = not
    applicable) and ``numbers``."""
    if not all(c in res.metrics for c in CONTROLLERS) or res.plan.params.n_steps < 2:
        return []
    out: list[dict[str, object]] = []
    sets = {"lip": res.lip_metrics, "biped": res.metrics}

    def add(claim: str, fn: Callable[[dict[str, RunMetrics]], tuple[bool | None, str]],
            biped_only: bool = False) -> None:  # fmt: skip
        row: dict[str, object] = {"claim": claim}
        nums = []
        for name, m in sets.items():
            if biped_only and name == "lip":
                row[name] = None
                continue
            ok, text = fn(m)
            row[name] = ok
            nums.append(f"{name}: {text}")
        row["numbers"] = "; ".join(nums)
        out.append(row)

    def delayed(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        lp, lc = m["preview"].com_lag, m["cps"].com_lag
        if lp is None:
            return None, "COM lag undefined"
        return lp > 0, (f"COM lag behind CPT: preview {1e3 * lp:.0f} ms, CPS "
                        f"{MISSING if lc is None else f'{1e3 * lc:.0f} ms'}")  # fmt: skip

    add("the preview controller's action is delayed with respect to the CP controllers", delayed)

    def best(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        b = min(CONTROLLERS, key=lambda c: m[c].rms_cp_error)
        return b == "cpt", ("RMS CP error CPT / CPS / preview " + " / ".join(
            _mm(m[c].rms_cp_error) for c in CONTROLLERS) + " mm")  # fmt: skip

    add("CPT tracks the reference best (smallest RMS CP error)", best)

    def mid(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        a, b = _mean(m["cps"].cp_error_mid_step), _mean(m["cpt"].cp_error_mid_step)
        if a is None or b is None:
            return None, "no steps"
        return a > b, f"mean mid-step CP error CPS {_mm(a)} vs CPT {_mm(b)} mm"

    add("CPS deviates more than CPT mid-step", mid)

    def eos(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        e, d = _mean(m["cps"].cp_error_end_of_step), _mean(m["cps"].cp_error_mid_step)
        if e is None or d is None:
            return None, "no steps"
        run = res.runs["cps"] if m is res.metrics else res.lip_runs.get(("cps", "T0"))
        before = _mean(_errors_before_saturation(run)) if run is not None else None
        return e < d, (f"CPS mean CP error end-of-step {_mm(e)} vs mid-step {_mm(d)} mm "
                       f"(just before dT saturates, dT_min before the step end: {_mm(before)} "
                       "mm)")  # fmt: skip

    add("CPS ends each step close to the reference (end-of-step error < mid-step error)", eos)

    def amp(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        a = {c: m[c].zmp_cmd_peak_to_peak_x + m[c].zmp_cmd_peak_to_peak_y for c in CONTROLLERS}
        ax = {c: m[c].zmp_cmd_peak_to_peak_x for c in CONTROLLERS}
        return a["cpt"] > a["cps"], (
            "peak-to-peak of p_cmd - p_ideal x+y CPT / CPS / preview "
            + " / ".join(_mm(a[c], 1) for c in CONTROLLERS)
            + " mm (x alone " + " / ".join(_mm(ax[c], 1) for c in CONTROLLERS) + " mm)")

    add("CPT has the larger ZMP amplitude than CPS (higher gains), especially in x", amp)

    def track(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        v = {c: m[c].rms_zmp_tracking_error for c in CONTROLLERS}
        text = ("RMS |p - p_cmd| CPT / CPS / preview "
                + " / ".join(_mm(v[c]) for c in CONTROLLERS) + " mm")  # fmt: skip
        if max(v.values()) < 1e-9:
            return None, text + " (ideal ZMP: no tracking error)"
        return v["preview"] > max(v["cpt"], v["cps"]), text

    add("the preview controller has larger ZMP tracking errors than the CP controllers", track)

    def xy(m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        x, y = m["cps"].rms_cp_error_x, m["cps"].rms_cp_error_y
        return x > y, f"CPS RMS CP error x {_mm(x)} vs y {_mm(y)} mm"

    add("CPS: CP errors in x (sagittal, swing legs) larger than in y", xy)

    im = res.impacts

    def impact(_m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        lead = {c: _mean(im[c].contact_lead) or 0.0 for c in CONTROLLERS}
        tw = {c: _mean(im[c].zmp_toward_middle) or 0.0 for c in CONTROLLERS}
        pk = {c: max(im[c].zmp_peak_y or [0.0]) for c in CONTROLLERS}
        rm = {c: im[c].zmp_rms_mid_y for c in CONTROLLERS}
        ok = all(lead[c] > 0 and pk[c] > 3 * rm[c] for c in CONTROLLERS)
        return ok, (
            "swing sole on the floor before the planned touchdown by "
            + " / ".join(f"{1e3 * lead[c]:.0f}" for c in CONTROLLERS)
            + " ms (CPT / CPS / preview); mean measured-minus-commanded y ZMP towards the "
            "middle in that interval " + " / ".join(_mm(tw[c], 1) for c in CONTROLLERS)
            + " mm; peak |p_y - p_cmd,y| around touchdown "
            + " / ".join(_mm(pk[c], 0) for c in CONTROLLERS) + " mm vs mid-step RMS "
            + " / ".join(_mm(rm[c], 1) for c in CONTROLLERS) + " mm")

    add("Fig. 14: the (premature) swing-leg impact moves the measured y ZMP rapidly towards "
        "the middle while the commanded ZMP is still outside", impact, biped_only=True)

    def disturbed(_m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
        a = {c: _mean(im[c].cp_error_after_step) or 0.0 for c in CONTROLLERS}
        return a["cps"] > a["cpt"], (
            f"mean max CP error in the first {1e3 * IMPACT_CP_WINDOW:.0f} ms of a step "
            "CPT / CPS / preview " + " / ".join(_mm(a[c], 1) for c in CONTROLLERS) + " mm"
            + ("; CPT is not the least disturbed" if min(a, key=a.__getitem__) != "cpt" else ""))

    add("Fig. 14: CPS (low gains early in a step) is disturbed more by the impact than CPT",
        disturbed, biped_only=True)  # fmt: skip
    cases = list(dict.fromkeys(x.case for x in res.pushes))
    if cases and all(any(x.controller == c and x.case == k for x in res.pushes)
                     for c in CONTROLLERS for k in cases):  # fmt: skip

        def robust(_m: dict[str, RunMetrics]) -> tuple[bool | None, str]:
            force = {(x.controller, x.case): x.force for x in res.pushes}
            ok = all(force[("cpt", k)] >= max(force[(c, k)] for c in CONTROLLERS) for k in cases)
            return ok, "largest survived push CPT / CPS / preview: " + "; ".join(
                f"{k.replace('_', ' ')} " + " / ".join(f"{force[(c, k)]:.1f}" for c in CONTROLLERS)
                + " N" for k in cases)

        add("CPT shows the most robust behaviour (here: the largest survivable push)", robust,
            biped_only=True)  # fmt: skip
    return out


# ------------------------------------------------------------------------------ report
def write_biped_report(res: BipedBenchResult, path: str | Path) -> Path:
    """Write ``report.md`` of a :class:`BipedBenchResult`."""
    path = Path(path)
    plan, p = res.plan, res.plan.params
    ctrls = [c for c in CONTROLLERS if c in res.metrics]
    kz0 = BipedParameters().zmp_feedback
    L: list[str] = ["# cpwalk multibody biped benchmark (paper Sec. V, Fig. 14 vs. Fig. 13)", ""]
    L += [
        f"Plan: {p.n_steps} steps of {p.step_length} m, {p.step_time} s per step, step width "
        f"{p.step_width} m, z_c = {p.com_height} m (ω = {plan.omega:.4f} 1/s, 1/ω = "
        f"{1 / plan.omega:.4f} s), CPT dT = {p.dT} s, CPS dT_min = {p.dT_min} s, "
        f"preview {PREVIEW_HORIZON:g} s. "
        f"Biped: MuJoCo, {biped_mass():.1f} kg, {load_biped_model().nu} position-servoed "
        "joints, FT-sensor ZMP, "
        f"kinematic COM estimate, position-based ZMP controller with ZMP feedback k_z = {kz0:g}, "
        "foot flattening of tipping soles (`cpmodel/biped/`). LIP: the `LipPlant` FMU "
        + ("through the fmpy master (`fmu.cosim.run_cosim`)" if res.lip_backend == "fmu"
           else "in process (`cpmodel.simulation`)")
        + f". Control period 1 ms; {'quick mode (smoke test); ' if res.quick else ''}"
        f"{res.runs[ctrls[0]].time[-1] - plan.duration:.1f} s simulated after the plan.",
        "",
    ]  # fmt: skip
    # ---------------------------------------------------------------- metrics
    L += ["## Metrics: biped vs. LIP", "",
          "Definitions: `verification/metrics.py` (CP error against ξ_ref; ZMP tracking = "
          "measured ZMP vs. the command held over the previous period; margins to the current "
          "support polygon, measured / commanded ZMP; COM lag behind CPT on the same plant). "
          "Lengths in mm. The LIP runs are the ideal LIP (T = 0), i.e. Fig. 13 of the "
          "LIP benchmark.", "",
          "| controller | plant | RMS CP | max CP | RMS CP x / y | RMS ZMP track | max ZMP track "
          "| min margin meas / cmd | mean CP end-of-step | mean CP mid-step | ZMP p-p x / y | "
          "final COM err (est / true) | final speed [mm/s] | COM lag [ms] | max tilt [deg] | "
          "max landing err |", "|" + "---|" * 16]  # fmt: skip
    for c in ctrls:
        for plant, m in (("LIP", res.lip_metrics.get(c)), ("biped", res.metrics.get(c))):
            if m is None:
                continue
            ex = res.biped_extras.get(c, {}) if plant == "biped" else {}
            true_err = ex.get("final_true_com_error")
            tilt = ex.get("max_torso_tilt_deg")
            land = ex.get("max_landing_error")
            na = "n/a" if plant == "LIP" else MISSING  # the LIP has no torso, soles
            L.append(
                f"| {c} | {plant} | {_mm(m.rms_cp_error)} | {_mm(m.max_cp_error)} | "
                f"{_mm(m.rms_cp_error_x)} / {_mm(m.rms_cp_error_y)} | "
                f"{_mm(m.rms_zmp_tracking_error)} | {_mm(m.max_zmp_tracking_error)} | "
                f"{_mm(m.min_zmp_margin)} / {_mm(m.min_zmp_cmd_margin)} | "
                f"{_mm(_mean(m.cp_error_end_of_step))} | {_mm(_mean(m.cp_error_mid_step))} | "
                f"{_mm(m.zmp_cmd_peak_to_peak_x, 1)} / {_mm(m.zmp_cmd_peak_to_peak_y, 1)} | "
                f"{_mm(m.final_com_error)} / "
                f"{_mm(true_err) if isinstance(true_err, float) else na} | "  # type: ignore[arg-type]
                f"{1e3 * m.final_com_speed:.3f} | "
                f"{MISSING if m.com_lag is None else f'{1e3 * m.com_lag:.0f}'} | "
                f"{f'{tilt:.2f}' if isinstance(tilt, float) else na} | "
                f"{_mm(land) if isinstance(land, float) else na} |"  # type: ignore[arg-type]
            )
    L.append("")
    for c in ctrls:
        ex = res.biped_extras[c]
        fate = f"**fell** at {ex['fall_time']} s" if ex["fallen"] else "walked"
        L.append(f"- biped {c}: {fate}"
                 f", landing errors {', '.join(_mm(v) for v in ex['landing_errors'])} mm, "  # type: ignore[attr-defined]
                 f"COM estimate within {_mm(ex['max_com_estimate_error'])} mm of the true COM, "  # type: ignore[arg-type]
                 f"{ex['real_time_factor']:.1f}x real time.")  # fmt: skip
    L += ["", "![Fig. 13 (LIP) vs. Fig. 14 (biped)](figures/fig13_vs_fig14.png)", "",
          "![Fig. 14 analogue: the biped](figures/fig14_biped.png)", ""]  # fmt: skip
    # ---------------------------------------------------------------- findings
    L += ["## The paper's findings (Sec. V) on the LIP and on the multibody robot", "",
          "| finding | LIP (Fig. 13) | biped (Fig. 14) |", "|---|---|---|"]  # fmt: skip
    found = biped_findings(res)
    for f in found:
        L.append(f"| {f['claim']} | {_verdict(f['lip'])} | {_verdict(f['biped'])} |")  # type: ignore[arg-type]
    L.append("")
    for f in found:
        L.append(f"- {f['claim']}: {f['numbers']}.")
    if not found:
        L.append("(needs all three controllers and at least two steps)")
    L += ["", *(_discussion(res) if found else []), ""]
    L += ["![ZMP at the swing-leg impact](figures/zmp_impact.png)", ""]
    # ---------------------------------------------------------------- MBD loop
    L += _mbd_section(res)
    # ---------------------------------------------------------------- pushes
    L += ["## Push recovery", ""]
    if res.pushes:
        bp = BipedParameters()
        L += [f"Largest force held for {1e3 * PUSH_DURATION:.0f} ms at the torso COM, centred "
              "in the middle of a single-support phase, that the walking robot survives "
              "(the whole plan plus 1 s without a fall: torso tilt > "
              f"{math.degrees(bp.fall_tilt):g}° or COM below {bp.fall_height_ratio:g} x "
              "its height); bisection from 0 N (`verification.biped.push.find_max_push`). "
              "The footholds "
              "are fixed (no step adjustment): the CP controllers can only use the ZMP "
              "inside the current foot.", "",
              "| controller | push | survives [N] | falls at [N] | impulse [N s] | "
              "Δv of the COM [m/s] | ΔCP [mm] | trials |", "|" + "---|" * 8]  # fmt: skip
        mass = biped_mass()
        for x in res.pushes:
            dv = x.impulse / mass
            L.append(f"| {x.controller} | {x.description} | {x.force:.1f} | "
                     f"{'none fell' if x.first_failing is None else f'{x.first_failing:.1f}'} | "
                     f"{x.impulse:.2f} | {dv:.3f} | {1e3 * dv / plan.omega:.0f} | "
                     f"{len(x.trials)} |")  # fmt: skip
        L += ["", f"Bisection tolerance {res.pushes[0].tolerance:g} N. Δv = impulse / "
              f"{mass:.1f} kg; ΔCP = Δv/ω, the jump of the capture point the push causes.", ""]
        L += _push_discussion(res)
        L += ["![push recovery](figures/push_recovery.png)", ""]
    else:
        L += ["(not run: `--no-push`)", ""]
    L += ["## Push recovery by stepping (torque control)", ""]
    if res.pushes_stepping:
        mass = biped_mass()
        L += ["The same forward push (mid step 2, bisection from 0 N) on the biped with torque "
              "control (`BipedParameters.torque_control`, the `BipedPlant` parameter "
              "`torque_control`), with fixed footholds and with location + timing "
              "adjustment (the biped's adjuster settings, `cpmodel.biped.biped_gait`): the "
              "push recovery of issue 10.", "",
              "| controller | footholds | survives [N] | falls at [N] | impulse [N s] | "
              "Δv of the COM [m/s] | trials |", "|" + "---|" * 7]  # fmt: skip
        for x in res.pushes_stepping:
            L.append(f"| {x.controller} | {ADJUSTMENT_LABELS[x.step_adjustment]} | "
                     f"{x.force:.1f} | "
                     f"{'none fell' if x.first_failing is None else f'{x.first_failing:.1f}'} | "
                     f"{x.impulse:.2f} | {x.impulse / mass:.3f} | {len(x.trials)} |")  # fmt: skip
        by = {(x.controller, x.step_adjustment): x.force for x in res.pushes_stepping}
        ratios = [f"{c.upper()} {by[(c, 'timing')] / by[(c, 'fixed')]:.1f}×"
                  for c in dict.fromkeys(x.controller for x in res.pushes_stepping)
                  if by.get((c, "fixed")) and (c, "timing") in by]  # fmt: skip
        if ratios:
            L += ["", "Stepping multiplies the survivable forward push by " + ", ".join(ratios)
                  + " (location + timing against fixed footholds, both with torque control)."]
        L += [""]
    else:
        L += ["(not run: `--quick` or `--no-push`)", ""]
    L += ["## Push-recovery map", ""]
    if res.push_map is not None:
        pts = res.push_map.points
        L += [f"{len(pts)} searches ({sum(p.n_runs for p in pts)} simulations, "
              f"{sum(p.wall_time for p in pts):.0f} s): the largest force of a "
              f"{1e3 * res.push_map.settings.duration:.0f} ms torso push with every grid "
              "force below it surviving; details, polar plots and heat maps in "
              "[push_map/push_map.md](push_map/push_map.md).", *push_map_table(res.push_map),
              ""]  # fmt: skip
    else:
        L += ["(not run: `cpwalk biped --push-map`)", ""]
    # ---------------------------------------------------------------- render
    L += ["## Rendering", ""]
    if res.render is not None:
        rel = [f.relative_to(path.parent) if f.is_relative_to(path.parent) else f
               for f in (res.render.gif, *res.render.key_frames)]
        L += [f"Offscreen ({res.render.backend}), {res.render.n_frames} frames: "
              f"`{rel[0]}`; key frames " + ", ".join(f"`{r}`" for r in rel[1:]) + ".", "",
              f"![walking biped]({rel[0]})", ""]  # fmt: skip
    else:
        L += [res.render_note or "(not rendered: `--no-render`)", ""]
    # ---------------------------------------------------------------- timings
    L += ["## Runtime", ""]
    for k, v in res.timings.items():
        L.append(f"- {k}: {v:.1f} s")
    L += ["", "## Figures", ""]
    for f in res.files:
        if f.suffix == ".png" and f.parent.name == "figures":
            L.append(f"- `figures/{f.name}`")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(L) + "\n")
    return path


def _push_discussion(res: BipedBenchResult) -> list[str]:
    """Ranking of the push searches and the common-push response, computed from them."""
    best = {}
    for k in dict.fromkeys(x.case for x in res.pushes):
        rows = [x for x in res.pushes if x.case == k]
        best[k] = max(rows, key=lambda x: x.force)
    L = ["- Most robust per push: " + ", ".join(f"{k.replace('_', ' ')}: {v.controller} "
                                                f"({v.force:.1f} N)" for k, v in best.items())
         + "."]  # fmt: skip
    cpt_most = all(v.controller == "cpt" for v in best.values())
    L.append(
        "- The paper found CPT the most robust (against the swing-leg impact and modelling "
        "errors on the real robot); in these push searches CPT "
        + ("survives the largest push in every case, in agreement with it."
           if cpt_most else
           "is not the most robust in "
           + ", ".join(k.replace("_", " ") for k, v in best.items() if v.controller != "cpt")
           + ", which contradicts it for pushes.")
    )
    if res.push_responses:
        f = res.push_responses[0].force
        resp = {x.controller: x for x in res.push_responses}
        L.append(
            f"- At a common forward push of {f:.1f} N (1.5 x CPT's limit), over the rest of "
            "the pushed step: " + "; ".join(
                f"{x.controller} {'falls at ' + f'{x.fall_time:.2f} s' if x.fallen else 'survives'}"
                f", commanded ZMP clipped to the foot edge {100 * x.cmd_at_edge:.0f} % and "
                f"measured ZMP within 5 mm of the edge {100 * x.meas_at_edge:.0f} % of the time, "
                f"CP error at the step end {_mm(x.cp_error_at_step_end, 1)} mm"
                for x in res.push_responses) + "."
        )
        if "cpt" in resp and "cps" in resp:
            w, p = res.plan.omega, res.plan.params
            c, s_ = resp["cpt"], resp["cps"]
            more = c.cmd_at_edge > s_.cmd_at_edge
            L.append(
                f"- CPT's constant gain K = {cp_gain(w, p.dT):.1f} (dT = {1e3 * p.dT:g} ms) vs "
                f"CPS's K = {cp_gain(w, p.step_time):.2f} early in a step (dT = t_step = "
                f"{p.step_time:g} s): after the push CPT's command sat at the foot edge "
                f"{'more' if more else 'not more'} often than CPS's "
                f"({100 * c.cmd_at_edge:.0f} % vs {100 * s_.cmd_at_edge:.0f} %), and "
                + ("CPS survived the common push while CPT fell: the high gain's saturation "
                   "at the edge is where CPT loses (the paper's argument for CPS in push "
                   "recovery, Sec. VI)." if (c.fallen and not s_.fallen) else
                   f"CPT {'fell' if c.fallen else 'survived'}, CPS "
                   f"{'fell' if s_.fallen else 'survived'}: the common push does not separate "
                   "them by saturation alone.")
            )
    L.append("")
    return L


def _discussion(res: BipedBenchResult) -> list[str]:
    """Interpretation of the findings, with the numbers it rests on."""
    m, lm, im = res.metrics, res.lip_metrics, res.impacts
    ratio = {c: m[c].rms_cp_error / max(lm[c].rms_cp_error, 1e-12) for c in CONTROLLERS}
    out = [
        "Discussion:",
        "",
        "- Multibody effects: RMS CP error biped / ideal LIP "
        + ", ".join(f"{c} {ratio[c]:.1f}" for c in CONTROLLERS)
        + (" (larger on the biped for every controller)" if min(ratio.values()) > 1.0
           else " (not larger on the biped for "
           + ", ".join(c for c in CONTROLLERS if ratio[c] <= 1.0) + ")")
        + "; the ideal LIP realises its commanded ZMP exactly, the biped's measured ZMP "
        "deviates from the command by (RMS) "
        + ", ".join(f"{c} {_mm(m[c].rms_zmp_tracking_error, 1)}" for c in CONTROLLERS)
        + " mm.",
        *_impact_lines(res),
    ]
    f = {str(x["claim"]): x for x in biped_findings(res)}
    misses = [k for k, v in f.items() if v.get("biped") is False]
    if misses:
        out.append("- Discrepancies with the paper on the biped: " + "; ".join(misses) + ".")
    tr = {c: m[c].rms_zmp_tracking_error for c in CONTROLLERS}
    if tr["preview"] <= max(tr["cpt"], tr["cps"]):
        rough = {c: command_roughness(res.runs[c]) for c in CONTROLLERS}
        smooth = min(CONTROLLERS, key=rough.__getitem__)
        best_tr, worst_tr = min(tr, key=tr.__getitem__), max(tr, key=tr.__getitem__)
        out.append(
            "- ZMP tracking: the preview controller's ZMP is not tracked worse than the CP "
            "controllers' (the paper's finding does not hold here). Sample-to-sample RMS "
            "change of the commanded ZMP CPT / CPS / preview "
            + " / ".join(f"{1e6 * rough[c]:.1f}" for c in CONTROLLERS) + " µm: the "
            f"smoothest command is {smooth}'s; tracked best: {best_tr}, worst: {worst_tr}"
            + (" — the smoother the command, the better the biped's inner ZMP loop follows "
               "it." if (smooth == best_tr) else ".")
            + " (The paper's preview errors came from the ZMP/COM stabiliser of its [5] on the "
            "real robot, which this model does not reproduce.)"
        )
    cx, cy = m["cps"].rms_cp_error_x, m["cps"].rms_cp_error_y
    lcx, lcy = lm["cps"].rms_cp_error_x, lm["cps"].rms_cp_error_y
    if cx <= cy:
        out.append(
            f"- CPS x vs. y: the paper's CPS errors were larger in x (swing legs accelerated "
            f"in the sagittal plane); here x {_mm(cx)} mm <= y {_mm(cy)} mm on the biped, "
            + ("as" if lcx <= lcy else "unlike")
            + f" on the ideal LIP (x {_mm(lcx)} / y {_mm(lcy)} mm); the swing legs "
            f"({leg_mass():.1f} kg each of {biped_mass():.1f} kg) change the x error by a "
            f"factor {cx / max(lcx, 1e-12):.2f} relative to the LIP."
        )
    eos_b = _mean(m["cps"].cp_error_end_of_step)
    mid_b = _mean(m["cps"].cp_error_mid_step)
    if eos_b is not None and mid_b is not None and eos_b >= mid_b:
        d_min = res.plan.params.dT_min
        lead = _mean([v for c in CONTROLLERS for v in im[c].contact_lead])
        before = _mean(_errors_before_saturation(res.runs["cps"]))
        out.append(
            "- CPS end of step: its error at the very end of a step "
            f"({_mm(eos_b)} mm) is not smaller than mid-step ({_mm(mid_b)} mm): with dT "
            f"saturated at dT_min = {1e3 * d_min:g} ms the error to ξ_eos decays only to "
            f"{100 * saturated_decay(res.plan.omega, d_min):.0f} % in the last "
            f"{1e3 * d_min:g} ms"
            + (f", and the swing sole touches the floor {1e3 * lead:.0f} ms before the planned "
               "touchdown on average" if lead is not None and lead > 0 else "")
            + f". Just before the saturation the CPS error is {_mm(before)} mm on the biped."
        )
    return out


def _impact_lines(res: BipedBenchResult) -> list[str]:
    """The swing-leg impact as measured (contact lead, ZMP jump, margins), sentence by
    sentence only where the numbers support it."""
    m, im = res.metrics, res.impacts
    lead = {c: _mean(im[c].contact_lead) for c in CONTROLLERS}
    leads = [v for v in lead.values() if v is not None]
    if not leads:
        return [f"- Swing-leg impact: contact lead {MISSING} (no completed step)."]
    mean_lead = float(np.mean(leads))
    pk_y = max(max(im[c].zmp_peak_y or [float("nan")]) for c in CONTROLLERS)
    pk_x = max(max(im[c].zmp_peak_x or [float("nan")]) for c in CONTROLLERS)
    rms_y = max(im[c].zmp_rms_mid_y for c in CONTROLLERS)
    text = ("- Swing-leg impact: the swing sole reaches the floor "
            + (f"{1e3 * mean_lead:.0f} ms before" if mean_lead > 0
               else f"{-1e3 * mean_lead:.0f} ms after")
            + " the planned touchdown on average (CPT / CPS / preview "
            + " / ".join(MISSING if lead[c] is None else f"{1e3 * lead[c]:.0f}"  # type: ignore[operator]
                         for c in CONTROLLERS) + " ms)")  # fmt: skip
    if mean_lead > 0:
        text += (", as in the paper's experiment (premature impact). Around the touchdown the "
                 f"measured ZMP deviates from the command by up to {_mm(pk_y, 0)} mm (y) / "
                 f"{_mm(pk_x, 0)} mm (x), "
                 + (f"{pk_y / rms_y:.0f} x" if rms_y > 0 else "against")
                 + f" the mid-step RMS ({_mm(rms_y, 1)} mm, y).")  # fmt: skip
    else:
        text += "; no premature impact."
    out = [text]
    mins = {c: m[c].min_zmp_margin for c in CONTROLLERS}
    away = {c: im[c].zmp_margin_away for c in CONTROLLERS}
    if min(mins.values()) < 0 <= min(away.values()):
        out.append(
            "- The measured ZMP leaves the *planned* support polygon (min margin "
            + " / ".join(_mm(mins[c], 0) for c in CONTROLLERS)
            + " mm) only inside the touchdown windows [t_e − 60 ms, t_e + 30 ms], where the "
            "swing foot already carries load while the plan still says single support; "
            "outside them it stays inside by at least "
            + " / ".join(_mm(away[c], 1) for c in CONTROLLERS) + " mm (CPT / CPS / preview)."
        )
    else:
        out.append(
            "- Min margin of the measured ZMP to the planned support polygon "
            + " / ".join(_mm(mins[c], 1) for c in CONTROLLERS)
            + " mm overall, " + " / ".join(_mm(away[c], 1) for c in CONTROLLERS)
            + " mm outside the touchdown windows (CPT / CPS / preview)."
        )
    return out


def _mbd_section(res: BipedBenchResult) -> list[str]:
    kz0 = BipedParameters().zmp_feedback
    w = res.plan.omega
    L = ["## Model-based-design loop: identified ZMP lag → analysis → LIP prediction", ""]
    L += [
        "1. Identification: first-order lag T ṗ = p_cmd − p (eq. 24) from the commanded to "
        "the measured ZMP, output-error fit of both axes "
        "(`verification.biped.identification.identify_zmp_lag`); "
        "r² of the simulated first-order response against the measured ZMP.",
        f"2. Analysis (Sec. IV, `verification.analysis`): stable iff T < 1/ω = {1 / w:.4f} s "
        "(margin 1/ω − T), dT_crit of eq. (28) vs. the law's dT (real poles, no overshoot, "
        "iff dT > dT_crit), poles of (26), phase and delay margin of the loop broken at the ZMP "
        "command.",
        "3. Prediction: the `LipPlant` FMU with the identified T (and with T = 0) under the "
        "same controller and plan; RMS of biped minus LIP over the identification window "
        "(COM: the biped's estimate, which the controller sees; 'true' = simulator COM).",
        "",
        f"Runs that fall are identified on the first seconds only: [0, min({FALLEN_WINDOW} s, "
        f"t_fall − {FALL_GUARD} s)], the initial double support and the first two steps.",
        "",
        "| controller | k_z | walked? | window [s] | T [ms] | T_x / T_y [ms] | r² | residual "
        "RMS [mm] | 1/ω − T [s] | dT [s] | dT_crit [ms] | poles of (26) [1/s] | PM [deg] | "
        "delay margin [ms] |",
        "|" + "---|" * 14,
    ]
    for x in res.lags:
        poles = ", ".join(f"{re:.3g}{im:+.3g}j" if abs(im) > 1e-9 else f"{re:.3g}"
                          for re, im in x.poles)  # fmt: skip
        walked = "yes" if x.fall_time is None else f"fell at {x.fall_time:.2f} s"
        L.append(
            f"| {x.controller} | {x.zmp_feedback:g} | {walked} | {x.t_min:.1f}–{x.t_max:.1f} | "
            f"{1e3 * x.fit.T:.3f} | {1e3 * x.fit.T_x:.3f} / {1e3 * x.fit.T_y:.3f} | "
            f"{x.fit.r_squared:.4f} | {_mm(x.fit.rms_residual, 1)} | {x.lag_margin:.4f} | "
            f"{x.dT:g} | {1e3 * x.dT_crit:.2f} | {poles} | {x.margins.phase_margin:.1f} | "
            f"{1e3 * x.margins.delay_margin:.0f} |"
        )
    L += ["", "LIP prediction of the biped (RMS of biped − LIP, mm):", "",
          "| controller | k_z | window [s] | LIP lag | COM x | COM y | CP x | CP y | COM | CP | "
          "true COM | max COM | max CP |", "|" + "---|" * 13]  # fmt: skip
    for x in res.predictions:
        lab = f"T_id = {1e3 * x.zmp_lag:.2f} ms" if x.label == "Tid" else "T = 0"
        L.append(
            f"| {x.controller} | {x.zmp_feedback:g} | 0–{x.t_max:.1f} | {lab} | "
            f"{_mm(x.rms_com_x)} | {_mm(x.rms_com_y)} | {_mm(x.rms_cp_x)} | {_mm(x.rms_cp_y)} | "
            f"{_mm(x.rms_com)} | {_mm(x.rms_cp)} | {_mm(x.rms_true_com)} | {_mm(x.max_com)} | "
            f"{_mm(x.max_cp)} |"
        )
    L.append("")
    # interpretation, computed
    nominal = [x for x in res.lags if x.zmp_feedback == kz0]
    if nominal:
        Ts = [x.fit.T for x in nominal]
        r2 = [x.fit.r_squared for x in nominal]
        better = []
        for x in nominal:
            try:
                a = res.prediction(x.controller, kz0, "Tid").rms_cp
                b = res.prediction(x.controller, kz0, "T0").rms_cp
            except KeyError:
                continue
            better.append((x.controller, a, b))
        wt = w * max(Ts)
        dtc = max(x.dT_crit for x in nominal)
        real = all(x.real_poles for x in nominal)
        L.append(
            f"- At the default k_z = {kz0:g}: identified T = {1e3 * min(Ts):.2f}–"
            f"{1e3 * max(Ts):.2f} ms (r² {min(r2):.4f}–{max(r2):.4f}); ωT ≤ {wt:.4f}, "
            + ("inside" if wt < 1.0 else "**outside**") + " the stability limit T < 1/ω "
            f"({100 * wt:.1f} % of it); dT_crit = {1e3 * dtc:.2f} ms "
            + (f"({dtc / max(Ts):.2f} T) " if max(Ts) > 0 else "")
            + ("below" if real else "**not below**") + " the laws' dT = "
            + ", ".join(f"{x.controller} {1e3 * x.dT:g} ms" for x in nominal) + ": "
            + ("real poles, no CP overshoot from the lag." if real
               else "complex poles: the lag makes the CP loop overshoot.")
            + f" Share of the ZMP variance the first-order lag leaves unexplained: "
            f"{100 * (1 - min(r2)):.2f} % at most."
        )
        if better:
            worst = max(max(a, b) for _c, a, b in better)
            change = max(abs(a - b) / b for _c, a, b in better if b > 0) if any(
                b > 0 for _c, _a, b in better) else float("nan")
            L.append(
                f"- The LIP predicts the biped's CP to within {_mm(worst)} mm RMS (largest over "
                "the controllers, with or without the lag); the identified lag changes the "
                f"prediction by at most {100 * change:.0f} % (RMS CP error with T_id vs. "
                "T = 0: " + ", ".join(f"{c} {_mm(a)} vs {_mm(b)} mm" for c, a, b in better)
                + ")."
            )
    low = [x for x in res.lags if x.zmp_feedback != kz0]
    for x in low:
        try:
            a = res.prediction(x.controller, x.zmp_feedback, "Tid")
            b = res.prediction(x.controller, x.zmp_feedback, "T0")
        except KeyError:
            continue
        if x.fall_time is None:
            fate = "walks"
        else:
            run = res.sweep_runs[(x.controller, x.zmp_feedback)]
            cmd, meas = zmp_at_edge(run, x.fall_time - 1.0, x.fall_time)
            fate = (f"falls at {x.fall_time:.2f} s"
                    + (" although the linear loop (26) with the identified lag is stable"
                       if x.stable else "")
                    + f"; in the last second before the fall the measured ZMP is within 5 mm "
                    f"of the foot edge {100 * meas:.0f} % of the time (commanded ZMP clipped "
                    f"{100 * cmd:.0f} %)")  # fmt: skip
        L.append(
            f"- k_z = {x.zmp_feedback:g}, {x.controller}: T = {1e3 * x.fit.T:.1f} ms with r² = "
            f"{x.fit.r_squared:.3f} on {x.t_min:.1f}–{x.t_max:.1f} s; dT_crit = "
            f"{1e3 * x.dT_crit:.0f} ms {'>' if x.dT_crit > x.dT else '<'} dT = {1e3 * x.dT:.0f} ms "
            f"({'complex' if x.dT_crit > x.dT else 'real'} poles); the robot {fate}. LIP "
            f"prediction RMS CP {_rms_cp_text(a.rms_cp)} with T_id vs "
            f"{_rms_cp_text(b.rms_cp)} with T = 0."
        )
    fell_stable = [x for x in low if x.fall_time is not None and x.stable]
    if fell_stable and nominal:
        r2_nom = min(x.fit.r_squared for x in nominal)
        L.append(
            "- With weaker ZMP feedback the robot fell in "
            + ", ".join(f"{x.controller} (k_z = {x.zmp_feedback:g})" for x in fell_stable)
            + " although the linear loop (26) with the identified lag is stable: the LIP "
            "with one lag parameter does not predict these falls. The fit explains "
            + ", ".join(f"{100 * x.fit.r_squared:.1f} %" for x in fell_stable)
            + f" of the ZMP variance there vs. {100 * r2_nom:.1f} % at k_z = {kz0:g}, so the "
            "identified lag is a usable design input only "
            + ("at the default gain." if all(x.fit.r_squared < r2_nom for x in fell_stable)
               else "where its r² is high.")
        )
    L += ["", "![ZMP lag fit](figures/zmp_lag_fit.png)", "",
          "![LIP prediction of the biped](figures/lip_prediction.png)", ""]  # fmt: skip
    return L
