"""Comments for the formatter: found in the source, then re-attached to output lines.

The IR has no comments, so ``fmt`` re-reads them from the source text and places each one by
position against the output lines, each of which knows the source line and column it stands
for (its *origin*) and the item (declaration, task item, failure item ...) it belongs to:

- a comment alone on its line goes before the first output line, within the innermost item
  that encloses it, whose origin comes after it; if that item has no such line (an expression
  that was joined onto one line), before the item itself; outside every item and after the
  last line, at the end of the file;
- a comment after code goes at the end of the output line with the latest origin before it
  (the first such line where several share it): ``a: number = 1  # why`` stays on the
  attribute's line even when its kind's header was on the same source line. Two such comments
  that end up on one output line are joined with two spaces.

So a comment is never dropped: at worst it moves to just before the item it was inside.
"""

from __future__ import annotations

import re
import sys
from bisect import bisect_left, bisect_right
from dataclasses import dataclass, field

# A STRING (so that '#' inside one is not a comment) or a COMMENT, as the grammar defines them.
_TOKEN = re.compile(r'"(?:[^"\\\n]|\\.)*"|#[^\n]*')
_SPLIT = re.compile(r"  (?=#)")


@dataclass(frozen=True)
class Comment:
    line: int
    column: int
    text: str
    alone: bool  # nothing but whitespace before it on its line


@dataclass
class Item:
    start: int
    end: int
    first_line: int  # index of the item's first output line
    children: list[Item] = field(default_factory=list)
    starts: list[int] = field(default_factory=list)


def scan(source: str) -> list[Comment]:
    """Every ``#`` comment of a source that parsed, trailing whitespace removed."""
    comments = []
    line, line_start, pos = 1, 0, 0
    for match in _TOKEN.finditer(source):
        if not match.group().startswith("#"):
            continue
        newlines = source.count("\n", pos, match.start())
        if newlines:
            line += newlines
            line_start = source.rfind("\n", 0, match.start()) + 1
        pos = match.start()
        alone = not source[line_start : match.start()].strip()
        column = match.start() - line_start + 1
        comments.append(Comment(line, column, match.group().rstrip(), alone))
    return comments


def pieces(texts) -> list[str]:
    """Comment texts split where :func:`place` joins two: for checking that none was lost."""
    return sorted(p for t in texts for p in _SPLIT.split(t))


@dataclass
class Placement:
    leading: dict[int, list[Comment]] = field(default_factory=dict)
    trailing: dict[int, list[Comment]] = field(default_factory=dict)
    tail: list[Comment] = field(default_factory=list)


Origin = tuple[int, int]  # (line, column) in the source


def place(comments: list[Comment], origins: list[Origin | None], root: Item) -> Placement:
    """Decide, for each comment, the output line it goes before or after (see module doc)."""
    order = sorted((o, i) for i, o in enumerate(origins) if o is not None)
    _sort_children(root)
    out = Placement()
    for c in comments:
        if not c.alone:
            pos = bisect_right(order, ((c.line, c.column), len(origins))) - 1
            if pos >= 0:
                first = bisect_left(order, (order[pos][0], -1))
                out.trailing.setdefault(order[first][1], []).append(c)
                continue
        item = _innermost(root, c.line)
        pos = bisect_right(order, ((c.line, sys.maxsize), len(origins)))
        if pos < len(order) and order[pos][0][0] <= item.end:
            out.leading.setdefault(order[pos][1], []).append(c)
        elif item is not root:
            out.leading.setdefault(item.first_line, []).append(c)
        else:
            out.tail.append(c)
    return out


def _sort_children(item: Item) -> None:
    stack = [item]
    while stack:
        node = stack.pop()
        node.children.sort(key=lambda c: (c.start, c.end))
        node.starts = [c.start for c in node.children]
        stack.extend(node.children)


def _innermost(root: Item, line: int) -> Item:
    node = root
    while True:
        k = bisect_left(node.starts, line) - 1  # the last child starting before the line
        if k < 0 or node.children[k].end < line:
            return node
        node = node.children[k]
