"""Recursion between functions."""

from __future__ import annotations

from .cases import codes, vary


def test_mutual_recursion_is_reported_once():
    text = vary(
        'import "stdlib.reco"\n',
        'import "stdlib.reco"\n'
        "def a(o: object) -> number = b(o)\ndef b(o: object) -> number = a(o)\n",
    ).replace("success all", "success a(can_1) > 0 and all")
    assert codes(text) == ["recursive-call"]
