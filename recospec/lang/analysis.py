"""Static analysis of IR expressions that the compiler needs before anything is grounded."""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.builtins import BUILTINS, STATE_BUILTINS
from recospec.lang.memo import by_identity


@by_identity(maxsize=50_000)
def reads_state(spec: ir.Spec, expr: ir.Expr) -> bool:
    """Whether an expression can read the simulator state (decidable before grounding).

    Used to skip grounding filters that only a trigger state can decide. Memoized per
    expression; a walk with its own stack (every sub-expression and the body of every function
    it calls, each body once), so a chain of thousands of terms is as cheap as it is long.
    """
    stack = [expr]
    visited: set[str] = set()
    while stack:
        e = stack.pop()
        if isinstance(e, ir.Call):
            if e.func in STATE_BUILTINS:
                return True
            decl = spec.functions.get(e.func)
            if decl is not None and e.func not in BUILTINS and e.func not in visited:
                visited.add(e.func)
                stack.append(decl.body)
        stack.extend(ir.children(e))
    return False


def referenced_names(expr: ir.Expr) -> frozenset[str]:
    """The names an expression refers to (roles, entities, parameters), quantifier variables
    excluded: what must be bound before it can be grounded."""
    found: set[str] = set()
    stack: list[tuple[ir.Expr, frozenset[str]]] = [(expr, frozenset())]
    while stack:
        e, bound = stack.pop()
        if isinstance(e, ir.Ref):
            if e.name not in bound:
                found.add(e.name)
        elif isinstance(e, ir.Call):
            stack.extend((a, bound) for a in e.args)
        elif isinstance(e, ir.Vector):
            stack.extend((i, bound) for i in e.items)
        elif isinstance(e, ir.Unary):
            stack.append((e.operand, bound))
        elif isinstance(e, ir.Binary):
            stack.extend(((e.left, bound), (e.right, bound)))
        elif isinstance(e, ir.Member):
            stack.append((e.target, bound))
        elif isinstance(e, ir.Quantifier):
            stack.append((e.body, bound | {e.var}))
    return frozenset(found)
