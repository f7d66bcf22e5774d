"""normalize_label: the one rule for when two labels name the same thing."""

from __future__ import annotations

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from recospec.lang.labels import normalize_label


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
