"""``report.md`` of the LIP benchmark: metrics tables, the paper's findings, sweeps, speed."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cpmodel.cp_control import cp_gain
from cpmodel.simulation import SimulationResult
from verification.bench_figures import PREVIEW_HORIZON

if TYPE_CHECKING:
    from verification.benchmark import BenchmarkResult

__all__ = [
    "MISSING",
    "decay_time_constants",
    "paper_findings",
    "saturated_decay",
    "sweep_limits",
    "write_benchmark_report",
]


#: How a value that was not measured (or is undefined) is printed in a report.
MISSING = "missing"


def _mm(x: float | None) -> str:
    return MISSING if x is None or not np.isfinite(x) else f"{1e3 * x:.2f}"


def _ms(x: float | None) -> str:
    return MISSING if x is None or not np.isfinite(x) else f"{1e3 * x:.0f} ms"


def saturated_decay(omega: float, dT_min: float) -> float:
    r"""Factor by which CPS's CP error to :math:`\xi_{eos}` decays over the last ``dT_min``
    of a step, where its dT is saturated at ``dT_min``.

    With the law (12) written as :math:`p = \xi_d + K(\xi - \xi_d)`, :math:`K` =
    :func:`cpmodel.cp_control.cp_gain`, the error obeys :math:`\dot e = \omega(1 - K) e`
    (eq. 15), so over ``dT_min`` it shrinks by :math:`e^{\omega (1 - K)\,dT_{min}}`.

    Parameters
    ----------
    omega : float
        LIP natural frequency [1/s].
    dT_min : float
        CPS's lower bound of dT [s].
    """
    return float(np.exp(omega * (1.0 - cp_gain(omega, dT_min)) * dT_min))


def _mean(values: list[float]) -> float | None:
    """Mean of ``values``; ``None`` if empty (no step: ``n_steps = 0``)."""
    return float(np.mean(values)) if values else None


def decay_time_constants(run: SimulationResult, start_fraction: float = 0.0) -> list[float]:
    """Time for the CP error to fall to 1/e of its value at each single-support phase start.

    Measured from the phase start; ``nan`` where it does not fall within the phase.
    """
    err = np.linalg.norm(run.xy("cp") - run.xy("cp_ref"), axis=1)
    t = run.time
    out = []
    for ph in run.plan.phases[1:-1]:
        i0 = int(np.searchsorted(t, ph.t_start - 1e-9))
        i1 = int(np.searchsorted(t, ph.t_end - 1e-9))
        e0 = err[i0]
        seg = err[i0:i1]
        below = np.nonzero(seg < e0 / np.e)[0]
        out.append(float(t[i0 + below[0]] - t[i0]) if (e0 > 1e-12 and len(below)) else np.nan)
    return out


def _errors_before_end(run: SimulationResult) -> list[float]:
    """CP error at ``t_end - dT_min`` of every single-support phase (before CPS saturates)."""
    err = np.linalg.norm(run.xy("cp") - run.xy("cp_ref"), axis=1)
    d_min = run.plan.params.dT_min
    idx = [int(np.searchsorted(run.time, ph.t_end - d_min - 1e-9))
           for ph in run.plan.phases[1:-1]]  # fmt: skip
    return [float(err[i]) for i in idx if i < len(err)]


def paper_findings(res: BenchmarkResult) -> list[dict[str, object]]:
    """The qualitative findings of Sec. V-A, each with our numbers and a verdict."""
    m = res.metrics
    scen = sorted({s for (c, s) in m if c in ("cpt", "cps", "preview")})
    have = all((c, s) in m for c in ("cpt", "cps", "preview") for s in scen)
    findings: list[dict[str, object]] = []
    if not have or not scen or res.plan.n_steps == 0:
        return findings
    lags = {s: m[("preview", s)].com_lag for s in scen}
    lag_cps = {s: m[("cps", s)].com_lag for s in scen}
    have_lags = all(lags[s] is not None for s in scen)
    findings.append({
        "claim": "the preview controller's action is delayed with respect to the CP controllers",
        "numbers": "COM lag of preview behind CPT: "
        + ", ".join(f"{s} {_ms(lags[s])}" for s in scen)
        + "; CPS behind CPT: " + ", ".join(f"{s} {_ms(lag_cps[s])}" for s in scen),
        # undecided (None) where a lag is missing: a missing value is no evidence either way
        "confirmed": all(lags[s] > 0 for s in scen) if have_lags else None,  # type: ignore[operator]
    })
    best = {s: min(("cpt", "cps", "preview"), key=lambda c: m[(c, s)].rms_cp_error) for s in scen}
    findings.append({
        "claim": "CPT tracks the reference best (smallest CP error)",
        "numbers": "; ".join(
            f"{s}: RMS CP error CPT {_mm(m[('cpt', s)].rms_cp_error)} / CPS "
            f"{_mm(m[('cps', s)].rms_cp_error)} / preview {_mm(m[('preview', s)].rms_cp_error)}"
            " mm" for s in scen),
        "confirmed": all(best[s] == "cpt" for s in scen),
        "detail": "best per scenario: " + ", ".join(f"{s}: {best[s]}" for s in scen),
    })
    mid = {c: {s: _mean(m[(c, s)].cp_error_mid_step) for s in scen}
           for c in ("cpt", "cps")}  # fmt: skip
    eos = {c: {s: _mean(m[(c, s)].cp_error_end_of_step) for s in scen}
           for c in ("cpt", "cps")}  # fmt: skip
    findings.append({
        "claim": "CPS deviates more than CPT mid-step",
        "numbers": "; ".join(f"{s}: mean mid-step CP error CPS {_mm(mid['cps'][s])} vs CPT "
                             f"{_mm(mid['cpt'][s])} mm" for s in scen),
        "confirmed": all(mid["cps"][s] > mid["cpt"][s] for s in scen),  # type: ignore[operator]
    })
    findings.append({
        "claim": "CPS ends each step close to the reference (smaller error at the end of a "
        "step than mid-step)",
        "numbers": "; ".join(f"{s}: CPS end-of-step {_mm(eos['cps'][s])} vs mid-step "
                             f"{_mm(mid['cps'][s])} mm" for s in scen),
        "confirmed": all(eos["cps"][s] < mid["cps"][s] for s in scen),  # type: ignore[operator]
        "detail": _saturation_detail(res, scen, mid["cps"]),
    })
    amp = {c: {s: m[(c, s)].zmp_cmd_peak_to_peak_x + m[(c, s)].zmp_cmd_peak_to_peak_y
               for s in scen} for c in ("cpt", "cps")}  # fmt: skip
    findings.append({
        "claim": "CPT has the larger ZMP amplitude (higher gains than CPS)",
        "numbers": "; ".join(f"{s}: peak-to-peak of p_cmd - p_ideal (x + y) CPT "
                             f"{_mm(amp['cpt'][s])} vs CPS {_mm(amp['cps'][s])} mm" for s in scen),
        "confirmed": all(amp["cpt"][s] > amp["cps"][s] for s in scen),
    })
    return findings


def _saturation_detail(
    res: BenchmarkResult, scen: list[str], mid: dict[str, float | None]
) -> str:
    """What CPS's error does before and in the window where its dT is saturated (computed)."""
    d_min = res.plan.params.dT_min
    before = {s: _mean(_errors_before_end(res.runs[("cps", s)])) for s in scen}
    steers = [s for s in scen if before[s] is not None and mid[s] is not None
              and before[s] < mid[s]]  # type: ignore[operator]  # fmt: skip
    verdict = ("so CPS steers the CP back towards the reference before the saturation"
               if len(steers) == len(scen) else
               "so CPS does not reduce its mid-step error before the saturation in "
               + ", ".join(s for s in scen if s not in steers))  # fmt: skip
    decay = saturated_decay(res.plan.omega, d_min)
    return (
        f"dT_min = {1e3 * d_min:g} ms before the end of each step the CPS error is "
        + ", ".join(f"{s} {_mm(before[s])} mm" for s in scen)
        + " (mid-step " + ", ".join(f"{s} {_mm(mid[s])} mm" for s in scen) + f"), {verdict}; "
        f"with dT saturated at dT_min the error to ξ_eos decays as e^(ω(1 - K) t), "
        f"K = {cp_gain(res.plan.omega, d_min):.2f}, i.e. to {100 * decay:.0f} % over the last "
        f"{1e3 * d_min:g} ms"
    )


def sweep_limits(sweeps: list) -> dict[tuple[str, str, float], tuple[str, str]]:  # type: ignore[type-arg]
    """Per (controller, parameter, lag): last stable and first failing sweep value."""
    groups: dict[tuple[str, str, float], list] = {}  # type: ignore[type-arg]
    for sp in sweeps:
        key = (sp.controller, sp.parameter, sp.zmp_lag if sp.parameter == "dT" else -1.0)
        groups.setdefault(key, []).append(sp)
    out = {}
    for (c, par, lag), pts in groups.items():
        pts = sorted(pts, key=lambda p: p.value)
        ok = [p.value for p in pts if p.stable]
        bad = [p.value for p in pts if not p.stable]
        first_bad = min(bad) if bad else None
        last_ok = max((v for v in ok if first_bad is None or v < first_bad), default=None)
        out[(c, par, lag)] = (
            "–" if last_ok is None else f"{last_ok:g} s",
            "(none in the sweep)" if first_bad is None else f"{first_bad:g} s",
        )
    return out


def _why_lines(res: BenchmarkResult) -> list[str]:
    """Why CPT and CPS end a phase off ξ_eos on the ideal LIP, stated only as far as the
    measured runs show it."""
    plan, p = res.plan, res.plan.params
    w, dT = plan.omega, p.dT
    lam = w * (1.0 - cp_gain(w, dT))  # closed-loop eigenvalue of eq. (15)
    out: list[str] = []
    if ("cpt", "nominal") in res.metrics:
        mt = res.metrics[("cpt", "nominal")]
        eos = _mean(mt.cp_error_end_of_step)
        if mt.projection_active_fraction > 0.0 and eos is not None and eos > 1e-9:
            out.append(
                "- CPT: in the last dT of a phase its target ξ_ref(t + dT) lies on the next "
                "phase's path; eq. (12) then asks for a ZMP outside the current foot, the "
                f"projection clipped it ({100 * mt.projection_active_fraction:.1f} % of the "
                f"time) and the CP ended the phases {_mm(eos)} mm off ξ_eos on average."
            )
        else:
            out.append(
                f"- CPT: the projection was active {100 * mt.projection_active_fraction:.1f} % "
                f"of the time and the mean end-of-step CP error is {_mm(eos)} mm: no clipping "
                "error to explain."
            )
        out.append(
            f"  After a phase switch the error decays with the closed-loop eigenvalue "
            f"ω(1 - K) = {lam:.1f} 1/s (1/e time {-1e3 / lam:.0f} ms, eq. 15; measured 1/e "
            "times after each step start: "
            + ", ".join(_ms(v) for v in decay_time_constants(res.runs[("cpt", "nominal")]))
            + ")."
        )
    if ("cps", "nominal") in res.metrics:
        d_min = p.dT_min
        out.append(
            f"- CPS aims at ξ_eos with dT = the remaining step time, held at dT_min = "
            f"{1e3 * d_min:g} ms at the end of a step, where its error decays only to "
            f"{100 * saturated_decay(w, d_min):.0f} % (measured end-of-step error "
            f"{_mm(_mean(res.metrics[('cps', 'nominal')].cp_error_end_of_step))} mm)."
        )
    return out


def _sweep_lines(res: BenchmarkResult) -> list[str]:
    """Where the sweeps failed relative to the linear limit T < 1/ω, with the measured
    clipping and real-ZMP margin of the failing runs."""
    limit = 1.0 / res.plan.omega
    bad_lag = [sp for sp in res.sweeps if sp.parameter == "zmp_lag" and not sp.stable]
    out: list[str] = []
    if not bad_lag:
        return ["No run of the ZMP-lag sweep failed."]
    first = min(sp.value for sp in bad_lag)
    where = ("below" if first < limit else "at or above")
    out.append(
        f"The first failing ZMP lag of the sweep, T = {first:g} s, is {where} the linear limit "
        f"1/ω = {limit:.4f} s ({first / limit:.2f} × 1/ω)."
    )
    if first < limit:
        clipped = float(np.mean([sp.projection_active_fraction for sp in bad_lag]))
        margin = min(sp.min_zmp_margin for sp in bad_lag)
        out.append(
            f"In the failing runs the tilting avoidance clipped the command "
            f"{100 * clipped:.0f} % of the time on average, and the real (lagged) ZMP "
            + (f"left the foot by up to {_mm(-margin)} mm (min real-ZMP margin), which a real "
               "robot cannot do: the support polygon, not the linear loop, ended these walks."
               if margin < 0 else f"stayed inside the foot (min margin {_mm(margin)} mm).")
        )
    return out


def write_benchmark_report(res: BenchmarkResult, path: Path) -> Path:
    """Write ``report.md``."""
    plan = res.plan
    p = plan.params
    lines = ["# cpwalk LIP benchmark (paper Sec. V-A, Fig. 13)", ""]
    if plan.footsteps:  # a footstep plan: its steps are in the phase table below
        walk = (f"footstep plan of {plan.n_steps} steps over {plan.duration:g} s, final feet "
                f"yaw {np.degrees(plan.records[-1, 4]):.1f}° / "
                f"{np.degrees(plan.records[-1, 7]):.1f}°")  # fmt: skip
    else:
        walk = (f"{p.n_steps} steps of {p.step_length} m, {p.step_time} s per step, step width "
                f"{p.step_width} m")  # fmt: skip
    lines += [
        f"Plan: {walk}, feet {p.foot_length} x {p.foot_width} m, z_c = {p.com_height} m "
        f"(ω = {plan.omega:.4f} 1/s), initial/final double support "
        f"{plan.records[0, 1]:g} / {plan.records[-1, 1]:g} s, ξ_eos method '{p.eos_method}'. "
        f"CPT dT = {p.dT} s, CPS dT_min = {p.dT_min} s, preview {PREVIEW_HORIZON:g} s. "
        "Control period 1 ms, loop ordering of DESIGN.md.",
        "",
        f"Ideal ZMP margin to the support polygon edges (plan): {_mm(plan.zmp_margin)} mm.",
        "",
        "| phase | support | start [s] | ξ_start [m] | ξ_eos [m] | ideal ZMP [m] | margin [mm] |",
        "|---|---|---|---|---|---|---|",
    ]
    for ph in plan.phases:
        lines.append(
            f"| {ph.index} | {ph.support.name} | {ph.t_start:.2f} | {np.round(ph.cp_start, 4)} "
            f"| {np.round(ph.cp_end, 4)} | {np.round(ph.zmp, 4)} | {_mm(ph.zmp_margin)} |"
        )
    lines += ["", "## Metrics", "",
              "Definitions: `verification/metrics.py`. Lengths in mm, lag in ms; "
              "'proj' = share of samples where tilting avoidance changed the ZMP.", ""]  # fmt: skip
    header = ("| scenario | controller | RMS CP | max CP | RMS ZMP track | max ZMP track | "
              "min margin real/cmd | proj % | mean CP end-of-step | mean CP mid-step | "
              "max ZMP excursion | final COM err | final speed [mm/s] | COM lag | RTF |")
    lines += [header, "|" + "---|" * 15]
    for (c, s), mt in sorted(res.metrics.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        wall = res.timings.get((c, s))
        rtf = f"{res.runs[(c, s)].time[-1] / wall:.0f}x" if wall else "–"
        lines.append(
            f"| {s} | {c} | {_mm(mt.rms_cp_error)} | {_mm(mt.max_cp_error)} | "
            f"{_mm(mt.rms_zmp_tracking_error)} | {_mm(mt.max_zmp_tracking_error)} | "
            f"{_mm(mt.min_zmp_margin)} / {_mm(mt.min_zmp_cmd_margin)} | "
            f"{100 * mt.projection_active_fraction:.1f} | "
            f"{_mm(_mean(mt.cp_error_end_of_step))} | "
            f"{_mm(_mean(mt.cp_error_mid_step))} | {_mm(mt.max_zmp_excursion)} | "
            f"{_mm(mt.final_com_error)} | {1e3 * mt.final_com_speed:.3f} | "
            f"{'–' if mt.com_lag is None else f'{1e3 * mt.com_lag:.0f}'} | {rtf} |"
        )
    # eq. 12 claim and the default modes
    lines += ["", "## The ideal LIP: the paper's claim for eq. (12) and the default modes", ""]
    if ("cpt_extrapolate", "nominal") in res.metrics:
        me = res.metrics[("cpt_extrapolate", "nominal")]
        lines.append(
            f"- CPT with the current phase's reference extrapolated past its end: max CP error "
            f"{me.max_cp_error:.2e} m, max |p_cmd - p_ideal| "
            f"{res.extras.get('cpt_extrapolate_max_zmp_deviation', float('nan')):.2e} m: the "
            "commanded ZMP is the plan's piecewise-constant ideal ZMP and the CP follows ξ_ref "
            "to round-off, as the paper claims for (12)."
        )
    for c, label in (("cpt", "CPT (default: ξ_d taken in the next phase)"),
                     ("cps", "CPS (dT saturated at dT_min)")):  # fmt: skip
        if (c, "nominal") not in res.metrics:
            continue
        mt = res.metrics[(c, "nominal")]
        tau = decay_time_constants(res.runs[(c, "nominal")])
        lines.append(
            f"- {label}: max ZMP excursion from the ideal ZMP {_mm(mt.max_zmp_excursion)} mm, "
            f"projection active {100 * mt.projection_active_fraction:.1f} % of the time in "
            f"{mt.projection_episodes} episodes; CP error at the end of each phase "
            f"{', '.join(_mm(v) for v in mt.cp_error_end_of_step)} mm; 1/e decay time of the "
            f"CP error after each step start {', '.join(f'{1e3 * v:.0f}' for v in tau)} ms."
        )
    lines += [*_why_lines(res), ""]
    lines += ["## The paper's qualitative findings (Sec. V-A) against our numbers", ""]
    found = paper_findings(res)
    if not found:
        lines.append("(Needs CPT, CPS and preview in every scenario and at least one step: "
                     "run without `--controller` and with n_steps >= 1.)")  # fmt: skip
    for f in found:
        verdict = {True: "**confirmed**", False: "**not confirmed**"}.get(
            f["confirmed"], f"**undecided** ({MISSING} values)"  # type: ignore[arg-type]
        )
        lines.append(f"- {f['claim']}: {verdict}. {f['numbers']}.")
        if f.get("detail"):
            lines.append(f"  ({f['detail']})")
    lines += [
        "",
        "The paper's Fig. 13 comes from a multibody simulation (OpenHRP3) in which swing-leg "
        "dynamics perturb the LIP; on the ideal LIP most errors come from the phase "
        "transitions only. The preview controller is fed the conventional footstep ZMP "
        "reference (ankles in single support, midpoint in double support).",
        "",
    ]
    if res.sweeps:
        lines += ["## Stability sweeps", "",
                  "| controller | parameter | value | T [s] | stable | max CP err [mm] | "
                  "min real-ZMP margin [mm] | proj % |", "|---|---|---|---|---|---|---|---|"]
        for sp in res.sweeps:
            lines.append(
                f"| {sp.controller} | {sp.parameter} | {sp.value:g} | {sp.zmp_lag:g} | "
                f"{'yes' if sp.stable else '**no**'} | "
                f"{_mm(sp.max_cp_error) if sp.max_cp_error < 1.0 else '> 1000 (diverged)'} | "
                f"{_mm(sp.min_zmp_margin)} | {100 * sp.projection_active_fraction:.1f} |"
            )
        lines += ["", f"1/ω = {1 / plan.omega:.4f} s: the linear analysis (Sec. IV-C) predicts "
                  "divergence of the CP loop for T > 1/ω whatever dT. Where the walk fails "
                  "(last stable value / first failing value of the sweep):", ""]  # fmt: skip
        for (c, par, lag), (ok, bad) in sweep_limits(res.sweeps).items():
            where = f"T = {lag:g} s, " if par == "dT" else ""
            lines.append(f"- {c}, {where}{par}: stable up to {ok}, fails from {bad}")
        lines += ["", *_sweep_lines(res), ""]
    lines += ["## Speed", ""]
    for c in sorted({k[0] for k in res.timings}):
        lines.append(f"- {c}: {res.realtime_factor(c):.0f}x real time (median over its runs, "
                     "simulated seconds per wall second, this machine, this run)")  # fmt: skip
    lines += ["", "## Figures", ""]
    for f in res.files:
        if f.suffix == ".png":
            lines.append(f"![{f.stem}](figures/{f.name})")
    path.write_text("\n".join(lines) + "\n")
    return path
