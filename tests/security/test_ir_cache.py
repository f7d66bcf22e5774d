"""Class 2: the spec cache runs no code, trusts only the user's own private entries, re-verifies
what it reads, stays bounded, and rebuilds whatever it cannot read.

The attacks: a pickle planted where the cache reads; an entry swapped for another source's
(same user, or a file others may write, or a symlink); a cache grown without bound; corrupt
entries that crash every command; Lark's own parser cache, also a pickle.
"""

from __future__ import annotations

import os
import pickle
import shutil
from pathlib import Path

import pytest
from security_helpers import SPECS

from recospec.lang import cache
from recospec.lang.ir import strip_spans
from recospec.lang.loader import load

SPEC_A = "kind a\nkind shared\n"
SPEC_B = "kind b\nkind shared\nkind extra\n"


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("RECOSPEC_CACHE_DIR", str(d))
    monkeypatch.delenv("RECOSPEC_NO_CACHE", raising=False)
    return d


def _entries(d: Path) -> set[Path]:
    return {p for p in d.rglob("*") if p.is_file()} if d.exists() else set()


@pytest.fixture
def no_unpickling(monkeypatch):
    """Any unpickling anywhere (the cache, Lark's cache) fails the test."""
    def refuse(*args, **kwargs):
        raise AssertionError("something was unpickled")

    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(pickle, "loads", refuse)
    monkeypatch.setattr(pickle, "Unpickler", refuse)


def test_loading_specs_unpickles_nothing_even_with_pickles_planted(cache_dir, tmp_path,
                                                                   no_unpickling):
    from recospec.lang import parser

    spec = tmp_path / "a.reco"
    spec.write_text(SPEC_A)
    first = load(spec)  # fills the cache (and, without the fix, Lark's pickle cache)
    # plant a code-running pickle under every name the cache has, and the names it used to use
    marker = tmp_path / "pwned"
    payload = pickle.dumps(_Boom(marker))
    for entry in _entries(cache_dir):
        for name in (entry.name, entry.stem + ".pickle", entry.stem + ".cache"):
            (entry.parent / name).write_bytes(payload)
    parser.get_parser.cache_clear()
    second = load(spec)
    parser.get_parser.cache_clear()
    load(SPECS / "soda_can_disposal.reco")  # a miss: parses with Lark
    assert not marker.exists()
    assert strip_spans(first.spec) == strip_spans(second.spec)


class _Boom:
    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "code ran"))


def _entries_of(text: str, spec: Path, d: Path, monkeypatch) -> list[Path]:
    """The cache entries (Lark's own left out) that loading ``text`` as ``spec`` writes in ``d``."""
    monkeypatch.setenv("RECOSPEC_CACHE_DIR", str(d))
    spec.write_text(text)
    assert load(spec).ok
    return sorted(p for p in _entries(d) if not p.name.startswith("lark-"))


@pytest.mark.parametrize("how", ["as_is", "others_may_write", "symlink"])
def test_a_poisoned_entry_is_never_believed(cache_dir, tmp_path, monkeypatch, how):
    spec = tmp_path / "s.reco"
    b_files = _entries_of(SPEC_B, spec, tmp_path / "b-cache", monkeypatch)
    a_files = _entries_of(SPEC_A, spec, cache_dir, monkeypatch)
    assert len(a_files) == len(b_files) == 2  # the module and its checks
    for pairing in (b_files, b_files[::-1]):  # whichever B entry lands on whichever A name
        for a_path, b_path in zip(a_files, pairing):
            a_path.unlink(missing_ok=True)
            if how == "symlink":
                a_path.symlink_to(b_path)
            else:
                shutil.copyfile(b_path, a_path)
                if how == "others_may_write":
                    os.chmod(a_path, 0o666)
        result = load(spec)
        assert sorted(result.spec.kinds) == ["a", "shared"]  # spec A, whatever the cache says


def test_a_directory_others_may_write_is_not_used(cache_dir, tmp_path):
    spec = tmp_path / "s.reco"
    spec.write_text(SPEC_A)
    cache_dir.mkdir(mode=0o700)
    os.chmod(cache_dir, 0o777)
    assert load(spec).ok
    assert not _entries(cache_dir)


def test_the_cache_stays_within_its_size_bound(cache_dir, tmp_path, monkeypatch):
    monkeypatch.setenv("RECOSPEC_CACHE_MAX_BYTES", "60000")
    for i in range(60):
        spec = tmp_path / f"s{i}.reco"
        spec.write_text("".join(f"kind k{i}_{j}\n" for j in range(40)))
        assert load(spec).ok
    total = sum(p.stat().st_size for p in _entries(cache_dir))
    assert 0 < total <= 60000


CORRUPT = [
    b"",
    b"\x80\x05\x95" + b"\xff" * 8,  # a pickle frame claiming 2**64 bytes: OverflowError
    b"\x80\x04\x95\xff\xff\xff\xff\xff\xff\xff\x7f",
    b"{",
    b'{"key": "wrong", "value": null}',
    b"[" * 100_000,
    b'{"key": 1e400}',
    b"\xff\xfe not utf-8",
]


@pytest.mark.parametrize("junk", CORRUPT, ids=range(len(CORRUPT)))
def test_a_corrupt_entry_is_rebuilt(cache_dir, junk):
    assert load(SPECS / "stdlib.reco").ok
    entries = _entries(cache_dir)
    for p in entries:
        p.write_bytes(junk)
    assert load(SPECS / "stdlib.reco").ok  # no exception, the same verdict
    # and it was rebuilt: no entry still holds the junk
    assert all(p.read_bytes() != junk for p in _entries(cache_dir))
    assert load(SPECS / "stdlib.reco").ok


def test_cache_files_and_folder_are_private(cache_dir):
    load(SPECS / "stdlib.reco")
    assert (cache_dir.stat().st_mode & 0o077) == 0
    for p in _entries(cache_dir):
        assert (p.stat().st_mode & 0o077) == 0, p


def test_put_and_get_round_trip_only_data(cache_dir):
    assert cache.get(cache.key("checks", "x"), "checks") is None
    cache.put(cache.key("checks", "x"), "checks", [])
    assert cache.get(cache.key("checks", "x"), "checks") == []
