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

from recospec.compiler.plan import Plan
from recospec.compiler.roles import RoleSolver, needed_roles
from recospec.compiler.vocabulary import vocabulary
from recospec.engine.backends import ARRAY, SCALAR
from recospec.engine.bound import GroundingError
from recospec.engine.closures import Grounder
from recospec.engine.requirements import NO_REQUIREMENTS, Requirements
from recospec.engine.state import (
    array_backend,
    batch_len,
    first_leaf,
    host_action,
    is_batched,
    make_view,
    merge_rows,
    state_row,
    take_rows,
    tensor_of,
    to_host,
)
from recospec.errors import StateError, UsageError
from recospec.lang import ir
from recospec.lang.analysis import reads_state
from recospec.reward import batch, single
from recospec.reward.bundle import Bundle
from recospec.reward.output import RewardOutput
from recospec.reward.penalties import ActionPenalties
from recospec.reward.trigger import check_filters_batched, resolve_roles

BACKENDS = ("auto", "numpy", "torch")


class CompiledReward:
    """A reward compiled from a spec and a descriptor. Call it as ``reward(s, a_r, s')``."""

    def __init__(self, spec: ir.Spec, plan: Plan, *, backend: str = "auto", device: Any = None):
        if backend not in BACKENDS:
            raise UsageError(f"expected a backend in {', '.join(BACKENDS)}, found {backend!r}")
        self.backend = backend  # batches: "auto" (torch for tensor states), "numpy" or "torch"
        self.device = device  # torch: where the reward's tensors live (default: the state's)
        self._xp: Any = ARRAY
        self._device: Any = None
        # a batch of CPU tensors under backend="auto" is computed by numpy on zero-copy views
        # of the tensors and given back as tensors (docs/compiler.md, "Backends")
        self._host = False
        self._paid_tables: dict = {}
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
        self._groups: list[tuple[Any, Bundle]] = []  # (rows or None for all, bundle)
        # the probes are the single-state bundles of their assignments: not bound again
        self._bundles: dict[tuple, Bundle] = {
            (tuple(sorted(a.items())), SCALAR.name): b for a, b in zip(self._candidates, self._probes)}
        self._batched: bool | None = None
        self._trigger: Mapping | None = None
        self._stream: Any = None  # step(): the last state (or its view and potentials)
        self._needs_trigger = any(b.slots for b in self._probes) or bool(plan.deferred)
        self._ready = False
        if not self._needs_trigger:
            self._install(None)

    def __deepcopy__(self, memo) -> CompiledReward:
        """The same reward, built anew and not yet reset (as ``env.spec.make()`` wants for a new
        env): its functions hold their own at_trigger slots and memories, where a field-by-field
        copy would share the generated functions, and with them the original's slots."""
        return CompiledReward(self.spec, self.plan, backend=self.backend, device=self.device)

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
        key = (tuple(sorted(assignment.items())), backend.name)
        bundle = self._bundles.get(key)
        if bundle is None:
            if len(self._bundles) >= 256:
                self._bundles.clear()
            bundle = self._bundles[key] = Bundle(self.spec, self.task, self.plan, assignment,
                                                 backend)
        return bundle

    def _resolve(self, trigger_row: Mapping) -> dict[str, str]:
        return resolve_roles(self, trigger_row)

    def _install(self, trigger_state: Mapping | None, *, keep_history: bool = False) -> None:
        u0 = self.plan.start
        if not keep_history:
            self._host = False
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
            if not keep_history:  # a re-trigger of some rows keeps the backend of the reset
                self._xp = self._array_backend(trigger_state)
            xp = self._xp
            if self._host:
                trigger_state = to_host(trigger_state)
            with xp.quiet():  # non-finite values are values, as on the scalar path
                self._install_batch(trigger_state, xp, u0)
        self._batched = batched
        self._trigger = trigger_state if batched else None
        self._stream = trigger_state
        if not keep_history:
            self.penalties.reset()
        self._ready = True

    def _install_batch(self, trigger_state: Mapping, xp, u0: int) -> None:
        """Settle, measure and start every group of rows of a batched trigger."""
        rows: dict[tuple, list[int]] = {}
        if not self.plan.deferred and self._state_filtered:
            self._check_filters_batched(trigger_state)  # vectorized: one pass for N rows
            rows[tuple(sorted(self._fixed.items()))] = []
        elif self.plan.deferred:
            host = to_host(trigger_state)  # one copy of a device batch, then rows
            for i in range(batch_len(host)):
                assignment = self._resolve(state_row(host, i))
                rows.setdefault(tuple(sorted(assignment.items())), []).append(i)
        else:
            rows[tuple(sorted(self._fixed.items()))] = []
        self._groups = []
        n = batch_len(trigger_state)
        like = self._device
        self._u = xp.stages(n, u0, like)
        for key, idx in rows.items():
            bundle = self._bundle(dict(key), xp)
            index = xp.index(idx, like)
            sub = trigger_state if len(rows) == 1 else take_rows(trigger_state, index)
            bundle.measure(sub, batched=True, device=like)
            size = n if len(rows) == 1 else len(idx)
            view = make_view(sub, bundle.keys, True, xp, like)
            start = bundle.start(view, u0, size, like)
            if len(rows) == 1:
                self._u = start
            else:
                self._u[index] = start
            self._groups.append((None if len(rows) == 1 else index, bundle))

    def _array_backend(self, state: Mapping):
        """The batched backend: from the trigger state's values (``backend="auto"``) or as
        chosen; for torch, also where the reward's tensors live."""
        if self.backend == "numpy":
            self._device = None
            return ARRAY
        if self.backend == "auto" and array_backend(state) is ARRAY:
            self._device = None
            return ARRAY
        from recospec.engine.torch_backend import TORCH, is_tensor, on_cpu

        leaf = first_leaf(state)
        self._device = self.device if self.device is not None else (
            leaf.device if is_tensor(leaf) else None)
        if self.backend == "auto" and on_cpu(self._device):
            # torch's CPU kernels are 2-5x numpy's time on these small elementwise operations
            # (benchmarks/bench_torch.py); numpy reads CPU tensors without a copy
            self._host, self._device = True, None
            return ARRAY
        return TORCH

    @property
    def io_backend(self):
        """The backend of the batches this reward takes and gives: torch for tensors (also when
        numpy computes them on the host), else numpy; the vector wrapper keeps its masks in it."""
        if self._host:
            from recospec.engine.torch_backend import TORCH

            return TORCH
        return self._xp

    @property
    def io_device(self):
        """Where the batches this reward gives live (None: numpy, or CPU tensors)."""
        return None if self._host else self._device

    def _paid_table(self, xp, like):
        """What M4 has paid before each stage, as a lookup table of the backend (per device)."""
        key = (xp.name, str(like))
        table = self._paid_tables.get(key)
        if table is None:
            table = self._paid_tables[key] = xp.table(self._paid, "float", like)
        return table

    def _check_filters_batched(self, trigger_state: Mapping) -> None:
        check_filters_batched(self, trigger_state)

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
            if self._host:
                self._check_batch(state, next_state)
                out = batch.evaluate(self, to_host(state), host_action(action),
                                     to_host(next_state))[0]
                return out.map_arrays(tensor_of)
            return self._evaluate_batch(state, action, next_state)
        return self._evaluate_single(state, action, next_state)

    def _evaluate_single(self, state, action, next_state) -> RewardOutput:
        bundle = self._single_bundle()
        view = make_view(state, bundle.keys, False)
        next_view = make_view(next_state, bundle.keys, False)
        return single.evaluate(self, bundle, view, single.potentials(bundle, view), action, next_view,
                            single.potentials(bundle, next_view))

    def _single_bundle(self) -> Bundle:
        bundle = self._groups[0][1]
        if bundle.backend is not SCALAR:
            raise StateError("expected a batched state: the reward was reset with a batch")
        return bundle

    def _stage_name(self, u):
        if not self.stage_names:
            return None
        if self._batched:
            return tensor_of(self._xp.copy(u)) if self._host else self._xp.copy(u)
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
            stream = self._stream
            state, cached = stream if isinstance(stream, tuple) else (stream, None)
            self._check_batch(state, next_state)
            if self._host:
                next_state = to_host(next_state)
                out, views = batch.evaluate(self, state, host_action(action), next_state, cached)
                out = out.map_arrays(tensor_of)
            else:
                out, views = batch.evaluate(self, state, action, next_state, cached)
            self._stream = (next_state, views) if views is not None else next_state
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
            stream = (view, single.potentials(bundle, view))
        next_phis = single.potentials(bundle, next_view)
        out = single.evaluate(self, bundle, stream[0], stream[1], action, next_view, next_phis)
        self._stream = (next_view, next_phis)
        return out

    def _step_single(self, bundle: Bundle, action, next_view: dict) -> RewardOutput:
        stream = self._stream
        if stream.__class__ is not tuple:
            view = make_view(stream, bundle.keys, False)
            stream = (view, single.potentials(bundle, view))
        view, phis = stream
        next_phis = single.potentials(bundle, next_view)
        out = single.evaluate(self, bundle, view, phis, action, next_view, next_phis)
        self._stream = (next_view, next_phis)
        return out

    def _evaluate_batch(self, state, action, next_state) -> RewardOutput:
        self._check_batch(state, next_state)
        return batch.evaluate(self, state, action, next_state)[0]

    def _check_batch(self, state, next_state) -> None:
        if (self.backend == "auto" and (self._host or self._xp is not ARRAY)
                and array_backend(next_state) is ARRAY):
            raise StateError("expected a state of torch tensors, as at reset, found numpy "
                             "values (pass backend='torch' to read them as tensors)")

    def reset_rows(self, rows, trigger_state: Mapping) -> None:
        """Re-trigger some rows of a batched reward (sub-envs of a vector env that reset).

        ``trigger_state`` is the current batch; only ``rows`` take their trigger from it. The
        other rows keep the trigger they had (same roles, same normalizers) and their action
        history, so a sub-env's reset never changes another sub-env's reward.
        """
        if not self._batched or self._trigger is None:
            raise StateError("expected a batched reward reset with a batch, found a single one")
        xp = self._xp
        if self._host:
            trigger_state, rows = to_host(trigger_state), host_action(rows)
        rows = xp.index(rows, self._device)
        merged = merge_rows(self._trigger, trigger_state, rows)
        stream = self._stream
        state = stream[0] if isinstance(stream, tuple) else stream
        stage, latches = xp.copy(self._u), batch.latch_rows(self)
        self._install(merged, keep_history=True)
        keep = xp.bools(xp.ones(len(self._u), self._device))
        keep[rows] = False
        self._u = xp.where(keep, stage, self._u)
        batch.restore_latch_rows(self, latches, keep)
        # the re-triggered rows' potentials change with their trigger: nothing cached is kept
        self._stream = merge_rows(state, trigger_state, rows) if isinstance(state, Mapping) else state
        self.penalties.reset_rows(rows, xp)


def _completion_roles(failure: ir.FailureDecl, plan: Plan) -> set[str]:
    """The roles the tracked completions name (they must be settled like the terms' roles)."""
    if not plan.completions:
        return set()
    from recospec.lang.analysis import referenced_names

    roles = {r.name for r in failure.roles}
    return {n for c in plan.completions if c is not None for n in referenced_names(c) & roles}
