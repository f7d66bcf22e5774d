"""Golden diagnostics: for each code, tiny cases and the exact text they render to.

``tests/golden/diagnostics/<code>.reco`` is loaded (from inside that directory, so spans read
``<code>.reco:L:C`` in any clone) and every diagnostic is rendered with its source line, hint
and notes; the result must equal ``<code>.txt``. A code may have more cases, one per hint or
situation worth pinning: ``<code>--<variant>.reco`` (its text in ``<code>--<variant>.txt``);
each case must produce its own code. Regenerate after a deliberate wording change with
``RECOSPEC_UPDATE_GOLDEN=1 python -m pytest tests/lang/lint/test_golden.py`` and review the diff.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from recospec.lang.lint import CODES
from recospec.lang.loader import load

ROOT = Path(__file__).resolve().parents[3]
GOLDEN = ROOT / "tests" / "golden" / "diagnostics"
CASES = sorted(p.stem for p in GOLDEN.glob("*.reco"))


def code_of(case: str) -> str:
    """The code a case is about: ``undefined-stage--alias`` -> ``undefined-stage``."""
    return case.partition("--")[0]


CASE_CODES = {code_of(c) for c in CASES}
UPDATE = os.environ.get("RECOSPEC_UPDATE_GOLDEN") == "1"

# Loader and parser codes with a golden case; the others need files a repository should not
# hold (over 2 MiB, invalid UTF-8, NUL bytes, unreadable) and are tested in tests/cli/test_lint.py.
LOADER_GOLDEN = {
    "import-cycle",
    "import-not-found",
    "duplicate-field",
    "syntax-unexpected-token",
    "syntax-unexpected-character",
    "syntax-unexpected-eof",
}
# Unreachable from source the parser accepts (the lowering's own depth limit comes first);
# tests/lang/lint/test_types.py builds such an IR directly.
NO_GOLDEN = {"expression-too-deep", "internal-error"}  # internal-error: tests/lang/lint/test_init.py


def render_case(name: str) -> tuple[str, set[str]]:
    result = load(f"{name}.reco")
    texts = [
        d.render(result.sources.get(d.span.file) if d.span else None) for d in result.diagnostics
    ]
    return "\n\n".join(texts) + "\n", {d.code for d in result.diagnostics}


@pytest.mark.parametrize("name", CASES)
def test_golden(name: str, monkeypatch):
    monkeypatch.chdir(GOLDEN)
    text, codes = render_case(name)
    expected_file = GOLDEN / f"{name}.txt"
    if UPDATE:
        expected_file.write_text(text, encoding="utf-8")
    assert code_of(name) in codes, f"{name}.reco does not produce its code; it produced {codes}"
    assert expected_file.is_file(), "no golden text; run with RECOSPEC_UPDATE_GOLDEN=1"
    assert text == expected_file.read_text(encoding="utf-8")


def test_every_check_code_has_a_golden_case():
    missing = set(CODES) - CASE_CODES - NO_GOLDEN
    assert not missing


def test_every_golden_case_is_a_known_code():
    assert CASE_CODES <= set(CODES) | LOADER_GOLDEN


def test_golden_text_has_no_absolute_paths():
    for txt in GOLDEN.glob("*.txt"):
        first_lines = [ln for ln in txt.read_text(encoding="utf-8").splitlines() if ": " in ln]
        for line in first_lines:
            assert not re.match(r"^(/|[A-Za-z]:\\)", line), f"{txt.name}: {line}"
