"""The recovery descriptor: its model, its strict JSON reading, and its JSON Schemas.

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
  surrogates: a blank label normalizes to nothing and could never match.
- JSON ``null`` is not a string: ``"task": null`` is a schema error; leave the key out instead.
- Numbers: a boolean is not a number, and NaN, Infinity, numbers that overflow a float (1e400)
  and integers too long to read are schema errors. ``reward_mask`` entries may be numbers or
  booleans; whether they are 0/1 is the compiler's ``mask_not_binary``.
"""

from __future__ import annotations

import difflib
import json
import math
import numbers
import re
from collections.abc import Mapping
from typing import Annotated, Any, NamedTuple

from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt, StrictStr

from recospec.descriptor.rejection import Reason
from recospec.descriptor.schema import VALIDATION_SCHEMA, task_output_schema

__all__ = [
    "FIELDS",
    "MAX_BYTES",
    "MAX_DEPTH",
    "REQUIRED",
    "VALIDATION_SCHEMA",
    "Descriptor",
    "DescriptorRecord",
    "read_descriptor",
    "read_descriptor_lines",
    "task_output_schema",
]

MAX_BYTES = 1_048_576  # 1 MiB: anything larger is refused unread (too_large)
MAX_DEPTH = 32  # arrays/objects nested deeper than this are refused unparsed (invalid_json)
PREVIEW_CHARS = 200  # offending strings are cut to this length in a Reason's value

FIELDS = ("task", "failure", "stage", "entities", "confidence", "reward_mask")
REQUIRED = FIELDS[1:]  # "task" may be left out; the compiler decides whether that is enough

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
    raw: Any = None  # the text this record was read from (the compiler re-reads it for every reason)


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
        obj, reasons = _parse(data)
        if reasons:
            return None, reasons
        return _validate(obj)
    except (RecursionError, MemoryError):  # defensive: _parse pre-scans depth, so unexpected
        found = "input too deep or too large to parse"
        return None, [_invalid(f"a JSON object nested at most {MAX_DEPTH} deep", found)]


def read_partial(data: Any) -> tuple[Descriptor | None, list[Reason], dict[str, Any]]:
    """Like :func:`read_descriptor`, plus the fields that are valid on their own.

    The compiler uses them to go on checking what it can (an unknown failure, a low confidence)
    when another field is a schema error, so a rejection lists every reason at once.
    """
    try:
        obj, reasons = _parse(data)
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
        return [DescriptorRecord(None, *read_descriptor(data), data)]
    text_like = bytes(data) if not isinstance(data, str) else data
    whole_fits = _size(text_like) <= MAX_BYTES
    if whole_fits:
        descriptor, reasons = read_descriptor(text_like)
        if not reasons or reasons[0].code != "invalid_json":
            return [DescriptorRecord(None, descriptor, reasons, text_like)]
    lines = _split_lines(text_like)
    numbered = [(i, line) for i, line in enumerate(lines, 1) if line.strip()]
    if len(numbered) >= 2 and _is_json_object(numbered[0][1]):
        return [DescriptorRecord(i, *read_descriptor(line), line) for i, line in numbered]
    if whole_fits:
        return [DescriptorRecord(None, descriptor, reasons, text_like)]
    return [DescriptorRecord(None, *read_descriptor(text_like), None)]


def _split_lines(data: bytes | str) -> list:
    # Only "\n" separates JSON Lines: str.splitlines would also split on U+2028 and friends,
    # which may appear raw inside a JSON string.
    sep = b"\n" if isinstance(data, bytes) else "\n"
    return data.split(sep)


def _is_json_object(line: bytes | str) -> bool:
    """Whether the line alone is a JSON object (same size, UTF-8 and depth rules as a document)."""
    return not _parse(line)[1]


def _size(data: bytes | str) -> int:
    """Size in UTF-8 bytes; exact whenever it could exceed MAX_BYTES (a str is encoded then)."""
    if isinstance(data, bytes) or 4 * len(data) <= MAX_BYTES:  # a character is 1 to 4 bytes
        return len(data)
    return len(data.encode("utf-8", "surrogatepass"))


class _BadNumber:
    """A JSON number a float cannot hold (NaN, Infinity, 1e400, too many digits): kept as text."""

    __slots__ = ("text",)

    def __init__(self, text: str):
        self.text = text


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


def _parse_float(text: str) -> float | _BadNumber:
    value = float(text)
    return value if math.isfinite(value) else _BadNumber(text)


def _parse_int(text: str) -> int | _BadNumber:
    try:
        return int(text)
    except ValueError:  # longer than sys.get_int_max_str_digits()
        return _BadNumber(text)


_DECODER = json.JSONDecoder(
    object_pairs_hook=_Object,
    parse_float=_parse_float,
    parse_int=_parse_int,
    parse_constant=_BadNumber,
)


def _parse(data: Any) -> tuple[Any, list[Reason]]:
    """Bytes or text to a JSON value, or the reasons it is not one; mappings pass through."""
    if isinstance(data, Mapping):
        return data, []
    if isinstance(data, (bytearray, memoryview)):
        data = bytes(data)
    if isinstance(data, bytes):
        if len(data) > MAX_BYTES:
            return None, [_too_large(len(data))]
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            byte = data[exc.start]
            return None, [
                _invalid(
                    "UTF-8 text",
                    f"byte 0x{byte:02x} at offset {exc.start} that is not UTF-8",
                    hint="send the descriptor as UTF-8 encoded JSON",
                )
            ]
    elif isinstance(data, str):
        size = _size(data)
        if size > MAX_BYTES:
            return None, [_too_large(size)]
        text = data
    elif data is None or isinstance(data, (bool, numbers.Real, list, tuple)):
        return None, [_not_object(data)]
    else:
        return None, [_invalid("JSON text (bytes or str) or a mapping", _found(data))]
    text = text.removeprefix("\ufeff")
    if not text.strip(" \t\r\n"):
        return None, [_invalid("a JSON object", "empty input" if not text else "only whitespace")]
    depth = _max_depth(text)
    if depth > MAX_DEPTH:
        return None, [
            _invalid(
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
        snippet = _preview(text[max(0, exc.pos - 20) : exc.pos + 20])
        hint = "reply with exactly one JSON object and nothing around it"
        return None, [_invalid(expected, found, value=snippet, hint=hint)]
    if not isinstance(value, dict):
        return None, [_not_object(value)]
    return value, []


# A string token (possibly unterminated: then it runs to the end) or a bracket. The string part
# is possessive, so scanning is linear even for pathological input.
_TOKENS = re.compile(r'"(?:[^"\\]++|\\.)*+"?|[\[\]{}]', re.DOTALL)


def _max_depth(text: str) -> int:
    """Deepest bracket nesting outside strings, stopping early once past MAX_DEPTH.

    Done before parsing so that depth is a rule of ours, not whatever the recursion limit and
    the caller's stack happen to allow the json module.
    """
    if text.count("[") + text.count("{") <= MAX_DEPTH:
        return 0
    depth = deepest = 0
    for match in _TOKENS.finditer(text):
        token = match.group()
        if token in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > MAX_DEPTH:
                    break
        elif token in "]}":
            depth = max(0, depth - 1)
    return deepest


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
        return None, [_invalid("a readable mapping", f"one that raised {type(exc).__name__}")], {}
    duplicates = obj.duplicates if isinstance(obj, _Object) else {}
    for key, values in duplicates.items():
        reasons.append(
            _schema(
                _key_path(key),
                "each key once",
                f"{json.dumps(_preview(key))} {len(values)} times",
                value=values,
                hint=f"give {json.dumps(_preview(key))} once",
            )
        )
    fields: dict[str, Any] = {}
    for key, value in items:
        if isinstance(key, str) and key in FIELDS:
            fields[key] = value
        else:
            reasons.append(_unknown_key(key, value))
    clean: dict[str, Any] = {}
    for name in FIELDS:
        if name not in fields:
            if name in REQUIRED:
                reasons.append(
                    _schema(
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


def _check_label(name: str, value: Any, path: str | None = None) -> tuple[Any, list[Reason]]:
    path = path or f"$.{name}"
    expected = "a non-blank string"
    if not isinstance(value, str) or not value.strip():
        return None, [_schema(path, expected, _found(value), value, _FIELD_HINTS[name])]
    if _SURROGATE.search(value):
        found = "a string with a lone surrogate (not Unicode text)"
        hint = "write characters above U+FFFF as UTF-8 or as a full \\uD8xx\\uDCxx pair"
        return None, [_schema(path, "a string of Unicode characters", found, value, hint)]
    return str(value), []


def _check_array(name: str, value: Any, expected: str, check_item) -> tuple[Any, list[Reason]]:
    """An array field: the array itself, then each item (``check_item(item, path)``) by index."""
    path = f"$.{name}"
    if not isinstance(value, (list, tuple)):
        return None, [_schema(path, expected, _found(value), value, _FIELD_HINTS[name])]
    out, reasons = [], []
    for i, item in enumerate(value):
        checked, found = check_item(item, f"{path}[{i}]")
        out.append(checked)
        reasons.extend(found)
    return tuple(out), reasons


def _check_entities(name: str, value: Any) -> tuple[Any, list[Reason]]:
    return _check_array(
        name, value, "an array of strings", lambda item, path: _check_label("entity", item, path)
    )


def _check_mask(name: str, value: Any) -> tuple[Any, list[Reason]]:
    return _check_array(name, value, "an array of 0/1 values", _check_mask_entry)


def _check_mask_entry(item: Any, path: str) -> tuple[Any, list[Reason]]:
    if isinstance(item, bool):
        return item, []
    number, problem = _number(item)
    if problem:
        hint = "each entry is 0 or 1 (true/false also accepted)"
        return None, [_schema(path, "a finite number or a boolean", problem, item, hint)]
    return number, []


def _check_confidence(name: str, value: Any) -> tuple[Any, list[Reason]]:
    path, expected = f"$.{name}", "a finite number in [0, 1]"
    number, problem = _number(value)
    if problem:
        return None, [_schema(path, expected, problem, value, _FIELD_HINTS[name])]
    if not 0.0 <= number <= 1.0:
        return None, [_schema(path, expected, _found(value), value, _FIELD_HINTS[name])]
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
    if isinstance(value, _BadNumber):
        return None, f"{_preview(value)}, which is not a finite number"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None, _found(value)
    if isinstance(value, numbers.Integral):
        return int(value), None
    number = float(value)
    if not math.isfinite(number):
        return None, f"{_preview(number)}, which is not a finite number"
    return number, None


# ---- reasons ------------------------------------------------------------------------------------

_SURROGATE = re.compile("[\ud800-\udfff]")


def _schema(path: str, expected: str, found: str, value: Any = None, hint: str | None = None):
    return Reason(
        code="schema",
        field=path,
        value=_preview(value),
        message=f"expected {expected}, found {found}",
        hint=hint,
    )


def _invalid(expected: str, found: str, value: Any = None, hint: str | None = None) -> Reason:
    return Reason(
        code="invalid_json",
        field="$",
        value=value,
        message=f"expected {expected}, found {found}",
        hint=hint or "reply with exactly one JSON object",
    )


def _too_large(size: int) -> Reason:
    return Reason(
        code="too_large",
        field="$",
        value=size,
        message=f"expected at most {MAX_BYTES} bytes, found {size} bytes",
        hint="a descriptor is a few hundred bytes; send one object, not a log or an image",
    )


def _not_object(value: Any) -> Reason:
    return _invalid("a JSON object at the top level", _found(value), value=_preview(value))


def _unknown_key(key: Any, value: Any) -> Reason:
    if isinstance(key, str):
        shown = json.dumps(_preview(key))
    else:
        shown = f"{_cut(_repr(key))} (not a string but a Python {type(key).__name__})"
    hint = "remove it"
    if isinstance(key, str):
        close = difflib.get_close_matches(key[:PREVIEW_CHARS], FIELDS, n=1)
        if close:
            hint = f"did you mean {json.dumps(close[0])}?"
    return _schema(
        _key_path(key),
        "only the keys " + ", ".join(FIELDS),
        f"the unknown key {shown}",
        value,
        hint,
    )


def _key_path(key: Any) -> str:
    """``$.name`` for an identifier, ``$["odd key"]`` for another string, ``$[1]`` for a Python
    caller's non-string key (its repr)."""
    if not isinstance(key, str):
        return f"$[{_cut(_repr(key))}]"
    if key.isascii() and key.isidentifier():
        return f"$.{key}"
    return f"$[{json.dumps(_preview(key), ensure_ascii=False)}]"


def _repr(value: Any) -> str:
    try:
        return repr(value)
    except Exception:  # noqa: BLE001 - repr of a caller's object may raise anything
        return f"<{type(value).__name__}>"


def _found(value: Any) -> str:
    """How a value reads in "found ...": its JSON type, and the value itself when it is short."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"the boolean {json.dumps(value)}"
    if isinstance(value, _BadNumber):
        return f"the number {_preview(value)}"
    if isinstance(value, numbers.Real):
        shown = _preview(value)
        return f"the number {shown if isinstance(shown, str) else json.dumps(shown)}"
    if isinstance(value, str):
        return "an empty string" if not value else f"the string {json.dumps(_preview(value))}"
    if isinstance(value, (list, tuple)):
        return f"an array of {len(value)} item(s)"
    if isinstance(value, Mapping):
        return "an object"
    return f"a Python {type(value).__name__}"


def _preview(value: Any, depth: int = 0) -> Any:
    """A JSON-serializable, bounded stand-in for an offending value (strings cut, NaN as text)."""
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, _BadNumber):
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
        return _cut(_SURROGATE.sub("\ufffd", value))
    if isinstance(value, (list, tuple, Mapping)):
        if depth >= 3:
            return "[...]" if isinstance(value, (list, tuple)) else "{...}"
        try:
            if isinstance(value, Mapping):
                items = list(value.items())[:20]
                return {_cut(str(_preview(k))): _preview(v, depth + 1) for k, v in items}
            items = list(value)
            shown = [_preview(v, depth + 1) for v in items[:20]]
            return shown + ([f"... ({len(items) - 20} more)"] if len(items) > 20 else [])
        except Exception:  # noqa: BLE001 - a caller's container may raise anything
            return f"<{type(value).__name__}>"
    return _cut(_repr(value))


def _cut(text: str) -> str:
    return text if len(text) <= PREVIEW_CHARS else text[: PREVIEW_CHARS - 3] + "..."
