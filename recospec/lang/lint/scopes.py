"""Which names an expression may use, by where it is written (docs/diagnostics.md, "Names").

- a function body (component, gate, def) sees only its parameters, and no quantifier;
- a role's ``where`` / ``choose`` sees the roles declared so far (the role itself included),
  shadowing the task's entities, and the task's classes as quantifier domains;
- a failure's ``complete STAGE when ...`` sees every role of the failure, shadowing the task's
  entities (the roles it names are filled like those the binds name);
- a bind's ``gate`` rule sees the roles that bind passes to its component, shadowing the task's
  entities; another role of the failure is hidden (a gate binds the same grounded entities as
  its component), unless a task entity of that name exists, which it then names;
- the task's ``success``, rubric and task-level ``bind`` see the task's entities; in
  ``credit W per C when P`` the class name ``C`` stands for one instance.

The runtime and the compiler may reuse these rules through :func:`task_symbols`,
:func:`resolve_label` and the scope builders; nothing here reports a diagnostic itself.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Literal

from recospec.lang import ir
from recospec.lang.diagnostics import SourceSpan
from recospec.lang.labels import normalize_label
from recospec.lang.typesys import Type, entity

Origin = Literal["param", "role", "entity", "instance", "variable", "class"]


@dataclass(frozen=True)
class Symbol:
    name: str
    type: Type
    origin: Origin
    span: SourceSpan | None = None


@dataclass(frozen=True)
class Hidden:
    """A name that exists nearby but may not be used here, and the words that say why."""

    code: str
    message: str
    hint: str | None = None


@dataclass(frozen=True)
class Scope:
    what: str  # what a name may be here: "a parameter of gate 'holding'"
    context: str  # where the expression is: "the body of gate 'holding'"
    symbols: Mapping[str, Symbol] = field(default_factory=dict)
    hidden: Mapping[str, Hidden] = field(default_factory=dict)
    classes: Mapping[str, ir.ClassDecl] = field(default_factory=dict)
    function: str | None = None  # the function whose body this is, if any
    at_trigger_allowed: bool = True

    def lookup(self, name: str) -> Symbol | None:
        return self.symbols.get(name)

    def with_symbol(self, symbol: Symbol) -> Scope:
        return replace(self, symbols={**self.symbols, symbol.name: symbol})


def kind_names(idents) -> frozenset[str]:
    return frozenset(i.name for i in idents)


def function_scope(fn: ir.FunctionDecl) -> Scope:
    symbols: dict[str, Symbol] = {}
    for p in fn.params:
        symbols.setdefault(p.name, Symbol(p.name, entity(kind_names(p.kinds)), "param", p.span))
    return Scope(
        what=f"a parameter of {fn.category} '{fn.name}'",
        context=f"the body of {fn.category} '{fn.name}'",
        symbols=symbols,
        function=fn.name,
    )


def task_symbols(task: ir.TaskDecl) -> dict[str, Symbol]:
    """The task's entities, class instances and class names; the first declaration wins."""
    symbols: dict[str, Symbol] = {}
    for e in task.entities:
        symbols.setdefault(e.name, Symbol(e.name, entity({e.kind.name}), "entity", e.span))
    for c in task.classes:
        t = entity({c.kind.name})
        symbols.setdefault(c.name, Symbol(c.name, t, "class", c.span))
        for inst in c.instances:
            symbols.setdefault(inst, Symbol(inst, t, "instance", c.span))
    return symbols


def task_classes(task: ir.TaskDecl) -> dict[str, ir.ClassDecl]:
    classes: dict[str, ir.ClassDecl] = {}
    for c in task.classes:
        classes.setdefault(c.name, c)
    return classes


def task_scope(task: ir.TaskDecl, context: str) -> Scope:
    return Scope(
        what=f"an entity of task '{task.name}'",
        context=context,
        symbols=task_symbols(task),
        classes=task_classes(task),
        at_trigger_allowed=False,
    )


def credit_scope(task: ir.TaskDecl, credit: ir.Credit) -> Scope:
    """``credit W per C when P``: inside P the class name C is one instance of C."""
    scope = task_scope(task, f"a rubric credit of task '{task.name}'")
    if credit.per is not None:
        klass = scope.classes.get(credit.per.name)
        if klass is not None:
            scope = scope.with_symbol(
                Symbol(klass.name, entity({klass.kind.name}), "instance", klass.span)
            )
    return scope


def role_symbol(role: ir.RoleDecl) -> Symbol:
    return Symbol(role.name, entity(kind_names(role.kinds)), "role", role.span)


def role_scope(task: ir.TaskDecl, failure: ir.FailureDecl, index: int, clause: str) -> Scope:
    """The scope of the ``where`` or ``choose`` clause of ``failure.roles[index]``."""
    role = failure.roles[index]
    symbols = task_symbols(task)
    for r in failure.roles[: index + 1]:
        symbols[r.name] = role_symbol(r)
    hidden: dict[str, Hidden] = {}
    for r in failure.roles[index + 1 :]:
        if r.name not in symbols:
            hidden[r.name] = Hidden(
                "undefined-name",
                f"expected a role declared before '{role.name}' or an entity of task "
                f"'{task.name}', found role '{r.name}', declared later",
                f"roles fill in declaration order: move role '{r.name}' above '{role.name}'",
            )
    return Scope(
        what=f"a role of failure '{failure.name}' declared so far or an entity of task "
        f"'{task.name}'",
        context=f"the {clause} clause of role '{role.name}' in failure '{failure.name}'",
        symbols=symbols,
        hidden=hidden,
        classes=task_classes(task),
        at_trigger_allowed=False,
    )


def bind_text(bind: ir.BindDecl) -> str:
    return f"{bind.component.name}({', '.join(a.name for a in bind.args)})"


def gate_scope(task: ir.TaskDecl, failure: ir.FailureDecl, bind: ir.BindDecl) -> Scope:
    """The scope of a ``gate`` rule inside ``bind``: its bound roles, then task entities."""
    symbols = task_symbols(task)
    bound = {a.name for a in bind.args}
    hidden: dict[str, Hidden] = {}
    for r in failure.roles:
        if r.name in bound:
            symbols[r.name] = role_symbol(r)
        elif r.name not in symbols:
            hidden[r.name] = Hidden(
                "gate-unbound-role",
                f"expected a role bound by {bind_text(bind)}, found role '{r.name}'",
                "a gate is bound to the same entities as its component: gate a component "
                f"that binds '{r.name}', or name a task entity instead",
            )
    return Scope(
        what=f"a role bound by {bind_text(bind)} or an entity of task '{task.name}'",
        context=f"the gate of {bind_text(bind)} in failure '{failure.name}'",
        symbols=symbols,
        hidden=hidden,
        classes=task_classes(task),
    )


def completion_scope(task: ir.TaskDecl, failure: ir.FailureDecl, c: ir.Completion) -> Scope:
    """The scope of ``complete STAGE when ...``: every role of the failure, then task entities."""
    symbols = task_symbols(task)
    for r in failure.roles:
        symbols[r.name] = role_symbol(r)
    return Scope(
        what=f"a role of failure '{failure.name}' or an entity of task '{task.name}'",
        context=f"the completion of stage '{c.stage.name}' in failure '{failure.name}'",
        symbols=symbols,
        classes=task_classes(task),
    )


def resolve_label(task: ir.TaskDecl, label: str) -> tuple[str, ...]:
    """The entity names a label (``from LABEL``) resolves to: an entity, a class's instances,
    or every entity and class with a name or alias that normalizes to the same string."""
    wanted = normalize_label(label)
    out: list[str] = []
    for e in task.entities:
        if wanted in {normalize_label(s) for s in (e.name, *e.aliases)}:
            out.append(e.name)
    for c in task.classes:
        if wanted in {normalize_label(s) for s in (c.name, *c.aliases)}:
            out.extend(c.instances)
        else:
            out.extend(i for i in c.instances if normalize_label(i) == wanted)
    return tuple(dict.fromkeys(out))
