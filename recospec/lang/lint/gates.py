"""Rule: a gate rule uses only the roles its component's bind passes (plus task entities).

The compiler binds a gate "to the same grounded entities used by the corresponding reward
term" (the paper, Algorithm 1), so the roles a ``gate`` rule inside ``bind C(a, b) { ... }``
names must be among ``a, b``. A name that is both a role and a task entity (``gripper``) and
is not bound names the task entity. The scope of a gate rule (``scopes.gate_scope``) hides
the other roles; the type walk reports each use.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.infer import expression_diagnostics

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"gate-unbound-role": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    return [d for d in expression_diagnostics(spec) if d.code == "gate-unbound-role"]
