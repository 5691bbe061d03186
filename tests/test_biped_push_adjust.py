"""Online step adjustment on the MuJoCo biped (issue 10, the biped part).

Two independent computations are compared throughout: the controller's plan (its adjusted
footholds and step durations, ``next_foot_x/y``, ``step_duration``) against what the plant
measures (its FT touchdown flags ``contact_left/right``), and the adjusted controller against
the same controller with fixed footholds under the same push. The reachability check compares
the adjuster's default reach box with the whole-body IK (:func:`cpmodel.biped.stance_reach`).
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from cpmodel.gait import GaitPlan, Support, default_gait
from cpmodel.parameters import parameter
from cpmodel.simulation import PushProfile, SimulationResult

pytestmark = [pytest.mark.mujoco]


def test_interface_carries_the_adjusted_step_and_the_contacts() -> None:
    """The one variable table: the CP controller outputs its adjusted step, the biped plant
    its FT touchdown flags."""
    from fmu.interface import variables_of

    cp = {v.name: (v.type, c) for v, c in variables_of("CapturePointController")}
    plant = {v.name: (v.type, c) for v, c in variables_of("BipedPlant")}
    for name in ("next_foot_x", "next_foot_y", "step_duration"):
        assert cp[name] == ("Real", "output"), name
    for name in ("contact_left", "contact_right"):
        assert plant[name] == ("Boolean", "output"), name

#: Undisturbed walk: largest foothold move of the adjuster [m] (the issue's bound).
MAX_UNDISTURBED_SHIFT = 0.010
#: Touchdown seen by the FT sensors after the sole's true height reaches the ground [s] (the
#: simulator's ground truth; a loaded sole rests 0.2-0.3 mm below z = 0): the normal force
#: ramps up at about 6 N/ms and crosses ``contact_force`` = 50 N 7-9 ms later (measured).
TOUCHDOWN_TOLERANCE = 0.010
#: How much earlier than the plan's support switch the swing sole touches down [s]: the
#: planned lift 64 h (s (1 - s))^3 is below 0.35 mm in the last 40 ms of a 0.8 s step, so the
#: sole is on the ground then and takes load (up to about half the weight) before the switch
#: (measured 33-42 ms).
EARLY_TOUCHDOWN = 0.045


def _plan(adjust: str, *, legs: bool = True) -> GaitPlan:
    """The benchmark plan with ``adjust``; ``legs``: with the biped's re-targeting bounds
    (:data:`cpmodel.biped.BIPED_ADJUST_PARAMETERS`)."""
    params = default_gait().params
    if legs:
        from cpmodel.biped import biped_gait

        params = biped_gait(params)
    return GaitPlan.from_parameters(replace(params, step_adjustment=adjust))


@cache
def _walk(controller: str, adjust: str, force: float = 0.0,
          direction: tuple[float, float] = (1.0, 0.0), phase: int = 2,
          torque: bool = False) -> SimulationResult:
    from cpmodel.biped import BipedParameters, simulate_biped

    plan = _plan(adjust)
    push = None
    if force > 0.0:
        ph = plan.phases[phase]
        t0 = ph.t_start + 0.5 * ph.duration - 0.05
        push = PushProfile((force * direction[0], force * direction[1]), t0, 0.1)
    params = BipedParameters.for_plan(plan, torque_control=torque)
    return simulate_biped(plan, controller, push=push, extra_time=1.0,  # type: ignore[arg-type]
                          params=params, record_qpos=False)  # fmt: skip


def test_default_reach_box_is_reachable() -> None:
    """The adjuster's default reach box (``max_step_length``, ``min/max_step_width``) is
    within the biped's legs: whole-body IK at its four corners (the landing configuration,
    both feet down, COM over their midpoint) converges with every joint inside its range."""
    from cpmodel.biped.model import stance_reach

    length = float(parameter("max_step_length").default)
    widths = (float(parameter("min_step_width").default),
              float(parameter("max_step_width").default))  # fmt: skip
    stance = np.array([0.0, -0.10, 0.0])  # the right foot stands, the left one lands
    for dx in (-length, length):
        for dy in widths:
            reach = stance_reach(stance + np.array([dx, dy, 0.0]), stance)
            assert reach.reachable, (dx, dy, reach)


@pytest.mark.slow
@pytest.mark.parametrize("torque", [False, True], ids=["position", "torque"])
@pytest.mark.parametrize("controller", ["cpt", "cps"])
def test_undisturbed_walk_moves_no_foothold(controller: str, torque: bool) -> None:
    """Without a push, adjustment (location + timing) moves no landing by more than 10 mm
    and changes no step duration by more than a control period, and the robot walks; with
    either whole-body layer (``BipedParameters.torque_control``)."""
    run = _walk(controller, "timing", torque=torque)
    plan = run.plan
    assert not run.meta["fallen"]
    c = run.columns
    t = c["time"]
    worst_shift, worst_time = 0.0, 0.0
    for ph in plan.phases:
        if ph.support == Support.DOUBLE:
            continue
        # every period of the step (the last one hands over to the next phase)
        k = (t >= ph.t_start - 1e-9) & (t < ph.t_start + ph.duration - 1e-3 - 1e-9)
        assert np.count_nonzero(k) >= round(ph.duration / 1e-3) - 1
        landing = ph.foot_right_end if ph.support == Support.LEFT else ph.foot_left_end
        shift = np.hypot(c["next_foot_x"][k] - landing[0], c["next_foot_y"][k] - landing[1])
        worst_shift = max(worst_shift, float(np.max(shift)))
        worst_time = max(worst_time, float(np.max(np.abs(c["step_duration"][k] - ph.duration))))
    print(f"{controller}: worst landing shift {worst_shift * 1e3:.3f} mm, step time change "
          f"{worst_time * 1e3:.3f} ms")
    assert worst_shift <= MAX_UNDISTURBED_SHIFT, worst_shift
    assert worst_time <= 1e-3, worst_time


@pytest.mark.slow
def test_contacts_agree_with_the_planned_support() -> None:
    """Undisturbed walk (CPS, adjustment on): the FT touchdown flags agree with the plan's
    support (the swing foot off the ground in the middle of each step, the stance foot on
    it), each landing's contact starts when the true sole reaches the ground (within
    :data:`TOUCHDOWN_TOLERANCE`), and that is at most :data:`EARLY_TOUCHDOWN` before the
    planned support switch, never after it."""
    run = _walk("cps", "timing")
    plan, c = run.plan, run.columns
    t = c["time"]
    side = {Support.LEFT: "left", Support.RIGHT: "right"}
    other = {Support.LEFT: Support.RIGHT, Support.RIGHT: Support.LEFT}
    early, lag = [], []
    for ph in plan.phases:
        if ph.support == Support.DOUBLE:
            continue
        mid = int(np.searchsorted(t, ph.t_start + 0.5 * ph.duration))
        stance, swing = side[Support(ph.support)], side[other[Support(ph.support)]]
        assert c[f"contact_{stance}"][mid] == 1, (ph.index, "stance foot off the ground")
        assert c[f"contact_{swing}"][mid] == 0, (ph.index, "swing foot on the ground")
        # the swing foot's first contact after mid-swing (its touchdown), and the first
        # sample with its true sole on the ground
        on = np.flatnonzero(c[f"contact_{swing}"][mid:] == 1)
        down = np.flatnonzero(c[f"sole_{swing}_z"][mid:] <= 0.0)
        assert on.size and down.size, (ph.index, "no touchdown")
        early.append(ph.t_end - float(t[mid + on[0]]))
        lag.append(float(t[mid + on[0]] - t[mid + down[0]]))
    assert 0.0 <= min(lag) and max(lag) <= TOUCHDOWN_TOLERANCE, lag
    assert 0.0 <= min(early) and max(early) <= EARLY_TOUCHDOWN, early


@pytest.mark.slow
def test_adjustment_raises_the_forward_push_limit() -> None:
    """CPS, 150 N forward for 0.1 s in the middle of step 2: the biped falls with fixed
    footholds (its limit is 131 N) and survives with location + timing adjustment, which
    lands the swing foot further forward and earlier than planned."""
    fixed = _walk("cps", "fixed", 150.0)
    adjusted = _walk("cps", "timing", 150.0)
    assert fixed.meta["fallen"]
    assert not adjusted.meta["fallen"]
    ph = adjusted.plan.phases[2]
    k = int(np.searchsorted(adjusted.columns["time"], ph.t_end - 0.15))  # late in the swing
    assert adjusted.columns["next_foot_x"][k] > ph.foot_left_end[0] + 0.02
    assert adjusted.columns["step_duration"][k] < ph.duration


@pytest.mark.fmu
def test_fmus_output_the_adjusted_step(fmu_dir, native_fmu_dir) -> None:  # type: ignore[no-untyped-def]
    """``next_foot_x/y`` and ``step_duration`` of the pythonfmu and the native controller FMU
    equal those of the in-process controller stepped on the same measured COM (the same
    generated Function through three hosts; 1e-12 for round-off), and the push moves them."""
    from cpmodel.controllers import CapturePointController
    from cpmodel.cp_control import ControlMode
    from cpmodel.plant import LipPlantParameters
    from fmu.cosim import run_cosim

    plan = _plan("timing", legs=False)
    push = PushProfile((300.0, 60.0), plan.phases[2].t_start + 0.3, 0.1)
    names = ("com_x", "com_y", "com_vx", "com_vy", "next_foot_x", "next_foot_y",
             "step_duration")  # fmt: skip
    for where in (fmu_dir, native_fmu_dir):
        res = run_cosim("cps", where, plan=plan, push=push, columns=list(names),
                        plant=LipPlantParameters(com_height=plan.params.com_height))
        c = res.columns
        ctrl = CapturePointController(plan, ControlMode.CPS)
        ref = np.array([np.r_[o.next_foot, o.step_duration] for o in (
            ctrl.step(float(t), np.array([c["com_x"][k], c["com_y"][k]]),
                      np.array([c["com_vx"][k], c["com_vy"][k]]))
            for k, t in enumerate(res.time))])  # fmt: skip
        got = np.column_stack([c["next_foot_x"], c["next_foot_y"], c["step_duration"]])
        assert np.max(np.abs(got - ref)) <= 1e-12, where
        k = int(np.searchsorted(res.time, plan.phases[2].t_end - 0.05))
        assert abs(got[k, 0] - plan.phases[2].foot_left_end[0]) > 0.02  # adjusted
