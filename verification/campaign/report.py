r"""The campaign report: failure probability, influence ranking, failure maps, analytic check.

Every sentence is computed from the table (:func:`findings`):

* **failure probability** :math:`\hat p = k / n` over the samples without ``error``, with the
  95 % Wilson score interval
  :math:`\frac{\hat p + z^2/2n \pm z\sqrt{\hat p(1-\hat p)/n + z^2/4n^2}}{1 + z^2/n}`,
  :math:`z = 1.96`;
* **influence**: the coefficients of a logistic regression of ``fell`` on the varied
  quantities, each standardised (zero mean, unit std over the samples), fitted by Newton's
  method with a small ridge term :math:`\lambda \lVert\beta\rVert^2/2`
  (:data:`RIDGE`, keeps separable data finite) and 95 % intervals
  :math:`\beta_j \pm 1.96\sqrt{(H^{-1})_{jj}}` from the penalised Hessian; ranked by
  :math:`|\beta_j|` (the change of the log-odds of a fall per standard deviation). When every
  sample or none fell the ranking uses :math:`|r|`, the correlation of the standardised value
  with :math:`\log_{10}` ``max_cp_error``, and says so;
* **failure maps** over the two highest-ranked quantities, and the failure probability along
  every ``grid`` axis;
* **analytic check** (LIP, CPT or CPS, ``zmp_lag`` a grid axis): the lag bracket where the
  campaign starts to fail against the verification's limit, :math:`1/\omega` for CPT and the
  Floquet limit :func:`verification.cps_stability.cps_lag_limit` for CPS (sampled at the plant's
  1 ms);
* **worst samples**, each re-runnable alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from verification.campaign.spec import CampaignSpec
from verification.campaign.tasks import DIVERGENCE_LIMIT

__all__ = [
    "RIDGE",
    "Influence",
    "analytic_lag_limit",
    "findings",
    "logistic_influence",
    "wilson_interval",
    "write_report",
]

#: Ridge weight of the logistic regression (on standardised quantities).
RIDGE = 1e-3
_Z95 = 1.959963984540054
#: Perturbation names -> their `cpwalk cosim` flags.
_PERTURBATION_FLAGS = {"com_noise_std": "--com-noise", "com_vel_noise_std": "--com-vel-noise",
                       "noise_seed": "--noise-seed", "control_delay": "--control-delay"}
#: The quantities a `cpwalk cosim` line can carry.
_COSIM_FLAGS = {"zmp_lag", "com_bias_x", "com_bias_y", "push_fx", "push_fy", "push_t0",
                "push_duration", *_PERTURBATION_FLAGS}  # fmt: skip


def wilson_interval(k: int, n: int, z: float = _Z95) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion ``k / n`` ((0, 1) for n = 0)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


@dataclass(frozen=True)
class Influence:
    """Influence of one quantity: the measure, its value and its 95 % interval."""

    name: str
    measure: str
    value: float
    low: float
    high: float


def _standardise(x: np.ndarray) -> np.ndarray:
    s = x.std()
    return (x - x.mean()) / s if s > 0 else np.zeros_like(x)


def logistic_influence(X: np.ndarray, y: np.ndarray, names: list[str]) -> list[Influence]:
    """Standardised logistic-regression coefficients (module docstring), ranked by |β|."""
    Z = np.column_stack([np.ones(len(y))] + [_standardise(X[:, j]) for j in range(X.shape[1])])
    beta = np.zeros(Z.shape[1])
    reg = np.full(Z.shape[1], RIDGE)
    reg[0] = 0.0
    H = np.eye(Z.shape[1])
    for _ in range(100):
        mu = 1.0 / (1.0 + np.exp(-np.clip(Z @ beta, -500, 500)))
        g = Z.T @ (y - mu) - reg * beta
        H = (Z * (mu * (1 - mu))[:, None]).T @ Z + np.diag(reg) + 1e-12 * np.eye(len(beta))
        step = np.linalg.solve(H, g)
        beta += step
        if np.max(np.abs(step)) < 1e-10:
            break
    se = np.sqrt(np.maximum(np.diag(np.linalg.inv(H)), 0.0))
    out = [Influence(n, "logistic coefficient", float(beta[j + 1]),
                     float(beta[j + 1] - _Z95 * se[j + 1]), float(beta[j + 1] + _Z95 * se[j + 1]))
           for j, n in enumerate(names)]  # fmt: skip
    return sorted(out, key=lambda i: -abs(i.value))


def _correlation_influence(X: np.ndarray, err: np.ndarray, names: list[str]) -> list[Influence]:
    """|r| of each standardised quantity with log10 max_cp_error (Fisher-z interval)."""
    le = np.log10(np.maximum(err, 1e-300))
    out = []
    n = len(le)
    for j, name in enumerate(names):
        x = X[:, j]
        r = float(np.corrcoef(x, le)[0, 1]) if x.std() > 0 and le.std() > 0 else 0.0
        r = max(min(r, 1 - 1e-15), -1 + 1e-15)
        h = _Z95 / math.sqrt(max(n - 3, 1))
        out.append(Influence(name, "correlation with log10 max_cp_error", r,
                             math.tanh(math.atanh(r) - h), math.tanh(math.atanh(r) + h)))
    return sorted(out, key=lambda i: -abs(i.value))


def _spec_value(spec: CampaignSpec, name: str, default: float) -> float:
    fixed = dict(spec.fixed)
    return float(fixed.get(name, default))


def analytic_lag_limit(spec: CampaignSpec) -> tuple[str, float] | None:
    """(description, limit [s]) of the verification's ZMP-lag limit for the spec's system, or
    None if it does not apply (not the LIP, not CPT/CPS, or plan quantities varied)."""
    from cpmodel.parameters import parameter

    varied = set(spec.varied)
    if spec.plant != "lip" or spec.controller == "preview" or "zmp_lag" not in varied:
        return None
    if varied & {"com_height", "gravity", "step_time", "dT_min", "plant.com_height",
                 "plant.gravity"}:  # fmt: skip
        return None
    z = _spec_value(spec, "com_height", float(parameter("com_height").default))
    g = _spec_value(spec, "gravity", float(parameter("gravity").default))
    omega = math.sqrt(g / z)
    if spec.controller == "cpt":
        from verification.analysis import discrete_lag_limit

        dT = _spec_value(spec, "dT", float(parameter("dT").default))
        return (f"1/omega = {1.0 / omega:.4f} s for CPT's continuous loop (any dT); for the "
                "sampled loop at 1 ms (verification.analysis.discrete_lag_limit)",
                discrete_lag_limit(omega, dT, 0.001))
    from verification.cps_stability import cps_lag_limit

    st = _spec_value(spec, "step_time", float(parameter("step_time").default))
    dmin = _spec_value(spec, "dT_min", float(parameter("dT_min").default))
    return ("the Floquet limit of CPS (verification.cps_stability.cps_lag_limit, Ts = 1 ms)",
            cps_lag_limit(omega, st, dmin, 0.001))


def _grid_rates(table: dict[str, np.ndarray], ok: np.ndarray, name: str
                ) -> list[tuple[float, int, int]]:  # fmt: skip
    vals = table[name][ok]
    fell = table["fell"][ok]
    return [(float(v), int(fell[vals == v].sum()), int((vals == v).sum()))
            for v in np.unique(vals)]  # fmt: skip


def findings(spec: CampaignSpec, table: pa.Table) -> dict[str, Any]:
    """The computed results of the report (see the module docstring)."""
    cols = {n: table.column(n).to_numpy(zero_copy_only=False) for n in table.column_names}
    ok = cols["error"] == ""
    n_ok = int(ok.sum())
    k = int(cols["fell"][ok].sum())
    lo, hi = wilson_interval(k, n_ok)
    names = [n for n in spec.varied if np.unique(cols[n][ok]).size > 1]
    X = (np.column_stack([cols[n][ok].astype(float) for n in names]) if names
         else np.zeros((n_ok, 0)))  # fmt: skip
    if names and 0 < k < n_ok:
        ranking = logistic_influence(X, cols["fell"][ok].astype(float), names)
    elif names and n_ok > 3:
        ranking = _correlation_influence(X, cols["max_cp_error"][ok], names)
    else:
        ranking = []
    out: dict[str, Any] = {"n": len(ok), "n_ok": n_ok, "n_error": int((~ok).sum()), "fell": k,
                           "p_fail": k / n_ok if n_ok else float("nan"), "wilson": (lo, hi),
                           "ranking": ranking,
                           "grid": {n: _grid_rates(cols, ok, n) for n, _ in spec.grid_axes}}
    lim = analytic_lag_limit(spec)
    if lim is not None and "zmp_lag" in out["grid"]:
        rates = out["grid"]["zmp_lag"]
        first = next((v for v, kf, _ in rates if kf > 0), None)
        below = [v for v, kf, _ in rates if first is not None and v < first]
        lag, diverged = cols["zmp_lag"][ok], cols["max_cp_error"][ok] >= DIVERGENCE_LIMIT
        at_first = lag == first if first is not None else np.zeros(n_ok, dtype=bool)
        out["analytic"] = {"what": lim[0], "limit": lim[1], "first_fail": first,
                           "diverged_at_first": int((diverged & cols["fell"][ok] & at_first).sum()),
                           "fell_at_first": int((cols["fell"][ok] & at_first).sum()),
                           "last_safe": max(below) if below else None,
                           "max_lag": max(v for v, _, _ in rates)}
    order = np.lexsort((-np.nan_to_num(cols["max_cp_error"], nan=-np.inf), ~cols["fell"]))
    out["worst"] = [int(cols["sample"][i]) for i in order[:5]]
    out["columns"] = cols
    return out


def _analytic_sentence(a: dict[str, Any]) -> str:
    lim, first, safe = a["limit"], a["first_fail"], a["last_safe"]
    head = f"The verification's limit is {a['what']}: T = {lim:.4f} s. "
    if first is None:
        top = a["max_lag"]
        where = ("the limit lies beyond the grid" if lim > top else
                 f"lags from the limit up to {top:g} s survive the walk's duration")
        return head + f"No grid lag fails (the largest is {top:g} s): {where}."
    bracket = f"({safe:g}, {first:g}] s" if safe is not None else f"(-, {first:g}] s"
    inside = (safe is None or safe < lim) and lim <= first + 1e-12
    if inside:
        return head + f"The campaign starts to fail in {bracket}, which contains the limit."
    if first < lim:
        if a["diverged_at_first"] == 0:
            why = (f"none of the {a['fell_at_first']} falls at {first:g} s diverged (CP error "
                   f"below {DIVERGENCE_LIMIT:g} m); they had not come to rest within 1 cm at "
                   "the end: near its limit the loop converges slowly (a longer extra_time "
                   "separates slow convergence from divergence)")
        else:
            why = (f"{a['diverged_at_first']} of the {a['fell_at_first']} falls at {first:g} s "
                   "diverged: something the analysis leaves out (the support polygon, the step "
                   "timing, noise, delay) fails first")
        return head + (f"The campaign starts to fail in {bracket}, below the limit by "
                       f"{lim - first:.4f} s or more: {why}.")
    return head + (f"The campaign starts to fail in {bracket}, above the limit: the grid "
                   f"lags between {lim:.4f} s and {first:g} s survive the walk's duration.")


def _rerun(spec: CampaignSpec, values: dict[str, Any], i: int) -> str:
    """How to re-run sample ``i`` alone (from the campaign's folder): a `cpwalk cosim` line
    where the sample's quantities have flags and its system is the one `cosim` runs, and a
    Python line on the campaign's backend (its FMUs are in ``fmus/``, ``fmus/native/``)."""
    names = set(values)
    if spec.backend == "inprocess":
        py = (f"`python -c \"from verification.campaign import load_spec, run_sample; "
              f"print(run_sample(load_spec('spec.toml'), {i}))\"`")
    else:
        folder = "fmus/native" if spec.backend == "native" else "fmus"
        py = (f"`python -c \"from pathlib import Path; from verification.campaign import "
              f"load_spec, run_sample; print(run_sample(load_spec('spec.toml'), {i}, "
              f"Path('{folder}')))\"`")
    if not names <= _COSIM_FLAGS or not spec.support_polygon:  # cosim has the polygon
        return py
    args = [f"--controller {spec.controller}", f"--plant {spec.plant}"]
    if "zmp_lag" in values:
        args.append(f"--zmp-lag {values['zmp_lag']:.17g}")
    if names & {"com_bias_x", "com_bias_y"}:
        args.append(f"--com-bias {values.get('com_bias_x', 0.0):.17g} "
                    f"{values.get('com_bias_y', 0.0):.17g}")  # fmt: skip
    if names & {"push_fx", "push_fy", "push_t0", "push_duration"}:
        from verification.campaign.spec import PUSH_FIELDS

        p = [values.get(n, PUSH_FIELDS[n][0]) for n in PUSH_FIELDS]
        args.append("--push " + " ".join(f"{x:.17g}" for x in p))
    for name, flag in _PERTURBATION_FLAGS.items():
        if name in values:
            v = values[name]
            args.append(f"{flag} {v}" if isinstance(v, int) else f"{flag} {v:.17g}")
    if spec.extra_time:
        args.append(f"--extra-time {spec.extra_time:.17g}")
    return f"`cpwalk cosim {' '.join(args)}` or {py}"


def _figures(spec: CampaignSpec, f: dict[str, Any], fig_dir: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = f["columns"]
    ok = cols["error"] == ""
    out = []
    fig_dir.mkdir(parents=True, exist_ok=True)
    for name, rates in f["grid"].items():
        v = np.array([r[0] for r in rates])
        p = np.array([r[1] / r[2] for r in rates])
        ci = np.array([wilson_interval(r[1], r[2]) for r in rates])
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.errorbar(v, p, yerr=np.maximum([p - ci[:, 0], ci[:, 1] - p], 0.0), fmt="o-",
                    capsize=3)  # fmt: skip
        if name == "zmp_lag" and "analytic" in f:
            ax.axvline(f["analytic"]["limit"], color="r", ls="--", label="analytic limit")
            ax.legend()
        ax.set_xlabel(name)
        ax.set_ylabel("P(fall), 95 % Wilson")
        ax.set_ylim(-0.05, 1.05)
        fig.tight_layout()
        path = fig_dir / f"p_fail_{name.replace('.', '_')}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        out.append(path.name)
    rank = [i.name for i in f["ranking"]]
    if len(rank) >= 2:
        a, b = rank[0], rank[1]
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        fell = cols["fell"][ok]
        ax.scatter(cols[a][ok][~fell], cols[b][ok][~fell], s=12, c="tab:green", label="walked")
        ax.scatter(cols[a][ok][fell], cols[b][ok][fell], s=12, c="tab:red", marker="x",
                   label="fell")  # fmt: skip
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        ax.legend()
        ax.set_title("failure map over the two highest-ranked quantities")
        fig.tight_layout()
        path = fig_dir / "failure_map.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        out.append(path.name)
    return out


def write_report(out: Path, spec: CampaignSpec, table: pa.Table) -> Path:
    """``out/report.md`` and ``out/figures/*.png``; returns the report's path."""
    from verification.campaign.sampling import sample_values

    f = findings(spec, table)
    lo, hi = f["wilson"]
    lines = [f"# Campaign: {spec.controller} on the {spec.plant} ({spec.backend})", "",
             f"{f['n']} samples ({spec.samples} per grid point × {spec.n_grid} grid points), "
             f"seed {spec.seed}; {f['n_error']} samples failed to run (column `error`).", ""]
    if f["n_ok"]:
        lines += [f"**Failure probability**: {f['fell']} of {f['n_ok']} samples fell: "
                  f"{100 * f['p_fail']:.1f} % (95 % Wilson interval {100 * lo:.1f}–"
                  f"{100 * hi:.1f} %).", ""]
    if f["ranking"]:
        measure = f["ranking"][0].measure
        why = ("standardised logistic-regression coefficient of `fell` (log-odds per "
               "standard deviation)" if measure == "logistic coefficient" else
               "correlation of the standardised quantity with log10 `max_cp_error` "
               f"({'every' if f['fell'] == f['n_ok'] else 'no'} sample fell, so a "
               "regression of `fell` is undefined)")  # fmt: skip
        lines += [f"**Influence** ({why}; 95 % intervals):", "",
                  "| rank | quantity | value | 95 % interval |", "|---|---|---|---|"]
        lines += [f"| {r + 1} | `{i.name}` | {i.value:+.3g} | [{i.low:+.3g}, {i.high:+.3g}] |"
                  for r, i in enumerate(f["ranking"])]  # fmt: skip
        top = f["ranking"][0]
        sig = top.low > 0 or top.high < 0
        lines += ["", f"`{top.name}` matters most" + (
            "; its interval excludes zero." if sig else
            ", but its interval includes zero: no quantity is clearly influential."), ""]
    if "analytic" in f:
        lines += ["**Analytic check**: " + _analytic_sentence(f["analytic"]) +
                  ("" if spec.support_polygon is False else
                   " (The walk has the support polygon, which the analysis does not.)"), ""]
    for name, rates in f["grid"].items():
        lines += [f"Failure probability along `{name}`: " + ", ".join(
            f"{v:g}: {k}/{n}" for v, k, n in rates) + ".", ""]
    for fig in _figures(spec, f, out / "figures"):
        lines += [f"![{fig}](figures/{fig})", ""]
    cols = f["columns"]
    lines += ["**Worst samples** (fallen first, then by max CP error; `cpwalk cosim` re-runs "
              "one through the FMUs, the Python line on the campaign's backend):", "",
              "| sample | fell | max CP error [m] | values | re-run |", "|---|---|---|---|---|"]
    index = {int(s): j for j, s in enumerate(cols["sample"])}
    for i in f["worst"]:
        j = index[i]
        values = {n: v for n, v in sample_values(spec, i).items()}
        vt = ", ".join(f"{n} = {v:.6g}" if isinstance(v, float) else f"{n} = {v}"
                       for n, v in values.items())  # fmt: skip
        lines.append(f"| {i} | {bool(cols['fell'][j])} | {cols['max_cp_error'][j]:.4g} | {vt} | "
                     f"{_rerun(spec, values, i)} |")
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
