"""Who calls whom among a spec's components, gates and defs."""

from __future__ import annotations

from collections.abc import Iterable

from recospec.lang import ir
from recospec.lang.builtins import BUILTINS
from recospec.lang.lint.walk import calls


def call_graph(spec: ir.Spec) -> dict[str, list[ir.Call]]:
    """Each function's calls to user functions, in source order (builtins win a name)."""
    functions = spec.functions
    graph: dict[str, list[ir.Call]] = {}
    for module in spec.modules:
        for fn in module.functions:
            graph.setdefault(fn.name, []).extend(
                c for c in calls(fn.body) if c.func in functions and c.func not in BUILTINS
            )
    return graph


def reachable(graph: dict[str, list[ir.Call]], roots: Iterable[str]) -> set[str]:
    """Every function reachable from ``roots`` through calls, the roots included."""
    seen: set[str] = set()
    stack = list(roots)
    while stack:
        name = stack.pop()
        if name in seen:
            continue
        seen.add(name)
        stack.extend(c.func for c in graph.get(name, ()))
    return seen


def builtin_users(spec: ir.Spec, builtins: frozenset[str]) -> frozenset[str]:
    """The functions that call one of ``builtins``, directly or through their own calls."""
    graph = call_graph(spec)
    users = {
        fn.name
        for m in spec.modules
        for fn in m.functions
        if any(c.func in builtins for c in calls(fn.body))
    }
    changed = True
    while changed:
        changed = False
        for name, edges in graph.items():
            if name not in users and any(c.func in users for c in edges):
                users.add(name)
                changed = True
    return frozenset(users)


def at_trigger_users(spec: ir.Spec) -> frozenset[str]:
    """The functions whose value depends on ``at_trigger``, directly or through a call."""
    return builtin_users(spec, frozenset({"at_trigger"}))
