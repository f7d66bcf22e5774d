"""Loading a spec: a root file plus everything it imports, resolved and cycle-checked.

An import names a file relative to the importing file; failing that, each directory of the
search path; failing that, the specs shipped inside the package (so ``import "stdlib.reco"``
works from any directory once recospec is installed).
"""

from __future__ import annotations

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
    loader = _Loader([Path(p) for p in search_path])
    root = Path(path)
    loader.visit(root, text=text, importer=None, chain=())
    if loader.failed:
        return LoadResult(None, loader.diagnostics, loader.sources)
    spec = ir.Spec(root=str(root), modules=tuple(loader.modules))
    diagnostics = list(loader.diagnostics)
    if check:
        diagnostics.extend(_checked(spec, loader.sources))
    return LoadResult(spec, _dedupe(diagnostics), loader.sources)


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


class _Loader:
    def __init__(self, search_path: list[Path]):
        self.search_path = search_path
        self.modules: list[ir.Module] = []
        self.loaded: dict[Path, str] = {}
        self.diagnostics: list[Diagnostic] = []
        self.sources: dict[str, str] = {}
        self.failed = False

    def visit(
        self,
        path: Path,
        *,
        text: str | None,
        importer: ir.ImportDecl | None,
        chain: tuple[Path, ...],
    ) -> None:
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
            return
        if key in self.loaded:
            return
        name = str(path)
        try:
            source = text if text is not None else read_source(path)
            self.sources[name] = source
            module, diags = _parsed(source, name)
        except RecoSyntaxError as exc:
            diag = exc.diagnostic
            if importer is not None and diag.code == "io-error":
                diag = diag.model_copy(update={"span": importer.span})
            self.diagnostics.append(diag)
            self.failed = True
            return
        self.loaded[key] = name
        self.diagnostics.extend(diags)
        for imp in module.imports:
            target = self.resolve(imp, path)
            if target is None:
                self.diagnostics.append(
                    Diagnostic(
                        code="import-not-found",
                        level="error",
                        message=f"expected an importable file, found no '{imp.path}'",
                        span=imp.span,
                        hint="imports resolve relative to the file, then the search path, "
                        "then recospec's shipped specs",
                    )
                )
                continue
            self.visit(target, text=None, importer=imp, chain=(*chain, key))
        self.modules.append(module)

    def resolve(self, imp: ir.ImportDecl, importer_path: Path) -> Path | None:
        candidates = [importer_path.parent / imp.path]
        candidates += [d / imp.path for d in self.search_path]
        candidates.append(shipped_specs_dir() / imp.path)
        for c in candidates:
            try:
                if c.is_file():
                    return c
            except OSError:
                continue
        return None
