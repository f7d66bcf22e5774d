"""The hostile-input tests' own spec cache (helpers: security_helpers.py)."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    """Each test module's own spec cache, so nothing here reads or writes ~/.cache."""
    monkeypatch.setenv("RECOSPEC_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))
