"""A plan grounded in one role assignment: its terms, their gate in each stage, the completions.

The stage machine (docs/rewards.md) is here: the tracked stage ``u`` (an int, or one per batch
row) picks each term's gate; after a step, ``advance`` moves ``u`` forward through every stage
whose completion holds on the next state, never back; the ``latched`` memories see every state
the reward scores. Single states use the scalar backend, batches the array one, with the same
operations in the same order, so a batch row equals the single evaluation of that row.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from recospec.compiler.plan import Plan
from recospec.engine.backends import SCALAR
from recospec.engine.bound import Bound
from recospec.engine.closures import Grounder
from recospec.engine.fuse import fuse
from recospec.engine.requirements import NO_REQUIREMENTS
from recospec.engine.state import make_view
from recospec.lang import ir

OFF = "off"  # a term's gate in a stage where it is off: it neither pays nor costs


@dataclass
class BoundTerm:
    name: str
    phi: Bound
    gates: tuple  # per tracked stage: OFF, None (always on), or the bound gate; () untracked


class Bundle:
    """The terms of a plan grounded in one concrete role assignment, for one backend."""

    def __init__(self, spec: ir.Spec, task: ir.TaskDecl, plan: Plan, assignment: dict[str, str],
                 backend):
        self.backend = backend
        grounder = Grounder(spec, task, backend)
        self.assignment = dict(assignment)
        self.terms: list[BoundTerm] = []
        bounds: list[Bound] = []
        for t in plan.terms:
            args = tuple(assignment[a] if t.from_roles else a for a in t.args)
            phi = grounder.bind_call(t.component, args)
            names = {**assignment, **(dict(zip(t.args, args)) if t.from_roles else {})}
            gates = []
            for g in t.stage_gates:
                if g.off:
                    gates.append(OFF)
                elif g.expr is None:
                    gates.append(None)
                else:
                    gates.append(grounder.bind(g.expr, names))
            self.terms.append(BoundTerm(t.name, phi, tuple(gates)))
            bounds += [phi, *(g for g in gates if isinstance(g, Bound))]
        self.completions = [None if c is None else grounder.bind(c, assignment)
                            for c in plan.completions]
        bounds += [c for c in self.completions if c is not None]
        reads = NO_REQUIREMENTS
        for b in bounds:
            reads = reads | b.reads
        self.reads = reads
        self.keys = tuple(sorted(reads.keys))
        self.slots = [s for b in bounds for s in b.triggers]
        self.latches = list(dict.fromkeys(s for b in bounds for s in b.latches))
        self.stages = len(plan.completions)
        self.names = tuple(t.name for t in self.terms)
        if backend is SCALAR:
            # the per-step path (engine/fuse.py): every potential in one function, and per
            # tracked stage (and `done`) every gate in one function, constants folded in
            self.potentials = fuse([t.phi for t in self.terms], wrap=SCALAR.sanitize)
            self._gate_rows = [
                fuse([_gate_entry(t, u, self.stages) for t in self.terms], wrap=SCALAR.to_float)
                for u in range(self.stages + 1)
            ]
            self._done = [None if c is None else fuse([c], wrap=bool) for c in self.completions]
        # whether a step can move the stage (some completion) or update a memory (some latch)
        self.advances = any(c is not None for c in self.completions)
        # batches: per term, its distinct gates and the stages each holds in (a lookup table
        # indexed by the stage; `done` is the last entry, where every term is off)
        self._choices = [_choices(t, self.stages) for t in self.terms]
        self._tables: dict = {}

    # ---- the trigger ------------------------------------------------------------------

    def measure(self, trigger_state: Mapping, *, batched: bool, device=None) -> None:
        """Measure the at_trigger values, reading only what they need from the trigger state."""
        backend = self.backend if batched else None
        for slot in self.slots:
            slot.measure(make_view(trigger_state, slot.inner.reads.keys, batched, backend, device))

    def start(self, view: dict, u0: int, size: int | None = None, like=None):
        """The stage machine at the trigger: latches from the trigger state, then ``u0``
        advanced through every completion that already holds there."""
        for latch in self.latches:
            latch.reset(view, self.backend)
        if self.backend is SCALAR:
            return self.advance(u0, view)
        return self.advance(self.backend.stages(size, u0, like), view)

    # ---- one step ----------------------------------------------------------------------

    def gates(self, u: int, view: dict) -> list[float]:
        """Every term's gate in stage ``u`` on a single state: ``gate(t, u, view)`` for each."""
        return self._gate_rows[u if self.stages else 0](view)

    def gate(self, term: BoundTerm, u, view: dict, size: int | None = None, like=None):
        """The term's gate in stage ``u`` (per row for a batch): 1 untracked, 0 once done."""
        if self.backend is SCALAR:
            if not term.gates:
                return 1.0
            g = term.gates[u] if u < self.stages else OFF
            if g is OFF:
                return 0.0
            return 1.0 if g is None else SCALAR.to_float(g.fn(view))
        xp = self.backend
        if not term.gates:
            return xp.ones(size, like)
        out = xp.zeros(size, like)
        for j, (stages, g) in enumerate(self._choices[self.terms.index(term)]):
            mask = xp.lookup(self._table(term, j, stages, xp, like), u)
            if not xp.has(mask):
                continue
            value = xp.ones(size, like) if g is None else xp.rows(xp.to_float(g.fn(view)), size, like)
            out = xp.where(mask, value, out)  # the masks of a term's choices are disjoint
        return out

    def gates_batch(self, u, view: dict, size: int, like=None) -> list:
        """Every term's gate in stage ``u`` per row of a batch. When every row is in one stage
        (most steps: a batch moves on together), each term's gate is that stage's, with no
        per-row selection; the same values as :meth:`gate` gives."""
        xp = self.backend
        stage = xp.single_value(u) if self.stages else None
        if stage is None:
            return [self.gate(t, u, view, size, like) for t in self.terms]
        out = []
        for term in self.terms:
            g = _gate_entry(term, stage, self.stages)  # the single-state rule: 1.0, 0.0 or a gate
            if isinstance(g, Bound):
                out.append(xp.rows(xp.to_float(g.fn(view)), size, like))
            else:
                out.append(xp.ones(size, like) if g else xp.zeros(size, like))
        return out

    def _table(self, term: BoundTerm, j: int, stages: tuple[int, ...], xp, like):
        key = (term.name, j, xp.name, str(like))
        table = self._tables.get(key)
        if table is None:
            table = self._tables[key] = xp.table(
                [i in stages for i in range(self.stages + 1)], "bool", like)
        return table

    def advance(self, u, next_view: dict):
        """The stage after a step: forward through each stage whose completion holds, in order."""
        if self.backend is SCALAR:
            while u < self.stages:
                done = self._done[u]
                if done is None or not done(next_view)[0]:
                    break
                u += 1
            return u
        xp = self.backend
        for i in range(self.stages):  # ascending: a row may complete several stages at once
            c = self.completions[i]
            if c is None:
                continue
            here = u == i
            if not xp.has(here):
                continue
            u = xp.where(here & xp.bools(c.fn(next_view)), i + 1, u)
        return u

    def remember(self, next_view: dict) -> None:
        """Every ``latched`` memory sees the state just scored."""
        for latch in self.latches:
            latch.update(next_view, self.backend)


def _choices(term: BoundTerm, stages: int) -> list[tuple[tuple[int, ...], Bound | None]]:
    """A term's gates grouped: (the stages it holds in, the gate or None for always on); stages
    where the term is off, and `done`, are in none (the gate is 0 there)."""
    groups: dict[int, tuple[list[int], Bound | None]] = {}
    for i, g in enumerate(term.gates[:stages]):
        if g is OFF:
            continue
        groups.setdefault(id(g), ([], g))[0].append(i)
    return [(tuple(idx), g) for idx, g in groups.values()]


def _gate_entry(term: BoundTerm, u: int, stages: int):
    """What :meth:`Bundle.gate` gives for ``term`` in stage ``u`` on a single state, as a
    constant (1.0 untracked or always on, 0.0 off or done) or the bound gate."""
    if not term.gates:
        return 1.0
    g = term.gates[u] if u < stages else OFF
    if g is OFF:
        return 0.0
    return 1.0 if g is None else g
