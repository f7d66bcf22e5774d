"""Memoization keyed by object identity, for functions of frozen IR nodes.

IR nodes are immutable, so a result computed for one node stays right for as long as that node
lives; hashing a whole spec to look it up would cost more than recomputing. The cache keeps a
reference to its arguments (so an id is never reused while cached) and is cleared when full.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])


def by_identity(maxsize: int = 1024) -> Callable[[F], F]:
    def decorate(fn: F) -> F:
        cache: dict[tuple[int, ...], tuple[tuple[Any, ...], Any]] = {}

        @functools.wraps(fn)
        def wrapper(*args: Any) -> Any:
            if len(args) == 1:  # the common cases without building generators
                key: Any = id(args[0])
                hit = cache.get(key)
                if hit is not None and hit[0][0] is args[0]:
                    return hit[1]
            elif len(args) == 2:
                key = (id(args[0]), id(args[1]))
                hit = cache.get(key)
                if hit is not None and hit[0][0] is args[0] and hit[0][1] is args[1]:
                    return hit[1]
            else:
                key = tuple(id(a) for a in args)
                hit = cache.get(key)
                if hit is not None and all(x is y for x, y in zip(hit[0], args)):
                    return hit[1]
            if len(cache) >= maxsize:
                cache.clear()
            result = fn(*args)
            cache[key] = (args, result)
            return result

        wrapper.cache_clear = cache.clear  # type: ignore[attr-defined]
        return wrapper  # type: ignore[return-value]

    return decorate


def by_first_identity(maxsize: int = 4096) -> Callable[[F], F]:
    """Memoize ``fn(node, *rest)``: the node by identity (kept alive while cached, so its id is
    never reused), the other arguments by value (they must be hashable)."""
    def decorate(fn: F) -> F:
        cache: dict[tuple[Any, ...], tuple[Any, Any]] = {}

        @functools.wraps(fn)
        def wrapper(first: Any, *rest: Any) -> Any:
            key = (id(first), *rest)
            hit = cache.get(key)
            if hit is not None and hit[0] is first:
                return hit[1]
            if len(cache) >= maxsize:
                cache.clear()
            result = fn(first, *rest)
            cache[key] = (first, result)
            return result

        wrapper.cache_clear = cache.clear  # type: ignore[attr-defined]
        return wrapper  # type: ignore[return-value]

    return decorate
