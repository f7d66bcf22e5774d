"""The parser never crashes: any text gives an IR or one of our errors, and loading (with the
semantic checks) never raises at all - it returns diagnostics."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import grammar_programs, modules

from recospec.errors import RecoError, RecoSyntaxError
from recospec.lang.fmt import format_module
from recospec.lang.loader import load
from recospec.lang.lower import parse_module
from recospec.lang.parser import MAX_SOURCE_BYTES

ROOT = Path(__file__).resolve().parents[2]
SPECS = {p.name: p.read_text(encoding="utf-8") for p in sorted((ROOT / "specs").glob("*.reco"))}
FUZZ = settings(max_examples=80, deadline=None, suppress_health_check=list(HealthCheck))


def parses_or_our_error(text: str):
    """parse_module's whole contract on arbitrary text: a module, or a RecoError."""
    try:
        return parse_module(text, "fuzz.reco")
    except RecoError as exc:
        assert str(exc)  # renders without raising
        return None


def loads(tmp: Path, text: str):
    """load() with the semantic checks: never raises, always says why it failed."""
    result = load(tmp / "fuzz.reco", text=text, check=True)
    assert result.spec is not None or result.diagnostics
    for d in result.diagnostics:
        d.render(text)
    return result


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("parser")


@FUZZ
@given(st.text())
def test_random_text(text):
    parses_or_our_error(text)


@FUZZ
@given(st.lists(st.sampled_from(list('(){}[]"#-+*/.,:=<>!|\\\n\t ') + ["task", "x", "1", "and"])))
def test_random_punctuation(pieces):
    parses_or_our_error("".join(pieces))


@FUZZ
@given(text=grammar_programs())
def test_grammar_generated_programs(tmp, text):
    parses_or_our_error(text)
    loads(tmp, text)


@FUZZ
@given(module=modules(max_count=4))
def test_formatted_random_modules_load_with_checks(tmp, module):
    """Structured programs (tasks, failures, binds) reach deeper into the checks."""
    result = loads(tmp, format_module(module))
    assert result.spec is not None  # it parsed: any problem is a diagnostic, not a failure


@FUZZ
@given(name=st.sampled_from(sorted(SPECS)), seed=st.integers(0, 2**32 - 1))
def test_mutated_shipped_specs(tmp, name, seed):
    rng = random.Random(seed)
    text = SPECS[name]
    for _ in range(rng.randint(1, 4)):
        k = rng.randrange(len(text))
        piece = rng.choice(list('(){}[]"#-+.,:=<>\n x1\\') + ["é", "\x00", "task", "and", "1e999"])
        cut = rng.choice([0, 1, rng.randint(0, 40)])
        text = text[:k] + piece + text[k + cut :]
    parses_or_our_error(text)
    loads(tmp, text)


@FUZZ
@given(data=st.binary(max_size=200))
def test_random_bytes_on_disk(tmp, data):
    path = tmp / "bytes.reco"
    path.write_bytes(data)
    result = load(path)
    assert result.spec is not None or result.diagnostics


def test_deeply_nested_parentheses_parse():
    module, _ = parse_module("gate g() = " + "(" * 5000 + "1" + ")" * 5000 + "\n")
    assert module.functions[0].body.value == 1


@pytest.mark.parametrize(
    "body",
    ["-" * 5000 + "x", "not " * 5000 + "x", "x" + ".y" * 5000, "f(" * 5000 + "x" + ")" * 5000,
     "[" * 3000 + "x" + ", 1, 2]" * 3000, "a - (" * 5000 + "b" + ")" * 5000],
    ids=["neg", "not", "member", "call", "vector", "right-nested"],
)
def test_deep_nesting_is_our_error(tmp, body):
    text = f"gate g() = {body}\n"
    with pytest.raises(RecoSyntaxError) as info:
        parse_module(text)
    assert info.value.diagnostic.code == "syntax-too-deep"
    assert [d.code for d in loads(tmp, text).diagnostics] == ["syntax-too-deep"]


def test_long_flat_chains_load(tmp):
    text = "kind k\ngate g(x: k) = " + " and ".join(["x.a > 1"] * 3000) + "\n"
    assert loads(tmp, text).spec is not None


@pytest.mark.parametrize(
    "text, code",
    [
        ("task t {\x00}", "syntax-bad-character"),
        ('"', "syntax-unexpected-character"),
        ('import "', "syntax-unexpected-character"),
        ("task t {", "syntax-unexpected-eof"),
        ("kind k\n" * (MAX_SOURCE_BYTES // 7 + 1), "syntax-too-large"),
    ],
    ids=["nul", "lone-quote", "open-string", "eof", "huge"],
)
def test_bad_text_is_our_error(tmp, text, code):
    with pytest.raises(RecoSyntaxError) as info:
        parse_module(text)
    assert info.value.diagnostic.code == code
    assert [d.code for d in loads(tmp, text).diagnostics] == [code]


def test_bad_files_are_diagnostics(tmp):
    bad = tmp / "latin1.reco"
    bad.write_bytes('kind caf\xe9\n'.encode("latin-1"))
    huge = tmp / "huge.reco"
    huge.write_bytes(b"#" * (MAX_SOURCE_BYTES + 1))
    cases = {bad: "syntax-bad-encoding", huge: "syntax-too-large",
             tmp / "absent.reco": "io-error", tmp: "io-error"}
    for path, code in cases.items():
        result = load(path)
        assert result.spec is None and [d.code for d in result.diagnostics] == [code], path


def test_a_large_valid_file_parses():
    text = "".join(f"kind k{i} {{\n  a: number = {i}\n}}\n" for i in range(5000))
    module, _ = parse_module(text)
    assert len(module.kinds) == 5000
