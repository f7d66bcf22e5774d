"""recospec.train.compare: paired training success at a budget, a t test and an exact test."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from recospec.errors import UsageError
from recospec.train import compare as C
from recospec.train.config import EntryKey


def test_student_t_tail_matches_tables():
    for t, df, expected in ((2.0, 3, 0.0697), (1.0, 10, 0.1704), (3.0, 5, 0.0150), (0.0, 4, 0.5)):
        assert C.student_t_sf(t, df) == pytest.approx(expected, abs=5e-5)


def comparison(a, b):
    return C.Comparison("t", "f", "M3", "M4", 100, 10, tuple(range(len(a))), tuple(a), tuple(b))


def test_paired_statistics():
    c = comparison([0.1, 0.2, 0.3, 0.4], [0.3, 0.3, 0.5, 0.5])
    assert c.differences == pytest.approx((0.2, 0.1, 0.2, 0.1))
    t, p = c.t_test()
    assert t == pytest.approx(0.15 / (math.sqrt(1 / 300) / 2)) and p == pytest.approx(0.0138, abs=5e-4)
    assert c.permutation_p() == pytest.approx(1.0)  # every difference positive: not worse
    worse = comparison([0.3, 0.3, 0.5, 0.5], [0.1, 0.2, 0.3, 0.4])
    assert worse.permutation_p() == pytest.approx(1 / 16)  # the most extreme of 2^4 flips


def test_equal_runs_and_one_seed_are_handled():
    assert comparison([0.5, 0.5], [0.5, 0.5]).t_test() == (0.0, 1.0)
    assert all(math.isnan(x) for x in comparison([0.5], [0.6]).t_test())
    assert comparison([0.5], [0.6]).to_json()["t"] is None


def test_compare_reads_each_entry_inside_the_window(monkeypatch):
    logs = {("M3", 0): [(50, 0.0), (95, 0.2), (100, 0.4), (120, 1.0)],
            ("M4", 0): [(95, 0.5), (100, 0.7)],
            ("M3", 1): [(100, 0.1)], ("M4", 1): [(100, 0.3)], ("M4", 2): [(100, 0.9)]}
    entries = [SimpleNamespace(key=EntryKey("t", "f", v, s), logs=pts, steps=120)
               for (v, s), pts in logs.items()]
    library = SimpleNamespace(entries=lambda: iter(entries))
    monkeypatch.setattr(C, "read_scalars", lambda e, tags: {"episode/success": e.logs})
    result = C.compare(library, "t", "f", "M3", "M4", budget=100, window=10)
    assert result.seeds == (0, 1)  # seed 2 has no M3 run: not paired
    assert result.success_a == pytest.approx((0.3, 0.1))
    assert result.success_b == pytest.approx((0.6, 0.3))
    with pytest.raises(UsageError):
        C.compare(library, "t", "f", "M3", "M4", budget=100, window=200)
    with pytest.raises(UsageError):
        C.compare(library, "t", "other", "M3", "M4", budget=100, window=10)


def test_an_entry_trained_short_of_the_budget_is_left_out_and_named(monkeypatch):
    entries = [SimpleNamespace(key=EntryKey("t", "f", v, s), logs=[(95, 0.5)], steps=steps)
               for v, s, steps in (("M3", 0, 100), ("M4", 0, 100), ("M3", 1, 100),
                                   ("M4", 1, 96))]
    library = SimpleNamespace(entries=lambda: iter(entries))
    monkeypatch.setattr(C, "read_scalars", lambda e, tags: {"episode/success": e.logs})
    result = C.compare(library, "t", "f", "M3", "M4", budget=100, window=10)
    assert result.seeds == (0,) and result.short == ("t/f/M4/seed 1 (96 steps)",)
    assert result.to_json()["short"] == ["t/f/M4/seed 1 (96 steps)"]
