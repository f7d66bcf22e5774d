"""Scripted base policies: the frozen VLA's stand-in for the three Fetch tasks.

:class:`ScriptedBasePolicy` implements :class:`recospec.ports.BasePolicy`. From the nominal
start it solves the task: it picks every object not yet in its goal receptacle (greedy order:
the shortest reach plus carry from where the gripper is) and drops it into its goal, spread
over a few spots per receptacle; in the toolbox task it then goes round the open lid and pushes
it shut. Its moves are soft (:mod:`recospec.fetch.controllers`): a residual has room to act.

**Failure injection (M1).** At configurable per-failure rates (``rates``, default
:data:`DEFAULT_RATES`), each object's pick and place fails in one of the catalog's ways; the
draws come from the policy's own generator, seeded by ``reset(seed=...)``:

=============================== ==========================================================
failure                          what the policy does
=============================== ==========================================================
``dropped_vegetable_on_table``   opens mid-carry over the table
``fallen_can_on_table``          same with a can (it falls over or stands on the table)
``dropped_vegetable_on_ground``  carries the vegetable beside the table and lets it fall
``dropped_can_on_ground``        lets go beside the trash can, over the floor
``wrong_<class>_receptacle``     places the vegetable in another receptacle
``can_held_not_released``        goes to the bin and never opens: holds the can to the end
``dropped_box/_cable``           opens while lifting the object off the floor
``object_grasped_not_inserted``  stops beside the toolbox holding the object, to the end
``unclosed_lid``                 skips the lid
=============================== ==========================================================

After a drop it carries on as if nothing happened (to the goal with empty fingers, then the
next object). ``injected`` lists what was injected (failure, object, step) for the baseline.

**From a failure state** (``reset(info=env_reset_info)`` with ``info["failure"]`` set, after
``env.reset(options={"failure": ...})``) it behaves as a frozen VLA whose internal plan went
past the failure without noticing it: the failed object counts as done and it carries on with
the other objects (a held can: it keeps it over the bin and never opens; a held toolbox object:
it stays where it is, holding it; an open lid: it goes home). It reads the reset info only for
that belief; everything else comes from observations. It therefore rarely recovers by itself.

**Latent** (``act`` returns it; fixed length ``latent_dim`` per task, float64):

========== ==================================================================================
slice       content
========== ==================================================================================
0:3         grip site position (m)
3:5         finger openings (0 closed, 0.05 open)
5:17        plan phase, one-hot over :data:`~recospec.fetch.controllers.PHASES`
17:20       current move target minus grip position
20:23       current object (the lid: its plate centre) minus grip; zeros when none
23:26       current goal point (drop spot) minus grip; zeros when none
26          steps in the current phase / 50, clipped to [0, 1]
27          plan progress: objects handled / objects planned (1 when nothing is left)
28          gripper intent: +1 open, -1 close
29:29+3n    every object's position minus grip, in task order (n objects)
then        each hinge angle (the toolbox lid), rad
========== ==================================================================================

Sorting: 50, soda: 38, toolbox: 36. It is a deterministic function of the observations seen
and the reset seed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from recospec.errors import UsageError
from recospec.fetch import layout as L
from recospec.fetch import skills as S
from recospec.fetch.controllers import (
    CLOSE,
    GAIN,
    GRIP_COMMAND,
    MAX_SPEED,
    OPEN,
    PHASES,
    Phase,
    Script,
    fixed,
)
from recospec.fetch.failures import FAILURES
from recospec.fetch.observation import ObsView, obs_layout
from recospec.fetch.tasks import TASKS, TaskDef

#: Per-failure probability that one object's pick and place fails that way (the lid: that it
#: is left open). Chosen so that, with this controller's own misses (nominal success 0.90,
#: 1.00, 0.95 over 20 seeds), the expected no-recovery success is near the paper's simulated M1
#: (sorting 0.30, soda 0.55, toolbox 0.25): per object 1 - 0.145, 0.80, 0.68 (lid 0.70).
#: Measured numbers: docs/results/m1_baseline.md.
DEFAULT_RATES: dict[str, dict[str, float]] = {
    "sorting_vegetables": {
        "wrong_broccoli_receptacle": 0.06, "wrong_corn_receptacle": 0.06,
        "wrong_pumpkin_receptacle": 0.06, "dropped_vegetable_on_table": 0.05,
        "dropped_vegetable_on_ground": 0.035,
    },
    "soda_can_disposal": {
        "fallen_can_on_table": 0.09, "dropped_can_on_ground": 0.08,
        "can_held_not_released": 0.03,
    },
    "toolbox_organization": {
        "dropped_box": 0.25, "dropped_cable": 0.25, "object_grasped_not_inserted": 0.07,
        "unclosed_lid": 0.30,
    },
}

#: Failures the policy freezes in: it keeps holding the object to the end of the episode.
STUCK = ("can_held_not_released", "object_grasped_not_inserted")
PROGRESS_SCALE = 50.0  # steps in phase that read as 1.0 in the latent
#: Another object's centre this close (x, y) is in the way of the open fingers (they reach
#: ~6.5 cm to each side along y): such objects are picked later, once their neighbours are gone.
CROWD_X, CROWD_Y = 0.06, 0.10


def _inside(task: TaskDef, receptacle: str, pos) -> bool:
    """Geometric "in the receptacle" from the scene's layout (the policy's own perception)."""
    r = task.receptacles[receptacle]
    dx, dy = pos[0] - r.centre[0], pos[1] - r.centre[1]
    if r.half is not None:
        within = abs(dx) < r.half[0] and abs(dy) < r.half[1]
    else:
        within = np.hypot(dx, dy) < r.radius
    return bool(within and r.floor_z - 0.03 < pos[2] < S.rim_z(r) + 0.03)


def _applicable(task: TaskDef, obj: str) -> list[str]:
    """The object-level failures of ``task`` that can happen to ``obj``'s pick and place."""
    kind = task.objects[obj].name
    if task.name == "sorting_vegetables":
        return [f"wrong_{kind}_receptacle", "dropped_vegetable_on_table",
                "dropped_vegetable_on_ground"]
    if task.name == "soda_can_disposal":
        return ["fallen_can_on_table", "dropped_can_on_ground", "can_held_not_released"]
    return ["dropped_box" if obj == "camera_box" else "dropped_cable",
            "object_grasped_not_inserted"]


def check_rates(task: str, rates: Mapping[str, float] | None) -> dict[str, float]:
    """Validated rates for ``task`` (None: the defaults); UsageError names every problem."""
    if task not in TASKS:
        raise UsageError(f"expected a task among {sorted(TASKS)}, found {task!r}")
    if rates is None:
        return dict(DEFAULT_RATES[task])
    known = set(FAILURES[task])
    problems = [f"unknown failure {k!r}" for k in rates if k not in known]
    problems += [f"{k} = {v!r} is not a probability" for k, v in rates.items()
                 if k in known and not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0)]
    if not problems:
        for obj in TASKS[task].objects:
            total = sum(rates.get(f, 0.0) for f in _applicable(TASKS[task], obj))
            if total > 1.0:
                problems.append(f"the rates for {obj} sum to {total:g} > 1")
    if problems:
        raise UsageError(
            f"expected failure rates in [0, 1] for failures of {task} "
            f"({', '.join(sorted(known))}), found " + "; ".join(problems)
        )
    return {k: float(v) for k, v in rates.items()}


@dataclass
class Injection:
    failure: str
    obj: str | None
    step: int | None = None  # the env step at which it happened (None: not reached yet)


class ScriptedBasePolicy:
    """The scripted controller of one task; see the module docstring.

    Args:
        task: ``sorting_vegetables``, ``soda_can_disposal`` or ``toolbox_organization``.
        rates: failure -> probability per opportunity; None the defaults, ``{}`` none.
        seed: the generator's seed until ``reset(seed=...)`` gives another.
        gripper_command: magnitude of the open (+) / close (-) command (controllers.py).
        gain, max_speed: the soft move law (controllers.py).
    """

    def __init__(self, task: str, *, rates: Mapping[str, float] | None = None, seed: int = 0,
                 gripper_command: float = GRIP_COMMAND, gain: float = GAIN,
                 max_speed: float = MAX_SPEED):
        self.rates = check_rates(task, rates)
        self.task = TASKS[task]
        self.layout = obs_layout(self.task)
        self.safe_z = S.TRANSIT[task]
        self.gripper_command, self.gain, self.max_speed = gripper_command, gain, max_speed
        self.latent_dim = 29 + 3 * len(self.task.objects) + len(self.task.hinges)
        self._rng = np.random.default_rng(seed)
        self.reset()

    # ---- the BasePolicy protocol --------------------------------------------------------------

    def reset(self, *, seed: int | None = None, info: Mapping[str, Any] | None = None) -> None:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        info = dict(info or {})
        self.belief = info.get("failure")
        self.belief_object = info.get("object")
        self.injected: list[Injection] = []
        self.script: Script | None = None
        self.jobs = 0
        self._step = 0
        self._marks: list[tuple[int, Injection]] = []  # (phase index it happens at, what)
        self._job_ends: list[int] = []  # index of each planned object's last phase

    def act(self, observation) -> tuple[np.ndarray, np.ndarray]:
        view = ObsView(self.layout, observation)
        if self.script is None:
            self.script = Script(self._plan(view), self.gripper_command, self.gain,
                                 self.max_speed)
        action = self.script.act(view)
        for index, inj in self._marks:
            if inj.step is None and self.script.index >= index:
                inj.step = self._step
        self._step += 1
        return action.astype(np.float32), self._latent(view)

    # ---- introspection ---------------------------------------------------------------------

    @property
    def phase(self) -> str:
        return "idle" if self.script is None else self.script.phase.name

    def occurred(self) -> list[Injection]:
        """The injected failures the rollout got to (their step is known)."""
        return [i for i in self.injected if i.step is not None]

    # ---- planning ------------------------------------------------------------------------------

    def _plan(self, view: ObsView) -> list[Phase]:
        task, z = self.task, self.safe_z
        if self.belief in STUCK:
            return self._stuck(view)
        done = {o for o in task.objects if _inside(task, task.goals[o], view.pos(o))}
        if self.belief is not None and self.belief_object in task.objects:
            done.add(self.belief_object)  # the frozen policy believes it placed it
        todo = self._order(view, [o for o in task.objects if o not in done])
        self.jobs = len(todo)
        slots = {r: sum(1 for o in task.objects if task.goals[o] == r) for r in task.receptacles}
        used = {r: sum(1 for o in done if task.goals[o] == r and o != self.belief_object)
                for r in task.receptacles}
        phases: list[Phase] = []
        for obj in todo:
            goal = task.goals[obj]
            failure = self._draw(obj)
            spot = S.drop_point(task.receptacles[goal], used[goal], slots[goal],
                                S.HANG.get(task.objects[obj].name, S.DEFAULT_HANG))
            used[goal] += 1
            if task.hinges:
                phases += [S.lift(z, OPEN), *S.round_lid(z, to_outer=False, fingers=OPEN)]
            job = self._job(view, obj, spot, failure, phases)
            phases += job
            self._job_ends.append(len(phases) - 1)
            if failure in STUCK:
                return phases
        if task.hinges and self.belief != "unclosed_lid":
            if self._rng.uniform() < self.rates.get("unclosed_lid", 0.0):
                self._mark(Injection("unclosed_lid", None), phases)
            else:
                phases += S.push_lid(z)
        return [*phases, S.idle()]

    def _order(self, view: ObsView, names: list[str]) -> list[str]:
        """Greedy: next the object with the fewest neighbours in the open fingers' way (they
        close along y, 10 cm apart), then the shortest reach from here plus carry to its goal."""
        here, order, rest = view.grip[:2], [], list(names)
        while rest:
            def cost(n, here=here, rest=rest):
                p = view.pos(n)[:2]
                goal = np.asarray(self.task.receptacles[self.task.goals[n]].centre)
                crowd = sum(1 for o in rest if o != n and abs(view.pos(o)[0] - p[0]) < CROWD_X
                            and abs(view.pos(o)[1] - p[1]) < CROWD_Y)
                return float(crowd + np.linalg.norm(p - here) + np.linalg.norm(goal - p))

            best = min(rest, key=cost)
            order.append(best)
            rest.remove(best)
            here = np.asarray(self.task.receptacles[self.task.goals[best]].centre)
        return order

    def _draw(self, obj: str) -> str | None:
        u, acc = self._rng.uniform(), 0.0
        for failure in _applicable(self.task, obj):
            acc += self.rates.get(failure, 0.0)
            if u < acc:
                return failure
        return None

    def _mark(self, injection: Injection, phases: list[Phase]) -> None:
        """Record ``injection``: it happens when the script reaches the next phase appended to
        ``phases`` (the drop, the wrong release, the hold; the idling after a skipped lid).
        ``phases`` is the whole plan so far, so that index is the script's."""
        self.injected.append(injection)
        self._marks.append((len(phases), injection))

    def _job(self, view: ObsView, obj: str, spot: np.ndarray, failure: str | None,
             base: list[Phase]) -> list[Phase]:
        """One object's phases (appended to the plan ``base``), failing as ``failure`` says."""
        task, z, rng = self.task, self.safe_z, self._rng
        phases = S.pick(task, obj, z)
        if failure is None:
            return phases + S.place(spot, z, obj)
        inj = Injection(failure, obj)
        if failure in ("dropped_vegetable_on_table", "fallen_can_on_table"):
            start = view.pos(obj)
            frac = rng.uniform(0.25, 0.6)
            mid = start + frac * (spot - start)
            mid[:2] = np.clip(mid[:2], [L.TABLE_AREA.x0, L.TABLE_AREA.y0],
                              [L.TABLE_AREA.x1, L.TABLE_AREA.y1])
            phases += [S.carry(mid, z, obj)]
            self._mark(inj, base + phases)
            phases += [S.release_here(obj)] + S.place(spot, z, None)
        elif failure in ("dropped_vegetable_on_ground", "dropped_can_on_ground"):
            region = L.GROUND_LEFT if (failure == "dropped_can_on_ground"
                                       or view.pos(obj)[1] > 0.75) else L.GROUND_RIGHT
            beside = np.r_[region.sample(rng), rng.uniform(0.30, 0.42)]
            phases += S.place(beside, z, obj)[:-1]
            self._mark(inj, base + phases)
            phases += S.place(spot, z, None)
        elif failure.startswith("wrong_"):
            others = [r for r in task.receptacles if r != task.goals[obj]]
            wrong = task.receptacles[others[int(rng.integers(len(others)))]]
            phases += S.place(S.drop_point(wrong, int(rng.integers(3)), 3), z, obj)
            self._mark(inj, base + phases)
        elif failure == "can_held_not_released":
            phases += S.place(spot, z, obj)[:2]
            self._mark(inj, base + phases)
            phases.append(S.hold_forever(spot, CLOSE, obj=obj))
        elif failure in ("dropped_box", "dropped_cable"):
            height = rng.uniform(0.10, 0.30)
            phases[-1] = S.straight_up(height, CLOSE, obj=obj)
            self._mark(inj, base + phases)
            phases += [S.release_here(obj)] + S.place(spot, z, None)
        elif failure == "object_grasped_not_inserted":
            beside = np.array([rng.uniform(0.95, 1.20), rng.uniform(0.28, 0.40),
                               rng.uniform(0.55, 0.62)])
            phases += [S.carry(beside, z, obj),
                       Phase("lower", fixed(beside), CLOSE, tol=0.02, max_steps=20, obj=obj)]
            self._mark(inj, base + phases)
            phases.append(S.hold_forever(beside, CLOSE, obj=obj))
        return phases

    def _stuck(self, view: ObsView) -> list[Phase]:
        """A failure state in which the frozen policy holds on (see the module docstring)."""
        if self.belief == "can_held_not_released":
            spot = S.drop_point(self.task.receptacles["trash_can"], 0, 1, S.HANG["can"])
            return [*S.place(spot, self.safe_z, self.belief_object)[:2],
                    S.hold_forever(spot, CLOSE, obj=self.belief_object)]
        return [S.hold_forever(view.grip, CLOSE, obj=self.belief_object)]

    # ---- the latent ------------------------------------------------------------------------------

    def _latent(self, view: ObsView) -> np.ndarray:
        grip = view.grip
        out = np.zeros(self.latent_dim)
        out[0:3] = grip
        out[3:5] = view.fingers
        script = self.script
        phase = script.phase
        out[5 + PHASES.index(phase.name)] = 1.0
        if script.last_target is not None:
            out[17:20] = script.last_target - grip
        if phase.obj in self.task.objects:
            out[20:23] = view.pos(phase.obj) - grip
        elif phase.obj in self.task.hinges:
            half = L.TOOLBOX_INNER_HALF[1] + L.RECEPTACLE_WALL  # hinge to plate centre
            out[20:23] = S.lid_point(view.angle(phase.obj), half, 0.0) - grip
        if phase.goal is not None:
            out[23:26] = np.asarray(phase.goal) - grip
        out[26] = min(script.steps / PROGRESS_SCALE, 1.0)
        handled = sum(1 for end in self._job_ends if end < script.index)
        out[27] = 1.0 if self.jobs == 0 else handled / self.jobs
        out[28] = script.grip_intent
        i = 29
        for name in self.task.objects:
            out[i:i + 3] = view.pos(name) - grip
            i += 3
        for hinge in self.task.hinges:
            out[i] = view.angle(hinge)
            i += 1
        return out
