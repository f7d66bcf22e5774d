"""The descriptor's strict reading: one test per rule, and properties over arbitrary input."""

from __future__ import annotations

import json
from collections.abc import Mapping

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import VALID_LABELS

from recospec.descriptor.limits import FIELDS, MAX_BYTES, MAX_DEPTH, REQUIRED
from recospec.descriptor.reading import Descriptor, read_descriptor, read_descriptor_lines

GOOD = {
    "task": "sorting_vegetables",
    "failure": "wrong_broccoli_receptacle",
    "stage": "grasp",
    "entities": ["gripper", "broccoli", "yellow bowl", "red_dish"],
    "confidence": 0.91,
    "reward_mask": [0, 1, 1, 0],
}
READ_CODES = {"invalid_json", "schema", "too_large"}


def dumps(obj) -> str:
    return json.dumps(obj)  # allow_nan: NaN and Infinity become the tokens Python's json accepts


def with_(**changes) -> dict:
    return {**GOOD, **changes}


def only_reason(data):
    descriptor, reasons = read_descriptor(data)
    assert descriptor is None
    assert len(reasons) == 1, [r.render() for r in reasons]
    return reasons[0]


def assert_worded(reason):
    assert reason.message.startswith("expected "), reason.message
    assert ", found " in reason.message, reason.message


def assert_json_data(reasons):
    """A rejection must print as strict JSON (the check command's --json)."""
    json.dumps([r.model_dump(mode="json") for r in reasons], allow_nan=False)


# ---- accepted ---------------------------------------------------------------------------------


@pytest.mark.parametrize("form", [dumps, lambda d: dumps(d).encode(), dict])
def test_reads_a_good_descriptor_from_text_bytes_or_a_mapping(form):
    descriptor, reasons = read_descriptor(form(GOOD))
    assert reasons == []
    assert descriptor == Descriptor(**GOOD)
    assert descriptor.entities == tuple(GOOD["entities"])


def test_to_json_reads_back_to_the_same_descriptor():
    descriptor, _ = read_descriptor({k: v for k, v in GOOD.items() if k != "task"})
    assert descriptor.task is None
    assert "task" not in descriptor.to_json()
    assert read_descriptor(descriptor.to_json()) == (descriptor, [])
    assert read_descriptor(dumps(descriptor.to_json())) == (descriptor, [])


def test_reward_mask_is_kept_raw_for_the_compiler():
    descriptor, reasons = read_descriptor(dumps(with_(reward_mask=[True, 0, 1.0, 2, -0.5])))
    assert reasons == []
    assert descriptor.reward_mask == (True, 0, 1.0, 2, -0.5)
    assert [type(v) for v in descriptor.reward_mask] == [bool, int, float, int, float]


def test_a_utf8_byte_order_mark_is_accepted():
    assert read_descriptor(b"\xef\xbb\xbf" + dumps(GOOD).encode())[1] == []
    assert read_descriptor("\ufeff" + dumps(GOOD))[1] == []


def test_integer_confidence_and_bounds_are_accepted():
    for value in (0, 1, 0.0, 1.0):
        descriptor, reasons = read_descriptor(with_(confidence=value))
        assert reasons == [] and descriptor.confidence == float(value)


def test_exactly_max_bytes_is_not_too_large():
    text = dumps(GOOD)
    assert read_descriptor(text + " " * (MAX_BYTES - len(text)))[1] == []


# ---- invalid_json -----------------------------------------------------------------------------

INVALID_JSON = {
    "not json": b"{'failure': 'x'}",
    "not utf-8": b'{"failure": "\xff"}',
    "utf-16": dumps(GOOD).encode("utf-16"),
    "empty": b"",
    "whitespace": " \n\t ",
    "array at the top": b"[1, 2]",
    "number at the top": b"0.5",
    "string at the top": '"hello"',
    "null at the top": "null",
    "truncated": dumps(GOOD)[:-1],
    "extra data": dumps(GOOD) + " {}",
    "too deep": dumps(GOOD)[:-1] + ', "x": ' + "[" * MAX_DEPTH + "]" * MAX_DEPTH + "}",
    "very deep": "[" * 100_000,
    "a python list": [GOOD],
    "a python set": {1, 2},
}


@pytest.mark.parametrize("data", INVALID_JSON.values(), ids=INVALID_JSON.keys())
def test_invalid_json(data):
    reason = only_reason(data)
    assert reason.code == "invalid_json" and reason.field == "$"
    assert_worded(reason)
    assert reason.hint
    assert_json_data([reason])


def test_invalid_json_says_what_went_wrong():
    assert "byte 0xff at offset 13" in only_reason(INVALID_JSON["not utf-8"]).message
    assert "empty input" in only_reason(b"").message
    assert "an array" in only_reason(b"[1, 2]").message
    assert f"deeper than {MAX_DEPTH}" in only_reason(INVALID_JSON["too deep"]).message
    assert "line 1 column" in only_reason(INVALID_JSON["not json"]).message


def test_depth_limit_is_exact_and_ignores_brackets_in_strings():
    inner = MAX_DEPTH - 1  # the top-level object is the first level
    at_limit = dumps(GOOD)[:-1] + ', "x": ' + "[" * inner + "]" * inner + "}"
    reason = only_reason(at_limit)  # parsed: only the unknown key is wrong
    assert (reason.code, reason.field) == ("schema", "$.x")
    quoted = with_(failure="[" * 100 + '"{' * 100)
    assert read_descriptor(dumps(quoted))[1] == []


def test_nesting_far_past_the_recursion_limit_never_raises():
    deep = '{"x": ' + '{"y": [' * 50_000
    assert only_reason(deep).code == "invalid_json"


# ---- too_large --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "data",
    [b"{" + b" " * MAX_BYTES + b"}", "x" * (MAX_BYTES + 1), "\u00e9" * (MAX_BYTES // 2 + 1)],
    ids=["bytes", "str", "str measured in UTF-8 bytes"],
)
def test_too_large(data):
    reason = only_reason(data)
    assert reason.code == "too_large" and reason.field == "$"
    assert_worded(reason)
    assert reason.value > MAX_BYTES


# ---- schema -----------------------------------------------------------------------------------

NAN, INF = float("nan"), float("inf")

# name -> (JSON text of the descriptor, field path, words in the message)
SCHEMA_CASES = {
    "unknown key": (dumps(with_(confidance=0.9)), "$.confidance", "unknown key"),
    "odd unknown key": (dumps(with_(**{"a b": 1})), '$["a b"]', "unknown key"),
    "missing failure": (dumps({k: v for k, v in GOOD.items() if k != "failure"}), "$.failure",
                        "missing"),
    "task not a string": (dumps(with_(task=3)), "$.task", "found the number 3"),
    "task null": (dumps(with_(task=None)), "$.task", "found null"),
    "empty failure": (dumps(with_(failure="")), "$.failure", "empty string"),
    "blank stage": (dumps(with_(stage="  ")), "$.stage", "non-blank string"),
    "stage an array": (dumps(with_(stage=["grasp"])), "$.stage", "found an array"),
    "entities a string": (dumps(with_(entities="gripper")), "$.entities", "array of strings"),
    "entity not a string": (dumps(with_(entities=["gripper", "bowl", 7])), "$.entities[2]",
                            "found the number 7"),
    "entity an object": (dumps(with_(entities=[{"name": "gripper"}])), "$.entities[0]",
                         "found an object"),
    "lone surrogate": (dumps(with_(entities=["\ud800"])), "$.entities[0]", "surrogate"),
    "confidence a string": (dumps(with_(confidence="0.9")), "$.confidence", 'string "0.9"'),
    "confidence a bool": (dumps(with_(confidence=True)), "$.confidence", "boolean true"),
    "confidence null": (dumps(with_(confidence=None)), "$.confidence", "null"),
    "confidence NaN": (dumps(with_(confidence=NAN)), "$.confidence", "not a finite number"),
    "confidence Infinity": (dumps(with_(confidence=INF)), "$.confidence", "Infinity"),
    "confidence -Infinity": (dumps(with_(confidence=-INF)), "$.confidence", "-Infinity"),
    "confidence 1e400": (dumps(with_(confidence=0.5)).replace("0.5", "1e400"), "$.confidence",
                         "1e400, which is not a finite number"),
    "confidence above 1": (dumps(with_(confidence=1.5)), "$.confidence", "[0, 1]"),
    "confidence below 0": (dumps(with_(confidence=-0.01)), "$.confidence", "-0.01"),
    "confidence huge integer": (dumps(with_(confidence=0.5)).replace("0.5", "9" * 5000),
                                "$.confidence", "not a finite number"),
    "mask not an array": (dumps(with_(reward_mask="0110")), "$.reward_mask", "found the string"),
    "mask string element": (dumps(with_(reward_mask=[0, "1", 1, 0])), "$.reward_mask[1]",
                            'string "1"'),
    "mask null element": (dumps(with_(reward_mask=[0, 1, None, 0])), "$.reward_mask[2]", "null"),
    "mask NaN element": (dumps(with_(reward_mask=[0, 1, 1, NAN])), "$.reward_mask[3]",
                         "not a finite number"),
    "mask nested array": (dumps(with_(reward_mask=[[0], 1, 1, 0])), "$.reward_mask[0]",
                          "found an array"),
}


@pytest.mark.parametrize("text,field,words", SCHEMA_CASES.values(), ids=SCHEMA_CASES.keys())
def test_schema(text, field, words):
    reason = only_reason(text)
    assert reason.code == "schema"
    assert reason.field == field
    assert_worded(reason)
    assert words in reason.message, reason.message
    assert reason.hint
    assert_json_data([reason])


def test_duplicate_keys_are_each_reported_with_every_value():
    text = dumps(GOOD)[:-1] + ', "stage": "place", "confidence": 0.2, "stage": "reach"}'
    descriptor, reasons = read_descriptor(text)
    assert descriptor is None
    by_field = {r.field: r for r in reasons}
    assert set(by_field) == {"$.stage", "$.confidence"}
    assert by_field["$.stage"].value == ["grasp", "place", "reach"]
    assert "3 times" in by_field["$.stage"].message
    assert all(r.code == "schema" for r in reasons)


def test_every_unknown_and_every_missing_key_is_reported():
    _, reasons = read_descriptor('{"foo": 1, "bar": 2}')
    fields = [r.field for r in reasons]
    assert fields == ["$.foo", "$.bar"] + [f"$.{name}" for name in REQUIRED]


def test_every_bad_field_is_reported_at_once():
    text = dumps(
        {"task": "", "failure": 1, "stage": None, "entities": ["ok", 2, None],
         "confidence": "high", "reward_mask": [0, "x", [1]], "extra": True}
    )
    _, reasons = read_descriptor(text)
    assert [r.field for r in reasons] == [
        "$.extra", "$.task", "$.failure", "$.stage", "$.entities[1]", "$.entities[2]",
        "$.confidence", "$.reward_mask[1]", "$.reward_mask[2]",
    ]
    assert {r.code for r in reasons} == {"schema"}


def test_a_huge_offending_value_is_truncated():
    reason = only_reason(dumps(with_(stage=["x" * 1000] * 500)))
    assert isinstance(reason.value, list) and len(reason.value) <= 21
    assert all(len(v) <= 200 for v in reason.value)
    assert len(json.dumps(reason.value)) < 10_000


def test_unknown_key_hint_suggests_the_closest_field():
    assert only_reason(dumps(with_(rewardmask=[1]))).hint == 'did you mean "reward_mask"?'


# ---- mappings from Python callers -------------------------------------------------------------


@pytest.mark.parametrize(
    "changes,field",
    [
        ({"confidence": True}, "$.confidence"),
        ({"confidence": NAN}, "$.confidence"),
        ({"confidence": 10**5000}, "$.confidence"),
        ({"reward_mask": [0, 1, INF, 0]}, "$.reward_mask[2]"),
        ({"entities": ("gripper", b"bowl")}, "$.entities[1]"),
        ({1: "x"}, "$[1]"),
        ({"task": None}, "$.task"),
    ],
)
def test_mapping_input_gets_the_same_checks(changes, field):
    reason = only_reason(with_(**changes) if all(isinstance(k, str) for k in changes)
                         else {**GOOD, **changes})
    assert (reason.code, reason.field) == ("schema", field)
    assert_worded(reason)
    assert_json_data([reason])


def test_mapping_input_accepts_tuples_and_keeps_bools_apart_from_ints():
    descriptor, reasons = read_descriptor(with_(entities=("gripper",), reward_mask=(True, 0)))
    assert reasons == []
    assert descriptor.reward_mask == (True, 0) and type(descriptor.reward_mask[0]) is bool


def test_a_mapping_that_fails_to_iterate_is_rejected_not_raised():
    class Broken(Mapping):
        def __getitem__(self, key):
            raise KeyError(key)

        def __iter__(self):
            raise RuntimeError("no")

        def __len__(self):
            return 1

    assert only_reason(Broken()).code == "invalid_json"


# ---- JSON lines -------------------------------------------------------------------------------


def test_a_pretty_printed_object_is_one_descriptor():
    records = read_descriptor_lines(json.dumps(GOOD, indent=2))
    assert [(r.line, r.reasons) for r in records] == [(None, [])]


def test_json_lines_are_read_one_per_non_blank_line():
    other = with_(stage="release")
    text = (dumps(GOOD) + "\n\n" + dumps(other) + "\r\n" + '{"failure": 1}\n' + "oops\n").encode()
    records = read_descriptor_lines(text)
    assert [r.line for r in records] == [1, 3, 4, 5]
    assert records[0].descriptor == Descriptor(**GOOD)
    assert records[1].descriptor == Descriptor(**other)
    assert {r.code for r in records[2].reasons} == {"schema"}
    assert [r.code for r in records[3].reasons] == ["invalid_json"]


def test_a_broken_pretty_printed_object_is_one_rejection():
    text = json.dumps(GOOD, indent=2).replace('"grasp"', '"grasp",')
    (record,) = read_descriptor_lines(text)
    assert record.line is None and [r.code for r in record.reasons] == ["invalid_json"]


def test_json_lines_larger_than_the_limit_in_total_are_read_line_by_line():
    line = dumps(GOOD)
    text = "\n".join([line] * (MAX_BYTES // len(line) + 10))
    records = read_descriptor_lines(text)
    assert len(records) > 1 and all(r.reasons == [] for r in records)


def test_a_single_line_over_the_limit_is_too_large():
    (record,) = read_descriptor_lines(b'{"x": "' + b"a" * MAX_BYTES + b'"}')
    assert [r.code for r in record.reasons] == ["too_large"]


def test_a_json_lines_line_with_bad_utf8_is_its_own_rejection():
    records = read_descriptor_lines(dumps(GOOD).encode() + b"\n\xff\xfe\n")
    assert records[0].reasons == [] and records[1].reasons[0].code == "invalid_json"


# ---- properties -------------------------------------------------------------------------------


def check_result(result):
    descriptor, reasons = result
    assert (descriptor is None) == bool(reasons)
    assert {r.code for r in reasons} <= READ_CODES
    assert_json_data(reasons)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300))
def test_random_bytes_never_raise(data):
    check_result(read_descriptor(data))
    for record in read_descriptor_lines(data):
        check_result((record.descriptor, record.reasons))


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                 max_size=4),
    max_leaves=20,
)
field_values = st.fixed_dictionaries({}, optional={name: json_values for name in FIELDS})


@settings(max_examples=300, deadline=None)
@given(json_values | field_values)
def test_random_json_values_never_raise(value):
    check_result(read_descriptor(value))
    check_result(read_descriptor(dumps(value)))


# a valid label: non-blank, and none of the characters docs/decisions.md "Labels" refuses
labels = VALID_LABELS
valid_descriptors = st.fixed_dictionaries(
    {
        "failure": labels,
        "stage": labels,
        "entities": st.lists(labels, max_size=5),
        "confidence": st.floats(0, 1) | st.sampled_from([0, 1]),
        "reward_mask": st.lists(st.booleans() | st.integers(-3, 3) | st.floats(-2, 2), max_size=6),
    },
    optional={"task": labels},
)


@settings(max_examples=200, deadline=None)
@given(valid_descriptors)
def test_valid_descriptors_are_accepted_from_text_and_mappings(data):
    from_text, reasons = read_descriptor(dumps(data))
    assert reasons == []
    assert from_text == read_descriptor(data)[0]
    assert read_descriptor(from_text.to_json())[0] == from_text


not_a_string = (
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True)
    | st.lists(st.integers(), max_size=2) | st.dictionaries(st.text(max_size=3), st.integers(),
                                                            max_size=2)
)
blank = st.sampled_from(["", " ", "\t\n"])
bad_label = not_a_string | blank
not_a_number = st.none() | st.booleans() | st.text(max_size=4) | st.lists(st.integers(),
                                                                           max_size=2)
non_finite = st.sampled_from([NAN, INF, -INF])
MISSING = object()


def bad_list(bad_item):
    """A list with at least one bad item somewhere among good ones."""
    return st.tuples(st.lists(labels, max_size=3), bad_item, st.lists(labels, max_size=3)).map(
        lambda t: [*t[0], t[1], *t[2]]
    )


CORRUPTIONS = {
    "task": bad_label,
    "failure": bad_label | st.just(MISSING),
    "stage": bad_label | st.just(MISSING),
    "entities": not_a_string.filter(lambda v: not isinstance(v, list)) | bad_list(bad_label)
    | st.just(MISSING),
    "confidence": not_a_number | non_finite | st.floats(1.0001, 1e300)
    | st.floats(-1e300, -0.0001) | st.just(MISSING),
    "reward_mask": st.none() | st.text(max_size=3) | st.integers()
    | bad_list(st.none() | st.text(max_size=3) | non_finite | st.lists(st.integers(), max_size=2))
    | st.just(MISSING),
}


@st.composite
def corrupted(draw):
    base = draw(valid_descriptors)
    names = draw(st.sets(st.sampled_from(FIELDS), min_size=1))
    data = dict(base)
    for name in names:
        value = draw(CORRUPTIONS[name])
        if value is MISSING:
            data.pop(name, None)
        else:
            data[name] = value
    return data, names


@settings(max_examples=300, deadline=None)
@given(corrupted())
def test_every_corrupted_field_is_reported_and_no_other(case):
    data, corrupted_names = case
    for form in (data, dumps(data)):
        descriptor, reasons = read_descriptor(form)
        assert descriptor is None
        assert {r.code for r in reasons} == {"schema"}
        owners = [r.field.removeprefix("$.").split("[")[0] for r in reasons]
        assert set(owners) == corrupted_names, [r.render() for r in reasons]
        assert all(r.message.startswith("expected ") and ", found " in r.message for r in reasons)
        assert_json_data(reasons)
