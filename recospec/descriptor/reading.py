"""The recovery descriptor: its model and its strict reading (JSON text in json_text.py).

A VLM reports a failure as a small JSON object (design.md section 3, step 1)::

    {"task": "sorting_vegetables", "failure": "wrong_broccoli_receptacle", "stage": "grasp",
     "entities": ["gripper", "broccoli", "yellow bowl"], "confidence": 0.91,
     "reward_mask": [0, 1, 1, 0]}

:func:`read_descriptor` is the only way text becomes a :class:`Descriptor`. It never raises: any
bytes, any string, any Python object comes back as a descriptor or as every reason it was
refused (codes ``too_large``, ``invalid_json``, ``schema``), so a VLM loop can re-prompt with all
of them at once. It checks shape only. Label normalization, vocabulary, confidence threshold and
mask length/binariness belong to the compiler (steps 2 and 3), which is why ``reward_mask`` is
kept exactly as given.

Decisions taken here (docs/decisions.md, "Descriptors"):

- A UTF-8 byte-order mark at the start is accepted and ignored (RFC 8259 section 8.1 lets a
  parser do so, and Windows editors write one); any other non-UTF-8 byte is ``invalid_json``.
- Labels (``task``, ``failure``, ``stage``, each entity) must be non-blank strings without lone
  surrogates: a blank label normalizes to nothing and could never match. Nor may they hold a
  control, invisible format or compatibility character, or a space other than U+0020
  (:func:`recospec.lang.labels.label_problem`): the compiler would never match them, or would
  match a lookalike.
- JSON ``null`` is not a string: ``"task": null`` is a schema error; leave the key out instead.
- Numbers: a boolean is not a number, and NaN, Infinity, numbers that overflow a float (1e400)
  and integers too long to read are schema errors. ``reward_mask`` entries may be numbers or
  booleans; whether they are 0/1 is the compiler's ``mask_not_binary``.
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Mapping
from typing import Annotated, Any, NamedTuple

from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt, StrictStr

from recospec.descriptor.json_text import _Object, input_size, parse_json
from recospec.descriptor.limits import FIELDS, MAX_BYTES, MAX_DEPTH, REQUIRED
from recospec.descriptor.reasons import (
    SURROGATE,
    BadNumber,
    describe_found,
    invalid_json,
    key_path,
    preview,
    schema_reason,
    unknown_key,
)
from recospec.descriptor.rejection import MAX_REASONS_PER_CODE, Reason, more_reasons
from recospec.lang.labels import label_problem

Label = Annotated[StrictStr, Field(min_length=1, pattern=r"\S")]


class Descriptor(BaseModel):
    """A descriptor that passed the strict shape checks; labels are still as the VLM wrote them."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    task: Label | None = None
    failure: Label
    stage: Label
    entities: tuple[Label, ...]
    confidence: Annotated[float, Field(strict=True, ge=0.0, le=1.0, allow_inf_nan=False)]
    reward_mask: tuple[StrictBool | StrictInt | StrictFloat, ...]

    def to_json(self) -> dict[str, Any]:
        """Plain JSON data that :func:`read_descriptor` reads back to an equal descriptor."""
        return self.model_dump(mode="json", exclude_none=True)


class DescriptorRecord(NamedTuple):
    """One descriptor read from a file: its 1-based line in JSON Lines input, else None."""

    line: int | None
    descriptor: Descriptor | None
    reasons: list[Reason]
    raw: Any = None  # the text this record was read from
    valid: dict | None = None  # with schema reasons: the fields valid on their own (read_partial)


# ---- reading ------------------------------------------------------------------------------------


def read_descriptor(data: Any) -> tuple[Descriptor | None, list[Reason]]:
    """Read one descriptor from bytes, str or an already-parsed mapping; never raises.

    Returns ``(descriptor, [])`` when every check passes, else ``(None, reasons)`` with every
    problem found: a bad field does not stop the others from being checked. Bytes and str are
    size-checked first (over :data:`MAX_BYTES` is ``too_large`` and is not parsed), then decoded
    as UTF-8, depth-scanned (deeper than :data:`MAX_DEPTH` is ``invalid_json``) and parsed as
    strict JSON with duplicate keys and non-finite numbers recorded. A mapping from a Python
    caller goes through the same field checks (bools are not numbers, NaN is not finite).
    """
    try:
        obj, reasons = parse_json(data)
        if reasons:
            return None, reasons
        return _validate(obj)
    except (RecursionError, MemoryError):  # defensive: _parse pre-scans depth, so unexpected
        found = "input too deep or too large to parse"
        return None, [invalid_json(f"a JSON object nested at most {MAX_DEPTH} deep", found)]


def read_partial(data: Any) -> tuple[Descriptor | None, list[Reason], dict[str, Any]]:
    """Like :func:`read_descriptor`, plus the fields that are valid on their own.

    The compiler uses them to go on checking what it can (an unknown failure, a low confidence)
    when another field is a schema error, so a rejection lists every reason at once.
    """
    try:
        obj, reasons = parse_json(data)
        if reasons:
            return None, reasons, {}
        return _validate_fields(obj)
    except (RecursionError, MemoryError):
        desc, reasons = read_descriptor(data)
        return desc, reasons, {}


def read_descriptor_lines(data: bytes | str) -> list[DescriptorRecord]:
    """Read a file that holds one JSON descriptor or JSON Lines (one descriptor per line).

    How the two are told apart: the whole input is first read as one JSON document (so a
    pretty-printed object spanning many lines is one descriptor). If that fails, or the input is
    over :data:`MAX_BYTES` as a whole, and it has at least two non-blank lines of which the first
    is, by itself, a JSON object, it is JSON Lines: every non-blank line is then read on its own
    with :func:`read_descriptor` (its own size limit, its own reasons) and reported with its
    line number; blank lines are skipped. Otherwise the whole-document result stands, with
    ``line`` None. A pretty-printed object never qualifies, since its first line (``{``) is not a
    complete object, so a broken one is reported as one document, not line by line.
    """
    if not isinstance(data, (bytes, bytearray, memoryview, str)):
        return [_record(None, data)]
    text_like = bytes(data) if not isinstance(data, str) else data
    whole_fits = input_size(text_like) <= MAX_BYTES
    if whole_fits:
        whole = _record(None, text_like)
        if not whole.reasons or whole.reasons[0].code != "invalid_json":
            return [whole]
    lines = _split_lines(text_like)
    numbered = [(i, line) for i, line in enumerate(lines, 1) if line.strip()]
    if len(numbered) >= 2 and _is_json_object(numbered[0][1]):
        read: dict = {}  # a line repeated (VLM replies often are) is read once
        return [_record(i, line, read) for i, line in numbered]
    if whole_fits:
        return [whole]
    return [DescriptorRecord(None, *read_descriptor(text_like), None)]


def _record(line: int | None, data: Any, memo: dict | None = None) -> DescriptorRecord:
    """``data`` read (:func:`read_partial`, once per text with ``memo``) as a record."""
    if memo is not None and data in memo:
        desc, reasons, valid = memo[data]
    else:
        desc, reasons, valid = read_partial(data)
        if memo is not None:
            memo[data] = desc, reasons, valid
    return DescriptorRecord(line, desc, reasons, data, valid if reasons else None)


def _split_lines(data: bytes | str) -> list:
    # Only "\n" separates JSON Lines: str.splitlines would also split on U+2028 and friends,
    # which may appear raw inside a JSON string.
    sep = b"\n" if isinstance(data, bytes) else "\n"
    return data.split(sep)


def _is_json_object(line: bytes | str) -> bool:
    """Whether the line alone is a JSON object (same size, UTF-8 and depth rules as a document)."""
    return not parse_json(line)[1]


# ---- field checks -------------------------------------------------------------------------------


def _validate(obj: Mapping) -> tuple[Descriptor | None, list[Reason]]:
    desc, reasons, _ = _validate_fields(obj)
    return desc, reasons


def _validate_fields(obj: Mapping) -> tuple[Descriptor | None, list[Reason], dict[str, Any]]:
    reasons: list[Reason] = []
    valid: dict[str, Any] = {}
    try:
        items = list(obj.items())
    except Exception as exc:  # noqa: BLE001 - a caller's Mapping that fails: never raise
        return None, [invalid_json("a readable mapping", f"one that raised {type(exc).__name__}")], {}
    duplicates = obj.duplicates if isinstance(obj, _Object) else {}
    for key, values in duplicates.items():
        reasons.append(
            schema_reason(
                key_path(key),
                "each key once",
                f"{json.dumps(preview(key))} {len(values)} times",
                value=values,
                hint=f"give {json.dumps(preview(key))} once",
            )
        )
    fields: dict[str, Any] = {}
    unlisted: list[str] = []  # unknown keys past MAX_REASONS_PER_CODE: counted, no hint searched
    listed = 0
    for key, value in items:
        if isinstance(key, str) and key in FIELDS:
            fields[key] = value
        elif listed < MAX_REASONS_PER_CODE:
            reasons.append(unknown_key(key, value))
            listed += 1
        else:
            unlisted.append(key_path(key))
    if unlisted:
        reasons.append(more_reasons("schema", unlisted))
    clean: dict[str, Any] = {}
    for name in FIELDS:
        if name not in fields:
            if name in REQUIRED:
                reasons.append(
                    schema_reason(
                        f"$.{name}",
                        f"the required key {json.dumps(name)}",
                        "it missing",
                        hint=f"add {json.dumps(name)}: {_FIELD_HINTS[name]}",
                    )
                )
            continue
        value, found = _CHECKS[name](name, fields[name])
        reasons.extend(found)
        clean[name] = value
        if not found:
            valid[name] = value
    if reasons:
        return None, reasons, valid
    return Descriptor(**clean), [], valid


# what an item check returns for a bad item past the listed ones: counted, not described
_UNLISTED: list = []


def _check_label(name: str, value: Any, path: str | None = None,
                 listed: bool = True) -> tuple[Any, list[Reason]]:
    if type(value) is str and value.isascii() and value.strip() and label_problem(value) is None:
        return value, []  # the common case, first: no surrogate can be in ASCII text
    path = path or f"$.{name}"
    expected = "a non-blank string"
    if not isinstance(value, str) or not value.strip():
        if not listed:
            return None, _UNLISTED
        return None, [schema_reason(path, expected, describe_found(value), value, _FIELD_HINTS[name])]
    if not listed and (SURROGATE.search(value) or label_problem(value) is not None):
        return None, _UNLISTED
    if SURROGATE.search(value):
        found = "a string with a lone surrogate (not Unicode text)"
        hint = "write characters above U+FFFF as UTF-8 or as a full \\uD8xx\\uDCxx pair"
        return None, [schema_reason(path, "a string of Unicode characters", found, value, hint)]
    problem = label_problem(value)
    if problem is not None:  # a label the compiler would never match, or match by a lookalike
        hint = "write the label in plain visible characters, spaces as U+0020"
        return None, [schema_reason(path, "a label of visible characters (docs/decisions.md)",
                                    f"a string with {problem}", value, hint)]
    return str(value), []


def _check_array(name: str, value: Any, expected: str, check_item) -> tuple[Any, list[Reason]]:
    """An array field: the array itself, then each item (``check_item(item, path, listed)``) by
    index; past MAX_REASONS_PER_CODE bad items the rest are only counted, in one more reason."""
    path = f"$.{name}"
    if not isinstance(value, (list, tuple)):
        return None, [schema_reason(path, expected, describe_found(value), value, _FIELD_HINTS[name])]
    out, reasons, unlisted = [], [], []
    for i, item in enumerate(value):
        listed = len(reasons) < MAX_REASONS_PER_CODE
        checked, found = check_item(item, f"{path}[{i}]" if listed else None, listed)
        out.append(checked)
        if found is _UNLISTED:
            unlisted.append(f"{path}[{i}]")
        else:
            reasons.extend(found)
    if unlisted:
        reasons.append(more_reasons("schema", unlisted))
    return tuple(out), reasons


def _check_entities(name: str, value: Any) -> tuple[Any, list[Reason]]:
    return _check_array(
        name, value, "an array of strings",
        lambda item, path, listed: _check_label("entity", item, path, listed),
    )


def _check_mask(name: str, value: Any) -> tuple[Any, list[Reason]]:
    return _check_array(name, value, "an array of 0/1 values", _check_mask_entry)


def _check_mask_entry(item: Any, path: str, listed: bool = True) -> tuple[Any, list[Reason]]:
    if isinstance(item, bool):
        return item, []
    if not listed and not (type(item) is int or (type(item) is float and math.isfinite(item))):
        return None, _UNLISTED
    number, problem = _number(item)
    if problem:
        hint = "each entry is 0 or 1 (true/false also accepted)"
        return None, [schema_reason(path, "a finite number or a boolean", problem, item, hint)]
    return number, []


def _check_confidence(name: str, value: Any) -> tuple[Any, list[Reason]]:
    path, expected = f"$.{name}", "a finite number in [0, 1]"
    number, problem = _number(value)
    if problem:
        return None, [schema_reason(path, expected, problem, value, _FIELD_HINTS[name])]
    if not 0.0 <= number <= 1.0:
        return None, [schema_reason(path, expected, describe_found(value), value, _FIELD_HINTS[name])]
    return float(number), []


_CHECKS = {
    "task": _check_label,
    "failure": _check_label,
    "stage": _check_label,
    "entities": _check_entities,
    "confidence": _check_confidence,
    "reward_mask": _check_mask,
}

_FIELD_HINTS = {
    "task": "the task's name, e.g. \"sorting_vegetables\"",
    "failure": "the failure category, e.g. \"wrong_broccoli_receptacle\"",
    "stage": "the stage the failure happened in, e.g. \"grasp\"",
    "entity": "an entity label from the scene, e.g. \"gripper\"",
    "entities": "an array of entity labels, e.g. [\"gripper\", \"broccoli\"]",
    "confidence": "a number from 0 to 1, e.g. 0.9",
    "reward_mask": "one 0 or 1 per reward component, e.g. [0, 1, 1, 0]",
}


def _number(value: Any) -> tuple[int | float | None, str | None]:
    """The value as a finite int/float, or a "found ..." text saying why it is not one."""
    kind = type(value)
    if kind is int:  # the common cases first (bool is not int here: type(True) is bool)
        return value, None
    if kind is float and math.isfinite(value):
        return value, None
    if isinstance(value, BadNumber):
        return None, f"{preview(value)}, which is not a finite number"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None, describe_found(value)
    if isinstance(value, numbers.Integral):
        return int(value), None
    number = float(value)
    if not math.isfinite(number):
        return None, f"{preview(number)}, which is not a finite number"
    return number, None


# ---- reasons ------------------------------------------------------------------------------------


