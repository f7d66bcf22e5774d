"""Open documents, and the two ways of counting a position in them.

recospec spans are 1-based lines and 1-based columns counted in characters (code points); the
Language Server Protocol counts 0-based lines and columns in UTF-16 code units (its default
encoding, the one every client supports). A character outside the Basic Multilingual Plane (an
emoji in a comment) is one column for us and two for the client. Lines end at ``\\n`` (a
``\\r`` before it belongs to the line), as the parser counts them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote, unquote, urlparse

from recospec.lang.lsp.protocol import INVALID_PARAMS, RpcError


def utf16_len(text: str) -> int:
    return len(text.encode("utf-16-le")) // 2


def utf16_to_index(line: str, units: int) -> int:
    """The index in ``line`` of the character at UTF-16 offset ``units`` (clamped to the line;
    an offset inside a surrogate pair counts as the character after it)."""
    if units <= 0:
        return 0
    count = 0
    for i, ch in enumerate(line):
        if count >= units:
            return i
        count += 2 if ord(ch) > 0xFFFF else 1
    return len(line)


@dataclass
class Document:
    uri: str
    path: Path
    text: str
    version: int = 0

    def lines(self) -> list[str]:
        return self.text.split("\n")

    def offset(self, position: dict) -> int:
        """The index in :attr:`text` of an LSP position (clamped to the document)."""
        line, character = _position(position)
        lines = self.lines()
        if line >= len(lines):
            return len(self.text)
        start = sum(len(ln) + 1 for ln in lines[:line])
        return start + utf16_to_index(lines[line], character)

    def apply(self, change: dict) -> None:
        """One ``contentChanges`` entry: a whole new text, or a range and its replacement."""
        if not isinstance(change, dict) or not isinstance(change.get("text"), str):
            raise RpcError(INVALID_PARAMS, "expected a content change with a text")
        if "range" not in change:
            self.text = change["text"]
            return
        rng = change["range"]
        if not isinstance(rng, dict):
            raise RpcError(INVALID_PARAMS, "expected a range with a start and an end")
        start, end = self.offset(rng.get("start")), self.offset(rng.get("end"))
        if end < start:
            start, end = end, start
        self.text = self.text[:start] + change["text"] + self.text[end:]

    def word_at(self, position: dict) -> tuple[str, int, int]:
        """The identifier under (or just before) the cursor: (word, start index, end index)
        within its line; ``""`` when there is none."""
        line, character = _position(position)
        lines = self.lines()
        if line >= len(lines):
            return "", 0, 0
        text = lines[line]
        i = utf16_to_index(text, character)
        start = i
        while start > 0 and _ident_char(text[start - 1]):
            start -= 1
        end = i
        while end < len(text) and _ident_char(text[end]):
            end += 1
        word = text[start:end]
        if word and word[0].isdigit():
            return "", i, i
        return word, start, end


def _ident_char(ch: str) -> bool:
    return ch == "_" or ("a" <= ch <= "z") or ("A" <= ch <= "Z") or ("0" <= ch <= "9")


def _position(position) -> tuple[int, int]:
    if not isinstance(position, dict):
        raise RpcError(INVALID_PARAMS, "expected a position with a line and a character")
    line, character = position.get("line"), position.get("character")
    if not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0
               for v in (line, character)):
        raise RpcError(INVALID_PARAMS, "expected a position of two non-negative integers")
    return line, character


def lsp_position(lines: list[str], line: int, column: int) -> dict:
    """A recospec 1-based (line, column) as an LSP position in ``lines`` (clamped)."""
    if not lines:
        return {"line": 0, "character": 0}
    i = min(max(line, 1), len(lines)) - 1
    if line > len(lines):  # past the last line: the end of the file
        return {"line": i, "character": utf16_len(lines[i])}
    text = lines[i]
    return {"line": i, "character": utf16_len(text[: max(column, 1) - 1])}


def lsp_range(lines: list[str], span) -> dict:
    """A :class:`~recospec.lang.diagnostics.SourceSpan` as an LSP range; a span without an end
    covers the identifier (or the one character) it starts at."""
    if span is None:
        return {"start": {"line": 0, "character": 0}, "end": {"line": 0, "character": 0}}
    start = lsp_position(lines, span.line, span.column)
    if span.end_line is not None and span.end_column is not None:
        end = lsp_position(lines, span.end_line, span.end_column)
    else:
        text = lines[start["line"]] if start["line"] < len(lines) else ""
        i = utf16_to_index(text, start["character"])
        j = i
        while j < len(text) and _ident_char(text[j]):
            j += 1
        end = {"line": start["line"], "character": utf16_len(text[: max(j, i + 1)])}
    return {"start": start, "end": end}


def uri_to_path(uri: str) -> Path:
    """The file a ``file:`` URI names; any other scheme (an unsaved buffer) stands for a file of
    that name in the working directory, so its imports resolve from there."""
    if not isinstance(uri, str) or not uri:
        raise RpcError(INVALID_PARAMS, "expected a document URI")
    parsed = urlparse(uri)
    if parsed.scheme != "file":
        name = Path(unquote(parsed.path or "untitled")).name or "untitled"
        return Path.cwd() / (name if name.endswith(".reco") else f"{name}.reco")
    path = unquote(parsed.path)
    if os.name == "nt" and len(path) > 2 and path[0] == "/" and path[2] == ":":
        path = path[1:]  # file:///C:/x -> C:/x
    if parsed.netloc and parsed.netloc != "localhost":
        path = f"//{parsed.netloc}{path}"
    return Path(path)


def path_to_uri(path: str | Path) -> str:
    try:
        return Path(path).resolve().as_uri()
    except (OSError, ValueError, RuntimeError):
        return "file://" + quote(str(Path(path).absolute()))
