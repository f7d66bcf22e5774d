"""What a trigger state settles: the roles whose filters read the state, row by row.

The static check leaves such roles deferred (or resolved but still to be confirmed); on every
trigger the scene must show the failure the descriptor claims, so each role is solved again on
the trigger state, and a row that leaves a role without a candidate rejects the descriptor.
"""

from __future__ import annotations

from collections.abc import Mapping

from recospec.compiler.roles import needed_roles
from recospec.descriptor.rejection import Reason, Rejection
from recospec.engine.closures import Grounder
from recospec.engine.state import make_view, state_row
from recospec.errors import DescriptorError
from recospec.lang.analysis import reads_state


def resolve_roles(reward, trigger_row: Mapping) -> dict[str, str]:
    if not reward.plan.deferred and not reward._state_filtered:
        return dict(reward._fixed)
    grounder = Grounder(reward.spec, reward.task)
    result = reward._solver(grounder).solve(reward._needed, trigger_row)
    reasons = []
    for name in reward._needed:
        r = result.roles.get(name)
        if r is not None and r.blocked_by:
            continue  # unfilled only because an earlier role is; that one is reported
        if r is None or r.status == "unfilled":
            reasons.append(Reason(
                code="missing_role", field="$.entities", value=list(reward.plan.pool),
                message=f"expected the trigger state to leave a candidate for role '{name}', "
                f"found {r.reason if r else 'none'}",
                hint="the scene does not show the failure the descriptor reports",
            ))
        elif r.status != "resolved":
            reasons.append(Reason(
                code="ambiguous_entity", field="$.entities", value=list(r.candidates),
                message=f"expected one entity for role '{name}' on the trigger state, "
                f"found {len(r.candidates)}: {', '.join(r.candidates)}",
                hint="add a `choose` clause to the role or name the entity",
            ))
    if reasons:
        raise DescriptorError(Rejection(reasons=tuple(reasons), task=reward.plan.task))
    return {n: r.value for n, r in result.roles.items()} | reward._fixed


def check_filters_batched(reward, trigger_state: Mapping) -> None:
    """Statically resolved roles whose filters read state, checked on every batch row at once
    (on the reward's batched backend: numpy, or torch on its device).

    A row whose scene does not satisfy a filter rejects exactly as a single trigger would.
    """
    xp = reward._xp
    grounder = Grounder(reward.spec, reward.task, xp)
    ok = None
    for name in needed_roles(reward._failure, reward._needed):
        role = reward._failure.role(name)
        if role is None or role.where is None or not reads_state(reward.spec, role.where):
            continue
        bound = grounder.bind(role.where, reward._fixed)
        view = make_view(trigger_state, bound.reads.keys, True, xp, reward._device)
        for slot in bound.triggers:
            slot.measure(view)
        verdict = xp.bools(bound.fn(view))
        ok = verdict if ok is None else ok & verdict
    if ok is not None and not xp.all(ok):
        bad = xp.nonzero(~ok)[0]
        resolve_roles(reward, state_row(trigger_state, bad))  # raises the rejection for that row
