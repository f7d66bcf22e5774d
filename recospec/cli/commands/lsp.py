"""``recospec lsp``: the `.reco` language server, over stdin and stdout (docs/editors.md).

An editor starts it and talks JSON-RPC 2.0 with ``Content-Length`` framing (the Language
Server Protocol): diagnostics as you type, hover, go to definition (across imports) and
completion. ``--stdio`` is accepted (and is the only transport), as language clients pass it.
Exit status: 0 after ``shutdown`` then ``exit``, 1 when the input ends or ``exit`` comes first.
"""

from __future__ import annotations

import argparse
import sys


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--stdio", action="store_true",
                        help="talk over stdin/stdout (the default and only transport)")
    parser.add_argument(
        "-I",
        "--search-path",
        action="append",
        default=[],
        metavar="DIR",
        help="a directory imports are also looked up in (repeatable)",
    )


def run(args: argparse.Namespace) -> int:
    from recospec.lang.lsp.server import serve

    return serve(sys.stdin.buffer, sys.stdout.buffer, args.search_path)
