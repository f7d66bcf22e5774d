"""Role assignment (Algorithm 1, AssignRoles): fill a failure's slots from the entity pool.

The pool is a candidate set, not an argument list. Each slot (``role``) admits the pool's
entities of its kinds, restricted by ``from`` and filtered by ``where``. The solver enumerates
every assignment of distinct entities to the needed slots that satisfies the filters it can
evaluate, then reads each slot's status off the set of assignments:

- one value in every assignment: *resolved*;
- several values, and a filter or ``choose`` that reads state could still decide: *deferred*
  to the trigger state (``CompiledReward.reset``);
- several values and nothing left to decide: *ambiguous*;
- no assignment at all: *unfilled* (the slot, or one it depends on, has no candidate).

Without a trigger state only static filters (identity, goals, attributes) are applied; with one,
every filter is, and ``choose lowest|highest`` breaks the remaining ties.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

from recospec.engine.bound import GroundingError
from recospec.engine.closures import Grounder
from recospec.engine.state import make_view
from recospec.lang import ir
from recospec.lang.analysis import reads_state
from recospec.lang.memo import by_identity

MAX_ASSIGNMENTS = 10_000

Status = Literal["resolved", "deferred", "ambiguous", "unfilled"]


@dataclass(frozen=True)
class RoleResult:
    name: str
    status: Status
    value: str | None
    candidates: tuple[str, ...]
    reason: str | None = None
    blocked_by: tuple[str, ...] = ()  # unfilled only because these earlier roles are
    cause: str | None = None  # for unfilled roles: no_candidates | filtered | taken | blocked

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "status": self.status,
            "value": self.value,
            "candidates": list(self.candidates),
            "reason": self.reason,
        }


@dataclass(frozen=True)
class Assignment:
    roles: dict[str, RoleResult]
    assignments: tuple[dict[str, str], ...]
    truncated: bool = False


def split_and(expr: ir.Expr | None) -> list[ir.Expr]:
    if expr is None:
        return []
    return list(_conjuncts(expr))


@by_identity(maxsize=4096)
def _conjuncts(expr: ir.Expr) -> tuple[ir.Expr, ...]:
    """The operands of a tree of ``and``, in source order; a loop, so a filter of thousands of
    conjuncts (a left-deep tree as deep as it is long) never exhausts the stack."""
    out: list[ir.Expr] = []
    stack = [expr]
    while stack:
        node = stack.pop()
        if isinstance(node, ir.Binary) and node.op == "and":
            stack += (node.right, node.left)
        else:
            out.append(node)
    return tuple(out)


@by_identity(maxsize=4096)
def _static_form(spec: ir.Spec, expr: ir.Expr) -> tuple[str, ...] | None:
    """None when the expression reads the simulator state; else the plain names it mentions,
    sorted (what its verdict without a state depends on)."""
    return None if reads_state(spec, expr) else tuple(sorted(_refs(expr)))


@by_identity(maxsize=64)
def _static_verdicts(spec: ir.Spec, task: ir.TaskDecl) -> dict:
    """(conjunct, the names it mentions) -> its verdict without a state, per spec and task: a
    filter that reads no state grounds to the same constant for the same entities."""
    return {}


def _refs(expr: ir.Expr | None) -> set[str]:
    """Every plain name referenced in an expression (roles among them)."""
    names: set[str] = set()
    stack = [] if expr is None else [expr]
    while stack:  # without recursion, as lang/lint/walk.py (not imported: the linter is heavy)
        node = stack.pop()
        if isinstance(node, ir.Ref):
            names.add(node.name)
        stack.extend(ir.children(node))
    return names


@by_identity()
def role_dependencies(failure: ir.FailureDecl) -> dict[str, set[str]]:
    """Role -> the earlier roles its filter or tie-break mentions (memoized per failure)."""
    return _role_dependencies(failure)


@by_identity()
def filter_dependencies(failure: ir.FailureDecl) -> dict[str, set[str]]:
    """Role -> the earlier roles its filter alone mentions (memoized per failure)."""
    return _role_dependencies(failure, filters_only=True)


def _role_dependencies(failure: ir.FailureDecl, *, filters_only: bool = False) -> dict[str, set[str]]:
    names = [r.name for r in failure.roles]
    deps: dict[str, set[str]] = {}
    for i, role in enumerate(failure.roles):
        mentioned = _refs(role.where) | (set() if filters_only else _refs(role.choose_by))
        deps[role.name] = {n for n in names[:i] if n in mentioned}
    return deps


def _dependents(roles: list[ir.RoleDecl], root: str, deps: dict[str, set[str]]) -> set[str]:
    """Roles whose filters (transitively) mention ``root``."""
    out: set[str] = set()
    for r in roles:
        if deps.get(r.name, set()) & (out | {root}):
            out.add(r.name)
    return out


def needed_roles(failure: ir.FailureDecl, wanted: Iterable[str]) -> list[str]:
    """``wanted`` plus what their filters depend on, in declaration order."""
    deps = role_dependencies(failure)
    todo, seen = list(wanted), set()
    while todo:
        name = todo.pop()
        if name in seen or name not in deps:
            continue
        seen.add(name)
        todo.extend(deps[name])
    return [r.name for r in failure.roles if r.name in seen]


class RoleSolver:
    """Enumerates role assignments for one failure over one pool."""

    def __init__(self, grounder: Grounder, failure: ir.FailureDecl, pool: Sequence[str],
                 label_entities: Mapping[str, tuple[str, ...]]):
        self.grounder = grounder
        self.failure = failure
        self.pool = tuple(pool)
        self.order = {e: i for i, e in enumerate(self.pool)}
        self.label_entities = label_entities
        self.deps = role_dependencies(failure)
        self.filter_deps = filter_dependencies(failure)
        self._verdicts = _static_verdicts(grounder.spec, grounder.task)

    def base_candidates(self, role: ir.RoleDecl) -> list[str]:
        kinds = {k.name for k in role.kinds}
        allowed = None
        if role.source is not None:
            allowed = set(self.label_entities.get(role.source.name, ()))
        out = []
        for e in self.pool:
            info = self.grounder.entities.get(e)
            if info is None or info.kind not in kinds:
                continue
            if allowed is not None and e not in allowed:
                continue
            out.append(e)
        return out

    def _test(self, conj: ir.Expr, names: dict[str, str], state: Mapping | None) -> bool | None:
        """True/False when decidable now; None when it needs a trigger state we don't have."""
        if state is None:
            mentioned = _static_form(self.grounder.spec, conj)
            if mentioned is None:
                return None
            key = (id(conj), tuple(names.get(n) for n in mentioned))
            hit = self._verdicts.get(key)
            if hit is not None and hit[0] is conj:
                return hit[1]
            verdict = self._ground_test(conj, names, None)
            if len(self._verdicts) >= 50_000:
                self._verdicts.clear()
            self._verdicts[key] = (conj, verdict)  # the conjunct is kept: its id is not reused
            return verdict
        return self._ground_test(conj, names, state)

    def _ground_test(self, conj: ir.Expr, names: dict[str, str], state: Mapping | None):
        try:
            bound = self.grounder.bind(conj, names)
        except GroundingError:
            return False  # e.g. goal() of an entity that has none: not a candidate
        if bound.is_const:
            return bool(bound.const)
        if state is None:
            return None
        view = make_view(state, bound.reads.keys, batched=False)
        for slot in bound.triggers:
            slot.measure(view)
        return bool(bound.fn(view))

    def solve(self, wanted: Iterable[str], state: Mapping | None = None) -> Assignment:
        roles = [self.failure.role(n) for n in needed_roles(self.failure, wanted)]
        components = self._components([r for r in roles if r is not None])
        results: dict[str, RoleResult] = {}
        all_assignments: list[dict[str, str]] = [{}]
        truncated = False
        for comp in components:
            res, assigns, trunc = self._solve_component(comp, state)
            truncated |= trunc
            results.update(res)
            all_assignments = [
                {**a, **b} for a in all_assignments for b in (assigns or [{}])
            ][:MAX_ASSIGNMENTS]
        return Assignment(results, tuple(all_assignments), truncated)

    def _components(self, roles: list[ir.RoleDecl]) -> list[list[ir.RoleDecl]]:
        """Independent groups of roles (linked by filter dependencies), in declaration order."""
        parent = {r.name: r.name for r in roles}

        def find(x):
            while parent[x] != x:
                x = parent[x]
            return x

        for r in roles:
            for d in self.deps.get(r.name, ()):
                if d in parent:
                    parent[find(r.name)] = find(d)
        groups: dict[str, list[ir.RoleDecl]] = {}
        for r in roles:
            groups.setdefault(find(r.name), []).append(r)
        return list(groups.values())

    def _solve_component(self, roles: list[ir.RoleDecl], state: Mapping | None,
                         choose: bool = True):
        dynamic: dict[str, bool] = {}
        reached: dict[str, set[str]] = {r.name: set() for r in roles}
        assignments: list[dict[str, str]] = []
        truncated = False
        cands = {r.name: self.base_candidates(r) for r in roles}
        conjuncts = [split_and(r.where) for r in roles]

        def extend(i: int, current: dict[str, str]):
            nonlocal truncated
            if len(assignments) >= MAX_ASSIGNMENTS:
                truncated = True
                return
            if i == len(roles):
                assignments.append(dict(current))
                return
            role = roles[i]
            used = set(current.values())
            for cand in cands[role.name]:
                if cand in used:
                    continue
                current[role.name] = cand  # the names the filter sees; restored below
                ok = True
                for conj in conjuncts[i]:
                    verdict = self._test(conj, current, state)
                    if verdict is None:
                        dynamic[role.name] = True
                    elif not verdict:
                        ok = False
                        break
                if ok:
                    reached[role.name].add(cand)
                    extend(i + 1, current)
                del current[role.name]

        extend(0, {})
        if not assignments and roles:
            return self._explain_unfilled(roles, state, cands, reached), [], truncated
        if state is not None and assignments and choose:
            assignments = self._choose(roles, assignments, state)
        results: dict[str, RoleResult] = {}
        decidable_later: dict[str, bool] = {}
        for role in roles:
            later = state is None and (
                dynamic.get(role.name, False)
                or role.choose is not None
                or any(decidable_later.get(d, False) for d in self.deps.get(role.name, ()))
            )
            decidable_later[role.name] = later
            values = sorted({a[role.name] for a in assignments}, key=self.order.__getitem__)
            if len(values) == 1:
                results[role.name] = RoleResult(role.name, "resolved", values[0], tuple(values))
            elif later:
                results[role.name] = RoleResult(role.name, "deferred", None, tuple(values))
            else:
                results[role.name] = RoleResult(
                    role.name, "ambiguous", None, tuple(values),
                    "several pool entities fit and nothing in the failure chooses between them",
                )
        return results, assignments, truncated

    def _explain_unfilled(self, roles, state, cands, reached) -> dict[str, RoleResult]:
        """No complete assignment: blame the first role nothing gets past, then look past it.

        Roles whose filters do not depend on the blocking role are solved again without it,
        so one rejection names every role the pool cannot fill, not just the first.
        """
        blocker = next(r for r in roles if not reached[r.name])
        blocked = _dependents(roles, blocker.name, self.filter_deps)
        cause, reason = self._cause(blocker, cands[blocker.name])
        results = {blocker.name: RoleResult(blocker.name, "unfilled", None, (), reason, (), cause)}
        for r in roles:
            if r.name in blocked:
                results[r.name] = RoleResult(
                    r.name, "unfilled", None, (),
                    f"none: its filter depends on role '{blocker.name}', which could not be filled",
                    (blocker.name,), "blocked",
                )
        rest = [r for r in roles if r.name not in blocked and r is not blocker]
        if rest:
            sub, _, _ = self._solve_component(rest, state, choose=False)
            results.update(sub)
        return {r.name: results[r.name] for r in roles}

    def _cause(self, role: ir.RoleDecl, base: list[str]) -> tuple[str, str]:
        kinds = " | ".join(k.name for k in role.kinds)
        if not base:
            src = f" from '{role.source.name}'" if role.source else ""
            return "no_candidates", f"no entity of kind {kinds}{src} in the pool"
        if role.where is not None:
            return "filtered", (
                f"no pool entity of kind {kinds} satisfies its filter (candidates: "
                f"{', '.join(base)})"
            )
        return "taken", "every candidate is already taken by another role"

    def _choose(self, roles: list[ir.RoleDecl], assignments: list[dict[str, str]],
                state: Mapping) -> list[dict[str, str]]:
        for role in roles:
            if role.choose is None or len({a[role.name] for a in assignments}) < 2:
                continue
            scored = []
            for a in assignments:
                bound = self.grounder.bind(role.choose_by, a)
                if bound.is_const:
                    value = float(bound.const)
                else:
                    view = make_view(state, bound.reads.keys, batched=False)
                    for slot in bound.triggers:
                        slot.measure(view)
                    value = float(bound.fn(view))
                if math.isnan(value):
                    value = float("inf") if role.choose == "lowest" else float("-inf")
                scored.append((value, self.order[a[role.name]], a))
            best = min(s[0] for s in scored) if role.choose == "lowest" else max(s[0] for s in scored)
            winners = [s for s in scored if s[0] == best]
            first = min(w[1] for w in winners)
            assignments = [w[2] for w in winners if w[1] == first]
        return assignments
