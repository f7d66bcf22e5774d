"""``recospec library ls / show``: what the policy library on disk holds.

``recospec library ls [--library DIR]`` lists every trained entry (task, failure, variant,
seed, learner, steps, evaluation) and unfinished runs; ``recospec library show TASK FAILURE
VARIANT SEED`` prints an entry's ``meta.json``; ``recospec library curves --task T --out DIR``
writes the training curves of a task's entries (success, Q-score gain, Q-score per rollout,
averaged over seeds: CSV, Markdown of the last fifth, PNG; recospec/train/curves.py). Exit 0,
1 when the entry (or any entry of the task) does not exist.
"""

from __future__ import annotations

import argparse
import json

from recospec.errors import NotFoundError, UsageError


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("action", choices=["ls", "show", "curves", "compare"])
    parser.add_argument("key", nargs="*", metavar="TASK FAILURE VARIANT SEED",
                        help="for show: the entry's index")
    parser.add_argument("--library", default="library", metavar="DIR")
    parser.add_argument("--trust-library", action="store_true",
                        help="read library entries another user owns or may write (docs/security.md)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--task", help="for curves: the task whose entries to read")
    parser.add_argument("--out", default=".", metavar="DIR", help="for curves: output folder")
    parser.add_argument("--name", help="for curves: output file stem (default: TASK_curves)")
    parser.add_argument("--bin", type=int, default=8192, metavar="STEPS",
                        help="for curves: env steps per point (default 8192)")
    parser.add_argument("--failure", help="for compare: the failure whose entries to compare")
    parser.add_argument("--variants", nargs=2, default=["M3", "M4"], metavar=("A", "B"),
                        help="for compare: the two variants (default M3 M4: is M4 worse?)")
    parser.add_argument("--budget", type=int, help="for compare: env steps of the comparison")
    parser.add_argument("--window", type=int, default=16384, metavar="STEPS",
                        help="for compare: training rollouts ending in the last STEPS before "
                             "the budget (default 16384)")


def run(args: argparse.Namespace) -> int:
    if args.trust_library:  # the environment carries it into worker processes too
        import os

        os.environ["RECOSPEC_TRUST_LIBRARY"] = "1"
    from recospec.train.config import EntryKey
    from recospec.train.library import LibraryError, PolicyLibrary

    library = PolicyLibrary(args.library)
    if args.action == "ls":
        return _ls(library, args.json)
    if args.action == "curves":
        return _curves(library, args)
    if args.action == "compare":
        return _compare(library, args)
    if len(args.key) != 4 or not args.key[3].lstrip("-").isdigit():
        raise UsageError("expected show TASK FAILURE VARIANT SEED")
    task, failure, variant, seed = args.key
    try:
        entry = library.get(EntryKey(task, failure, variant, int(seed)))
    except LibraryError as exc:
        raise NotFoundError(str(exc)) from None
    from recospec import safeio

    print(safeio.dumps_json(entry.meta, indent=2, sort_keys=True))
    return 0


def _ls(library, as_json: bool) -> int:
    entries = list(library.entries())
    pending = library.in_progress()
    if as_json:
        from recospec import safeio

        # meta.json was read strictly (finite numbers only); dumps_json keeps it that way
        print(safeio.dumps_json({"entries": [e.meta for e in entries],
                                 "in_progress": [str(p) for p in pending],
                                 "running": [str(p) for p in library.running()],
                                 "unreadable": [{"path": str(p), "error": why}
                                                for p, why in library.unreadable()]},
                                indent=2, sort_keys=True))
        return 0
    from rich.table import Table

    from recospec.cli.output import console as make_console
    from recospec.cli.output import markup

    # names, paths and learners come from the library's folders and meta.json: escaped
    table = Table(title=f"policy library {markup(library.root)}")
    for col in ("task", "failure", "variant", "seed", "learner", "steps", "evaluation"):
        table.add_column(col)
    for e in entries:
        evals = ", ".join(f"{n}: {_rate(r.get('success_rate'))}/{_rate(r.get('qscore'))}"
                          for n, r in sorted(e.meta.get("evaluation", {}).items()))
        table.add_row(*(markup(x) for x in (e.key.task, e.key.failure, e.key.variant,
                                             e.key.seed, e.learner, e.steps, evals or "-")))
    console = make_console(soft_wrap=False)
    console.print(table)
    running = set(library.running())
    for p in pending:
        if p in running:
            console.print(f"training now: {markup(p)}")
        else:
            console.print(f"unfinished (resume with --resume): {markup(p)}")
    broken = library.unreadable()
    for _, why in broken:
        console.print(f"unreadable: {markup(why)}")
    if not entries and not pending and not broken:
        console.print("no entries")
    return 0


def _rate(value) -> str:
    """An evaluation number as shown in the table (meta.json checks it is one, or absent)."""
    return "-" if value is None else f"{value:.2f}"


def _curves(library, args: argparse.Namespace) -> int:
    from pathlib import Path

    from recospec.train import curves

    if not args.task:
        raise UsageError("expected curves --task TASK")
    try:
        points, missing = curves.collect(library, args.task, bin_steps=args.bin)
    except UsageError as exc:
        raise NotFoundError(str(exc)) from None
    from recospec.cli.output import echo

    for label in missing:
        echo(f"recospec: note: {label} has no training logs (trained with --no-tensorboard?)",
             err=True)
    if not points:
        raise NotFoundError(f"expected training logs for task '{args.task}', found none")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"expected --out to be a folder, found the file {out}")
    stem = args.name or f"{args.task}_curves"
    finals = curves.final_means(points)
    curves.write_csv(points, out / f"{stem}.csv")
    table = curves.markdown(finals)
    (out / f"{stem}.md").write_text(
        f"Training curves of {args.task}: mean ± sd across seeds over the last fifth of "
        f"training (bins of {args.bin} env steps)\n\n" + table, encoding="utf-8")
    curves.plot(points, out / f"{stem}.png", title=f"{args.task}: training episodes")
    echo(table, end="")
    echo(f"wrote {out / (stem + '.csv')}, {out / (stem + '.md')}, {out / (stem + '.png')}")
    return 0


def _compare(library, args: argparse.Namespace) -> int:
    from recospec.train.compare import compare

    if not (args.task and args.failure and args.budget):
        raise UsageError("expected compare --task TASK --failure FAILURE --budget STEPS")
    a, b = args.variants
    result = compare(library, args.task, args.failure, a, b, budget=args.budget,
                     window=args.window)
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
        return 0
    from recospec.cli.output import echo

    t, p = result.t_test()
    echo(f"{args.task}/{args.failure}: training success at {args.budget} env steps "
          f"(rollouts ending in the last {args.window}), {len(result.seeds)} paired seeds")
    for seed, x, y in zip(result.seeds, result.success_a, result.success_b):
        print(f"  seed {seed}: {a} {x:.3f}  {b} {y:.3f}  difference {y - x:+.3f}")
    print(f"  mean difference {b} - {a}: {result.mean_difference:+.3f}; paired t {t:.3f} "
          f"(two-sided p {p:.3f}); exact sign-flip p that {b} is worse: "
          f"{result.permutation_p():.4f}")
    if result.short:
        print(f"  not compared (trained short of {args.budget} steps): {', '.join(result.short)}")
    return 0
