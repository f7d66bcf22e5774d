"""A missing or misspelled ``import``, found from the names it would have declared.

Forgetting ``import "stdlib.reco"`` leaves every kind, component and gate of the library
undefined: dozens of ``undefined-*`` diagnostics with one cause. :func:`explain` runs after the
lint rules (the loader calls it) and, for each file with undefined names, looks for a library
that declares them: the specs shipped with recospec, and the ``.reco`` files without a task
beside the file or in a search-path folder. The names a library declares fold into one
diagnostic (the first of them) whose hint is the import to add and whose notes list the names
by category; an ``import`` that resolves nowhere gets a did-you-mean for its path, and the
names the intended file declares fold into the ``import-not-found`` itself.

Only file names are listed and only libraries (files declaring no task) are read, through the
loader, with the loader's own limits.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic, Note, SourceSpan
from recospec.lang.shipped import shipped_specs_dir

UNDEFINED = {"undefined-kind": "kind", "undefined-function": "function",
             "undefined-component": "component"}
_PLURAL = {"kind": "kinds", "component": "components", "function": "gates and defs"}
MAX_CANDIDATES = 64  # library files looked at per folder

LoadLibrary = Callable[[Path], "ir.Spec | None"]


@dataclass(frozen=True)
class Library:
    path: Path
    import_text: str  # what to write in the import: the name relative to where it is found
    declares: dict[str, str]  # name -> "kind" | "component" | "function"


def explain(
    spec: ir.Spec, diagnostics: list[Diagnostic], search_path: Sequence[Path],
    load_library: LoadLibrary,
) -> list[Diagnostic]:
    """``diagnostics`` with missing imports folded (see the module docstring)."""
    wanted = [d for d in diagnostics if d.code in UNDEFINED or d.code == "import-not-found"]
    if not wanted:
        return diagnostics
    from recospec.lang.lint.folding import references

    refs = references(spec)
    loaded = {_resolved(m.path) for m in spec.modules}
    finder = _Finder(search_path, load_library, loaded)
    replace: dict[int, Diagnostic] = {}
    dropped: set[int] = set()
    index = {id(d): i for i, d in enumerate(diagnostics)}
    for file, imports in _by_file(spec).items():
        here = [d for d in wanted if d.span is not None and d.span.file == file]
        undefined = [(d, refs[d.span]) for d in here if d.code in UNDEFINED and d.span in refs]
        for d in here:
            if d.code != "import-not-found":
                continue
            imp = imports.get(d.span)
            library = finder.closest(imp.path, Path(file)) if imp is not None else None
            if library is None:
                continue
            covered = [(u, r) for u, r in undefined if r[1] in library.declares]
            undefined = [(u, r) for u, r in undefined if r[1] not in library.declares]
            dropped.update(index[id(u)] for u, _ in covered)
            hint = f'did you mean "{library.import_text}"?'
            if covered:
                hint += " the names in the notes are undefined without it"
            replace[index[id(d)]] = d.model_copy(update={
                "hint": hint, "notes": (*d.notes, *_notes(covered, library))})
        while undefined:
            library = finder.best(Path(file), {r[1] for _, r in undefined})
            if library is None:
                break
            covered = [(u, r) for u, r in undefined if r[1] in library.declares]
            undefined = [(u, r) for u, r in undefined if r[1] not in library.declares]
            lead = covered[0][0]
            dropped.update(index[id(u)] for u, _ in covered[1:])
            names = {r[1] for _, r in covered}
            hint = f'add import "{library.import_text}", which declares \'{covered[0][1][1]}\''
            if len(names) > 1:
                hint += " and the other names in the notes"
            replace[index[id(lead)]] = lead.model_copy(update={
                "hint": hint, "notes": _notes(covered, library)})
    return [replace.get(i, d) for i, d in enumerate(diagnostics) if i not in dropped]


def _notes(covered, library: Library) -> tuple[Note, ...]:
    """One note per category of the folded names: the names, how often they are used, where
    the first use is."""
    from recospec.lang.lint.folding import AGAIN

    out = []
    for category in ("kind", "component", "function"):
        uses = [d.span for d, (cat, _) in covered if cat == category]
        if not uses:
            continue
        names = sorted({name for _, (cat, name) in covered if cat == category})
        count = sum(1 + sum(n.message == AGAIN for n in d.notes)
                    for d, (cat, _) in covered if cat == category)
        out.append(Note(
            message=f'undefined here, declared in "{library.import_text}": '
                    f"{_PLURAL[category]} {', '.join(names)} ({count} use{'s' * (count != 1)})",
            span=min(uses, key=lambda s: (s.line, s.column)),
        ))
    return tuple(sorted(out, key=lambda n: (n.span.line, n.span.column)))


def _by_file(spec: ir.Spec) -> dict[str, dict[SourceSpan, ir.ImportDecl]]:
    return {m.path: {i.span: i for i in m.imports if i.span is not None} for m in spec.modules}


def _resolved(path: str | Path) -> Path:
    try:
        return Path(path).resolve()
    except (OSError, RuntimeError, ValueError):
        return Path(path)


class _Finder:
    """The library files an importing file could name, read once each."""

    def __init__(self, search_path: Sequence[Path], load_library: LoadLibrary, loaded: set[Path]):
        self.search_path = [Path(p) for p in search_path]
        self.load_library = load_library
        self.loaded = loaded
        self.cache: dict[Path, Library | None] = {}

    def folders(self, importer: Path) -> list[Path]:
        return [importer.parent, *self.search_path, shipped_specs_dir()]

    def names(self, importer: Path) -> list[tuple[str, Path]]:
        """(import text, file) for each ``.reco`` file an import from ``importer`` could name."""
        out: list[tuple[str, Path]] = []
        for folder in self.folders(importer):
            try:
                real = folder.resolve()
                files = sorted(p for p in folder.glob("*.reco")
                               if p.is_file() and p.resolve().is_relative_to(real))
            except (OSError, RuntimeError):
                continue  # a file that links out of its folder is never read
            out.extend((p.name, p) for p in files[:MAX_CANDIDATES])
        return out

    def library(self, text: str, path: Path) -> Library | None:
        key = _resolved(path)
        if key in self.loaded:
            return None
        if key not in self.cache:
            spec = self.load_library(path)
            if spec is None or spec.tasks:
                self.cache[key] = None
            else:
                declares = {k: "kind" for k in spec.kinds}
                declares.update({f.name: "component" if f.category == "component" else "function"
                                 for f in spec.functions.values()})
                self.cache[key] = Library(path, text, declares)
        return self.cache[key]

    def best(self, importer: Path, names: set[str]) -> Library | None:
        """The library declaring the most of ``names`` (at least one); on ties the one declaring
        the fewest names in all (a library that imports another declares all of its names too,
        so ``stdlib.reco`` beats ``planar.reco`` for a spec that uses only the stdlib), then the
        first found."""
        best, score = None, (0, 0)
        for text, path in self.names(importer):
            library = self.library(text, path)
            if library is None:
                continue
            n = (len(names & set(library.declares)), -len(library.declares))
            if n[0] and n > score:
                best, score = library, n
        return best

    def closest(self, written: str, importer: Path) -> Library | None:
        """The library whose import text is closest to an import that resolves nowhere."""
        candidates = dict(self.names(importer))
        nested = Path(written)
        for folder in self.folders(importer):
            if nested.is_absolute() or ".." in nested.parts:
                break  # only folders under the ones imports resolve in
            sub = (folder / written).parent
            if sub != folder and sub.is_dir():
                prefix = Path(written).parent
                for p in sorted(sub.glob("*.reco"))[:MAX_CANDIDATES]:
                    candidates.setdefault(str(prefix / p.name), p)
        close = difflib.get_close_matches(written, sorted(candidates), n=1, cutoff=0.6)
        if not close:
            return None
        found = self.library(close[0], candidates[close[0]])
        if found is not None:
            return found
        return Library(candidates[close[0]], close[0], {})
