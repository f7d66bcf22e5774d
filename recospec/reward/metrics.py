"""A task's success predicate and Q-score, computed from its spec by the interpreter.

The spec is the one source of truth: environments, evaluation and the policy library all ask
:class:`TaskMetrics` rather than hard-coding what "sorted" or "disposed" means. The Q-score
follows the paper's rubrics: ``credit W [per CLASS] when PRED`` adds W (per instance of CLASS
for which PRED holds), and ``complete C`` is the score when ``success`` holds; otherwise the score
is ``min(C, sum of credits)`` (docs/decisions.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from recospec.engine.backends import SCALAR
from recospec.engine.bound import Bound
from recospec.engine.closures import Grounder
from recospec.engine.requirements import NO_REQUIREMENTS, Requirements
from recospec.engine.state import make_view
from recospec.errors import UsageError
from recospec.lang import ir
from recospec.lang.fmt.expr import expr as format_expr


@dataclass(frozen=True)
class _Credit:
    weight: float
    predicate: Bound
    label: str


class TaskMetrics:
    """Success and Q-score of one task on single plain-data states."""

    def __init__(self, spec: ir.Spec, task: str | ir.TaskDecl):
        decl = spec.tasks.get(task) if isinstance(task, str) else task
        if decl is None:
            known = ", ".join(sorted(spec.tasks)) or "none"
            raise UsageError(f"expected a task of the spec ({known}), found {task!r}")
        self.task = decl
        grounder = Grounder(spec, decl, SCALAR)
        self._success = grounder.bind(decl.success) if decl.success is not None else None
        self._credits: list[_Credit] = []
        rubric = decl.rubric
        self.complete = rubric.complete if rubric is not None and rubric.complete is not None else 1.0
        for credit in rubric.credits if rubric is not None else ():
            if credit.per is None:
                label = format_expr(credit.when)
                self._credits.append(_Credit(credit.weight, grounder.bind(credit.when), label))
                continue
            klass = decl.klass(credit.per.name)
            instances = klass.instances if klass is not None else (credit.per.name,)
            for inst in instances:
                bound = grounder.bind(credit.when, {credit.per.name: inst})
                self._credits.append(_Credit(credit.weight, bound, inst))
        reads = self._success.reads if self._success is not None else NO_REQUIREMENTS
        for c in self._credits:
            reads = reads | c.predicate.reads
        self.requirements: Requirements = reads
        self._keys = tuple(sorted(reads.keys))

    def success(self, state: Mapping) -> bool:
        if self._success is None:
            return False
        view = make_view(state, self._success.reads.keys, False)
        return bool(self._success.fn(view))

    def qscore(self, state: Mapping) -> float:
        view = make_view(state, self._keys, False)
        if self._success is not None and bool(self._success.fn(view)):
            return float(self.complete)
        total = sum(c.weight for c in self._credits if bool(c.predicate.fn(view)))
        return float(min(self.complete, total))

    def credits(self, state: Mapping) -> dict[str, float]:
        """Which credits are earned now (instance or predicate -> weight), for traces."""
        view = make_view(state, self._keys, False)
        return {c.label: c.weight for c in self._credits if bool(c.predicate.fn(view))}
