"""Static analysis of IR expressions that the compiler needs before anything is grounded."""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.builtins import BUILTINS, STATE_BUILTINS
from recospec.lang.memo import by_identity


@by_identity(maxsize=50_000)
def reads_state(spec: ir.Spec, expr: ir.Expr) -> bool:
    """Whether an expression can read the simulator state (decidable before grounding).

    Used to skip grounding filters that only a trigger state can decide. Memoized per node.
    """
    return _reads_state(spec, expr, frozenset())


def _reads_state(spec: ir.Spec, e: ir.Expr, seen: frozenset) -> bool:
    if isinstance(e, ir.Call):
        if e.func in STATE_BUILTINS:
            return True
        decl = spec.functions.get(e.func)
        fresh = decl is not None and e.func not in seen and e.func not in BUILTINS
        if fresh and _reads_state(spec, decl.body, seen | {e.func}):
            return True
        return any(reads_state(spec, a) for a in e.args)
    if isinstance(e, ir.Vector):
        return any(reads_state(spec, i) for i in e.items)
    if isinstance(e, ir.Unary):
        return reads_state(spec, e.operand)
    if isinstance(e, ir.Binary):
        return reads_state(spec, e.left) or reads_state(spec, e.right)
    if isinstance(e, ir.Member):
        return reads_state(spec, e.target)
    if isinstance(e, ir.Quantifier):
        return reads_state(spec, e.body)
    return False
