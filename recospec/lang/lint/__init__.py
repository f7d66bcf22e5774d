"""Semantic checks: one rule per module, each a pure function ``check(spec) -> [Diagnostic]``.

:func:`run_checks` runs every rule over the whole loaded spec (the root module and all it
imports) and returns every problem found, sorted by file, line, column and code. The codes,
what triggers each and how to fix it are listed in docs/diagnostics.md.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic, sort_key
from recospec.lang.lint import (
    arity,
    at_trigger,
    components,
    duplicates,
    entities,
    gates,
    gripper,
    kinds,
    masks,
    names,
    quantifiers,
    recursion,
    reserved,
    stages,
    task_binds,
    tasks,
    types,
    unused,
)

RULES = (
    names,
    reserved,
    duplicates,
    components,
    stages,
    arity,
    kinds,
    types,
    gates,
    gripper,
    at_trigger,
    quantifiers,
    recursion,
    masks,
    task_binds,
    tasks,
    entities,
    unused,
)


# Every code the rules emit, with its level; docs/diagnostics.md describes each one. (The
# loader and parser add syntax-*, io-error, import-cycle, import-not-found, duplicate-field.)
_ERRORS = (
    "undefined-kind undefined-name undefined-function undefined-class class-as-value "
    "undefined-stage undefined-component not-a-component component-not-in-task duplicate-name "
    "duplicate-label wrong-arity wrong-kind type-mismatch bad-member unknown-attribute "
    "missing-attribute expression-too-deep gate-unbound-role implicit-gripper "
    "misplaced-at-trigger quantifier-outside-task recursive-call mask-mismatch mask-not-binary "
    "mask-without-bind missing-field out-of-range unknown-regularizer bad-goal reserved-name"
)
_WARNINGS = (
    "unreachable-gate shadowed-gate unused-param unused-role unused-declaration "
    "overlapping-bind unbound-task-component"
)
CODES: dict[str, str] = {
    **{c: "error" for c in _ERRORS.split()},
    **{c: "warning" for c in _WARNINGS.split()},
}


def run_checks(spec: ir.Spec) -> list[Diagnostic]:
    """Every diagnostic of every rule, sorted (``diagnostics.sort_key``), duplicates removed."""
    seen: set[tuple] = set()
    out: list[Diagnostic] = []
    for rule in RULES:
        for d in rule.check(spec):
            key = (d.code, d.message, str(d.span))
            if key not in seen:
                seen.add(key)
                out.append(d)
    return sorted(out, key=sort_key)
