"""Contact timing (issue 10): the swing foot's measured touchdown closes the step timing.

The rule (``cp_system.build_cp_touchdown_due`` / ``build_cp_touchdown``) is checked against
its specification on single states, the retimed state against eq. (13) (its ideal ZMP takes
the CP from the phase's start CP to its end-of-step CP in the new duration), the closed loop
on the MuJoCo biped against the plant's own touchdown flags (the switch is at the first
period with the landing foot loaded inside the early window), a late touchdown (no contact
at all) against the hold's bound, and the three hosts (in process, pythonfmu, native FMU)
against each other on the biped.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from cpmodel.controllers import CapturePointController
from cpmodel.cp_control import ControlMode
from cpmodel.cp_system import (
    DERIVED_FIELDS,
    RECORD_FIELDS,
    TIME_EPS,
    build_cp_advance_due,
    build_cp_touchdown,
    build_cp_touchdown_due,
    layout,
)
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import (
    GaitParameters,
    GaitPlan,
    Support,
    controller_parameter_values,
    default_gait,
    parameter_vector,
)
from cpmodel.lip import build_cp_solution

LAY = layout()
_R = {n: i for i, n in enumerate(RECORD_FIELDS)}
_D = {n: i for i, n in enumerate(DERIVED_FIELDS)}


def _plan(**overrides: object) -> GaitPlan:
    return GaitPlan.from_parameters(GaitParameters(contact_timing="contact", **overrides))


def _state(plan: GaitPlan, phase: int) -> tuple[np.ndarray, np.ndarray]:
    """The controller state at the start of ``phase`` and the parameter vector."""
    p = parameter_vector(controller_parameter_values(plan.params, mode=ControlMode.CPS))
    return np.asarray(plan.phase_states[phase], dtype=float), p


def _rule(x: np.ndarray, t: float, contact: tuple[int, int], p: np.ndarray) -> tuple[bool, float]:
    due, duration = build_cp_touchdown_due()(x, t, np.array(contact, float), p)
    return bool(float(due) > 0.5), float(duration)


def _record(x: np.ndarray, j: int = 0) -> np.ndarray:
    rec = x[LAY.records]
    return rec[j * len(RECORD_FIELDS) : (j + 1) * len(RECORD_FIELDS)]


def _row(x: np.ndarray, j: int = 0) -> np.ndarray:
    der = x[LAY.derived]
    return der[j * len(DERIVED_FIELDS) : (j + 1) * len(DERIVED_FIELDS)]


# ------------------------------------------------------------------------------ the rule
def test_touchdown_rule_on_single_states() -> None:
    """Phase 1 of the benchmark plan: left support, the right foot swings (T = 0.8 s from
    t0 = 0.8 s); the default window 0.02 s and delay 0.1 s."""
    plan = _plan()
    x, p = _state(plan, 1)
    ph = plan.phases[1]
    assert ph.support == Support.LEFT and ph.duration == pytest.approx(0.8)
    t0, T = ph.t_start, ph.duration
    swing = (0, 1)  # (left, right): the right foot is down
    # mid swing: nothing, whatever the feet read
    for contact in ((0, 0), (1, 0), (0, 1), (1, 1)):
        assert _rule(x, t0 + 0.4, contact, p) == (False, pytest.approx(T))
    # inside the early window: the swing foot's touchdown ends the step now
    due, duration = _rule(x, t0 + T - 0.015, swing, p)
    assert due and duration == pytest.approx(T - 0.015, abs=1e-12)
    # the stance foot's load alone is no touchdown; before the window nothing happens
    assert not _rule(x, t0 + T - 0.015, (1, 0), p)[0]
    assert not _rule(x, t0 + T - 0.03, swing, p)[0]
    # the end without touchdown: held, looking again in the next period (10 TIME_EPS later)
    t_end = t0 + T
    due, duration = _rule(x, t_end, (1, 0), p)
    assert due and duration == (t_end - t0) + 10 * TIME_EPS  # tau + 1e-8, as computed
    # never past the planned duration + contact_max_delay
    t_h = t0 + T + 0.0995
    x_held = np.asarray(build_cp_touchdown()(x, t_h, np.array([1.0, 0.0]), p)).ravel()
    assert _record(x_held)[_R["duration"]] == (t_h - t0) + 10 * TIME_EPS
    x_last = np.asarray(build_cp_touchdown()(x_held, t0 + T + 0.1005, np.array([1.0, 0.0]),
                                             p)).ravel()  # fmt: skip
    assert _record(x_last)[_R["duration"]] == pytest.approx(T + 0.1, abs=1e-15)
    assert not _rule(x_last, t0 + T + 0.1015, (1, 0), p)[0]  # the bound reached: no more hold
    assert float(build_cp_advance_due()(x_last, t0 + T + 0.1015)) > 0.5  # the step ends
    # a held step ends at the touchdown, whenever it comes
    due, duration = _rule(x_held, t0 + T + 0.1, swing, p)
    assert due and duration == pytest.approx(T + 0.1, abs=1e-12)
    # ... but not past the latest end (T_n + delay): a later time is a skipped phase
    for late in (0.1005, 0.5, 4.0):
        assert not _rule(x, t0 + T + late, swing, p)[0], late
        assert not _rule(x_held, t0 + T + late, swing, p)[0], late


def test_touchdown_rule_needs_a_single_support_the_option_and_the_second_half() -> None:
    """Off by default (the paper's timing); nothing in double support; an early window
    longer than half the step acts only in the step's second half (a foot that has just
    lifted may still read loaded)."""
    x, p = _state(GaitPlan.from_parameters(GaitParameters()), 1)
    ph = default_gait().phases[1]
    assert not _rule(x, ph.t_start + ph.duration - 0.01, (0, 1), p)[0]  # contact_timing 0
    plan = _plan()
    x0, p = _state(plan, 0)
    assert plan.phases[0].support == Support.DOUBLE
    assert not _rule(x0, plan.phases[0].duration, (0, 0), p)[0]
    final = plan.n_phases - 1
    xf, p = _state(plan, final)
    assert not _rule(xf, plan.phases[final].t_start + 5.0, (0, 0), p)[0]
    wide = _plan(contact_early_window=1.0)
    x, p = _state(wide, 1)
    t0, T = wide.phases[1].t_start, wide.phases[1].duration
    assert not _rule(x, t0 + 0.3 * T, (1, 1), p)[0]
    assert _rule(x, t0 + 0.6 * T, (1, 1), p) == (True, pytest.approx(0.6 * T, abs=1e-12))


def test_retimed_state_follows_eq_13() -> None:
    """After an early touchdown the phase's ideal ZMP is the constant ZMP that takes the CP
    from the phase's start CP to its end-of-step CP in the new duration (eq. 13, the closed
    form of cpmodel.lip), the later phases start that much earlier, and nothing else of the
    plan moves."""
    plan = _plan()
    x, p = _state(plan, 2)
    t0, T = plan.phases[2].t_start, plan.phases[2].duration
    t = t0 + T - 0.012
    xn = np.asarray(build_cp_touchdown()(x, t, np.array([1.0, 0.0]), p)).ravel()
    assert _record(xn)[_R["duration"]] == pytest.approx(T - 0.012, abs=1e-12)
    row = _row(xn)
    cp_start, eos, zmp = row[1:3], row[3:5], row[5:7]
    reached = np.asarray(build_cp_solution()(cp_start, zmp, plan.omega, T - 0.012)).ravel()
    np.testing.assert_allclose(reached, eos, rtol=0, atol=1e-13)
    for j in range(1, LAY.window):
        assert _row(xn, j)[_D["t_start"]] == pytest.approx(_row(x, j)[_D["t_start"]] - 0.012,
                                                           abs=1e-12)  # fmt: skip
        np.testing.assert_array_equal(_row(xn, j)[1:], _row(x, j)[1:])  # CPs, ideal ZMPs
        np.testing.assert_array_equal(_record(xn, j), _record(x, j))
    np.testing.assert_array_equal(_row(xn)[:5], _row(x)[:5])  # start, start CP, eos
    rec_n, rec_o = _record(xn).copy(), _record(x).copy()
    rec_n[_R["duration"]] = rec_o[_R["duration"]]
    np.testing.assert_array_equal(rec_n, rec_o)
    for part in (slice(0, LAY.records.start), LAY.vertices, LAY.adjust, LAY.edges):
        np.testing.assert_array_equal(xn[part], x[part])  # phase, feet, polygon, adjust, edges
    assert float(build_cp_advance_due()(xn, t)) > 0.5  # the plan advances in this period


@pytest.mark.parametrize(("name", "value"), [("contact_early_window", -0.01),
                                             ("contact_early_window", float("nan")),
                                             ("contact_max_delay", 1.5),
                                             ("contact_timing", "sometimes")])  # fmt: skip
def test_bad_contact_parameters_are_refused(name: str, value: object) -> None:
    with pytest.raises(InvalidParameterError, match=f"^`{name}` must be"):
        GaitParameters(**{name: value})  # type: ignore[arg-type]


# ------------------------------------------------------------------------------ late touchdown
def test_no_touchdown_holds_every_step_by_the_delay() -> None:
    """A plant without touchdown (the LIP, contact inputs unconnected = no contact): every
    step is held by contact_max_delay, so phase k > 1 starts (k - 1) * delay late, and the
    held swing foot stays at its landing."""
    plan = _plan(contact_max_delay=0.05)
    ctrl = CapturePointController(plan, ControlMode.CPS)
    ts = 0.001
    switches, feet = [], {}
    last = 0
    for k in range(round(7.5 / ts)):
        t = k * ts
        o = ctrl.step(t, np.zeros(2), np.zeros(2), (False, False))
        if o.step_index != last:
            switches.append((o.step_index, t))
            last = o.step_index
        feet[k] = (o.step_index, o.foot_right.copy(), o.foot_left.copy())
    starts = {i: t for i, t in switches}
    for ph in plan.phases[1:]:
        delay = 0.05 * max(ph.index - 1, 0)
        assert starts[ph.index] == pytest.approx(ph.t_start + delay, abs=ts + 1e-9), ph.index
    # in the held part of step 1 (right foot swinging) the right foot is at its landing
    ph1 = plan.phases[1]
    k = round((ph1.t_end + 0.03) / ts)
    assert feet[k][0] == 1
    np.testing.assert_allclose(feet[k][1][:2], ph1.foot_right_end, rtol=0, atol=1e-12)
    assert abs(feet[k][1][2]) < 1e-9


def test_a_touchdown_inside_the_window_ends_the_step_at_that_period() -> None:
    """Synthetic touchdown flags: the swing foot reports down at a period inside the early
    window (the window 0.05 s; touchdown 0.031 s before the planned end): the next phase
    starts at that very period, and every later phase that much earlier."""
    plan = _plan(contact_early_window=0.05)
    ctrl = CapturePointController(plan, ControlMode.CPS)
    ts, early = 0.001, 0.031
    ph1 = plan.phases[1]  # left support: the right foot lands
    touch = round((ph1.t_end - early) / ts)
    first = {}
    for k in range(round(2.5 / ts)):
        t = k * ts
        right_down = k >= touch or t < ph1.t_start + 0.1  # down before the lift, then at touch
        o = ctrl.step(t, np.zeros(2), np.zeros(2), (True, right_down))
        first.setdefault(o.step_index, k)
    assert first[2] == touch
    # phase 2 (right support: the left foot swings, the left flag is always on): it ends as
    # soon as its early window opens, early seconds ahead of its plan as well
    ph2 = plan.phases[2]
    assert first[3] == round((ph2.t_end - early - 0.05) / ts)


def test_a_refused_step_with_contact_timing_changes_nothing() -> None:
    """A call past the next phase (a skipped phase) raises and keeps the state, also with
    the swing foot down (the touchdown rule does not stretch the step to it)."""
    from cpmodel.errors import SimulationError

    plan = _plan()
    ctrl = CapturePointController(plan, ControlMode.CPS)
    for k in range(0, 1001):
        ctrl.step(k * 0.001, np.zeros(2), np.zeros(2), (True, True))
    assert int(ctrl.state[0]) == 1
    before = ctrl.get_state()
    with pytest.raises(SimulationError, match="past the end of phase"):
        ctrl.step(plan.phases[3].t_start + 0.05, np.zeros(2), np.zeros(2), (True, True))
    np.testing.assert_array_equal(ctrl.get_state(), before)


@pytest.mark.fmu
def test_fmus_refuse_a_skipped_phase_with_contact_timing(fmu_dir: Path,
                                                        native_fmu_dir: Path) -> None:
    """The pythonfmu and the native CapturePointController with contact_timing = 1 and both
    feet down: a step whose time lies past the next phase is refused with fmi2Error and a
    logged message naming the phase (the touchdown rule does not stretch the step to it)."""
    from tests.test_native_fmu import Slave

    plan = _plan()
    t_skip = plan.phases[3].t_start + 0.05
    for folder in (fmu_dir, native_fmu_dir):
        slave = Slave(folder / "CapturePointController.fmu")
        try:
            slave.init({"contact_left": True, "contact_right": True}, contact_timing=1, mode=1)
            slave.fmu.doStep(0.0, 1.0)  # t = 0 (double support); the next at 1.0 (phase 1)
            slave.fmu.doStep(1.0, t_skip - 1.0)
            assert slave.get("step_index") == [1.0], folder
            with pytest.raises(Exception, match=r"status 3 \(error\)"):
                slave.fmu.doStep(t_skip, 0.001)
            assert any("past the end of phase" in m for m in slave.errors()), slave.errors()
        finally:
            slave.free()


# ------------------------------------------------------------------------------ the biped
@pytest.mark.mujoco
@pytest.mark.parametrize("controller", ["cpt", "cps"])
def test_biped_steps_end_at_the_measured_touchdown(controller: str) -> None:
    """In process on the MuJoCo biped: each support switch comes at the first period inside
    the early window whose plant output says the landing foot is loaded, before the plan's
    end; the walk ends at rest and the footholds are the plan's. On this robot the FT
    touchdown comes before the window (0.02 s) opens (the sole is loaded 13-30 ms earlier),
    so each step ends as the window opens; a touchdown inside the window is
    test_a_touchdown_inside_the_window_ends_the_step_at_that_period."""
    from cpmodel.biped import BipedParameters, simulate_biped

    plan = _plan()
    res = simulate_biped(plan, controller, params=BipedParameters.for_plan(plan),
                         extra_time=1.0, record_qpos=False)  # fmt: skip
    assert not res.meta["fallen"]
    c = res.columns
    t, idx = c["time"], np.asarray(c["step_index"])
    w = plan.params.contact_early_window
    shift = 0.0  # how much earlier than planned the steps so far ended
    for ph in plan.phases[1:-1]:
        k_end = int(np.flatnonzero(idx > ph.index)[0])  # first row of the next phase
        landing = "contact_right" if ph.support == Support.LEFT else "contact_left"
        end_planned = ph.t_end - shift
        loaded = np.asarray(c[landing])[: k_end + 1].astype(bool)
        window = t[: k_end + 1] >= end_planned - w - TIME_EPS
        first = int(np.flatnonzero(loaded & window)[0])
        assert k_end == first, (ph.index, t[k_end], t[first])
        assert t[k_end] < end_planned - 0.005  # ended by the touchdown, not by the plan
        shift = ph.t_end - t[k_end]
    final = plan.phases[-1]
    for side, end in (("left", final.foot_left_end), ("right", final.foot_right_end)):
        got = np.array([c[f"foot_{side}_x"][-1], c[f"foot_{side}_y"][-1]])
        np.testing.assert_allclose(got, end, rtol=0, atol=1e-12, err_msg=side)
    assert abs(c["com_vx"][-1]) < 2e-3 and abs(c["com_vy"][-1]) < 2e-3


@pytest.mark.mujoco
@pytest.mark.fmu
@pytest.mark.slow
def test_fmus_close_the_step_timing_like_the_inprocess_controller(
    fmu_dir: Path, native_fmu_dir: Path, tmp_path: Path
) -> None:
    """The pythonfmu and the native CapturePointController (contact_timing = 1, inputs
    connected by name from the BipedPlant FMU) give the in-process controller's commands
    when stepped on the same measured COM state and touchdown flags (1e-12 m: the same
    generated Functions through three hosts), and their steps end before the plan's."""
    from cpmodel.biped import BipedParameters
    from fmu.cosim import run_cosim

    plan = _plan()
    bp = BipedParameters.for_plan(plan)
    mixed = tmp_path / "native"
    mixed.mkdir()
    shutil.copy(native_fmu_dir / "CapturePointController.fmu", mixed)
    shutil.copy(fmu_dir / "BipedPlant.fmu", mixed)
    names = ["com_x", "com_y", "com_vx", "com_vy", "contact_left", "contact_right",
             "zmp_cmd_x", "zmp_cmd_y", "support", "step_index", "foot_left_x", "foot_right_x"]
    for where in (fmu_dir, mixed):
        res = run_cosim("cps", where, plan=plan, plant=bp, plant_name="biped", columns=names)
        c = res.columns
        assert not res.meta["fallen"]
        ctrl = CapturePointController(plan, ControlMode.CPS)
        ref, idx = [], []
        for k, t in enumerate(res.time):
            o = ctrl.step(float(t), np.array([c["com_x"][k], c["com_y"][k]]),
                          np.array([c["com_vx"][k], c["com_vy"][k]]),
                          (bool(c["contact_left"][k]), bool(c["contact_right"][k])))
            ref.append(np.r_[o.zmp_cmd, o.foot_left[0], o.foot_right[0]])
            idx.append(o.step_index)
        got = np.column_stack([c["zmp_cmd_x"], c["zmp_cmd_y"], c["foot_left_x"],
                               c["foot_right_x"]])  # fmt: skip
        assert np.max(np.abs(got - np.array(ref))) <= 1e-12, where
        np.testing.assert_array_equal(np.asarray(c["step_index"]), idx)
        starts = [float(res.time[np.flatnonzero(np.asarray(idx) == ph.index)[0]])
                  for ph in plan.phases[2:-1]]  # fmt: skip
        assert all(s < ph.t_start - 0.005 for s, ph in zip(starts, plan.phases[2:-1],
                                                            strict=True))  # fmt: skip


def test_preview_and_lip_interfaces_are_unchanged() -> None:
    """Only the CP controller takes the touchdown: the preview controller has no contact
    inputs and no contact parameters; the LIP plant no contact outputs."""
    from fmu.interface import variables_of

    for model in ("PreviewController", "LipPlant"):
        names = {v.name for v, _ in variables_of(model)}
        assert not {n for n in names if n.startswith("contact_")}, model
    cp = {v.name: c for v, c in variables_of("CapturePointController")}
    assert cp["contact_left"] == cp["contact_right"] == "input"
    assert cp["contact_timing"] == "parameter"


def test_lip_loops_refuse_contact_timing() -> None:
    """The in-process LIP closed loops refuse a plan with contact timing (the LIP has no
    touchdown outputs: every step would be held), naming the parameter."""
    from cpmodel.perturbed import simulate_cp_perturbed
    from cpmodel.simulation import simulate_cp, simulate_stepwise

    plan = _plan()
    for run in (simulate_cp, simulate_stepwise, simulate_cp_perturbed):
        with pytest.raises(InvalidParameterError,
                           match=r"^`contact_timing` must be 'plan' on the LIP, got 'contact'"):
            run(plan, ControlMode.CPS)
