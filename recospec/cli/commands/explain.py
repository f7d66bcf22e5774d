"""``recospec explain DESCRIPTOR``: the full compile trace of one descriptor.

Everything ``check`` shows, plus each role's filter and tie-break, each gate's expression, the
state the reward reads, and, with ``--trigger STATE.json``, the bindings the trigger state
settles and each term's potential and gate there. Exit 0 accepted, 1 rejected, 2 usage.
"""

from __future__ import annotations

import argparse
import json

from recospec.cli.commands.check import add_spec_options
from recospec.errors import UsageError


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("descriptor", nargs="?", metavar="DESCRIPTOR", help="a descriptor file, or -")
    add_spec_options(parser)
    parser.add_argument("--json", action="store_true", help="print the trace as one JSON object")


def run(args: argparse.Namespace) -> int:
    if not args.descriptor:
        raise UsageError("expected a DESCRIPTOR file (or - for stdin), found none")
    from recospec.cli.commands._common import Session
    from recospec.cli.output import markup
    from recospec.compiler.trace import trigger_lines
    from recospec.reward.compiled import CompiledReward

    session = Session.from_args(args)
    source, line, outcome = session.one(args.descriptor)
    if not outcome.accepted:
        session.report(source, line, outcome)
        return 1
    result = outcome.result
    data = result.to_json()
    # the reward settled on the trigger state by the check, else one built without a trigger
    reward = outcome.reward or CompiledReward(outcome.spec, result.plan)
    data["requirements"] = reward.requirements.to_json()
    extra = ["reads       " + _reads(reward.requirements.to_json())]
    if session.trigger is not None:
        data["bindings"] = reward.bindings
        extra.extend(trigger_lines(reward, session.trigger))
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    session.report(source, line, outcome, full=True)
    for text in extra:
        session.console.print("  " + markup(text))
    return 0


def _reads(req: dict) -> str:
    parts = []
    for channel, items in req.items():
        if items:
            shown = [i if isinstance(i, str) else "/".join(i) for i in items]
            parts.append(f"{channel}: {', '.join(shown)}")
    return "; ".join(parts) or "nothing"
