"""Rule: stage names in a failure's ``stages``, its ``complete`` clauses, and in gate and ``off``
rules are stages of the task; a ``complete`` or ``off`` stage is one the failure allows, and a
stage has at most one ``complete``.

Two warnings go with it: a gate rule for a stage its failure never allows can never apply
(``unreachable-gate``), and a stage already covered by an earlier rule of the same bind never
reaches the later one, since the first matching rule wins (``shadowed-gate``).
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.labels import normalize_label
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
            out += _completions(task, stages, failure)
            for bind in failure.binds:
                out += _gate_rules(task, stages, failure, bind)
                out += [_stage_of_failure(task, stages, failure, s, "off") for s in bind.off]
    return [d for d in out if d is not None]


def _stage_of_failure(task, stages, failure, ident, what: str) -> Diagnostic | None:
    """A ``complete`` or ``off`` stage must be one the failure lists (it moves through those)."""
    if ident.name not in stages:
        return _undefined(task, stages, ident)
    allowed = [s.name for s in failure.stages]
    if ident.name in allowed:
        return None
    return error(
        "undefined-stage",
        f"expected a stage failure '{failure.name}' allows ({names_text(allowed)}) after "
        f"'{what}', found '{ident.name}'",
        ident,
        f"add '{ident.name}' to the failure's stages, or drop it here",
    )


def _completions(task, stages, failure: ir.FailureDecl) -> list[Diagnostic | None]:
    out: list[Diagnostic | None] = []
    seen: dict[str, int] = {}
    for c in failure.completions:
        out.append(_stage_of_failure(task, stages, failure, c.stage, "complete"))
        name = c.stage.name
        if name in seen:
            out.append(error(
                "duplicate-name",
                f"expected one `complete {name}` in failure '{failure.name}', found another "
                f"(first on line {seen[name]})",
                c,
                "a stage completes when one predicate holds: join the two with `or`",
            ))
        seen.setdefault(name, c.span.line if c.span else 0)
    return out


def _undefined(task: ir.TaskDecl, stages: list[str], ident: ir.Ident) -> Diagnostic:
    return error(
        "undefined-stage",
        f"expected a stage of task '{task.name}' ({names_text(stages)}), found '{ident.name}'",
        ident,
        _alias_hint(task, ident.name)
        or did_you_mean(ident.name, stages)
        or f"declare 'stage {ident.name}' in the task",
    )


def _alias_hint(task: ir.TaskDecl, name: str) -> str | None:
    """When the name is an alias of a stage: a spec names stages, aliases are the VLM's."""
    wanted = normalize_label(name)
    for stage in task.stages:
        alias = next((a for a in stage.aliases if normalize_label(a) == wanted), None)
        if alias is not None:
            return (f"\"{alias}\" is an alias of stage '{stage.name}': aliases are the labels a "
                    f"VLM may report, the spec names the stage itself; write '{stage.name}'")
    return None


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
