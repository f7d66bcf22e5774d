"""The executable reward: R(s, a, s') = sum_k m_k g_k(s) (phi_k(s') - phi_k(s)) - Omega(a_r).

A :class:`CompiledReward` is built from a compiler :class:`~recospec.compiler.Plan`. It binds
each selected component (and its gate) to concrete entities once, keeps the residual-action
history its penalties need, and evaluates single states with the scalar backend or batches
with the array backend (bit-identical, see runtime.py). ``reset(trigger_state)`` measures the
``at_trigger`` normalizers and settles roles the static check had to defer.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from recospec.compiler.plan import Plan
from recospec.compiler.roles import RoleSolver, needed_roles
from recospec.compiler.vocabulary import vocabulary
from recospec.descriptor.rejection import Reason, Rejection
from recospec.engine.backends import ARRAY, SCALAR
from recospec.engine.bound import GroundingError
from recospec.engine.closures import Grounder
from recospec.engine.requirements import NO_REQUIREMENTS, Requirements
from recospec.engine.state import (
    batch_len,
    full_rows,
    is_batched,
    make_view,
    merge_rows,
    state_row,
    take_rows,
)
from recospec.errors import DescriptorError, StateError
from recospec.lang import ir
from recospec.lang.analysis import reads_state
from recospec.reward.bundle import OFF, Bundle
from recospec.reward.output import TERM_FIELDS, RewardOutput, TermValue
from recospec.reward.penalties import ActionPenalties


class CompiledReward:
    """A reward compiled from a spec and a descriptor. Call it as ``reward(s, a_r, s')``."""

    def __init__(self, spec: ir.Spec, plan: Plan):
        self.spec = spec
        self.plan = plan
        self.task = spec.tasks[plan.task]
        self.variant = plan.variant
        self.gamma = plan.gamma
        self.fingerprint = plan.fingerprint
        reg = plan.regularization
        self.penalties = ActionPenalties(reg)
        failure = self.task.failure(plan.failure)
        self._failure = failure
        self._fixed = {n: r.value for n, r in plan.roles.items() if r.status == "resolved"}
        self._needed = sorted({a for t in plan.terms if t.from_roles for a in t.args}
                              | _completion_roles(failure, plan))
        # the stage machine (docs/rewards.md): tracked in M4 and potential, not in M2 and M3
        self.stage_names: tuple[str, ...] = (*plan.stages, "done") if plan.stages else ()
        self._u: Any = 0
        # M4 pays each stage's `pays` the step it completes: paid[u] is the sum before stage u
        self._paid = [0.0]
        for amount in plan.pays:
            self._paid.append(self._paid[-1] + float(amount))
        self._paid_rows = np.asarray(self._paid)
        # roles whose filters read state are re-checked on every trigger, even when the static
        # check found a single candidate: the scene must show the failure the descriptor claims
        self._state_filtered = any(
            r.where is not None and reads_state(spec, r.where)
            for r in failure.roles
            if r.name in needed_roles(failure, self._needed)
        )
        self._candidates = self._candidate_assignments()
        self._probes = [Bundle(spec, self.task, plan, a, SCALAR) for a in self._candidates[:64]]
        self.requirements = self._union_requirements()
        self._groups: list[tuple[np.ndarray | None, Bundle]] = []
        self._bundles: dict[tuple, Bundle] = {}
        self._batched: bool | None = None
        self._trigger: Mapping | None = None
        self._stream: Any = None  # step(): the last state (or its view and potentials)
        self._needs_trigger = any(b.slots for b in self._probes) or bool(plan.deferred)
        self._ready = False
        if not self._needs_trigger:
            self._install(None)

    # ---- construction -------------------------------------------------------------------

    def _candidate_assignments(self) -> list[dict[str, str]]:
        """Every assignment the static check left open (one, unless roles were deferred)."""
        if not self.plan.deferred:
            return [dict(self._fixed)]
        grounder = Grounder(self.spec, self.task)
        solver = self._solver(grounder)
        return [dict(a) for a in solver.solve(self._needed).assignments] or [dict(self._fixed)]

    def _solver(self, grounder: Grounder) -> RoleSolver:
        return RoleSolver(grounder, self._failure, self.plan.pool, vocabulary(self.task).names)

    def _union_requirements(self) -> Requirements:
        reads = NO_REQUIREMENTS
        for bundle in self._probes:
            reads = reads | bundle.reads
        if self.plan.deferred:
            grounder = Grounder(self.spec, self.task)
            for a in self._candidates[:64]:
                for role in self._failure.roles:
                    if role.name not in a:
                        continue
                    for expr in (role.where, role.choose_by):
                        if expr is not None:
                            try:
                                reads = reads | grounder.bind(expr, a).reads
                            except GroundingError:  # a filter that cannot bind: no candidate
                                continue
        return reads

    # ---- trigger ------------------------------------------------------------------------

    def reset(self, trigger_state: Mapping | None = None) -> CompiledReward:
        """Start a recovery episode: measure normalizers, settle deferred roles, clear history."""
        if trigger_state is None:
            if self._needs_trigger:
                raise StateError(
                    "expected a trigger state: this reward has at_trigger normalizers or roles "
                    "that only the trigger state can decide"
                )
            self._install(None)
            return self
        self._install(trigger_state)
        return self

    def _bundle(self, assignment: dict[str, str], backend) -> Bundle:
        """The terms grounded in ``assignment``, built once per assignment and backend: a reset
        re-measures their trigger values and memories, it does not ground them again."""
        key = (tuple(sorted(assignment.items())), backend.batched)
        bundle = self._bundles.get(key)
        if bundle is None:
            if len(self._bundles) >= 256:
                self._bundles.clear()
            bundle = self._bundles[key] = Bundle(self.spec, self.task, self.plan, assignment,
                                                 backend)
        return bundle

    def _resolve(self, trigger_row: Mapping) -> dict[str, str]:
        if not self.plan.deferred and not self._state_filtered:
            return dict(self._fixed)
        grounder = Grounder(self.spec, self.task)
        result = self._solver(grounder).solve(self._needed, trigger_row)
        reasons = []
        for name in self._needed:
            r = result.roles.get(name)
            if r is not None and r.blocked_by:
                continue  # unfilled only because an earlier role is; that one is reported
            if r is None or r.status == "unfilled":
                reasons.append(Reason(
                    code="missing_role", field="$.entities", value=list(self.plan.pool),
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
            raise DescriptorError(Rejection(reasons=tuple(reasons), task=self.plan.task))
        return {n: r.value for n, r in result.roles.items()} | self._fixed

    def _install(self, trigger_state: Mapping | None, *, keep_history: bool = False) -> None:
        u0 = self.plan.start
        if trigger_state is None:
            bundle = self._bundle(self._fixed, SCALAR)
            for latch in bundle.latches:
                latch.seen = False
            self._groups = [(None, bundle)]
            self._batched = None
            self._stream = None
            self._u = u0
            self.penalties.reset()
            self._ready = True
            return
        batched = is_batched(trigger_state)
        if not batched:
            assignment = self._resolve(trigger_state)
            bundle = self._bundle(assignment, SCALAR)
            bundle.measure(trigger_state, batched=False)
            self._u = bundle.start(make_view(trigger_state, bundle.keys, False), u0)
            self._groups = [(None, bundle)]
        else:
            rows: dict[tuple, list[int]] = {}
            if not self.plan.deferred and self._state_filtered:
                self._check_filters_batched(trigger_state)  # vectorized: one pass for N rows
                rows[tuple(sorted(self._fixed.items()))] = []
            elif self.plan.deferred:
                for i in range(batch_len(trigger_state)):
                    assignment = self._resolve(state_row(trigger_state, i))
                    rows.setdefault(tuple(sorted(assignment.items())), []).append(i)
            else:
                rows[tuple(sorted(self._fixed.items()))] = []
            self._groups = []
            n = batch_len(trigger_state)
            self._u = np.full(n, u0, dtype=np.int64)
            for key, idx in rows.items():
                bundle = self._bundle(dict(key), ARRAY)
                index = np.asarray(idx, dtype=np.intp)
                sub = trigger_state if len(rows) == 1 else take_rows(trigger_state, index)
                bundle.measure(sub, batched=True)
                size = n if len(rows) == 1 else len(index)
                start = bundle.start(make_view(sub, bundle.keys, True), u0, size)
                if len(rows) == 1:
                    self._u = start
                else:
                    self._u[index] = start
                self._groups.append((None if len(rows) == 1 else index, bundle))
        self._batched = batched
        self._trigger = trigger_state if batched else None
        self._stream = trigger_state
        if not keep_history:
            self.penalties.reset()
        self._ready = True

    def _check_filters_batched(self, trigger_state: Mapping) -> None:
        """Statically resolved roles whose filters read state, checked on every batch row at once.

        A row whose scene does not satisfy a filter rejects exactly as a single trigger would.
        """
        grounder = Grounder(self.spec, self.task, ARRAY)
        ok = None
        for name in needed_roles(self._failure, self._needed):
            role = self._failure.role(name)
            if role is None or role.where is None or not reads_state(self.spec, role.where):
                continue
            bound = grounder.bind(role.where, self._fixed)
            view = make_view(trigger_state, bound.reads.keys, True)
            for slot in bound.triggers:
                slot.measure(view)
            verdict = np.asarray(bound.fn(view), dtype=bool)
            ok = verdict if ok is None else ok & verdict
        if ok is not None and not bool(np.all(ok)):
            bad = int(np.flatnonzero(~ok)[0])
            self._resolve(state_row(trigger_state, bad))  # raises the rejection for that row

    @property
    def bindings(self) -> list[dict[str, str]]:
        """The role assignment(s) in force (one per group of batch rows)."""
        return [dict(b.assignment) for _, b in self._groups]

    # ---- evaluation ---------------------------------------------------------------------

    def __call__(self, state: Mapping, action=None, next_state: Mapping | None = None) -> RewardOutput:
        if not self._ready:
            raise StateError("expected reset(trigger_state) before the first step, found none")
        if next_state is None:
            raise StateError("expected a next state: the reward is a potential difference")
        batched = is_batched(state)
        if self._batched is not None and batched != self._batched:
            raise StateError(
                f"expected a {'batched' if self._batched else 'single'} state, as at reset, "
                f"found a {'batched' if batched else 'single'} one"
            )
        if batched:
            return self._evaluate_batch(state, action, next_state)
        return self._evaluate_single(state, action, next_state)

    def _evaluate_single(self, state, action, next_state) -> RewardOutput:
        bundle = self._single_bundle()
        view = make_view(state, bundle.keys, False)
        next_view = make_view(next_state, bundle.keys, False)
        return self._single(bundle, view, self._potentials(bundle, view), action, next_view,
                            self._potentials(bundle, next_view))

    def _single_bundle(self) -> Bundle:
        bundle = self._groups[0][1]
        if bundle.backend is not SCALAR:
            raise StateError("expected a batched state: the reward was reset with a batch")
        return bundle

    @staticmethod
    def _potentials(bundle: Bundle, view: dict) -> list[float]:
        try:
            return bundle.potentials(view)
        except KeyError as exc:  # a view missing a key the reward reads (make_view checks states)
            raise StateError(f"expected {exc.args[0]!r} in the state view, found none") from None

    def _single(self, bundle: Bundle, view: dict, phis: list[float], action, next_view: dict,
                next_phis: list[float]) -> RewardOutput:
        u = self._u
        names = self.stage_names
        nu = bundle.advance(u, next_view) if names and bundle.advances else u
        gates = bundle.gates(u, view)
        total = 0.0
        if self.variant == "potential":
            ngates = bundle.gates(nu, next_view)
            shares = _shares(bundle, u, gates, phis)
            nshares = _shares(bundle, nu, ngates, next_phis)
            sanitize, gamma = SCALAR.sanitize, self.gamma
            contributions = [sanitize(gamma * nc - c) for c, nc in zip(shares, nshares)]
            for contribution in contributions:
                total += contribution
            staged = gamma * nu - u if names else 0.0
            rank, nrank = (u, nu) if names else (0, 0)
            potential = (rank + sum(shares), nrank + sum(nshares))
        else:
            potential = None
            contributions = [g * (nphi - phi) for g, phi, nphi in zip(gates, phis, next_phis)]
            for contribution in contributions:
                total += contribution
            staged = self._paid[nu] - self._paid[u] if names else 0.0
        total += staged
        if bundle.latches:
            bundle.remember(next_view)
        self._u = nu
        penalties = None if action is None else self.penalties.single(action)
        if penalties is not None:
            for value in penalties:
                total -= value
        return RewardOutput.packed(
            SCALAR.sanitize(total), bundle.names, phis, next_phis, gates, contributions,
            penalties, names[u] if names else None, names[nu] if names else None, staged,
            potential)

    def _stage_name(self, u):
        if not self.stage_names:
            return None
        if isinstance(u, np.ndarray):
            return u.copy()
        return self.stage_names[u]

    @property
    def stage(self):
        """The tracked stage now: its name (a single state), one index into ``stage_names``
        per row (a batch), or None when this variant tracks no stage (M2, M3)."""
        return self._stage_name(self._u)

    def step(self, action, next_state: Mapping) -> RewardOutput:
        """R(s, a_r, s') where s is the state of the last :meth:`reset` or :meth:`step`.

        The streaming form a control loop wants: each state is read once, and its potentials,
        computed as s', are reused as s on the next step. Equal to ``reward(s, a_r, s')``.
        """
        if not self._ready or self._stream is None:
            raise StateError("expected reset(trigger_state) before step(), found none")
        if self._batched:
            out = self(self._stream, action, next_state)
            self._stream = next_state
            return out
        bundle = self._single_bundle()
        return self._step_single(bundle, action, make_view(next_state, bundle.keys, False))

    def step_view(self, action, next_view: dict) -> RewardOutput:
        """:meth:`step` on a single state already in the engine's flat view form
        (``make_view``: ``("pos", e) -> (x, y, z)`` floats, numbers, bools), as an adapter's
        ``view`` gives it: the wrappers' per-step path, which skips building and re-reading the
        nested state. The view may hold more keys than the reward reads."""
        if not self._ready or self._stream is None:
            raise StateError("expected reset(trigger_state) before step(), found none")
        if self._batched:
            raise StateError("expected a batched state for a reward reset with a batch, "
                             "found a single state's view")
        bundle = self._single_bundle()
        stream = self._stream
        if stream.__class__ is not tuple:
            view = make_view(stream, bundle.keys, False)
            stream = (view, self._potentials(bundle, view))
        next_phis = self._potentials(bundle, next_view)
        out = self._single(bundle, stream[0], stream[1], action, next_view, next_phis)
        self._stream = (next_view, next_phis)
        return out

    def _step_single(self, bundle: Bundle, action, next_view: dict) -> RewardOutput:
        stream = self._stream
        if stream.__class__ is not tuple:
            view = make_view(stream, bundle.keys, False)
            stream = (view, self._potentials(bundle, view))
        view, phis = stream
        next_phis = self._potentials(bundle, next_view)
        out = self._single(bundle, view, phis, action, next_view, next_phis)
        self._stream = (next_view, next_phis)
        return out

    def _evaluate_batch(self, state, action, next_state) -> RewardOutput:
        n = batch_len(state)
        potential = self.variant == "potential"
        ops = ARRAY
        names = [t.name for t in self.plan.terms]
        fields: dict[str, dict[str, np.ndarray]] = {k: {} for k in TERM_FIELDS}
        total = np.zeros(n)
        u_all = self._u
        nu_all = u_all.copy()
        staged_all = np.zeros(n)
        phi_all, nphi_all = (np.zeros(n), np.zeros(n)) if potential else (None, None)
        for index, bundle in self._groups:
            if bundle.backend is not ARRAY:
                raise StateError("expected a single state: the reward was reset with one")
            sub_s = state if index is None else take_rows(state, index)
            sub_n = next_state if index is None else take_rows(next_state, index)
            view, next_view = make_view(sub_s, bundle.keys, True), make_view(sub_n, bundle.keys, True)
            size = n if index is None else len(index)
            u = u_all if index is None else u_all[index]
            nu = bundle.advance(u, next_view) if self.stage_names else u
            phis = [full_rows(ops.sanitize(t.phi.fn(view)), size) for t in bundle.terms]
            nphis = [full_rows(ops.sanitize(t.phi.fn(next_view)), size) for t in bundle.terms]
            gates = [bundle.gate(t, u, view, size) for t in bundle.terms]
            sub_total = np.zeros(size)
            if potential:
                ngates = [bundle.gate(t, nu, next_view, size) for t in bundle.terms]
                shares = _shares(bundle, u, gates, phis, size)
                nshares = _shares(bundle, nu, ngates, nphis, size)
                contributions = [ops.sanitize(self.gamma * nc - c) for c, nc in zip(shares, nshares)]
                rank, nrank = (u, nu) if self.stage_names else (np.zeros(size), np.zeros(size))
                sub_phi, sub_nphi = rank + _sum(shares, size), nrank + _sum(nshares, size)
                if index is None:
                    phi_all, nphi_all = sub_phi, sub_nphi
                else:
                    phi_all[index], nphi_all[index] = sub_phi, sub_nphi
            else:
                contributions = [g * (nphi - phi) for g, phi, nphi in zip(gates, phis, nphis)]
            for t, phi, nphi, gate, contribution in zip(bundle.terms, phis, nphis, gates,
                                                         contributions):
                sub_total = sub_total + contribution
                for key, value in (("phi", phi), ("next_phi", nphi), ("delta", nphi - phi),
                                   ("gate", gate), ("contribution", contribution)):
                    if index is None:
                        fields[key][t.name] = value
                    else:
                        fields[key].setdefault(t.name, np.zeros(n))[index] = value
            if not self.stage_names:
                staged = np.zeros(size)
            elif potential:
                staged = self.gamma * nu - u
            else:
                staged = self._paid_rows[nu] - self._paid_rows[u]
            sub_total = sub_total + staged
            bundle.remember(next_view)
            if index is None:
                total, nu_all, staged_all = sub_total, nu, staged
            else:
                total[index], nu_all[index], staged_all[index] = sub_total, nu, staged
        self._u = nu_all
        terms = {nm: TermValue(*(fields[k][nm] for k in TERM_FIELDS)) for nm in names}
        penalties = self.penalties(action, batched=True, n=n)
        for value in penalties.values():
            total = total - value
        return RewardOutput(total=ops.sanitize(total), terms=terms, penalties=penalties,
                            stage=self._stage_name(u_all), next_stage=self._stage_name(nu_all),
                            stage_reward=staged_all,
                            potential=(phi_all, nphi_all) if potential else None)

    def reset_rows(self, rows, trigger_state: Mapping) -> None:
        """Re-trigger some rows of a batched reward (sub-envs of a vector env that reset).

        ``trigger_state`` is the current batch; only ``rows`` take their trigger from it. The
        other rows keep the trigger they had (same roles, same normalizers) and their action
        history, so a sub-env's reset never changes another sub-env's reward.
        """
        if not self._batched or self._trigger is None:
            raise StateError("expected a batched reward reset with a batch, found a single one")
        rows = np.asarray(rows, dtype=np.intp)
        merged = merge_rows(self._trigger, trigger_state, rows)
        stream = self._stream
        stage, latches = self._u.copy(), self._latch_rows()
        self._install(merged, keep_history=True)
        keep = np.ones(len(self._u), dtype=bool)
        keep[rows] = False
        self._u = np.where(keep, stage, self._u)
        self._restore_latch_rows(latches, keep)
        self._stream = merge_rows(stream, trigger_state, rows) if isinstance(stream, Mapping) else stream
        self.penalties.reset_rows(rows)

    def _latch_rows(self) -> list[np.ndarray]:
        """Each latch's memory over the whole batch (slots in bundle order)."""
        n = len(self._u)
        out: list[np.ndarray] = []
        for index, bundle in self._groups:
            for i, latch in enumerate(bundle.latches):
                if i == len(out):
                    out.append(np.zeros(n, dtype=bool))
                if index is None:
                    out[i] = np.asarray(latch.seen, dtype=bool).copy()
                else:
                    out[i][index] = latch.seen
        return out

    def _restore_latch_rows(self, saved: list[np.ndarray], keep: np.ndarray) -> None:
        for index, bundle in self._groups:
            for i, latch in enumerate(bundle.latches[: len(saved)]):
                rows = slice(None) if index is None else index
                latch.seen = np.where(keep[rows], saved[i][rows], latch.seen)


def _shares(bundle: Bundle, u, gates, phis, size: int | None = None) -> list:
    """Each term's share of progress within stage ``u`` (potential variant): its gated
    potential clipped to [0, 1], over the number of terms on in that stage; 0 when off."""
    stages = bundle.stages
    if size is None:
        if stages and u >= stages:
            return [0.0] * len(phis)
        on = [not (t.gates and t.gates[u] is OFF) for t in bundle.terms]
        count = sum(on)
        return [min(max(g * phi, 0.0), 1.0) / count if o else 0.0
                for o, g, phi in zip(on, gates, phis)]
    live = u < stages if stages else np.ones(size, dtype=bool)
    on = [live & (_on_rows(t, u, stages) if t.gates else True) for t in bundle.terms]
    count = np.zeros(size)
    for o in on:
        count = count + o
    safe = np.maximum(count, 1.0)
    return [np.where(o, np.minimum(np.maximum(g * phi, 0.0), 1.0) / safe, 0.0)
            for o, g, phi in zip(on, gates, phis)]


def _sum(values: list, size: int) -> np.ndarray:
    """Sum in list order (the scalar path's order, so a row equals its single evaluation)."""
    total = np.zeros(size)
    for v in values:
        total = total + v
    return total


def _on_rows(term, u: np.ndarray, stages: int) -> np.ndarray:
    off = np.array([g is OFF for g in term.gates] + [True], dtype=bool)
    return ~off[np.minimum(u, stages)]


def _completion_roles(failure: ir.FailureDecl, plan: Plan) -> set[str]:
    """The roles the tracked completions name (they must be settled like the terms' roles)."""
    if not plan.completions:
        return set()
    from recospec.lang.analysis import referenced_names

    roles = {r.name for r in failure.roles}
    return {n for c in plan.completions if c is not None for n in referenced_names(c) & roles}
