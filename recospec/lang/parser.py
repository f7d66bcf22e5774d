"""The Lark front end: one cached LALR parser, and Lark's errors turned into ours.

Callers get a syntax tree or a :class:`RecoSyntaxError` whose message says, in words, what was
expected and what was found at ``file:line:col`` - never a Lark traceback.
"""

from __future__ import annotations

import functools
import re

import lark
from lark import Lark, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from recospec.errors import RecoSyntaxError
from recospec.lang.diagnostics import Diagnostic, Note, SourceSpan
from recospec.lang.nesting import syntax_too_deep
from recospec.lang.shipped import grammar_path
from recospec.lang.sources import MAX_SOURCE_BYTES, read_source  # noqa: F401  (re-exported)

# How each terminal reads in a message; anonymous punctuation falls back to its literal.
_TERMINAL_WORDS = {
    "NAME": "a name",
    "STRING": "a string",
    "NUMBER": "a number",
    "INT": "an integer",
    "COMP_OP": "a comparison",
    "PLUS": "'+'",
    "MINUS": "'-'",
    "STAR": "'*'",
    "SLASH": "'/'",
    "_OR": "'or'",
    "_AND": "'and'",
    "_NOT": "'not'",
    "$END": "the end of the file",
}




GRAMMAR_MAX_BYTES = 1024 * 1024


@functools.lru_cache(maxsize=1)
def get_parser() -> Lark:
    """The LALR parser, from recospec's cache of its tables when they were built before.

    Lark's own ``cache=`` option writes and reads a pickle by path; recospec never uses it.
    The tables are cached instead as plain JSON data in the spec cache (private, re-verified,
    recospec/lang/cache.py) and handed to Lark's loader as a dict: building them costs about
    200 ms, loading them about 30 ms (docs/security.md).
    """
    from recospec import safeio
    from recospec.lang import cache

    text = safeio.read_text(grammar_path(), limit=GRAMMAR_MAX_BYTES, what="grammar")
    cache_key = cache.key("parser", lark.__version__, text)
    hit = cache.get(cache_key, "parser")
    if isinstance(hit, dict) and set(hit) == {"data", "memo"}:
        try:
            return Lark._load_from_dict(hit["data"], hit["memo"], propagate_positions=True)
        except Exception:  # noqa: BLE001, S110 - tables Lark cannot load: build them afresh
            pass
    parser = Lark(text, parser="lalr", lexer="contextual", propagate_positions=True,
                  maybe_placeholders=False)
    try:
        from lark.lark import Rule, TerminalDef

        data, memo = parser.memo_serialize([TerminalDef, Rule])
        cache.put(cache_key, "parser", {"data": data, "memo": memo})
    except Exception:  # noqa: BLE001, S110 - a Lark without this API: the parser is simply not cached
        pass
    return parser


def parse_text(text: str, filename: str = "<string>") -> Tree:
    """Parse `.reco` source into a Lark tree, or raise :class:`RecoSyntaxError`."""
    if not isinstance(text, str):
        raise TypeError(f"expected str source, found {type(text).__name__}")
    # a leading byte-order mark is no character of the spec (as for files and descriptors);
    # spans count from after it, and source_excerpt drops it the same way
    text = text.removeprefix("\ufeff")
    if len(text.encode("utf-8", errors="replace")) > MAX_SOURCE_BYTES:
        span = SourceSpan(file=filename, line=1, column=1)
        raise RecoSyntaxError(
            Diagnostic(
                code="syntax-too-large",
                level="error",
                message=f"expected a spec of at most {MAX_SOURCE_BYTES} bytes, found a larger one",
                span=span,
                hint="split the spec into files joined with import",
            ),
            None,
        )
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise RecoSyntaxError(
            Diagnostic(
                code="syntax-bad-character",
                level="error",
                message="expected text, found a NUL byte",
                span=SourceSpan(file=filename, line=line, column=1),
                hint="is this a binary file?",
            ),
            text,
        )
    try:
        return get_parser().parse(text)
    except UnexpectedInput as exc:
        raise RecoSyntaxError(_diagnostic_for(exc, text, filename), text) from None
    except RecursionError:
        raise RecoSyntaxError(syntax_too_deep(filename), text) from None


def _describe_terminal(name: str) -> str:
    if name in _TERMINAL_WORDS:
        return _TERMINAL_WORDS[name]
    try:
        term = get_parser().get_terminal(name)
    except KeyError:
        return name.lower()
    pattern = term.pattern
    if pattern.type == "str":
        return f"'{pattern.value}'"
    return name.lower()


def _expected_words(names) -> str:
    words = sorted({_describe_terminal(n) for n in names})
    if not words:
        return "something else"
    if len(words) > 8:
        return ", ".join(words[:8]) + f", or one of {len(words) - 8} more"
    if len(words) == 1:
        return words[0]
    return ", ".join(words[:-1]) + " or " + words[-1]


def _found_words(exc: UnexpectedInput, text: str) -> str:
    if isinstance(exc, UnexpectedToken):
        tok = exc.token
        if tok.type == "$END":
            return "the end of the file"
        described = _describe_terminal(tok.type)
        if tok.type not in _TERMINAL_WORDS or described == repr(str(tok)):
            return repr(str(tok))  # 'not', not "'not' 'not'": the word already says it
        return f"{described} {str(tok)!r}"
    if isinstance(exc, UnexpectedCharacters):
        ch = text[exc.pos_in_stream] if exc.pos_in_stream < len(text) else ""
        return f"the character {ch!r}"
    return "the end of the file"


def _diagnostic_for(exc: UnexpectedInput, text: str, filename: str) -> Diagnostic:
    line = getattr(exc, "line", None) or 1
    column = getattr(exc, "column", None) or 1
    if isinstance(exc, UnexpectedEOF) or (
        isinstance(exc, UnexpectedToken) and exc.token.type == "$END"
    ):
        line = text.count("\n") + 1
        column = len(text.rsplit("\n", 1)[-1]) + 1
        expected = _expected_words(exc.expected)
        code = "syntax-unexpected-eof"
        hint, notes = _eof_hint(text, filename)
    elif isinstance(exc, UnexpectedToken):
        expected = _expected_words(exc.accepts or exc.expected)
        code = "syntax-unexpected-token"
        hint = _token_hint(exc) or _generic_token_hint(exc, expected)
    else:  # UnexpectedCharacters
        expected = _expected_words(exc.allowed or ())
        code = "syntax-unexpected-character"
        hint = "strings use double quotes; comments start with '#'"
    if isinstance(line, int) and line < 1:
        line = 1
    end_column = column + 1
    if isinstance(exc, UnexpectedToken) and exc.token.type != "$END":
        end_column = column + max(1, len(str(exc.token)))
    return Diagnostic(
        code=code,
        level="error",
        message=f"expected {expected}, found {_found_words(exc, text)}",
        span=SourceSpan(file=filename, line=line, column=column, end_line=line, end_column=end_column),
        hint=hint,
        notes=notes if code == "syntax-unexpected-eof" else (),
    )


_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


@functools.lru_cache(maxsize=1)
def keywords() -> frozenset[str]:
    """Every word the grammar spells out as a terminal (``task``, ``bind``, ``and``, ...).

    Read from the grammar itself, so a keyword added to reco.lark is a keyword everywhere.
    """
    return frozenset(
        t.pattern.value for t in get_parser().terminals
        if t.pattern.type == "str" and _IDENTIFIER.match(t.pattern.value)
    )


@functools.lru_cache(maxsize=1)
def expression_words() -> frozenset[str]:
    """The keywords an expression reads as operators, literals or quantifiers (``and``,
    ``true``, ``sum``, ...): the words reachable from the grammar's ``expr`` rule."""
    parser = get_parser()
    rules: dict[str, list] = {}
    for rule in parser.rules:
        rules.setdefault(rule.origin.name, []).append(rule)
    terminals = {t.name: t for t in parser.terminals}
    seen: set[str] = set()
    stack, found = ["expr"], set()
    while stack:
        name = stack.pop()
        if name in seen:
            continue
        seen.add(name)
        for rule in rules.get(name, ()):
            for symbol in rule.expansion:
                if not symbol.is_term:
                    stack.append(symbol.name)
                elif symbol.name in terminals:
                    found.add(terminals[symbol.name])
    return frozenset(t.pattern.value for t in found
                     if t.pattern.type == "str" and _IDENTIFIER.match(t.pattern.value))


def _token_hint(exc: UnexpectedToken) -> str | None:
    value = str(exc.token)
    if exc.token.type == "COMP_OP":
        return "comparisons do not chain: write `a < b and b < c`, or parenthesize"
    if value in keywords() and "NAME" in (exc.accepts or exc.expected):
        return f"'{value}' is a reserved word of the language; choose another name"
    if exc.token.type == "STRING" and "STRING" not in (exc.accepts or exc.expected):
        return ("a string is not a value: strings appear only after instruction, aliases, "
                "description and import, and as a function's docstring")
    if exc.token.type == "_NOT":
        return ("'not' negates the condition after it and cannot join two conditions: write "
                "`a and not b`; to negate a comparison, parenthesize it, `not (x > 1)`, or use "
                "the opposite operator, `x <= 1`")
    return None


def _generic_token_hint(exc: UnexpectedToken, expected: str) -> str:
    if len(set(exc.accepts or exc.expected)) <= 3:
        return f"write {expected} before {str(exc.token)!r}"
    return ("only the words listed are allowed here; docs/language.md shows the form of each "
            "declaration")


_OPENERS = {"{": "}", "(": ")", "[": "]"}
_CLOSERS = {v: k for k, v in _OPENERS.items()}
_TOP_LEVEL = re.compile(r"(import|kind|component|gate|def|task)\b")


def _eof_hint(text: str, filename: str) -> tuple[str, tuple[Note, ...]]:
    """Where the file's unclosed brackets opened (innermost first), or which declaration is
    unfinished when every bracket is closed."""
    stack = unclosed_brackets(text)
    lines = text.splitlines()
    if stack:
        def head(ln: int, col: int) -> str:
            words = lines[ln - 1][:col].strip()
            return words if len(words) <= 40 else "..." + words[-37:]

        notes = tuple(
            Note(message=f"`{head(ln, col)}` opens here and is never closed",
                 span=SourceSpan(file=filename, line=ln, column=col, end_line=ln,
                                 end_column=col + 1))
            for _, ln, col in reversed(stack)
        )
        ch, ln, col = stack[-1]
        hint = (f"the '{ch}' of `{head(ln, col)}` on line {ln} is never closed: add "
                f"'{_OPENERS[ch]}'")
        return hint, notes
    starts = [i + 1 for i, ln in enumerate(lines) if _TOP_LEVEL.match(ln)]
    if starts:
        hint = (f"every bracket is closed: the declaration that starts on line {starts[-1]} "
                "is unfinished")
        return hint, ()
    return "the file ends inside a declaration: finish it", ()


def unclosed_brackets(text: str) -> list[tuple[str, int, int]]:
    """The brackets still open at the end of ``text``: (bracket, line, column), outermost first.

    Strings and comments are skipped; a closer that matches no opener is ignored (the parser
    reports it first)."""
    stack: list[tuple[str, int, int]] = []
    line, col, i, n = 1, 1, 0, len(text)
    while i < n:
        ch = text[i]
        if ch == "#":
            while i < n and text[i] != "\n":
                i += 1
            continue
        if ch == '"':
            i += 1
            col += 1
            while i < n and text[i] not in '"\n':
                step = 2 if text[i] == "\\" else 1
                i += step
                col += step
            if i < n and text[i] == '"':
                i += 1
                col += 1
            continue
        if ch in _OPENERS:
            stack.append((ch, line, col))
        elif ch in _CLOSERS and stack and stack[-1][0] == _CLOSERS[ch]:
            stack.pop()
        if ch == "\n":
            line, col = line + 1, 1
        else:
            col += 1
        i += 1
    return stack


