"""Source spans and diagnostics: the one shape every problem in a `.reco` file is reported in.

A diagnostic is data (code, level, message, span, hint, notes) so that the linter can print it
with rich, emit it as JSON, the language server can send it to an editor, and tests can compare
it to golden files. ``notes`` hold what one cause also did elsewhere (its follow-on problems,
folded into the diagnostic of the cause, docs/diagnostics.md "One diagnostic per cause").
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict

from recospec.safeio import printable

Level = Literal["error", "warning"]


class SourceSpan(BaseModel):
    """Where a node came from: 1-based line and column, end exclusive."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    file: str
    line: int
    column: int
    end_line: int | None = None
    end_column: int | None = None

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


class Note(BaseModel):
    """A follow-on of a diagnostic's cause, or a place that explains it: text and a span."""

    model_config = ConfigDict(frozen=True, extra="forbid", defer_build=True)

    message: str
    span: SourceSpan | None = None

    def render(self) -> str:
        return f"  note: {self.span}: {self.message}" if self.span else f"  note: {self.message}"


class Diagnostic(BaseModel):
    """One problem found in a spec. ``message`` reads "expected X, found Y" where it can."""

    model_config = ConfigDict(frozen=True, extra="forbid", defer_build=True)

    code: str
    level: Level
    message: str
    span: SourceSpan | None = None
    hint: str | None = None
    notes: tuple[Note, ...] = ()

    def render(self, source: str | None = None) -> str:
        """Plain-text form: ``file:line:col: level[code]: message``, the line, a caret, the hint."""
        where = str(self.span) if self.span else "<spec>"
        out = [f"{where}: {self.level}[{self.code}]: {self.message}"]
        snippet = source_excerpt(source, self.span)
        if snippet:
            out.append(snippet)
        if self.hint:
            out.append(f"  hint: {self.hint}")
        out.extend(note.render() for note in self.notes)
        return "\n".join(out)

    def to_json(self) -> dict:
        return self.model_dump(mode="json")


EXCERPT_CHARS = 160  # a longer source line is shown as a window around the caret


def source_excerpt(source: str | None, span: SourceSpan | None) -> str:
    """The offending line, indented, with a caret (and tildes to the span's end on that line).

    The line is someone's file: its control and invisible characters are shown as escapes
    (:func:`recospec.safeio.printable`, so an ESC in a spec cannot reach the terminal) with the
    caret moved to match, and a line longer than :data:`EXCERPT_CHARS` is cut to a window
    around the caret, marked with ``...``.
    """
    if source is None or span is None:
        return ""
    # lines as the parser counts them: only "\n" ends one (splitlines would also split at
    # U+2028, \x0c, ... and show a later line than the span's)
    lines = source.removeprefix("\ufeff").split("\n")
    if lines[-1] == "":  # the text after a final newline is no line
        lines.pop()
    if not 1 <= span.line <= len(lines):
        return ""
    text = lines[span.line - 1].removesuffix("\r").replace("\t", " ")
    start = max(0, min(span.column - 1, len(text)))
    width = 1
    if span.end_line == span.line and span.end_column and span.end_column > span.column:
        width = span.end_column - span.column
    width = max(1, min(width, len(text) - start + 1))
    lo = max(0, start - EXCERPT_CHARS // 2)
    hi = min(len(text), lo + EXCERPT_CHARS)
    lo = max(0, min(lo, hi - EXCERPT_CHARS))
    width = max(1, min(width, hi - start))
    head, marked, tail = (printable(text[lo:start]), printable(text[start:start + width]),
                          printable(text[start + width:hi]))
    shown = ("..." if lo else "") + head + marked + tail + ("..." if hi < len(text) else "")
    pad = len(head) + (3 if lo else 0)
    caret = " " * pad + "^" + "~" * (max(1, len(marked)) - 1)
    return f"  {span.line:>4} | {shown}\n       | {caret}"


def has_errors(diagnostics) -> bool:
    return any(d.level == "error" for d in diagnostics)


def sort_key(d: Diagnostic):
    s = d.span
    return (s.file if s else "", s.line if s else 0, s.column if s else 0, d.code)
