r"""In-process LIP campaigns in batches: many walks per C call, the outcome measured in the loop.

A campaign keeps five figures of a walk (:class:`verification.metrics.RunOutcome`), not its
time series. :func:`build_campaign_body` wraps the perturbed loop's macro step
(:func:`cpmodel.perturbed.build_cp_perturbed_body`) with accumulators in the fast state,
``acc = [max CP error, non-finite count, first divergence time, final COM error]``, updated
every control period :math:`t_k` by generated code:

* CP error :math:`e_k = \|\xi_k - \xi_{ref,k}\|` (the record's ``cp`` and ``cp_ref``); the
  maximum, the first :math:`t_k` with :math:`\neg(e_k < e_{lim})` (-1 while none), and a count
  of non-finite :math:`e_k`;
* final COM error :math:`\|c_m(t_k) - \Delta x_c - c_{rest}\|` (overwritten: the last one
  stays);

and records one thing per period, the plant's real ZMP at the end of the period,
:math:`p(t_{k+1}^-)`, whose margin to the *planned* support polygon of the phase at
:math:`t_k` (:func:`verification.metrics.phase_polygon_margins`, vectorised over the walk;
the last period, with no next sample, left out) gives the minimum ZMP margin. (The margin in
the loop, :func:`cpmodel.cp_system.build_polygon_margin` on the padded polygon every period,
cost more than the rest of the accumulators and the NumPy pass together.)

These are the definitions of :func:`verification.metrics.run_outcome`, computed a second way
(the accumulators symbolic, in the loop, instead of NumPy on the recorded columns);
``tests/test_campaign.py`` compares both on perturbed walks.
:meth:`~cpmodel.codegen.CompiledEventLoop.batch` runs a chunk of samples in one call, so a
chunk costs its arithmetic plus the plans and the margins (Python, vectorised).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from cpmodel.codegen import CompiledEventLoop, CompilerUnavailableError, have_compiler
from cpmodel.cp_control import ControlMode
from cpmodel.cp_system import (
    WINDOW,
    build_cp_adjust_due,
    build_cp_advance_due,
    build_cp_plan_advance,
)
from cpmodel.gait import GaitPlan
from cpmodel.perturbed import (
    PlantPerturbation,
    build_cp_perturbed_adjust,
    build_cp_perturbed_body,
    perturbed_run,
)
from cpmodel.plant import LipPlantParameters
from cpmodel.simulation import CLOSED_LOOP_RECORD, PushProfile
from verification.metrics import RunOutcome, phase_polygon_margins

__all__ = [
    "ACCUMULATORS",
    "BatchWalk",
    "build_campaign_accumulate",
    "build_campaign_body",
    "campaign_event_loop",
    "run_batch",
]

#: The accumulators at the head of the campaign loop's state, in order.
ACCUMULATORS = ("max_cp_error", "nonfinite", "first_divergence_time", "final_com_error")
_NA = len(ACCUMULATORS)
_REC = {name: (start, size) for name, start, size in CLOSED_LOOP_RECORD}


def _rec(record: ca.MX, name: str) -> ca.MX:
    start, size = _REC[name]
    return record[start : start + size]


@cache
def build_campaign_accumulate() -> ca.Function:
    """``(acc, t, com, cp, cp_ref, com_bias, rest_point, limit) -> (acc_next)``: one period
    of the accumulators (module docstring)."""
    acc, t = ca.SX.sym("acc", _NA), ca.SX.sym("t")
    com, cp, cp_ref = ca.SX.sym("com", 2), ca.SX.sym("cp", 2), ca.SX.sym("cp_ref", 2)
    bias, rest, limit = ca.SX.sym("com_bias", 2), ca.SX.sym("rest_point", 2), ca.SX.sym("limit")
    d = cp - cp_ref
    err = ca.sqrt(d[0] * d[0] + d[1] * d[1])
    bad_err = ca.logic_not(ca.fabs(err) < 1e300)  # NaN or inf
    first = ca.if_else(ca.logic_and(acc[2] < 0.0, ca.logic_not(err < limit)), t, acc[2])
    c = com - bias - rest
    acc_next = ca.vertcat(
        ca.fmax(acc[0], err),
        acc[1] + ca.if_else(bad_err, 1.0, 0.0),
        first,
        ca.sqrt(c[0] * c[0] + c[1] * c[1]),
    )
    return ca.Function(
        "campaign_accumulate", [acc, t, com, cp, cp_ref, bias, rest, limit], [acc_next],
        ["acc", "t", "com", "cp", "cp_ref", "com_bias", "rest_point", "limit"], ["acc_next"],
    )  # fmt: skip


@cache
def build_campaign_body(delay: int = 0) -> ca.Function:
    """The perturbed loop's macro step with the accumulators in front of its state.

    ``(state, t, push_force, noise, com_bias, omega, Ad, Bd, p, rest_point, limit)
    -> (fast_next, record)``; ``state = [acc, plant, fifo, x]``, ``record`` the plant's ZMP
    at the end of the period.

    Parameters
    ----------
    delay : int
        Computation delay in control periods.
    """
    body = build_cp_perturbed_body(delay, WINDOW)
    nb = body.numel_in(0)
    state = ca.MX.sym("state", _NA + nb)
    args = [ca.MX.sym(body.name_in(i), body.sparsity_in(i)) for i in range(1, body.n_in())]
    rest, limit = ca.MX.sym("rest_point", 2), ca.MX.sym("limit")
    fast_next, record = body(state[_NA:], *args)
    zmp_next = ca.vertcat(fast_next[2], fast_next[5])  # column-major 3x2 plant state
    acc_next = build_campaign_accumulate()(
        state[:_NA], args[0], _rec(record, "com"), _rec(record, "cp"), _rec(record, "cp_ref"),
        args[3], rest, limit)  # fmt: skip
    names = ["state"] + [body.name_in(i) for i in range(1, body.n_in())]
    return ca.Function(f"cp_campaign_body_d{delay}", [state, *args, rest, limit],
                       [ca.vertcat(acc_next, fast_next), zmp_next],
                       [*names, "rest_point", "limit"], ["fast_next", "record"])  # fmt: skip


@cache
def _campaign_adjust(delay: int) -> ca.Function:
    """The step adjustment for the campaign state layout (the accumulators skipped)."""
    adjust = build_cp_perturbed_adjust(delay, WINDOW)
    state = ca.MX.sym("state", _NA + adjust.numel_in(0))
    args = [ca.MX.sym(adjust.name_in(i), adjust.sparsity_in(i)) for i in range(1, adjust.n_in())]
    return ca.Function(f"cp_campaign_adjust_d{delay}", [state, *args],
                       [adjust(state[_NA:], *args)],
                       ["state"] + [adjust.name_in(i) for i in range(1, adjust.n_in())],
                       ["x_next"])  # fmt: skip


@cache
def campaign_event_loop(delay: int = 0) -> CompiledEventLoop:
    """The compiled campaign loop for ``delay`` (cached per process).

    Raises
    ------
    CompilerUnavailableError
        Without a C compiler.
    """
    if not have_compiler():
        raise CompilerUnavailableError("the campaign loop needs a C compiler (set $CC)")
    return CompiledEventLoop(build_cp_advance_due(), build_cp_plan_advance(),
                             build_campaign_body(delay), per_sample=(2, 3), p_index=8,
                             lookahead=WINDOW, adjust_due=build_cp_adjust_due(),
                             adjust=_campaign_adjust(delay),
                             adjust_inputs=(3, 4, 5, 8))  # fmt: skip


@dataclass(frozen=True)
class BatchWalk:
    """One walk of a batch (the arguments of :func:`cpmodel.perturbed.simulate_cp_perturbed`).

    Parameters
    ----------
    plan : GaitPlan
    mode : ControlMode
    plant : LipPlantParameters
    perturbation : PlantPerturbation
    push : PushProfile or None
    extra_time : float
        [s] after the plan.
    """

    plan: GaitPlan
    mode: ControlMode
    plant: LipPlantParameters
    perturbation: PlantPerturbation
    push: PushProfile | None
    extra_time: float


def run_batch(walks: list[BatchWalk],
              divergence_limit: float) -> list[tuple[RunOutcome | str, float]]:  # fmt: skip
    """The outcomes of ``walks``, one C call per computation delay among them.

    Parameters
    ----------
    walks : list of BatchWalk
    divergence_limit : float
        CP error [m] from which a walk diverged (as :func:`verification.metrics.run_outcome`).

    Returns
    -------
    list of (outcome, end time)
        Per walk its :class:`~verification.metrics.RunOutcome`, or the error message of a
        walk that produced non-finite values (as
        :func:`~cpmodel.perturbed.simulate_cp_perturbed` raises), and the time of its last
        sample [s].
    """
    out: list[tuple[RunOutcome | str, float]] = [("", 0.0) for _ in walks]
    ends: dict[int, float] = {}
    times: dict[int, np.ndarray] = {}
    groups: dict[int, list[int]] = {}
    for j, w in enumerate(walks):
        groups.setdefault(w.perturbation.control_delay, []).append(j)
    for delay, members in groups.items():
        loop = campaign_event_loop(delay)
        runs = []
        for j in members:
            w = walks[j]
            r = perturbed_run(w.plan, w.mode, plant=w.plant, perturbation=w.perturbation,
                              push=w.push, extra_time=w.extra_time)  # fmt: skip
            ends[j] = float(r.time[-1])
            times[j] = r.time
            acc0 = np.array([0.0, 0.0, -1.0, 0.0])
            runs.append((len(r.time), np.concatenate([acc0, r.state0]),
                         (*r.inputs, w.plan.rest_point, divergence_limit), r.table))  # fmt: skip
        for j, (state, zmp) in zip(members, loop.batch(runs), strict=True):
            acc = state[:_NA]
            margins = phase_polygon_margins(walks[j].plan, times[j][:-1], zmp[:-1])
            if acc[1] > 0 or not (np.all(np.isfinite(state[_NA:]))
                                  and np.all(np.isfinite(margins))):  # fmt: skip
                out[j] = ("SimulationError: the closed loop produced non-finite values", ends[j])
                continue
            first = float(acc[2]) if acc[2] >= 0 else float("nan")
            out[j] = (RunOutcome(max_cp_error=float(acc[0]), first_divergence_time=first,
                                 min_zmp_margin=float(np.min(margins)),
                                 final_com_error=float(acc[3]),
                                 stable=bool(acc[0] < divergence_limit)), ends[j])  # fmt: skip
    return out
