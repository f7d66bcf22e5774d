"""The editor files under editors/: a TextMate grammar whose words are the grammar's own, and a
VS Code extension that starts ``recospec lsp``.

The keyword lists of ``editors/reco.tmLanguage.json`` must be exactly the keywords of
grammar/reco.lark (``recospec.lang.parser.keywords()``) and its builtins the builtin table, so
a keyword added to the language cannot go uncoloured. A small TextMate-style scanner applies the
grammar's patterns to the shipped specs to check that every keyword the parser's lexer finds
is scoped as one, and that strings and comments swallow what is inside them.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from lark import Token

from recospec.cli import build_parser
from recospec.lang.builtins import BUILTINS
from recospec.lang.parser import get_parser, keywords, parse_text

ROOT = Path(__file__).resolve().parent.parent
GRAMMAR_FILE = ROOT / "editors" / "reco.tmLanguage.json"
VSCODE = ROOT / "editors" / "vscode"
GRAMMAR = json.loads(GRAMMAR_FILE.read_text(encoding="utf-8"))
KEYWORD_SCOPES = ("keyword.", "storage.type", "constant.language", "support.type")


def _words(pattern: str) -> set[str]:
    m = re.fullmatch(r"\\b\(\?:([A-Za-z_|]+)\)\\b(?:\(\?=.*\))?", pattern)
    assert m, pattern
    return set(m.group(1).split("|"))


def test_the_grammar_is_json_with_a_scope_and_resolvable_includes():
    assert GRAMMAR["scopeName"] == "source.reco" and GRAMMAR["fileTypes"] == ["reco"]
    for p in GRAMMAR["patterns"]:
        assert p["include"][1:] in GRAMMAR["repository"]
    for rule in _rules():
        for key in ("match", "begin", "end"):
            if key in rule:
                re.compile(rule[key])  # the patterns are in the subset Python and Oniguruma share


def _rules():
    for rule in GRAMMAR["repository"].values():
        yield rule
        yield from rule.get("patterns", ())


def test_the_keyword_lists_are_the_grammars_keywords():
    groups = {k: v for k, v in GRAMMAR["repository"].items() if k.startswith("keywords-")}
    listed = [w for rule in groups.values() for w in _words(rule["match"])]
    assert len(listed) == len(set(listed)), "a keyword is in two groups"
    assert set(listed) == set(keywords())
    assert all(rule["name"].startswith(KEYWORD_SCOPES) for rule in groups.values())


def test_the_builtins_are_the_builtin_table():
    assert _words(GRAMMAR["repository"]["builtins"]["match"]) == set(BUILTINS)


def test_the_vscode_copy_of_the_grammar_is_the_same_file():
    copy = VSCODE / "syntaxes" / "reco.tmLanguage.json"
    assert copy.read_bytes() == GRAMMAR_FILE.read_bytes(), \
        "cp editors/reco.tmLanguage.json editors/vscode/syntaxes/"


def test_the_vscode_extension_starts_recospec_lsp():
    manifest = json.loads((VSCODE / "package.json").read_text(encoding="utf-8"))
    (language,) = manifest["contributes"]["languages"]
    assert language["id"] == "reco" and language["extensions"] == [".reco"]
    (grammar,) = manifest["contributes"]["grammars"]
    assert grammar["scopeName"] == GRAMMAR["scopeName"] and grammar["language"] == "reco"
    for path in (grammar["path"], language["configuration"], manifest["main"]):
        assert (VSCODE / path).is_file(), path
    json.loads((VSCODE / language["configuration"]).read_text(encoding="utf-8"))
    command = manifest["contributes"]["configuration"]["properties"]["recospec.server.command"]
    assert command["default"] == ["recospec", "lsp"]
    script = (VSCODE / manifest["main"]).read_text(encoding="utf-8")
    assert "vscode-languageclient/node" in script and "TransportKind.stdio" in script
    assert "vscode-languageclient" in manifest["dependencies"]
    # the language client appends --stdio: the command accepts it
    args = build_parser().parse_args([*command["default"][1:], "--stdio", "-I", "lib"])
    assert args.stdio and args.search_path == ["lib"]


# ---- the grammar applied ---------------------------------------------------------------------


def scopes(text: str) -> list[str | None]:
    """The scope of each character of ``text``, line by line, by the grammar's top-level
    patterns: at each point the earliest match wins, the first pattern on a tie, as TextMate
    does; a begin/end rule covers up to its end."""
    rules = [GRAMMAR["repository"][p["include"][1:]] for p in GRAMMAR["patterns"]]
    flat = []
    for rule in rules:
        flat.extend([rule] if "match" in rule or "begin" in rule else rule["patterns"])
    out: list[str | None] = []
    for line in text.split("\n"):
        marks: list[str | None] = [None] * len(line)
        i = 0
        while i < len(line):
            best = None
            for rule in flat:
                m = re.compile(rule.get("match") or rule["begin"]).search(line, i)
                if m and (best is None or m.start() < best[1].start()):
                    best = (rule, m)
            if best is None or best[1].end() == best[1].start():
                break
            rule, m = best
            end = m.end()
            if "begin" in rule:
                close = re.compile(rule["end"]).search(line, end)
                end = close.end() if close else len(line)
            for j in range(m.start(), end):
                marks[j] = rule.get("name")
            for group, capture in rule.get("captures", {}).items():
                for j in range(m.start(int(group)), m.end(int(group))):
                    marks[j] = capture["name"]
            i = end
        out.extend([*marks, None])
    return out


SPECS = sorted((ROOT / "specs").glob("*.reco")) + sorted((ROOT / "examples").rglob("*.reco"))


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.name)
def test_every_keyword_the_lexer_finds_is_scoped_as_one(path):
    text = path.read_text(encoding="utf-8")
    marks = scopes(text)
    words = keywords()
    # a keyword's spelling may also be a name where the grammar allows one (`entity goal: ...`):
    # the parse says which tokens are names
    names = {t.start_pos for t in parse_text(text).scan_values(
        lambda v: isinstance(v, Token) and v.type == "NAME")}
    checked, builtins_checked = 0, 0
    for token in get_parser().lex(text):
        offset = token.start_pos
        scope = marks[offset]
        if offset in names and str(token) in words:
            continue
        if token.type == "STRING":
            assert scope.startswith("string."), (token, scope)
        elif str(token) in words:
            assert scope is not None and scope.startswith((*KEYWORD_SCOPES, "support.function")), \
                (token.line, str(token), scope)
            checked += 1
        elif token.type == "NAME" and str(token) in BUILTINS and text[token.end_pos:].lstrip()[:1] == "(":
            assert scope == "support.function.builtin.reco", (token.line, str(token), scope)
            builtins_checked += 1
    assert checked >= 5 and builtins_checked


def test_comments_and_strings_hide_keywords():
    marks = scopes('task t { # task bind\n  instruction "task and or"\n}')
    text = 'task t { # task bind\n  instruction "task and or"\n}'
    assert marks[text.index("# task")].startswith("comment.")
    assert marks[text.index("task and")] == "string.quoted.double.reco"
    assert marks[0] == "storage.type.reco" and marks[5] == "entity.name.section.reco"
