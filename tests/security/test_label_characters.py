"""Class 10: labels hold only the characters docs/decisions.md ("Labels") allows.

The attacks: a label with a zero-width space, a bidi control, NUL, a no-break space or a BOM
inside it matched the clean label (the old rule turned them into separators and stripped
them), and the Kelvin sign matched ``k`` (``"\\u212a".lower() == "k"``); a ``.reco`` text with
a byte-order mark was a syntax error while descriptors accepted one. The rule lives in
recospec/lang/labels.py; the descriptor reader and the checker follow it.
"""

from __future__ import annotations

import json
import unicodedata

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from security_helpers import SPECS, cli
from strategies import VALID_LABELS

from recospec.descriptor.reading import read_descriptor
from recospec.lang.labels import REFUSED_CATEGORIES, label_problem, normalize_label
from recospec.lang.loader import load

PUMPKIN = SPECS.parent / "examples/descriptors/sorting_vegetables/accepted_wrong_pumpkin_receptacle.json"

# (label the VLM wrote, the character that makes it no label)
HOSTILE = [
    ("pumpkin piece\u200b", "U+200B"),        # zero-width space at the end
    ("pump\u200dkin piece", "U+200D"),        # zero-width joiner inside
    ("pumpkin\u202e piece", "U+202E"),        # right-to-left override
    ("pumpkin\u2066 piece\u2069", "U+2066"),  # bidi isolate
    ("pumpkin piece\x00", "U+0000"),          # NUL
    ("pumpkin\xa0piece", "U+00A0"),           # no-break space
    ("pumpkin\ufeffpiece", "U+FEFF"),         # a BOM inside the text
    ("pumpkin\x1b[31m piece", "U+001B"),      # ESC
    ("pumpkin\tpiece", "U+0009"),             # tab
    ("pumpkin\u2028piece", "U+2028"),         # line separator
    ("pump\u212ain piece", "U+212A"),         # Kelvin sign: lower-cases to "k"
    ("ｐｕｍｐｋｉｎ piece", "U+FF50"),          # fullwidth letters
    ("pumpkin piece\u00ad", "U+00AD"),        # soft hyphen
]


def _descriptor(entity: str) -> str:
    data = json.loads(PUMPKIN.read_text())
    data["entities"] = ["robot gripper", entity, "red dish", "bowl"]
    return json.dumps(data, ensure_ascii=False)


def test_the_clean_descriptor_is_accepted(tmp_path, capsys):
    path = tmp_path / "d.json"
    path.write_text(_descriptor("pumpkin piece"), encoding="utf-8")
    code, out, err = cli(capsys, "check", path)
    assert code == 0, out + err


@pytest.mark.parametrize("label, char", HOSTILE, ids=[c for _, c in HOSTILE])
def test_a_label_with_a_refused_character_is_rejected_naming_it(tmp_path, capsys, label, char):
    path = tmp_path / "d.json"
    path.write_text(_descriptor(label), encoding="utf-8")
    code, out, err = cli(capsys, "check", "--json", path)
    assert code == 1, out + err
    reasons = json.loads(out)["reasons"]
    assert [(r["code"], r["field"]) for r in reasons] == [("schema", "$.entities[1]")]
    assert char in reasons[0]["message"]


def test_the_kelvin_sign_no_longer_matches_k_in_a_failure_name(capsys, tmp_path):
    data = json.loads(PUMPKIN.read_text())
    data["failure"] = "wrong_pump\u212ain_receptacle"
    path = tmp_path / "d.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    code, out, _err = cli(capsys, "check", path)
    assert code == 1 and "U+212A KELVIN SIGN" in out


def test_a_spec_alias_with_a_refused_character_is_a_bad_label(tmp_path, capsys):
    source = (SPECS / "sorting_vegetables.reco").read_text()
    spec = tmp_path / "sorting_vegetables.reco"
    spec.write_text(source.replace('"pumpkin piece"', '"pumpkin\u00a0piece"', 1), encoding="utf-8")
    code, out, _err = cli(capsys, "lint", spec)
    assert code == 1 and "bad-label" in out and "U+00A0" in out


@pytest.mark.parametrize("how", ["file", "text"])
def test_a_reco_text_with_a_leading_bom_reads_like_a_descriptor_with_one(tmp_path, how):
    source = "\ufeff" + (SPECS / "stdlib.reco").read_text()
    path = tmp_path / "stdlib.reco"
    path.write_text(source, encoding="utf-8")
    result = load(path) if how == "file" else load(path, text=source)
    assert result.ok, [d.render() for d in result.diagnostics]
    desc, reasons = read_descriptor("\ufeff" + PUMPKIN.read_text())
    assert reasons == [] and desc is not None


# ---- the rule as properties -------------------------------------------------------------------

# every kind of character the rule refuses, drawn from Unicode itself
REFUSED_CHARS = st.one_of(
    st.characters(whitelist_categories=tuple(c for c in REFUSED_CATEGORIES if c != "Zs")),
    st.characters(whitelist_categories=("Zs",)).filter(lambda c: c != " "),
    st.characters(min_codepoint=0xA0).filter(lambda c: unicodedata.normalize("NFKC", c) != c),
)


@settings(max_examples=300, deadline=None)
@given(VALID_LABELS, REFUSED_CHARS, st.integers(min_value=0))
def test_one_refused_character_anywhere_makes_a_label_no_label(label, bad, where):
    i = where % (len(label) + 1)
    hostile = label[:i] + bad + label[i:]
    assert label_problem(hostile) is not None
    _, reasons = read_descriptor({"failure": hostile, "stage": "grasp", "entities": [],
                                  "confidence": 1, "reward_mask": []})
    assert [r.field for r in reasons] == ["$.failure"]


@settings(max_examples=300, deadline=None)
@given(VALID_LABELS)
def test_accepted_labels_normalize_to_accepted_labels_and_nfd_changes_nothing(label):
    once = normalize_label(label)
    assert normalize_label(once) == once
    assert label_problem(once) is None
    nfd = unicodedata.normalize("NFD", label)
    assert label_problem(nfd) is None
    assert normalize_label(nfd) == once


@given(st.text())
def test_label_problem_never_raises_and_names_a_code_point(text):
    problem = label_problem(text)
    assert problem is None or problem.startswith(("U+", "a "))
