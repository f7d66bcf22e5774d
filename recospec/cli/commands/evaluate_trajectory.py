"""``recospec eval``: evaluate a compiled reward on a recorded trajectory, with no simulator.

``recospec eval --descriptor D --trace T [--spec S]`` reads the trajectory (JSON Lines of
states or an ``.npz``; see recospec/reward/trajectory.py), resets the reward on its first state and
prints a per-step, per-term table and the totals (``--json`` for data). Exit 0 evaluated,
1 descriptor rejected, 2 usage error or unreadable input.
"""

from __future__ import annotations

import argparse
import json

from recospec.cli.commands.check import add_spec_options
from recospec.errors import UsageError


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--descriptor", "-d", required=False, metavar="FILE", help="the descriptor")
    parser.add_argument("--trace", "-t", required=False, metavar="FILE",
                        help="the trajectory: JSON Lines of states, or .npz")
    add_spec_options(parser)
    parser.add_argument("--json", action="store_true", help="print steps and totals as JSON")


def run(args: argparse.Namespace) -> int:
    if not args.descriptor or not args.trace:
        raise UsageError("expected --descriptor FILE and --trace FILE")
    from recospec.cli.commands._common import Outcome, Session
    from recospec.compiler.plan import CheckResult
    from recospec.errors import DescriptorError
    from recospec.reward.compiled import CompiledReward
    from recospec.reward.trajectory import evaluate, read_trajectory

    session = Session.from_args(args)
    source, line, outcome = session.one(args.descriptor)
    if not outcome.accepted:
        session.report(source, line, outcome)
        return 1
    traj = read_trajectory(args.trace)
    reward = CompiledReward(outcome.spec, outcome.result.plan)
    try:
        report = evaluate(reward, traj)
    except DescriptorError as exc:  # the trajectory's first state is the trigger: it rejects
        rejected = CheckResult(None, exc.rejection, outcome.result.descriptor)
        session.report(f"{source} (on the trajectory's first state)", line, Outcome(rejected))
        return 1
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    _print_table(report, session.console)
    return 0


def _print_table(report: dict, console) -> None:
    from rich.table import Table

    from recospec.cli.output import markup

    steps = report["steps"]
    terms = [k for k in steps[0] if k not in ("t", "total", "stage", "next_stage", "stage_reward")
             and not k.startswith("-") and not k.endswith(".gate")] if steps else []
    staged = bool(steps) and "stage" in steps[0]
    table = Table(title="reward per step (term contributions; gates as 0/1 in term order; "
                  "stage: the tracked stage the step was scored in)")
    stage_col = ("stage",) if staged else ()
    paid_col = ("stage reward",) if staged else ()
    for c in ("t", *stage_col, *terms, *paid_col, "gates", "penalty", "total"):
        table.add_column(markup(c), justify="right", no_wrap=True)
    for row in steps:
        gates = " ".join(f"{row[f'{c}.gate']:g}" for c in terms)
        penalty = sum(v for k, v in row.items() if k.startswith("-"))
        stage = (markup(row["stage"]),) if staged else ()
        paid = (_fmt(row["stage_reward"]),) if staged else ()
        table.add_row(str(row["t"]), *stage, *(_fmt(row[c]) for c in terms), *paid, gates,
                      _fmt(penalty), _fmt(row["total"]))
    totals = report["totals"]
    penalty = sum(v for k, v in totals.items() if k.startswith("-"))
    table.add_row("sum", *(("",) if staged else ()), *(_fmt(totals.get(c, 0.0)) for c in terms),
                  *((_fmt(totals.get("stage_reward", 0.0)),) if staged else ()), "",
                  _fmt(penalty), _fmt(totals["total"]))
    console.print(table)
    console.print("bindings: " + markup("; ".join(", ".join(f"{k}={v}" for k, v in b.items())
                                                 for b in report["bindings"])))
    console.print(f"fingerprint: {markup(report['fingerprint'])}")


def _fmt(x) -> str:
    if x is None:
        return ""
    return f"{x:.4f}" if isinstance(x, float) else str(x)
