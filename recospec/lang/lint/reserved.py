"""Rule: no declared name is a word expressions reserve, or it could never be referred to.

The contextual lexer lets ``sum`` or ``true`` be declared as a parameter, role, entity or
variable, but inside an expression those words are operators and literals, so the declaration
would be unusable. Reported where the name is declared.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.report import error
from recospec.lang.lint.sites import all_tasks
from recospec.lang.parser import expression_words

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"reserved-name": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for module in spec.modules:
        for fn in module.functions:
            out += _names("parameter", ((p.name, p) for p in fn.params))
    for task in all_tasks(spec):
        out += _names("entity", ((e.name, e) for e in task.entities))
        out += _names("class", ((c.name, c) for c in task.classes))
        for failure in task.failures:
            out += _names("role", ((r.name, r) for r in failure.roles))
    return out


def _names(what: str, items) -> list[Diagnostic]:
    return [
        error(
            "reserved-name",
            f"expected a {what} name that expressions can refer to, found the reserved word "
            f"'{name}'",
            node,
            f"rename it: '{name}' is an operator, literal or quantifier inside expressions",
        )
        for name, node in items
        if name in expression_words()
    ]
