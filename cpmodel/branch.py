r"""Short-circuit branches of MX expressions whose arguments are evaluated once.

``casadi.if_else(c, a, b, True)`` builds its two branches as Functions of the *symbolic
primitives* of ``a`` and ``b``: every expression between those symbols and the branch is
traced into both branches, so an argument that is itself computed (the output of an earlier
Function call, e.g. the plan's advance before the step adjustment) is computed again inside
the branch, in every period. :func:`short_circuit` takes the branches as callables of
explicit arguments instead: the arguments are evaluated once, before the ``Switch``, and
only the chosen branch's own operations run in it. The values are those of ``if_else``
(the same operations); the generated code does less.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import casadi as ca

__all__ = ["first_argument", "short_circuit"]


def short_circuit(
    name: str,
    condition: ca.MX,
    when_true: ca.Function | Callable[..., ca.MX | tuple[ca.MX, ...]],
    when_false: ca.Function | Callable[..., ca.MX | tuple[ca.MX, ...]],
    args: Sequence[ca.MX],
) -> ca.MX | tuple[ca.MX, ...]:
    """``when_true(*args)`` if ``condition`` is nonzero, else ``when_false(*args)``; only the
    chosen branch is evaluated. A tuple of outputs gives a tuple.

    Parameters
    ----------
    name : str
        Name of the ``Switch`` Function; a callable branch becomes the Function
        ``name + "_true"`` or ``name + "_false"``.
    condition : casadi.MX
        Scalar; nonzero (truncated to an integer, as :meth:`casadi.Function.if_else`) selects
        ``when_true``. The callers pass comparisons, 0 or 1.
    when_true, when_false : casadi.Function or callable
        The branches: a Function of ``args`` (used as it is), or a callable of MX symbols
        shaped as ``args`` returning one MX expression or a tuple of them; both with the
        same outputs' shapes.
    args : sequence of casadi.MX
        The branches' arguments, evaluated once before the branch.

    Returns
    -------
    casadi.MX or tuple of casadi.MX
        The chosen branch's output(s).
    """
    syms = [ca.MX.sym(f"i{k}", a.sparsity()) for k, a in enumerate(args)]
    branches = []
    for label, fn in (("true", when_true), ("false", when_false)):
        if isinstance(fn, ca.Function):  # a Function of the arguments: itself, not a wrapper
            branches.append(fn)
            continue
        out = fn(*syms)
        outs = list(out) if isinstance(out, (tuple, list)) else [out]
        branches.append(ca.Function(f"{name}_{label}", syms, outs))
    return ca.Function.if_else(name, *branches)(condition, *args)


def first_argument(first: ca.MX, *_rest: ca.MX) -> ca.MX:
    """The branch that passes its first argument on (e.g. the state when nothing is due).

    Parameters
    ----------
    first : casadi.MX
        The value returned.
    *_rest : casadi.MX
        The branch's other arguments, unused.

    Returns
    -------
    casadi.MX
        ``first``.
    """
    return first
