"""Walking expression trees without recursion (a deep expression must not overflow a check)."""

from __future__ import annotations

from collections.abc import Iterator

from recospec.lang import ir

children = ir.children  # one definition, in the IR module


def nodes(expr: ir.Expr) -> Iterator[ir.Expr]:
    """Every sub-expression, the root first, in source order."""
    stack = [expr]
    while stack:
        node = stack.pop()
        yield node
        stack.extend(reversed(children(node)))


def calls(expr: ir.Expr) -> Iterator[ir.Call]:
    return (n for n in nodes(expr) if isinstance(n, ir.Call))


def free_refs(expr: ir.Expr) -> Iterator[ir.Ref]:
    """Every name reference not bound by an enclosing quantifier's variable."""
    stack: list[tuple[ir.Expr, frozenset[str]]] = [(expr, frozenset())]
    while stack:
        node, bound = stack.pop()
        if isinstance(node, ir.Ref):
            if node.name not in bound:
                yield node
            continue
        if isinstance(node, ir.Quantifier):
            bound = bound | {node.var}
        stack.extend((c, bound) for c in reversed(children(node)))


def free_names(expr: ir.Expr | None) -> set[str]:
    return set() if expr is None else {r.name for r in free_refs(expr)}
