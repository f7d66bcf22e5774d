"""JSON Schemas (draft 2020-12) of the recovery descriptor; re-exported by ``descriptor``.

Two schemas, as docs/decisions.md ("Descriptors") records. :data:`VALIDATION_SCHEMA` is the
shape :func:`recospec.descriptor.read_descriptor` enforces, written down for other tools; a JSON
Schema cannot say "no duplicate keys" or "finite", which the reader checks too.
:func:`task_output_schema` narrows it to one task for constrained decoding on a VLM server (an
OpenAI-compatible ``json_schema`` response format): enums of the canonical failure and stage
names and the entity labels, and a mask of exactly K 0/1 integers. Every key is required and
no other is allowed, as strict structured-output modes demand. ``check`` stays more lenient
than this schema: a label outside the enums that matches an alias is still accepted.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from recospec.lang.ir import TaskDecl

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"

_LABEL = {"type": "string", "minLength": 1, "pattern": "\\S"}

VALIDATION_SCHEMA: dict[str, Any] = {
    "$schema": SCHEMA_DIALECT,
    "title": "recospec recovery descriptor",
    "description": (
        "A VLM's report of a recoverable failure. Also enforced but not expressible here: "
        "no duplicate keys, finite numbers only (no NaN or Infinity), at most 1 MiB of UTF-8, "
        "nesting at most 32 deep."
    ),
    "type": "object",
    "properties": {
        "task": {**_LABEL, "description": "the task's name; may be left out of a one-task spec"},
        "failure": {**_LABEL, "description": "the failure category (a name or an alias)"},
        "stage": {**_LABEL, "description": "the stage the failure happened in"},
        "entities": {
            "type": "array",
            "items": dict(_LABEL),
            "description": "labels of the scene entities involved (a candidate pool)",
        },
        "confidence": {"type": "number", "minimum": 0, "maximum": 1},
        "reward_mask": {
            "type": "array",
            "items": {"type": ["number", "boolean"]},
            "description": "one 0/1 entry per reward component, in the task's component order",
        },
    },
    "required": ["failure", "stage", "entities", "confidence", "reward_mask"],
    "additionalProperties": False,
}


def entity_labels(task: TaskDecl) -> list[str]:
    """Every label that names entities of the task, deduplicated, in declaration order.

    Per declaration: its name, a class's instance names, then its aliases. Entities and classes
    are interleaved by source position when spans are known (else entities first).
    """
    decls = [*task.entities, *task.classes]
    if all(d.span is not None for d in decls):
        decls.sort(key=lambda d: (d.span.line, d.span.column))
    labels: dict[str, None] = {}
    for decl in decls:
        instances = getattr(decl, "instances", ())
        for label in (decl.name, *instances, *decl.aliases):
            labels.setdefault(label, None)
    return list(labels)


def task_output_schema(task: TaskDecl) -> dict[str, Any]:
    """The descriptor JSON Schema for one task, ready to hand a VLM server."""
    components = task.component_names
    k = len(components)
    failures = [f.name for f in task.failures]
    catalog = "; ".join(
        f"{f.name}" + (f" ({f.description})" if f.description else "") for f in task.failures
    )
    allowed = "; ".join(
        f"{f.name}: {', '.join(s.name for s in f.stages)}" for f in task.failures if f.stages
    )
    threshold = (
        f" Descriptors below {task.min_confidence:g} are rejected."
        if task.min_confidence is not None
        else ""
    )
    order = ", ".join(components)
    return {
        "$schema": SCHEMA_DIALECT,
        "title": f"recovery descriptor for task {task.name}",
        "description": (task.instruction or f"A recoverable failure in task {task.name}.")
        + " Report what failed; the reward is compiled from this report.",
        "type": "object",
        "properties": {
            "task": {"type": "string", "const": task.name, "description": "the task's name"},
            "failure": {
                "type": "string",
                "enum": failures,
                "description": f"the failure category, one of: {catalog}",
            },
            "stage": {
                "type": "string",
                "enum": [s.name for s in task.stages],
                "description": "the stage the failure happened in"
                + (f"; allowed stages per failure: {allowed}" if allowed else ""),
            },
            "entities": {
                "type": "array",
                "items": {"type": "string", "enum": entity_labels(task)},
                "description": "the scene entities involved in the failure and its recovery "
                "(the gripper, the misplaced object, its target); extra ones are harmless",
            },
            "confidence": {
                "type": "number",
                "minimum": 0,
                "maximum": 1,
                "description": "how sure you are of this diagnosis, from 0 to 1." + threshold,
            },
            "reward_mask": {
                "type": "array",
                "items": {"type": "integer", "enum": [0, 1]},
                "minItems": k,
                "maxItems": k,
                "description": f"exactly {k} entries, one per reward component in this order: "
                f"{order}; 1 activates the component for the recovery, 0 leaves it out",
            },
        },
        "required": ["task", "failure", "stage", "entities", "confidence", "reward_mask"],
        "additionalProperties": False,
    }
