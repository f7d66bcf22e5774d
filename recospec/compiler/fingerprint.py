"""Fingerprints: stable hashes of what a spec and a plan mean.

Spans, file paths and formatting do not count; the same meaning gives the same hash in every
process (tests/golden/fingerprints.json guards against an accidental change).
"""

from __future__ import annotations

import hashlib
import json

from recospec.compiler.plan import Plan
from recospec.lang import ir
from recospec.lang.memo import by_identity


@by_identity(maxsize=64)
def spec_fingerprint(spec: ir.Spec) -> str:
    """Stable hash of the spec's meaning: spans, file paths and formatting do not count."""
    skip = frozenset({"span", "path", "root"})  # where a spec lives is not what it means
    return _stable_hash(ir.strip_spans(spec, skip), lambda: ir.digest(spec, skip=skip))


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


_MARK = "\x00recospec-expr-"  # no name in a plan holds a NUL: a placeholder cannot collide


def with_fingerprint(spec: ir.Spec, plan: Plan) -> Plan:
    """``plan`` with its fingerprint."""
    from dataclasses import replace

    return replace(plan, fingerprint=plan_fingerprint(spec, plan))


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
    except RecursionError:  # an expression too deep for the encoder: the iterative digest
        payload = _payload(spec, plan, ir.strip_spans)
        return _stable_hash(payload, lambda: ir.digest(payload))[:32]
    for i, expr_text in enumerate(texts):
        text = text.replace(json.dumps(f"{_MARK}{i}"), expr_text, 1)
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
