"""A compiled reward over a batch of states, on a batched backend (numpy, or torch on any device).

The same operations in the same order as a single state's evaluation (reward/compiled.py), so
a numpy batch row equals the single evaluation of that row bit for bit, and torch follows the
numpy backend's semantics (engine/torch_backend.py). Rows may fall into groups that were bound
to different role assignments at the trigger; each group is evaluated on its rows.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from recospec.engine.state import batch_len, make_view, take_rows
from recospec.errors import StateError
from recospec.reward.bundle import OFF, Bundle
from recospec.reward.output import TERM_FIELDS, RewardOutput

if TYPE_CHECKING:  # pragma: no cover
    from recospec.reward.compiled import CompiledReward


def view_of(reward: CompiledReward, bundle: Bundle, state) -> dict:
    return make_view(state, bundle.keys, True, reward._xp, reward._device)


def potentials(reward: CompiledReward, bundle: Bundle, view: dict, size: int) -> list:
    xp, like = reward._xp, reward._device
    return [xp.rows(xp.sanitize(t.phi.fn(view)), size, like) for t in bundle.terms]


def evaluate(reward: CompiledReward, state, action, next_state, cached=None):
    """The batched R(s, a_r, s'), and (next view, next potentials) for streaming.

    ``cached`` is (view, potentials) of ``state`` from the previous step (one group only).
    """
    with reward._xp.quiet():  # non-finite values are values, as on the scalar path
        return _evaluate(reward, state, action, next_state, cached)


def _evaluate(reward: CompiledReward, state, action, next_state, cached):
    xp, like = reward._xp, reward._device
    n = batch_len(state)
    potential = reward.variant == "potential"
    stages = reward.stage_names
    names = [t.name for t in reward.plan.terms]
    fields: dict[str, dict[str, Any]] = {k: {} for k in TERM_FIELDS}
    total = xp.zeros(n, like)
    u_all = reward._u
    nu_all = xp.copy(u_all)
    staged_all = xp.zeros(n, like)
    phi_all, nphi_all = (xp.zeros(n, like), xp.zeros(n, like)) if potential else (None, None)
    stream = None
    for index, bundle in reward._groups:
        if bundle.backend is not xp:
            raise StateError("expected a single state: the reward was reset with one")
        size = n if index is None else len(index)
        if index is None and cached is not None:
            view, phis = cached
        else:
            view = view_of(reward, bundle, state if index is None else take_rows(state, index))
            phis = potentials(reward, bundle, view, size)
        next_view = view_of(reward, bundle, next_state if index is None
                            else take_rows(next_state, index))
        nphis = potentials(reward, bundle, next_view, size)
        if index is None:
            stream = (next_view, nphis)
        u = u_all if index is None else u_all[index]
        nu = bundle.advance(u, next_view) if stages else u
        gates = bundle.gates_batch(u, view, size, like)
        sub_total = xp.zeros(size, like)
        if potential:
            gamma = reward.gamma
            ngates = bundle.gates_batch(nu, next_view, size, like)
            shares = _shares(xp, bundle, u, gates, phis, size, like)
            nshares = _shares(xp, bundle, nu, ngates, nphis, size, like)
            contributions = [xp.sanitize(gamma * nc - c) for c, nc in zip(shares, nshares)]
            if stages:
                rank, nrank = xp.to_float(u), xp.to_float(nu)
            else:
                rank, nrank = xp.zeros(size, like), xp.zeros(size, like)
            sub_phi, sub_nphi = rank + _sum(xp, shares, size, like), nrank + _sum(xp, nshares, size, like)
            if index is None:
                phi_all, nphi_all = sub_phi, sub_nphi
            else:
                phi_all[index], nphi_all[index] = sub_phi, sub_nphi
        else:
            contributions = [g * (nphi - phi) for g, phi, nphi in zip(gates, phis, nphis)]
        for t, phi, nphi, gate, contribution in zip(bundle.terms, phis, nphis, gates,
                                                     contributions):
            sub_total = sub_total + contribution
            for key, value in (("phi", phi), ("next_phi", nphi), ("gate", gate),
                               ("contribution", contribution)):
                if index is None:
                    fields[key][t.name] = value
                else:
                    fields[key].setdefault(t.name, xp.zeros(n, like))[index] = value
        if not stages:
            staged = xp.zeros(size, like)
        elif potential:
            staged = reward.gamma * xp.to_float(nu) - xp.to_float(u)
        else:
            paid = reward._paid_table(xp, like)
            staged = xp.lookup(paid, nu) - xp.lookup(paid, u)
        sub_total = sub_total + staged
        bundle.remember(next_view)
        if index is None:
            total, nu_all, staged_all = sub_total, nu, staged
        else:
            total[index], nu_all[index], staged_all[index] = sub_total, nu, staged
    reward._u = nu_all
    penalties = reward.penalties.batch(action, n, xp, like)
    for value in penalties:
        total = total - value
    return RewardOutput.packed(
        xp.sanitize(total), tuple(names), [fields["phi"][k] for k in names],
        [fields["next_phi"][k] for k in names], [fields["gate"][k] for k in names],
        [fields["contribution"][k] for k in names], penalties, xp.copy(u_all),
        xp.copy(nu_all), staged_all, (phi_all, nphi_all) if potential else None,
    ), stream


def _shares(xp, bundle: Bundle, u, gates, phis, size: int, like) -> list:
    """Each term's share of progress within stage ``u`` (potential variant), per row: its gated
    potential clipped to [0, 1], over the number of terms on in that stage; 0 when off."""
    stages = bundle.stages
    live = u < stages if stages else xp.ones(size, like) > 0
    on = [live & (_on_rows(xp, t, u, stages, like) if t.gates else True) for t in bundle.terms]
    count = xp.zeros(size, like)
    for o in on:
        count = count + o
    safe = xp.pmax(count, 1.0)
    # clipped as the builtin clip is, the scalar path's rule to the bit (-0.0 stays -0.0)
    return [xp.where(o, xp.minimum(xp.maximum(g * phi, 0.0), 1.0) / safe, 0.0)
            for o, g, phi in zip(on, gates, phis)]


def _sum(xp, values: list, size: int, like):
    """Sum in list order (the scalar path's order, so a row equals its single evaluation)."""
    total = xp.zeros(size, like)
    for v in values:
        total = total + v
    return total


def _on_rows(xp, term, u, stages: int, like):
    off = xp.table([g is OFF for g in term.gates] + [True], "bool", like)
    return ~xp.lookup(off, xp.pmin(u, stages))


# ---- re-triggering some rows (sub-envs of a vector env that reset) -----------------------------


def latch_rows(reward: CompiledReward) -> list:
    """Each latch's memory over the whole batch (slots in bundle order)."""
    xp, like = reward._xp, reward._device
    n = len(reward._u)
    out: list = []
    for index, bundle in reward._groups:
        for i, latch in enumerate(bundle.latches):
            if i == len(out):
                out.append(xp.bools(xp.zeros(n, like)))
            if index is None:
                out[i] = xp.copy(xp.bools(latch.seen))
            else:
                out[i][index] = latch.seen
    return out


def restore_latch_rows(reward: CompiledReward, saved: list, keep) -> None:
    xp = reward._xp
    for index, bundle in reward._groups:
        for i, latch in enumerate(bundle.latches[: len(saved)]):
            if index is None:
                latch.seen = xp.where(keep, saved[i], latch.seen)
            else:
                latch.seen = xp.where(keep[index], saved[i][index], latch.seen)

