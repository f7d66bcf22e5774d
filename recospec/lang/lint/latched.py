"""Rule: ``latched`` appears only where an episode since the trigger exists.

``latched(p)`` is true from the first step ``p`` held since the recovery was triggered, so it
needs the steps of an episode: gates, gate rules, ``complete`` clauses, components and defs
have them. Role filters (decided once, on the trigger state), ``success`` and rubric
conditions (judged on one state, with no trigger) do not. A call to a function that uses
``latched``, directly or through its own calls, counts as a use.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.infer import expression_diagnostics

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"misplaced-latched": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    return [d for d in expression_diagnostics(spec) if d.code == "misplaced-latched"]
