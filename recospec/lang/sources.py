"""Reading spec files as text: regular files only, size limit, UTF-8, all as our syntax errors.

Kept apart from the parser so that loading a spec from the cache never imports Lark. The bytes
come from :func:`recospec.safeio.read_bytes`: a FIFO, a device or a directory is refused
before anything is read, and at most :data:`MAX_SOURCE_BYTES` are read. A leading UTF-8
byte-order mark is dropped, as it is for descriptors (docs/decisions.md).
"""

from __future__ import annotations

from pathlib import Path

from recospec import safeio
from recospec.errors import RecoSyntaxError
from recospec.lang.diagnostics import Diagnostic, SourceSpan

MAX_SOURCE_BYTES = 2 * 1024 * 1024


def read_source(path: Path) -> str:
    """Read a spec file as UTF-8, turning every way that can fail into our error."""
    span = SourceSpan(file=str(path), line=1, column=1)
    try:
        data = safeio.read_bytes(path, limit=MAX_SOURCE_BYTES, what="spec")
    except safeio.FileReadError as exc:
        too_large = exc.reason == "too_large"
        raise RecoSyntaxError(
            Diagnostic(
                code="syntax-too-large" if too_large else "io-error",
                level="error",
                message=f"expected a spec of at most {MAX_SOURCE_BYTES} bytes, found a larger one"
                if too_large else str(exc).replace(f": {path}", ""),
                span=span,
                hint="split the spec into files joined with import" if too_large
                else "check that the path names a file and that you may read it",
            )
        ) from None
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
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
