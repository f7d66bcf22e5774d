"""A task's vocabulary: normalized labels of failures, stages and entities, built once per task."""

from __future__ import annotations

from dataclasses import dataclass, field

from recospec.lang import ir
from recospec.lang.labels import normalize_label
from recospec.lang.memo import by_identity


@dataclass
class Vocabulary:
    failures: dict[str, str] = field(default_factory=dict)  # normalized label -> failure name
    stages: dict[str, str] = field(default_factory=dict)
    entities: dict[str, tuple[str, ...]] = field(default_factory=dict)  # label -> entities
    names: dict[str, tuple[str, ...]] = field(default_factory=dict)  # exact name -> entities
    order: dict[str, int] = field(default_factory=dict)


def _add(table: dict, label: str, value) -> None:
    key = normalize_label(label)
    if key and key not in table:
        table[key] = value


def build_vocabulary(task: ir.TaskDecl) -> Vocabulary:
    v = Vocabulary()
    for f in task.failures:
        _add(v.failures, f.name, f.name)
    for f in task.failures:
        for a in f.aliases:
            _add(v.failures, a, f.name)
    for s in task.stages:
        _add(v.stages, s.name, s.name)
    for s in task.stages:
        for a in s.aliases:
            _add(v.stages, a, s.name)
    labels: dict[str, list[str]] = {}

    def add_entities(label: str, entities: tuple[str, ...]):
        key = normalize_label(label)
        if not key:
            return
        bucket = labels.setdefault(key, [])
        bucket.extend(e for e in entities if e not in bucket)

    for e in task.entities:
        v.names[e.name] = (e.name,)
        add_entities(e.name, (e.name,))
        for a in e.aliases:
            add_entities(a, (e.name,))
    for c in task.classes:
        v.names[c.name] = c.instances
        add_entities(c.name, c.instances)
        for a in c.aliases:
            add_entities(a, c.instances)
        for inst in c.instances:
            v.names[inst] = (inst,)
            add_entities(inst, (inst,))
    v.entities = {k: tuple(vs) for k, vs in labels.items()}
    # the pool's canonical order: declaration order in the source (classes expand in place)
    v.order = {name: i for i, name in enumerate(_declaration_order(task))}
    return v


def _declaration_order(task: ir.TaskDecl) -> list[str]:
    items: list[tuple[int, int, list[str]]] = []
    for e in task.entities:
        items.append((e.span.line if e.span else 0, e.span.column if e.span else 0, [e.name]))
    for c in task.classes:
        items.append((c.span.line if c.span else 0, c.span.column if c.span else 0, list(c.instances)))
    items.sort(key=lambda t: (t[0], t[1]))
    return [name for _, _, names in items for name in names]


@by_identity(maxsize=256)
def vocabulary(task: ir.TaskDecl) -> Vocabulary:
    return build_vocabulary(task)
