"""Descriptor text to Python data, strictly: bounded size and depth, exact numbers, no duplicate keys."""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Mapping
from typing import Any

from recospec.descriptor.limits import MAX_BYTES, MAX_DEPTH
from recospec.descriptor.reasons import (
    BadNumber,
    describe_found,
    invalid_json,
    not_object,
    preview,
    too_large,
)
from recospec.descriptor.rejection import Reason
from recospec.safeio import json_depth


def input_size(data: bytes | str) -> int:
    """Size in UTF-8 bytes; exact whenever it could exceed MAX_BYTES (a str is encoded then)."""
    if isinstance(data, bytes) or 4 * len(data) <= MAX_BYTES:  # a character is 1 to 4 bytes
        return len(data)
    return len(data.encode("utf-8", "surrogatepass"))


class _Object(dict):
    """A parsed JSON object that remembers every value of each key given more than once."""

    __slots__ = ("duplicates",)

    def __init__(self, pairs):
        super().__init__()
        self.duplicates: dict[str, list[Any]] = {}
        for key, value in pairs:
            if key in self:
                self.duplicates.setdefault(key, [self[key]]).append(value)
            self[key] = value


def _parse_float(text: str) -> float | BadNumber:
    value = float(text)
    return value if math.isfinite(value) else BadNumber(text)


def _parse_int(text: str) -> int | BadNumber:
    try:
        return int(text)
    except ValueError:  # longer than sys.get_int_max_str_digits()
        return BadNumber(text)


_DECODER = json.JSONDecoder(
    object_pairs_hook=_Object,
    parse_float=_parse_float,
    parse_int=_parse_int,
    parse_constant=BadNumber,
)


def parse_json(data: Any) -> tuple[Any, list[Reason]]:
    """Bytes or text to a JSON value, or the reasons it is not one; mappings pass through."""
    if isinstance(data, Mapping):
        return data, []
    if isinstance(data, (bytearray, memoryview)):
        data = bytes(data)
    if isinstance(data, bytes):
        if len(data) > MAX_BYTES:
            return None, [too_large(len(data))]
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            byte = data[exc.start]
            return None, [
                invalid_json(
                    "UTF-8 text",
                    f"byte 0x{byte:02x} at offset {exc.start} that is not UTF-8",
                    hint="send the descriptor as UTF-8 encoded JSON",
                )
            ]
    elif isinstance(data, str):
        size = input_size(data)
        if size > MAX_BYTES:
            return None, [too_large(size)]
        text = data
    elif data is None or isinstance(data, (bool, numbers.Real, list, tuple)):
        return None, [not_object(data)]
    else:
        return None, [invalid_json("JSON text (bytes or str) or a mapping", describe_found(data))]
    text = text.removeprefix("\ufeff")
    if not text.strip(" \t\r\n"):
        return None, [invalid_json("a JSON object", "empty input" if not text else "only whitespace")]
    depth = max_depth(text)
    if depth > MAX_DEPTH:
        return None, [
            invalid_json(
                f"a JSON object nested at most {MAX_DEPTH} deep",
                f"nesting deeper than {MAX_DEPTH}",
                hint="a descriptor is a flat object of strings, numbers and flat arrays",
            )
        ]
    try:
        value = _DECODER.decode(text)
    except json.JSONDecodeError as exc:
        where = f"line {exc.lineno} column {exc.colno}"
        if exc.msg == "Extra data":
            expected, found = "exactly one JSON value", f"more text after it at {where}"
        else:
            expected, found = "JSON", f"text that is not JSON ({exc.msg} at {where})"
        snippet = preview(text[max(0, exc.pos - 20) : exc.pos + 20])
        hint = "reply with exactly one JSON object and nothing around it"
        return None, [invalid_json(expected, found, value=snippet, hint=hint)]
    if not isinstance(value, dict):
        return None, [not_object(value)]
    return value, []


def max_depth(text: str) -> int:
    """Deepest bracket nesting outside strings, stopping early once past MAX_DEPTH.

    Done before parsing so that depth is a rule of ours, not whatever the recursion limit and
    the caller's stack happen to allow the json module.
    """
    return json_depth(text, MAX_DEPTH)
