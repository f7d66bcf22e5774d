"""Every place a spec holds an expression, with its scope and the type it must have."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from recospec.lang import ir
from recospec.lang.lint import scopes
from recospec.lang.lint.scopes import Scope
from recospec.lang.lint.walk import calls
from recospec.lang.typesys import BOOL, NUMBER, Type, value_type


@dataclass(frozen=True)
class Site:
    expr: ir.Expr
    scope: Scope
    expected: Type
    task: ir.TaskDecl | None = None
    failure: ir.FailureDecl | None = None


def function_sites(spec: ir.Spec) -> Iterator[Site]:
    for module in spec.modules:
        for fn in module.functions:
            yield Site(fn.body, scopes.function_scope(fn), value_type(fn.returns))


def task_sites(task: ir.TaskDecl) -> Iterator[Site]:
    if task.success is not None:
        scope = scopes.task_scope(task, f"the success predicate of task '{task.name}'")
        yield Site(task.success, scope, BOOL, task)
    if task.rubric is not None:
        for credit in task.rubric.credits:
            yield Site(credit.when, scopes.credit_scope(task, credit), BOOL, task)
    for failure in task.failures:
        yield from failure_sites(task, failure)


def failure_sites(task: ir.TaskDecl, failure: ir.FailureDecl) -> Iterator[Site]:
    for i, role in enumerate(failure.roles):
        if role.where is not None:
            scope = scopes.role_scope(task, failure, i, "where")
            yield Site(role.where, scope, BOOL, task, failure)
        if role.choose_by is not None:
            scope = scopes.role_scope(task, failure, i, "choose")
            yield Site(role.choose_by, scope, NUMBER, task, failure)
    for bind in failure.binds:
        for rule in bind.gates:
            yield Site(rule.expr, scopes.gate_scope(task, failure, bind), BOOL, task, failure)
    for c in failure.completions:
        yield Site(c.expr, scopes.completion_scope(task, failure, c), BOOL, task, failure)


def expression_sites(spec: ir.Spec) -> Iterator[Site]:
    yield from function_sites(spec)
    for module in spec.modules:
        for task in module.tasks:
            yield from task_sites(task)


def all_tasks(spec: ir.Spec) -> Iterator[ir.TaskDecl]:
    """Every task of every module, duplicates included (``spec.tasks`` keeps one per name)."""
    for module in spec.modules:
        yield from module.tasks


def all_functions(spec: ir.Spec) -> Iterator[ir.FunctionDecl]:
    for module in spec.modules:
        yield from module.functions


def all_binds(task: ir.TaskDecl) -> Iterator[tuple[ir.FailureDecl | None, ir.BindDecl]]:
    """The task-level binds (failure None), then each failure's binds."""
    for bind in task.binds:
        yield None, bind
    for failure in task.failures:
        for bind in failure.binds:
            yield failure, bind


def kind_refs(spec: ir.Spec) -> Iterator[ir.Ident]:
    """Every use of a kind name: parameters, entities, classes and roles."""
    for fn in all_functions(spec):
        for p in fn.params:
            yield from p.kinds
    for task in all_tasks(spec):
        for decl in (*task.entities, *task.classes):
            yield decl.kind
        for failure in task.failures:
            for role in failure.roles:
                yield from role.kinds


def task_roots(task: ir.TaskDecl) -> set[str]:
    """The functions a task uses directly: its components, binds and calls in its expressions."""
    roots = set(task.component_names)
    roots |= {b.component.name for _, b in all_binds(task)}
    roots |= {c.func for site in task_sites(task) for c in calls(site.expr)}
    return roots
