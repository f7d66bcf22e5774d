"""``--spec`` for the simulator commands (demo, train, evaluate, detect, baseline, rank).

One option and one lookup, so every command finds a task the same way: the ``--spec`` files
first, then the shipped specs (``lang/specindex.py``). With ``--spec`` given, the command says
on stderr which file the task came from, and warns when that file shadows a shipped task of
the same name (the shipped spec is then not used at all: its failures, reward and rubric are
the user's copy's). The spec object is what reaches the Fetch env (``reco_spec``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from recospec.lang.specindex import SPEC_HELP


def add_spec_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--spec", action="append", default=[], metavar="FILE", help=SPEC_HELP)


def task_spec(task: str, specs: Sequence[str], stream=None):
    """The checked spec defining ``task``; with ``specs``, say where it came from."""
    from recospec.lang.specindex import load_task_spec

    spec = load_task_spec(task, specs)
    if specs:
        announce(task, specs, stream)
    return spec


def announce(task: str, specs: Sequence[str], stream=None) -> None:
    """``task T from FILE`` and, when FILE hides a shipped task, a warning: on stderr."""
    from recospec.cli.output import shown
    from recospec.lang.specindex import task_source

    stream = stream or sys.stderr
    source = task_source(task, specs)
    if source is None:
        return
    print(shown(f"recospec: task {task} from {source.path}"), file=stream)
    if source.shadows is not None:
        print(shown(f"recospec: warning: {source.path} defines task {task}, shadowing the "
                    f"shipped spec {source.shadows} (not used)"), file=stream)
