"""Rule: stage names in a failure's ``stages`` and in gate rules are stages of the task.

Two warnings go with it: a gate rule for a stage its failure never allows can never apply
(``unreachable-gate``), and a stage already covered by an earlier rule of the same bind never
reaches the later one, since the first matching rule wins (``shadowed-gate``).
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.report import did_you_mean, error, names_text, warning
from recospec.lang.lint.scopes import bind_text
from recospec.lang.lint.sites import all_tasks

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"undefined-stage": "error", "shadowed-gate": "warning", "unreachable-gate": "warning"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for task in all_tasks(spec):
        stages = [s.name for s in task.stages]
        for failure in task.failures:
            out += [_undefined(task, stages, s) for s in failure.stages if s.name not in stages]
            for bind in failure.binds:
                out += _gate_rules(task, stages, failure, bind)
    return out


def _undefined(task: ir.TaskDecl, stages: list[str], ident: ir.Ident) -> Diagnostic:
    return error(
        "undefined-stage",
        f"expected a stage of task '{task.name}' ({names_text(stages)}), found '{ident.name}'",
        ident,
        did_you_mean(ident.name, stages) or f"declare 'stage {ident.name}' in the task",
    )


def _gate_rules(
    task: ir.TaskDecl, stages: list[str], failure: ir.FailureDecl, bind: ir.BindDecl
) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    allowed = [s.name for s in failure.stages]
    covered: dict[str, int] = {}
    star_line: int | None = None
    for rule in bind.gates:
        line = rule.span.line if rule.span else 0
        if rule.stages is None:
            if star_line is not None:
                out.append(_shadowed(bind, "*", star_line, rule))
            star_line = line if star_line is None else star_line
            continue
        for ident in rule.stages:
            name = ident.name
            if name not in stages:
                out.append(_undefined(task, stages, ident))
            elif failure.stages and name not in allowed:
                out.append(
                    warning(
                        "unreachable-gate",
                        f"expected a stage failure '{failure.name}' allows "
                        f"({names_text(allowed)}), found '{name}'",
                        ident,
                        f"add '{name}' to the failure's stages, or drop it from the gate rule",
                    )
                )
            earlier = star_line if star_line is not None else covered.get(name)
            if earlier is not None:
                out.append(_shadowed(bind, name, earlier, ident))
            covered.setdefault(name, line)
    return out


def _shadowed(bind: ir.BindDecl, stage: str, line: int, where) -> Diagnostic:
    return warning(
        "shadowed-gate",
        f"expected one gate rule per stage in {bind_text(bind)}, found '{stage}' again "
        f"(first gated on line {line})",
        where,
        "the first rule whose stages match is used; remove or merge the later one",
    )
