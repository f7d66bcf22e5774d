"""``recospec fmt FILE...``: rewrite `.reco` files in canonical form (``--check``: only report;
``--diff``: print what would change as a unified diff).

Exit codes: 0 nothing to do (or everything rewritten), 1 a file would change under ``--check``
or ``--diff``, or could not be formatted (its diagnostic is printed and the file left alone), 2 a
usage error such as a missing file. A directory stands for every ``*.reco`` file under it.
``--diff`` writes nothing: the diff goes to stdout (``--- FILE`` / ``+++ FILE``, so ``patch -p0``
applies it), the summary to stderr.

Writes are atomic: the new text goes to a temporary file in the same directory, which then
replaces the original with ``os.replace``, so an interrupted run leaves either the old file or
the new one, never a truncated mix. The file's permission bits are kept.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from recospec.cli.output import shown


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help=".reco files or directories")
    parser.add_argument(
        "--check",
        action="store_true",
        help="write nothing; list the files that would change and exit 1 if there are any",
    )
    parser.add_argument(
        "--diff",
        action="store_true",
        help="write nothing; print a unified diff of each file that would change and exit 1 "
        "if there are any",
    )


def run(args: argparse.Namespace) -> int:
    from recospec.errors import RecoError
    from recospec.lang.fmt import format_text
    from recospec.lang.parser import read_source

    paths, status = _expand(args.files)
    changed = failed = 0
    for path in paths:
        try:
            source = read_source(path)
            formatted = format_text(source, str(path))
        except RecoError as exc:
            print(shown(_render(exc)), file=sys.stderr)
            failed += 1
            continue
        if formatted == source:
            continue
        changed += 1
        if args.diff:
            sys.stdout.writelines(shown(ln) for ln in unified_diff(source, formatted, str(path)))
            continue
        if args.check:
            print(shown(f"would reformat {path}"))
            continue
        try:
            write_atomic(path, formatted)
        except OSError as exc:
            print(shown(f"{path}: error[io-error]: expected a writable file, found {exc}"),
                  file=sys.stderr)
            failed += 1
            changed -= 1
            continue
        print(shown(f"reformatted {path}"))
    dry = args.check or args.diff
    verb = "would be reformatted" if dry else "reformatted"
    print(
        f"{changed} file(s) {verb}, {len(paths) - changed - failed} unchanged, "
        f"{failed} failed",
        file=sys.stderr,
    )
    if status:
        return status
    return 1 if failed or (dry and changed) else 0


def unified_diff(before: str, after: str, name: str) -> list[str]:
    """The lines of a unified diff from ``before`` to ``after``, both headers naming ``name``;
    a last line without a newline is marked as ``diff`` marks it."""
    import difflib

    lines = list(difflib.unified_diff(
        before.splitlines(keepends=True), after.splitlines(keepends=True), name, name))
    return [ln if ln.endswith("\n") else ln + "\n\\ No newline at end of file\n" for ln in lines]


def _expand(names: list[str]) -> tuple[list[Path], int]:
    """Files named, directories searched for ``*.reco``; a missing path is a usage error (2)."""
    paths: list[Path] = []
    status = 0
    for name in names:
        path = Path(name)
        if path.is_dir():
            paths.extend(sorted(p for p in path.rglob("*.reco") if p.is_file()))
        elif path.is_file():
            paths.append(path)
        else:
            print(shown(f"recospec fmt: error: expected a file or directory, found no '{name}'"),
                  file=sys.stderr)
            status = 2
    return paths, status


def _render(exc) -> str:
    diagnostic = getattr(exc, "diagnostic", None)
    if diagnostic is not None:
        return diagnostic.render(getattr(exc, "source", None))
    return str(exc)


def write_atomic(path: Path, text: str) -> None:
    """Replace ``path``'s contents with ``text`` (UTF-8) via a temporary file and os.replace.

    A symbolic link is followed, so the link survives and its target is rewritten.
    """
    target = Path(os.path.realpath(path))
    mode = target.stat().st_mode & 0o7777
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(text.encode("utf-8"))
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
