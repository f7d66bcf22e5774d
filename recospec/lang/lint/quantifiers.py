"""Rule: quantifiers appear only in task-level expressions, over a class of the task.

``all/any/count/sum(x in C: ...)`` unroll over the instances of class ``C`` when a reward is
bound. A function body sees only its parameters, so it has no class to range over; an unknown
domain is ``undefined-class`` (rule ``names``).
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.infer import expression_diagnostics

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"quantifier-outside-task": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    return [d for d in expression_diagnostics(spec) if d.code == "quantifier-outside-task"]
