"""normalize_label and label_problem: when two labels name the same thing, and which text
may be a label at all."""

from __future__ import annotations

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from recospec.lang.labels import label_problem, normalize_label


@pytest.mark.parametrize(
    "label, expected",
    [
        ("Re-Grasp", "re_grasp"),
        ("  red   dish!! ", "red_dish"),
        ("broccoli_1", "broccoli_1"),
        ("Wrong__Receptacle--Broccoli", "wrong_receptacle_broccoli"),
        ("...", ""),
        ("Café crème", "café_crème"),
    ],
)
def test_examples(label, expected):
    assert normalize_label(label) == expected


@given(st.text())
def test_idempotent_and_well_formed(label):
    once = normalize_label(label)
    assert normalize_label(once) == once
    assert not once.startswith("_") and not once.endswith("_") and "__" not in once
    assert once == once.lower()


@given(
    st.text(alphabet="abcdefghijklmnopqrstuvwxyz0123456789", min_size=1),
    st.text(" -_.,!?/", min_size=1),
)
def test_separators_and_case_never_matter(word, sep):
    assert normalize_label(f"{sep}{word.upper()}{sep}{word}{sep}") == normalize_label(
        f"{word} {word}"
    )


def test_only_alphanumerics_and_single_underscores_remain():
    assert re.fullmatch(r"[a-z0-9_]*", normalize_label("A-b C_d.E 1!"))


# ---- which text may be a label (docs/decisions.md, "Labels"; hostile cases in
# tests/security/test_label_characters.py) -----------------------------------------------------


@pytest.mark.parametrize("label", ["soda can", "Café crème", "cafe\u0301", "日本語", "İstanbul",
                                   "broccoli_1", "red-dish!"])
def test_readable_labels_are_labels(label):
    assert label_problem(label) is None


@pytest.mark.parametrize("label, named", [
    ("a\u200bb", "U+200B ZERO WIDTH SPACE, an invisible format character"),
    ("a\xa0b", "U+00A0 NO-BREAK SPACE, a space other than U+0020"),
    ("\u212a", "U+212A KELVIN SIGN, a compatibility character (NFKC makes it 'K')"),
    ("a\x00", "U+0000, a control character"),
    ("a\ue000", "U+E000, a private-use character"),
])
def test_unreadable_labels_name_their_first_bad_character(label, named):
    assert label_problem(label) == named


@given(st.text(alphabet=st.characters(min_codepoint=0x20, max_codepoint=0x7e)))
def test_printable_ascii_is_always_a_label_and_normalizes_as_before(label):
    assert label_problem(label) is None
    assert normalize_label(label) == re.sub(r"[\W_]+", "_", label.lower()).strip("_")


def test_canonically_equivalent_spellings_are_one_label():
    assert normalize_label("Cafe\u0301") == normalize_label("Café") == "café"
