"""Shared test helpers (states.py, strategies.py) live in tests/; make them importable from every
test folder (pytest's default import mode puts this file's folder on sys.path)."""
