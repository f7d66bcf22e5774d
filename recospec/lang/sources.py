"""Reading spec files as text: size limit, UTF-8, I/O errors, all as our syntax errors.

Kept apart from the parser so that loading a spec from the cache never imports Lark.
"""

from __future__ import annotations

from pathlib import Path

from recospec.errors import RecoSyntaxError
from recospec.lang.diagnostics import Diagnostic, SourceSpan

MAX_SOURCE_BYTES = 2 * 1024 * 1024


def read_source(path: Path) -> str:
    """Read a spec file as UTF-8, turning every way that can fail into our error."""
    span = SourceSpan(file=str(path), line=1, column=1)
    try:
        size = path.stat().st_size
        if size > MAX_SOURCE_BYTES:
            raise RecoSyntaxError(
                Diagnostic(
                    code="syntax-too-large",
                    level="error",
                    message=f"expected a spec of at most {MAX_SOURCE_BYTES} bytes, found {size}",
                    span=span,
                    hint="split the spec into files joined with import",
                )
            )
        data = path.read_bytes()
    except OSError as exc:
        raise RecoSyntaxError(
            Diagnostic(
                code="io-error",
                level="error",
                message=f"expected a readable file, found {exc.strerror or exc}",
                span=span,
                hint="check that the path names a file and that you may read it",
            )
        ) from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise RecoSyntaxError(
            Diagnostic(
                code="syntax-bad-encoding",
                level="error",
                message=f"expected UTF-8 text, found byte 0x{data[exc.start]:02x}",
                span=SourceSpan(file=str(path), line=line, column=1),
                hint="save the file as UTF-8",
            )
        ) from None
