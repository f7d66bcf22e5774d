"""Rejection reasons of the descriptor reader: what was expected, what was found, a preview."""

from __future__ import annotations

import difflib
import functools
import json
import math
import numbers
import re
from collections.abc import Mapping
from typing import Any

from recospec.descriptor.limits import FIELDS, MAX_BYTES, PREVIEW_CHARS
from recospec.descriptor.rejection import Reason

SURROGATE = re.compile("[\ud800-\udfff]")


def schema_reason(path: str, expected: str, found: str, value: Any = None, hint: str | None = None):
    return Reason(
        code="schema",
        field=path,
        value=preview(value),
        message=f"expected {expected}, found {found}",
        hint=hint,
    )


def invalid_json(expected: str, found: str, value: Any = None, hint: str | None = None) -> Reason:
    return Reason(
        code="invalid_json",
        field="$",
        value=value,
        message=f"expected {expected}, found {found}",
        hint=hint or "reply with exactly one JSON object",
    )


def too_large(size: int) -> Reason:
    return Reason(
        code="too_large",
        field="$",
        value=size,
        message=f"expected at most {MAX_BYTES} bytes, found {size} bytes",
        hint="a descriptor is a few hundred bytes; send one object, not a log or an image",
    )


def not_object(value: Any) -> Reason:
    return invalid_json("a JSON object at the top level", describe_found(value), value=preview(value))


def unknown_key(key: Any, value: Any) -> Reason:
    if isinstance(key, str):
        shown = json.dumps(preview(key))
    else:
        shown = f"{_cut(_repr(key))} (not a string but a Python {type(key).__name__})"
    hint = _key_hint(key[:PREVIEW_CHARS]) if isinstance(key, str) else "remove it"
    return schema_reason(
        key_path(key),
        "only the keys " + ", ".join(FIELDS),
        f"the unknown key {shown}",
        value,
        hint,
    )


@functools.lru_cache(maxsize=4096)  # a descriptor is read again for its partial check
def _key_hint(key: str) -> str:
    close = difflib.get_close_matches(key, FIELDS, n=1)
    return f"did you mean {json.dumps(close[0])}?" if close else "remove it"


def key_path(key: Any) -> str:
    """``$.name`` for an identifier, ``$["odd key"]`` for another string, ``$[1]`` for a Python
    caller's non-string key (its repr)."""
    if not isinstance(key, str):
        return f"$[{_cut(_repr(key))}]"
    if key.isascii() and key.isidentifier():
        return f"$.{key}"
    return f"$[{json.dumps(preview(key), ensure_ascii=False)}]"


def _repr(value: Any) -> str:
    try:
        return repr(value)
    except Exception:  # noqa: BLE001 - repr of a caller's object may raise anything
        return f"<{type(value).__name__}>"


def describe_found(value: Any) -> str:
    """How a value reads in "found ...": its JSON type, and the value itself when it is short."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"the boolean {json.dumps(value)}"
    if isinstance(value, BadNumber):
        return f"the number {preview(value)}"
    if isinstance(value, numbers.Real):
        shown = preview(value)
        return f"the number {shown if isinstance(shown, str) else json.dumps(shown)}"
    if isinstance(value, str):
        return "an empty string" if not value else f"the string {json.dumps(preview(value))}"
    if isinstance(value, (list, tuple)):
        return f"an array of {len(value)} item(s)"
    if isinstance(value, Mapping):
        return "an object"
    return f"a Python {type(value).__name__}"


def preview(value: Any, depth: int = 0) -> Any:
    """A JSON-serializable, bounded stand-in for an offending value (strings cut, NaN as text)."""
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, BadNumber):
        return _cut(value.text)
    if isinstance(value, numbers.Integral):
        value = int(value)
        if value.bit_length() > 600:
            return f"<an integer of about {int(value.bit_length() * 0.30103)} digits>"
        return value
    if isinstance(value, numbers.Real):
        number = float(value)
        if math.isnan(number):
            return "NaN"
        if math.isinf(number):
            return "Infinity" if number > 0 else "-Infinity"
        return number
    if isinstance(value, str):
        return _cut(SURROGATE.sub("\ufffd", value))
    if isinstance(value, (list, tuple, Mapping)):
        if depth >= 3:
            return "[...]" if isinstance(value, (list, tuple)) else "{...}"
        try:
            if isinstance(value, Mapping):
                items = list(value.items())[:20]
                return {_cut(str(preview(k))): preview(v, depth + 1) for k, v in items}
            items = list(value)
            shown = [preview(v, depth + 1) for v in items[:20]]
            return shown + ([f"... ({len(items) - 20} more)"] if len(items) > 20 else [])
        except Exception:  # noqa: BLE001 - a caller's container may raise anything
            return f"<{type(value).__name__}>"
    return _cut(_repr(value))


def _cut(text: str) -> str:
    return text if len(text) <= PREVIEW_CHARS else text[: PREVIEW_CHARS - 3] + "..."


class BadNumber:
    """A JSON number a float cannot hold (NaN, Infinity, 1e400, too many digits): kept as text."""

    __slots__ = ("text",)

    def __init__(self, text: str):
        self.text = text
