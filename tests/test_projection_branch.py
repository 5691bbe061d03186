"""The projection's outside cases as a short-circuit branch: the same numbers, bit for bit.

The controller period evaluates the projection's cases 2 and 3 only when the desired ZMP is
outside the support polygon (:func:`cpmodel.projection.build_projection_branch`, used by
``cp_controller_step``); :func:`cpmodel.projection.build_projection` (pure SX, every case
every call) stays the definition. These tests compare the two bit for bit (``-0.0`` is not
``0.0`` here), in CasADi's VM and in generated C, on the case table and the extreme inputs
of ``tests/test_projection.py``, random polygons, and the compiled closed loop of a pushed
walk with and without the branch.
"""

from __future__ import annotations

import numpy as np
import pytest

from cpmodel.codegen import CtypesFunction, have_compiler
from cpmodel.cp_control import ControlMode, cp_control_law
from cpmodel.cp_system import WINDOW, build_cp_plan_init
from cpmodel.fast import BufferedFunction
from cpmodel.gait import controller_parameter_values, default_gait, initial_window, parameter_vector
from cpmodel.plant import LipPlant, LipPlantParameters
from cpmodel.polygon import MAX_VERTICES, normalize_polygon, pad_polygon
from cpmodel.projection import build_projection, build_projection_branch
from cpmodel.simulation import PushProfile, build_cp_closed_loop_body, cp_event_loop
from tests.test_projection import CASES, EXTREME, SQUARE, random_convex_polygon

needs_cc = pytest.mark.skipif(not have_compiler(), reason="needs a C compiler")


def _bits(values: list[np.ndarray]) -> np.ndarray:
    return np.concatenate([np.asarray(v, dtype=float).ravel() for v in values]).view(np.int64)


def _inputs() -> list[tuple[np.ndarray, ...]]:
    """(p_d, cp, cp_d, vertices (2 x MAX_VERTICES), n): the case table, the extreme inputs,
    consistent random inputs on random polygons, and exact zeros (signed zeros)."""
    out = []
    for poly, p_d, cp, cp_d, _zmp, _case in CASES.values():
        out.append((p_d, cp, cp_d, poly))
    for p_d, cp, cp_d in EXTREME.values():
        out.append((p_d, cp, cp_d, SQUARE))
    rng = np.random.default_rng(1729)
    for _ in range(300):
        poly = normalize_polygon(random_convex_polygon(rng))
        cp = poly.mean(axis=0) + rng.uniform(-0.4, 0.4, 2)
        cp_d = cp + rng.uniform(-0.1, 0.1, 2)
        out.append((cp_control_law(cp, cp_d, 3.5, rng.uniform(0.01, 1.0)), cp, cp_d, poly))
    centred = SQUARE - 0.5
    out += [([-0.0, 0.0], [0.0, -0.0], [0.0, 0.0], centred),
            ([-0.0, -2.0], [-0.0, -0.0], [0.0, 0.5], centred)]  # fmt: skip
    rows = []
    for p_d, cp, cp_d, poly in out:
        vertices, k = pad_polygon(np.asarray(poly, dtype=float), MAX_VERTICES)
        rows.append((np.asarray(p_d, float), np.asarray(cp, float), np.asarray(cp_d, float),
                     vertices.T.copy(), np.array([float(k)])))  # fmt: skip
    return rows


def _evaluate(evaluator: BufferedFunction | CtypesFunction, row: tuple) -> np.ndarray:
    for j, value in enumerate(row):
        evaluator.inputs[j][:] = np.asarray(value).ravel(order="F")
    evaluator.evaluate()
    return _bits(evaluator.outputs)


def test_branch_signature() -> None:
    f, g = build_projection_branch(), build_projection()
    assert f.name() == "project_zmp_branch"
    assert (f.name_in(), f.name_out()) == (g.name_in(), g.name_out())
    assert f.is_a("MXFunction")


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=needs_cc)],
                         ids=["vm", "c"])  # fmt: skip
def test_branch_equals_projection_bit_for_bit(compiled: bool) -> None:
    make = CtypesFunction if compiled else BufferedFunction
    branch, full = make(build_projection_branch()), make(build_projection())
    cases = set()
    for row in _inputs():
        a, b = _evaluate(branch, row), _evaluate(full, row)
        assert np.array_equal(a, b), row
        cases.add(float(full.outputs[1][0]))
    assert cases == {1.0, 2.0, 3.0}  # every case of Fig. 9 was compared


@needs_cc
def test_closed_loop_with_branch_equals_branch_free() -> None:
    """The compiled loop of simulate_cp, body with the branch vs. the body expanded to one
    SX Function (every case every period): identical records over a pushed walk whose ZMP
    command hits the polygon's edge (cases 2 and 3)."""
    plan = default_gait()
    pp = LipPlantParameters(zmp_lag=0.02)
    t = plan.time_grid(pp.Ts)
    n = len(t)
    lip = LipPlant(pp, plan.com_start, np.zeros(2))
    forces = PushProfile((80.0, 40.0), 2.1, 0.1).sample(t)
    p = parameter_vector(controller_parameter_values(plan.params, mode=ControlMode.CPT))
    x0 = np.asarray(build_cp_plan_init(WINDOW)(initial_window(plan.records), p)).ravel()
    state0 = np.concatenate([lip.state.ravel(order="F"), x0])
    args = (t.reshape(n, 1), forces, np.zeros(2), pp.omega, lip.Ad.ravel(order="F"),
            lip.Bd.ravel(order="F"), p)  # fmt: skip
    s1, r1 = cp_event_loop()(n, state0, *args, table=plan.records)
    expanded = build_cp_closed_loop_body().expand("cp_closed_loop_body_sx", {"cse": True})
    s2, r2 = cp_event_loop(expanded)(n, state0, *args, table=plan.records)
    assert set(np.unique(r1[:, 12])) == {1.0, 2.0, 3.0}  # projection_case
    assert np.array_equal(_bits([r1, s1]), _bits([r2, s2]))
