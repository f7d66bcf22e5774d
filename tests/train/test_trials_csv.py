"""Reading evaluate's per-trial CSVs back and pooling several tasks (recospec report)."""

from __future__ import annotations

import csv

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recospec.cli import main
from recospec.train.report import TrialResult, write_trials_csv
from recospec.train.trials_csv import (
    ALL_TASKS,
    FIELDS,
    TrialsFileError,
    check_unique,
    pooled_summaries,
    read_trials,
)

trials = st.builds(
    TrialResult,
    task=st.sampled_from(["sorting_vegetables", "soda_can_disposal", "toolbox_organization"]),
    method=st.sampled_from(["M1", "M2", "M3", "M4"]),
    seed=st.one_of(st.none(), st.integers(0, 9)),
    failure=st.sampled_from(["dropped_box", "fallen_can_on_table"]),
    trial=st.integers(0, 10_000), env_seed=st.integers(0, 2**31),
    success=st.booleans(), qscore=st.floats(0, 1),
    steps=st.just(300), active_steps=st.integers(0, 300),
    detected=st.sampled_from(["", "dropped_box", "dropped_box|unclosed_lid"]),
    learner=st.sampled_from(["none", "ppo", "sac"]),
)


@settings(max_examples=40, deadline=None)
@given(st.lists(trials, min_size=1, max_size=30))
def test_what_evaluate_writes_reads_back_the_same(tmp_path_factory, rows):
    path = tmp_path_factory.mktemp("t") / "x_trials.csv"
    write_trials_csv(rows, path)
    assert read_trials(path) == rows


@settings(max_examples=40, deadline=None)
@given(st.lists(trials, min_size=1, max_size=40))
def test_the_rows_over_all_tasks_count_every_trial_once(rows):
    pooled = pooled_summaries(rows)
    across = {s.method: s for s in pooled if s.task == ALL_TASKS}
    if len({r.task for r in rows}) == 1:
        assert not across
        return
    for method, s in across.items():
        mine = [r for r in rows if r.method == method]
        assert s.trials == len(mine) and s.successes == sum(r.success for r in mine)
        assert s.failure == "all"


def _write(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(FIELDS)
        w.writerows(rows)
    return path


GOOD = ["soda_can_disposal", "M3", "0", "fallen_can_on_table", "0", "10000", "True", "0.6",
        "300", "12", "", "ppo"]


@pytest.mark.parametrize("index, value, words", [
    (7, "nan", "finite qscore"), (7, "1e400", "finite qscore"), (7, "1.5", r"in \[0, 1\]"),
    (6, "yes", "success True or False"), (4, "1" * 400, "integer trial"),
    (2, "zero", "integer seed"), (0, "\x1b[2Jsoda", "task name"), (1, "M3|M4", "method name"),
    (9, "301", "active_steps <= steps"),
])
def test_a_bad_field_is_our_error_with_file_and_line(tmp_path, index, value, words):
    row = list(GOOD)
    row[index] = value
    path = _write(tmp_path / "t.csv", [GOOD, row])
    with pytest.raises(TrialsFileError, match=words) as err:
        read_trials(path)
    assert f"{path}:3" in str(err.value) and "\x1b" not in str(err.value)


def test_wrong_header_short_rows_and_empty_files_are_refused(tmp_path):
    bad = tmp_path / "h.csv"
    bad.write_text("task,method\nsoda,M1\n")
    with pytest.raises(TrialsFileError, match="expected the header"):
        read_trials(bad)
    with pytest.raises(TrialsFileError, match="expected 12 fields"):
        read_trials(_write(tmp_path / "s.csv", [GOOD[:5]]))
    with pytest.raises(TrialsFileError, match="at least one trial"):
        read_trials(_write(tmp_path / "e.csv", []))


def test_a_trial_given_twice_is_refused():
    row = TrialResult("t", "M3", 0, "f", 0, 1, True, 1.0, 3, 1, "", "ppo")
    with pytest.raises(TrialsFileError, match="twice"):
        check_unique([row, row])


def test_report_writes_the_pooled_table_and_plot(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    a = _write(tmp_path / "a_trials.csv", [GOOD])
    other = ["toolbox_organization", *GOOD[1:3], "dropped_box", *GOOD[4:6], "False", *GOOD[7:]]
    b = _write(tmp_path / "b_trials.csv", [other])
    assert main(["report", str(a), str(b), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert f"| {ALL_TASKS} | M3 | 2 | 0.50 |" in out
    for suffix in ("csv", "md", "png"):
        assert (tmp_path / "out" / f"pooled.{suffix}").stat().st_size > 0
    assert main(["report", str(a), str(a), "--out", str(tmp_path / "out")]) == 2  # twice
    assert main(["report", str(tmp_path), "--out", str(tmp_path / "out")]) == 2  # a folder
    assert "Traceback" not in capsys.readouterr().err


def test_a_double_minus_and_csv_level_errors_are_ours_with_the_line(tmp_path):
    row = list(GOOD)
    row[4] = "--1"  # passed a lstrip("-") test once, then int() raised
    with pytest.raises(TrialsFileError, match="integer trial"):
        read_trials(_write(tmp_path / "d.csv", [row]))
    big = tmp_path / "big.csv"  # a field past csv's 128 KiB limit
    big.write_text(",".join(FIELDS) + "\n" + ",".join(GOOD[:10]) + ',"' + "x" * 200_000 + '",ppo\n')
    with pytest.raises(TrialsFileError, match=f"{big}:2: expected CSV, found field larger"):
        read_trials(big)
    head = tmp_path / "head.csv"
    head.write_text("x" * 200_000 + "\n")
    with pytest.raises(TrialsFileError, match=f"{head}:1: expected CSV"):
        read_trials(head)


def test_one_scene_twice_for_a_method_and_seed_is_refused():
    a = TrialResult("t", "M3", 0, "f", 0, 10000, True, 1.0, 3, 1, "", "ppo")
    b = TrialResult("t", "M3", 0, "f", 7, 10000, False, 0.0, 3, 1, "", "ppo")
    with pytest.raises(TrialsFileError, match="env seed 10000 twice"):
        check_unique([a, b])
    check_unique([a, TrialResult("t", "M3", 1, "f", 7, 10000, False, 0.0, 3, 1, "", "ppo")])


def test_unequal_trial_counts_across_tasks_are_noted():
    from recospec.train.trials_csv import unequal_weights_note

    rows = [TrialResult(task, "M3", 0, "f", i, i, True, 1.0, 3, 1, "", "ppo")
            for task, n in (("a", 2), ("b", 3)) for i in range(n)]
    assert "a 2, b 3" in unequal_weights_note(rows)
    assert unequal_weights_note([r for r in rows if r.trial < 2]) is None
