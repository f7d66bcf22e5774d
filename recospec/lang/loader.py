"""Loading a spec: a root file plus everything it imports, resolved and cycle-checked.

An import names a file relative to the importing file; failing that, each directory of the
search path; failing that, the specs shipped inside the package (so ``import "stdlib.reco"``
works from any directory once recospec is installed). Only ``.reco`` files whose real path lies
under the root spec's folder, a search-path folder or the shipped specs are ever opened: an
import cannot read, or show a line of, any other file (docs/security.md).
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from recospec.errors import RecoSyntaxError, SpecError
from recospec.lang import cache, ir
from recospec.lang.diagnostics import Diagnostic, has_errors
from recospec.lang.shipped import shipped_specs_dir
from recospec.lang.sources import read_source


@dataclass
class LoadResult:
    """What loading produced: the spec (None if a file failed to parse) and every diagnostic."""

    spec: ir.Spec | None
    diagnostics: list[Diagnostic] = field(default_factory=list)
    sources: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.spec is not None and not has_errors(self.diagnostics)


def load(
    path: str | Path,
    search_path: Sequence[str | Path] = (),
    *,
    text: str | None = None,
    check: bool = True,
) -> LoadResult:
    """Parse ``path`` and its imports; run the semantic checks unless ``check`` is False.

    Never raises on bad input: syntax errors, unreadable files and import problems all come
    back as diagnostics.
    """
    root = Path(path)
    loader = _Loader([Path(p) for p in search_path], root)
    loader.visit(root, text=text)
    if loader.failed:
        return LoadResult(None, loader.diagnostics, loader.sources)
    spec = ir.Spec(root=str(root), modules=tuple(loader.modules))
    diagnostics = list(loader.diagnostics)
    if check:
        diagnostics.extend(_checked(spec, loader.sources))
        diagnostics = _explain_imports(spec, diagnostics, loader.search_path)
    return LoadResult(spec, _dedupe(diagnostics), loader.sources)


def _explain_imports(spec: ir.Spec, diagnostics: list[Diagnostic], search_path) -> list[Diagnostic]:
    """A missing or misspelled import: its follow-ons folded into one diagnostic (imports.py)."""
    from recospec.lang import imports

    def library(path: Path) -> ir.Spec | None:
        return load(path, search_path, check=False).spec

    return imports.explain(spec, diagnostics, search_path, library)


def _checked(spec: ir.Spec, sources: dict[str, str]) -> list[Diagnostic]:
    """The semantic checks' diagnostics, from the cache when these exact sources were checked."""
    texts = [f"{m.path}\x00{sources.get(m.path, '')}" for m in spec.modules]
    cache_key = cache.key("checks", *texts)
    hit = cache.get(cache_key, "checks")
    if isinstance(hit, list):
        return hit
    from recospec.lang.lint import lint

    found = list(lint(spec))
    cache.put(cache_key, "checks", found)
    return found


def _parsed(source: str, name: str) -> tuple[ir.Module, list[Diagnostic]]:
    """Lower one file, from the cache when this exact text was lowered before."""
    cache_key = cache.key("module", name, source)
    hit = cache.get(cache_key, "module")
    if isinstance(hit, tuple) and len(hit) == 2 and isinstance(hit[0], ir.Module):
        return hit[0], list(hit[1])
    from recospec.lang.lower import parse_module

    result = parse_module(source, name)
    cache.put(cache_key, "module", result)
    return result


def load_spec(
    path: str | Path, search_path: Sequence[str | Path] = (), *, text: str | None = None
) -> ir.Spec:
    """Load and check a spec; raise :class:`SpecError` (or the syntax error) if it has errors."""
    result = load(path, search_path, text=text)
    if result.spec is None or has_errors(result.diagnostics):
        syntax = [d for d in result.diagnostics if d.code.startswith("syntax")]
        if syntax and len(result.diagnostics) == 1:
            raise RecoSyntaxError(syntax[0], result.sources.get(syntax[0].span.file))
        raise SpecError(result.diagnostics, result.sources)
    return result.spec


def _dedupe(diags: Iterable[Diagnostic]) -> list[Diagnostic]:
    seen, out = set(), []
    for d in diags:
        key = (d.code, d.message, str(d.span))
        if key not in seen:
            seen.add(key)
            out.append(d)
    return out


MAX_TOTAL_BYTES = 64 * 1024 * 1024  # all the sources of one spec, imports included


class _Loader:
    """Loads a root file and its imports depth-first, without recursion (an import chain of
    any length is a loop, not a stack), keeping imports before their importers."""

    def __init__(self, search_path: list[Path], root: Path):
        self.search_path = search_path
        # imports resolve inside these folders only (docs/security.md): the root spec's own
        # folder, the -I folders and the shipped specs, each with its symlinks resolved
        self.roots = [_real(root.parent), *(_real(d) for d in search_path),
                      _real(shipped_specs_dir())]
        self.modules: list[ir.Module] = []
        self.loaded: dict[Path, str] = {}
        self.diagnostics: list[Diagnostic] = []
        self.sources: dict[str, str] = {}
        self.failed = False
        self.total = 0

    def visit(self, root: Path, *, text: str | None) -> None:
        frame = self._enter(root, text=text, importer=None, chain=())
        stack = [frame] if frame else []
        while stack:
            module, imports, path, chain = stack[-1]
            imp = next(imports, None)
            if imp is None:
                stack.pop()
                self.modules.append(module)
                continue
            target = self.resolve(imp, path)
            if target is None:
                continue
            child = self._enter(target, text=None, importer=imp, chain=chain)
            if child:
                stack.append(child)

    def _enter(self, path: Path, *, text: str | None, importer: ir.ImportDecl | None,
               chain: tuple[Path, ...]):
        """Read and lower one file; the frame to walk its imports from, or None."""
        key = path.resolve() if text is None else path
        if key in chain:
            cycle = " -> ".join(p.name for p in (*chain[chain.index(key):], key))
            self.diagnostics.append(
                Diagnostic(
                    code="import-cycle",
                    level="error",
                    message=f"expected imports without a cycle, found {cycle}",
                    span=importer.span if importer else None,
                    hint="move the shared declarations into a file both can import",
                )
            )
            return None
        if key in self.loaded:
            return None
        name = str(path)
        try:
            source = text if text is not None else read_source(path)
            self.total += len(source)
            if self.total > MAX_TOTAL_BYTES:
                raise RecoSyntaxError(Diagnostic(
                    code="syntax-too-large", level="error",
                    message=f"expected at most {MAX_TOTAL_BYTES} bytes of spec sources in all, "
                            "imports included, found more",
                    span=importer.span if importer else None))
            self.sources[name] = source
            module, diags = _parsed(source, name)
        except RecoSyntaxError as exc:
            diag = exc.diagnostic
            if importer is not None and diag.code in ("io-error", "syntax-too-large"):
                diag = diag.model_copy(update={"span": importer.span})
            self.diagnostics.append(diag)
            self.failed = True
            return None
        self.loaded[key] = name
        self.diagnostics.extend(diags)
        return module, iter(module.imports), path, (*chain, key)

    def resolve(self, imp: ir.ImportDecl, importer_path: Path) -> Path | None:
        """The file ``imp`` names, or None with a diagnostic: relative to the importing file,
        then each -I folder, then the shipped specs; only a ``.reco`` regular file whose real
        path lies under one of :attr:`roots` counts. Nothing else is ever opened."""
        candidates = [importer_path.parent / imp.path]
        candidates += [d / imp.path for d in self.search_path]
        candidates.append(shipped_specs_dir() / imp.path)
        outside = False
        if imp.path.endswith(".reco"):
            for c in candidates:
                real = _real(c)
                if real.suffix != ".reco" or not any(real.is_relative_to(r) for r in self.roots):
                    outside = outside or _exists(c)
                    continue
                if _is_regular(real):
                    return c
        why = ("which is not a .reco file" if not imp.path.endswith(".reco") else
               "which lies outside them" if outside else "none there")
        self.diagnostics.append(
            Diagnostic(
                code="import-not-found",
                level="error",
                message=f"expected an importable .reco file under the spec's folder, the search "
                        f"path or recospec's shipped specs, found '{imp.path}', {why}"
                        if why != "none there" else
                        f"expected an importable file, found no '{imp.path}'",
                span=imp.span,
                hint="imports resolve relative to the file, then the search path, "
                "then recospec's shipped specs, and only to .reco files inside those folders",
            )
        )
        return None


def _real(path: Path) -> Path:
    try:
        return Path(os.path.realpath(path))
    except (OSError, ValueError):
        return Path(os.path.abspath(path))


def _exists(path: Path) -> bool:
    try:
        return os.path.lexists(path)
    except (OSError, ValueError):
        return False


def _is_regular(path: Path) -> bool:
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except (OSError, ValueError):
        return False
