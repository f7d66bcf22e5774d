"""``recospec report TRIALS.csv ...``: one table and one Figure-4 plot from several evaluations.

Each task of the results run is evaluated on its own (docs/results/run_task.sh); this pools their
``*_trials.csv`` files: per-task rows as ``evaluate`` writes them, plus rows over every task
(``all tasks``), with binomial standard errors over all the pooled trials. Exit 0, or 2 on a
file that is not a trials CSV.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from recospec.errors import UsageError


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trials", nargs="+", metavar="TRIALS_CSV",
                        help="per-trial CSVs written by recospec evaluate (NAME_trials.csv)")
    parser.add_argument("--out", default=".", help="folder for NAME.csv, NAME.md and NAME.png")
    parser.add_argument("--name", default="pooled", help="file name stem (default pooled)")
    parser.add_argument("--title", default=None, help="the plot's title")


def run(args: argparse.Namespace) -> int:
    from recospec.train import report
    from recospec.train.trials_csv import (
        check_unique,
        pooled_summaries,
        read_trials,
        unequal_weights_note,
    )

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"expected --out to be a folder, found the file {args.out}")
    results = [r for path in args.trials for r in read_trials(path)]
    check_unique(results)
    summaries = pooled_summaries(results)
    report.write_csv(summaries, out / f"{args.name}.csv")
    note = unequal_weights_note(results)
    (out / f"{args.name}.md").write_text(report.markdown(summaries)
                                         + (f"\nNote: {note}.\n" if note else ""), encoding="utf-8")
    if note:
        import sys

        print(f"recospec: note: {note}", file=sys.stderr)
    tasks = sorted({r.task for r in results})
    report.plot(summaries, out / f"{args.name}.png",
                title=args.title or f"{len(results)} trials over {', '.join(tasks)}")
    print(report.markdown([s for s in summaries if s.failure == "all"]), end="")
    return 0
