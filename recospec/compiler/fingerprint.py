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


def with_fingerprint(spec: ir.Spec, plan: Plan) -> Plan:
    payload = {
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
             [[g.stage, g.off, ir.strip_spans(g.expr) if g.expr is not None else None]
              for g in t.stage_gates]]
            + ([t.key] if t.key is not None else [])
            for t in plan.terms
        ],
        "stages": list(plan.stages),
        "completions": [ir.strip_spans(c) if c is not None else None for c in plan.completions],
        "pays": list(plan.pays),
    }
    digest = _stable_hash(payload, lambda: ir.digest(payload))
    from dataclasses import replace

    return replace(plan, fingerprint=digest[:32])
