"""Rule: entities and classes give their kind's attributes, classes have instances, goals
point at entities.

An entity (or class) must give every attribute of its kind that has no default and may give
only attributes its kind declares. ``class c[N]`` needs N >= 1. A goal's target is one entity
(not a class: ``goal(e)`` must name a single place) other than the source itself.
"""

from __future__ import annotations

import difflib

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic, Note
from recospec.lang.lint.report import error, names_text
from recospec.lang.lint.sites import all_tasks

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {
    "bad-goal": "error",
    "missing-attribute": "error",
    "out-of-range": "error",
    "unknown-attribute": "error",
}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for task in all_tasks(spec):
        for decl in (*task.entities, *task.classes):
            out += _attributes(spec, decl)
        out += [
            error(
                "out-of-range",
                f"expected at least 1 instance of class '{c.name}', found {c.count}",
                c,
                f"write class {c.name}[1] or more; for no instance, remove the class",
            )
            for c in task.classes
            if c.count < 1
        ]
        out += _goals(task)
    return out


def _attributes(spec: ir.Spec, decl: ir.EntityDecl | ir.ClassDecl) -> list[Diagnostic]:
    kind = spec.kinds.get(decl.kind.name)
    if kind is None:
        return []  # undefined-kind
    declared = {a.name: a for a in kind.attrs}
    given = {a.name for a in decl.attrs}
    what = "class" if isinstance(decl, ir.ClassDecl) else "entity"
    required = [a.name for a in kind.attrs
                if a.default is None and a.name not in given and a.type == "number"]
    out, meant = [], set()
    for a in decl.attrs:
        if a.name in declared:
            continue
        close = difflib.get_close_matches(a.name, sorted(declared), n=1, cutoff=0.6)
        notes = ()
        if close and close[0] in required:  # `raduis = 0.1`: radius is missing for this reason
            meant.add(close[0])
            notes = (Note(message=f"so '{close[0]}', which kind '{kind.name}' requires, is "
                                  f"missing from {what} '{decl.name}'", span=decl.span),)
        out.append(error(
            "unknown-attribute",
            f"expected an attribute of kind {kind.name} "
            f"({names_text(declared) if declared else 'it declares none'}), found '{a.name}'",
            a,
            f"did you mean '{close[0]}'?" if close else
            f"declare '{a.name}' in kind '{kind.name}', or remove it here",
        ).model_copy(update={"notes": notes}))
    out += [
        error(
            "missing-attribute",
            f"expected a value for attribute '{name}' of kind '{kind.name}' in {what} "
            f"'{decl.name}', found none",
            decl,
            f"add '{name} = ...' to '{decl.name}', or give the attribute a default",
        )
        for name in required
        if name not in meant
    ]
    return out


def _goals(task: ir.TaskDecl) -> list[Diagnostic]:
    classes = {c.name for c in task.classes}
    out = []
    for goal in task.goals:
        if goal.target.name in classes:
            out.append(
                error(
                    "bad-goal",
                    f"expected one entity as the goal of '{goal.source.name}', found class "
                    f"'{goal.target.name}'",
                    goal.target,
                    f"name one instance, such as {goal.target.name}_1",
                )
            )
        elif goal.target.name == goal.source.name:
            out.append(
                error(
                    "bad-goal",
                    f"expected a goal other than '{goal.source.name}' itself, found "
                    f"'{goal.target.name}'",
                    goal.target,
                    "a goal says where the entity goes: name the receptacle or surface",
                )
            )
    return out
