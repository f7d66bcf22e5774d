"""Start states declared in a spec: a failure's ``start { ... }`` block compiled into an initializer.

A block (``ir.StartDecl``, docs/language.md "Start states") becomes a function of the same kind
as the hand-written ones of :mod:`recospec.fetch.failures`, ``(task_def, rng) -> Plan``, so a
failure written only in a ``.reco`` file can be reset into. Nothing from the spec is run: the
block is data, and ``hook "NAME"`` is looked up among the *installed* entry points of group
``recospec.start_states`` (``importlib.metadata``), never imported from a name in the text.

Names are checked against the Fetch scene when the block is compiled (an env is built), so a
spec that lints clean but names an object the scene does not have fails before any reset.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from importlib.metadata import entry_points

import numpy as np

from recospec.errors import UsageError
from recospec.fetch import layout as L
from recospec.fetch.failures import (
    CAN_HOLD_DROP,
    FAILURES,
    LYING_CAN_YAW,
    Initializer,
    _above_ground,
    _hover,
    _inside,
    _others,
    _pick,
)
from recospec.fetch.objects import CAN
from recospec.fetch.placement import PlacementError
from recospec.fetch.plan import Plan
from recospec.fetch.tasks import TaskDef, open_lid_angle, place_progress
from recospec.lang import ir

ENTRY_POINT_GROUP = "recospec.start_states"
#: ``beside R``: the object's centre lies within this distance (m) of the receptacle's centre.
BESIDE_REACH = 0.30
DEFAULT_PROGRESS = 0.5
#: ``held``: where the gripper holds the object, per task (x, y, z ranges), the reachable
#: places beside each task's goal receptacles the hand-written held failures use.
HOLD_BOXES = {
    "sorting_vegetables": ((1.12, 1.25), (0.55, 0.95), (0.55, 0.62)),
    "soda_can_disposal": ((1.10, 1.28), (1.24, 1.39), (0.45, 0.60)),
    "toolbox_organization": ((0.95, 1.25), (0.28, 0.40), (0.50, 0.62)),
}
#: The built-in failure whose scripted recovery fits a declared start (demo, rank --record).
HELD_STAND_IN = {"soda_can_disposal": "can_held_not_released",
                 "toolbox_organization": "object_grasped_not_inserted"}


class NoStartStateError(UsageError):
    """A failure the spec declares has no way to be reset into: no start block, no built-in."""


def no_start_state(task: str, failure: str, source: str | None) -> NoStartStateError:
    where = f" (declared in {source})" if source else ""
    return NoStartStateError(
        f"expected a start state for failure {failure!r} of task {task}{where}, found none: it "
        "has no start block, no hook and no built-in initializer; add one to the failure, e.g. "
        "'start { entity can  on floor }' (docs/language.md, \"Start states\"), or "
        f"'start {{ hook \"NAME\" }}' with NAME an installed entry point of group "
        f"{ENTRY_POINT_GROUP}"
    )


def start_digest(start: ir.StartDecl) -> str:
    """A short digest of the block, spans aside: part of the reset-cache key."""
    text = json.dumps(ir.strip_spans(start), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def spec_initializers(task: TaskDef, spec: ir.Spec) -> dict[str, tuple[Initializer, str]]:
    """Failure name -> (initializer, digest) for every failure of ``task`` with a start block."""
    decl = spec.tasks.get(task.name)
    if decl is None:
        raise UsageError(f"expected the spec {spec.root} to define task {task.name} (the Fetch "
                         f"scene's task), found tasks {sorted(spec.tasks)}")
    return {f.name: (compile_start(task, decl, f), start_digest(f.start))
            for f in decl.failures if f.start is not None}


def compile_start(task: TaskDef, decl: ir.TaskDecl, failure: ir.FailureDecl) -> Initializer:
    """The initializer of ``failure``'s start block; a UsageError names what the scene lacks."""
    start = failure.start
    what = f"the start of failure {failure.name!r} ({_where(start)})"
    if start.hook is not None:
        return _hooked(load_hook(start.hook, what), start)
    names = _objects(task, decl, start.entity.name, what)
    kinds = {task.objects[n] for n in names}
    lying = start.pose == "lying"
    if lying and any(k.lying is None for k in kinds):
        raise UsageError(f"expected objects that can lie on their side in {what}, found "
                         f"{', '.join(sorted(k.name for k in kinds if k.lying is None))}")
    progress = DEFAULT_PROGRESS if start.progress is None else float(start.progress)
    place = start.place.name if start.place is not None else None
    if start.where == "on" and place not in ("table", "floor"):
        raise UsageError(f"expected the surface table or floor in {what}, found {place!r}")
    if start.where in ("in", "beside") and place not in task.receptacles:
        raise UsageError(f"expected a receptacle of the Fetch scene ({', '.join(task.receptacles)})"
                         f" in {what}, found {place!r}")
    if lying and start.where == "in":  # a receptacle stands what it holds upright (_inside)
        raise UsageError(f"expected pose upright (or none) with 'in' in {what}, found pose lying: "
                         "the Fetch receptacles hold their objects upright")
    if start.where == "held" and task.name not in HOLD_BOXES:
        raise UsageError(f"expected a task with a hold pose in {what}, found {task.name}")

    def initializer(task_def: TaskDef, rng: np.random.Generator) -> Plan:
        obj = _pick(rng, names)
        kind = task_def.objects[obj]
        pose = {"lying": True, "max_yaw": LYING_CAN_YAW} if lying else {}
        placer, plan = task_def.placer(rng), Plan()
        for hinge in task_def.hinges:
            plan.hinges[hinge] = open_lid_angle(rng)
        info: dict = {"object": obj, "start": "spec"}
        if start.where == "held":
            place_progress(task_def, placer, plan, _others(task_def, obj), rng, progress)
            (x0, x1), (y0, y1), (z0, z1) = HOLD_BOXES[task_def.name]
            plan.grip = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(z0, z1)])
            plan.held, plan.held_drop = obj, CAN_HOLD_DROP if kind is CAN else 0.0
            plan.info = info
            return plan
        on_floor = start.where == "on" and place == "floor"
        if start.where == "in":
            plan.poses[obj] = _inside(task_def, place, placer, kind)
            info["receptacle"] = place
        else:
            if start.where == "beside":
                receptacle = task_def.receptacles[place]
                z = receptacle.floor_z - L.RECEPTACLE_BASE
                on_floor = z < L.TABLE_TOP / 2
                region = Near(_surface_regions(task_def, on_floor), receptacle.centre,
                              BESIDE_REACH)
                info["receptacle"] = place
            else:
                z = L.FLOOR_Z if on_floor else L.TABLE_TOP
                region = Near(_surface_regions(task_def, on_floor), None, None)
            plan.poses[obj] = placer.in_region(kind, region, z, **pose)
            info["surface"] = "floor" if on_floor else "table"
            info["lying"] = lying
        if on_floor:
            place_progress(task_def, placer, plan, _others(task_def, obj), rng, progress)
            plan.grip = _above_ground(plan.poses[obj].pos, rng)
        else:
            _hover(plan, obj, placer, rng)
            place_progress(task_def, placer, plan, _others(task_def, obj), rng, progress)
        plan.info = info
        return plan

    initializer.__doc__ = f"Declared in the spec: {what}."
    return initializer


class Near:
    """Object centres drawn from ``regions`` (one picked per draw), within ``reach`` of ``centre``
    when a centre is given: a placer's region for ``beside`` and for the floor's two patches."""

    def __init__(self, regions, centre, reach: float | None, tries: int = 2000):
        self.regions, self.reach, self.tries = list(regions), reach, tries
        self.centre = None if centre is None else np.asarray(centre, dtype=float)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        for _ in range(self.tries):
            xy = self.regions[int(rng.integers(len(self.regions)))].sample(rng)
            if self.centre is None or np.linalg.norm(xy - self.centre) <= self.reach:
                return xy
        raise PlacementError(f"no reachable spot within {self.reach} m of {self.centre}")


def _surface_regions(task: TaskDef, floor: bool) -> list[L.Region]:
    """Where objects may rest on the table or the floor and the arm still reaches them."""
    starts_there = (task.start_z == L.FLOOR_Z) == floor
    if starts_there:
        return [task.start_area]
    return list(L.GROUNDS.values()) if floor else [L.TABLE_AREA]


def _objects(task: TaskDef, decl: ir.TaskDecl, name: str, what: str) -> list[str]:
    klass = decl.klass(name)
    names = list(klass.instances) if klass is not None else [name]
    missing = [n for n in names if n not in task.objects]
    if missing:
        raise UsageError(f"expected objects of the Fetch scene {task.name} "
                         f"({', '.join(task.objects)}) in {what}, found {', '.join(missing)}")
    return names


def _where(start: ir.StartDecl) -> str:
    span = start.span
    return f"{span.file}:{span.line}:{span.column}" if span is not None else "no source"


def load_hook(name: str, what: str) -> Callable:
    """The installed entry point ``name`` of group ``recospec.start_states``, loaded."""
    found = [ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name == name]
    if not found:
        installed = sorted(ep.name for ep in entry_points(group=ENTRY_POINT_GROUP))
        raise UsageError(f"expected an installed start-state hook {name!r} (entry-point group "
                         f"{ENTRY_POINT_GROUP}; installed: {', '.join(installed) or 'none'}) for "
                         f"{what}, found none: register it in a package's pyproject.toml")
    return found[0].load()


def _hooked(fn: Callable, start: ir.StartDecl) -> Initializer:
    def initializer(task_def: TaskDef, rng: np.random.Generator) -> Plan:
        plan = fn(task_def, rng, start)
        if not isinstance(plan, Plan):
            raise UsageError(f"expected start-state hook {start.hook!r} to return a Plan, found "
                             f"{type(plan).__name__}")
        return plan

    return initializer


def check_start_states(spec: ir.Spec, task: str, failures) -> None:
    """Every failure in ``failures`` can be reset into (a built-in initializer or a start
    block), or :class:`NoStartStateError` for the first that cannot: before any training."""
    if task not in FAILURES:
        return  # not a Fetch task: its env (not ours) decides what it can reset into
    decl = spec.tasks.get(task)
    for name in failures:
        found = decl.failure(name) if decl is not None else None
        if name not in FAILURES.get(task, {}) and (found is None or found.start is None):
            raise no_start_state(task, name, spec.root)


def scripted_failure(spec: ir.Spec, task: str, failure: str) -> str:
    """The failure whose scripted recovery and hacks stand for ``failure``: itself when it is
    built in, else the stand-in its start block fits; a UsageError when there is none."""
    if failure in FAILURES.get(task, {}):
        return failure
    decl = spec.tasks[task].failure(failure) if task in spec.tasks else None
    stand_in = recovery_stand_in(task, decl.start if decl is not None else None)
    if stand_in is None:
        raise no_start_state(task, failure, spec.root)
    return stand_in


def recovery_stand_in(task: str, start: ir.StartDecl | None) -> str | None:
    """The built-in failure whose scripted recovery fits ``start`` (held: carry and set down;
    else pick it up and set it down), for the demo and the ranking behaviours."""
    if start is None:
        return None
    if start.where == "held":
        return HELD_STAND_IN.get(task)
    return {"sorting_vegetables": "dropped_vegetable_on_table",
            "soda_can_disposal": "fallen_can_on_table",
            "toolbox_organization": "dropped_box"}.get(task)
