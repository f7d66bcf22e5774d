"""How deeply an expression nests, counted as the stages that walk it recursively count.

Lowering, type inference, the formatter and the reward's grounding each walk an expression with
Python recursion. A chain ``a + b + ... + z`` (or ``and``/``or``, ``*``/``/``) costs none of them
any depth, whatever its length: lowering builds it in a loop, the others walk its left spine in
one (and the engine folds it into one node, engine/chains.py). What does cost depth is nesting:
a parenthesized operand on the right (``a - (b - (c - ...))``), a repeated ``not`` or unary
minus, a call inside a call, a member, a vector item, a quantifier body, and the body of every
component, gate or def it calls, since calls are inlined when a reward is built.

:data:`MAX_NESTING` is the one bound every stage agrees on: the lint rule ``nesting-too-deep``
(lint/nesting.py) reports an expression beyond it, and every stage handles an expression at it
with room to spare under Python's default recursion limit (at most five frames per level).
Levels are counted here with a loop, so counting never fails however deep the input is.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

from recospec.lang import ir
from recospec.lang.builtins import BUILTINS
from recospec.lang.diagnostics import Diagnostic, SourceSpan

MAX_NESTING = 100

# what every "too deep" diagnostic (lint, lowering, type inference) tells the user to do
HINT = (f"flatten it to at most {MAX_NESTING} levels: a chain (a + b + ... + z, p and q and ...) "
        "is one level however long; each operand in parentheses on the right, not or unary "
        "minus, call, member, vector item and inlined component, gate or def body is one more "
        "(moving part of it into a def does not help: calls are inlined)")

# Operators whose left-deep chains the grammar writes flat (``sum: product (("+"|"-") product)*``):
# a left operand with an operator of the same group is the same chain, one level.
_CHAINS = {"or": 1, "and": 2, "+": 3, "-": 3, "*": 4, "/": 4}


def _children(node: ir.Expr, level: int) -> Iterator[tuple[ir.Expr, int]]:
    """Each direct sub-expression of ``node`` (at ``level``) with its own level."""
    if isinstance(node, ir.Binary):
        left = node.left
        same = (isinstance(left, ir.Binary) and node.op in _CHAINS
                and _CHAINS.get(left.op) == _CHAINS[node.op])
        yield left, level if same else level + 1
        yield node.right, level + 1
    else:
        for child in ir.children(node):
            yield child, level + 1


def levels(expr: ir.Expr) -> Iterator[tuple[ir.Expr, int]]:
    """Every sub-expression with its level (the root is level 1), in source order; calls are
    not followed into the functions they name (see :func:`function_depths`)."""
    stack = [(expr, 1)]
    while stack:
        node, level = stack.pop()
        yield node, level
        stack.extend(reversed(list(_children(node, level))))


def user_call(spec: ir.Spec, node: ir.Expr) -> ir.FunctionDecl | None:
    """The component, gate or def a call names (builtins win a name), else None."""
    if isinstance(node, ir.Call) and node.func not in BUILTINS:
        return spec.functions.get(node.func)
    return None


def depth(spec: ir.Spec, expr: ir.Expr, depths: Mapping[str, int]) -> int:
    """The levels ``expr`` nests, each call counting the levels of the function it inlines
    (``depths``: a function's own depth, e.g. from :func:`function_depths`; missing is 0)."""
    deepest = 0
    for node, level in levels(expr):
        decl = user_call(spec, node)
        extra = depths.get(decl.name, 0) if decl is not None else 0
        deepest = max(deepest, level + extra)
    return deepest


def function_depths(spec: ir.Spec) -> dict[str, int]:
    """Each component, gate and def with the levels its body nests once every call in it is
    inlined. Callees are measured first (an explicit post-order, no recursion); a call that
    closes a cycle counts nothing more (lint/recursion.py reports the cycle)."""
    functions = spec.functions
    callees = {
        name: [d.name for n, _ in levels(fn.body) if (d := user_call(spec, n)) is not None]
        for name, fn in functions.items()
    }
    depths: dict[str, int] = {}
    for root in functions:
        stack = [(root, False)]
        on_path: set[str] = set()
        while stack:
            name, ready = stack.pop()
            if ready:
                on_path.discard(name)
                depths[name] = depth(spec, functions[name].body, depths)
                continue
            if name in depths or name in on_path:
                continue
            on_path.add(name)
            stack.append((name, True))
            stack.extend((c, False) for c in callees[name] if c not in depths)
    return depths


def syntax_too_deep(filename: str, line: int = 1, column: int = 1) -> Diagnostic:
    """``syntax-too-deep``: source nested so deeply that reading it into IR ran out of stack
    (far past :data:`MAX_NESTING`, which the lint rule reports on anything shallower)."""
    return Diagnostic(
        code="syntax-too-deep",
        level="error",
        message=f"expected an expression nested at most {MAX_NESTING} levels deep, found one "
                "nested too deeply to read",
        span=SourceSpan(file=filename, line=line, column=column),
        hint=HINT,
    )
