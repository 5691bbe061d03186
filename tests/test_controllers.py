r"""Tests of :mod:`cpmodel.controllers`: the composed controller step and the step-wise controller.

* ``cp_controller_step`` (one CasADi Function) against the composition of the public numeric
  functions it is built from: :func:`~cpmodel.lip.capture_point` (7),
  :func:`~cpmodel.cp_control.cp_control_law` (12) and
  :func:`~cpmodel.projection.project_zmp` (Sec. III-D), on random inputs covering all three
  projection cases of Fig. 9;
* :class:`CapturePointController` (the system ``cp_controller`` of :mod:`cpmodel.cp_system`
  through a buffer) against the independent NumPy plan of ``tests/reference_gait.py`` for
  CPT/CPS, both CPT reference options and plans of other shapes, on a 1 ms grid; the plan
  look-ahead's truncation error against the full recursion; state save/restore.
"""

from __future__ import annotations

import numpy as np
import pytest
import reference_gait

from cpmodel.controllers import CapturePointController, build_cp_controller_step
from cpmodel.cp_control import ControlMode, CptReference, cp_control_law
from cpmodel.cp_system import WINDOW
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import GaitPlan, default_gait
from cpmodel.lip import capture_point
from cpmodel.polygon import MAX_VERTICES, convex_hull, pad_polygon, rectangle
from cpmodel.projection import ProjectionCase, project_zmp


@pytest.fixture(scope="module")
def plan() -> GaitPlan:
    return default_gait()


def _random_polygon(rng: np.random.Generator) -> np.ndarray:
    """A foot rectangle or the hull of two feet (4-8 vertices), near the origin [m]."""
    c1 = rng.uniform(-0.1, 0.1, 2)
    length, width = rng.uniform(0.1, 0.3), rng.uniform(0.06, 0.15)
    if rng.uniform() < 0.4:
        return rectangle(c1, length, width, yaw=float(rng.uniform(-0.5, 0.5)))
    c2 = c1 + np.array([rng.uniform(-0.2, 0.2), rng.uniform(0.15, 0.25)])
    pts = np.vstack([rectangle(c1, length, width, float(rng.uniform(-0.3, 0.3))),
                     rectangle(c2, length, width, float(rng.uniform(-0.3, 0.3)))])  # fmt: skip
    return convex_hull(pts)


def test_controller_step_equals_composition(rng: np.random.Generator) -> None:
    f = build_cp_controller_step()
    assert f.name() == "cp_controller_step"
    assert f.name_in() == [
        "com", "com_vel", "cp_desired", "dT", "omega", "vertices", "n_vertices",
    ]  # fmt: skip
    assert f.name_out() == ["cp", "zmp_desired", "zmp_cmd", "projection_case"]
    cases = set()
    for _ in range(300):
        com, vel = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.6, 0.6, 2)
        cp_des = rng.uniform(-0.3, 0.3, 2)
        dT, w = float(rng.uniform(0.02, 0.8)), float(rng.uniform(2.5, 5.0))
        poly = _random_polygon(rng)
        verts, nv = pad_polygon(poly)
        out = f(com=com, com_vel=vel, cp_desired=cp_des, dT=dT, omega=w,
                vertices=verts.T, n_vertices=nv)  # fmt: skip
        cp = capture_point(com, vel, w)
        p_d = cp_control_law(cp, cp_des, w, dT)
        p_p, case = project_zmp(p_d, cp, cp_des, poly)
        cases.add(case)
        # same expressions evaluated in one graph vs. three: round-off of |p_d| <= ~30 m
        np.testing.assert_allclose(np.asarray(out["cp"]).ravel(), cp, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.asarray(out["zmp_desired"]).ravel(), p_d, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.asarray(out["zmp_cmd"]).ravel(), p_p, rtol=0, atol=1e-12)
        assert round(float(out["projection_case"])) == case
    assert cases == set(ProjectionCase)  # the draws exercise all three cases of Fig. 9


OPTIONS = [
    pytest.param(ControlMode.CPT, CptReference.NEXT_PHASE, {}, id="CPT-next"),
    pytest.param(ControlMode.CPT, CptReference.EXTRAPOLATE, {}, id="CPT-extrapolate"),
    pytest.param(ControlMode.CPS, CptReference.NEXT_PHASE, {}, id="CPS"),
    pytest.param(ControlMode.CPS, CptReference.EXTRAPOLATE, {}, id="CPS-ignores-cpt-ref"),
    pytest.param(ControlMode.CPT, CptReference.NEXT_PHASE, {"dT": 0.12}, id="CPT-dT-override"),
    pytest.param(ControlMode.CPT, CptReference.NEXT_PHASE, {"dT": 1.7}, id="CPT-dT-2-phases"),
    pytest.param(ControlMode.CPS, CptReference.NEXT_PHASE, {"dT_min": 0.1}, id="CPS-dTmin"),
    pytest.param(1, 1, {}, id="int-options"),
]

#: Plans of other shapes than the benchmark (first swing, end-of-step method, offsets, steps).
PLANS = [
    pytest.param({}, id="benchmark"),
    pytest.param({"first_swing": "left"}, id="left-first"),
    pytest.param({"eos_method": "recursion", "zmp_anchor_offset": (0.02, 0.01)}, id="recursion"),
    pytest.param({"cp_offset": (0.03, -0.005)}, id="cp-offset"),
    pytest.param({"n_steps": 1}, id="1-step"),
    pytest.param({"n_steps": 12, "step_length": 0.15, "step_width": 0.24}, id="12-steps"),
    pytest.param({"n_steps": 4, "step_length": -0.08, "step_time": 0.6,
                  "initial_ds_time": 0.5, "final_ds_time": 1.0}, id="backward-fast"),
]  # fmt: skip


CASES = [
    *(pytest.param({}, *o.values, id=f"benchmark-{o.id}") for o in OPTIONS),
    *(pytest.param(pk.values[0], *o.values, id=f"{pk.id}-{o.id}") for pk in PLANS[1:]
      for o in OPTIONS[:3]),
]  # fmt: skip


@pytest.mark.parametrize(("plan_kwargs", "mode", "cpt_reference", "overrides"), CASES)
def test_step_targets_equal_the_reference_plan(
    plan_kwargs: dict, mode: int, cpt_reference: int, overrides: dict
) -> None:
    """cp_controller's targets, reference, phase and feet = the NumPy reference plan."""
    plan = default_gait(**plan_kwargs)
    ref = reference_gait.reference_plan(plan.params)
    ctrl = CapturePointController(plan, mode, cpt_reference=cpt_reference, **overrides)
    dT = overrides.get("dT", plan.params.dT)
    dT_min = overrides.get("dT_min", plan.params.dT_min)
    t = plan.time_grid(0.001, extra_time=0.3)
    zero = np.zeros(2)
    worst = {"cp_des": 0.0, "dT": 0.0, "cp_ref": 0.0, "feet": 0.0}
    for tt in t:
        out = ctrl.step(float(tt), zero, zero)
        cp_des, d, cp_ref, k = reference_gait.targets(ref, float(tt), int(mode),
                                                      int(cpt_reference), dT, dT_min)
        fl, fr = reference_gait.feet(ref, float(tt))
        assert out.step_index == k
        assert out.support == ref.support[k]
        assert out.walking_done == (k == ref.n - 1)
        worst["cp_des"] = max(worst["cp_des"], float(np.max(np.abs(out.cp_des - cp_des))))
        worst["dT"] = max(worst["dT"], abs(out.dT_now - d))
        worst["cp_ref"] = max(worst["cp_ref"], float(np.max(np.abs(out.cp_ref - cp_ref))))
        worst["feet"] = max(worst["feet"], float(np.max(np.abs(np.r_[out.foot_left - fl,
                                                                     out.foot_right - fr]))))
    # round-off relative to the size of the walk: measured <= 3.6e-15 m on the CP and
    # 1.1e-15 m on the feet for the 12-step plan (1.8 m long), 0-2e-16 m on the benchmark
    # (the same IEEE operations, but eq. 13 through CasADi's exp and the quintic in another
    # form); the plans here fit the look-ahead window or use offsets: no truncation
    scale = max(1.0, float(np.max(np.abs(ref.feet_end))))
    assert worst["cp_des"] <= 4e-15 * scale, worst
    assert worst["dT"] <= 1e-15, worst
    assert worst["cp_ref"] <= 4e-15 * scale, worst
    assert worst["feet"] <= 1e-15 * scale, worst


def test_look_ahead_truncation_of_the_recursion() -> None:
    """A recursion plan longer than the window: xi_eos from the bounded look-ahead vs. the
    full recursion (the error the module docstring states, exp(-omega t_step (W - 1)))."""
    plan = default_gait(n_steps=14, eos_method="recursion", zmp_anchor_offset=(0.02, 0.0))
    ref = reference_gait.reference_plan(plan.params)
    err = np.max(np.abs(plan.cp_eos - ref.eos))
    bound = np.exp(-plan.omega * plan.params.step_time * (WINDOW - 1))
    span = np.max(np.abs(ref.eos - ref.zmp))  # size of the CP excursions [m]
    # measured 3.2e-10 m (12 steps); the estimate bound * span is ~1e-9 m
    assert 1e-13 < err <= bound * span, (err, bound * span)
    # plans that fit the window are exact
    short = default_gait(n_steps=WINDOW - 2, eos_method="recursion")
    ref_short = reference_gait.reference_plan(short.params)
    np.testing.assert_allclose(short.cp_eos, ref_short.eos, rtol=0, atol=1e-16)


def test_plan_phases_equal_the_reference_plan() -> None:
    for kwargs in ({}, {"first_swing": "left", "n_steps": 3}, {"n_steps": 0},
                   {"eos_method": "recursion"}):  # fmt: skip
        plan = default_gait(**kwargs)
        ref = reference_gait.reference_plan(plan.params)
        assert plan.n_phases == ref.n
        for k, ph in enumerate(plan.phases):
            assert ph.support == ref.support[k]
            assert ph.t_start == ref.t_start[k] and ph.duration == ref.duration[k]
            np.testing.assert_allclose(ph.cp_start, ref.cp0[k], rtol=0, atol=1e-16)
            np.testing.assert_allclose(ph.cp_end, ref.eos[k], rtol=0, atol=1e-16)
            # eq. (12) as expm1 in CasADi vs. exp here: ~1e-16 m
            np.testing.assert_allclose(ph.zmp, ref.zmp[k], rtol=0, atol=1e-15)
            np.testing.assert_array_equal(ph.polygon, ref.polygons[k])
            np.testing.assert_array_equal(ph.foot_left_start, ref.feet_start[k, 0])
            np.testing.assert_array_equal(ph.foot_right_end, ref.feet_end[k, 1])


def test_state_save_restore_and_reset(plan: GaitPlan) -> None:
    ctrl = CapturePointController(plan, ControlMode.CPS)
    zero = np.zeros(2)
    for tt in np.arange(0, 1200) * 0.001:
        ctrl.step(float(tt), zero, zero)
    saved = ctrl.get_state()
    a = [ctrl.step(1.2 + 0.001 * i, zero, zero) for i in range(900)]
    ctrl.set_state(saved)
    b = [ctrl.step(1.2 + 0.001 * i, zero, zero) for i in range(900)]
    assert all(np.array_equal(x.zmp_cmd, y.zmp_cmd) and x.step_index == y.step_index
               for x, y in zip(a, b, strict=True))  # fmt: skip
    assert a[-1].step_index == 2  # the restored run crossed a phase change
    ctrl.reset()
    assert ctrl.step(0.0, zero, zero).step_index == 0
    with pytest.raises(InvalidParameterError, match="`state`"):
        ctrl.set_state(np.zeros(3))


def test_step_outputs_match_plan_and_composition(plan: GaitPlan, rng: np.random.Generator):
    ctrl = CapturePointController(plan, ControlMode.CPS)
    w = plan.omega
    ref = reference_gait.reference_plan(plan.params)
    t = np.sort(rng.uniform(0.0, plan.duration + 0.2, 60))
    t[:3] = [0.0, plan.phases[2].t_start, plan.duration]
    t = np.sort(t)
    for tt in t:
        com = plan.cp_reference(tt) + rng.uniform(-0.05, 0.05, 2)
        vel = rng.uniform(-0.3, 0.3, 2)
        out = ctrl.step(float(tt), com, vel)
        cp_des, dT, _, k = reference_gait.targets(ref, float(tt), 1, 0, 0.05, 0.05)
        cp = capture_point(com, vel, w)
        p_d = cp_control_law(cp, cp_des, w, dT)
        p_p, case = project_zmp(p_d, cp, cp_des, ref.polygons[k])
        np.testing.assert_allclose(out.cp, cp, rtol=0, atol=1e-12)
        np.testing.assert_allclose(out.zmp_des, p_d, rtol=0, atol=1e-12)
        np.testing.assert_allclose(out.zmp_cmd, p_p, rtol=0, atol=1e-12)
        assert out.projection_case == int(case)


def test_ideal_state_gives_the_ideal_zmp_with_extrapolation(plan: GaitPlan) -> None:
    """Paper's claim for (12): on the ideal CP, CPT (extrapolated) commands the ideal ZMP."""
    ctrl = CapturePointController(plan, ControlMode.CPT, cpt_reference=CptReference.EXTRAPOLATE)
    w = plan.omega
    for tt in np.linspace(0.0, plan.duration, 97):
        k = int(plan.phase_index(tt))
        cp = plan.cp_reference(tt)
        # a COM state whose CP is the reference: any com, velocity omega (cp - com)
        com = cp - np.array([0.02, -0.01])
        out = ctrl.step(float(tt), com, w * (cp - com))
        # K = 1/(1 - e^{-omega dT}) ~ 6 amplifies round-off of ~1e-16 m
        np.testing.assert_allclose(out.zmp_des, plan.zmp_ideal[k], rtol=0, atol=1e-13)
        assert out.projection_case == ProjectionCase.INSIDE  # the plan's margin is > 0
        np.testing.assert_allclose(out.zmp_cmd, out.zmp_des, rtol=0, atol=0)


def test_padded_polygon_count(plan: GaitPlan) -> None:
    verts, counts = plan.padded_polygons
    assert verts.shape == (plan.n_phases, MAX_VERTICES, 2)
    for ph, v, c in zip(plan.phases, verts, counts, strict=True):
        assert c == len(ph.polygon)
        np.testing.assert_array_equal(v[:c], ph.polygon)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        pytest.param({"mode": 2}, "mode", id="mode-2"),
        pytest.param({"mode": -1}, "mode", id="mode-negative"),
        pytest.param({"mode": "CPS"}, "mode", id="mode-string"),
        pytest.param({"cpt_reference": 2}, "cpt_reference", id="cptref-2"),
        pytest.param({"cpt_reference": "x"}, "cpt_reference", id="cptref-string"),
        pytest.param({"dT": 0.0}, "dT", id="dT-zero"),
        pytest.param({"dT": float("nan")}, "dT", id="dT-nan"),
        pytest.param({"dT_min": -0.05}, "dT_min", id="dT_min-negative"),
    ],
)
def test_controller_bad_input(plan: GaitPlan, kwargs: dict, name: str) -> None:
    with pytest.raises(InvalidParameterError, match=f"`{name}`") as info:
        CapturePointController(plan, **kwargs)
    assert isinstance(info.value, ValueError)
    assert info.value.name == name


@pytest.mark.parametrize("value", [1.5, 0.7, None], ids=["1.5", "0.7", "None"])
def test_controller_rejects_non_integer_mode(plan: GaitPlan, value: object) -> None:
    with pytest.raises(InvalidParameterError, match="`mode`"):
        CapturePointController(plan, value)  # type: ignore[arg-type]
