r"""``cpwalk verify``: check the paper's Sec. IV (eqs. 15-31, Figs. 11, 12) on the CasADi model.

Every claim compares an analytic value (the paper's closed form, or an own derivation marked
"beyond the paper") with a value computed by python-control on the state-space model derived
from the CasADi expressions (:mod:`verification.analysis`), or by bisection on its poles. The
run writes ``report.md``, ``report.json`` and the figures ``fig11_eigenvalues.png``,
``fig12_dTcrit.png``, ``fig_discrete_limits.png`` to the output directory, and the CPS
Floquet analysis (:mod:`verification.cps_stability`, beyond the paper: CPS as a linear
periodic system) adds its claims (``cps.*``), a report section and ``fig_cps_lag_maps.png``,
``fig_cps_multipliers.png``, ``fig_cps_walk.png``.

Grid (full run; ``quick=True`` uses the subset in brackets)
----------------------------------------------------------
* :math:`\omega \in \{2.5, 3.1421, 3.5018, 4.5\}` 1/s  [3.1421, 4.5]
  (3.5018 = :math:`\sqrt{9.81/0.8}`, the benchmark; 3.1421 = Fig. 11),
* :math:`dT \in \{0.01, 0.05, 0.1, 0.2, 0.5, 1.0\}` s  [0.01, 0.2, 1.0],
* :math:`T \in \{0, 0.01, 0.03, 0.05, 0.1, 0.25\}` s  [0, 0.05, 0.25]; the stability claim adds
  :math:`T \in \{0.3, 0.5, 1.0\}` s (beyond :math:`1/\omega` for every :math:`\omega`),
* 50 [10] seeded random samples (``numpy.random.default_rng(20110925)``):
  :math:`\omega \sim U(1.5, 6)` 1/s, :math:`\log_{10} dT \sim U(\log_{10}0.005, \log_{10}2)`,
  :math:`T \sim U(0, 0.95/\omega)` (stability claim: :math:`U(0, 2/\omega)` without
  :math:`|\omega T - 1| < 0.02`), :math:`\xi_d, \Delta x_c \sim U(-0.05, 0.05)` m,
* sampled-data: :math:`T_s \in \{1, 5, 10\}` ms, and :math:`T_s = 0.1` ms for the
  small-:math:`T_s` limit.

Run as ``python -m verification.verify --out DIR [--quick]``; the exit status is non-zero if
any claim fails.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control
import numpy as np
from scipy.optimize import brentq, minimize_scalar

from cpmodel.cp_control import cp_gain
from verification.analysis import (
    build_closed_loop_linearization,
    closed_form_discrete_dT_limit,
    closed_form_margins,
    closed_form_poles,
    closed_form_steady_state_com,
    closed_loop_model,
    critical_dT,
    critical_dT_from_poles,
    discrete_closed_loop,
    discrete_dT_limit,
    discrete_lag_limit,
    loop_margins,
    real_pole_transition_dT,
    steady_state_com,
)
from verification.claims import VerificationClaim, VerifyResult, json_safe
from verification.cps_figures import (
    cps_lag_map_data,
    cps_multiplier_data,
    plot_cps_lag_maps,
    plot_cps_multipliers,
    plot_cps_walk,
)
from verification.cps_stability import (
    closed_form_cps_block_det,
    closed_form_cps_det,
    closed_form_cps_sampled_xi_multiplier,
    closed_form_cps_step_map,
    closed_form_cps_xi_multiplier,
    cps_floquet,
    cps_multipliers,
    cps_stable_lags,
    cps_step_map,
)
from verification.cps_walk import (
    cps_benchmark_sweep,
    cps_periodic_walk,
    explain_benchmark_gap,
    explain_step_time_dependence,
    explain_walk,
    simulate_cps_step,
    step_time_dependence,
)
from verification.figures import (
    discrete_limits_data,
    fig11_data,
    fig12_data,
    match_poles,
    plot_discrete_limits,
    plot_fig11,
    plot_fig12,
)

__all__ = [
    "BENCHMARK",
    "CPS_BENCHMARK",
    "SEED",
    "CpsSection",
    "VerifyGrid",
    "build_claims",
    "main",
    "run_verify",
    "write_report",
]

SEED = 20110925
#: Benchmark point of the margins and the sampled-data numbers: (omega [1/s], dT [s], T [s]).
BENCHMARK = (math.sqrt(9.81 / 0.8), 0.05, 0.05)
#: Fig. 11 parameters (paper): omega [1/s], T [s]; dT_crit as read from the figure [s].
FIG11_OMEGA, FIG11_T, FIG11_DT_CRIT_READ = 3.1421, 0.05, 0.20
FIG11_READ_TOL = 0.01  # [s] reading precision of a dT axis spanning ~1 s

NOTES = (
    "**Labels of eqs. (30)/(31) vs. (27).** With b = e^{ω dT} → ∞, b/(1−b) → −1 and "
    "ρ² → (1+ωT)² − 4ωT = (1−ωT)², so ρ → |1−ωT| = 1−ωT for ωT < 1. Then the '+' root of (27) "
    "tends to (ωT−1 + 1−ωT)/(2T) = 0 and the '−' root to (ωT−1 − (1−ωT))/(2T) = ω − 1/T. The "
    "paper's (30) λ1 → ω − 1/T and (31) λ2 → 0 therefore swap the labels λ1 ('+') and λ2 ('−') "
    "of (27). The limits are right as a set (claim eq30_31.limits); claim eq30_31.labels checks "
    "the '+' root against (31) and the '−' root against (30). The approach is exponential: "
    "λ+ ≈ −ω/((b−1)(1−ωT)) (claim eq31.rate).",
    "**Validity of eq. (28).** Eq. (28) equals (4/ω) artanh(ωT), so d(dT_crit)/dT = "
    "4/(1−ω²T²) → 4 at T = 0 for every ω (Fig. 12's slope 4). It holds for ωT < 1. For ωT > 1 "
    "(unstable loop) the poles still turn real, at (2/ω) ln|(1+ωT)/(1−ωT)| (claim "
    "eq28.beyond_unstable), from ρ² = (1−ωT)² + 4ωT/(1−b) = 0; at ωT = 1 they are complex for "
    "every dT. Nothing else in eqs. (15)-(31) disagrees with the derivation: (15), (20), (23), "
    "(26), (27) in the form ρ² = (1−ωT)² + 4ωT/(1−b), (28) and (29) are reproduced to "
    "round-off.",
    "**Step response (Sec. IV-C).** For a step in ξ_d, ξ and p overshoot iff dT < dT_crit, as "
    "the paper states (claims sec4c.overshoot_*). In addition the ZMP always starts in the "
    "wrong direction (p'(0+) = ξ_d/((1−b)T) < 0 for a positive step): the channel ξ_d → p has "
    "the right-half-plane zero s = +ω for every dT and T (claim beyond.zmp_rhp_zero).",
    "**Sampled-data loop (beyond the paper).** The paper's 'the system cannot be destabilized "
    "by a wrong choice of dT as long as T < 1/ω' holds for the continuous loop only. With a "
    "ZOH at Ts and T = 0 the CP pole is z = (b − e^{ωTs})/(b − 1): stable iff "
    "dT > ln((1+e^{ωTs})/2)/ω ≈ Ts/2; with one sample of computation delay iff "
    "dT > −ln(2 − e^{ωTs})/ω ≈ Ts. At dT = Ts (no delay) the law (12) is dead-beat (z = 0). "
    "The lag limit T < 1/ω is lowered, to first order in the delay, to 1/ω − K τ with "
    "K = b/(b−1) and τ = Ts/2 (ZOH) + Ts (computation delay); see fig_discrete_limits.png.",
    "**Margins (beyond the paper).** Broken at the ZMP command, L(s) = Kω/((s−ω)(1+sT)) has "
    "the open-loop RHP pole s = ω, so the gain margin is a lower one: 1/K = 1 − e^{−ω dT} "
    "at w = 0, with no upper gain margin for ωT < 1. Phase margin and crossover follow from "
    "(w²+ω²)(1+w²T²) = K²ω². The stability margin is taken as 1/‖S‖∞ (control.system_norm): "
    "control.stability_margins returns sm = inf with a NaN frequency for T = 0, although "
    "min|1+L(jw)| = min(1, K−1) (attained for w → ∞ when K ≥ 2); and system_norm with "
    "tol = 1e-10 (slycot ab13dd) returned ‖S‖∞ = 1 at some grid points, so tol = 1e-8 is used "
    "and the result is capped by |1+L| on a frequency grid.",
)


@dataclass(frozen=True)
class VerifyGrid:
    """The documented parameter grid (see the module docstring)."""

    omegas: tuple[float, ...]
    dTs: tuple[float, ...]
    lags: tuple[float, ...]
    unstable_lags: tuple[float, ...]
    n_random: int
    seed: int
    Ts: tuple[float, ...]
    Ts_small: float

    @classmethod
    def default(cls, quick: bool = False) -> VerifyGrid:
        """Full grid, or the quick subset."""
        if quick:
            return cls(
                (3.1421, 4.5), (0.01, 0.2, 1.0), (0.0, 0.05, 0.25), (0.3, 1.0), 10, SEED,
                (1e-3, 1e-2), 1e-4,
            )
        return cls(
            (2.5, 3.1421, 3.5018, 4.5),
            (0.01, 0.05, 0.1, 0.2, 0.5, 1.0),
            (0.0, 0.01, 0.03, 0.05, 0.1, 0.25),
            (0.3, 0.5, 1.0),
            50,
            SEED,
            (1e-3, 5e-3, 1e-2),
            1e-4,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe description."""
        return {
            "omega_per_s": list(self.omegas),
            "dT_s": list(self.dTs),
            "zmp_lag_s": list(self.lags),
            "extra_zmp_lag_for_stability_s": list(self.unstable_lags),
            "n_random": self.n_random,
            "seed": self.seed,
            "random": "omega~U(1.5,6) 1/s; log10(dT)~U(log10 0.005, log10 2); "
            "T~U(0,0.95/omega) (stability: U(0,2/omega), |omega*T-1|>=0.02); "
            "xi_d, dx_c ~U(-0.05,0.05) m",
            "Ts_s": list(self.Ts),
            "Ts_small_s": self.Ts_small,
        }


@dataclass(frozen=True)
class _Samples:
    omega: np.ndarray
    dT: np.ndarray
    lag: np.ndarray
    lag_any: np.ndarray
    xi_d: np.ndarray
    dx_c: np.ndarray


def _random_samples(n: int, seed: int) -> _Samples:
    rng = np.random.default_rng(seed)
    w = rng.uniform(1.5, 6.0, n)
    d = 10.0 ** rng.uniform(math.log10(0.005), math.log10(2.0), n)
    lag = rng.uniform(0.0, 0.95, n) / w
    wt = rng.uniform(0.0, 2.0, n)
    while np.any(bad := np.abs(wt - 1.0) < 0.02):
        wt[bad] = rng.uniform(0.0, 2.0, int(np.sum(bad)))
    return _Samples(w, d, lag, wt / w, rng.uniform(-0.05, 0.05, n), rng.uniform(-0.05, 0.05, n))


def _claim(*args: Any, **kwargs: Any) -> VerificationClaim:
    return VerificationClaim.from_values(*args, **kwargs)


def _points(
    omegas: Iterable[float], dTs: Iterable[float], lags: Iterable[float]
) -> list[tuple[float, float, float]]:
    return [(w, d, t) for w in omegas for d in dTs for t in lags]


def _grid_and_random(
    grid: VerifyGrid, s: _Samples, lags: Sequence[float], random_lag: np.ndarray | None
) -> list[tuple[float, float, float]]:
    pts = _points(grid.omegas, grid.dTs, lags)
    rl = np.zeros_like(s.omega) if random_lag is None else random_lag
    pts += [(float(w), float(d), float(t)) for w, d, t in zip(s.omega, s.dT, rl, strict=True)]
    return pts


def _eq15_matrices(w: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. (15) and (20) typed in: A and B = [d/d xi_d, d/d dx_c] (eq. 20: xi_d - b dx_c)."""
    b = math.exp(w * d)
    A = np.array([[-w, w], [0.0, w / (1.0 - b)]])
    B = np.array([[0.0, 0.0], [-w / (1.0 - b), w * b / (1.0 - b)]])
    return A, B


def _eq26_matrices(w: float, d: float, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (26) typed in, with the dx_c column from (19): p_d gets -b/(1-b) dx_c."""
    b = math.exp(w * d)
    A = np.array([[-w, w, 0.0], [0.0, w, -w], [0.0, -b / ((1.0 - b) * t), -1.0 / t]])
    B = np.array([[0.0, 0.0], [0.0, 0.0], [1.0 / ((1.0 - b) * t), -b / ((1.0 - b) * t)]])
    return A, B


def _complex_pair(poles: np.ndarray, w: float) -> np.ndarray:
    """The two poles other than the one closest to -omega (lambda_3)."""
    i3 = int(np.argmin(np.abs(poles + w)))
    return np.delete(poles, i3)


def _has_complex(model: Any) -> bool:
    # split of a double eigenvalue in floating point is ~sqrt(eps)*|A| ~ 1.5e-8 |A|
    return bool(np.max(np.abs(model.poles().imag)) > 1e-6 * float(np.max(np.abs(model.A))))


# --------------------------------------------------------------------------------------------
# claims
# --------------------------------------------------------------------------------------------


def _claims_nominal(grid: VerifyGrid, s: _Samples) -> list[VerificationClaim]:
    out = []
    pts = _grid_and_random(grid, s, (0.0,), None)
    a_mat, c_mat = [], []
    for w, d, _ in pts:
        m = closed_loop_model(w, d)
        A, B = _eq15_matrices(w, d)
        a_mat.append(np.concatenate([A.ravel(), B.ravel()]))
        c_mat.append(np.concatenate([m.A.ravel(), m.B.ravel()]))
    out.append(_claim(
        "eq15.matrices", "eqs. 15, 20",
        "A and B = [∂/∂ξ_d, ∂/∂Δx_c] of the CasADi closed loop equal (15) and (20)",
        np.array(a_mat), np.array(c_mat), 1e-12, rtol=1e-12,
        detail=f"{len(pts)} points (grid ω×dT + random); entries [1/s]; round-off tolerance",
    ))
    a_p = [closed_form_poles(w, d) for w, d, _ in pts]
    c_p = [match_poles(a, closed_loop_model(w, d).poles()) for a, (w, d, _) in zip(
        a_p, pts, strict=True)]
    out.append(_claim(
        "eq15.poles", "eq. 15", "closed-loop poles {−ω, ω/(1−b)} (python-control, CasADi model)",
        np.array(a_p), np.array(c_p), 1e-12, rtol=1e-10,
        detail=f"{len(pts)} points; [1/s]; eigenvalue round-off ~eps·|A|",
    ))
    stable = [closed_loop_model(w, d).is_stable() for w, d, _ in pts]
    out.append(_claim(
        "eq15.stable", "eq. 15", "the nominal loop is stable for every dT > 0",
        np.ones(len(pts), dtype=bool), np.array(stable), 0.0,
        detail=f"{len(pts)} points incl. dT from 5 ms to 2 s",
    ))
    # eq. 20: A does not depend on the bias (Jacobian at a point with dx_c != 0)
    lin = build_closed_loop_linearization(False)
    a20, c20 = [], []
    for k, (w, d, _) in enumerate(pts):
        x = [0.1 * math.sin(k + 1.0), 0.05 * math.cos(k + 2.0)]
        u = [float(s.xi_d[k % s.xi_d.size]), float(s.dx_c[k % s.dx_c.size]) or 0.01]
        A_op = np.asarray(lin(x, u, w, d, 0.0)[0])
        a20.append(_eq15_matrices(w, d)[0].ravel())
        c20.append(A_op.ravel())
    out.append(_claim(
        "eq20.system_matrix", "eq. 20",
        "with a COM measurement bias Δx_c ≠ 0 the system matrix is that of (15)",
        np.array(a20), np.array(c20), 1e-12, rtol=1e-12,
        detail="CasADi Jacobian ∂ẋ/∂x at operating points with Δx_c ≠ 0",
    ))
    return out


def _claims_bias(grid: VerifyGrid, s: _Samples) -> list[VerificationClaim]:
    out = []
    for lagged in (False, True):
        pts = _grid_and_random(
            grid, s, [t for t in grid.lags if (t > 0.0) == lagged], s.lag if lagged else None
        )
        pts = [p for p in pts if p[0] * p[2] < 1.0]
        a_v, c_v = [], []
        for k, (w, d, t) in enumerate(pts):
            xd = float(s.xi_d[k % s.xi_d.size])
            dx = float(s.dx_c[(3 * k + 1) % s.dx_c.size])
            a_v.append(closed_form_steady_state_com(xd, dx, w, d))
            c_v.append(steady_state_com(xd, dx, w, d, zmp_lag=t))
        suffix = ".lag" if lagged else ""
        out.append(_claim(
            f"eq23.dc_gain{suffix}", "eq. 23",
            "steady-state COM x_c = ξ_d − e^{ω dT} Δx_c, from control.dcgain of the model"
            + (" with ZMP lag (DC gain independent of T)" if lagged else ""),
            np.array(a_v), np.array(c_v), 1e-12, rtol=1e-10,
            detail=f"{len(pts)} points; [m]; ξ_d, Δx_c from the seeded samples; the DC gain "
            "solves A x = −B u, relative round-off grows with b = e^{ω dT}",
        ))
    return out


def _claims_lag(grid: VerifyGrid, s: _Samples) -> list[VerificationClaim]:
    out = []
    lags = [t for t in grid.lags if t > 0.0] + list(grid.unstable_lags)
    pts = _grid_and_random(grid, s, lags, s.lag_any)
    a_m, c_m, a_p, c_p, a3, c3 = [], [], [], [], [], []
    for w, d, t in pts:
        m = closed_loop_model(w, d, t)
        A, B = _eq26_matrices(w, d, t)
        a_m.append(np.concatenate([A.ravel(), B.ravel()]))
        c_m.append(np.concatenate([m.A.ravel(), m.B.ravel()]))
        ref = closed_form_poles(w, d, t)
        got = match_poles(ref, m.poles())
        a_p.append(ref)
        c_p.append(got)
        a3.append(-w)
        c3.append(m.poles()[int(np.argmin(np.abs(m.poles() + w)))])
    out.append(_claim(
        "eq26.matrices", "eqs. 25, 26",
        "A and B of the CasADi closed loop with ZMP lag equal (26) (B's Δx_c column from (19))",
        np.array(a_m), np.array(c_m), 1e-12, rtol=1e-12,
        detail=f"{len(pts)} points (grid ω×dT×T, T>0, incl. ωT>1, + random); round-off",
    ))
    out.append(_claim(
        "eq27.poles", "eq. 27", "poles {λ+, λ−, −ω} of (27) vs python-control on the model",
        np.array(a_p), np.array(c_p), 1e-9, rtol=1e-9,
        detail=f"{len(pts)} points, matched one-to-one; [1/s]; near a double root the "
        "eigenvalues are ill-conditioned (error ~eps·|A|/gap), hence 1e-9 instead of 1e-12",
    ))
    out.append(_claim(
        "eq27.lambda3", "eq. 27", "λ3 = −ω is a pole for every dT and T",
        np.array(a3, dtype=complex), np.array(c3), 1e-10, rtol=1e-9,
        detail=f"{len(pts)} points; [1/s]",
    ))
    return out


def _claims_critical(grid: VerifyGrid) -> list[VerificationClaim]:
    out = []
    pairs = [(w, t) for w in grid.omegas for t in grid.lags if t > 0.0 and w * t < 0.95]
    rho2, split, a_b, c_b = [], [], [], []
    for w, t in pairs:
        dc = critical_dT(w, t)
        m = closed_loop_model(w, dc, t)
        blk = m.A[1:, 1:]
        tr, det = float(np.trace(blk)), float(np.linalg.det(blk))
        rho2.append((tr * tr - 4.0 * det) * t * t / (1.0 + w * t) ** 2)
        pair = _complex_pair(m.poles(), w)
        split.append(abs(pair[0] - pair[1]) * t)
        a_b.append(dc)
        c_b.append(critical_dT_from_poles(w, t))
    n = len(pairs)
    out.append(_claim(
        "eq28.discriminant", "eq. 28",
        "at dT = dT_crit the discriminant ρ² of (27) vanishes (from trace/det of the model's A)",
        np.zeros(n), np.array(rho2), 1e-10,
        detail=f"{n} (ω, T) points; ρ²/(1+ωT)² [-]; ρ² = T²(tr²−4 det) of the (ξ, p) block "
        "cancels terms of size ~1, so round-off ~1e-14",
    ))
    out.append(_claim(
        "eq28.double_pole", "eq. 28",
        "at dT = dT_crit the poles λ1, λ2 of python-control coincide",
        np.zeros(n), np.array(split), 1e-6,
        detail="|λ1 − λ2|·T [-]; a double (Jordan) eigenvalue splits by ~sqrt(eps) ≈ 1.5e-8 "
        "in floating point, times |A|·T ~ 1-10",
    ))
    out.append(_claim(
        "eq28.bisection", "eq. 28, Fig. 12",
        "dT_crit from bisection on Im(λ) of the model's poles equals (28)",
        np.array(a_b), np.array(c_b), 1e-12, rtol=2e-7,
        detail=f"{n} (ω, T) points; [s]; bisection to 1e-12 relative, complex-pole threshold "
        "1e-6·max|A| shifts the boundary by < 1e-7 relative",
    ))
    # complex iff dT < dT_crit, and eq. 29
    trip = [(w, d, t) for w in grid.omegas for d in grid.dTs for t in grid.lags
            if t > 0.0 and w * t < 1.0 and abs(d / critical_dT(w, t) - 1.0) > 0.01]
    a_c, c_c, a29, c29 = [], [], [], []
    for w, d, t in trip:
        m = closed_loop_model(w, d, t)
        below = d < critical_dT(w, t)
        a_c.append(below)
        c_c.append(_has_complex(m))
        if below:
            pair = _complex_pair(m.poles(), w)
            a29.extend([0.5 * (w - 1.0 / t)] * 2)
            c29.extend(pair.real.tolist())
    out.append(_claim(
        "eq28.complex_iff_below", "eq. 28, Sec. IV-C",
        "λ1,2 are complex iff dT < dT_crit (real for dT > dT_crit)",
        np.array(a_c), np.array(c_c), 0.0,
        detail=f"{len(trip)} grid points (ωT < 1, not within 1 % of dT_crit); complex = "
        "|Im λ| > 1e-6·max|A|",
    ))
    out.append(_claim(
        "eq29.real_part", "eq. 29", "Re λ1,2 = (ω − 1/T)/2 for dT < dT_crit",
        np.array(a29), np.array(c29), 1e-10, rtol=1e-10,
        detail=f"{len(a29) // 2} grid points with dT < dT_crit; [1/s]",
    ))
    # beyond: omega*T > 1
    bey = [(w, t) for w in grid.omegas for t in grid.unstable_lags if w * t > 1.05]
    out.append(_claim(
        "eq28.beyond_unstable", "eq. 28 (extension)",
        "for ωT > 1 (unstable) the poles turn real at (2/ω) ln|(1+ωT)/(1−ωT)|",
        np.array([real_pole_transition_dT(w, t) for w, t in bey]),
        np.array([critical_dT_from_poles(w, t) for w, t in bey]), 1e-12, rtol=2e-7,
        detail=f"{len(bey)} (ω, T) points with ωT > 1; [s]; own derivation, bisection as in "
        "eq28.bisection",
    ))
    return out


def _claims_limits(grid: VerifyGrid) -> list[VerificationClaim]:
    out = []
    pairs = [(w, t) for w in grid.omegas for t in grid.lags if t > 0.0 and w * t < 1.0]
    a_l, c_l, a_lab, c_lab, a_r, c_r = [], [], [], [], [], []
    tol_l, rtol_r = 0.0, 0.0
    for w, t in pairs:
        d = 30.0 / w  # omega*dT = 30
        ref = np.array([w - 1.0 / t, 0.0, -w], dtype=complex)  # eqs. (30), (31), lambda_3
        got = match_poles(ref, closed_loop_model(w, d, t).poles())
        a_l.append(ref[:2])
        c_l.append(got[:2])
        tol_l = max(tol_l, w * math.exp(-30.0) / (1.0 - w * t))
        cf = closed_form_poles(w, d, t)
        a_lab.append([0.0, w - 1.0 / t])  # eq. (31) value, eq. (30) value
        c_lab.append(cf[:2].real)  # '+' root, '-' root of (27)
        d10 = 10.0 / w
        b = math.exp(10.0)
        a_r.append(-w / ((b - 1.0) * (1.0 - w * t)))
        c_r.append(closed_form_poles(w, d10, t)[0].real)
        rtol_r = max(rtol_r, 2.0 * w * t / ((b - 1.0) * (1.0 - w * t) ** 2))
    n = len(pairs)
    out.append(_claim(
        "eq30_31.limits", "eqs. 30, 31",
        "as dT → ∞ (ω dT = 30) λ1,2 of the model tend to {ω − 1/T, 0} (compared as a set)",
        np.array(a_l), np.array(c_l), 1e-9,
        detail=f"{n} (ω, T) points with ωT < 1; [1/s]; neglected terms ≤ ω e^(−30)/(1−ωT) = "
        f"{tol_l:.1e}, eigenvalue round-off ≤ eps·|A| ~ 1e-12",
    ))
    out.append(_claim(
        "eq30_31.labels", "eq. 27 vs. eqs. 30, 31",
        "the '+' root of (27) tends to 0 = (31) and the '−' root to ω − 1/T = (30): the "
        "paper's labels λ1/λ2 in (30)/(31) are swapped w.r.t. (27)",
        np.array(a_lab), np.array(c_lab), 1e-9,
        detail="closed form (27) at ω dT = 30, columns ['+' root, '−' root]; see notes",
    ))
    out.append(_claim(
        "eq31.rate", "eq. 31 (own derivation)",
        "the '+' root approaches 0 as −ω/((b−1)(1−ωT)) (at ω dT = 10)",
        np.array(a_r), np.array(c_r), 0.0, rtol=rtol_r,
        detail="[1/s]; small root = (det/tr)(1 + det/tr² + ...), the relative next-order term "
        f"det/tr² = ωT/((b−1)(1−ωT)²); rtol = 2·its maximum = {rtol_r:.1e}",
    ))
    return out


def _claims_stability(grid: VerifyGrid, s: _Samples) -> list[VerificationClaim]:
    lags = list(grid.lags) + list(grid.unstable_lags)
    pts = _grid_and_random(grid, s, lags, s.lag_any)
    pts = [p for p in pts if abs(p[0] * p[2] - 1.0) >= 0.02]
    a = [w * t < 1.0 for w, _, t in pts]
    c = [closed_loop_model(w, d, t).is_stable() for w, d, t in pts]
    return [_claim(
        "sec4c.stable_iff_T_below_1_over_omega", "Sec. IV-C (29), (30)",
        "the loop with ZMP lag is stable iff T < 1/ω, whatever dT",
        np.array(a), np.array(c), 0.0,
        detail=f"{len(pts)} points (grid incl. T up to 1 s, + random T ∈ (0, 2/ω)); "
        f"{sum(a)} stable expected",
    )]


def _claims_figures(grid: VerifyGrid, out_dir: Path, quick: bool) -> tuple[
    list[VerificationClaim], list[str]
]:
    out: list[VerificationClaim] = []
    figs: list[str] = []
    d11 = fig11_data(FIG11_OMEGA, FIG11_T, np.linspace(0.005, 1.0, 60 if quick else 200))
    figs.append(str(plot_fig11(d11, out_dir / "fig11_eigenvalues.png")))
    out.append(_claim(
        "fig11.curves", "Fig. 11, eq. 27",
        "Re and Im of λ1,2 over dT (T = 0.05 s, ω = 3.1421 1/s): model vs (27)",
        d11.closed_form, d11.computed, 1e-6,
        detail=f"{d11.dT.size} values of dT in [0.005, 1] s; [1/s]; near dT_crit the double "
        "root splits by ~sqrt(eps)·|A| ≈ 1.5e-8·150",
    ))
    dc_bis = critical_dT_from_poles(FIG11_OMEGA, FIG11_T)
    out.append(_claim(
        "fig11.dT_crit_read", "Fig. 11",
        "dT_crit at T = 0.05 s, ω = 3.1421 1/s from the poles ≈ 0.20 s as read from Fig. 11",
        FIG11_DT_CRIT_READ, dc_bis, FIG11_READ_TOL,
        detail="[s]; tolerance = reading precision of the figure",
    ))
    out.append(_claim(
        "fig11.dT_crit_eq28", "Fig. 11, eq. 28", "same point: bisection vs (28)",
        critical_dT(FIG11_OMEGA, FIG11_T), dc_bis, 1e-9,
        detail="[s]",
    ))
    d12 = fig12_data(grid.omegas, (0.01, 0.05, 0.1, 0.2) if quick else
                     (0.01, 0.03, 0.05, 0.1, 0.15, 0.2, 0.25))
    figs.append(str(plot_fig12(d12, out_dir / "fig12_dTcrit.png")))
    out.append(_claim(
        "fig12.curves", "Fig. 12, eq. 28",
        "dT_crit(T) for several ω: bisection on the model's poles vs (28)",
        d12.dT_crit_formula[d12.mask], d12.dT_crit_bisection[d12.mask], 1e-12, rtol=2e-7,
        detail=f"{int(d12.mask.sum())} (ω, T) points with ωT < 0.95; [s]",
    ))
    h1, h2 = 1e-4, 1e-3
    a4 = np.full(len(grid.omegas), 4.0)
    out.append(_claim(
        "fig12.slope4_formula", "Fig. 12",
        "for small T dT_crit tends to a line of slope 4: secant of (28) at T = 0.1 ms",
        a4, np.array([critical_dT(w, h1) / h1 for w in grid.omegas]), 1e-6,
        detail="[-]; secant = 4 artanh(ωh)/(ωh) = 4(1 + (ωh)²/3 + ...), (4/3)(ωh)² ≤ 3e-7",
    ))
    out.append(_claim(
        "fig12.slope4_bisection", "Fig. 12",
        "slope 4 from the bisected dT_crit of the model at T = 1 ms (independent of (28))",
        a4, np.array([critical_dT_from_poles(w, h2) / h2 for w in grid.omegas]), 5e-5,
        detail="[-]; curvature term (4/3)(ωh)² ≤ 2.7e-5 for ω ≤ 4.5, bisection error < 1e-6",
    ))
    dl = discrete_limits_data(*BENCHMARK, Ts_values=(2.5e-4, 1e-3, 5e-3, 1e-2) if quick else
                              (1e-4, 2.5e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2))
    figs.append(str(plot_discrete_limits(dl, out_dir / "fig_discrete_limits.png")))
    out.append(_claim(
        "discrete.dT_limit_figure", "own derivation (ZOH)",
        "figure data: bisected dT limit with T = 0 equals the closed forms (no delay, delay)",
        np.concatenate([dl.dT_limit_T0_closed_form, dl.dT_limit_T0_delay_closed_form]),
        np.concatenate([dl.dT_limit_T0, dl.dT_limit_T0_delay]), 1e-15, rtol=1e-8,
        detail=f"ω = {BENCHMARK[0]:.4f} 1/s, Ts = {list(dl.Ts)} s; [s]",
    ))
    return out, figs


def _step_overshoot(model: Any) -> tuple[float, float, float]:
    """Overshoot of xi and p and undershoot of p for a unit step in xi_d (control.step_response)."""
    slow = float(np.min(np.abs(model.poles().real)))
    t = np.linspace(0.0, 40.0 / slow, 4001)  # exact discretisation; grid only finds the peak
    y = np.asarray(control.step_response(model.ss, T=t, input=0).outputs)
    return float(np.max(y[1]) - 1.0), float(np.max(y[2]) - 1.0), float(-np.min(y[2]))


def _claims_step(grid: VerifyGrid, quick: bool) -> list[VerificationClaim]:
    w, t = FIG11_OMEGA, FIG11_T
    dc = critical_dT(w, t)
    dTs = (0.05, 0.19, 0.21, 1.0) if quick else (0.02, 0.05, 0.1, 0.15, 0.19, 0.21, 0.25, 0.5, 1.0)
    ov = [_step_overshoot(closed_loop_model(w, d, t)) for d in dTs]
    below = np.array([d < dc for d in dTs])
    thr = 1e-9  # numerical overshoot of a monotone response is ~1e-12
    out = [
        _claim(
            "sec4c.overshoot_xi", "Sec. IV-C",
            "a step in ξ_d makes ξ overshoot iff dT < dT_crit",
            below, np.array([o[0] > thr for o in ov]), 0.0,
            detail=f"ω = {w}, T = {t} s, dT ∈ {list(dTs)} s, dT_crit = {dc:.4f} s; overshoot > "
            f"{thr:g}; values {[f'{o[0]:.2e}' for o in ov]}",
        ),
        _claim(
            "sec4c.overshoot_p", "Sec. IV-C",
            "a step in ξ_d makes the ZMP p overshoot iff dT < dT_crit",
            below, np.array([o[1] > thr for o in ov]), 0.0,
            detail=f"same points; values {[f'{o[1]:.2e}' for o in ov]}",
        ),
        _claim(
            "beyond.zmp_undershoot", "own derivation",
            "the ZMP first moves against the step (undershoot) for every dT",
            np.ones(len(dTs), dtype=bool), np.array([o[2] > thr for o in ov]), 0.0,
            detail=f"undershoot values {[f'{o[2]:.2e}' for o in ov]} [m per m]",
        ),
    ]
    pts = _points(grid.omegas, grid.dTs, grid.lags)
    a_z, c_z = [], []
    for w_, d, t_ in pts:
        m = closed_loop_model(w_, d, t_)
        z = np.asarray(control.zeros(m.ss[2, 0]), dtype=complex)
        a_z.append(w_)
        c_z.append(z[int(np.argmin(np.abs(z - w_)))] if z.size else np.inf)
    out.append(_claim(
        "beyond.zmp_rhp_zero", "own derivation",
        "the channel ξ_d → p has the right-half-plane zero s = +ω (from ξ' = ω(ξ − p))",
        np.array(a_z, dtype=complex), np.array(c_z, dtype=complex), 1e-8, rtol=1e-8,
        detail=f"{len(pts)} grid points; control.zeros of the SISO channel; [1/s]",
    ))
    return out


def _claims_discrete(grid: VerifyGrid) -> list[VerificationClaim]:
    out = []
    ts = grid.Ts_small
    pts = _points(grid.omegas, grid.dTs, grid.lags)
    a_z, c_z, lam_max = [], [], 0.0
    for w, d, t in pts:
        lam = closed_loop_model(w, d, t).poles()
        lam_max = max(lam_max, float(np.max(np.abs(lam))))
        ref = np.exp(lam * ts)
        a_z.append(ref)
        c_z.append(match_poles(ref, discrete_closed_loop(w, d, t, ts).poles()))
    a_z2 = [np.pad(a, (0, 3 - a.size)) for a in a_z]
    c_z2 = [np.pad(c, (0, 3 - c.size)) for c in c_z]
    tol = (ts * lam_max) ** 2
    out.append(_claim(
        "discrete.poles_to_exp", "own derivation (ZOH)",
        f"discrete closed-loop poles → exp(λ Ts) (Ts = {ts * 1e3:g} ms, no delay)",
        np.array(a_z2), np.array(c_z2), tol,
        detail=f"{len(pts)} grid points; [-]; ZOH + sampled gain are second-order accurate, "
        f"|z − e^(λTs)| ≤ (Ts·max|λ|)² = {tol:.1e} (measured factor ≤ 0.75)",
    ))
    # order of convergence
    w, d, t = BENCHMARK
    errs = []
    for lag in (0.0, t):
        e = []
        for h in (10.0 * ts, ts):
            lam = closed_loop_model(w, d, lag).poles()
            z = discrete_closed_loop(w, d, lag, h).poles()
            e.append(float(np.max(np.abs(match_poles(np.exp(lam * h), z) - np.exp(lam * h)))))
        errs.append(math.log10(e[0] / e[1]))
    out.append(_claim(
        "discrete.poles_order", "own derivation (ZOH)",
        "the pole error |z − e^(λTs)| is second order in Ts (log10 of the error ratio for a "
        "10× smaller Ts)",
        np.array([2.0, 2.0]), np.array(errs), 0.05,
        detail=f"benchmark ω = {w:.4f} 1/s, dT = {d} s, T ∈ {{0, {t}}} s; Ts = "
        f"{10 * ts * 1e3:g} → {ts * 1e3:g} ms; third-order terms shift the ratio by ~ωTs",
    ))
    # dead-beat at dT = Ts
    a_db, c_db = [], []
    for w_ in grid.omegas:
        for h in grid.Ts:
            z = discrete_closed_loop(w_, h, 0.0, h).poles()
            a_db.append(np.array([0.0, math.exp(-w_ * h)]))
            c_db.append(np.sort(np.abs(z)))
    out.append(_claim(
        "discrete.deadbeat", "own derivation (ZOH)",
        "with dT = Ts, T = 0, no delay, (12) is dead-beat: CP pole z = 0, COM pole e^(−ωTs)",
        np.array(a_db), np.array(c_db), 1e-12,
        detail=f"ω ∈ {list(grid.omegas)}, Ts ∈ {list(grid.Ts)} s; |z| sorted",
    ))
    # dT limit
    a_d, c_d, a_h, c_h = [], [], [], []
    for w_ in grid.omegas:
        for h in grid.Ts:
            for delay in (False, True):
                cf = closed_form_discrete_dT_limit(w_, h, delay=delay)
                a_d.append(cf)
                c_d.append(discrete_dT_limit(w_, 0.0, h, delay=delay))
                if h == grid.Ts[0]:
                    a_h.append(1.0 if delay else 0.5)
                    c_h.append(cf / h)
    out.append(_claim(
        "discrete.dT_limit", "own derivation (ZOH, Jury)",
        "smallest stable dT of the sampled loop (T = 0): bisection on the spectral radius vs "
        "ln((1+e^{ωTs})/2)/ω (no delay) and −ln(2−e^{ωTs})/ω (one sample of delay)",
        np.array(a_d), np.array(c_d), 1e-15, rtol=1e-8,
        detail=f"ω ∈ {list(grid.omegas)}, Ts ∈ {list(grid.Ts)} s; [s]; the continuous loop is "
        "stable for every dT > 0",
    ))
    h0 = grid.Ts[0]
    out.append(_claim(
        "discrete.dT_limit_in_samples", "own derivation (ZOH)",
        f"at Ts = {h0 * 1e3:g} ms the dT limit is ≈ Ts/2 (no delay) and ≈ Ts (delay)",
        np.array(a_h), np.array(c_h), 1.2 * max(grid.omegas) * h0,
        detail="[samples]; expansions 1/2 + ωTs/8 + ... and 1 + ωTs + ...; tolerance 1.2·ωTs",
    ))
    # T limit: first-order delay theory and effect of the delay
    a_t, c_t, low = [], [], []
    for w_ in grid.omegas:
        for d_ in grid.dTs:
            K = cp_gain(w_, d_)
            tl = []
            for delay, tau in ((False, 0.5 * h0), (True, 1.5 * h0)):
                T_lim = discrete_lag_limit(w_, d_, h0, delay=delay)
                tl.append(T_lim)
                a_t.append(1.0)
                c_t.append((1.0 / w_ - T_lim) / (K * tau))
            low.append(tl[1] < tl[0] < 1.0 / w_)
    out.append(_claim(
        "discrete.T_limit_shift", "own derivation (ZOH)",
        f"at Ts = {h0 * 1e3:g} ms the lag limit T < 1/ω is lowered by K·τ, τ = Ts/2 (ZOH) "
        "or 3Ts/2 (ZOH + one sample delay): normalised shift (1/ω − T_lim)/(Kτ)",
        np.array(a_t), np.array(c_t), 0.01,
        detail=f"ω × dT grid, {len(a_t)} values [-]; from (s−ω)(1+sT) + Kω e^(−sτ) = 0 with "
        "e^(−sτ) ≈ 1 − sτ; second-order terms O(Kτ) ≤ 1e-3 here",
    ))
    out.append(_claim(
        "discrete.delay_lowers_T_limit", "own derivation (ZOH)",
        "one sample of computation delay lowers the lag limit, which stays below 1/ω",
        np.ones(len(low), dtype=bool), np.array(low), 0.0,
        detail=f"ω × dT grid at Ts = {h0 * 1e3:g} ms",
    ))
    w, d, t = BENCHMARK
    K = cp_gain(w, d)
    tl = [discrete_lag_limit(w, d, 1e-3, delay=x) for x in (False, True)]
    out.append(_claim(
        "discrete.T_limit_benchmark", "own derivation (ZOH)",
        f"benchmark ω = {w:.4f} 1/s, dT = {d} s, Ts = 1 ms: lag limit = 1/ω − Kτ "
        f"(1/ω = {1 / w:.6f} s)",
        np.array([1.0 / w - K * 0.5e-3, 1.0 / w - K * 1.5e-3]), np.array(tl), 1e-5,
        detail=f"[s]; [no delay, one sample delay]; K = {K:.4f}",
    ))
    return out


def _claims_margins(grid: VerifyGrid) -> list[VerificationClaim]:
    out = []
    pts0 = _points(grid.omegas, grid.dTs, (0.0,))
    a0, c0 = [], []
    for w, d, _ in pts0:
        cf, m = closed_form_margins(w, d), loop_margins(w, d)
        a0.append([cf.gain_margin_lower, cf.phase_margin, cf.gain_crossover or 0.0,
                   cf.stability_margin or 0.0])
        c0.append([m.gain_margin_lower, m.phase_margin, m.gain_crossover or 0.0,
                   m.stability_margin or 0.0])
    out.append(_claim(
        "margins.no_lag", "own derivation",
        "T = 0: [lower GM, PM, w_c, stability margin] = [1 − e^{−ω dT}, arccos(1/K), "
        "ω sqrt(K²−1), min(1, K−1)] vs control.stability_margins / system_norm",
        np.array(a0), np.array(c0), 1e-7, rtol=1e-7,
        detail=f"{len(pts0)} points; [-, deg, rad/s, -]; frequency-response root finding "
        "and the H∞ norm iterate to ~1e-10 relative",
    ))
    pts = [p for p in _points(grid.omegas, grid.dTs, grid.lags) if p[2] > 0.0 and
           p[0] * p[2] < 1.0]
    a1, c1, up, a_sm, c_sm = [], [], [], [], []
    wgrid = np.geomspace(1e-3, 1e5, 4001)
    for w, d, t in pts:
        cf, m = closed_form_margins(w, d, t), loop_margins(w, d, t)
        a1.append([cf.gain_margin_lower, cf.phase_margin, cf.gain_crossover or 0.0])
        c1.append([m.gain_margin_lower, m.phase_margin, m.gain_crossover or 0.0])
        up.append(math.isinf(m.gain_margin_upper))
        K = cp_gain(w, d)

        def dist(x: float, K: float = K, w: float = w, t: float = t) -> float:
            s = 1j * 10.0**x
            return float(abs(1.0 + K * w / ((s - w) * (1.0 + s * t))))

        lw = np.log10(wgrid)
        k = int(np.argmin([dist(x) for x in lw]))
        lo, hi = lw[max(k - 1, 0)], lw[min(k + 1, lw.size - 1)]
        res = minimize_scalar(dist, bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-10})
        a_sm.append(min(float(res.fun), dist(lw[k]), K - 1.0, 1.0))  # K - 1 = |1 + L(0)|
        c_sm.append(m.stability_margin or 0.0)
    out.append(_claim(
        "margins.lag", "own derivation",
        "with ZMP lag: [lower GM, PM, w_c] = [1/K, arctan(w_c/ω) − arctan(w_c T), from "
        "(w²+ω²)(1+w²T²) = K²ω²] vs control.stability_margins",
        np.array(a1), np.array(c1), 1e-7, rtol=1e-7,
        detail=f"{len(pts)} points with 0 < ωT < 1; [-, deg, rad/s]",
    ))
    out.append(_claim(
        "margins.no_upper_gain_margin", "own derivation",
        "for ωT < 1 the phase of L stays above −180° for w > 0: no upper gain margin",
        np.ones(len(up), dtype=bool), np.array(up), 0.0, detail=f"{len(pts)} points",
    ))
    out.append(_claim(
        "margins.stability_margin", "own derivation",
        "stability margin 1/‖S‖∞ (control.system_norm) vs min |1 + L(jw)| on a dense grid",
        np.array(a_sm), np.array(c_sm), 1e-6, rtol=1e-6,
        detail="min over 4001 log-spaced w in [1e-3, 1e5] rad/s refined by bounded scalar "
        "minimisation (scipy), L in closed form, and the end points |1 + L(0)| = K − 1, "
        "|1 + L(j∞)| = 1",
    ))
    return out


# --------------------------------------------------------------------------------------------
# CPS as a periodic system (Floquet; beyond the paper, issue 14)
# --------------------------------------------------------------------------------------------

#: The benchmark plan of the CPS analysis: omega [1/s], step_time [s], dT_min [s], Ts [s].
CPS_BENCHMARK = (math.sqrt(9.81 / 0.8), 0.8, 0.05, 1e-3)


@dataclass(frozen=True)
class CpsSection:
    """Claims, figures, computed sentences and numbers of the CPS Floquet analysis."""

    claims: tuple[VerificationClaim, ...]
    figures: tuple[str, ...]
    notes: tuple[str, ...]
    numbers: dict[str, Any]


#: Sections computed by :func:`build_claims`, by output directory, for :func:`run_verify`'s
#: report (build_claims keeps its three-value signature).
_CPS_SECTIONS: dict[str, CpsSection] = {}


def _cps_no_lag_claims(grid: VerifyGrid) -> tuple[list[VerificationClaim], float]:
    out = []
    ts_vals, dm_vals = (0.3, 0.8, 1.5), (1e-4, 0.005, 0.05, 0.2, 0.29)
    pts = [(w, ts, dm) for w in grid.omegas for ts in ts_vals for dm in dm_vals if dm < ts]
    a_xi, c_xi, a_c, c_c, stab, mu_max = [], [], [], [], [], 0.0
    a_s, c_s = [], []
    h = CPS_BENCHMARK[3]
    for w, ts, dm in pts:
        M = cps_step_map(w, ts, dm)
        mu = closed_form_cps_xi_multiplier(w, ts, dm)
        mu_max = max(mu_max, mu)
        a_xi.append(mu)
        c_xi.append(M[1, 1])
        Ms = cps_step_map(w, ts, dm, 0.0, h)
        a_c.append([math.exp(-w * ts)] * 2)
        c_c.append([M[0, 0], Ms[0, 0]])
        a_s.append(closed_form_cps_sampled_xi_multiplier(w, ts, dm, h))
        c_s.append(Ms[1, 1])
        stab.append([cps_floquet(w, ts, dm).is_stable(), cps_floquet(w, ts, dm, 0.0, h).is_stable(),
                     cps_floquet(w, ts, dm, 0.0, h, delay=True).is_stable()])
    n = len(pts)
    out.append(_claim(
        "cps.no_lag.xi_multiplier", "own derivation (Floquet, closed form)",
        "CPS without lag: CP multiplier of the continuous step map = exp ∫ ω/(1−e^{ω dT(τ)}) dτ "
        "= (1−e^{−ω dT_min})/(1−e^{−ω t_step})·exp(−ω dT_min/(e^{ω dT_min}−1))",
        np.array(a_xi), np.array(c_xi), 1e-12, rtol=1e-10,
        detail=f"{n} points ω ∈ {list(grid.omegas)}, t_step ∈ {list(ts_vals)} s, dT_min ∈ "
        f"{list(dm_vals)} s (< t_step); map: sixth-order Magnus on the CasADi A(τ) (Richardson "
        "estimate ≤ 1e-12) + exact LTI segment",
    ))
    out.append(_claim(
        "cps.no_lag.com_multiplier", "own derivation (Floquet)",
        "the COM multiplier is e^{−ω t_step} (A(τ) block-triangular), continuous and sampled",
        np.array(a_c), np.array(c_c), 1e-13, rtol=1e-10,
        detail=f"{n} points; columns [continuous, sampled Ts = {h * 1e3:g} ms]",
    ))
    out.append(_claim(
        "cps.no_lag.sampled_xi_multiplier", "own derivation (ZOH)",
        "sampled CPS without lag: CP multiplier = Π_k (b_k − e^{ωTs})/(b_k − 1), "
        "b_k = e^{ω dT_k} (0 when dT_min ≤ Ts: dead-beat in the last sample)",
        np.array(a_s), np.array(c_s), 1e-14, rtol=1e-10,
        detail=f"{n} points, Ts = {h * 1e3:g} ms; ordered product of the per-sample CasADi/ZOH "
        "matrices vs the scalar product",
    ))
    out.append(_claim(
        "cps.no_lag.stable_every_dT_min", "own derivation (Floquet)",
        "without lag CPS is stable for every 0 < dT_min < t_step: continuous, sampled, and "
        "sampled with one sample of delay",
        np.ones((n, 3), dtype=bool), np.array(stab), 0.0,
        detail=f"{n} points incl. dT_min = 0.1 ms; both factors of the closed form lie in (0, 1) "
        f"(largest μ_ξ here {mu_max:.4f}); sampled: dT_k ≥ Ts makes every factor lie in [0, 1)",
    ))
    return out, mu_max


def _cps_lag_claims(grid: VerifyGrid, quick: bool) -> list[VerificationClaim]:
    out = []
    omegas = grid.omegas
    lags = (0.01, 0.05, 0.14, 0.25) if quick else (0.005, 0.01, 0.05, 0.1, 0.14, 0.2, 0.25, 0.3)
    ts_vals = (0.4, 0.8) if quick else (0.3, 0.6, 0.8, 1.2)
    pts = [(w, ts, 0.05, t) for w in omegas for ts in ts_vals for t in lags]
    err, a_det, c_det, a_b, c_b, est = [], [], [], [], [], 0.0
    for w, ts, dm, t in pts:
        f = cps_floquet(w, ts, dm, t)
        est = max(est, f.error_estimate)
        err.append(float(np.max(np.abs(f.matrix - closed_form_cps_step_map(w, ts, dm, t)))))
        a_det.append(closed_form_cps_det(w, ts, t))
        c_det.append(float(np.linalg.det(f.matrix)))
        a_b.append(closed_form_cps_block_det(w, ts, t))
        c_b.append(float(np.linalg.det(f.matrix[1:, 1:])))
    n = len(pts)
    out.append(_claim(
        "cps.map_vs_exact", "own derivation (hypergeometric saw-tooth solution)",
        "continuous CPS step map with lag (Magnus on CasADi A(τ)) = exact solution (ξ₁ = 1−u, "
        "ξ₂ by reduction of order, quadrature; eq. 26 expm on the saturated segment)",
        np.zeros(n), np.array(err), 1e-10,
        detail=f"{n} points ω ∈ {list(omegas)}, t_step ∈ {list(ts_vals)} s, dT_min = 0.05 s, "
        f"T ∈ {list(lags)} s; max |ΔM| [-]; Magnus Richardson estimate ≤ {est:.1e}, quad 2e-14",
    ))
    out.append(_claim(
        "cps.liouville", "own derivation (Liouville)",
        "det M = e^{−t_step/T} (tr A = −1/T) for the continuous map with lag",
        np.array(a_det), np.array(c_det), 1e-14, rtol=1e-9,
        detail=f"{n} points; det spans many decades: relative 1e-9, plus 1e-14 absolute "
        "(round-off of the determinant of a matrix with entries of order 1)",
    ))
    out.append(_claim(
        "cps.liouville_block", "own derivation (Liouville)",
        "det of the (ξ, p) block = e^{(ω − 1/T) t_step} (the issue's 'det M'): > 1, i.e. "
        "unstable, for every T > 1/ω",
        np.array(a_b), np.array(c_b), 1e-14, rtol=1e-9,
        detail=f"{n} points; block-triangular A(τ): M_ξp is the map of the (ξ, p) subsystem; "
        "tolerances as cps.liouville",
    ))
    above = [(w, ts, 0.05, t / w) for w in omegas for ts in ts_vals for t in (1.05, 1.5, 2.0)]
    out.append(_claim(
        "cps.unstable_above_1_over_omega", "own derivation (Liouville)",
        "CPS (continuous) is unstable for T > 1/ω",
        np.ones(len(above), dtype=bool),
        np.array([not cps_floquet(*p).is_stable() for p in above]), 0.0,
        detail=f"{len(above)} points with ωT ∈ {{1.05, 1.5, 2}}",
    ))
    w, ts, dm, _ = CPS_BENCHMARK
    errs = []
    for t in (0.05, 0.14):
        Mc = cps_step_map(w, ts, dm, t)
        e = [float(np.max(np.abs(cps_step_map(w, ts, dm, t, h) - Mc))) for h in (1e-2, 1e-3)]
        errs.append(math.log10(e[0] / e[1]))
    out.append(_claim(
        "cps.sampled_to_continuous", "own derivation (ZOH)",
        "the sampled step map converges to the continuous one at first order in Ts "
        "(log10 of the error ratio for Ts = 10 → 1 ms)",
        np.array([1.0, 1.0]), np.array(errs), 0.1,
        detail=f"benchmark ω, t_step = {ts} s, dT_min = {dm} s, T ∈ {{0.05, 0.14}} s; the gain "
        "schedule is sampled at the start of each period and held (first order); second-order "
        "terms shift the ratio by ~ω·10 ms = 0.035 (measured up to 0.047)",
    ))
    # sampled map vs one step of the in-process LIP, column by column
    cols_a, cols_c = [], []
    for t, delay in ((0.0, False), (0.05, False), (0.14, False), (0.14, True)):
        M = cps_step_map(w, ts, dm, t, 1e-3, delay=delay)
        k = M.shape[0]
        S = np.column_stack([simulate_cps_step(w, ts, dm, t, 1e-3, np.eye(k)[i], delay=delay)
                             for i in range(k)])
        cols_a.append(M.ravel())
        cols_c.append(S.ravel())
    out.append(_claim(
        "cps.map_vs_simulation", "own derivation (ZOH)",
        "one step of the in-process LIP (cpmodel.LipPlant, CasADi law and schedule) from each "
        "basis state reproduces the sampled step map column by column",
        np.concatenate(cols_a), np.concatenate(cols_c), 1e-9,
        detail="benchmark plan at Ts = 1 ms, T ∈ {0, 0.05, 0.14, 0.14 + delay} s; [m per m]; "
        "two discretisations (control.c2d-style expm of the analysis model vs the plant's "
        "lip_discretization)",
    ))
    return out


def _cps_section(grid: VerifyGrid, out_dir: Path, quick: bool) -> CpsSection:
    claims, mu_max = _cps_no_lag_claims(grid)
    claims += _cps_lag_claims(grid, quick)
    w, ts, dm, h = CPS_BENCHMARK
    n_grid = 100 if quick else 400
    sets = {
        "continuous": cps_stable_lags(w, ts, dm, n_grid=n_grid),
        "sampled": cps_stable_lags(w, ts, dm, h, n_grid=n_grid),
        "delay": cps_stable_lags(w, ts, dm, h, delay=True, n_grid=n_grid),
    }
    lim = {k: s.first_limit for k, s in sets.items()}
    cpt = {"cpt": 1.0 / w, "cpt_sampled": discrete_lag_limit(w, dm, h),
           "cpt_delay": discrete_lag_limit(w, dm, h, delay=True)}
    # the continuous limit once more, from the exact (quadrature) map
    def rho_exact(t: float) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(closed_form_cps_step_map(w, ts, dm, t)))))

    L = lim["continuous"]
    exact = brentq(lambda t: rho_exact(t) - 1.0, L - 1e-3, L + 1e-3, xtol=1e-13)
    claims.append(_claim(
        "cps.lag_limit_exact", "own derivation (Floquet)",
        f"CPS lag limit on the benchmark plan (ω = {w:.4f} 1/s, t_step = {ts} s, dT_min = {dm} "
        "s), continuous: scan + bisection on the Magnus map vs root of ρ − 1 on the exact map",
        exact, L, 1e-9, detail="[s]; brentq on the quadrature map (xtol 1e-13)",
    ))
    first = [sets[k].first_crossing for k in sets]
    claims.append(_claim(
        "cps.lag_limit_below_cpt", "own derivation (Floquet)",
        "the CPS lag limit lies below CPT's (continuous vs 1/ω, sampled at 1 ms vs CPT sampled "
        "with dT = dT_min, and with one sample of delay)",
        np.ones(3, dtype=bool),
        np.array([lim["continuous"] < cpt["cpt"], lim["sampled"] < cpt["cpt_sampled"],
                  lim["delay"] < cpt["cpt_delay"]]), 0.0,
        detail="CPS [continuous, sampled, delay] = "
        + ", ".join(f"{lim[k]:.6f}" for k in sets) + " s; CPT = "
        + ", ".join(f"{cpt[k]:.6f}" for k in cpt) + " s; first crossings at "
        + ", ".join(f"{c.kind} ({c.multiplier.real:+.6f})" for c in first if c is not None),
    ))
    claims.append(_claim(
        "cps.lag_limit_unit_circle", "own derivation (Floquet)",
        "at each boundary of the stable sets one multiplier has |μ| = 1",
        np.ones(sum(len(s.crossings) for s in sets.values())),
        np.array([abs(c.multiplier) for s in sets.values() for c in s.crossings]), 1e-8,
        detail="benchmark plan, continuous / sampled / delay; bisection to 1e-12 s",
    ))
    # dependence on the step time and on dT_min (figure rows)
    st = (np.array([0.3, 0.4, 0.5, 0.6, 0.8, 1.2]) if quick else
          np.round(np.arange(0.2, 1.51, 0.05), 4))  # fmt: skip
    dms = np.array([0.01, 0.05, 0.2, 0.4] if quick else
                   [0.005, 0.01, 0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6])
    grid_n = 50 if quick else 120
    by_ts = cps_lag_map_data(w, "step_time", st, dT_min=dm, T_max=1.2 / w, n_grid=grid_n)
    by_dm = cps_lag_map_data(w, "dT_min", dms, step_time=ts, T_max=1.2 / w, n_grid=grid_n)
    dep = step_time_dependence(by_ts.sets)
    dep_sentences = explain_step_time_dependence(dep)
    cx = np.concatenate([dep.complex_crossings,
                         [c.zmp_lag for s in by_dm.sets for c in s.crossings
                          if c.kind == "complex"]])
    claims.append(_claim(
        "cps.complex_crossing_at_1_over_omega", "own derivation (Liouville)",
        "every complex-pair crossing lies at T = 1/ω (|μ|² = det M_ξp = e^{(ω−1/T)t_step})",
        np.full(cx.size, 1.0 / w), cx, 1e-9,
        detail=f"{cx.size} crossings over step times {st[0]:g}–{st[-1]:g} s and dT_min ∈ "
        f"{[float(x) for x in dms]} s; [s]",
    ))
    figs = [str(plot_cps_lag_maps(by_ts, by_dm, out_dir / "fig_cps_lag_maps.png"))]
    lag_pts = np.linspace(0.004, 1.1 / w, 20 if quick else 110)
    md = cps_multiplier_data(w, ts, dm, lag_pts, h, {**lim, "cpt": cpt["cpt"],
                                                     "cpt_sampled": cpt["cpt_sampled"]})
    figs.append(str(plot_cps_multipliers(md, out_dir / "fig_cps_multipliers.png")))
    # the long walk and the benchmark sweep
    L_s = lim["sampled"]
    t_in, t_out = round(0.7 * L_s, 3), round(L_s + 0.02, 3)
    inside, outside = cps_periodic_walk(t_in), cps_periodic_walk(t_out)
    claims.append(_claim(
        "cps.walk.map_prediction", "own derivation (Floquet)",
        "30-step CPS walk on the LIP without the support polygon: the deviation of a perturbed "
        "run at every step start equals M^j d₀ of the sampled map (relative)",
        np.zeros(2), np.array([inside.prediction_error(), outside.prediction_error()]), 1e-9,
        detail=f"T = {t_in} s (inside) and {t_out} s (outside), 1 cm initial COM offset; "
        "cpmodel Functions + plan.controller_targets, compiled horizon",
    ))
    claims.append(_claim(
        "cps.walk.rate", "own derivation (Floquet)",
        "the deviation shrinks / grows per step at the rate of the dominant multiplier",
        np.array([inside.spectral_radius, outside.spectral_radius]),
        np.array([inside.growth_rate(), outside.growth_rate()]), 0.0, rtol=1e-4,
        detail="geometric mean over the last half of the steps above round-off; "
        f"multipliers inside {np.round(inside.multipliers, 4).tolist()}, outside "
        f"{np.round(outside.multipliers, 4).tolist()}; rtol: round-off of a difference of "
        "two runs ≤ 1e-6 relative",
    ))
    sweep = (0.0, 0.08, 0.13, 0.15) if quick else (
        0.0, 0.02, 0.05, 0.06, 0.07, 0.08, 0.1, 0.12, 0.13, 0.14, 0.15, 0.2)
    gap = cps_benchmark_sweep(sweep, L_s, 1.0 / w)
    fp, fn = gap.first_failure(True), gap.first_failure(False)
    ok_n = gap.last_stable_before_failure(False)
    claims.append(_claim(
        "cps.benchmark_gap", "own derivation (Floquet) vs Sec. V-A benchmark",
        "the benchmark's CPS lag sweep fails below the Floquet limit with the support polygon, "
        "and without the polygon its failure brackets the limit",
        np.ones(2, dtype=bool), np.array([fp < L_s, ok_n <= L_s <= fn]), 0.0,
        detail=f"sweep T ∈ {list(sweep)} s; first failure with polygon {fp:g} s, without "
        f"{fn:g} s (last stable {ok_n:g} s); limit {L_s:.4f} s; benchmark rule (max CP error "
        "< 0.5 m, final COM error < 1 cm)",
    ))
    figs.append(str(plot_cps_walk(inside, outside, gap, out_dir / "fig_cps_walk.png")))
    notes = (
        f"**CPS without lag (Floquet).** The step map is upper triangular: multipliers "
        f"e^(−ω t_step) and μ_ξ = (1−e^(−ω dT_min))/(1−e^(−ω t_step))·exp(−ω dT_min/"
        f"(e^(ω dT_min)−1)); both factors lie in (0, 1) for 0 < dT_min < t_step, so CPS "
        f"without lag is stable for every dT_min > 0 (largest μ_ξ on the grid {mu_max:.4f}), "
        "sampled too (every factor (b_k − e^(ωTs))/(b_k − 1) ∈ [0, 1) because dT_k ≥ Ts).",
        f"**CPS with ZMP lag (Floquet).** On the benchmark plan the first loss of stability is "
        f"at T = {lim['continuous']:.6f} s (continuous), {lim['sampled']:.6f} s (1 ms), "
        f"{lim['delay']:.6f} s (1 ms + one sample delay), vs CPT's 1/ω = {cpt['cpt']:.6f} s "
        f"({cpt['cpt_sampled']:.6f} s and {cpt['cpt_delay']:.6f} s sampled with dT = dT_min): "
        f"{100.0 * lim['continuous'] * w:.1f} % of CPT's limit. The crossing multiplier is "
        + "; ".join(f"{k}: {c.kind} (μ = {c.multiplier.real:+.6f}{c.multiplier.imag:+.1e}j)"
                    for k, c in zip(sets, first, strict=True) if c is not None)
        + ". Liouville: det M = e^(−t_step/T), det M_ξp = e^((ω−1/T) t_step) (the issue's "
        "formula is the block's determinant).",
        " ".join(dep_sentences),
        explain_walk(inside, outside),
        explain_benchmark_gap(gap),
    )
    numbers = {
        "omega_per_s": w, "step_time_s": ts, "dT_min_s": dm, "Ts_s": h,
        "lag_limit_s": lim, "cpt_limit_s": cpt, "lag_limit_exact_s": exact,
        "stable_sets": {k: s.to_dict() for k, s in sets.items()},
        "multipliers_T0.05": {
            "continuous": cps_multipliers(w, ts, dm, 0.05),
            "sampled": cps_multipliers(w, ts, dm, 0.05, h),
            "delay": cps_multipliers(w, ts, dm, 0.05, h, delay=True),
        },
        "xi_multiplier_no_lag": closed_form_cps_xi_multiplier(w, ts, dm),
        "step_time_dependence": {"step_time_s": dep.step_times, "limit_s": dep.limits,
                                 "kind": list(dep.kinds), "regain_s": dep.regain},
        "walk": {"inside": {"zmp_lag_s": t_in, "rate": inside.growth_rate(),
                            "spectral_radius": inside.spectral_radius},
                 "outside": {"zmp_lag_s": t_out, "rate": outside.growth_rate(),
                             "spectral_radius": outside.spectral_radius}},
        "benchmark_sweep": {"zmp_lag_s": list(sweep),
                            "stable_with_polygon": [p.stable for p in gap.with_polygon],
                            "stable_without_polygon": [p.stable for p in gap.without_polygon],
                            "max_cp_error_with_polygon_m":
                                [p.max_cp_error for p in gap.with_polygon],
                            "max_cp_error_without_polygon_m":
                                [p.max_cp_error for p in gap.without_polygon]},
    }  # fmt: skip
    return CpsSection(tuple(claims), tuple(figs), notes, numbers)


def build_claims(
    out_dir: Path, *, quick: bool = False, grid: VerifyGrid | None = None
) -> tuple[list[VerificationClaim], list[str], VerifyGrid]:
    """Compute every claim and write the figures into ``out_dir``."""
    g = VerifyGrid.default(quick) if grid is None else grid
    s = _random_samples(g.n_random, g.seed)
    claims: list[VerificationClaim] = []
    steps: list[Callable[[], list[VerificationClaim]]] = [
        lambda: _claims_nominal(g, s),
        lambda: _claims_bias(g, s),
        lambda: _claims_lag(g, s),
        lambda: _claims_critical(g),
        lambda: _claims_limits(g),
        lambda: _claims_stability(g, s),
        lambda: _claims_step(g, quick),
        lambda: _claims_discrete(g),
        lambda: _claims_margins(g),
    ]
    for step in steps:
        claims.extend(step())
    fig_claims, figs = _claims_figures(g, out_dir, quick)
    claims.extend(fig_claims)
    cps = _cps_section(g, out_dir, quick)
    claims.extend(cps.claims)
    figs.extend(cps.figures)
    _CPS_SECTIONS[str(Path(out_dir).resolve())] = cps
    return claims, figs, g


def _benchmark_numbers() -> dict[str, Any]:
    w, d, t = BENCHMARK
    m = loop_margins(w, d, t)
    m0 = loop_margins(w, d, 0.0)
    return {
        "omega_per_s": w,
        "dT_s": d,
        "zmp_lag_s": t,
        "poles_per_s": closed_loop_model(w, d, t).poles(),
        "dT_crit_s": critical_dT(w, t),
        "dT_crit_fig11_s": critical_dT(FIG11_OMEGA, FIG11_T),
        "margins": m.to_dict(),
        "margins_no_lag": m0.to_dict(),
        "T_limit_continuous_s": 1.0 / w,
        "T_limit_Ts1ms_s": discrete_lag_limit(w, d, 1e-3),
        "T_limit_Ts1ms_delay_s": discrete_lag_limit(w, d, 1e-3, delay=True),
        "dT_limit_T0_Ts1ms_s": closed_form_discrete_dT_limit(w, 1e-3),
        "dT_limit_T0_Ts1ms_delay_s": closed_form_discrete_dT_limit(w, 1e-3, delay=True),
    }


def _cps_report_lines(cps: CpsSection) -> list[str]:
    n = cps.numbers
    lim, cpt = n["lag_limit_s"], n["cpt_limit_s"]
    lines = [
        "", "## CPS as a periodic system (Floquet multipliers; beyond the paper)", "",
        "dT(τ) = max(t_step − τ, dT_min) makes the CPS loop linear periodic; it is stable iff "
        "every eigenvalue (Floquet multiplier) of its step map M lies inside the unit circle. "
        "M is computed from the CasADi A(τ) (sixth-order Magnus on the saw tooth, exact "
        "matrix exponential on the saturated segment) and, sampled, as the ordered product of "
        "the per-sample ZOH matrices (`verification.cps_stability`). Closed forms:", "",
        "- no lag: μ_xc = e^(−ω t_step), μ_ξ = exp ∫ ω/(1 − e^(ω dT(τ))) dτ = "
        "(1 − e^(−ω dT_min))/(1 − e^(−ω t_step)) · exp(−ω dT_min/(e^(ω dT_min) − 1)) = "
        f"{n['xi_multiplier_no_lag']:.6f} on the benchmark plan;",
        "- sampled, no lag: μ_ξ = Π_k (b_k − e^(ωTs))/(b_k − 1), b_k = e^(ω dT_k);",
        "- with lag (Liouville): det M = e^(−t_step/T), det M_ξp = e^((ω − 1/T) t_step);",
        "- exact saw tooth with lag: with u = e^(−ω s), c = 1/(ωT): u(1−u)ξ'' + c(1−u)ξ' + cξ "
        "= 0 (hypergeometric, (α, β, γ) = (c, −1, c)): ξ₁ = 1 − u, p₁ = 1; "
        "ξ₂ = (1−u)∫(v/u₀)^(−c)(1−v)^(−2)dv.", "",
        "| loop | CPS lag limit [s] | first crossing | CPT limit [s] |",
        "|---|---|---|---|",
    ]
    cpt_of = {"continuous": cpt["cpt"], "sampled": cpt["cpt_sampled"], "delay": cpt["cpt_delay"]}
    for k in ("continuous", "sampled", "delay"):
        c = n["stable_sets"][k]["crossings"]
        first = next((x for x in c if x["loses_stability"]), None)
        kind = (f"{first['kind']} (μ = {complex(first['multiplier']).real:+.6f})" if first
                else "–")  # fmt: skip
        ivs = ", ".join(f"[{a:.4f}, {b:.4f})" for a, b in n["stable_sets"][k]["intervals_s"])
        lines.append(f"| {k} | {lim[k]:.6f} (stable set {ivs}) | {kind} | {cpt_of[k]:.6f} |")
    lines += ["", *[f"- {x}" for x in cps.notes[2:]]]
    return lines


def write_report(
    result: VerifyResult, out_dir: Path, benchmark: dict[str, Any],
    cps: CpsSection | None = None,
) -> None:
    """Write ``report.md`` and ``report.json`` for ``result`` into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    data = result.to_dict()
    data["benchmark"] = json_safe(benchmark)
    if cps is not None:
        data["cps_floquet"] = json_safe(cps.numbers)
    (out_dir / "report.json").write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
    lines = [
        "# cpwalk verify: Sec. IV of Englsberger et al. (IROS 2011) on the CasADi model",
        "",
        f"**{'PASSED' if result.passed else 'FAILED'}**: {len(result.claims)} claims, "
        f"{len(result.failed)} failed, {result.elapsed:.1f} s.",
        "",
        "State-space models are the CasADi Jacobians of the closed loop "
        "(`verification.analysis`), analysed with python-control; each claim compares the "
        "analytic value with the computed one (worst point shown; all points in report.json). "
        "A claim passes if |analytic − computed| ≤ tol + rtol·|analytic| everywhere.",
        "",
        "## Grid",
        "",
    ]
    for k, v in result.grid.items():
        lines.append(f"- `{k}`: {v}")
    lines += ["", "## Benchmark point", ""]
    b = json_safe(benchmark)
    for k, v in b.items():
        lines.append(f"- `{k}`: {v}")
    lines += ["", "## Notes (findings)", ""]
    lines += [f"{i + 1}. {n}" for i, n in enumerate(result.notes)]
    if cps is not None:
        lines += _cps_report_lines(cps)
    lines += [
        "",
        "## Claims",
        "",
        "| id | reference | claim | analytic | computed | max error | tol | rtol | n | pass |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in result.claims:
        a, v = c.summary_values()
        lines.append(
            f"| `{c.claim_id}` | {c.reference} | {c.description} | {a} | {v} | "
            f"{c.max_error:.2e} | {c.tolerance:.1e} | {c.rtol:.1e} | {c.n_points} | "
            f"{'✅' if c.passed else '❌ FAIL'} |"
        )
    lines += ["", "## Details", ""]
    lines += [f"- `{c.claim_id}`: {c.detail}" for c in result.claims]
    lines += ["", "## Figures", ""]
    lines += [f"![{Path(f).stem}]({Path(f).name})" for f in result.figures]
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")


def run_verify(out_dir: Path, *, quick: bool = False) -> VerifyResult:
    """Run the verification of Sec. IV and write the report and figures to ``out_dir``.

    Parameters
    ----------
    out_dir : pathlib.Path
        Output directory (created if missing).
    quick : bool, optional
        Use the reduced grid (for tests; < 5 s).

    Returns
    -------
    VerifyResult
        ``.passed`` is False if any claim failed.
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    claims, figs, g = build_claims(out, quick=quick)
    cps = _CPS_SECTIONS.pop(str(out.resolve()), None)
    bench = _benchmark_numbers()
    result = VerifyResult(
        claims=tuple(claims),
        figures=tuple(figs),
        notes=NOTES + (cps.notes if cps is not None else ()),
        grid=g.to_dict() | {"quick": quick},
        elapsed=time.perf_counter() - t0,
    )
    write_report(result, out, bench, cps)
    return result


def _print(result: VerifyResult) -> None:
    for c in result.claims:
        a, v = c.summary_values()
        flag = "ok  " if c.passed else "FAIL"
        print(f"{flag} {c.claim_id:40s} analytic {a:>24s}  computed {v:>24s}  "
              f"err {c.max_error:.1e} (tol {c.tolerance:.0e}, rtol {c.rtol:.0e})")
    print(f"{len(result.claims)} claims, {len(result.failed)} failed, {result.elapsed:.1f} s")


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m verification.verify --out DIR [--quick]``; returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m verification.verify", description=__doc__
                                     .splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("verify_out"), help="output directory")
    parser.add_argument("--quick", action="store_true", help="reduced grid")
    args = parser.parse_args(argv)
    result = run_verify(args.out, quick=args.quick)
    _print(result)
    return 0 if result.passed else 1


if __name__ == "__main__":
    sys.exit(main())
