"""`recospec fmt`: the canonical layout of a `.reco` file (docs/formatting.md).

The public names are loaded on first use: the compile trace of `recospec check` prints
expressions with :mod:`recospec.lang.fmt.expr` alone, and importing the printer with it would
bring the parser and the diagnostics' pydantic models into every check's cold start.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__all__ = ["FormatError", "format_module", "format_text", "ir_equal"]

if TYPE_CHECKING:
    from recospec.lang.fmt.printer import FormatError, format_module, format_text, ir_equal


def __getattr__(name: str) -> Any:
    if name in __all__:
        from recospec.lang.fmt import printer

        return getattr(printer, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
