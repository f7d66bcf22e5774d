"""Lint rules: one per module, each a pure function ``diagnose(spec) -> [Diagnostic]``.

Each rule module also lists the codes it emits (``CODES``, code -> level); :data:`CODES` here
is built from those. :func:`lint` runs every rule over the whole loaded spec (the root module and all it
imports) and returns every problem found, sorted by file, line, column and code. The codes,
what triggers each and how to fix it are listed in docs/diagnostics.md.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic, sort_key
from recospec.lang.lint import (
    aliases,
    arity,
    at_trigger,
    components,
    duplicates,
    entities,
    folding,
    gates,
    gripper,
    kinds,
    latched,
    masks,
    names,
    nesting,
    quantifiers,
    recursion,
    reserved,
    stages,
    start,
    task_binds,
    tasks,
    types,
    unused,
)

RULES = (
    names,
    reserved,
    duplicates,
    aliases,
    components,
    stages,
    arity,
    kinds,
    types,
    gates,
    gripper,
    at_trigger,
    latched,
    quantifiers,
    recursion,
    nesting,
    masks,
    task_binds,
    tasks,
    entities,
    start,
    unused,
)


# Every code the rules emit, with its level, from the rules' own tables; docs/diagnostics.md
# describes each one. (The loader and parser add syntax-*, io-error, import-cycle,
# import-not-found, duplicate-field.)
INTERNAL_ERROR = "internal-error"
CODES: dict[str, str] = {code: level for rule in RULES for code, level in rule.CODES.items()}
CODES[INTERNAL_ERROR] = "error"


def lint(spec: ir.Spec) -> list[Diagnostic]:
    """Every diagnostic of every rule, sorted (``diagnostics.sort_key``), duplicates removed,
    follow-ons folded into their cause as notes (``folding.py``).

    A rule that crashes (a bug of ours, not of the spec) becomes one ``internal-error``
    diagnostic naming the rule, so the other rules still report and no traceback escapes.
    """
    seen: set[tuple] = set()
    out: list[Diagnostic] = []
    for rule in RULES:
        for d in _diagnose(rule, spec):
            key = (d.code, d.message, str(d.span))
            if key not in seen:
                seen.add(key)
                out.append(d)
    return folding.fold(spec, sorted(out, key=sort_key))


def _diagnose(rule, spec: ir.Spec) -> list[Diagnostic]:
    try:
        return list(rule.diagnose(spec))
    except Exception as exc:  # noqa: BLE001 - a crashing rule must not hide the others
        name = rule.__name__.rpartition(".")[2]
        return [Diagnostic(
            code=INTERNAL_ERROR, level="error",
            message=f"expected rule '{name}' to finish, found it crashed with "
                    f"{type(exc).__name__}: {str(exc)[:200]}",
            span=None,
            hint="this is a bug in recospec, not in the spec; please report it with the spec",
        )]
