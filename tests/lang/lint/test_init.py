"""lint and the rule registry: every rule pure, results sorted, codes documented."""

from __future__ import annotations

import re
from pathlib import Path

from recospec.lang.diagnostics import sort_key
from recospec.lang.lint import CODES, RULES, lint
from recospec.lang.loader import load

from .cases import vary


def test_every_rule_is_a_pure_function_of_the_spec():
    text = vary("stage grasp\n", "stage grasp\n  stage lift\n")
    spec = load("case.reco", text=text, check=False).spec
    before = spec.model_dump()
    for rule in RULES:
        first = rule.diagnose(spec)
        assert isinstance(first, list) and first == rule.diagnose(spec)
    assert spec.model_dump() == before


def test_lint_sorts_and_uses_only_documented_codes_and_levels():
    text = vary("components dist, grasp, place", "components place, grasp, nothing")
    diags = lint(load("case.reco", text=text, check=False).spec)
    assert diags and diags == sorted(diags, key=sort_key)
    assert all(CODES[d.code] == d.level for d in diags)


LOADER_CODES = {
    "syntax-unexpected-token": "error",
    "syntax-unexpected-character": "error",
    "syntax-unexpected-eof": "error",
    "syntax-bad-encoding": "error",
    "syntax-bad-character": "error",
    "syntax-too-large": "error",
    "syntax-too-deep": "error",
    "io-error": "error",
    "import-not-found": "error",
    "import-cycle": "error",
    "duplicate-field": "error",
}


def test_docs_describe_every_code_with_its_level():
    doc = (Path(__file__).resolve().parents[3] / "docs" / "diagnostics.md").read_text("utf-8")
    documented = dict(re.findall(r"^#### `([a-z-]+)` \((error|warning)\)$", doc, re.MULTILINE))
    assert documented == {**CODES, **LOADER_CODES}


def test_a_crashing_rule_is_one_internal_error_and_the_others_still_report(monkeypatch):
    from recospec.lang.lint import masks

    def crash(spec):
        raise ValueError("boom")

    monkeypatch.setattr(masks, "diagnose", crash)
    text = vary("components dist, grasp, place", "components place, grasp, nothing")
    diags = lint(load("case.reco", text=text, check=False).spec)
    internal = [d for d in diags if d.code == "internal-error"]
    assert len(internal) == 1 and "'masks'" in internal[0].message and "boom" in internal[0].message
    assert any(d.code != "internal-error" for d in diags)


def test_the_registry_codes_are_the_rules_own():
    for rule in RULES:
        assert rule.CODES and all(CODES[c] == level for c, level in rule.CODES.items())
