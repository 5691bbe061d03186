"""Short-circuit branches evaluate their arguments once (:mod:`cpmodel.branch`).

``casadi.if_else(c, a, b, True)`` builds its branches from the symbolic primitives of ``a``
and ``b``, so an argument computed before the branch is computed again inside it. The
controller's branches (plan advance, step adjustment, phase polygon, the projection's
outside cases) take their arguments explicitly instead; these tests count evaluations with
a counting callback and count the call sites in the generated C of the controller.
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import pytest

from cpmodel.branch import first_argument, short_circuit
from cpmodel.cp_system import build_cp_controller, build_cp_touchdown
from cpmodel.preview_system import build_preview_clamp
from cpmodel.simulation import build_cp_closed_loop


class _Counting(ca.Callback):
    """y = 2 x, counting its numeric evaluations."""

    def __init__(self) -> None:
        ca.Callback.__init__(self)
        self.calls = 0
        self.construct("counting", {})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def eval(self, arg: list) -> list:
        self.calls += 1
        return [2 * arg[0]]


def _branch_function(use_short_circuit: bool) -> tuple[ca.Function, _Counting]:
    counting = _Counting()
    x, c = ca.MX.sym("x"), ca.MX.sym("c")
    y = counting(x)  # computed before the branch, also needed after it
    if use_short_circuit:
        z = short_circuit("b", c, lambda v: v + 1.0, first_argument, (y,))
    else:
        z = ca.if_else(c, y + 1.0, y, True)
    return ca.Function("f", [c, x], [z + y]), counting


@pytest.mark.parametrize("condition", [0.0, 1.0])
def test_short_circuit_evaluates_its_argument_once(condition: float) -> None:
    f, counting = _branch_function(True)
    out = float(f(condition, 3.0))
    assert out == (7.0 + 6.0 if condition else 6.0 + 6.0)
    assert counting.calls == 1


def test_casadi_if_else_evaluates_it_again_in_the_branch() -> None:
    """The reason for :func:`short_circuit`: the same values, the argument computed twice."""
    f, counting = _branch_function(False)
    assert float(f(1.0, 3.0)) == 13.0
    assert counting.calls == 2


def test_short_circuit_passes_functions_and_tuples() -> None:
    x, y, c = ca.MX.sym("x"), ca.MX.sym("y"), ca.MX.sym("c")
    two = ca.Function("two", [x, y], [x + y, x * y])
    swap = ca.Function("swap", [x, y], [y, x])
    a, b = short_circuit("s", c, two, lambda u, v: (v, u), (x, y))
    g = ca.Function("g", [c, x, y], [a, b])
    assert [float(v) for v in g(1, 2.0, 5.0)] == [7.0, 10.0]
    assert [float(v) for v in g(0, 2.0, 5.0)] == [5.0, 2.0]
    a2, b2 = short_circuit("t", c, swap, two, (x, y))
    assert [float(v) for v in ca.Function("h", [c, x, y], [a2, b2])(1, 2.0, 5.0)] == [5.0, 2.0]


def _call_sites(f: ca.Function) -> dict[str, int]:
    """Name -> number of call sites in ``f``'s generated C (CasADi's ``@k = name(...)``
    comments, one per call in the code)."""
    gen = ca.CodeGenerator("calls.c", {"with_header": False})
    gen.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        gen.generate(tmp + "/")
        src = Path(tmp, "calls.c").read_text()
    counts: dict[str, int] = {}
    for name in re.findall(r"/\* #\d+: .*?= (\w+)\(", src):
        counts[name] = counts.get(name, 0) + 1
    return counts


_PERIOD_SITES = {"cp_advance_due": 1, "advance_if_due": 1, "plan_rows": 1, "phase_polygon": 1,
                 "cp_adjust_due": 1, "adjust_if_due": 1, "cp_step_adjust_zmp": 1,
                 "cp_step_adjust_core": 1, "cp_period_targets": 1,
                 # two projections (the period's, the adjuster's) share one outside branch
                 "projection_outside_branch": 2, "projection_if_outside": 1}  # fmt: skip


@pytest.mark.parametrize(("build", "expected"), [
    (build_cp_controller, _PERIOD_SITES),
    (lambda: build_cp_closed_loop(12), _PERIOD_SITES),
    (build_cp_touchdown, {"cp_touchdown_due": 1, "retime_if_due": 1}),
    (build_preview_clamp, {"polygon_edges": 1, "project_zmp_inside": 1,
                           "projection_outside_branch": 1, "project_zmp_outside": 1}),
], ids=["cp_controller", "cp_closed_loop", "cp_touchdown", "preview_clamp"])  # fmt: skip
def test_each_part_of_a_period_has_one_call_site(
    build: Callable[[], ca.Function], expected: dict[str, int]
) -> None:
    """One call site in the generated code: at most one evaluation per period. Before
    :func:`short_circuit` the step adjustment's two branches each contained the plan
    advance's branch with its due test (``cp_advance_due``: 3 call sites, 2 evaluations per
    period; the plan advance itself twice at a phase change), the polygon's branches the
    plan rows, the projection's outside branch the period's targets and the adjuster's ZMP,
    and the touchdown rule's branch its due test (2 call sites each)."""
    sites = _call_sites(build())
    assert {name: sites.get(name) for name in expected} == expected
