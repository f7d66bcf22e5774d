"""The package's shape: imports run one way down the pipeline, no module imports in a circle.

docs/architecture.md explains the order. Every import counts, a function-level one too (it is a
dependency all the same); only ``if TYPE_CHECKING:`` blocks are left out, since they never run.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "recospec"

# The pipeline, top to bottom. A module may import its own package and anything in a lower row;
# packages that share a row do not import each other.
LAYERS: list[tuple[str, ...]] = [
    ("__main__",),
    ("cli",),
    ("train",),
    ("vlm", "vla"),  # the VLM detector and the served VLA base: both above fetch, apart
    ("fetch",),
    ("gym",),
    ("reward",),
    ("compiler",),
    ("engine", "descriptor"),
    ("lang",),
    ("ports",),
    ("safeio",),  # the one safe file reader and text escaper (docs/security.md)
    ("", "errors"),  # "" is recospec/__init__.py (the lazy public names)
]
RANK = {pkg: i for i, row in enumerate(LAYERS) for pkg in row}

# Modules allowed to exceed the size guideline, each with the reason docs/architecture.md gives.
LONG_MODULES: dict[str, str] = {}
MAX_LINES = 450


def _module_name(path: Path) -> str:
    """recospec/lang/ir.py -> recospec.lang.ir; recospec/lang/__init__.py -> recospec.lang."""
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p) for p in PACKAGE.rglob("*.py")}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(path: Path, module: str) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = {f"{target}.{a.name}" for a in node.names}
            found.update(names)
            if not names <= MODULES:  # "from pkg import sub" needs sub; a name needs pkg itself
                found.add(target)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return {m for m in found if m == "recospec" or m.startswith("recospec.")}


def _graph() -> dict[str, set[str]]:
    paths = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    assert set(paths) == MODULES
    graph = {}
    for name, path in paths.items():
        # keep the names that are modules; "recospec.x.Name" is an attribute of recospec.x
        graph[name] = {m for m in _imports(path, name) if m in paths and m != name}
    return graph


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_every_package_has_a_row():
    tops = {_top(m) for m in _graph()}
    assert tops <= set(RANK), f"add these to LAYERS: {sorted(tops - set(RANK))}"


def test_imports_run_down_the_pipeline():
    wrong = []
    for module, deps in sorted(_graph().items()):
        here = _top(module)
        for dep in sorted(deps):
            there = _top(dep)
            if there == here:
                continue
            if RANK[there] <= RANK[here]:  # a row above, or a sibling package in the same row
                wrong.append(f"{module} -> {dep}")
    assert wrong == [], "imports against the pipeline order:\n" + "\n".join(wrong)


def test_no_import_cycles():
    graph = _graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def strongconnect(v: str) -> None:  # Tarjan's algorithm; the graph is small
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    assert cycles == [], "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_modules_stay_short(path: Path):
    name = _module_name(path)
    lines = len(path.read_text(encoding="utf-8").splitlines())
    if name in LONG_MODULES:
        return
    assert lines <= MAX_LINES, f"{name} has {lines} lines; split it or say why in LONG_MODULES"
