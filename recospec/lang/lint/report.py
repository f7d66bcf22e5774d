"""Small constructors for the diagnostics the rules emit."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic, SourceSpan


def _span(where: ir.Node | SourceSpan | None) -> SourceSpan | None:
    if where is None or isinstance(where, SourceSpan):
        return where
    return where.span


def error(code: str, message: str, where, hint: str | None = None) -> Diagnostic:
    return Diagnostic(code=code, level="error", message=message, span=_span(where), hint=hint)


def warning(code: str, message: str, where, hint: str | None = None) -> Diagnostic:
    return Diagnostic(code=code, level="warning", message=message, span=_span(where), hint=hint)


def did_you_mean(name: str, candidates: Iterable[str]) -> str | None:
    """A deterministic suggestion from the names in scope, or None."""
    close = difflib.get_close_matches(name, sorted(set(candidates)), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'?" if close else None


def names_text(names: Iterable[str]) -> str:
    names = list(names)
    return ", ".join(names) if names else "none"


_ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth")


def ordinal(i: int) -> str:
    return _ORDINALS[i] if i < len(_ORDINALS) else f"#{i + 1}"
