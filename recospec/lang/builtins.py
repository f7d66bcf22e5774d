"""The language's builtins, in one table: name, signature, whether it reads state, its doc.

Everything that needs to know a builtin reads it from here: the type checker (lang/lint/infer.py)
its signature, the static analysis (lang/analysis.py) whether it reads the simulator state, the
gripper rule which builtins name the task's gripper implicitly, and the engine its
implementation (engine/builtins.py, keyed by the same names; the engine refuses to import if
the two disagree). To add a builtin: a row here, an implementation there, a line in
docs/language.md.
"""

from __future__ import annotations

from dataclasses import dataclass

from recospec.lang.typesys import ANY_ENTITY, BOOL, NUMBER, VECTOR, Slot, Type


@dataclass(frozen=True)
class Builtin:
    """A builtin's signature. ``result`` None means "the type of the first 'same'/value arg"."""

    name: str
    slots: tuple[Slot, ...]
    result: Type | None
    variadic: bool = False  # the last slot repeats; len(slots) is then the minimum count
    reads_state: bool = False  # it reads the simulator state (so only a trigger can decide it)
    implicit_gripper: bool = False  # it reads the task's one gripper without naming it
    doc: str = ""

    def arity_text(self) -> str:
        n = len(self.slots)
        plural = "s" if n != 1 else ""
        return f"at least {n} argument{plural}" if self.variadic else f"{n} argument{plural}"


BUILTINS: dict[str, Builtin] = {
    b.name: b
    for b in (
        Builtin("pos", ("entity",), VECTOR, reads_state=True, doc="position of an entity"),
        Builtin("angle", ("entity",), NUMBER, reads_state=True, doc="articulation angle"),
        Builtin("q_grasp", ("entity", "entity"), NUMBER, reads_state=True,
                doc="grasp quality in [0, 1]"),
        Builtin("contact", ("entity", "entity"), BOOL, reads_state=True,
                doc="the two entities touch"),
        Builtin("touched", ("entity",), BOOL, reads_state=True, implicit_gripper=True,
                doc="the robot's gripper touches the entity"),
        Builtin("held", ("entity",), NUMBER, reads_state=True, implicit_gripper=True,
                doc="the task's gripper's grasp quality on it"),
        Builtin("goal", ("entity",), ANY_ENTITY, doc="the goal entity of an entity"),
        Builtin("norm", ("vector",), NUMBER, doc="Euclidean length"),
        Builtin("abs", ("number",), NUMBER),
        Builtin("sqrt", ("number",), NUMBER),
        Builtin("min", ("number", "number"), NUMBER, variadic=True),
        Builtin("max", ("number", "number"), NUMBER, variadic=True),
        Builtin("clip", ("number", "number", "number"), NUMBER, doc="clip(x, lo, hi)"),
        Builtin("select", ("bool", "same", "same"), None, doc="select(cond, a, b)"),
        Builtin("at_trigger", ("value",), None, doc="the value at the recovery trigger"),
        Builtin("latched", ("bool",), BOOL,
                doc="true from the first step its argument held since the trigger"),
    )
}

STATE_BUILTINS = frozenset(n for n, b in BUILTINS.items() if b.reads_state)
IMPLICIT_GRIPPER = frozenset(n for n, b in BUILTINS.items() if b.implicit_gripper)
