"""The compiler's output as data: a plan per accepted descriptor, or the check's result."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from recospec.compiler.roles import RoleResult
from recospec.descriptor.reading import Descriptor
from recospec.descriptor.rejection import Rejection
from recospec.errors import UsageError
from recospec.lang import ir


def check_gamma(gamma: Any, what: str = "gamma") -> float:
    """The potential variant's discount as a float: a finite number in [0, 1], else our
    :class:`UsageError`. NaN compares false with everything, so ``gamma * phi`` with a NaN
    gamma is NaN and the reward's sanitizing turned every potential term into 0; infinity and
    negative or >1 discounts are no discount an MDP has."""
    if isinstance(gamma, bool) or not isinstance(gamma, (int, float)) or not math.isfinite(gamma) \
            or not 0.0 <= gamma <= 1.0:
        raise UsageError(f"expected {what} (the discount of --variant potential) to be a finite "
                         f"number in [0, 1], found {str(gamma)[:40]}")
    return float(gamma)


@dataclass(frozen=True)
class StageGate:
    """A term's gate in one tracked stage: off, on (``expr`` None), or gated by ``expr``."""

    stage: str
    expr: ir.Expr | None = None
    rule: str | None = None  # "grasp, transport" or "*": the gate rule that matched
    off: bool = False

    def to_json(self) -> dict:
        return {"stage": self.stage, "off": self.off, "rule": self.rule,
                "gate": _expr_text(self.expr) if self.expr is not None else None}


@dataclass(frozen=True)
class TermPlan:
    """One selected component: the mask index, its bound arguments, and its gate per stage.

    ``stage_gates`` has one entry per stage of the plan's ``stages`` (empty when stages are
    not tracked, as in M2 and M3: the term is then always on).
    """

    component: str
    index: int
    args: tuple[str, ...]  # role names (failure binding) or entity names (task binding)
    from_roles: bool
    stage_gates: tuple[StageGate, ...] = ()
    key: str | None = None  # "place[can_1,trash_can]" when a component has several terms

    @property
    def name(self) -> str:
        """The term's name in reward outputs and logs: the component, unless it repeats."""
        return self.key or self.component

    @property
    def gated(self) -> bool:
        return any(g.expr is not None or g.off for g in self.stage_gates)

    def to_json(self, roles: Mapping[str, RoleResult], start: int = 0) -> dict:
        first = self.stage_gates[start] if self.stage_gates else None
        return {
            "component": self.component,
            "name": self.name,
            "index": self.index,
            "args": list(self.args),
            "entities": [entity_of(a, roles, self.from_roles) for a in self.args],
            "gate": _expr_text(first.expr) if first is not None and first.expr is not None
            else None,
            "gate_rule": first.rule if first is not None else None,
            "stages": [g.to_json() for g in self.stage_gates],
        }


@dataclass(frozen=True)
class Plan:
    """Everything the compiler decided; enough to build the reward and print the trace."""

    task: str
    failure: str
    stage: str
    variant: str
    gamma: float
    mask: tuple[int, ...]
    components: tuple[str, ...]
    labels: dict[str, tuple[str, ...]]
    pool: tuple[str, ...]
    roles: dict[str, RoleResult]
    terms: tuple[TermPlan, ...]
    regularization: dict[str, float]
    confidence: float
    # the tracked stages, in order (the failure's `stages`; empty: not tracked, M2 and M3),
    # and per stage the predicate that completes it (None: it never completes)
    stages: tuple[str, ...] = ()
    completions: tuple[ir.Expr | None, ...] = ()
    pays: tuple[float, ...] = ()  # per stage: what M4 pays the step it completes
    notes: tuple[str, ...] = ()
    fingerprint: str = ""

    @property
    def deferred(self) -> tuple[str, ...]:
        return tuple(n for n, r in self.roles.items() if r.status == "deferred")

    @property
    def start(self) -> int:
        """The index in ``stages`` the recovery starts at (the descriptor's stage)."""
        return self.stages.index(self.stage) if self.stage in self.stages else 0

    def to_json(self) -> dict:
        return {
            "task": self.task,
            "failure": self.failure,
            "stage": self.stage,
            "variant": self.variant,
            "confidence": self.confidence,
            "mask": list(self.mask),
            "components": list(self.components),
            "labels": {k: list(v) for k, v in self.labels.items()},
            "pool": list(self.pool),
            "roles": {n: r.to_json() for n, r in self.roles.items()},
            "terms": [t.to_json(self.roles, self.start) for t in self.terms],
            "stages": list(self.stages),
            "completions": [_expr_text(c) if c is not None else None for c in self.completions],
            "pays": list(self.pays),
            "regularization": dict(self.regularization),
            "notes": list(self.notes),
            "formula": formula(self),
            "fingerprint": self.fingerprint,
        }


@dataclass(frozen=True)
class CheckResult:
    """The outcome of checking one descriptor: accepted with a plan, or rejected."""

    plan: Plan | None
    rejection: Rejection | None
    descriptor: Descriptor | None = None
    bindings: tuple[dict, ...] | None = None  # the roles a given trigger state settles

    @property
    def accepted(self) -> bool:
        return self.plan is not None

    def to_json(self) -> dict:
        out: dict[str, Any] = {"accepted": self.accepted}
        if self.plan is not None:
            out["plan"] = self.plan.to_json()
        if self.bindings is not None:
            out["bindings"] = [dict(b) for b in self.bindings]
        if self.rejection is not None:
            out["task"] = self.rejection.task
            out["reasons"] = [r.model_dump(mode="json") for r in self.rejection.reasons]
        return out


def entity_of(arg: str, roles: Mapping[str, RoleResult], from_roles: bool) -> str | list[str]:
    if not from_roles:
        return arg
    r = roles.get(arg)
    if r is None:
        return arg
    return r.value if r.value is not None else list(r.candidates)


def _expr_text(expr: ir.Expr) -> str:
    from recospec.lang.fmt.expr import expr as format_expr

    return format_expr(expr)


def formula(plan: Plan, settled: Mapping[str, str] | None = None) -> str:
    """The reward in the paper's notation, e.g. ``R = g_place(s)·Δφ_place(can_1, trash_can) − Ω``.

    ``settled`` (the roles a trigger state decided) replaces a deferred role's candidate pool, so
    the line shows the reward that will actually be paid.
    """
    settled = settled or {}
    if plan.variant == "potential" and plan.stages:
        return "R = γ·Φ(s′, u′) − Φ(s, u) − Ω(a_r),  Φ(s, u) = rank(u) + progress_u(s)"
    parts = []
    u = "u" if plan.stages else ""
    for t in plan.terms:
        ents = ", ".join(
            settled[a] if t.from_roles and a in settled else _show(entity_of(a, plan.roles, t.from_roles))
            for a in t.args)
        if plan.variant == "potential":
            g = "g" if t.gated else ""
            parts.append(f"γ·{g}φ_{t.component}(s′; {ents}) − {g}φ_{t.component}(s; {ents})")
        else:
            gate = f"g_{t.component}(s{', ' + u if u else ''})·" if t.gated else ""
            parts.append(f"{gate}Δφ_{t.component}({ents})")
    body = " + ".join(parts) if parts else "0"
    return f"R = {body} − Ω(a_r)"


def _show(e) -> str:
    if isinstance(e, list):
        return "{" + "|".join(e) + "}"
    return str(e)
