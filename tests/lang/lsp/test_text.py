"""Documents and positions: recospec's 1-based code-point columns, LSP's 0-based UTF-16."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from recospec.lang.diagnostics import SourceSpan
from recospec.lang.lsp.protocol import RpcError
from recospec.lang.lsp.text import (
    Document,
    lsp_position,
    lsp_range,
    path_to_uri,
    uri_to_path,
    utf16_len,
    utf16_to_index,
)


def test_columns_count_utf16_units():
    lines = ['a "\U0001f600é" b']
    assert lsp_position(lines, 1, 1) == {"line": 0, "character": 0}
    assert lsp_position(lines, 1, 7) == {"line": 0, "character": 7}  # the emoji is two units
    assert utf16_to_index(lines[0], 7) == 6
    assert utf16_to_index(lines[0], 4) == 4  # inside the surrogate pair: the next character


@given(st.text(max_size=30))
def test_index_and_utf16_offset_agree(line):
    for i in range(len(line) + 1):
        assert utf16_to_index(line, utf16_len(line[:i])) == i


def test_a_span_past_the_end_is_clamped_to_the_end_of_the_file():
    lines = ["kind k {", ""]
    rng = lsp_range(lines, SourceSpan(file="f", line=3, column=1))
    assert rng["start"] == {"line": 1, "character": 0}
    assert lsp_range(lines, None)["start"] == {"line": 0, "character": 0}


def test_a_span_without_an_end_covers_its_identifier():
    rng = lsp_range(["  holding(x)"], SourceSpan(file="f", line=1, column=3))
    assert rng == {"start": {"line": 0, "character": 2}, "end": {"line": 0, "character": 9}}


def test_incremental_changes_apply_in_utf16():
    doc = Document("u", uri_to_path("file:///tmp/a.reco"), 'x "\U0001f600" y\nz\n')
    doc.apply({"range": {"start": {"line": 0, "character": 7}, "end": {"line": 0, "character": 8}},
               "text": "w"})
    assert doc.text == 'x "\U0001f600" w\nz\n'
    doc.apply({"range": {"start": {"line": 1, "character": 0}, "end": {"line": 9, "character": 9}},
               "text": "end"})
    assert doc.text == 'x "\U0001f600" w\nend'
    doc.apply({"text": "all new"})
    assert doc.text == "all new"


@pytest.mark.parametrize("change", [
    {"range": {"start": {"line": -1, "character": 0}, "end": {"line": 0, "character": 0}},
     "text": ""},
    {"range": {"start": {"line": "0", "character": 0}, "end": {"line": 0, "character": 0}},
     "text": ""},
    {"range": "0:0", "text": ""},
    {"text": 3},
    "not a change",
])
def test_bad_changes_are_invalid_params(change):
    doc = Document("u", uri_to_path("file:///tmp/a.reco"), "abc")
    with pytest.raises(RpcError):
        doc.apply(change)
    assert doc.text == "abc"


def test_uris_and_paths(tmp_path):
    path = tmp_path / "a b é.reco"
    assert uri_to_path(path_to_uri(path)) == path
    assert uri_to_path("file:///tmp/x%20y.reco").as_posix() == "/tmp/x y.reco"
    assert uri_to_path("untitled:Untitled-1").name == "Untitled-1.reco"
    with pytest.raises(RpcError):
        uri_to_path("")


def test_the_word_under_the_cursor():
    doc = Document("u", uri_to_path("file:///tmp/a.reco"), "  holding(obj_1)\n")
    assert doc.word_at({"line": 0, "character": 4})[0] == "holding"
    assert doc.word_at({"line": 0, "character": 9})[0] == "holding"  # just after it
    assert doc.word_at({"line": 0, "character": 13})[0] == "obj_1"
    assert doc.word_at({"line": 5, "character": 0})[0] == ""
