r"""Tests of :mod:`cpmodel.controllers`: the composed controller step and the step-wise controller.

* ``cp_controller_step`` (one CasADi Function) against the composition of the public numeric
  functions it is built from: :func:`~cpmodel.lip.capture_point` (7),
  :func:`~cpmodel.cp_control.cp_control_law` (12) and
  :func:`~cpmodel.projection.project_zmp` (Sec. III-D), on random inputs covering all three
  projection cases of Fig. 9;
* :meth:`CapturePointController.targets` (scalar, buffered, bisect) against the vectorised
  :meth:`GaitPlan.controller_targets` for CPT/CPS and both CPT reference options on a 1 ms
  grid; :meth:`CapturePointController.step` against the plan's samples.
"""

from __future__ import annotations

import numpy as np
import pytest

from cpmodel.controllers import CapturePointController, build_cp_controller_step
from cpmodel.cp_control import ControlMode, CptReference, cp_control_law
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
    pytest.param(ControlMode.CPS, CptReference.NEXT_PHASE, {"dT_min": 0.1}, id="CPS-dTmin"),
    pytest.param(1, 1, {}, id="int-options"),
]


@pytest.mark.parametrize(("mode", "cpt_reference", "overrides"), OPTIONS)
def test_targets_equal_plan_controller_targets(
    plan: GaitPlan, mode: int, cpt_reference: int, overrides: dict
) -> None:
    t = plan.time_grid(0.001, extra_time=0.3)
    ctrl = CapturePointController(plan, mode, cpt_reference=cpt_reference, **overrides)
    want = plan.controller_targets(t, mode, cpt_reference=cpt_reference, **overrides)
    got = [ctrl.targets(float(tt)) for tt in t]
    cp_des = np.array([g[0] for g in got])
    dts = np.array([g[1] for g in got])
    cp_ref = np.array([g[2] for g in got])
    phase = np.array([g[3] for g in got])
    # buffered VM vs. compiled chunked map of the same expressions: round-off, <= 1e-14 m
    np.testing.assert_allclose(cp_des, want.cp_desired, rtol=0, atol=1e-14)
    np.testing.assert_allclose(dts, want.dT, rtol=0, atol=1e-14)
    np.testing.assert_allclose(cp_ref, want.cp_ref, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(phase, plan.phase_index(t))


def test_step_outputs_match_plan_and_composition(plan: GaitPlan, rng: np.random.Generator):
    ctrl = CapturePointController(plan, ControlMode.CPS)
    w = plan.omega
    t = np.sort(rng.uniform(0.0, plan.duration + 0.2, 60))
    t[:3] = [0.0, plan.phases[2].t_start, plan.duration]
    s = plan.sample(t)
    tg = plan.controller_targets(t, ControlMode.CPS)
    for i, tt in enumerate(t):
        com = plan.cp_reference(tt) + rng.uniform(-0.05, 0.05, 2)
        vel = rng.uniform(-0.3, 0.3, 2)
        out = ctrl.step(float(tt), com, vel)
        cp = capture_point(com, vel, w)
        p_d = cp_control_law(cp, tg.cp_desired[i], w, float(tg.dT[i]))
        p_p, case = project_zmp(p_d, cp, tg.cp_desired[i], plan.phases[s.phase[i]].polygon)
        np.testing.assert_allclose(out.cp, cp, rtol=0, atol=1e-12)
        np.testing.assert_allclose(out.zmp_des, p_d, rtol=0, atol=1e-12)
        np.testing.assert_allclose(out.zmp_cmd, p_p, rtol=0, atol=1e-12)
        assert out.projection_case == int(case)
        np.testing.assert_allclose(out.cp_des, tg.cp_desired[i], rtol=0, atol=1e-14)
        assert out.dT_now == pytest.approx(tg.dT[i], abs=1e-14)
        np.testing.assert_allclose(out.cp_ref, s.cp_ref[i], rtol=0, atol=1e-14)
        np.testing.assert_allclose(out.foot_left, s.foot_left[i], rtol=0, atol=1e-15)
        np.testing.assert_allclose(out.foot_right, s.foot_right[i], rtol=0, atol=1e-15)
        assert out.support == s.support[i]
        assert out.step_index == s.step_index[i]
        assert out.walking_done == bool(s.walking_done[i])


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
