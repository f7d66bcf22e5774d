"""``recospec baseline``: the no-recovery (M1) baseline of the scripted base policy.

Runs ``--trials`` nominal-start episodes per task (default 20, seeds ``--seed`` onwards) with
the base policy's default failure injection, and prints a Markdown table: success rate, its
binomial standard error, mean Q-score, and how often each failure occurred (``--no-injection``:
the controller alone, injection off). ``--out FILE`` also
writes the table there; ``--json`` prints the numbers instead. CPU only. Exit codes: 0, 2 usage.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

TASKS = ("sorting_vegetables", "soda_can_disposal", "toolbox_organization")

from recospec.cli.commands._specs import add_spec_option, task_spec
from recospec.errors import UsageError


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", action="append", choices=TASKS, metavar="TASK",
                        help=f"a task (repeatable; default all three: {', '.join(TASKS)})")
    parser.add_argument("--trials", type=int, default=20, help="trials per task (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="first reset seed (default 0)")
    parser.add_argument("--out", metavar="FILE", help="also write the Markdown table here")
    parser.add_argument("--json", action="store_true", help="print the numbers as JSON")
    parser.add_argument("--no-injection", action="store_true",
                        help="turn failure injection off (the controller's own reliability)")
    parser.add_argument("--base", default=None, metavar="MODULE:CALLABLE|openpi://HOST:PORT|FILE",
                        help="another base policy (its failures are its own; docs/vla.md)")
    add_spec_option(parser)


def run(args: argparse.Namespace) -> int:
    if args.trials < 1:
        raise UsageError(f"expected --trials >= 1, found {args.trials}")
    if args.base and args.no_injection:
        raise UsageError("expected --no-injection only for the scripted base, found --base too "
                         "(a served base injects what its server does: the scripted server's "
                         "--inject)")
    from recospec.fetch.baseline import markdown, run_baseline

    base = None
    if args.base:
        from recospec.train.trainer import base_factory

        base = base_factory(args.base)
    tasks = args.task or TASKS
    specs = {t: task_spec(t, args.spec) for t in tasks} if args.spec else None
    results = run_baseline(tasks, trials=args.trials, seed=args.seed,
                           inject=not args.no_injection, base=base, specs=specs)
    table = markdown(results)
    if args.out:
        Path(args.out).write_text(table, encoding="utf-8")
    if args.json:
        print(json.dumps([r.to_json() for r in results], indent=2))
    else:
        from recospec.cli.output import echo

        echo(table, end="")
    return 0
