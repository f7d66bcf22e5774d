"""Rule: a task (and each failure) has the fields the compiler needs, with sensible numbers.

A task needs an instruction (the VLM's prompt), a components list (K and the mask order) and
at least one stage (the descriptor's stage vocabulary); a failure needs its ``stages``.
``min_confidence`` lies in [0, 1]; regularizers are the four the paper uses (lambda1, lambda2,
action_delta, sign_flip) and are not negative; rubric weights and the complete score are not
negative.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.report import did_you_mean, error, names_text
from recospec.lang.lint.sites import all_tasks

REGULARIZERS = ("lambda1", "lambda2", "action_delta", "sign_flip")

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"missing-field": "error", "out-of-range": "error", "unknown-regularizer": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for task in all_tasks(spec):
        out += _fields(task)
        out += _numbers(task)
    return out


def _missing(what: str, owner: str, node: ir.Node, hint: str) -> Diagnostic:
    return error("missing-field", f"expected {what} in {owner}, found none", node, hint)


def _fields(task: ir.TaskDecl) -> list[Diagnostic]:
    owner = f"task '{task.name}'"
    out = []
    if task.instruction is None:
        out.append(_missing("an instruction", owner, task, 'add: instruction "..."'))
    if not task.components:
        out.append(_missing("a components list", owner, task, "add: components dist, grasp"))
    if not task.stages:
        out.append(_missing("a stage", owner, task, "add: stage reach"))
    out += [
        _missing(
            "a stages list", f"failure '{f.name}'", f, "add: stages reach, grasp, ..."
        )
        for f in task.failures
        if not f.stages
    ]
    return out


def _out_of_range(expected: str, found: float, node: ir.Node, hint: str | None = None):
    return error("out-of-range", f"expected {expected}, found {found:g}", node,
                 hint or "write 0 or more here (0 turns it off)")


def _numbers(task: ir.TaskDecl) -> list[Diagnostic]:
    out = []
    mc = task.min_confidence
    if mc is not None and not 0 <= mc <= 1:
        out.append(_out_of_range("min_confidence in [0, 1]", mc, task,
                                 "a confidence is a probability: write a number from 0 to 1"))
    for failure in task.failures:
        out += [_out_of_range(f"a non-negative amount after `pays` for stage '{c.stage.name}'",
                              c.pays, c) for c in failure.completions if c.pays < 0]
    for reg in task.regularization:
        if reg.value is None:
            if reg.name not in ir.REGULARIZATION_PRESETS:
                out.append(error(
                    "unknown-regularizer",
                    f"expected a regularizer preset ({names_text(ir.REGULARIZATION_PRESETS)}) "
                    f"or `name = value`, found '{reg.name}'",
                    reg,
                    did_you_mean(reg.name, [*ir.REGULARIZATION_PRESETS, *REGULARIZERS])
                    or f"name a preset ({names_text(ir.REGULARIZATION_PRESETS)}) or give a "
                    f"coefficient: {REGULARIZERS[0]} = 0.01",
                ))
            continue
        if reg.name not in REGULARIZERS:
            out.append(
                error(
                    "unknown-regularizer",
                    f"expected a regularizer ({names_text(REGULARIZERS)}), found '{reg.name}'",
                    reg,
                    did_you_mean(reg.name, REGULARIZERS)
                    or "the penalties are the paper's four: " + names_text(REGULARIZERS),
                )
            )
        elif reg.value < 0:
            out.append(_out_of_range(f"a non-negative value for '{reg.name}'", reg.value, reg))
    if task.rubric is not None:
        out += [
            _out_of_range("a non-negative credit weight", c.weight, c)
            for c in task.rubric.credits
            if c.weight < 0
        ]
        if task.rubric.complete is not None and task.rubric.complete < 0:
            out.append(
                _out_of_range("a non-negative complete score", task.rubric.complete, task.rubric)
            )
    return out
