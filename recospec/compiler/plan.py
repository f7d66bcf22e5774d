"""The compiler's output as data: a plan per accepted descriptor, or the check's result."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from recospec.compiler.roles import RoleResult
from recospec.descriptor.reading import Descriptor
from recospec.descriptor.rejection import Rejection
from recospec.lang import ir


@dataclass(frozen=True)
class TermPlan:
    """One selected component: the mask index, its bound arguments, and its gate."""

    component: str
    index: int
    args: tuple[str, ...]  # role names (failure binding) or entity names (task binding)
    from_roles: bool
    gate: ir.Expr | None = None
    gate_stage_rule: str | None = None  # "grasp, transport" or "*" - which rule matched
    key: str | None = None  # "place[can_1,trash_can]" when a component has several terms

    @property
    def name(self) -> str:
        """The term's name in reward outputs and logs: the component, unless it repeats."""
        return self.key or self.component

    def to_json(self, roles: Mapping[str, RoleResult]) -> dict:
        return {
            "component": self.component,
            "name": self.name,
            "index": self.index,
            "args": list(self.args),
            "entities": [entity_of(a, roles, self.from_roles) for a in self.args],
            "gate": _expr_text(self.gate) if self.gate is not None else None,
            "gate_rule": self.gate_stage_rule,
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
    notes: tuple[str, ...] = ()
    fingerprint: str = ""

    @property
    def deferred(self) -> tuple[str, ...]:
        return tuple(n for n, r in self.roles.items() if r.status == "deferred")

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
            "terms": [t.to_json(self.roles) for t in self.terms],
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


def formula(plan: Plan) -> str:
    """The reward in the paper's notation, e.g. ``R = g_place(s)·Δφ_place(can_1, trash_can) − Ω``."""
    parts = []
    for t in plan.terms:
        ents = ", ".join(_show(entity_of(a, plan.roles, t.from_roles)) for a in t.args)
        if plan.variant == "potential":
            g = "g" if t.gate is not None else ""
            parts.append(f"γ·{g}φ_{t.component}(s′; {ents}) − {g}φ_{t.component}(s; {ents})")
        else:
            gate = f"g_{t.component}(s)·" if t.gate is not None else ""
            parts.append(f"{gate}Δφ_{t.component}({ents})")
    body = " + ".join(parts) if parts else "0"
    return f"R = {body} − Ω(a_r)"


def _show(e) -> str:
    if isinstance(e, list):
        return "{" + "|".join(e) + "}"
    return str(e)
