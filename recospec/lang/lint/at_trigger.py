"""Rule: ``at_trigger`` appears only where a trigger state exists and is not already read.

Allowed in component, gate and def bodies and in a bind's gate rules. Not allowed in role
filters (``where``/``choose`` are evaluated on the trigger state itself, so the wrapper would
be a no-op that hides a mistake), in ``success`` or rubric conditions (they are evaluated
without any recovery trigger), or inside another ``at_trigger`` (its whole argument is already
read at the trigger). A call to a function that uses ``at_trigger``, directly or through its
own calls, counts as a use.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.infer import expression_diagnostics

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"misplaced-at-trigger": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    return [d for d in expression_diagnostics(spec) if d.code == "misplaced-at-trigger"]
