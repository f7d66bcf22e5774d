"""The failure detector: the VLM's stand-in, reading the simulator state.

:class:`SimStateDetector` implements :class:`recospec.ports.Detector`. It judges the state
(``DetectorInput.state``, the docs/state.md state of ``env.unwrapped.task_state()``) with the
spec's own gates (``inside``, ``on_surface``, ``holding``, ``closed``, bound by the interpreter),
never with ``info["failure"]``, and answers with a descriptor exactly as a VLM would: a failure
label (the name or an alias, in mixed case), a stage label, entity labels as a person says them
(aliases such as ``"Soda can"``, ``"trash bin"``; sometimes a distractor that fills no role), a
confidence and the failure's declared mask. The descriptor goes through the compiler like any
other (``recospec.check`` / ``recospec.compile_descriptor``).

**How it decides.** Every object not in its goal receptacle is evidence: held (a can near the
bin: ``can_held_not_released``; a toolbox object: ``object_grasped_not_inserted``), in another
receptacle (``wrong_<class>_receptacle``), on the table (``dropped_vegetable_on_table``,
``fallen_can_on_table``; a toolbox object on the table is reported as dropped), elsewhere (on
the floor: ``dropped_vegetable_on_ground``, ``dropped_can_on_ground``, ``dropped_box/_cable``);
with both toolbox objects inside and the lid not closed, ``unclosed_lid``. The failure reported
is the piece of evidence nearest the gripper, which is how the specs' ``choose lowest
norm(pos(obj) - pos(gripper))`` picks the object too.

Objects where the task *starts* them (vegetables and upright cans on the table, the toolbox's
objects on the floor) look the same before they are picked and after they are dropped there.
With ``scope="attended"`` (the default) they count only while the open gripper hovers right
above them, as after a drop (6-13 cm above an object on the table, 15-45 cm above one on the
floor, within 6 cm sideways), so the nominal start is "no failure" (``None``). With
``scope="all"`` (judging a finished episode) every object not in its goal counts. Like a VLM
shown one frame, it cannot tell a normal approach or carry from a failure: a gripper about to
pick an object reads as "left on the table", a can carried over the bin as "held, not released".

**Stage**: a held object over its receptacle's opening is in ``release``, elsewhere in
``transport``; a gripper within 3 cm of the object it must pick is in ``grasp``, else ``reach``;
touching the lid is ``close``, else ``reach``.

**Confusion model** (``confusion=True``): with probability ``1 - accuracy`` the reported failure
is replaced by a related failure of the same task (:data:`RELATED`), uniformly, at the paper's
per-task accuracies (:data:`PAPER_ACCURACY`, appendix "VLM failure-analysis accuracy"); the
labels then follow the confused failure (a confused "wrong corn receptacle" names the corn and
its dish). All draws come from the detector's generator (``seed``), so a run is reproducible.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from recospec.compiler.vocabulary import vocabulary
from recospec.engine.backends import SCALAR
from recospec.engine.closures import Grounder
from recospec.engine.entities import task_entities
from recospec.engine.state import make_view
from recospec.errors import UsageError
from recospec.fetch.spec import failure_mask, task_decl, task_spec
from recospec.lang.labels import normalize_label
from recospec.ports import DetectorInput

#: The paper's per-task detector accuracies (aggregate, appendix).
PAPER_ACCURACY = {"sorting_vegetables": 0.875, "soda_can_disposal": 0.868,
                  "toolbox_organization": 0.795}

#: Which failures a detector confuses with which: semantically related ones of the same task
#: (the paper: "confusion between wrong vegetable receptacles, table-versus-ground soda-can
#: failures, or cable/box/lid failures in the toolbox task").
RELATED: dict[str, dict[str, tuple[str, ...]]] = {
    "sorting_vegetables": {
        "wrong_broccoli_receptacle": ("wrong_corn_receptacle", "wrong_pumpkin_receptacle"),
        "wrong_corn_receptacle": ("wrong_broccoli_receptacle", "wrong_pumpkin_receptacle"),
        "wrong_pumpkin_receptacle": ("wrong_broccoli_receptacle", "wrong_corn_receptacle"),
        "dropped_vegetable_on_table": ("dropped_vegetable_on_ground",),
        "dropped_vegetable_on_ground": ("dropped_vegetable_on_table",),
    },
    "soda_can_disposal": {
        "fallen_can_on_table": ("dropped_can_on_ground",),
        "dropped_can_on_ground": ("fallen_can_on_table",),
        "can_held_not_released": ("dropped_can_on_ground",),
    },
    "toolbox_organization": {
        "dropped_box": ("dropped_cable", "unclosed_lid"),
        "dropped_cable": ("dropped_box", "unclosed_lid"),
        "unclosed_lid": ("dropped_box", "dropped_cable"),
        "object_grasped_not_inserted": ("dropped_box", "dropped_cable"),
    },
}

SCOPES = ("attended", "all")
#: Where an open gripper hovers right after dropping an object: above it by this much (m).
ATTEND_ABOVE = {"table": (0.03, 0.13), "floor": (0.15, 0.45)}
ATTEND_SIDEWAYS = 0.06
NEAR_OBJECT = 0.03  # closer than this, the stage is "grasp"
BIN_REACH = 0.25  # a held can this close (sideways) to the bin is being "not released"
LYING_Z = 0.045  # a can whose centre is less than this above the table lies on its side


@dataclass(frozen=True)
class Finding:
    """What the state shows: the failure, the object it is about, the stage, how far away."""

    failure: str
    obj: str
    stage: str
    distance: float
    where: str | None = None  # the receptacle or surface the object is in or on


class ConfusionModel:
    """Mislabels a failure within its task at a given accuracy (seeded, see module docstring)."""

    def __init__(self, task: str, accuracy: float | None = None, seed: int | None = 0,
                 rng: np.random.Generator | None = None):
        if task not in RELATED:
            raise UsageError(f"expected a task among {sorted(RELATED)}, found {task!r}")
        acc = PAPER_ACCURACY[task] if accuracy is None else accuracy
        if not (isinstance(acc, (int, float)) and 0.0 <= acc <= 1.0):
            raise UsageError(f"expected an accuracy in [0, 1], found {accuracy!r}")
        self.task, self.accuracy = task, float(acc)
        self.rng = rng if rng is not None else np.random.default_rng(seed)

    def __call__(self, failure: str) -> str:
        related = RELATED[self.task].get(failure, ())
        if not related or self.rng.uniform() < self.accuracy:
            return failure
        return related[int(self.rng.integers(len(related)))]


class _Gates:
    """The spec's gates bound to concrete entities, cached: ``holds(state, "inside", o, r)``."""

    def __init__(self, task: str):
        self.grounder = Grounder(task_spec(task), task_decl(task), SCALAR)
        self._bound: dict[tuple, Any] = {}

    def holds(self, state: Mapping, gate: str, *args: str) -> bool:
        key = (gate, args)
        bound = self._bound.get(key)
        if bound is None:
            bound = self._bound[key] = self.grounder.bind_call(gate, args)
        return bool(bound.fn(make_view(state, bound.reads.keys, False)))


class SimStateDetector:
    """Failure descriptors from the simulator state of one task (see the module docstring).

    Args:
        task: the task whose env states it reads.
        confusion: False (exact), True (the paper's accuracy), or a :class:`ConfusionModel`.
        seed: seeds label choice, confidence, distractors and the confusion model.
        scope: ``"attended"`` or ``"all"`` (which objects at their start place count).
        distractor_rate: probability of naming one extra entity that fills no role.
    """

    def __init__(self, task: str, *, confusion: bool | ConfusionModel = False, seed: int = 0,
                 scope: str = "attended", distractor_rate: float = 0.3,
                 accuracy: float | None = None):
        if task not in RELATED:
            raise UsageError(f"expected a task among {sorted(RELATED)}, found {task!r}")
        if scope not in SCOPES:
            raise UsageError(f"expected scope in {SCOPES}, found {scope!r}")
        self.task = task
        self.decl = task_decl(task)
        self.scope = scope
        self.distractor_rate = float(distractor_rate)
        self.rng = np.random.default_rng(seed)
        if isinstance(confusion, ConfusionModel):
            self.confusion: ConfusionModel | None = confusion
        elif confusion:
            self.confusion = ConfusionModel(task, accuracy, rng=self.rng)
        else:
            self.confusion = None
        self._gates = _Gates(task)
        self._info = task_entities(task_spec(task), self.decl)
        self._classes = {c.name: c for c in self.decl.classes}
        self._entities = {e.name: e for e in self.decl.entities}
        self.objects = [n for n, e in self._info.items() if e.kind == "object"]
        self.receptacles = [n for n, e in self._info.items() if e.kind == "receptacle"]
        self.gripper = next(n for n, e in self._info.items() if e.kind == "gripper")
        self.lid = next((n for n, e in self._info.items() if e.kind == "articulated"), None)

    def reseed(self, seed: int) -> None:
        """Restart every draw (labels, confidence, distractors, confusion) from ``seed``.

        ``recospec evaluate`` reseeds per trial from the trial's scene seed, so each method's
        k-th query in a scene meets the same detector noise whatever happened in earlier trials.
        A confusion model passed in from outside keeps its own generator.
        """
        shared = self.confusion is not None and self.confusion.rng is self.rng
        self.rng = np.random.default_rng(seed)
        if shared:
            self.confusion.rng = self.rng

    # ---- the Detector protocol ---------------------------------------------------------------

    def detect(self, observation: DetectorInput) -> dict[str, Any] | None:
        if observation.task != self.task:
            raise UsageError(f"expected a {self.task} input, found task {observation.task!r}")
        if observation.state is None:
            raise UsageError("expected DetectorInput.state (the simulator state), found None")
        finding = self.classify(observation.state)
        if finding is None:
            return None
        return self.describe(finding)

    # ---- judging the state --------------------------------------------------------------------

    def classify(self, state: Mapping) -> Finding | None:
        """The failure the state shows (the evidence nearest the gripper), or None."""
        found = self.findings(state)
        return min(found, key=lambda f: f.distance) if found else None

    def findings(self, state: Mapping) -> list[Finding]:
        """Every piece of failure evidence in the state, in the task's object order."""
        holds = self._gates.holds
        grip = np.asarray(state["pos"][self.gripper], dtype=float)
        found: list[Finding] = []
        placed = 0
        for obj in self.objects:
            goal = self._info[obj].goal
            if goal is not None and holds(state, "inside", obj, goal):
                placed += 1
                continue
            p = np.asarray(state["pos"][obj], dtype=float)
            finding = self._evidence(state, obj, p, grip)
            if finding is not None:
                found.append(finding)
        lid_open = self.lid is not None and not holds(state, "closed", self.lid)
        if lid_open and placed == len(self.objects):
            touching = bool(state.get("touched", {}).get(self.lid, False))
            lid_pos = np.asarray(state["pos"][self.lid], dtype=float)
            found.append(Finding("unclosed_lid", self.lid, "close" if touching else "reach",
                                 float(np.linalg.norm(lid_pos - grip))))
        return found

    def _evidence(self, state, obj: str, p: np.ndarray, grip: np.ndarray) -> Finding | None:
        holds, task = self._gates.holds, self.task
        distance = float(np.linalg.norm(p - grip))
        goal = self._info[obj].goal
        if holds(state, "holding", obj):
            if task == "sorting_vegetables":
                return None  # carrying a vegetable is no failure of the catalog
            goal_xy = np.asarray(state["pos"][goal], dtype=float)[:2]
            sideways = float(np.linalg.norm(p[:2] - goal_xy))
            if task == "soda_can_disposal" and self.scope == "attended" and sideways > BIN_REACH:
                return None
            failure = ("can_held_not_released" if task == "soda_can_disposal"
                       else "object_grasped_not_inserted")
            over = sideways < self._info[goal].attrs.get("radius", 0.0)
            return Finding(failure, obj, "release" if over else "transport", distance)
        stage = "grasp" if distance < NEAR_OBJECT else "reach"
        if task == "sorting_vegetables":
            klass = self._info[obj].klass
            wrong = [r for r in self.receptacles if r != goal and holds(state, "inside", obj, r)]
            if wrong:
                return Finding(f"wrong_{klass}_receptacle", obj, stage, distance, wrong[0])
            if holds(state, "on_surface", obj, "table"):
                if not self._counts(p, grip, "table"):
                    return None
                return Finding("dropped_vegetable_on_table", obj, stage, distance, "table")
            return Finding("dropped_vegetable_on_ground", obj, stage, distance, "floor")
        if task == "soda_can_disposal":
            if holds(state, "on_surface", obj, "table"):
                lying = p[2] < self._surface_height("table") + LYING_Z
                if not lying and not self._counts(p, grip, "table"):
                    return None
                return Finding("fallen_can_on_table", obj, stage, distance, "table")
            return Finding("dropped_can_on_ground", obj, stage, distance, "floor")
        failure = "dropped_box" if obj == "camera_box" else "dropped_cable"
        on_floor = holds(state, "on_surface", obj, "floor")
        if on_floor and not self._counts(p, grip, "floor"):
            return None
        return Finding(failure, obj, stage, distance, "floor" if on_floor else "table")

    def _counts(self, p: np.ndarray, grip: np.ndarray, surface: str) -> bool:
        """Does an object where the task starts it count as failed evidence (see ``scope``)?"""
        if self.scope == "all":
            return True
        low, high = ATTEND_ABOVE[surface]
        above = grip[2] - p[2]
        return bool(low < above < high and np.linalg.norm(grip[:2] - p[:2]) < ATTEND_SIDEWAYS)

    def _surface_height(self, surface: str) -> float:
        return float(self._info[surface].attrs["height"])

    # ---- speaking like a VLM --------------------------------------------------------------------

    def describe(self, finding: Finding) -> dict[str, Any]:
        """The descriptor a VLM would give for ``finding`` (after the confusion model)."""
        rng = self.rng
        failure = finding.failure if self.confusion is None else self.confusion(finding.failure)
        decl = self.decl.failure(failure)
        stages = [s.name for s in decl.stages]
        stage = finding.stage if finding.stage in stages else stages[0]
        confident = failure == finding.failure
        confidence = rng.uniform(0.75, 0.98) if confident else rng.uniform(0.55, 0.85)
        return {
            "task": self.task,
            "failure": self._say(failure, list(decl.aliases)),
            "stage": self._say(stage, self._stage_aliases(stage)),
            "entities": self._entities_for(failure, finding),
            "confidence": round(float(confidence), 3),
            "reward_mask": failure_mask(self.task, failure),
        }

    def _stage_aliases(self, stage: str) -> list[str]:
        decl = next(s for s in self.decl.stages if s.name == stage)
        return list(decl.aliases)

    def _say(self, name: str, aliases: list[str]) -> str:
        """A name or one of its aliases, written the way a person might."""
        words = [name.replace("_", " "), *aliases]
        text = words[int(self.rng.integers(len(words)))]
        style = int(self.rng.integers(3))
        if style == 1:
            return text[:1].upper() + text[1:]
        if style == 2:
            return text.title()
        return text

    def _label(self, entity: str) -> str:
        """How a person names an entity: its class's or its own aliases, never ``can_2``."""
        klass = self._info[entity].klass
        decl = self._classes[klass] if klass is not None else self._entities[entity]
        return self._say(decl.name, list(decl.aliases))

    def _entities_for(self, failure: str, finding: Finding) -> list[str]:
        decl = self.decl.failure(failure)
        obj = self._subject(decl, finding.obj)
        named = [self.gripper]
        if obj == self.lid:
            named += [self.lid, "toolbox"]
        else:
            named.append(obj)
            goal = self._info[obj].goal
            if goal is not None:
                named.append(goal)
            named += self._context(failure, finding)
        labels, seen = [], set()
        for entity in named:
            label = self._label(entity)
            if normalize_label(label) not in seen:
                seen.add(normalize_label(label))
                labels.append(label)
        if self.rng.uniform() < self.distractor_rate:
            spare = [e for e in self._safe_distractors(decl)
                     if normalize_label(self._label(e)) not in seen]
            if spare:
                labels.append(self._label(spare[int(self.rng.integers(len(spare)))]))
        return labels

    def _subject(self, decl, obj: str) -> str:
        """The object the (possibly confused) failure is about: the detected one, unless the
        failure's object role draws from another class (then an instance of that class)."""
        if decl.name == "unclosed_lid":
            return self.lid
        role = decl.role("obj")
        if role is None or role.source is None:
            return obj
        allowed = vocabulary(self.decl).entities.get(normalize_label(role.source.name), ())
        return obj if obj in allowed else allowed[0]

    def _context(self, failure: str, finding: Finding) -> list[str]:
        """Entities a person mentions besides the object and its goal: where it lies."""
        if failure.startswith("wrong_"):
            return [finding.where] if finding.where in self.receptacles else []
        if failure in ("dropped_vegetable_on_table", "fallen_can_on_table"):
            return ["table"]
        if failure in ("dropped_vegetable_on_ground", "dropped_can_on_ground", "dropped_box",
                       "dropped_cable"):
            return ["floor"]
        return []

    def _safe_distractors(self, decl) -> list[str]:
        """Entities that fill none of the failure's roles whatever the state: a role takes an
        entity of its kinds (restricted to its ``from`` label, if any)."""
        vocab = vocabulary(self.decl)
        takes: set[str] = set()
        for role in decl.roles:
            kinds = {k.name for k in role.kinds}
            pool = (vocab.entities.get(normalize_label(role.source.name), ())
                    if role.source is not None else tuple(self._info))
            takes.update(e for e in pool if self._info[e].kind in kinds)
        return [e for e in self._info if e not in takes]


def require_known_failures(task: str, failures) -> None:
    """A usage error naming the fix when a failure is one this detector cannot recognize.

    It reads the evidence of the shipped failures only (module docstring); a failure declared in
    a ``--spec`` file alone would never be reported, and every trial would silently run the base
    alone. ``declared`` (the canonical descriptor of the failure the env was reset into) tests the
    residual and the dispatcher without failure detection; a VLM can name any declared failure.
    """
    shipped = {f.name for f in task_decl(task).failures} if task in RELATED else set()
    unknown = [f for f in failures if f not in shipped]
    if unknown:
        raise UsageError(
            f"expected failures the simulator-state detector can recognize ({', '.join(sorted(shipped))}), "
            f"found {', '.join(repr(f) for f in unknown)}: it knows the shipped failures' evidence only; "
            "use --detector declared (a perfect detector that reports the failure the env was reset "
            "into) or --detector recospec.vlm.detector:make_detector (a VLM, docs/vlm.md)")


def make_detector(spec: Any = None, task: str | None = None, env: Any = None,
                  confusion: Any = False, seed: int | None = 0, **_options: Any) -> SimStateDetector:
    """The factory ``recospec detect --detector sim`` and ``detector-eval`` call.

    Same signature as :func:`recospec.vlm.detector.make_detector`; ``spec`` and ``env`` are
    accepted for that symmetry (the detector reads the task's shipped spec and the state it is
    given). ``confusion`` turns the paper's per-task confusion model on.
    """
    if task is None:
        raise UsageError("expected a task for the simulator-state detector, found none")
    return SimStateDetector(task, confusion=bool(confusion), seed=int(seed or 0))
