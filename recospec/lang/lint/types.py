"""Rule: every expression has the type its place requires (docs/diagnostics.md, "Types").

A component's body is a number, a gate's a bool, a def's its declared type; filters, gates,
``success`` and rubric conditions are bools and ``choose`` is a number; operators, builtins and
members take the shapes ``typesys.py`` lists. Kind attributes are numbers: an entity writes an
attribute's value as a number literal, so no other attribute type could ever be given.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.infer import expression_diagnostics
from recospec.lang.lint.report import error

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {
    "type-mismatch": "error",
    "bad-member": "error",
    "unknown-attribute": "error",
    "expression-too-deep": "error",
}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out = [d for d in expression_diagnostics(spec) if d.code in CODES]
    for module in spec.modules:
        for kind in module.kinds:
            out += [
                error(
                    "type-mismatch",
                    f"expected a number type for attribute '{a.name}' of kind '{kind.name}', "
                    f"found {a.type}",
                    a,
                    "entities give attribute values as numbers; use a number (0 or 1 for a "
                    "flag) and compare it in the expression",
                )
                for a in kind.attrs
                if a.type != "number"
            ]
    return out
