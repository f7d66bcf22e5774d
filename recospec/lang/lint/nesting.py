"""Rule: no expression nests deeper than the bound every stage agrees on (lang/nesting.py).

Building a reward inlines every call and walks each expression recursively, so a spec whose
expressions nest too deeply would lint clean and then crash when its reward is built. This rule
measures what the reward would build: the levels of an expression plus, at each call, the levels
of the body it inlines. Each place is reported once, at the first sub-expression past the bound
(or at the call whose inlined body takes it there), with file, line and column; a function too
deep by itself is reported in the function, not again at every call of it.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.report import error
from recospec.lang.lint.sites import expression_sites
from recospec.lang.nesting import HINT, MAX_NESTING, depth, function_depths, levels, user_call

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"nesting-too-deep": "error"}

def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    depths = function_depths(spec)
    out: list[Diagnostic] = []
    for site in expression_sites(spec):
        found = _first_past_limit(spec, site.expr, depths)
        if found is not None:
            out.append(found)
    return out


def _first_past_limit(spec: ir.Spec, expr: ir.Expr, depths: dict[str, int]) -> Diagnostic | None:
    expected = f"expected an expression nested at most {MAX_NESTING} levels deep"
    for node, level in levels(expr):
        if level > MAX_NESTING:
            total = depth(spec, expr, depths)
            return error("nesting-too-deep", f"{expected}, found one nested {total} levels deep",
                         node, HINT)
        decl = user_call(spec, node)
        if decl is None:
            continue
        inner = depths.get(decl.name, 0)
        if inner <= MAX_NESTING < level + inner:  # a callee too deep by itself reports itself
            return error(
                "nesting-too-deep",
                f"{expected}, found {level + inner} levels where the body of '{decl.name}' "
                f"({inner} levels) is inlined at level {level}",
                node, HINT,
            )
    return None
