"""Rule: a mask lists the task's components, by name, in the components list's order, as 0/1.

Masks are written by name exactly so this can be checked (docs/decisions.md): the compiler
reads ``reward_mask[k]`` as the k-th component of the task. A failure's mask may select only
components the failure binds, or every descriptor using that mask is rejected (missing_role).
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.report import error, names_text
from recospec.lang.lint.sites import all_tasks

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"mask-mismatch": "error", "mask-not-binary": "error", "mask-without-bind": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for task in all_tasks(spec):
        if task.mask is not None:
            out += _mask(task, task.mask, f"task '{task.name}'")
        for failure in task.failures:
            if failure.mask is None:
                continue
            out += _mask(task, failure.mask, f"failure '{failure.name}'")
            out += _unbound(failure)
    return out


def _mask(task: ir.TaskDecl, mask: ir.Mask, owner: str) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    expected = task.component_names
    found = tuple(e.component for e in mask.entries)
    if task.components and found != expected:
        out.append(
            error(
                "mask-mismatch",
                f"expected the mask of {owner} to list {names_text(expected)} (the task's "
                f"components, in order), found {names_text(found)}",
                mask,
                _mismatch_hint(expected, found),
            )
        )
    out += [
        error(
            "mask-not-binary",
            f"expected 0 or 1 for '{e.component}' in the mask of {owner}, found {e.value}",
            e,
            f"a mask selects a component (1) or leaves it out (0); to weigh '{e.component}', "
            "scale its component's body",
        )
        for e in mask.entries
        if e.value not in (0, 1)
    ]
    return out


def _unbound(failure: ir.FailureDecl) -> list[Diagnostic]:
    return [
        error(
            "mask-without-bind",
            f"expected a bind for '{e.component}', which the mask of failure "
            f"'{failure.name}' selects, found none",
            e,
            f"add 'bind {e.component}(...)' to the failure, or set '{e.component} = 0'",
        )
        for e in failure.mask.entries
        if e.value == 1 and failure.bind_for(e.component) is None
    ]


def _mismatch_hint(expected: tuple[str, ...], found: tuple[str, ...]) -> str:
    general = "write one entry per component, in the order of the task's components list"
    if len(expected) != len(found) or sorted(expected) == sorted(found):
        return general
    wrong = [(f, e) for f, e in zip(found, expected) if f != e]
    f, e = wrong[0]
    return f"'{f}' stands where the components list has '{e}': {general}"
