"""``recospec lint FILE...``: load each spec, run every check, print every diagnostic.

Each FILE (a directory stands for the ``.reco`` files under it) is loaded with its imports, so
a problem in an imported file is reported too, once. Text output goes through rich: location,
level, code and message, the source line with a caret, and the hint, then a summary line.
``--json`` prints data instead: a JSON array with one object per file, ``{"file", "errors",
"warnings", "diagnostics": [...]}``, each diagnostic ``{"code", "level", "message", "span",
"hint", "notes"}`` (docs/diagnostics.md). ``-q`` prints only the errors, one line each, and the
summary. Exit status: 0 without errors (warnings allowed, unless ``--strict``), 1 with errors,
2 for usage errors (no FILE, a path that does not exist, ``-q`` with ``--json``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from recospec.errors import UsageError


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="*", metavar="FILE", help=".reco files or directories")
    parser.add_argument("--json", action="store_true", help="print diagnostics as JSON data")
    parser.add_argument(
        "-I",
        "--search-path",
        action="append",
        default=[],
        metavar="DIR",
        help="a directory imports are also looked up in (repeatable)",
    )
    parser.add_argument("--strict", action="store_true", help="exit 1 on warnings too")
    parser.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="print only the errors, one line each, and the summary (warnings are still "
        "counted, and still fail --strict)",
    )


def expand_paths(names: list[str]) -> tuple[list[Path], str | None]:
    """The files to lint, in order and without repeats, or the usage error that stops it."""
    if not names:
        return [], "expected at least one FILE, found none"
    files: list[Path] = []
    for name in names:
        path = Path(name)
        if path.is_dir():
            found = sorted(path.rglob("*.reco"))
            if not found:
                return [], f"expected .reco files in directory '{name}', found none"
            files.extend(found)
        elif path.exists():
            files.append(path)
        else:
            return [], f"expected an existing file or directory, found no '{name}'"
    return list(dict.fromkeys(files)), None


def run(args: argparse.Namespace) -> int:
    files, problem = expand_paths(args.files)
    if problem:
        raise UsageError(problem)
    if args.quiet and args.json:
        raise UsageError("expected --json or -q, found both (--json always prints everything)")
    from recospec.lang.loader import load

    results = [(path, load(path, args.search_path)) for path in files]
    if args.json:
        print(json.dumps([_file_json(path, r) for path, r in results], indent=2))
    else:
        _print_text(results, quiet=args.quiet)
    levels = {d.level for _, r in results for d in r.diagnostics}
    if "error" in levels or (args.strict and "warning" in levels):
        return 1
    return 0


def _file_json(path: Path, result) -> dict:
    diags = result.diagnostics
    return {
        "file": str(path),
        "errors": sum(d.level == "error" for d in diags),
        "warnings": sum(d.level == "warning" for d in diags),
        "diagnostics": [d.to_json() for d in diags],
    }


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def _print_text(results, *, quiet: bool = False) -> None:
    from rich.text import Text

    from recospec.cli.output import console as make_console
    from recospec.cli.output import shown as esc
    from recospec.lang.diagnostics import sort_key, source_excerpt

    console = make_console()
    seen: set[tuple] = set()
    shown = []
    for _, result in results:
        for d in result.diagnostics:
            key = (d.code, d.message, str(d.span))
            if key not in seen:
                seen.add(key)
                shown.append((d, result.sources))
    shown.sort(key=lambda item: sort_key(item[0]))
    for d, sources in shown:
        if quiet and d.level != "error":
            continue
        style = "bold red" if d.level == "error" else "bold yellow"
        head = Text()
        head.append(esc(d.span) if d.span else "<spec>", style="bold")
        head.append(": ")
        head.append(d.level, style=style)
        head.append(f"[{d.code}]", style=style)
        head.append(f": {esc(d.message)}")
        console.print(head)
        if quiet:
            continue
        excerpt = source_excerpt(sources.get(d.span.file) if d.span else None, d.span)
        if excerpt:
            console.print(Text(excerpt))  # source_excerpt escapes the line itself
        if d.hint:
            console.print(Text(f"  hint: {esc(d.hint)}", style="cyan"))
        for note in d.notes:
            console.print(Text(esc(note.render()), style="dim"))
        console.print()
    errors = sum(d.level == "error" for d, _ in shown)
    warnings = len(shown) - errors
    summary = (
        f"{_plural(len(results), 'file')} checked: {_plural(errors, 'error')}, "
        f"{_plural(warnings, 'warning')}"
    )
    console.print(Text(summary, style="bold red" if errors else "bold green"))
