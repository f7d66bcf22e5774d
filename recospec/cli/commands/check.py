"""``recospec check DESCRIPTOR...``: accept or reject VLM recovery descriptors.

Each argument is a file holding one JSON descriptor or JSON Lines, or ``-`` for stdin. The spec
is found by the descriptor's task among ``--spec`` files, the ``--search-path`` directories and
the shipped specs. Exit codes: 0 all accepted, 1 any rejected, 2 usage error or broken spec.
"""

from __future__ import annotations

import argparse

from recospec.errors import UsageError


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("descriptors", nargs="*", metavar="DESCRIPTOR",
                        help="descriptor files (JSON or JSON Lines), or - for stdin")
    add_spec_options(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object per descriptor")
    parser.add_argument("--quiet", "-q", action="store_true", help="print only the verdicts")


def add_spec_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--spec", action="append", default=[], metavar="FILE",
                        help="a .reco spec to look tasks up in (repeatable)")
    parser.add_argument("--search-path", "-I", action="append", default=[], metavar="DIR",
                        help="a directory of .reco specs, for imports and task lookup (repeatable)")
    parser.add_argument("--variant", default="M4", choices=["M2", "M3", "M4", "potential"],
                        help="reward variant (default M4: failure mask with stage gates)")
    parser.add_argument("--gamma", type=float, default=0.99, help="discount for --variant potential")
    parser.add_argument("--trigger", metavar="STATE.json",
                        help="a trigger state (JSON) to settle state-dependent role filters")


def run(args: argparse.Namespace) -> int:
    if not args.descriptors:
        raise UsageError("expected at least one DESCRIPTOR file (or - for stdin), found none")
    from recospec.cli.commands._common import Session

    session = Session.from_args(args)
    session.buffered = True  # verdicts printed in chunks, nothing else printed in between
    any_rejected = False
    try:
        for source, line, raw in session.iter_inputs(args.descriptors):
            outcome = session.check(raw)
            any_rejected |= not outcome.accepted
            session.report(source, line, outcome, quiet=args.quiet)
    finally:  # what was checked before an error is still printed
        session.flush()
    session.finish()
    return 1 if any_rejected else 0

