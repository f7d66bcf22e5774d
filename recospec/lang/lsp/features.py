"""What the server answers: diagnostics, hover and go-to-definition, from a loaded spec.

Diagnostics are the linter's (``recospec lint`` shows the same ones): each becomes an LSP
diagnostic at its span, with the code, the hint after the message, and the notes as related
information. A problem in an imported file is shown at the ``import`` that brings it in, saying
where it is, since an editor shows a file's own diagnostics.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from recospec import safeio
from recospec.errors import RecoSyntaxError
from recospec.lang import ir
from recospec.lang.builtins import BUILTINS
from recospec.lang.diagnostics import Diagnostic, Note
from recospec.lang.loader import LoadResult
from recospec.lang.lsp.index import Index, Symbol
from recospec.lang.lsp.text import Document, lsp_range, path_to_uri, utf16_len, utf16_to_index
from recospec.lang.shipped import shipped_specs_dir
from recospec.lang.sources import MAX_SOURCE_BYTES

SEVERITY = {"error": 1, "warning": 2}
_PREFERRED = ("role", "param", "variable", "entity", "class", "stage", "failure", "component",
              "gate", "def", "kind", "attribute", "task")


def diagnostics(doc: Document, result: LoadResult, search_path: Sequence[Path]) -> list[dict]:
    lines = doc.lines()
    own = str(doc.path)
    imports = root_imports(doc, result)
    out = []
    for d in result.diagnostics:
        if d.span is None or d.span.file == own:
            out.append(_lsp_diagnostic(d, lines, result))
            continue
        imp = _import_leading_to(d.span.file, doc, imports, search_path)
        where = f"{Path(d.span.file).name}:{d.span.line}:{d.span.column}"
        moved = d.model_copy(update={
            "message": f"in imported {where}: {d.message}",
            "span": imp.span if imp is not None else None,
            "notes": (_here(d), *d.notes),
        })
        out.append(_lsp_diagnostic(moved, lines, result))
    return out


def _here(d: Diagnostic) -> Note:
    return Note(message="the problem is here", span=d.span)


def _lsp_diagnostic(d: Diagnostic, lines: list[str], result: LoadResult) -> dict:
    message = d.message + (f"\nhint: {d.hint}" if d.hint else "")
    out = {"range": lsp_range(lines, d.span), "severity": SEVERITY.get(d.level, 1),
           "code": d.code, "source": "recospec", "message": message}
    related = []
    for note in d.notes:
        if note.span is None:
            continue
        note_lines = result.sources.get(note.span.file, "").split("\n")
        related.append({"location": {"uri": path_to_uri(note.span.file),
                                     "range": lsp_range(note_lines, note.span)},
                        "message": note.message})
    if related:
        out["relatedInformation"] = related
    return out


def root_imports(doc: Document, result: LoadResult) -> tuple[ir.ImportDecl, ...]:
    if result.spec is not None:
        module = next((m for m in result.spec.modules if m.path == str(doc.path)), None)
        if module is not None:
            return module.imports
    from recospec.lang.lower import parse_module

    try:
        return parse_module(doc.text, str(doc.path))[0].imports
    except (RecoSyntaxError, RecursionError):
        return ()


def resolve_import(imp: ir.ImportDecl, doc: Document, search_path: Sequence[Path]) -> Path | None:
    """The file an import of the document names, looked up as the loader looks it up."""
    for folder in (doc.path.parent, *search_path, shipped_specs_dir()):
        candidate = Path(folder) / imp.path
        try:
            if candidate.is_file():
                return candidate
        except OSError:
            continue
    return None


def _import_leading_to(file: str, doc: Document, imports, search_path) -> ir.ImportDecl | None:
    try:
        wanted = Path(file).resolve()
    except (OSError, RuntimeError):
        wanted = Path(file)
    for imp in imports:
        target = resolve_import(imp, doc, search_path)
        if target is not None and target.resolve() == wanted:
            return imp
    return imports[0] if imports else None


# ---- hover and definition -------------------------------------------------------------------


def lookup(doc: Document, index: Index, position: dict, exact: bool) -> Symbol | None:
    """The symbol under the cursor: by position when ``index`` is of this very text, else (the
    text does not parse) by the name under the cursor, in the last index that loaded."""
    word, _, _ = doc.word_at(position)
    if exact:
        ref = index.at(str(doc.path), position["line"] + 1, _column(doc, position))
        if ref is not None:
            return ref.target
    if not word:
        return None
    found = sorted(index.named(word), key=lambda s: _PREFERRED.index(s.kind)
                   if s.kind in _PREFERRED else len(_PREFERRED))
    if found:
        return found[0]
    b = BUILTINS.get(word)
    if b is not None:
        return Symbol("builtin", b.name, f"builtin {b.name}({', '.join(b.slots)})", b.doc or None)
    return None


def _column(doc: Document, position: dict) -> int:
    lines = doc.lines()
    line = position["line"]
    if line >= len(lines):
        return 1
    return utf16_to_index(lines[line], position["character"]) + 1


def hover(doc: Document, index: Index, position: dict, exact: bool) -> dict | None:
    sym = lookup(doc, index, position, exact)
    if sym is None:
        return None
    parts = [f"```reco\n{sym.detail}\n```"]
    if sym.doc:
        parts.append(sym.doc)
    if sym.span is not None:
        parts.append(f"*{sym.kind}, {Path(sym.span.file).name}:{sym.span.line}*")
    elif sym.kind == "builtin":
        parts.append("*builtin*")
    out: dict = {"contents": {"kind": "markdown", "value": "\n\n".join(parts)}}
    word, start, end = doc.word_at(position)
    if word:
        text = doc.lines()[position["line"]]
        out["range"] = {"start": {"line": position["line"], "character": utf16_len(text[:start])},
                        "end": {"line": position["line"], "character": utf16_len(text[:end])}}
    return out


def definition(doc: Document, index: Index, position: dict, exact: bool,
               result: LoadResult, search_path: Sequence[Path]) -> dict | None:
    imp = _import_at(doc, result, position)
    if imp is not None:
        target = resolve_import(imp, doc, search_path)
        if target is None:
            return None
        zero = {"line": 0, "character": 0}
        return {"uri": path_to_uri(target), "range": {"start": zero, "end": zero}}
    sym = lookup(doc, index, position, exact)
    if sym is None or sym.span is None:
        return None
    span = sym.name_span or sym.span
    lines = result.sources.get(span.file)
    if lines is None:
        try:
            lines = safeio.read_text(span.file, limit=MAX_SOURCE_BYTES, what="spec")
        except safeio.FileReadError:
            lines = ""
    return {"uri": path_to_uri(span.file), "range": lsp_range(lines.split("\n"), span)}


def _import_at(doc: Document, result: LoadResult, position: dict) -> ir.ImportDecl | None:
    line = position["line"] + 1
    for imp in root_imports(doc, result):
        s = imp.span
        if s is not None and s.line <= line <= (s.end_line or s.line):
            return imp
    return None
