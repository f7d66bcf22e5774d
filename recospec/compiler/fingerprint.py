"""Fingerprints: stable hashes of what a spec and a plan mean.

Spans, file paths and formatting do not count; the same meaning gives the same hash in every
process (tests/golden/fingerprints.json guards against an accidental change).
"""

from __future__ import annotations

import hashlib
import json
import re
from typing import Any

from pydantic import BaseModel

from recospec.compiler.plan import Plan
from recospec.lang import ir
from recospec.lang.memo import by_identity


@by_identity(maxsize=64)
def spec_fingerprint(spec: ir.Spec) -> str:
    """Stable hash of the spec's meaning: spans, file paths and formatting do not count."""
    skip = frozenset({"span", "path", "root"})  # where a spec lives is not what it means
    return _stable_hash(ir.strip_spans(spec, skip), lambda: digest(spec, skip=skip))


def _stable_hash(data, deep_fallback) -> str:
    """SHA-256 of canonical JSON; for data too deep for the JSON encoder, an iterative digest."""
    try:
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()
    except RecursionError:
        return deep_fallback()


@by_identity(maxsize=4096)
def _expr_json(expr: ir.Expr) -> str:
    """An IR expression's canonical JSON (spans stripped), once per node."""
    return json.dumps(ir.strip_spans(expr), sort_keys=True)


_MARK = "\x00recospec-expr-"  # a placeholder; a name that holds it is caught by the count
_MARK_JSON = json.dumps(_MARK)[1:-1]
_PLACEHOLDER = re.compile('"' + re.escape(_MARK_JSON) + r'(\d+)"')


def plan_fingerprint(spec: ir.Spec, plan: Plan) -> str:
    """A stable hash of what the plan decided (its spec's meaning included).

    The canonical JSON of the payload, with each expression's JSON made once per IR node and
    spliced in where a placeholder stands: the same text as dumping the whole payload."""
    texts: list[str] = []

    def placeholder(expr: ir.Expr) -> str:
        texts.append(_expr_json(expr))
        return f"{_MARK}{len(texts) - 1}"

    try:
        text = json.dumps(_payload(spec, plan, placeholder), sort_keys=True)
    except RecursionError:
        text = None
    if text is None or text.count(_MARK_JSON) != len(texts):
        # an expression too deep for the encoder, or a name that holds the placeholder's mark:
        # the whole payload dumped (or digested) at once
        payload = _payload(spec, plan, ir.strip_spans)
        return _stable_hash(payload, lambda: digest(payload))[:32]
    # one pass: a spliced expression's text is never searched for placeholders
    text = _PLACEHOLDER.sub(lambda m: texts[int(m.group(1))], text)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _payload(spec: ir.Spec, plan: Plan, expr) -> dict:
    return {
        "spec": spec_fingerprint(spec),
        "task": plan.task,
        "failure": plan.failure,
        "stage": plan.stage,
        "variant": plan.variant,
        "gamma": plan.gamma if plan.variant == "potential" else None,
        "mask": list(plan.mask),
        "roles": {n: [r.status, r.value, list(r.candidates)] for n, r in sorted(plan.roles.items())},
        "terms": [
            [t.component, t.index, list(t.args), t.from_roles,
             [[g.stage, g.off, expr(g.expr) if g.expr is not None else None]
              for g in t.stage_gates]]
            + ([t.key] if t.key is not None else [])
            for t in plan.terms
        ],
        "stages": list(plan.stages),
        "completions": [expr(c) if c is not None else None for c in plan.completions],
        "pays": list(plan.pays),
    }


def digest(value: Any, *, skip: frozenset[str] = frozenset({"span"})) -> str:
    """A stable SHA-256 of IR (or plain data) spans aside, computed without recursion.

    Fields in ``skip`` are left out (the fingerprint also skips file paths). Dict keys are
    hashed in sorted order, so the digest does not depend on field declaration order.
    """
    h = hashlib.sha256()
    stack: list[Any] = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, _Close):
            h.update(item.mark)
        elif isinstance(item, BaseModel):
            names = sorted(n for n in type(item).model_fields if n not in skip)
            h.update(b"{" + type(item).__name__.encode())
            stack.append(_CLOSE_OBJ)
            for name in reversed(names):
                stack.append(getattr(item, name))
                stack.append(_Key(name))
        elif isinstance(item, dict):
            h.update(b"{")
            stack.append(_CLOSE_OBJ)
            for k in sorted((k for k in item if k not in skip), key=str, reverse=True):
                stack.append(item[k])
                stack.append(_Key(str(k)))
        elif isinstance(item, (list, tuple)):
            h.update(b"[")
            stack.append(_CLOSE_LIST)
            stack.extend(reversed(item))
        elif isinstance(item, _Key):
            h.update(b"\x00k" + item.name.encode() + b"\x00")
        else:
            h.update(b"\x00v" + json.dumps(item).encode() + b"\x00")
    return h.hexdigest()


class _Close:
    __slots__ = ("mark",)

    def __init__(self, mark: bytes):
        self.mark = mark


class _Key:
    __slots__ = ("name",)

    def __init__(self, name: str):
        self.name = name


_CLOSE_OBJ = _Close(b"}")
_CLOSE_LIST = _Close(b"]")
