"""Algorithm 1 made precise: a descriptor and a task's IR -> a reward plan, or a rejection.

The compiler is deterministic and conservative (design.md section 3): it never guesses beyond
declared aliases, never synthesizes a fallback reward, and collects every reason it can find
before it rejects. Its output, a :class:`Plan`, is data: the normalized labels, the resolved
pool, the role assignment, and per selected component its binding and gate. ``recospec.reward``
turns a plan into an executable :class:`~recospec.reward.CompiledReward`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from recospec.compiler.binding_memo import BINDINGS, BoundReward, binding_key
from recospec.compiler.fingerprint import plan_fingerprint
from recospec.compiler.hints import closest_entities, role_hint
from recospec.compiler.plan import CheckResult, Plan, StageGate, TermPlan, check_gamma
from recospec.compiler.roles import RoleResult, RoleSolver
from recospec.compiler.stages import completion_roles, stage_gates, tracked_stages
from recospec.compiler.vocabulary import Vocabulary, vocabulary
from recospec.descriptor.reading import Descriptor, read_partial
from recospec.descriptor.rejection import (
    MAX_REASONS_PER_CODE,
    Reason,
    Rejection,
    dedupe_reasons,
    with_unlisted,
)
from recospec.engine.closures import Grounder
from recospec.errors import UsageError
from recospec.lang import ir
from recospec.lang.labels import normalize_label

Variant = Literal["M2", "M3", "M4", "potential"]
VARIANTS: tuple[str, ...] = ("M2", "M3", "M4", "potential")


# ---- the vocabulary of a task (cached per spec) -----------------------------------------------


# ---- Algorithm 1 ------------------------------------------------------------------------------


def check(
    spec: ir.Spec,
    descriptor: Descriptor | Mapping[str, Any] | str | bytes,
    *,
    variant: str = "M4",
    gamma: float = 0.99,
) -> CheckResult:
    """Validate and ground a descriptor statically; never raises on bad descriptor input.

    Roles whose filters read the simulator state stay deferred here: settling them on a trigger
    state is the reward's business (:func:`recospec.reward.settle.settle`).
    """
    if isinstance(descriptor, Descriptor):
        desc, reasons, valid = descriptor, [], {}
    else:
        desc, reasons, valid = read_partial(descriptor)
    return check_read(spec, desc, reasons, valid, variant=variant, gamma=gamma)


def check_read(spec: ir.Spec, desc: Descriptor | None, reasons: list[Reason], valid: dict,
               *, variant: str = "M4", gamma: float = 0.99) -> CheckResult:
    """:func:`check` on what :func:`recospec.descriptor.reading.read_partial` made of a
    descriptor (a caller that read it already need not read a megabyte twice)."""
    if variant not in VARIANTS:
        raise UsageError(f"expected a variant in {', '.join(VARIANTS)}, found {variant!r}")
    gamma = check_gamma(gamma)
    if desc is None:
        if valid and all(r.code == "schema" for r in reasons):
            # go on with the fields that are fine, so every reason is reported at once
            partial = _Compilation(spec, _Partial(**valid), variant, gamma)
            partial.reasons = list(reasons)
            return partial.run()
        return CheckResult(None, Rejection(reasons=tuple(reasons)))
    return _Compilation(spec, desc, variant, gamma).run()


@dataclass(frozen=True)
class _Partial:
    """The valid fields of a descriptor with schema errors elsewhere (never accepted)."""

    task: str | None = None
    failure: str | None = None
    stage: str | None = None
    entities: tuple[str, ...] | None = None
    confidence: float | None = None
    reward_mask: tuple | None = None


class _Compilation:
    def __init__(self, spec: ir.Spec, desc: Descriptor, variant: str, gamma: float):
        self.spec = spec
        self.desc = desc
        self.variant = variant
        self.gamma = gamma
        self.reasons: list[Reason] = []
        self._memo: BoundReward | None = None
        self.notes: list[str] = []
        self.listed: dict[str, int] = {}  # reasons of each code in self.reasons
        self.unlisted: dict[str, list[str]] = {}  # code -> fields past MAX_REASONS_PER_CODE

    def room(self, code: str) -> bool:
        """Whether another reason of ``code`` is listed (past the cap it is only counted)."""
        return self.listed.get(code, 0) < MAX_REASONS_PER_CODE

    def reject(self, code: str, field: str, value: Any, message: str, hint: str | None = None):
        if not self.room(code):
            self.unlisted.setdefault(code, []).append(field)
            return
        self.listed[code] = self.listed.get(code, 0) + 1
        self.reasons.append(Reason(code=code, field=field, value=value, message=message, hint=hint))

    def rejection(self, task: str | None = None) -> Rejection:
        return Rejection(reasons=with_unlisted(self.reasons, self.unlisted), task=task)

    def run(self) -> CheckResult:
        task = self.find_task()
        if task is None:
            desc = self.desc if isinstance(self.desc, Descriptor) else None
            return CheckResult(None, self.rejection(), desc)
        vocab = vocabulary(task)
        d = self.desc
        failure = self.find_failure(task, vocab) if d.failure is not None else None
        stage = self.find_stage(task, vocab, failure) if d.stage is not None else None
        if d.confidence is not None:
            self.check_confidence(task)
        mask = self.check_mask(task) if d.reward_mask is not None else None
        labels, pool = self.resolve_entities(task, vocab) if d.entities is not None else ({}, ())
        terms: tuple[TermPlan, ...] = ()
        roles: dict[str, RoleResult] = {}
        stages: tuple[str, ...] = ()
        completions: tuple = ()
        pays: tuple[float, ...] = ()
        complete = isinstance(d, Descriptor)
        if failure is not None and stage is not None and mask is not None and (
            complete or d.entities is not None
        ):
            roles, terms, stages, completions, pays = self.bound_reward(
                task, failure, stage, mask, pool, labels, vocab)
        if self.reasons or not complete:
            desc = self.desc if complete else None
            return CheckResult(None, self.rejection(task.name), desc)
        plan = Plan(
            task=task.name,
            failure=failure.name,
            stage=stage,
            variant=self.variant,
            gamma=self.gamma,
            mask=mask,
            components=task.component_names,
            labels=labels,
            pool=pool,
            roles=roles,
            terms=terms,
            regularization=task.regularizers(),
            confidence=self.desc.confidence,
            stages=stages,
            completions=completions,
            pays=pays,
            notes=tuple(self.notes),
        )
        # the plan is this compilation's own until returned: it gets its fingerprint in place
        memo = self._memo
        if memo is not None and memo.fingerprint is None:
            memo.fingerprint = plan_fingerprint(self.spec, plan)
        fingerprint = memo.fingerprint if memo is not None else plan_fingerprint(self.spec, plan)
        object.__setattr__(plan, "fingerprint", fingerprint)
        return CheckResult(plan, None, self.desc)

    # steps 5-8 as one pure function of their inputs, remembered (compiler/binding_memo.py)
    def bound_reward(self, task, failure, stage, mask, pool, labels, vocab):
        key = binding_key(self.desc, task, failure, stage, self.variant, self.gamma)
        memo = BINDINGS.get(self.spec, key) if not self.reasons else None
        if memo is not None:
            self.reasons, self.unlisted = list(memo.reasons), dict(memo.unlisted)
            self.notes += memo.notes
            self._memo = memo
            roles, *rest = memo.result
            return (dict(roles), *rest)  # a plan's own dict, as a fresh compilation gives
        before, notes = bool(self.reasons), len(self.notes)
        roles, terms = self.bind_terms(task, failure, stage, mask, pool, labels, vocab)
        result = (roles, terms, *self.stage_machine(failure, stage))
        if not before:  # a memo replays reasons only where bind_terms made them all
            self._memo = BINDINGS.put(self.spec, key, BoundReward(
                result, tuple(self.reasons), dict(self.unlisted), tuple(self.notes[notes:])))
        return result

    # step 0: the task
    def find_task(self) -> ir.TaskDecl | None:
        tasks = self.spec.tasks
        name = self.desc.task
        if name is None:
            if len(tasks) == 1:
                return next(iter(tasks.values()))
            self.reject(
                "unknown_task", "$.task", None,
                f"expected a task name (the spec holds {len(tasks)} tasks: "
                f"{', '.join(tasks) or 'none'}), found none",
                "add \"task\" to the descriptor",
            )
            return None
        by_norm = {normalize_label(t): t for t in tasks}
        found = by_norm.get(normalize_label(name))
        if found is None:
            self.reject(
                "unknown_task", "$.task", name,
                f"expected one of the spec's tasks ({', '.join(tasks) or 'none'}), found {name!r}",
                "pass the spec that defines this task with --spec",
            )
            return None
        return tasks[found]

    # steps 2-3: labels, catalog, stage
    def find_failure(self, task: ir.TaskDecl, vocab: Vocabulary) -> ir.FailureDecl | None:
        label = self.desc.failure
        name = vocab.failures.get(normalize_label(label))
        if name is None:
            self.reject(
                "unknown_failure", "$.failure", label,
                f"expected a failure of task '{task.name}' "
                f"({', '.join(f.name for f in task.failures)}), found {label!r}",
                "use a category of the task's failure catalog or one of its aliases",
            )
            return None
        return task.failure(name)

    def find_stage(self, task: ir.TaskDecl, vocab: Vocabulary, failure: ir.FailureDecl | None):
        label = self.desc.stage
        name = vocab.stages.get(normalize_label(label))
        if name is None:
            self.reject(
                "unknown_stage", "$.stage", label,
                f"expected a stage of task '{task.name}' "
                f"({', '.join(s.name for s in task.stages)}), found {label!r}",
                "use a stage of the task's vocabulary or one of its aliases",
            )
            return None
        if failure is not None and failure.stages:
            allowed = [s.name for s in failure.stages]
            if name not in allowed:
                self.reject(
                    "unknown_stage", "$.stage", label,
                    f"expected a stage allowed for failure '{failure.name}' "
                    f"({', '.join(allowed)}), found '{name}'",
                    "this failure cannot be in that stage; check the category or the stage",
                )
                return None
        return name

    def check_confidence(self, task: ir.TaskDecl) -> None:
        threshold = task.min_confidence if task.min_confidence is not None else 0.0
        rho = self.desc.confidence
        if rho < threshold:
            self.reject(
                "low_confidence", "$.confidence", rho,
                f"expected a confidence of at least {threshold:g}, found {rho:g}",
                "the detector is unsure; the base policy keeps acting",
            )

    def check_mask(self, task: ir.TaskDecl) -> tuple[int, ...] | None:
        raw = self.desc.reward_mask
        k = len(task.components)
        ok = True
        if len(raw) != k:
            self.reject(
                "mask_length", "$.reward_mask", list(raw),
                f"expected {k} entries ({', '.join(task.component_names)}), found {len(raw)}",
                "one 0/1 entry per component, in the task's component order",
            )
            ok = False
        values = []
        for i, v in enumerate(raw):
            if isinstance(v, bool) or v == 0 or v == 1:
                values.append(int(v))
            else:
                self.reject(
                    "mask_not_binary", f"$.reward_mask[{i}]", v,
                    f"expected 0 or 1, found {v!r}",
                    "the mask selects components; it does not weight them",
                )
                ok = False
        return tuple(values) if ok else None

    # step 4: entities
    def resolve_entities(self, task: ir.TaskDecl, vocab: Vocabulary):
        labels: dict[str, tuple[str, ...]] = {}
        pool: set[str] = set()
        for i, label in enumerate(self.desc.entities):
            found = vocab.entities.get(normalize_label(label))
            if not found:
                self.reject(
                    "unresolved_entity", f"$.entities[{i}]", label,
                    f"expected an entity of task '{task.name}', found {label!r}",
                    closest_entities(vocab, label) if self.room("unresolved_entity") else None,
                )
                continue
            labels[label] = found
            pool.update(found)
        ordered = tuple(sorted(pool, key=lambda e: vocab.order.get(e, 1 << 30)))
        return labels, ordered

    # steps 5-7: roles, bindings, gates
    def bind_terms(self, task, failure, stage, mask, pool, labels, vocab):
        task_mask = task.mask.vector if task.mask is not None else None
        if self.variant == "M2":
            if task_mask is None:
                self.reject(
                    "empty_reward", "$", None,
                    f"expected a task-level mask for variant M2 in task '{task.name}', found none",
                    "declare `mask ...` in the task",
                )
                return {}, ()
            selection = task_mask
        else:
            selection = mask
            declared = failure.mask.vector if failure.mask is not None else None
            if declared is not None and tuple(declared) != tuple(mask):
                self.notes.append(
                    f"the descriptor's mask {list(mask)} differs from the mask failure "
                    f"'{failure.name}' declares {list(declared)}; the descriptor's is used"
                )
        wanted: list[tuple[int, str, ir.BindDecl | None]] = []
        task_terms: list[TermPlan] = []
        for index, (comp, m) in enumerate(zip(task.component_names, selection)):
            if not m:
                continue
            if self.variant == "M2" and task.binds_for(comp):
                task_terms += task_level_terms(task, comp, index)
                continue
            wanted.append((index, comp, failure.bind_for(comp)))
        grounder = Grounder(self.spec, task)
        solver = RoleSolver(grounder, failure, pool, {**vocab.names})
        needed = [a.name for _, _, b in wanted if b is not None for a in b.args]
        tracked = self.variant in ("M4", "potential") and bool(failure.stages)
        completing = completion_roles(failure) if tracked else {}
        needed += [r for r in completing if r not in needed]
        assignment = solver.solve(needed)  # static: the trigger state is the reward's business
        roles = assignment.roles
        if assignment.truncated:
            self.notes.append(f"role enumeration stopped at {len(assignment.assignments)} assignments")
        terms: list[TermPlan] = list(task_terms)
        users: dict[str, list[str]] = {}
        for _, comp, bind in wanted:
            for arg in bind.args if bind is not None else ():
                users.setdefault(arg.name, []).append(comp)
        for role, stages in completing.items():
            users.setdefault(role, []).extend(f"complete {s}" for s in stages)
        reported: set[str] = set()
        for index, comp, bind in wanted:
            if self.variant == "M2":
                self.notes.append(
                    f"M2: task '{task.name}' declares no task-level bind for '{comp}'; "
                    + ("the failure's binding is used" if bind else "left out")
                )
            if bind is None:
                if self.variant == "M2":
                    continue
                self.reject(
                    "missing_role", f"$.reward_mask[{index}]", 1,
                    f"expected failure '{failure.name}' to bind component '{comp}', found no binding",
                    f"this failure does not use '{comp}'; set its mask entry to 0",
                )
                continue
            if not self.check_roles(failure, roles, [a.name for a in bind.args], users, reported,
                                    comp):
                continue
            gates: tuple[StageGate, ...] = ()
            if self.variant in ("M4", "potential"):
                gates = stage_gates(bind, tracked_stages(failure, stage))
            terms.append(TermPlan(comp, index, tuple(a.name for a in bind.args), True, gates))
        if terms:
            self.check_roles(failure, roles, list(completing), users, reported)
        terms.sort(key=lambda t: t.index)  # stable: task-level terms keep their order
        # a role reported twice (used by two components) is one reason
        self.reasons = dedupe_reasons(self.reasons)
        if not terms and (not wanted or self.variant == "M2"):
            self.reject(
                "empty_reward", "$.reward_mask", list(self.desc.reward_mask),
                "expected at least one selected reward component, found none",
                "set the mask entry of a component this failure binds to 1",
            )
        return roles, tuple(terms)

    def stage_machine(self, failure: ir.FailureDecl, stage: str):
        """M4 and potential track the failure's stages; M2 and M3 track none."""
        if self.variant not in ("M4", "potential"):
            return (), (), ()
        stages = tracked_stages(failure, stage)
        found = [failure.completion(s) for s in stages]
        completions = tuple(c.expr if c is not None else None for c in found)
        pays = tuple(c.pays if c is not None else 0.0 for c in found)
        return stages, completions, pays

    def check_roles(self, failure, roles, names, users, reported, comp=None) -> bool:
        """Whether every role in ``names`` is filled; reject (once per role) those that are not."""
        ok_all = True
        for name in names:
            r = roles.get(name)
            ok = r is not None and r.status in ("resolved", "deferred")
            ok_all &= ok
            if ok or name in reported:
                continue
            reported.add(name)
            needed_by = ", ".join(users.get(name, [comp] if comp else []))
            if r is not None and r.status == "ambiguous":
                self.reject(
                    "ambiguous_entity", "$.entities", list(self.desc.entities),
                    f"expected one entity for role '{name}' (needed by {needed_by}), "
                    f"found {len(r.candidates)}: {', '.join(r.candidates)}",
                    "name the specific entity, or give a trigger state so filters can decide",
                )
            elif r is None or not _blocked_by_other_role(r, reported):
                self.reject(
                    "missing_role", "$.entities", list(self.desc.entities),
                    f"expected the pool to fill role '{name}' (needed by {needed_by}), "
                    f"found {r.reason if r else 'no such role declared'}",
                    role_hint(failure, name, r),
                )
        return ok_all


def task_level_terms(task: ir.TaskDecl, comp: str, index: int) -> list[TermPlan]:
    """M2's terms for one component: each task-level bind, once per instance of its class.

    A class argument stands for every instance (the paper's task-level entities E_l), so
    ``bind place(can, trash_can)`` gives ``place[can_1,trash_can]`` .. ``place[can_3,trash_can]``.
    Repeated entity tuples count once; with a single term the name stays the component's.
    """
    tuples: list[tuple[str, ...]] = []
    for bind in task.binds_for(comp):
        tuples += [t for t in task.bind_entities(bind) if t not in tuples]
    several = len(tuples) > 1
    return [
        TermPlan(comp, index, t, False, key=f"{comp}[{','.join(t)}]" if several else None)
        for t in tuples
    ]


def _blocked_by_other_role(r: RoleResult, reported: set[str]) -> bool:
    """An unfilled role whose only problem is an unfilled role already reported."""
    return bool(r.blocked_by) and set(r.blocked_by) <= reported


# ---- fingerprint and formula ------------------------------------------------------------------


