"""Lowering a failure's ``start { ... }`` block into :class:`ir.StartDecl`.

Kept apart from ``lower.py`` (which stays under the module size limit); the block's lines are
singletons, so a second ``entity``, placement (``on``/``in``/``beside``/``held``), ``pose``,
``progress`` or ``hook`` line is a ``duplicate-field`` diagnostic, as elsewhere in the language.
"""

from __future__ import annotations

from typing import Any

from lark import Tree

from recospec.lang import ir
from recospec.lang.lower_expr import decode_string

_WHERE = {"start_on": "on", "start_in": "in", "start_beside": "beside", "start_held": "held"}
_FIELD = {"start_entity": "entity", "start_pose": "pose", "start_progress": "progress",
          "start_hook": "hook", **dict.fromkeys(_WHERE, "placement")}


def lower_start(lowerer, tree: Tree, owner: str) -> ir.StartDecl:
    """The block as data; ``lowerer`` is the declaration lowerer (spans, tokens, numbers)."""
    fields: dict[str, Any] = {}
    seen: set[str] = set()
    for item in tree.children:
        if not isinstance(item, Tree):
            continue
        field = _FIELD[item.data]
        if field in seen:
            what = "on/in/beside/held" if field == "placement" else field
            lowerer.duplicate(what, item, owner)
            continue
        seen.add(field)
        if item.data in _WHERE:
            fields["where"] = _WHERE[item.data]
            if item.children:
                fields["place"] = lowerer.ident(item.children[0])
        elif field == "entity":
            fields["entity"] = lowerer.ident(item.children[0])
        elif field == "pose":
            fields["pose"] = str(item.children[0].children[0])
        elif field == "progress":
            fields["progress"] = lowerer.signed_number(item.children[0])
        else:
            fields["hook"] = decode_string(item.children[0])
    return ir.StartDecl(**fields, span=lowerer.span(tree))
