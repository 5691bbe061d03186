r"""The CPS Floquet analysis on the walking benchmark, and the report's computed sentences.

* :func:`simulate_cps_free` runs CPS on a gait plan over the ideal or lagged LIP **without the
  support polygon** (no tilting avoidance, so the loop is exactly linear): one CasADi Function
  per control period composed of cpmodel's named Functions (plant output
  :func:`cpmodel.build_lip_plant_output`, CP (7) :func:`cpmodel.build_capture_point`, law
  (12) :func:`cpmodel.build_cp_control_law`, plant step :func:`cpmodel.build_lip_plant_step`
  with :func:`cpmodel.lip_discretization`), targets from
  :meth:`cpmodel.GaitPlan.controller_targets` (the controller's own CPS schedule), evaluated
  with :func:`cpmodel.chunked`. Same macro-step semantics as :func:`cpmodel.simulate_cp`.
* :func:`cps_periodic_walk`: a long walk (default 30 steps) twice, from the plan's start and
  from a perturbed COM; the difference of the two runs at the step boundaries is the
  homogeneous response, which grows or shrinks per step like the dominant Floquet multiplier
  of :func:`verification.cps_stability.cps_step_map` (sampled at the plan's Ts).
* :func:`cps_benchmark_sweep`: the benchmark's CPS ZMP-lag sweep
  (:func:`verification.benchmark.sweep_zmp_lag`, support polygon, five steps, standing at the
  end) next to the same sweep without the polygon, for comparison with the lag limit.
* :func:`explain_step_time_dependence`, :func:`explain_benchmark_gap`,
  :func:`explain_walk`: the report's sentences, computed from the numbers (a reversed
  number reverses the sentence).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from cpmodel._validation import check_finite, check_nonnegative, check_positive_int
from cpmodel.cp_control import ControlMode, build_cp_control_law, build_cps_dT
from cpmodel.errors import InvalidParameterError
from cpmodel.fast import BufferedFunction, chunked
from cpmodel.gait import GaitPlan, default_gait
from cpmodel.lip import build_capture_point
from cpmodel.plant import (
    LipPlant,
    LipPlantParameters,
    build_lip_plant_output,
    build_lip_plant_step,
)
from cpmodel.simulation import SimulationResult
from verification.benchmark import SWEEP_EXTRA_TIME, SweepPoint, sweep_point, sweep_zmp_lag
from verification.cps_stability import CpsStableLags, cps_floquet

__all__ = [
    "BenchmarkGap",
    "CpsWalk",
    "StepTimeDependence",
    "build_cps_free_step",
    "cps_benchmark_sweep",
    "cps_periodic_walk",
    "explain_benchmark_gap",
    "explain_step_time_dependence",
    "explain_walk",
    "simulate_cps_free",
    "simulate_cps_step",
    "step_time_dependence",
]

_CHUNK = 1024


@cache
def build_cps_free_step() -> ca.Function:
    """One control period of the CP law on the LIP without projection (2-D).

    ``(state (3x2), cp_desired, dT, com_bias, omega, Ad, Bd) -> (state_next, record)`` with
    ``record = [com, com_vel, zmp, cp, zmp_desired]`` (10 rows) at the start of the period.
    """
    state = ca.SX.sym("state", 3, 2)
    cpd, dT = ca.SX.sym("cp_desired", 2), ca.SX.sym("dT")
    bias, w = ca.SX.sym("com_bias", 2), ca.SX.sym("omega")
    ad, bd = ca.SX.sym("Ad", 3, 3), ca.SX.sym("Bd", 3, 2)
    com, vel, zmp, _ = build_lip_plant_output()(state, bias, w)
    cp = build_capture_point()(com, vel, w)
    p_d = build_cp_control_law()(cp, cpd, w, dT)
    nxt = build_lip_plant_step()(state, p_d, ca.DM.zeros(2), ad, bd)
    return ca.Function(
        "cps_free_step", [state, cpd, dT, bias, w, ad, bd], [nxt, ca.vertcat(com, vel, zmp, cp,
                                                                              p_d)],
        ["state", "cp_desired", "dT", "com_bias", "omega", "Ad", "Bd"], ["state_next", "record"],
    )  # fmt: skip


def simulate_cps_free(
    plan: GaitPlan,
    plant: LipPlantParameters | None = None,
    *,
    com0: Sequence[float] | None = None,
    extra_time: float = 0.0,
    mode: ControlMode = ControlMode.CPS,
) -> SimulationResult:
    """CPS on the LIP over ``plan`` without the support polygon (see the module docstring).

    Parameters
    ----------
    plan : GaitPlan
    plant : LipPlantParameters, optional
        Default: ideal LIP at the plan's COM height, Ts = 1 ms.
    com0 : array_like, optional
        Initial true COM position [m] (default the plan's start; at rest, ZMP under the COM).
    extra_time : float, optional
        Simulated time after the plan [s].
    mode : ControlMode, optional
        The CP law's targets: CPS (default) or, for campaigns on the ideal LIP, CPT (the
        plan's :meth:`~cpmodel.gait.GaitPlan.controller_targets` of that mode).

    Returns
    -------
    SimulationResult
        The DESIGN.md columns the metrics need (``zmp_cmd = zmp_des``, ``projection_case`` 1).
    """
    pp = plant if plant is not None else LipPlantParameters(
        com_height=plan.params.com_height, gravity=plan.params.gravity
    )
    if abs(pp.com_height - plan.params.com_height) > 1e-12:
        raise InvalidParameterError(
            "plant.com_height", pp.com_height, f"equal to the plan's {plan.params.com_height} m"
        )
    check_nonnegative(extra_time, "extra_time", "s")
    t = plan.time_grid(pp.Ts, extra_time)
    n = len(t)
    tg = plan.controller_targets(t, mode)
    c0 = plan.com_start if com0 is None else np.asarray(com0, dtype=float)
    lip = LipPlant(pp, c0, np.zeros(2))
    horizon = chunked(build_cps_free_step(), _CHUNK, accumulate=True)
    states, rec = horizon(
        n, lip.state.ravel(order="F"), tg.cp_desired, tg.dT.reshape(n, 1),
        np.asarray(pp.com_bias, dtype=float), pp.omega, lip.Ad.ravel(order="F"),
        lip.Bd.ravel(order="F"),
    )  # fmt: skip
    rec = rec.T
    cols: dict[str, np.ndarray] = {"time": t}
    for i, name in enumerate(("com", "com_v", "zmp", "cp", "zmp_des")):
        sx, sy = ("com_vx", "com_vy") if name == "com_v" else (f"{name}_x", f"{name}_y")
        cols[sx], cols[sy] = rec[2 * i].copy(), rec[2 * i + 1].copy()
    cols["zmp_cmd_x"], cols["zmp_cmd_y"] = cols["zmp_des_x"].copy(), cols["zmp_des_y"].copy()
    cols["cp_des_x"], cols["cp_des_y"] = tg.cp_desired[:, 0].copy(), tg.cp_desired[:, 1].copy()
    cols["cp_ref_x"], cols["cp_ref_y"] = tg.cp_ref[:, 0].copy(), tg.cp_ref[:, 1].copy()
    cols["dT_now"] = tg.dT.copy()
    cols["projection_case"] = np.ones(n, dtype=int)
    final = states[-1].reshape(3, 2, order="F")
    return SimulationResult(controller=ControlMode(mode).name, columns=cols, plan=plan, Ts=pp.Ts,
                            meta={"evaluator": horizon.evaluator, "final_state": final,
                                  "plant": pp, "support_polygon": False})  # fmt: skip


def simulate_cps_step(
    omega: float,
    step_time: float,
    dT_min: float,
    zmp_lag: float,
    Ts: float,
    initial_state: Sequence[float],
    *,
    delay: bool = False,
) -> np.ndarray:
    r"""One CPS step of the in-process LIP (:class:`cpmodel.LipPlant`) from a state, xi_d = 0.

    Each period: measured CP (7) from the plant's outputs, :math:`dT_k` from
    :func:`cpmodel.build_cps_dT` at :math:`\tau = k T_s`, law (12)
    (:func:`cpmodel.build_cp_control_law`, through buffers), ZOH plant step; with ``delay`` the
    command computed at :math:`t_k` is applied over the next period. Only the x axis is used.

    Parameters
    ----------
    omega, step_time, dT_min, zmp_lag, Ts : float
        As :func:`verification.cps_stability.cps_floquet` (``omega`` sets the COM height,
        :math:`z_c = 9.81/\omega^2`).
    initial_state : sequence of float
        ``[x_c, xi]``, ``[x_c, xi, p]`` (lag), plus the held command with ``delay`` [m].
    delay : bool, optional
        One sample of computation delay.

    Returns
    -------
    ndarray
        The state at the end of the step, same layout as ``initial_state``.
    """
    g = 9.81
    pp = LipPlantParameters(com_height=g / omega**2, gravity=g, zmp_lag=zmp_lag, Ts=Ts)
    w = pp.omega
    x0 = np.asarray(initial_state, dtype=float)
    lag = zmp_lag > 0.0
    n = round(step_time / Ts)
    xc, xi = float(x0[0]), float(x0[1])
    p0 = float(x0[2]) if lag else xc
    held = float(x0[-1]) if delay else 0.0
    plant = LipPlant(pp, (xc, 0.0), (w * (xi - xc), 0.0), (p0, 0.0))
    law, sched = BufferedFunction(build_cp_control_law()), BufferedFunction(build_cps_dT())
    cp = BufferedFunction(build_capture_point())
    for k in range(n):
        y = plant.outputs()
        cp.inputs[0][:], cp.inputs[1][:], cp.inputs[2][0] = y["com"], y["com_vel"], w
        cp.evaluate()
        sched.inputs[0][0], sched.inputs[1][0], sched.inputs[2][0] = k * Ts, step_time, dT_min
        sched.evaluate()
        law.inputs[0][:], law.inputs[1][:] = cp.outputs[0], 0.0
        law.inputs[2][0], law.inputs[3][0] = w, sched.outputs[0][0]
        law.evaluate()
        cmd = law.outputs[0].copy()
        if delay:
            cmd, held = np.array([held, 0.0]), float(cmd[0])
        plant.step(cmd)
    y = plant.outputs()
    out = [float(y["com"][0]), float(y["cp"][0])]
    if lag:
        out.append(float(y["zmp"][0]))
    if delay:
        out.append(held)
    return np.array(out)


# --------------------------------------------------------------------------------------------
# long periodic walk
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CpsWalk:
    """A long CPS walk without the support polygon, perturbed and unperturbed.

    Attributes
    ----------
    zmp_lag : float
        T [s].
    step_time, dT_min, Ts, omega : float
        [s], [s], [s], [1/s].
    boundary_times : ndarray, shape (K,)
        Starts of the single-support steps and of the final standing phase [s].
    deviation : ndarray, shape (K, n)
        Perturbed minus unperturbed run at the boundaries, x axis, states ``x_c, xi[, p]``
        [m] (the homogeneous response).
    predicted : ndarray, shape (K, n)
        :math:`M^j d_0` with :math:`M` = :func:`~verification.cps_stability.cps_step_map`
        at ``Ts`` [m].
    cp_error : ndarray, shape (K,)
        :math:`|\\xi - \\xi_{ref}|` of the perturbed run at the boundaries [m].
    multipliers : ndarray of complex
        Floquet multipliers of the sampled map, by descending modulus.
    """

    zmp_lag: float
    step_time: float
    dT_min: float
    Ts: float
    omega: float
    boundary_times: np.ndarray
    deviation: np.ndarray
    predicted: np.ndarray
    cp_error: np.ndarray
    multipliers: np.ndarray

    @property
    def spectral_radius(self) -> float:
        """Modulus of the dominant multiplier [-]."""
        return float(np.max(np.abs(self.multipliers)))

    def growth_rate(self, last: int | None = None) -> float:
        """Measured per-step factor of ``|deviation|``: geometric mean over the last ``last``
        steps (default half of them) [-]."""
        d = np.linalg.norm(self.deviation, axis=1)
        # steps where the deviation is far above the round-off of the difference of two runs
        # whose states are ~1 m (~1e-15 m): 1e-7 of the start keeps it below 1e-6 relative
        k = int(np.max(np.flatnonzero(d > 1e-7 * d[0]), initial=0))
        if k == 0:
            return 0.0
        m = max(1, k // 2) if last is None else min(int(last), k)
        return float((d[k] / d[k - m]) ** (1.0 / m))

    def prediction_error(self) -> float:
        """``max_j |deviation_j - M^j d_0| / max_j |deviation_j|`` [-]."""
        scale = float(np.max(np.abs(self.deviation)))
        return float(np.max(np.abs(self.deviation - self.predicted))) / scale


def cps_periodic_walk(
    zmp_lag: float,
    *,
    n_steps: int = 30,
    perturbation: float = 0.01,
    plan: GaitPlan | None = None,
) -> CpsWalk:
    """Run the long walk of :func:`simulate_cps_free` twice and compare with the step map.

    Parameters
    ----------
    zmp_lag : float
        ZMP lag T [s], in [0, 1].
    n_steps : int, optional
        Steps of the walk (>= 2); the plan is :func:`cpmodel.default_gait` with it.
    perturbation : float, optional
        Initial COM offset in x of the perturbed run [m] (non-zero).
    plan : GaitPlan, optional
        Use this plan instead (its single-support steps must all last ``step_time``).

    Returns
    -------
    CpsWalk
    """
    n = check_positive_int(n_steps, "n_steps")
    if n < 2:
        raise InvalidParameterError("n_steps", n_steps, ">= 2")
    dx = check_finite(perturbation, "perturbation")
    if dx == 0.0:
        raise InvalidParameterError("perturbation", perturbation, "non-zero [m]")
    pl = plan if plan is not None else default_gait(n_steps=n)
    p = pl.params
    pp = LipPlantParameters(com_height=p.com_height, gravity=p.gravity, zmp_lag=zmp_lag)
    nominal = simulate_cps_free(pl, pp)
    pert = simulate_cps_free(pl, pp, com0=pl.com_start + np.array([dx, 0.0]))
    starts = np.asarray(pl.phase_starts, dtype=float)[1:]  # steps 1..n and the final phase
    idx = np.round(starts / pp.Ts).astype(int)
    w = pp.omega

    def states(r: SimulationResult) -> np.ndarray:
        cols = [r["com_x"][idx], r["cp_x"][idx]]
        if pp.zmp_lag > 0.0:
            cols.append(r["zmp_x"][idx])
        return np.column_stack(cols)

    dev = states(pert) - states(nominal)
    fl = cps_floquet(w, p.step_time, p.dT_min, pp.zmp_lag, pp.Ts)
    pred = [dev[0]]
    for _ in range(len(idx) - 1):
        pred.append(fl.matrix @ pred[-1])
    err = np.linalg.norm(pert.xy("cp")[idx] - pert.xy("cp_ref")[idx], axis=1)
    return CpsWalk(float(pp.zmp_lag), p.step_time, p.dT_min, pp.Ts, w, starts, dev,
                   np.array(pred), err, fl.multipliers)  # fmt: skip


def explain_walk(*walks: CpsWalk) -> str:
    """One computed sentence on the walks (e.g. one inside, one outside the stable set)."""
    parts = []
    for wk in walks:
        label = "inside" if wk.spectral_radius < 1.0 else "outside"
        rate = wk.growth_rate()
        trend = "shrinks" if rate < 1.0 else "grows"
        mu = wk.multipliers[0]
        parts.append(
            f"at T = {wk.zmp_lag:g} s ({label} the stable set by the map: |μ| = "
            f"{abs(mu):.4f}) the deviation {trend} by ×{rate:.4f} per step "
            f"(measured over the last {max(1, (len(wk.deviation) - 1) // 2)} steps), "
            f"{'alternating in sign' if mu.real < 0 and abs(mu.imag) < 1e-9 else 'not alternating'}"
        )
    return "On the ideal LIP without the support polygon, " + "; ".join(parts) + "."


# --------------------------------------------------------------------------------------------
# benchmark sweep
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BenchmarkGap:
    """The benchmark's CPS lag sweep with and without the support polygon vs the lag limit.

    Attributes
    ----------
    lags : ndarray
        Swept T values [s].
    with_polygon, without_polygon : tuple of SweepPoint
        The sweep points (benchmark rule: stable = CP error < 0.5 m and final COM error
        < 1 cm).
    limit : float
        Floquet lag limit of the sampled loop at the plan's Ts [s].
    cpt_limit : float
        CPT's continuous limit :math:`1/\\omega` [s].
    dominant : ndarray of complex
        Dominant Floquet multiplier of the sampled map at each swept T.
    """

    lags: np.ndarray
    with_polygon: tuple[SweepPoint, ...]
    without_polygon: tuple[SweepPoint, ...]
    limit: float
    cpt_limit: float
    dominant: np.ndarray

    def first_failure(self, polygon: bool) -> float:
        """Smallest swept T that fails (``inf`` if none) [s]."""
        pts = self.with_polygon if polygon else self.without_polygon
        bad = [p.value for p in pts if not p.stable]
        return float(min(bad)) if bad else math.inf

    def last_stable_before_failure(self, polygon: bool) -> float:
        """Largest swept T below :meth:`first_failure` (``nan`` if none) [s]."""
        f = self.first_failure(polygon)
        pts = self.with_polygon if polygon else self.without_polygon
        ok = [p.value for p in pts if p.stable and p.value < f]
        return float(max(ok)) if ok else math.nan


def cps_benchmark_sweep(
    lags: Sequence[float], limit: float, cpt_limit: float, plan: GaitPlan | None = None
) -> BenchmarkGap:
    """Sweep CPS over ``lags`` on the benchmark plan, with and without the support polygon.

    Parameters
    ----------
    lags : sequence of float
        T values [s].
    limit : float
        The Floquet limit to compare with [s].
    cpt_limit : float
        CPT's limit [s].
    plan : GaitPlan, optional
        Default :func:`cpmodel.default_gait`.
    """
    pl = plan if plan is not None else default_gait()
    vals = [check_nonnegative(v, "lags", "s") for v in lags]
    with_poly = sweep_zmp_lag(pl, vals, controllers=("cps",))
    without = []
    for v in vals:
        pp = LipPlantParameters(com_height=pl.params.com_height, gravity=pl.params.gravity,
                                zmp_lag=v)  # fmt: skip
        res = simulate_cps_free(pl, pp, extra_time=SWEEP_EXTRA_TIME)
        without.append(sweep_point("cps", "zmp_lag", v, res, v))  # the benchmark's own rule
    p = pl.params
    ts = LipPlantParameters().Ts
    dom = np.array([cps_floquet(pl.omega, p.step_time, p.dT_min, v, ts).dominant()
                    for v in vals])  # fmt: skip
    return BenchmarkGap(np.array(vals), tuple(with_poly), tuple(without), float(limit),
                        float(cpt_limit), dom)  # fmt: skip


def explain_benchmark_gap(gap: BenchmarkGap) -> str:
    """Computed sentences: how far below the limit the benchmark fails, and why."""
    fp, fn = gap.first_failure(True), gap.first_failure(False)
    L = gap.limit
    out = []
    if math.isinf(fp):
        out.append(f"With the support polygon the benchmark does not fail on the sweep "
                   f"(up to T = {float(np.max(gap.lags)):g} s).")
    elif fp < L:
        ok = gap.last_stable_before_failure(True)
        out.append(
            f"With the support polygon the benchmark's CPS run fails from T = {fp:g} s, "
            f"{L - fp:.3f} s ({100.0 * (L - fp) / L:.0f} %) below the Floquet limit "
            f"{L:.4f} s (last stable sweep point {ok:g} s)."
        )
    else:
        out.append(f"With the support polygon the benchmark first fails at T = {fp:g} s, at or "
                   f"above the Floquet limit {L:.4f} s.")
    ok_n = gap.last_stable_before_failure(False)
    if math.isinf(fn):
        out.append("Without the polygon the same plan does not fail on the sweep.")
    else:
        bracket = ok_n <= L <= fn if not math.isnan(ok_n) else fn >= L
        out.append(
            f"Without the polygon the same plan is stable up to T = {ok_n:g} s and fails from "
            f"{fn:g} s, " + ("which brackets the limit: there the failure is the Floquet "
                             "instability." if bracket else
                             "which does not bracket the limit.")
        )
    if not math.isinf(fp) and fp < (fn if not math.isinf(fn) else math.inf):
        pt = next(p for p in gap.with_polygon if p.value == fp)
        pts_ok = [p for p in gap.with_polygon if p.value < fp]
        frac_ok = max((p.projection_active_fraction for p in pts_ok), default=0.0)
        out.append(
            f"So the gap between {fp:g} s and the limit is caused by the support polygon, not "
            f"by the linear loop: at T = {fp:g} s the tilting avoidance is active in "
            f"{100.0 * pt.projection_active_fraction:.1f} % of the samples (at most "
            f"{100.0 * frac_ok:.1f} % below it) and the ZMP margin reaches "
            f"{1e3 * pt.min_zmp_margin:.1f} mm; the clipped ZMP cannot apply the correction "
            "the linear law asks for."
        )
        free = {p.value: p for p in gap.without_polygon}
        base = free.get(float(np.min(gap.lags)))
        if base is not None and fp in free and base.max_cp_error > 0.0:
            mu = complex(gap.dominant[int(np.flatnonzero(gap.lags == fp)[0])])
            ratio = free[fp].max_cp_error / base.max_cp_error
            side = ("approaching −1" if mu.real < 0.0 and abs(mu.imag) < 1e-9 else
                    "not near −1")  # fmt: skip
            out.append(
                f"Without the polygon the CP error at T = {fp:g} s is already {ratio:.1f}× that "
                f"at T = {base.value:g} s: the lateral target alternates from step to step (a "
                f"period-2 forcing), and the dominant multiplier, {mu.real:+.3f}"
                + (f"{mu.imag:+.3f}j" if abs(mu.imag) > 1e-9 else "") + f", is {side}, "
                "which amplifies a period-2 forcing by 1/|1 + μ|."
            )
    return " ".join(out)


# --------------------------------------------------------------------------------------------
# dependence on the step time
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class StepTimeDependence:
    """The first lag limit over the step time (numbers the sentences are computed from).

    Attributes
    ----------
    step_times : ndarray
        [s].
    limits : ndarray
        First loss of stability per step time [s].
    kinds : tuple of str
        Kind of the first crossing per step time (``"+1"``, ``"-1"``, ``"complex"``, or
        ``"none"``).
    n_intervals : ndarray of int
        Number of stable intervals per step time.
    regain : ndarray
        Per step time the T at which stability is regained after the first loss (``nan`` if
        never) [s].
    complex_crossings : ndarray
        T of every complex-pair crossing found [s].
    omega : float
        [1/s].
    """

    step_times: np.ndarray
    limits: np.ndarray
    kinds: tuple[str, ...]
    n_intervals: np.ndarray
    regain: np.ndarray
    complex_crossings: np.ndarray
    omega: float


def step_time_dependence(sets: Sequence[CpsStableLags]) -> StepTimeDependence:
    """Collect :class:`StepTimeDependence` from one stable set per step time (ascending)."""
    ts = np.array([s.step_time for s in sets])
    lim = np.array([s.first_limit for s in sets])
    kinds = tuple(c.kind if (c := s.first_crossing) is not None else "none" for s in sets)
    n_iv = np.array([len(s.intervals) for s in sets])
    regain = np.array([next((c.zmp_lag for c in s.crossings if not c.loses_stability),
                            math.nan) for s in sets])  # fmt: skip
    cx = np.array([c.zmp_lag for s in sets for c in s.crossings if c.kind == "complex"])
    return StepTimeDependence(ts, lim, kinds, n_iv, regain, cx, sets[0].omega if sets else 0.0)


_KIND_TEXT = {
    "-1": "a real multiplier at −1 (period doubling: the step-end error flips sign every step)",
    "+1": "a real multiplier at +1 (the step-end error drifts monotonically)",
    "complex": "a complex pair (the step-end error rotates)",
    "none": "no crossing on the scan",
}


def explain_step_time_dependence(d: StepTimeDependence) -> list[str]:
    """Computed sentences on how the first lag limit depends on the step time."""
    out: list[str] = []
    if d.step_times.size == 0:
        return ["No step times were analysed."]
    inv = 1.0 / d.omega
    lim = d.limits
    # first step time within the root finder's tolerance of the extreme (plateaus at 1/omega)
    i_min = int(np.flatnonzero(lim <= np.min(lim) + 1e-9)[0])
    i_max = int(np.flatnonzero(lim >= np.max(lim) - 1e-9)[0])
    step = np.diff(lim)
    # changes below 1e-9 s are the root finder's tolerance (e.g. the plateau at 1/omega)
    diffs = np.sign(step[np.abs(step) > 1e-9])
    n_turns = int(np.sum(diffs[1:] != diffs[:-1])) if diffs.size > 1 else 0
    if n_turns == 0:
        trend = "rises" if diffs.size and diffs[0] > 0 else "falls"
        out.append(
            f"Over step times {d.step_times[0]:g}–{d.step_times[-1]:g} s the CPS lag limit "
            f"{trend} monotonically from {lim[0]:.4f} s to {lim[-1]:.4f} s."
        )
    else:
        out.append(
            f"The CPS lag limit depends non-monotonically on the step time ({n_turns} change"
            f"{'s' if n_turns > 1 else ''} of direction over {d.step_times[0]:g}–"
            f"{d.step_times[-1]:g} s): smallest {lim[i_min]:.4f} s at {d.step_times[i_min]:g} s, "
            f"largest {lim[i_max]:.4f} s at {d.step_times[i_max]:g} s "
            f"(CPT: 1/ω = {inv:.4f} s)."
        )
    # runs of equal crossing kind
    runs: list[tuple[int, int, str]] = []
    for i, k in enumerate(d.kinds):
        if runs and runs[-1][2] == k:
            runs[-1] = (runs[-1][0], i, k)
        else:
            runs.append((i, i, k))
    for a, b, k in runs:
        span = (f"step time {d.step_times[a]:g} s" if a == b else
                f"step times {d.step_times[a]:g}–{d.step_times[b]:g} s")  # fmt: skip
        lo_s, hi_s = f"{np.min(lim[a:b + 1]):.4f}", f"{np.max(lim[a:b + 1]):.4f}"
        rng = f"{lo_s} s" if lo_s == hi_s else f"{lo_s}–{hi_s} s"
        out.append(f"For {span} stability is first lost through {_KIND_TEXT[k]}, at T = {rng}.")
    if len(runs) > 1:
        switches = [(runs[j][1], runs[j + 1][0]) for j in range(len(runs) - 1)]
        jumps = ", ".join(f"{lim[i]:.4f} → {lim[j]:.4f} s between {d.step_times[i]:g} and "
                          f"{d.step_times[j]:g} s" for i, j in switches)  # fmt: skip
        out.append(f"Where the crossing mechanism changes the limit jumps ({jumps}): the "
                   "non-monotonic shape is the switch between mechanisms.")
    if d.complex_crossings.size:
        dev = float(np.max(np.abs(d.complex_crossings - inv)))
        if dev < 1e-6:
            out.append(
                f"Every complex-pair crossing lies at T = 1/ω (max deviation {dev:.1e} s): "
                "for a complex pair |μ|² = det M_ξp = e^{(ω−1/T)·t_step} (Liouville), which "
                "is 1 exactly at T = 1/ω, so only a real multiplier can make CPS lose "
                "stability below CPT's limit."
            )
        else:
            out.append(f"Complex-pair crossings lie up to {dev:.3g} s away from 1/ω.")
    reg = ~np.isnan(d.regain)
    if np.any(reg):
        i = np.flatnonzero(reg)
        out.append(
            f"For step times {d.step_times[i[0]]:g}–{d.step_times[i[-1]]:g} s the stable set "
            f"is not an interval: stability lost at {lim[i[0]]:.4f} s is regained at "
            f"{d.regain[i[0]]:.4f} s (step time {d.step_times[i[0]]:g} s)."
        )
    else:
        out.append("At every step time analysed the stable set is one interval [0, limit).")
    return out
