"""`recospec fmt`: the canonical layout of a `.reco` file (docs/formatting.md)."""

from recospec.lang.fmt.printer import FormatError, format_module, format_text, ir_equal

__all__ = ["FormatError", "format_module", "format_text", "ir_equal"]
