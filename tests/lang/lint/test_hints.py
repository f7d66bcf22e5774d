"""Every diagnostic code comes with a hint, or docs/diagnostics.md says why it has none.

Each code is produced here for real: by its golden cases (tests/golden/diagnostics) and, for the
codes a repository cannot hold a case of (a file over 2 MiB, invalid UTF-8, an IR too deep for
source, a crashing rule), by building the input in the test. A diagnostic without a hint
passes only when the code's section in docs/diagnostics.md has a line "No hint: <reason>".
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint import CODES, lint
from recospec.lang.lint.infer import ExprChecker
from recospec.lang.lint.scopes import function_scope
from recospec.lang.loader import load
from recospec.lang.parser import MAX_SOURCE_BYTES
from recospec.lang.typesys import NUMBER

from .test_golden import CASES, GOLDEN
from .test_init import LOADER_CODES

DOC = (Path(__file__).resolve().parents[3] / "docs" / "diagnostics.md").read_text("utf-8")
ALL_CODES = {**CODES, **LOADER_CODES}


def _sections() -> dict[str, str]:
    parts = re.split(r"^#### `([a-z-]+)` \((?:error|warning)\)$", DOC, flags=re.MULTILINE)
    return {parts[i]: parts[i + 1].split("\n#")[0] for i in range(1, len(parts), 2)}


def _golden_diagnostics(monkeypatch) -> list[Diagnostic]:
    monkeypatch.chdir(GOLDEN)
    return [d for case in CASES for d in load(f"{case}.reco").diagnostics]


def _built_diagnostics(tmp_path: Path, monkeypatch) -> list[Diagnostic]:
    """The codes no golden file can hold, produced from inputs built here."""
    out: list[Diagnostic] = []
    files = {
        "enc.reco": b"kind k\n# caf\xe9\n",
        "nul.reco": b"kind k\x00\n",
        "big.reco": b"#" * (MAX_SOURCE_BYTES + 1),
        "deep.reco": ("gate g() = " + "-" * 5000 + "x\n").encode(),
    }
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
        out += load(tmp_path / name).diagnostics
    (tmp_path / "dir.reco").mkdir()
    out += load(tmp_path / "dir.reco").diagnostics  # a directory: io-error
    spec = load(GOLDEN / "unused-param.reco", check=False).spec
    deep: ir.Expr = ir.Num(value=1)
    for _ in range(20000):
        deep = ir.Unary(op="-", operand=deep)
    fn = next(iter(spec.functions.values()))
    out += ExprChecker(spec).check(deep, function_scope(fn), NUMBER)
    from recospec.lang.lint import masks

    def crash(spec):
        raise ValueError("boom")

    monkeypatch.setattr(masks, "diagnose", crash)
    out += lint(spec)
    return out


@pytest.fixture(scope="module")
def produced(tmp_path_factory) -> list[Diagnostic]:
    with pytest.MonkeyPatch.context() as mp:
        diags = _golden_diagnostics(mp)
    with pytest.MonkeyPatch.context() as mp:
        diags += _built_diagnostics(tmp_path_factory.mktemp("hints"), mp)
    return diags


def test_every_code_is_produced_here(produced):
    assert set(ALL_CODES) - {d.code for d in produced} == set()


def test_every_diagnostic_has_a_hint_or_a_documented_reason(produced):
    sections = _sections()
    missing = sorted({
        f"{d.code}: {d.message}" for d in produced
        if not d.hint and "No hint:" not in sections.get(d.code, "")
    })
    assert missing == []


def test_every_code_has_a_section():
    assert set(_sections()) == set(ALL_CODES)
