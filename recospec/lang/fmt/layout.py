"""Layout: the lines a formatted file is made of, where comments and blank lines go, and
how long statements and lists wrap. printer.py says what each declaration prints as."""

from __future__ import annotations

import sys
from bisect import bisect_right
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

from recospec.lang import ir
from recospec.lang.fmt import comments as fmt_comments
from recospec.lang.fmt.expr import chain_atoms

WIDTH = 100
STEP = 2

Origin = tuple[int, int]  # (line, column) of the source a line stands for
Atom = tuple[str, "Origin | None"]

@dataclass
class Line:
    indent: int
    text: str
    origin: Origin | None  # where in the source this output line comes from
    blank: bool = False  # the style wants a blank line before it
    starts: bool = False  # first line of an item: a blank line before it in the source is kept
    opens: bool = False
    closes: bool = False


# A block's body: (group, node whose span makes it an item, emitter(indent, blank)).
Entry = tuple[object, "ir.Node | None", Callable[[int, bool], None]]


def prefixed(prefix: str, atoms: list[Atom]) -> list[Atom]:
    return [(prefix + atoms[0][0], atoms[0][1]), *atoms[1:]]


class Layout:
    """The output lines of one file, and the comment items they stand in."""

    def __init__(self, source: str | None):
        self.src = source.split("\n") if source is not None else None
        self.comments = fmt_comments.scan(source) if source else []
        self.comment_lines = [c.line for c in self.comments]  # scan() yields them in order
        self.lines: list[Line] = []
        self.root = fmt_comments.Item(0, sys.maxsize, 0)
        self.stack = [self.root]

    # ---- plumbing ----------------------------------------------------------------------

    def origin(self, node: ir.Node | None) -> Origin | None:
        return (node.span.line, node.span.column) if node is not None and node.span else None

    def end_origin(self, node: ir.Node) -> Origin | None:
        """Where the node's closing ``}`` is (its span's end is exclusive)."""
        span = node.span
        if span is None or span.end_line is None:
            return None
        return span.end_line, (span.end_column or 2) - 1

    def atoms(self, expr: ir.Expr) -> list[Atom]:
        return [(text, self.origin(node)) for text, node in chain_atoms(expr)]

    @contextmanager
    def item(self, node: ir.Node | None):
        span = node.span if node is not None else None
        if span is None:
            yield
            return
        entry = fmt_comments.Item(span.line, span.end_line or span.line, len(self.lines))
        self.stack[-1].children.append(entry)
        self.stack.append(entry)
        try:
            yield
        finally:
            self.stack.pop()

    def emit(self, indent: int, text: str, origin: Origin | None, **flags) -> None:
        self.lines.append(Line(indent, text, origin, **flags))

    def inner_comment(self, node: ir.Node, inner: Sequence[Origin | None] = ()) -> bool:
        """Would a comment within ``node``, after its first line, sit on one of its inner lines
        (origins ``inner``, or its closing ``}``) if ``node`` were laid out as a block?

        Then it is laid out as one. Asking where comments *would go*, rather than whether there
        are any, makes the choice the same when the output is formatted again.
        """
        span = node.span
        inner = [o for o in (*inner, self.end_origin(node)) if o is not None]
        if span is None or not inner:
            return False
        k = bisect_right(self.comment_lines, span.line)
        while k < len(self.comments) and self.comments[k].line <= (span.end_line or span.line):
            c = self.comments[k]
            if any(o[0] > c.line if c.alone else o <= (c.line, c.column) for o in inner):
                return True
            k += 1
        return False

    def keyword_line(self, node: ir.Node, keyword: str) -> Origin | None:
        """The source line, within ``node``, that starts with ``keyword`` (for span-less fields)."""
        span = node.span
        if self.src is None or span is None:
            return None
        for ln in range(span.line, min(span.end_line or span.line, len(self.src)) + 1):
            text = self.src[ln - 1].lstrip()
            after = text[len(keyword) : len(keyword) + 1]
            if text.startswith(keyword) and not (after.isalnum() or after == "_"):
                return ln, len(self.src[ln - 1]) - len(text) + 1
        return None

    def blank_before(self, line: int | None) -> bool:
        src = self.src
        return src is not None and line is not None and 2 <= line <= len(src) + 1 and (
            not src[line - 2].strip()
        )

    # ---- layout ------------------------------------------------------------------------

    def stmt(self, indent, chunks, origin, *, blank=False, starts=True) -> None:
        """A statement of chunks of atoms, laid out as the module doc says.

        The author's own line breaks between atoms are kept (so a comment between two lines
        stays there); each run of atoms between them is one line if it fits, else broken
        before each chunk, and before each atom of a chunk that is still too long.
        """
        runs: list[list[list[Atom]]] = [[]]
        last = None
        for chunk in (c for c in chunks if c):
            runs[-1].append([])
            for atom in chunk:
                if last is not None and atom[1] is not None and atom[1][0] > last:
                    runs.append([[]])
                runs[-1][-1].append(atom)
                last = atom[1][0] if atom[1] is not None else last
        rows: list[Atom] = []
        for run in runs:
            run = [c for c in run if c]
            atoms = [a for c in run for a in c]
            whole = " ".join(t for t, _ in atoms)
            if len(atoms) == 1 or indent + (STEP if rows else 0) + len(whole) <= WIDTH:
                rows.append((whole, atoms[0][1]))
                continue
            for chunk in run:
                joined = " ".join(t for t, _ in chunk)
                fits = indent + (STEP if rows else 0) + len(joined) <= WIDTH
                rows.extend([(joined, chunk[0][1])] if fits else chunk)
        self.emit(indent, rows[0][0], origin, blank=blank, starts=starts)
        for text, o in rows[1:]:
            self.emit(indent + STEP, text, o)

    def listing(self, indent, blank, head, items: list[Atom], origin) -> None:
        """``head a, b, c``, wrapped after a comma where it would pass the width."""
        if not items:
            raise ValueError(f"'{head}' needs at least one entry")
        rows: list[Atom] = []
        cur, cur_origin = f"{head} {items[0][0]}", origin
        for k, (text, o) in enumerate(items[1:], start=2):
            comma = 1 if k < len(items) else 0  # a row that is not the last ends with ','
            width = indent + (STEP if rows else 0) + len(cur) + 2 + len(text) + comma
            if width <= WIDTH:
                cur += ", " + text
            else:
                rows.append((cur + ",", cur_origin))
                cur, cur_origin = text, o
        rows.append((cur, cur_origin))
        self.emit(indent, rows[0][0], rows[0][1], blank=blank, starts=True)
        for text, o in rows[1:]:
            self.emit(indent + STEP, text, o)

    def block(self, indent, head, node, body: list[Entry], *, blank, empty="") -> None:
        """``head {`` + body + ``}``; an empty body is ``head`` + ``empty`` on one line."""
        if not body and not self.inner_comment(node):
            self.emit(indent, head + empty, self.origin(node), blank=blank, starts=True)
            return
        self.emit(indent, head + " {", self.origin(node), blank=blank, starts=True, opens=True)
        previous = None
        for k, (group, owner, emitter) in enumerate(body):
            with self.item(owner):
                emitter(indent + STEP, k > 0 and group != previous)
            previous = group
        self.emit(indent, "}", self.end_origin(node), closes=True)

    def small_block(self, indent, head, node, entries, *, blank) -> None:
        """An entity or stage: its one entry inline when it fits, else a block.

        ``entries`` are (inline text, node, emitter, origin) for each entry.
        """
        inline = f"{head} {{ {entries[0][0]} }}" if len(entries) == 1 else ""
        inner = [origin for *_, origin in entries]
        if inline and indent + len(inline) <= WIDTH and not self.inner_comment(node, inner):
            self.emit(indent, inline, self.origin(node), blank=blank, starts=True)
            return
        body = [(0, owner, emitter) for _, owner, emitter, _ in entries]
        self.block(indent, head, node, body, blank=blank)

    # ---- declarations ------------------------------------------------------------------

    # ---- output ------------------------------------------------------------------------

    def render(self) -> str:
        origins = [line.origin for line in self.lines]
        placed = fmt_comments.place(self.comments, origins, self.root)
        out: list[str] = []
        after_open = True  # no blank line at the top of the file or of a block

        def gap() -> None:
            if out and not after_open and out[-1]:
                out.append("")

        for k, line in enumerate(self.lines):
            lead = placed.leading.get(k, [])
            pad = " " * (line.indent + (STEP if line.closes else 0))
            for n, c in enumerate(lead):
                if self.blank_before(c.line) or (n == 0 and line.blank):
                    gap()
                out.append(pad + c.text)
                after_open = False
            keep = line.starts and line.origin is not None and self.blank_before(line.origin[0])
            if not line.closes and ((line.blank and not lead) or keep):
                gap()
            text = line.text
            if k in placed.trailing:
                text += "  " + "  ".join(c.text for c in placed.trailing[k])
            out.append(" " * line.indent + text)
            after_open = line.opens
        for c in placed.tail:
            if self.blank_before(c.line):
                gap()
            out.append(c.text)
            after_open = False
        return "\n".join(out) + "\n" if out else ""
