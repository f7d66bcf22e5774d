"""Every concrete entity of a task: class instances expanded, with kind, attributes and goal."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from recospec.lang import ir
from recospec.lang.memo import by_identity


@dataclass(frozen=True)
class EntityInfo:
    name: str
    kind: str
    attrs: Mapping[str, float]
    goal: str | None
    klass: str | None



@by_identity(maxsize=256)
def task_entities(spec: ir.Spec, task: ir.TaskDecl) -> dict[str, EntityInfo]:
    """Every concrete entity of a task (class instances expanded) with kind, attributes, goal."""
    return _task_entities(spec, task)


def _task_entities(spec: ir.Spec, task: ir.TaskDecl) -> dict[str, EntityInfo]:
    goals: dict[str, str] = {}
    class_instances = {c.name: c.instances for c in task.classes}
    for g in task.goals:
        for source in class_instances.get(g.source.name, (g.source.name,)):
            goals[source] = g.target.name
    out: dict[str, EntityInfo] = {}

    def attrs_for(kind: str, given: tuple[ir.AttrValue, ...]) -> dict[str, float]:
        values: dict[str, float] = {}
        kind_decl = spec.kinds.get(kind)
        if kind_decl is not None:
            for a in kind_decl.attrs:
                if a.default is not None:
                    values[a.name] = a.default
        for a in given:
            values[a.name] = a.value
        return values

    for ent in task.entities:
        out[ent.name] = EntityInfo(ent.name, ent.kind.name, attrs_for(ent.kind.name, ent.attrs),
                                   goals.get(ent.name), None)
    for cls in task.classes:
        attrs = attrs_for(cls.kind.name, cls.attrs)
        for inst in cls.instances:
            out[inst] = EntityInfo(inst, cls.kind.name, attrs, goals.get(inst), cls.name)
    return out


