"""Reading back the per-trial CSVs ``recospec evaluate`` writes, to pool several tasks' results.

The paper's table pools its three tasks; each task is evaluated (and committed) on its own, in
its own session, so the pooled table is made afterwards from the ``*_trials.csv`` files. They are
results files that may come from anyone, so every field is checked: a bad row is our error with
its file and line, never a traceback or a silently wrong pooled number.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

from recospec import safeio
from recospec.errors import RecoError
from recospec.train.report import TrialResult, summarize

MAX_TRIALS_BYTES = 64 * 1024 * 1024
FIELDS = tuple(TrialResult.__dataclass_fields__)
ALL_TASKS = "all tasks"


class TrialsFileError(RecoError):
    """A trials CSV that is not one ``recospec evaluate`` could have written."""


def _int(text: str, field: str, where: str, *, optional: bool = False) -> int | None:
    if optional and text == "":
        return None
    digits = text[1:] if text.startswith("-") else text
    if not (digits.isascii() and digits.isdigit()) or len(text) > 19:
        raise TrialsFileError(f"{where}: expected an integer {field}, found {text!r}")
    return int(text)


def _float(text: str, field: str, where: str) -> float:
    try:
        value = float(text) if len(text) <= 64 else math.nan
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or not 0.0 <= value <= 1.0:
        raise TrialsFileError(f"{where}: expected a finite {field} in [0, 1], found {text!r}")
    return value


def _bool(text: str, field: str, where: str) -> bool:
    if text not in ("True", "False"):
        raise TrialsFileError(f"{where}: expected {field} True or False, found {text!r}")
    return text == "True"


def _name(text: str, field: str, where: str) -> str:
    """Task, method and failure names are identifiers, as in a spec (and safe to print)."""
    if not (text.isascii() and text.isidentifier()):
        raise TrialsFileError(f"{where}: expected a {field} name, found {safeio.printable(text)!r}")
    return text


def parse_row(row: dict[str, str], where: str) -> TrialResult:
    steps = _int(row["steps"], "steps", where)
    active = _int(row["active_steps"], "active_steps", where)
    if steps < 0 or not 0 <= active <= steps:
        raise TrialsFileError(f"{where}: expected 0 <= active_steps <= steps, found "
                              f"{active} and {steps}")
    return TrialResult(
        task=_name(row["task"], "task", where), method=_name(row["method"], "method", where),
        seed=_int(row["seed"], "seed", where, optional=True), failure=_name(row["failure"], "failure", where),
        trial=_int(row["trial"], "trial", where), env_seed=_int(row["env_seed"], "env_seed", where),
        success=_bool(row["success"], "success", where),
        qscore=_float(row["qscore"], "qscore", where), steps=steps, active_steps=active,
        detected=safeio.printable(row["detected"]), learner=safeio.printable(row["learner"]))


def read_trials(path: str | Path) -> list[TrialResult]:
    """Every trial of one ``*_trials.csv``, checked (see the module docstring)."""
    text = safeio.read_text(path, limit=MAX_TRIALS_BYTES, what="trials CSV")
    reader = csv.DictReader(io.StringIO(text, newline=""))
    out = []
    try:
        if tuple(reader.fieldnames or ()) != FIELDS:
            raise TrialsFileError(f"{path}:1: expected the header {','.join(FIELDS)}, found "
                                  f"{safeio.printable(','.join(reader.fieldnames or [])) or 'none'}")
        for row in reader:
            where = f"{path}:{reader.line_num}"
            if None in row or any(v is None for v in row.values()):
                raise TrialsFileError(f"{where}: expected {len(FIELDS)} fields, found "
                                      f"{len([v for v in row.values() if v is not None])}")
            out.append(parse_row(row, where))
    except csv.Error as exc:  # a field over csv's limit (128 KiB), a NUL byte, ...
        raise TrialsFileError(f"{path}:{reader.line_num + 1}: expected CSV, found {exc}") from None
    if not out:
        raise TrialsFileError(f"{path}: expected at least one trial, found none")
    return out


def pooled_summaries(results: Iterable[TrialResult]):
    """Per task (as ``evaluate`` reports them) plus rows over every task, named :data:`ALL_TASKS`."""
    results = list(results)
    tasks = {r.task for r in results}
    rows = summarize(results)
    if len(tasks) > 1:
        from dataclasses import replace

        across = summarize(replace(r, task=ALL_TASKS) for r in results)
        rows += [s for s in across if s.failure == "all"]
    return rows


def check_unique(results: Sequence[TrialResult]) -> None:
    """The same trial given twice (a file passed twice, or two runs of one task) is refused:
    pooling it would count its trials twice. So is one scene (env seed) met twice by one method
    and seed, as two runs with overlapping ``--seed0`` ranges would give."""
    seen: set[tuple] = set()
    scenes: set[tuple] = set()
    for r in results:
        key = (r.task, r.method, r.seed, r.failure, r.trial)
        if key in seen:
            raise TrialsFileError(f"expected each trial once, found task {r.task} method "
                                  f"{r.method} seed {r.seed} trial {r.trial} twice")
        seen.add(key)
        scene = (r.task, r.method, r.seed, r.env_seed)
        if scene in scenes:
            raise TrialsFileError(f"expected each scene once per method and seed, found task "
                                  f"{r.task} method {r.method} seed {r.seed} env seed "
                                  f"{r.env_seed} twice")
        scenes.add(scene)


def unequal_weights_note(results: Sequence[TrialResult]) -> str | None:
    """The rows over every task pool trials, so a task with more trials weighs more; the
    paper's average is the plain mean of per-task rates. The two agree only when every task
    gives each method the same number of trials: otherwise this says so (None when equal)."""
    counts: dict[str, dict[str, int]] = {}
    for r in results:
        per_task = counts.setdefault(r.method, {})
        per_task[r.task] = per_task.get(r.task, 0) + 1
    uneven = {m: c for m, c in counts.items() if len(set(c.values())) > 1}
    if not uneven:
        return None
    shown = "; ".join(f"{m}: " + ", ".join(f"{t} {n}" for t, n in sorted(c.items()))
                      for m, c in sorted(uneven.items()))
    return (f"the rows over all tasks weight each task by its trials, and the tasks' trial "
            f"counts differ ({shown}): they are not the plain mean of the per-task rates")
