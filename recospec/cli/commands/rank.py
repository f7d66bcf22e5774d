"""``recospec rank``: test a reward before training on it (docs/rewards.md).

``recospec rank TRACE... (-d DESCRIPTOR | --task T --failure F)`` prints every variant's return
on every labelled trajectory (JSON Lines or ``.npz``, a folder stands for those in it; each says
``meta.recovering``) and whether every recovering trajectory outranks every other one. Exit 0
when each ``--require``d variant (default M4) ranks, 1 when one does not, 2 on bad usage.

``recospec rank --record --task T --failure F --out DIR`` first rolls out the shipped behaviour
set in the Fetch scenes (the base alone, the hand-written recovery, and the reward hacks of
recospec/fetch/behaviours.py) over ``--seeds`` scene seeds, writes the traces, and ranks them.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from recospec.cli.commands._specs import add_spec_option
from recospec.errors import UsageError

VARIANTS = ["M2", "M3", "M4", "potential"]


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("traces", nargs="*", metavar="TRACE",
                        help="trajectory files or folders of them (.jsonl, .npz)")
    parser.add_argument("--descriptor", "-d", metavar="FILE", help="the descriptor to compile")
    parser.add_argument("--task", help="with --failure: rank the failure's canonical descriptor")
    parser.add_argument("--failure")
    add_spec_option(parser)
    parser.add_argument("--search-path", "-I", action="append", default=[], metavar="DIR")
    parser.add_argument("--variant", nargs="+", default=VARIANTS, choices=VARIANTS,
                        help="variants to report (default all)")
    parser.add_argument("--require", nargs="+", default=["M4"], choices=VARIANTS,
                        help="variants that must rank for exit 0 (default M4)")
    parser.add_argument("--no-penalties", action="store_true",
                        help="leave the action penalties out of the returns")
    parser.add_argument("--gamma", type=float, default=0.99, help="the potential variant's gamma")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--record", action="store_true",
                        help="roll out the behaviour set in the Fetch scenes first (needs sim)")
    parser.add_argument("--out", metavar="DIR", help="with --record: where the traces go")
    parser.add_argument("--seeds", type=int, default=3, help="with --record: scene seeds")
    parser.add_argument("--seed0", type=int, default=50_000,
                        help="with --record: the first scene seed")
    parser.add_argument("--horizon", type=int, default=None,
                        help="with --record: env steps per rollout (default: the task's)")


def run(args: argparse.Namespace) -> int:
    from recospec.compiler.plan import check_gamma

    check_gamma(args.gamma, "--gamma")
    if not set(args.require) <= set(args.variant):
        raise UsageError("expected every --require variant among --variant")
    spec, descriptor = _descriptor(args)
    paths = _record(args) if args.record else _trace_paths(args.traces)
    from recospec.reward.ranking import rank
    from recospec.reward.trajectory import read_trajectory

    trajectories = [read_trajectory(p) for p in paths]
    for p, t in zip(paths, trajectories):
        if not isinstance(t.meta.get("recovering"), bool):
            raise UsageError(f"expected {p} to say whether it recovers (a first line "
                             '{"meta": {"recovering": true|false}}, or an npz meta), found none')
    report = rank(spec, descriptor, trajectories, [p.name for p in paths],
                  variants=args.variant, penalties=not args.no_penalties, gamma=args.gamma)
    if args.json:
        print(json.dumps(report.to_json(), indent=2))
    else:
        _print(report)
    return 0 if all(report.variant(v).ranks for v in args.require) else 1


def _descriptor(args):
    if args.descriptor and (args.task or args.failure):
        raise UsageError("expected --descriptor or --task/--failure, not both")
    if args.descriptor:
        from recospec.cli.commands._common import Session

        session = Session.from_args(argparse.Namespace(
            spec=args.spec, search_path=args.search_path, variant="M4", gamma=args.gamma,
            json=False, trigger=None))
        source, line, outcome = session.one(args.descriptor)
        if outcome.spec is None or outcome.result.descriptor is None:
            session.report(source, line, outcome)
            raise UsageError(f"expected a descriptor the specs accept, found {source} rejected")
        return outcome.spec, outcome.result.descriptor
    if not (args.task and args.failure):
        raise UsageError("expected --descriptor FILE, or --task T and --failure F")
    from recospec.cli.commands._specs import task_spec
    from recospec.compiler.canonical import canonical_descriptor

    spec = task_spec(args.task, args.spec)
    return spec, canonical_descriptor(spec, args.task, args.failure)


def _trace_paths(names: list[str]) -> list[Path]:
    if not names:
        raise UsageError("expected TRACE files or folders (or --record), found none")
    out: list[Path] = []
    for name in names:
        p = Path(name)
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.suffix in (".jsonl", ".npz") and q.is_file())
            if not found:
                raise UsageError(f"expected .jsonl or .npz trajectories in {p}, found none")
            out += found
        elif p.is_file():
            out.append(p)
        else:
            raise UsageError(f"expected a trajectory file or folder, found nothing at {name!r}")
    return out


def _record(args) -> list[Path]:
    if not (args.task and args.failure and args.out):
        raise UsageError("expected --task, --failure and --out with --record")
    if args.seeds < 1 or args.seed0 < 0 or (args.horizon is not None and args.horizon < 2):
        raise UsageError("expected --seeds >= 1, --seed0 >= 0 and --horizon >= 2")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"expected --out to be a folder, found the file {out}")
    from recospec.train.recording import record_failure

    seeds = range(args.seed0, args.seed0 + args.seeds)
    return record_failure(args.task, args.failure, out, seeds=seeds, horizon=args.horizon,
                          specs=tuple(args.spec))


def _print(report) -> None:
    from rich.table import Table

    from recospec.cli.output import console as make_console
    from recospec.cli.output import markup

    console = make_console(soft_wrap=False)
    table = Table(title="return per trajectory" + ("" if report.penalties else " (no penalties)"))
    for col in ("trajectory", "behaviour", "recovers", *(v.variant for v in report.variants)):
        table.add_column(col, justify="left" if col in ("trajectory", "behaviour") else "right")
    for i, name in enumerate(report.names):
        cells = [_num(v.returns[i]) for v in report.variants]
        table.add_row(markup(name), markup(report.behaviours[i]),
                      "yes" if report.recovering[i] else "no", *cells)
    console.print(table)
    for v in report.variants:
        margin = "n/a" if v.margin is None else f"{v.margin:+.4f}"
        verdict = "ranks the recovery first" if v.ranks else "does not rank the recovery first"
        rejected = f"; trigger rejected on {len(v.rejected)} trajectories" if v.rejected else ""
        console.print(f"{v.variant}: {verdict} (margin {margin}{rejected})")


def _num(x) -> str:
    return "rejected" if x is None else f"{x:.4f}"
