"""Online step adjustment (issue 10) on the LIP: the QP, its use in the controller system.

* The explicit active-set solution of :func:`cpmodel.step_adjust.build_step_adjuster` equals
  CasADi's QP solver ``qrqp`` on random problems (measured 4.4e-16 m, 2.8e-16 s).
* Undisturbed, adjustment moves nothing (the issue allows 1 mm on the LIP; measured: 0, the
  walk is bit-identical to fixed footholds).
* Pushes that fixed footholds cannot recover are recovered by stepping; the adjusted
  footholds stay in the reachable box of the stance foot's frame.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from cpmodel import footsteps as F
from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError, InvalidPlanError
from cpmodel.gait import GaitParameters, GaitPlan
from cpmodel.simulation import PushProfile, simulate_cp, simulate_stepwise
from cpmodel.step_adjust import build_step_adjuster

SIGNALS = ("com_x", "com_y", "zmp_cmd_x", "zmp_cmd_y", "foot_left_x", "foot_left_y",
           "foot_right_x", "foot_right_y", "cp_des_x", "cp_des_y", "support")  # fmt: skip


def _qrqp_reference(stance, left, u_n, eos, p0, xi, tau, tn, w, timing, lim, wts, lock):
    """The adjuster's QP (module docstring of cpmodel.step_adjust) solved by qrqp, in the
    stance frame, with the deadband 0."""
    c, s = math.cos(stance[2]), math.sin(stance[2])
    sign = 1.0 if left else -1.0

    def to(v):
        return np.array([c * v[0] + s * v[1], sign * (-s * v[0] + c * v[1])])

    vn, bn = to(u_n - stance[:2]), eos - u_n
    e0, e1 = to(p0 - bn - stance[:2]), to(math.exp(w * (tn - tau)) * (xi - p0))
    x = ca.SX.sym("x", 3)
    v, sg = x[:2], x[2]
    cost = (wts[0] * ca.sumsqr(v - vn) + wts[1] * ca.sumsqr(e0 + sg * e1 - v)
            + wts[2] * (sg - 1) ** 2)  # fmt: skip
    t_lo = max(lim[3], tau + lock)
    t_hi = max(lim[4], t_lo)
    s_lo, s_hi = (math.exp(w * (t_lo - tn)), math.exp(w * (t_hi - tn))) if timing else (1, 1)
    solver = ca.qpsol("s", "qrqp", {"x": x, "f": cost},
                      {"print_iter": False, "print_header": False})  # fmt: skip
    r = solver(x0=[0.0, lim[1], 1.0], lbx=[-lim[0], lim[1], s_lo], ubx=[lim[0], lim[2], s_hi])
    xs = np.array(r["x"]).ravel()
    fwd, lat = xs[0], sign * xs[1]
    return (stance[:2] + np.array([c * fwd - s * lat, s * fwd + c * lat]),
            tn + math.log(xs[2]) / w)  # fmt: skip


@pytest.mark.parametrize("timing", [0, 1])
def test_explicit_solution_equals_qrqp(timing: int) -> None:
    f = build_step_adjuster()
    rng = np.random.default_rng(7)
    lim, w, tn, lock = [0.4, 0.14, 0.4, 0.4, 1.2], 3.5, 0.8, 0.1
    worst_u = worst_t = 0.0
    for _ in range(150):
        stance = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-1, 1)]
        left = bool(rng.integers(0, 2))
        c, s = math.cos(stance[2]), math.sin(stance[2])
        rot = np.array([[c, -s], [s, c]])
        sign = 1.0 if left else -1.0
        u_n = stance[:2] + rot @ [0.1, sign * 0.2]
        eos = u_n + rot @ [0.01, -sign * 0.01]
        p0 = stance[:2] + rot @ [0.02, 0.0]
        tau = rng.uniform(0.0, 0.6)
        xi = p0 + math.exp(-w * (tn - tau)) * (eos - p0) + rng.normal(0.0, 0.1, 2)
        wts = [1.0, 5.0, rng.uniform(0.1, 10.0)]
        land, dur, _ = f(stance, float(left), u_n, eos, p0, xi, tau, tn, w, timing, lim, wts,
                         0.0, lock)  # fmt: skip
        ref_u, ref_t = _qrqp_reference(stance, left, u_n, eos, p0, xi, tau, tn, w, timing, lim,
                                       wts, lock)  # fmt: skip
        worst_u = max(worst_u, float(np.max(np.abs(np.array(land).ravel() - ref_u))))
        worst_t = max(worst_t, abs(float(dur) - ref_t))
    # qrqp converges to its tolerance; both are exact solutions (measured 4.4e-16 / 2.8e-16)
    assert worst_u < 1e-9 and worst_t < 1e-9


def _walk(adjust: str, mode: ControlMode, plan_fn=None, push: PushProfile | None = None,
          **kw):  # type: ignore[no-untyped-def]
    params = GaitParameters(step_adjustment=adjust, **kw)  # type: ignore[arg-type]
    plan = (GaitPlan.from_parameters(params) if plan_fn is None
            else GaitPlan.from_footsteps(plan_fn(), params))  # fmt: skip
    return plan, simulate_cp(plan, mode, push=push, extra_time=2.0)


def _at_rest(res) -> bool:  # type: ignore[no-untyped-def]
    """At rest over the final feet (what the issue's master checks): CP within 1 cm of
    their midpoint, |v| < 0.01 m/s."""
    c = res.columns
    mid = 0.5 * np.array([c["foot_left_x"][-1] + c["foot_right_x"][-1],
                          c["foot_left_y"][-1] + c["foot_right_y"][-1]])  # fmt: skip
    return bool(math.hypot(c["cp_x"][-1] - mid[0], c["cp_y"][-1] - mid[1]) < 0.01
                and math.hypot(c["com_vx"][-1], c["com_vy"][-1]) < 0.01)  # fmt: skip


@pytest.mark.parametrize("adjust", ["location", "timing"])
@pytest.mark.parametrize("mode", [ControlMode.CPT, ControlMode.CPS])
@pytest.mark.parametrize("plan_fn", [None, lambda: F.arc(0.8, 5)], ids=["straight", "arc"])
def test_undisturbed_walk_moves_nothing(adjust: str, mode: ControlMode, plan_fn) -> None:  # type: ignore[no-untyped-def]
    _, fixed = _walk("fixed", mode, plan_fn)
    _, adj = _walk(adjust, mode, plan_fn)
    for k in SIGNALS:  # the issue allows 1 mm; the adjuster's deadband leaves it exact
        assert np.max(np.abs(adj.columns[k] - fixed.columns[k])) <= 1e-3, k
        assert np.array_equal(adj.columns[k], fixed.columns[k]), k


@pytest.mark.parametrize("mode", [ControlMode.CPT, ControlMode.CPS])
@pytest.mark.parametrize("force", [(300.0, 0.0), (0.0, 150.0), (-300.0, 0.0)],
                         ids=["forward", "outward", "backward"])  # fmt: skip
def test_adjustment_recovers_what_fixed_footholds_cannot(mode: ControlMode, force) -> None:  # type: ignore[no-untyped-def]
    """0.1 s pushes mid single support of the second step (the left foot stands: +y is
    outward). Fixed footholds (measured limits about 150-210 N forward, 100-120 N outward,
    190-200 N backward) fall short; stepping recovers and ends at rest."""
    plan = GaitPlan.from_parameters(GaitParameters())
    push = PushProfile(force, plan.phases[2].t_start + 0.35, 0.1)
    _, fixed = _walk("fixed", mode, push=push)
    assert not _at_rest(fixed)
    for adjust in ("location", "timing"):
        _, res = _walk(adjust, mode, push=push)
        assert _at_rest(res), adjust


def test_adjusted_footholds_stay_reachable() -> None:
    """A large forward push: the landing foot saturates at max_step_length in the stance
    frame and never crosses to the other side (min_step_width)."""
    plan = GaitPlan.from_parameters(GaitParameters(step_adjustment="location"))
    push = PushProfile((600.0, 0.0), plan.phases[2].t_start + 0.35, 0.1)
    c = simulate_cp(plan, ControlMode.CPS, push=push, extra_time=2.0).columns
    p = plan.params
    support = c["support"]
    for k in np.flatnonzero(support > 0)[::25]:
        stance = ("left", "right")[support[k] - 1]
        swing = ("right", "left")[support[k] - 1]
        d = np.array([c[f"foot_{swing}_x"][k] - c[f"foot_{stance}_x"][k],
                      c[f"foot_{swing}_y"][k] - c[f"foot_{stance}_y"][k]])  # fmt: skip
        # straight plan: the stance frame is the world frame (yaw 0); 1e-12 m round-off
        assert abs(d[0]) <= p.max_step_length + 1e-12
        lateral = d[1] if swing == "left" else -d[1]
        in_flight = c[f"foot_{swing}_z"][k] > 0.0
        if not in_flight:  # landed or lifting off: inside the box
            assert p.min_step_width - 1e-12 <= lateral <= p.max_step_width + 1e-12


def test_stepwise_equals_compiled_with_adjustment() -> None:
    params = GaitParameters(step_adjustment="timing")
    plan = GaitPlan.from_parameters(params)
    push = PushProfile((250.0, 80.0), plan.phases[2].t_start + 0.3, 0.1)
    a = simulate_cp(plan, ControlMode.CPS, push=push).columns
    b = simulate_stepwise(plan, ControlMode.CPS, push=push).columns
    c = simulate_cp(plan, ControlMode.CPS, push=push, evaluator="vm").columns
    for k in SIGNALS:
        assert np.max(np.abs(a[k] - b[k])) <= 1e-12, k
        assert np.array_equal(a[k], c[k]), k


@pytest.mark.parametrize(
    ("kw", "name"),
    [({"max_step_length": 0.0}, "max_step_length"),
     ({"min_step_width": 0.3, "max_step_width": 0.2}, "max_step_width"),
     ({"min_step_time": 1.0, "max_step_time": 0.9}, "max_step_time"),
     ({"adjust_weight_step": float("nan")}, "adjust_weight_step"),
     ({"step_adjustment": "sometimes"}, "step_adjustment")],
)  # fmt: skip
def test_unreasonable_limits_are_refused(kw: dict, name: str) -> None:
    with pytest.raises((InvalidParameterError, InvalidPlanError), match=f"`{name}`"):
        GaitParameters(**kw)


@pytest.mark.fmu
@pytest.mark.parametrize("controller", ["cpt", "cps"])
def test_fmus_equal_in_process_with_adjustment(controller: str, fmu_dir, native_fmu_dir) -> None:  # type: ignore[no-untyped-def]
    """A push recovered by stepping (and timing): the pythonfmu and the native FMU walk the
    same adjusted footholds as the in-process controller (the same generated code; 1e-12 m
    for round-off, measured 0)."""
    from cpmodel.plant import LipPlantParameters
    from fmu.cosim import run_cosim

    plan = GaitPlan.from_parameters(GaitParameters(step_adjustment="timing"))
    push = PushProfile((300.0, 60.0), plan.phases[2].t_start + 0.3, 0.1)
    mode = ControlMode.CPT if controller == "cpt" else ControlMode.CPS
    ref = simulate_cp(plan, mode, push=push).columns
    assert np.max(np.abs(ref["foot_right_x"] - simulate_cp(plan, mode).columns[
        "foot_right_x"])) > 0.05  # the push does move footholds  # fmt: skip
    for where in (fmu_dir, native_fmu_dir):
        res = run_cosim(controller, where, plan=plan, push=push,
                        plant=LipPlantParameters(com_height=plan.params.com_height))
        for k in SIGNALS:
            assert np.max(np.abs(res.columns[k] - ref[k])) <= 1e-12, (where, k)
