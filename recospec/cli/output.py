"""Everything the command line prints goes through here, escaped (issue 14, class 12).

A spec line, a VLM reply, a library entry's name or a path is text someone else may have
written. Printed raw, an ESC sequence in it can recolour, move the cursor or retitle the
terminal, a ``\\r`` can overwrite the line before it (hiding a warning), and, printed through
rich, ``[bold]`` or ``[/]`` is read as markup (a stray closing tag even raises). So:

- :func:`shown` is the one escaping function for plain ``print``: every control character and
  invisible format character becomes a visible ``\\x1b`` / ``\\u202e`` escape
  (:func:`recospec.safeio.printable`); tabs and newlines stay;
- :func:`markup` is :func:`shown` and then rich's markup escape, for text placed inside a rich
  markup string (or a table cell, which rich also parses as markup);
- :func:`console` is the one way a command gets a rich console: no highlighting (a number in a
  label must not change colour) and no ``:emoji:`` codes (``:smile:`` in a label stays text).

Our own styling (``[bold red]rejected[/]``) is written around escaped text, never inside it.
tests/security/test_terminal_escapes.py checks every command that shows outside text.
"""

from __future__ import annotations

import sys
from typing import Any

from recospec.safeio import printable


def shown(value: Any) -> str:
    """``value`` as text safe for a terminal (see the module docstring)."""
    return printable(value)


def markup(value: Any) -> str:
    """``value`` as text safe inside a rich markup string."""
    from rich.markup import escape

    return escape(printable(value))


def console(*, stderr: bool = False, soft_wrap: bool = True):
    """The rich console commands print with (no highlighting, no emoji codes)."""
    from rich.console import Console

    return Console(highlight=False, emoji=False, soft_wrap=soft_wrap, stderr=stderr)


def echo(text: Any = "", *, err: bool = False, end: str = "\n", flush: bool = False) -> None:
    """``print(shown(text))`` to stdout, or stderr with ``err``."""
    print(printable(text), end=end, file=sys.stderr if err else sys.stdout, flush=flush)


def print_lines(console, lines: list) -> None:
    """Print report lines already escaped by :func:`shown`; a ``(style, word, rest)`` tuple is a
    verdict line whose first word is styled. Through rich on a terminal; elsewhere (a file, a
    pipe) written as the plain text rich would have printed there, since rendering markup was
    most of a large ``check``'s time for output nobody sees styled (issue 14, class 11)."""
    if console.is_terminal:
        from rich.markup import escape

        console.print("\n".join(f"[{ln[0]}]{ln[1]}[/] {escape(ln[2])}" if isinstance(ln, tuple)
                                else escape(ln) for ln in lines))
    else:
        console.file.write("".join((f"{ln[1]} {ln[2]}" if isinstance(ln, tuple) else ln) + "\n"
                                   for ln in lines))
