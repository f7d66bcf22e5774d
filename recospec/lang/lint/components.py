"""Rule: a task's components list and every bind name a reward component the task lists.

The components list fixes K and the order of the reward mask, so it may name only
``component`` declarations; a bind (in a failure or at task level) may name only a component
in that list, or the compiler would build a term the mask cannot select.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.builtins import BUILTINS
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.report import did_you_mean, error, names_text
from recospec.lang.lint.sites import all_binds, all_tasks

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {
    "component-not-in-task": "error",
    "not-a-component": "error",
    "undefined-component": "error",
}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for task in all_tasks(spec):
        for ident in task.components:
            out += _component_ref(spec, ident)
        listed = task.component_names
        for failure, bind in all_binds(task):
            problems = _component_ref(spec, bind.component)
            out += problems
            if not problems and task.components and bind.component.name not in listed:
                owner = f"failure '{failure.name}'" if failure else f"task '{task.name}'"
                out.append(
                    error(
                        "component-not-in-task",
                        f"expected a component of task '{task.name}' ({names_text(listed)}), "
                        f"found '{bind.component.name}' bound in {owner}",
                        bind.component,
                        f"add '{bind.component.name}' to the task's components list (and "
                        "its masks), or remove the bind",
                    )
                )
    return out


def _component_ref(spec: ir.Spec, ident: ir.Ident) -> list[Diagnostic]:
    fn = spec.functions.get(ident.name)
    components = [f.name for f in spec.functions.values() if f.category == "component"]
    if ident.name in BUILTINS or (fn is not None and fn.category != "component"):
        what = "builtin" if ident.name in BUILTINS else fn.category
        return [
            error(
                "not-a-component",
                f"expected a component, found {what} '{ident.name}'",
                ident,
                "only 'component' declarations are reward terms; gates apply inside a "
                "bind's 'gate' rules",
            )
        ]
    if fn is None:
        return [
            error(
                "undefined-component",
                f"expected a component ({names_text(components)}), found '{ident.name}'",
                ident,
                did_you_mean(ident.name, components) or "declare it, or import stdlib.reco",
            )
        ]
    return []
