"""Where a MuJoCo entity's values come from, one source per channel, checked when mapped.

An entity's position, contacts and angle usually come from one model object (a body: its
``xpos``, the geoms of its subtree, its single hinge). Real models often split them: a gripper's
position is a site between the fingers while its contacts are the finger pads' geoms; a
drawer's handle is a site while its contacts are the drawer's geoms. So an entity may map to

    {"pos": SOURCE, "contact": SOURCE or [SOURCE, ...], "angle": SOURCE}

(every key optional), beside the single-source forms that stay as they were. The mapping is
checked when the adapter is built, so a typo in a key or a callable where contacts are read
is an error at once, not at the first bind.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from recospec.errors import UsageError

OBJ_KINDS = ("body", "site", "joint", "geom")
SEARCH_ORDER = ("body", "site", "joint")  # a bare name for positions and angles
CONTACT_SEARCH_ORDER = ("body", "site", "joint", "geom")  # a bare name for contacts
CHANNEL_KEYS = ("pos", "contact", "angle")

Single = str | tuple[str, str]
Source = Single | Callable[[Any], Any]


@dataclass(frozen=True)
class Sources:
    """One entity's sources: ``pos`` always (the entity's own name when not given); ``contact``
    and ``angle`` None when they follow ``pos`` (the old single-source behaviour)."""

    pos: Source
    contact: tuple[Single, ...] | None = None
    angle: Single | None = None
    split: bool = False  # given as a mapping of channels (errors then name the channel)


def _is_pair(source: Any) -> bool:
    return (isinstance(source, tuple) and len(source) == 2 and isinstance(source[0], str)
            and isinstance(source[1], str))


def _single(entity: str, key: str, source: Any, *, allow_callable: bool) -> Source:
    if isinstance(source, str) and source:
        return source
    if callable(source) and allow_callable:
        return source
    if _is_pair(source) and source[0] in OBJ_KINDS and source[1]:
        if key == "angle" and source[0] == "geom":
            raise UsageError(f"expected entity {entity!r}'s angle source to be a joint, body, "
                             f"site or name, found a geom ({source[1]!r}); geoms have no joint")
        return source
    what = "a name, a (kind, name) pair with kind in " + str(list(OBJ_KINDS))
    what += " or a callable" if allow_callable else ""
    extra = (" (a callable gives only positions: contacts and angles need model objects)"
             if callable(source) else "")
    raise UsageError(f"expected entity {entity!r}'s {key} source to be {what}, found "
                     f"{source!r}{extra}")


def parse_sources(entity: str, source: Any) -> Sources:
    """The checked sources of ``entity``; :class:`UsageError` naming the entity and the key."""
    if not isinstance(source, Mapping):
        if isinstance(source, str) or callable(source) or _is_pair(source):
            return Sources(_single(entity, "pos", source, allow_callable=True))
        raise UsageError(
            f"expected entity {entity!r} to map to a name, a (kind, name) pair with kind in "
            f"{sorted(OBJ_KINDS)}, a callable or a mapping with keys {list(CHANNEL_KEYS)}, "
            f"found {source!r}"
        )
    unknown = [k for k in source if k not in CHANNEL_KEYS]
    if unknown:
        key = unknown[0]
        close = difflib.get_close_matches(str(key), CHANNEL_KEYS, n=1, cutoff=0.5)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise UsageError(f"expected entity {entity!r}'s source keys among {list(CHANNEL_KEYS)}, "
                         f"found {key!r}{hint}")
    if not source:
        raise UsageError(f"expected entity {entity!r}'s mapping to give at least one of "
                         f"{list(CHANNEL_KEYS)}, found an empty mapping")
    pos = source.get("pos")
    pos = entity if pos is None else _single(entity, "pos", pos, allow_callable=True)
    contact = source.get("contact")
    if contact is not None:
        contact = _contacts(entity, contact)
    angle = source.get("angle")
    if angle is not None:
        angle = _single(entity, "angle", angle, allow_callable=False)
    return Sources(pos, contact, angle, split=True)


def _contacts(entity: str, contact: Any) -> tuple[Single, ...]:
    """One source or a non-empty sequence of them (a list, or a tuple that is no (kind, name))."""
    if isinstance(contact, str) or _is_pair(contact) or callable(contact):
        items: Sequence = [contact]
    elif isinstance(contact, (list, tuple)):
        items = contact
    else:
        raise UsageError(f"expected entity {entity!r}'s contact source to be a source or a list "
                         f"of sources, found {contact!r}")
    if not items:
        raise UsageError(f"expected entity {entity!r}'s contact sources to name at least one "
                         f"body, site, joint or geom, found an empty list")
    return tuple(_single(entity, "contact", c, allow_callable=False) for c in items)
