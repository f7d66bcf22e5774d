"""The stage machine a plan carries (docs/rewards.md).

Which stages M4 tracks, each term's gate in each of them (``off``, or its first matching gate
rule), and the roles the completions name.
"""

from __future__ import annotations

from recospec.compiler.plan import StageGate
from recospec.lang import ir
from recospec.lang.analysis import referenced_names
from recospec.lang.memo import by_first_identity, by_identity


def tracked_stages(failure: ir.FailureDecl, stage: str) -> tuple[str, ...]:
    """The stages M4 tracks: the failure's, in order; a failure without a ``stages`` list stays
    in the descriptor's stage."""
    return tuple(s.name for s in failure.stages) or (stage,)


@by_first_identity(maxsize=4096)
def stage_gates(bind: ir.BindDecl, stages: tuple[str, ...]) -> tuple[StageGate, ...]:
    """A bind's gate in each tracked stage: ``off``, else its first matching gate rule
    (remembered per bind node and stages: IR nodes are immutable)."""
    off = {s.name for s in bind.off}
    out = []
    for stage in stages:
        if stage in off:
            out.append(StageGate(stage, off=True))
            continue
        expr, rule = select_gate(bind, stage)
        out.append(StageGate(stage, expr, rule))
    return tuple(out)


@by_identity(maxsize=1024)
def completion_roles(failure: ir.FailureDecl) -> dict[str, list[str]]:
    """The roles the failure's completions name, each with the stages whose completion does."""
    roles = {r.name for r in failure.roles}
    out: dict[str, list[str]] = {}
    for c in failure.completions:
        for name in sorted(referenced_names(c.expr) & roles):
            out.setdefault(name, []).append(c.stage.name)
    return out


def select_gate(bind: ir.BindDecl, stage: str) -> tuple[ir.Expr | None, str | None]:
    """The first gate rule of a binding whose stage list contains ``stage`` (or ``*``)."""
    for rule in bind.gates:
        if rule.stages is None:
            return rule.expr, "*"
        names = [s.name for s in rule.stages]
        if stage in names:
            return rule.expr, ", ".join(names)
    return None, None
