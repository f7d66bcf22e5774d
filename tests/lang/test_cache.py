"""The spec cache: a hit gives the same IR and diagnostics; anything odd is ignored, never fatal."""

from __future__ import annotations

import os

from states import SPECS

from recospec.lang import cache
from recospec.lang.ir import strip_spans
from recospec.lang.loader import load


def test_a_cached_load_equals_a_fresh_one(tmp_path, monkeypatch):
    monkeypatch.setenv("RECOSPEC_CACHE_DIR", str(tmp_path / "c"))
    first = load(SPECS / "soda_can_disposal.reco")
    assert any((tmp_path / "c").iterdir())  # written
    second = load(SPECS / "soda_can_disposal.reco")
    assert strip_spans(first.spec) == strip_spans(second.spec)
    assert first.diagnostics == second.diagnostics
    monkeypatch.setenv("RECOSPEC_NO_CACHE", "1")
    assert strip_spans(load(SPECS / "soda_can_disposal.reco").spec) == strip_spans(first.spec)


def test_a_changed_source_misses(tmp_path, monkeypatch):
    monkeypatch.setenv("RECOSPEC_CACHE_DIR", str(tmp_path / "c"))
    spec = tmp_path / "k.reco"
    spec.write_text("kind a\n")
    assert [k.name for k in load(spec).spec.kinds.values()] == ["a"]
    spec.write_text("kind b\n")
    assert [k.name for k in load(spec).spec.kinds.values()] == ["b"]


def test_corrupt_entries_are_ignored(tmp_path, monkeypatch):
    d = tmp_path / "c"
    monkeypatch.setenv("RECOSPEC_CACHE_DIR", str(d))
    load(SPECS / "stdlib.reco")
    for entry in d.iterdir():
        entry.write_bytes(b"not an entry")
    assert load(SPECS / "stdlib.reco").ok


def test_a_directory_others_can_write_is_not_trusted(tmp_path, monkeypatch):
    d = tmp_path / "c"
    d.mkdir()
    os.chmod(d, 0o777)
    monkeypatch.setenv("RECOSPEC_CACHE_DIR", str(d))
    cache.put("k", "parser", [1, 2])
    assert cache.get("k", "parser") is None
    assert not list(d.iterdir())
