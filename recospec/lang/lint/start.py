"""Rule: a failure's ``start`` block says enough to build a scene, with names of the right kind.

A start block is compiled into a simulator initializer (``fetch/start_states.py``) without
ever running text from the spec, so everything it names must be checkable here:

- ``start-incomplete`` (error): no ``entity`` line, or no placement (``on``, ``in``, ``beside``,
  ``held``), and no ``hook`` to supply them. A scene needs both.
- ``start-unknown-name`` (error): the entity, surface or receptacle is not declared in the task.
- ``start-wrong-kind`` (error): ``on`` names no ``surface``, ``in``/``beside`` no ``receptacle``,
  or the failed ``entity`` is a gripper, surface, receptacle or articulated part (the block
  places a movable object).
- ``start-conflict`` (error): ``pose`` with ``held`` (a held object's pose is the grasp's).
- ``out-of-range`` (error, shared): ``progress`` outside [0, 1] (it is a probability).
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.report import did_you_mean, error
from recospec.lang.lint.sites import all_tasks

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"start-incomplete": "error", "start-unknown-name": "error",
         "start-wrong-kind": "error", "start-conflict": "error"}

#: Kinds a start block cannot place as the failed entity: fixed scene parts and the robot.
FIXED_KINDS = frozenset({"gripper", "surface", "receptacle", "articulated"})
#: The kind the place of each placement must be.
PLACE_KINDS = {"on": "surface", "in": "receptacle", "beside": "receptacle"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for task in all_tasks(spec):
        kinds = {e.name: e.kind.name for e in task.entities}
        kinds.update({c.name: c.kind.name for c in task.classes})
        for failure in task.failures:
            if failure.start is not None:
                out += _check(failure.name, failure.start, kinds)
    return out


def _check(failure: str, start: ir.StartDecl, kinds: dict[str, str]) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    if start.hook is None:
        missing = [w for w, v in (("an 'entity' line", start.entity),
                                  ("a placement (on, in, beside or held)", start.where)) if v is None]
        if missing:
            out.append(error(
                "start-incomplete",
                f"expected {' and '.join(missing)} in the start of failure '{failure}', found none",
                start,
                "say which entity failed and where it lies, e.g. 'entity can' and 'on floor'; "
                "or name a start-state hook with 'hook \"NAME\"'",
            ))
    if start.entity is not None:
        kind = _known(start.entity, kinds, out, "an entity or class")
        if kind in FIXED_KINDS:
            out.append(error(
                "start-wrong-kind",
                f"expected a movable entity to place in the start of failure '{failure}', found "
                f"'{start.entity.name}' of kind {kind}",
                start.entity,
                "name the object that failed (the one the failure's roles pick), not a fixed part "
                "of the scene",
            ))
    if start.place is not None and start.where in PLACE_KINDS:
        wanted = PLACE_KINDS[start.where]
        kind = _known(start.place, kinds, out, f"a {wanted}")
        if kind is not None and kind != wanted:
            out.append(error(
                "start-wrong-kind",
                f"expected a {wanted} after '{start.where}', found '{start.place.name}' of kind "
                f"{kind}",
                start.place,
                "'on' takes a surface (table, floor); 'in' and 'beside' take a receptacle",
            ))
    if start.where == "held" and start.pose is not None:
        out.append(error(
            "start-conflict",
            f"expected no 'pose' for a held entity in the start of failure '{failure}', found "
            f"'pose {start.pose}'",
            start,
            "remove the pose line: a held object sits as the fingers grasp it",
        ))
    if start.progress is not None and not 0.0 <= start.progress <= 1.0:
        out.append(error(
            "out-of-range",
            f"expected progress in [0, 1], found {start.progress:g}",
            start,
            "progress is the chance that each other object is already in its goal",
        ))
    return out


def _known(name: ir.Ident, kinds: dict[str, str], out: list[Diagnostic], what: str) -> str | None:
    if name.name in kinds:
        return kinds[name.name]
    out.append(error(
        "start-unknown-name",
        f"expected {what} of the task, found '{name.name}', which the task does not declare",
        name,
        did_you_mean(name.name, kinds) or "declare it with 'entity' or 'class' in the task",
    ))
    return None
