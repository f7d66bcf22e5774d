"""Rule: no function calls itself, directly or through others.

Expressions are unrolled and turned into closures when a reward is bound; a cycle would never
finish. Each cycle is reported once, at the call that closes it in its first function.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.callgraph import call_graph
from recospec.lang.lint.report import error

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"recursive-call": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    graph = call_graph(spec)
    out: list[Diagnostic] = []
    reported: set[frozenset[str]] = set()
    for start in graph:
        for call, path in _cycles_from(graph, start):
            members = frozenset(path)
            if members in reported:
                continue
            reported.add(members)
            out.append(
                error(
                    "recursive-call",
                    f"expected no recursion between functions, found "
                    f"{' -> '.join((*path, start))}",
                    call,
                    "expressions are unrolled when a reward is bound; rewrite without the cycle",
                )
            )
    return out


def _cycles_from(graph: dict[str, list[ir.Call]], start: str):
    """(closing call, path) for each simple cycle through ``start`` found depth-first."""
    stack = [(start, (start,))]
    visited: set[str] = set()
    while stack:
        name, path = stack.pop()
        for call in graph.get(name, ()):
            if call.func == start:
                yield call, path
            elif call.func not in visited and call.func not in path:
                visited.add(call.func)
                stack.append((call.func, (*path, call.func)))
