"""Lowering helpers and expressions: spans, identifiers, strings, and every expression rule.

lower.py lowers declarations on top of this (one explicit method per grammar rule); the
expression methods are named ``e_<rule>`` after the grammar's expression rules.
"""

from __future__ import annotations

import math

from lark import Token, Tree

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic, SourceSpan

_ESCAPES = {'"': '"', "\\": "\\", "n": "\n", "t": "\t"}
MAX_INT_DIGITS = 18  # an instance count or a mask entry; any longer integer is a mistake


def decode_string(token: Token | str) -> str:
    """A STRING token's value; the grammar admits only the escapes \\" \\\\ \\n \\t."""
    raw = str(token)[1:-1]
    out: list[str] = []
    i = 0
    while i < len(raw):
        ch = raw[i]
        if ch == "\\" and i + 1 < len(raw):
            out.append(_ESCAPES.get(raw[i + 1], raw[i + 1]))
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


class ExprLowerer:
    """Spans and expressions; the state every lowering shares (file name, diagnostics)."""

    def __init__(self, filename: str):
        self.file = filename
        self.diagnostics: list[Diagnostic] = []

    # ---- helpers ----------------------------------------------------------------------

    def span(self, node: Tree | Token) -> SourceSpan:
        if isinstance(node, Token):
            return SourceSpan(
                file=self.file,
                line=node.line or 1,
                column=node.column or 1,
                end_line=node.end_line,
                end_column=node.end_column,
            )
        meta = node.meta
        if getattr(meta, "empty", True):
            return SourceSpan(file=self.file, line=1, column=1)
        return SourceSpan(
            file=self.file,
            line=meta.line,
            column=meta.column,
            end_line=meta.end_line,
            end_column=meta.end_column,
        )

    def ident(self, tok: Token) -> ir.Ident:
        return ir.Ident(name=str(tok), span=self.span(tok))

    def error(self, code: str, message: str, where: Tree | Token, hint: str) -> None:
        """Record an error diagnostic at ``where`` (lowering goes on: problems are data)."""
        self.diagnostics.append(Diagnostic(code=code, level="error", message=message,
                                           span=self.span(where), hint=hint))

    def duplicate(self, what: str, node: Tree, owner: str) -> None:
        self.error("duplicate-field", f"expected one '{what}' in {owner}, found another", node,
                   f"remove the second '{what}' line")

    def number(self, token: Token) -> float:
        """A NUMBER token's value. A numeral that overflows a float (``1e400``, 400 digits)
        would be infinity and slip past every range check (inf > 0): it is an ``out-of-range``
        error here, and lowers to 0 so that nothing after it trips over it."""
        value = float(token)
        if math.isfinite(value):
            return value
        self._out_of_range(token, "a number that fits a float (at most about 1.8e308)")
        return 0.0

    def integer(self, token: Token, what: str) -> int | None:
        """An INT token's value, or None (an ``out-of-range`` error) past
        :data:`MAX_INT_DIGITS` digits: Python refuses to read 4300 digits, and reading many
        more would take quadratic time."""
        text = str(token)
        if len(text.lstrip("0")) <= MAX_INT_DIGITS:
            return int(text)
        self._out_of_range(token, f"{what} of at most {MAX_INT_DIGITS} digits")
        return None

    def _out_of_range(self, token: Token, expected: str) -> None:
        text = str(token)
        found = text if len(text) <= 40 else f"a numeral of {len(text)} characters"
        self.error("out-of-range", f"expected {expected}, found {found}", token,
                   "write the number a spec means; no quantity here needs that many digits")

    @staticmethod
    def tokens(tree: Tree) -> list[Token]:
        return [c for c in tree.children if isinstance(c, Token)]

    @staticmethod
    def subtrees(tree: Tree, data: str | None = None) -> list[Tree]:
        return [c for c in tree.children if isinstance(c, Tree) and (data is None or c.data == data)]

    # ---- expressions ------------------------------------------------------------------

    def expr(self, node: Tree | Token) -> ir.Expr:
        if isinstance(node, Token):  # a lone NUMBER/NAME never reaches here, but be total
            return ir.Ref(name=str(node), span=self.span(node))
        method = getattr(self, f"e_{node.data}")
        return method(node)

    def e_number(self, t: Tree) -> ir.Expr:
        return ir.Num(value=self.number(t.children[0]), span=self.span(t))

    def e_true(self, t: Tree) -> ir.Expr:
        return ir.Bool(value=True, span=self.span(t))

    def e_false(self, t: Tree) -> ir.Expr:
        return ir.Bool(value=False, span=self.span(t))

    def e_ref(self, t: Tree) -> ir.Expr:
        return ir.Ref(name=str(t.children[0]), span=self.span(t))

    def e_call(self, t: Tree) -> ir.Expr:
        args: tuple = ()
        for a in self.subtrees(t, "args"):
            args = tuple(self.expr(c) for c in a.children)
        return ir.Call(func=str(t.children[0]), args=args, span=self.span(t))

    def e_quantifier(self, t: Tree) -> ir.Expr:
        kw, var, domain, body = t.children
        return ir.Quantifier(
            quant=str(kw.children[0]),
            var=str(var),
            domain=str(domain),
            body=self.expr(body),
            span=self.span(t),
        )

    def e_vector(self, t: Tree) -> ir.Expr:
        return ir.Vector(items=tuple(self.expr(c) for c in t.children), span=self.span(t))

    def e_member(self, t: Tree) -> ir.Expr:
        target, name = t.children
        return ir.Member(target=self.expr(target), name=str(name), span=self.span(t))

    def e_neg(self, t: Tree) -> ir.Expr:
        operand = self.expr(t.children[-1])
        if isinstance(operand, ir.Num):  # fold "-2" into a literal so fmt round-trips exactly
            return ir.Num(value=-operand.value, span=self.span(t))
        return ir.Unary(op="-", operand=operand, span=self.span(t))

    def e_not_op(self, t: Tree) -> ir.Expr:
        return ir.Unary(op="not", operand=self.expr(t.children[-1]), span=self.span(t))

    def _chain(self, t: Tree, op: str | None) -> ir.Expr:
        """Left-fold ``a op b op c``; operators are either fixed (and/or) or tokens between."""
        children = t.children
        if op is not None:
            result = self.expr(children[0])
            for child in children[1:]:
                right = self.expr(child)
                result = ir.Binary(op=op, left=result, right=right, span=self._join(result, right))
            return result
        result = self.expr(children[0])
        for i in range(1, len(children), 2):
            right = self.expr(children[i + 1])
            result = ir.Binary(
                op=str(children[i]), left=result, right=right, span=self._join(result, right)
            )
        return result

    def _join(self, left: ir.Node, right: ir.Node) -> SourceSpan | None:
        if left.span is None or right.span is None:
            return left.span or right.span
        return SourceSpan(
            file=self.file,
            line=left.span.line,
            column=left.span.column,
            end_line=right.span.end_line,
            end_column=right.span.end_column,
        )

    def e_or_expr(self, t: Tree) -> ir.Expr:
        return self._chain(t, "or")

    def e_and_expr(self, t: Tree) -> ir.Expr:
        return self._chain(t, "and")

    def e_comparison(self, t: Tree) -> ir.Expr:
        return self._chain(t, None)

    def e_sum(self, t: Tree) -> ir.Expr:
        return self._chain(t, None)

    def e_product(self, t: Tree) -> ir.Expr:
        return self._chain(t, None)
