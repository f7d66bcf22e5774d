"""Finding the spec that defines a task: explicit ``--spec`` files, a search path, the shipped specs.

A descriptor names its task; ``recospec check`` should not make users say which file defines it.
Files are pre-scanned with a regular expression for ``task NAME {`` (cheap: no parse) and only
the file that declares the task is loaded and checked. Loaded specs are cached for the process.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from recospec import safeio
from recospec.errors import SpecError, UsageError
from recospec.lang import ir
from recospec.lang.loader import LoadResult, load
from recospec.lang.shipped import shipped_specs_dir
from recospec.lang.sources import MAX_SOURCE_BYTES

#: The help of every simulator command's ``--spec`` (cli/commands/_specs.py, vlm/options.py).
SPEC_HELP = ("a .reco spec that defines the task (repeatable; before the shipped specs): its "
             "failures, their start blocks and its reward reach the Fetch env")

_TASK_DECL = re.compile(r"(?m)^\s*task\s+([A-Za-z_][A-Za-z0-9_]*)\s*\{")


@dataclass
class SpecIndex:
    """Task name -> spec file, over explicit specs, then the search path, then shipped specs."""

    specs: Sequence[str | Path] = ()
    search_path: Sequence[str | Path] = ()
    include_shipped: bool = True
    _files: dict[str, Path] | None = None
    _loaded: dict[Path, LoadResult] = field(default_factory=dict)
    _by_task: dict[str, tuple[Path | None, LoadResult | None]] = field(default_factory=dict)

    def candidate_files(self) -> list[Path]:
        files = [Path(p) for p in self.specs]
        for d in self.search_path:
            files.extend(sorted(Path(d).glob("*.reco")))
        if self.include_shipped:
            files.extend(sorted(shipped_specs_dir().glob("*.reco")))
        return files

    def files(self) -> dict[str, Path]:
        if self._files is None:
            found: dict[str, Path] = {}
            for path in self.candidate_files():
                try:  # a FIFO, a device or a huge file here is no spec: skipped, never read
                    data = safeio.read_bytes(path, limit=MAX_SOURCE_BYTES, what="spec")
                except safeio.FileReadError:
                    continue
                text = data.decode("utf-8", errors="replace")
                for name in _TASK_DECL.findall(text):
                    found.setdefault(name, path)
            self._files = found
        return self._files

    def tasks(self) -> list[str]:
        return sorted(self.files())

    def load_file(self, path: Path) -> LoadResult:
        key = path.resolve()
        if key not in self._loaded:
            self._loaded[key] = load(path, self.search_path)
        return self._loaded[key]

    def for_task(self, task: str | None) -> tuple[Path | None, LoadResult | None]:
        """The spec defining ``task`` (or the only explicit spec when ``task`` is None)."""
        if task is None:
            if len(self.specs) == 1:
                path = Path(self.specs[0])
                return path, self.load_file(path)
            return None, None
        hit = self._by_task.get(task)  # many descriptors name the same task: look it up once
        if hit is None:
            hit = self._by_task[task] = self._find(task)
        return hit

    def _find(self, task: str) -> tuple[Path | None, LoadResult | None]:
        files = self.files()
        path = files.get(task)
        if path is None:
            from recospec.lang.labels import normalize_label

            wanted = normalize_label(task)
            path = next((p for n, p in files.items() if normalize_label(n) == wanted), None)
        if path is None:
            return None, None
        return path, self.load_file(path)


def spec_for(task: str | None, specs: Sequence[str | Path] = (),
             search_path: Sequence[str | Path] = ()) -> ir.Spec | None:
    """Convenience for Python callers: the loaded, checked spec that defines ``task``."""
    _, result = SpecIndex(specs, search_path).for_task(task)
    return result.spec if result is not None and result.ok else None


@dataclass(frozen=True)
class TaskSource:
    """Which file defines a task, and the shipped spec of the same task it hides, if any."""

    path: Path
    shadows: Path | None = None


def task_source(task: str, specs: Sequence[str | Path] = ()) -> TaskSource | None:
    """Where ``task`` comes from given ``--spec`` files (what the commands report)."""
    index = SpecIndex(list(specs))
    path, _ = index.for_task(task)
    if path is None:
        return None
    from recospec.lang.shipped import is_shipped

    shipped = shipped_specs_dir() / f"{task}.reco"
    hidden = shipped.is_file() and not is_shipped(path) and task in _TASK_DECL.findall(
        safeio.read_text(shipped, limit=MAX_SOURCE_BYTES, what="spec"))
    return TaskSource(path, shipped if hidden else None)


def load_task_spec(task: str, specs: Sequence[str | Path] = ()) -> ir.Spec:
    """The checked spec that defines ``task`` (explicit files first, then the shipped specs);
    our error when none does, or when it does not load."""
    _, result = SpecIndex(list(specs)).for_task(task)
    if result is None:
        raise UsageError(f"expected a spec that defines task {task!r}, found none")
    if not result.ok:
        raise SpecError(result.diagnostics, result.sources)
    if task not in result.spec.tasks:
        # found by its normalized label (as a descriptor's task is), but a command-line task
        # names library folders and envs: only the spec's own spelling is one name
        from recospec.lang.labels import normalize_label

        same = [n for n in result.spec.tasks if normalize_label(n) == normalize_label(task)]
        raise UsageError(f"expected a task name as its spec writes it, found {task!r}"
                         + (f"; did you mean {same[0]}?" if same else ""))
    return result.spec
