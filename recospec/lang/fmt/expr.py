"""Expressions, numbers and strings printed so that they parse back to the same IR.

The formatter (``fmt.py``) lays out statements; this module only turns IR leaves and
expressions into text. Parentheses are minimal for the grammar's precedence (loosest first:
``or``, ``and``, ``not``, comparison, ``+ -``, ``* /``, unary minus, member access), with
left-associative binary operators and non-associative comparisons, so ``a - (b - c)`` keeps its
parentheses and ``(a - b) - c`` loses them. The one deliberate extra pair is around a number
that is the target of a member access (``(1).x``, never ``1.x``), for readability.

Lowering folds ``-2`` into a negative :class:`~recospec.lang.ir.Num`, so a negative literal prints as
``-2`` at unary-minus precedence: ``x - -2``, ``(-2).x``. A ``Unary('-', Num)`` node cannot come
from parsing (it would be folded); it prints as ``-(2)``, which parses to ``Num(-2)``.

Long chains (``a + b + ... + z``) are walked iteratively: lowering builds them without
recursion, so they may be far deeper than Python's recursion limit.
"""

from __future__ import annotations

import math
import re

from recospec.lang import ir

OR, AND, NOT, CMP, SUM, PRODUCT, UNARY, POSTFIX, ATOM = range(1, 10)

LEVELS: dict[str, int] = {
    "or": OR,
    "and": AND,
    "<": CMP, "<=": CMP, ">": CMP, ">=": CMP, "==": CMP, "!=": CMP,
    "+": SUM, "-": SUM,
    "*": PRODUCT, "/": PRODUCT,
}

# The grammar's NUMBER terminal; every number we print must match it (after an optional '-').
NUMBER_RE = re.compile(r"\d+(\.\d+)?([eE][+-]?\d+)?")

_ESCAPES = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t"}


def number(value: float) -> str:
    """The shortest text that re-parses to ``value``: ``1.0 -> 1``, ``0.5``, ``1e-09``, ``-0``.

    ``inf`` prints as ``1e999`` (what ``float()`` makes of that literal); NaN cannot come from
    parsing and has no literal, so it is refused.
    """
    value = float(value)
    if math.isnan(value):
        raise ValueError("NaN has no .reco literal")
    negative = math.copysign(1.0, value) < 0
    text = "1e999" if math.isinf(value) else repr(abs(value))
    text = text.removesuffix(".0")
    if not NUMBER_RE.fullmatch(text):  # repr never yields another form; guard all the same
        raise ValueError(f"cannot print {value!r} as a .reco number")
    return "-" + text if negative else text


def integer(value: int) -> str:
    """An INT terminal (class sizes, mask bits): digits only."""
    if isinstance(value, bool) or value < 0:
        raise ValueError(f"expected a non-negative integer, found {value!r}")
    return str(value)


def string(value: str) -> str:
    """A STRING literal; the grammar's only escapes are \\" \\\\ \\n \\t."""
    return '"' + "".join(_ESCAPES.get(ch, ch) for ch in value) + '"'


def expr(node: ir.Expr) -> str:
    """The expression's text, with minimal parentheses."""
    return _print(node)[0]


def operand(node: ir.Expr, min_level: int) -> str:
    """``node`` as an operand that needs at least ``min_level``: parenthesized if looser."""
    text, level = _print(node)
    return f"({text})" if level < min_level else text


def chain_atoms(node: ir.Expr) -> list[tuple[str, ir.Expr]]:
    """``a and b or c`` as ``["a", "and b", "or c"]``: the places a long line may break.

    Each piece is paired with the node it starts with (for its source line). Joining the pieces
    with spaces gives exactly :func:`expr`; a break between them never changes the parse.
    """
    if not _is_bool(node):
        return [(expr(node), node)]
    level = LEVELS[node.op]
    base, rights = _spine(node, level)
    atoms = chain_atoms(base) if _is_bool(base) and LEVELS[base.op] >= level else [
        (operand(base, level), base)
    ]
    for op, right in rights:
        if _is_bool(right) and LEVELS[right.op] > level:
            sub = chain_atoms(right)
            atoms.append((f"{op} {sub[0][0]}", sub[0][1]))
            atoms.extend(sub[1:])
        else:
            atoms.append((f"{op} {operand(right, level + 1)}", right))
    return atoms


def _is_bool(node: ir.Expr) -> bool:
    return isinstance(node, ir.Binary) and node.op in ("and", "or")


def _spine(node: ir.Binary, level: int) -> tuple[ir.Expr, list[tuple[str, ir.Expr]]]:
    """Walk down the left operands that share ``level``: ``((a - b) + c)`` -> a, [-b, +c]."""
    rights: list[tuple[str, ir.Expr]] = []
    while isinstance(node, ir.Binary) and LEVELS[node.op] == level:
        rights.append((node.op, node.right))
        node = node.left
        if level == CMP:  # comparisons do not chain: the left operand is a whole sum
            break
    rights.reverse()
    return node, rights


def _print(node: ir.Expr) -> tuple[str, int]:
    if isinstance(node, ir.Binary):
        level = LEVELS[node.op]
        base, rights = _spine(node, level)
        left_min = level + 1 if level == CMP else level
        parts = [operand(base, left_min)]
        parts += [f"{op} {operand(right, level + 1)}" for op, right in rights]
        return " ".join(parts), level
    if isinstance(node, ir.Num):
        text = number(node.value)
        return text, UNARY if text.startswith("-") else ATOM
    if isinstance(node, ir.Bool):
        return ("true" if node.value else "false"), ATOM
    if isinstance(node, ir.Ref):
        return node.name, ATOM
    if isinstance(node, ir.Call):
        return f"{node.func}({', '.join(expr(a) for a in node.args)})", ATOM
    if isinstance(node, ir.Vector):
        return f"[{', '.join(expr(i) for i in node.items)}]", ATOM
    if isinstance(node, ir.Quantifier):
        return f"{node.quant}({node.var} in {node.domain}: {expr(node.body)})", ATOM
    if isinstance(node, ir.Member):
        target = operand(node.target, ATOM + 1 if isinstance(node.target, ir.Num) else POSTFIX)
        return f"{target}.{node.name}", POSTFIX
    if isinstance(node, ir.Unary):
        if node.op == "not":
            return f"not {operand(node.operand, NOT)}", NOT
        if isinstance(node.operand, ir.Num):
            return f"-({expr(node.operand)})", UNARY
        inner = operand(node.operand, UNARY)
        return ("- " if inner.startswith("-") else "-") + inner, UNARY
    raise TypeError(f"expected an expression node, found {type(node).__name__}")
