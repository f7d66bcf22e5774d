"""run_checks and the rule registry: every rule pure, results sorted, codes documented."""

from __future__ import annotations

import re
from pathlib import Path

from recospec.lang.lint import CODES, RULES, run_checks
from recospec.lang.diagnostics import sort_key
from recospec.lang.loader import load

from .cases import vary


def test_every_rule_is_a_pure_function_of_the_spec():
    text = vary("stage grasp\n", "stage grasp\n  stage lift\n")
    spec = load("case.reco", text=text, check=False).spec
    before = spec.model_dump()
    for rule in RULES:
        first = rule.check(spec)
        assert isinstance(first, list) and first == rule.check(spec)
    assert spec.model_dump() == before


def test_run_checks_sorts_and_uses_only_documented_codes_and_levels():
    text = vary("components dist, grasp, place", "components place, grasp, nothing")
    diags = run_checks(load("case.reco", text=text, check=False).spec)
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
