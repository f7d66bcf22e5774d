"""The compile trace in the paper's Figure 2 style, as plain lines.

``recospec check`` prints the short form for accepted descriptors and every reason for rejected
ones; ``recospec explain`` prints the full form (role filters, gate expressions, requirements,
and, with a trigger state, the bindings and potentials at the trigger).
"""

from __future__ import annotations

from typing import Any

from recospec.compiler.plan import CheckResult, Plan, entity_of, formula
from recospec.lang.analysis import reads_state
from recospec.lang.memo import by_identity


def _show_entities(value) -> str:
    if isinstance(value, list):
        return "{" + ", ".join(value) + "}"
    return str(value)


def accepted_lines(result: CheckResult, *, full: bool = False, spec=None) -> list[str]:
    plan: Plan = result.plan
    desc = result.descriptor
    out = [f"task        {plan.task}"]
    out.append(f"failure     {desc.failure!r} -> {plan.failure}")
    out.append(f"stage       {desc.stage!r} -> {plan.stage}")
    out.append(f"confidence  {plan.confidence:g}")
    out.append(f"mask        {list(plan.mask)} over ({', '.join(plan.components)})")
    first = True
    for label, entities in plan.labels.items():
        head = "entities    " if first else "            "
        out.append(f"{head}{label!r} -> {', '.join(entities)}")
        first = False
    first = True
    failure = spec.tasks[plan.task].failure(plan.failure) if spec is not None else None
    settled = result.bindings[0] if result.bindings and len(result.bindings) == 1 else {}
    for name, role in plan.roles.items():
        head = "roles       " if first else "            "
        first = False
        if role.status == "resolved" and _state_filtered(failure, name, spec):
            # one candidate, but the filter reads the scene: the reward re-checks it at reset,
            # so it is not settled until a trigger state has confirmed it
            how = ("confirmed by the trigger state" if name in settled else
                   "to be confirmed: its filter reads the state and is re-checked at reset")
            line = f"{head}{name} = {role.value}  ({how})"
        elif role.status == "resolved":
            line = f"{head}{name} = {role.value}"
        elif name in settled:
            line = f"{head}{name} = {settled[name]}  (settled by the trigger state among {', '.join(role.candidates)})"
        else:
            line = f"{head}{name} in {{{', '.join(role.candidates)}}}  ({role.status}: decided by the trigger state)"
        out.append(line)
        if full and failure is not None:
            decl = failure.role(name)
            if decl is not None:
                from recospec.lang.fmt.expr import expr as fmt

                if decl.where is not None:
                    out.append(f"              where {fmt(decl.where)}")
                if decl.choose is not None:
                    out.append(f"              choose {decl.choose} {fmt(decl.choose_by)}")
    first = True
    for term in plan.terms:
        head = "terms       " if first else "            "
        first = False
        ents = ", ".join(
            settled[a] if term.from_roles and a in settled else
            _show_entities(entity_of(a, plan.roles, term.from_roles))
            for a in term.args
        )
        binding = f"{term.component}({', '.join(term.args)})" if term.from_roles else term.component
        gate = "no gate"
        if plan.variant in ("M4", "potential") and term.stage_gates:
            gate = "; ".join(_stage_gate_text(g) for g in term.stage_gates)
        out.append(f"{head}[{term.index}] {binding} -> ({ents})  {gate}")
    if plan.stages:
        out.append("stages      " + " -> ".join(
            s + (f" (done when {_expr(c)})" if c is not None else "")
            for s, c in zip(plan.stages, plan.completions)) + f"; starts at {plan.stage}")
    out.append(f"variant     {plan.variant}" + (f" (gamma {plan.gamma:g})" if plan.variant == "potential" else ""))
    out.append(f"reward      {formula(plan, settled)}")
    reg = ", ".join(f"{k} {v:g}" for k, v in plan.regularization.items())
    out.append(f"penalties   {reg or 'none'}")
    for binding in result.bindings or ():
        out.append("bound       " + ", ".join(f"{k} = {v}" for k, v in binding.items()))
    for note in plan.notes:
        out.append(f"note        {note}")
    out.append(f"fingerprint {plan.fingerprint}")
    return out


def _state_filtered(failure, name: str, spec) -> bool:
    decl = failure.role(name) if failure is not None else None
    return decl is not None and decl.where is not None and reads_state(spec, decl.where)


@by_identity(maxsize=4096)
def _expr(e) -> str:
    """An IR expression's text, once per node (gates and completions repeat on every line)."""
    from recospec.lang.fmt.expr import expr as fmt

    return fmt(e)


def _stage_gate_text(g) -> str:
    """``grasp: off``, ``reach: on``, ``release: released(obj)`` for one tracked stage."""
    if g.off:
        return f"{g.stage}: off"
    return f"{g.stage}: {_expr(g.expr) if g.expr is not None else 'on'}"


def rejected_lines(result: CheckResult) -> list[str]:
    out = []
    for r in result.rejection.reasons:
        out.append(f"[{r.code}] {r.field}: {r.message}")
        if r.hint:
            out.append(f"    hint: {r.hint}")
    return out


def trigger_lines(reward, trigger_state) -> list[str]:
    """Bindings and each term's potential and gate at the trigger state."""
    out = []
    if reward.stage is not None:
        out.append(f"at trigger  stage {reward.stage}")
    result = reward(trigger_state, None, trigger_state)
    for name, t in result.terms.items():
        out.append(f"at trigger  phi_{name} = {_num(t.phi)}, gate = {_num(t.gate)}")
    return out


def _num(x: Any) -> str:
    try:
        return f"{float(x):.4g}"
    except (TypeError, ValueError):
        return str(x)
