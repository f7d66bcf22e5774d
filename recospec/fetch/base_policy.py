"""Scripted base policies: the frozen VLA's stand-in for the three Fetch tasks.

:class:`ScriptedBasePolicy` implements :class:`recospec.ports.BasePolicy`. It acts in
**closed loop**, as a VLA does: it works in *jobs* (pick an object and drop it into its goal;
carry an object it holds to its goal; push the lid shut; go home), plans each job from the
observation at the moment it starts, and checks every step that the job still makes sense (the
object still out of its goal; once grasped, still in its fingers; the lid still open). When a
job is done, or no longer makes sense because the world changed (a residual or a recovery
acted, an object slipped), it plans the next one from what it sees. It never reads the env's
reset info: from a failure state it simply goes for the failed object, as it would after its
own drop.

Like a VLA off-nominal it is brittle there: each situation a failure leaves behind meets a
failure-specific, consistent weakness (:mod:`recospec.fetch.weakness`), small enough for a
bounded residual to correct. :meth:`ScriptedBasePolicy.ideal_action` is the action the same
job would command without its weakness (the oracle residual's reference,
:mod:`recospec.fetch.oracle`).

Job order: the object held first, then one right under the open hand (just let go of), then
the one with the fewest neighbours in the open fingers' way, then the shortest reach plus carry; in the toolbox task the gripper goes round the open
lid to reach the floor and, once both objects are in, pushes the lid shut. Moves are soft
(:mod:`recospec.fetch.controllers`): a residual has room to act. Failure injection (M1):
:mod:`recospec.fetch.injection`.

**Latent** (``act`` returns it; fixed length ``latent_dim`` per task, float64):

========== ==================================================================================
slice       content
========== ==================================================================================
0:3         grip site position (m)
3:5         finger openings (0 closed, 0.05 open)
5:17        job phase, one-hot over :data:`~recospec.fetch.controllers.PHASES`
17:20       current aim (the move target as the base perceives it) minus grip position
20:23       current object (the lid: its plate centre) minus grip; zeros when none
23:26       current goal point (drop spot) minus grip; zeros when none
26          steps in the current phase / 50, clipped to [0, 1]
27          progress: objects it sees in their goal / all objects
28          gripper intent: +1 open, -1 close
29:29+3n    every object's position minus grip, in task order (n objects)
then        each hinge angle (the toolbox lid), rad
========== ==================================================================================

Sorting: 50, soda: 38, toolbox: 36. It is a deterministic function of the observations seen
and the reset seed. Where the aim (17:20) and the object (20:23) disagree by more than the
grasp height, the base is off by its weakness: the latent shows it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from recospec.fetch import layout as L
from recospec.fetch import skills as S
from recospec.fetch import weakness as W
from recospec.fetch.controllers import (
    CLOSE,
    GAIN,
    GRIP_COMMAND,
    MAX_SPEED,
    OPEN,
    PHASES,
    Phase,
    Script,
)
from recospec.fetch.injection import (
    DEFAULT_RATES,
    STUCK,
    Injection,
    check_rates,
    draw,
    failing_phases,
)
from recospec.fetch.observation import ObsView, obs_layout
from recospec.fetch.tasks import TASKS

__all__ = ["DEFAULT_RATES", "STUCK", "Injection", "Job", "ScriptedBasePolicy", "check_rates"]

PROGRESS_SCALE = 50.0  # steps in phase that read as 1.0 in the latent
#: Another object's centre this close (x, y) is in the way of the open fingers (they reach
#: ~6.5 cm to each side along y): such objects are picked later, once their neighbours are gone.
CROWD_X, CROWD_Y = 0.06, 0.10
LID_CLOSED = 0.03  # rad: the lid counts as shut (the spec's `closed` allows 0.1)
MAX_REPLANS = 3  # jobs planned within one step at most (each new job acts at once)


@dataclass
class Job:
    """One job of the closed-loop base: its script and what must stay true while it runs."""

    kind: str  # "pick", "carry", "lid", "idle", "frozen"
    script: Script
    obj: str | None = None
    weakness: W.Weakness | None = None
    #: phase indices [start, end) during which ``obj`` must be in the fingers
    holding: tuple[int, int] = (0, 0)
    #: phase indices before which ``obj`` must still be out of its goal
    before_goal: int = 0
    marks: list[tuple[int, Injection]] = field(default_factory=list)


class ScriptedBasePolicy:
    """The scripted controller of one task; see the module docstring.

    Args:
        task: ``sorting_vegetables``, ``soda_can_disposal`` or ``toolbox_organization``.
        rates: failure -> probability per object; None the defaults, ``{}`` none.
        seed: the generator's seed until ``reset(seed=...)`` gives another.
        gripper_command: magnitude of the open (+) / close (-) command (controllers.py).
        gain, max_speed: the soft move law (controllers.py).
        weaknesses: False gives the same closed-loop base without its off-nominal weaknesses
            (for measurements: what the weaknesses cost).
    """

    def __init__(self, task: str, *, rates: Mapping[str, float] | None = None, seed: int = 0,
                 gripper_command: float = GRIP_COMMAND, gain: float = GAIN,
                 max_speed: float = MAX_SPEED, weaknesses: bool = True):
        self.rates = check_rates(task, rates)
        self.task = TASKS[task]
        self.layout = obs_layout(self.task)
        self.safe_z = S.TRANSIT[task]
        self.gripper_command, self.gain, self.max_speed = gripper_command, gain, max_speed
        self.weaknesses = bool(weaknesses)
        self.latent_dim = 29 + 3 * len(self.task.objects) + len(self.task.hinges)
        self._rng = np.random.default_rng(seed)
        self.reset()

    # ---- the BasePolicy protocol --------------------------------------------------------------

    def reset(self, *, seed: int | None = None, info: Mapping[str, Any] | None = None) -> None:
        """Start an episode. ``info`` (the env's reset info) is accepted and ignored: the base
        plans from what it sees, as a VLA does."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.injected: list[Injection] = []
        self.job: Job | None = None
        self.jobs = 0  # jobs planned so far
        self._step = 0
        self._drawn: set[str] = set()  # objects whose injection draw is done
        self._lid_skipped = False
        self._lid_drawn = False
        self._weak: dict[str, W.Weakness | None] = {}  # per object (and "lid"), see _pick_job

    def act(self, observation) -> tuple[np.ndarray, np.ndarray]:
        view = ObsView(self.layout, observation)
        for _ in range(MAX_REPLANS):
            if self.job is not None and not self.job.script.complete and self._valid(view):
                break
            self.job = self._next_job(view)
            self.job.script.advance(view)
        action = self.job.script.act(view)
        for index, inj in self.job.marks:
            if inj.step is None and self.job.script.index >= index:
                inj.step = self._step
        self._step += 1
        return action.astype(np.float32), self._latent(view)

    def ideal_action(self, observation) -> np.ndarray:
        """What the current job's phase commands for ``observation`` without its weakness.

        Call it after :meth:`act` on the same observation: it reads the phase ``act`` chose
        and changes nothing.
        """
        if self.job is None:
            raise RuntimeError("expected act() before ideal_action(), found no job")
        view = ObsView(self.layout, observation)
        return self.job.script.command(view, ideal=True).astype(np.float32)

    # ---- introspection ---------------------------------------------------------------------

    @property
    def phase(self) -> str:
        return "idle" if self.job is None else self.job.script.phase.name

    @property
    def script(self) -> Script | None:
        return None if self.job is None else self.job.script

    def occurred(self) -> list[Injection]:
        """The injected failures the rollout got to (their step is known)."""
        return [i for i in self.injected if i.step is not None]

    # ---- closed loop -----------------------------------------------------------------------------

    def _in_goal(self, view: ObsView, obj: str) -> bool:
        return W.inside(self.task, self.task.goals[obj], view.pos(obj))

    def _valid(self, view: ObsView) -> bool:
        """Whether the running job still makes sense in what the base sees now."""
        job, index = self.job, self.job.script.index
        if job.kind == "frozen":
            return True
        if job.kind == "idle":
            return not self._todo(view) and not self._lid_open(view)
        if job.kind == "lid":
            return self._lid_open(view)
        if index < job.before_goal and self._in_goal(view, job.obj):
            return False
        start, end = job.holding
        if not start <= index < end:
            return True
        return W.held(self.task, view, job.obj, closing=job.script.grip_intent == CLOSE)

    def _todo(self, view: ObsView) -> list[str]:
        return [o for o in self.task.objects if not self._in_goal(view, o)]

    def _lid_open(self, view: ObsView) -> bool:
        return any(view.angle(h) > LID_CLOSED for h in self.task.hinges) and not self._lid_skipped

    def _script(self, phases: list[Phase]) -> Script:
        return Script(phases, self.gripper_command, self.gain, self.max_speed)

    def _next_job(self, view: ObsView) -> Job:
        self.jobs += 1
        task = self.task
        held = [o for o in task.objects if W.held(task, view, o)]
        todo = self._todo(view)
        for obj in task.objects:
            if obj not in todo:
                self._weak.pop(obj, None)
        for obj in held:
            if obj in todo:
                return self._carry_job(view, obj)
        if todo:
            return self._pick_job(view, self._order(view, todo)[0])
        if self._lid_open(view):
            first, self._lid_drawn = not self._lid_drawn, True
            if first and self._rng.uniform() < self.rates.get("unclosed_lid", 0.0):
                self._lid_skipped = True  # injected: it believes the lid shut and goes home
                inj = Injection("unclosed_lid", None)
                self.injected.append(inj)
                return Job("idle", self._script([S.idle()]), marks=[(0, inj)])
            if "lid" not in self._weak:  # judged at the first lid job, kept for the episode
                self._weak["lid"] = W.lid_weakness(view) if self.weaknesses else None
            weak = self._weak["lid"]
            offset = weak.lid_offset if weak else None
            return Job("lid", self._script(S.push_lid(self.safe_z, offset=offset,
                                                      gentle=weak is not None)),
                       weakness=weak)
        return Job("idle", self._script([S.idle()]))

    def _spot(self, view: ObsView, obj: str) -> np.ndarray:
        hang = S.HANG.get(self.task.objects[obj].name, S.DEFAULT_HANG)
        return S.free_spot(self.task, view, self.task.goals[obj], obj, hang)

    def _around_lid(self) -> list[Phase]:
        if not self.task.hinges:
            return []
        return [S.lift(self.safe_z, OPEN), *S.round_lid(self.safe_z, to_outer=False, fingers=OPEN)]

    def _pick_job(self, view: ObsView, obj: str) -> Job:
        # judged when it goes for the object and kept for it until it is in its goal: a retry
        # right after a miss (fingers closed just above it) no longer shows the cue, but it is
        # the same situation
        weak = W.pick_weakness(self.task, view, obj) if self.weaknesses else None
        weak = weak or self._weak.get(obj)
        self._weak[obj] = weak
        failure = None
        if obj not in self._drawn:
            self._drawn.add(obj)
            failure = draw(self.task, self.rates, obj, self._rng)
        lead = self._around_lid()
        pick = S.pick(self.task, obj, self.safe_z, offset=weak.offset if weak else None,
                      short=weak.short if weak else 0.0,
                      opening=S.pick_opening(self.task, view, obj), gentle=weak is not None)
        close = len(lead) + 4  # index of the pick's "close"
        spot = self._spot(view, obj)
        marks: list[tuple[int, Injection]] = []
        if failure is None:
            rest = S.place(spot, self.safe_z, obj)
            end = len(lead) + len(pick) + 2  # carried until the release
        else:
            rest, at = failing_phases(self.task, view, obj, spot, failure, self.safe_z, self._rng)
            if failure in ("dropped_box", "dropped_cable"):
                pick = pick[:-1]  # its own, lower lift replaces the pick's
            inj = Injection(failure, obj)
            self.injected.append(inj)
            marks.append((len(lead) + len(pick) + at, inj))
            end = len(lead) + len(pick) + at
        phases = [*lead, *pick, *rest]
        job = Job("pick", self._script(phases), obj=obj, weakness=weak,
                  holding=(close + 1, end), before_goal=close, marks=marks)
        if failure in STUCK:
            job.kind = "frozen"
        return job

    def _carry_job(self, view: ObsView, obj: str) -> Job:
        """An object already in the fingers when the job starts: carry it to its goal."""
        weak = W.HELD_AT_START if self.weaknesses else None
        hold = weak is not None and weak.never_releases
        phases = [S.lift(self.safe_z, CLOSE),
                  *S.place(self._spot(view, obj), self.safe_z, obj, hold=hold)]
        end = len(phases) if hold else len(phases) - 2
        return Job("carry", self._script(phases), obj=obj, weakness=weak, holding=(0, end))

    def _order(self, view: ObsView, names: list[str]) -> list[str]:
        """An object right under the open hand first (it has just let go of it); then, greedy,
        the object with the fewest neighbours in the open fingers' way (they close along y,
        10 cm apart), then the shortest reach from here plus carry to its goal."""
        under = sorted((n for n in names if W.under_hand(view, n)),
                       key=lambda n: float(np.linalg.norm(view.pos(n) - view.grip)))
        here, order, rest = view.grip[:2], list(under), [n for n in names if n not in under]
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

    # ---- the latent ------------------------------------------------------------------------------

    def _latent(self, view: ObsView) -> np.ndarray:
        grip = view.grip
        out = np.zeros(self.latent_dim)
        out[0:3] = grip
        out[3:5] = view.fingers
        script = self.job.script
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
        n = len(self.task.objects)
        out[27] = (n - len(self._todo(view))) / n
        out[28] = script.grip_intent
        i = 29
        for name in self.task.objects:
            out[i:i + 3] = view.pos(name) - grip
            i += 3
        for hinge in self.task.hinges:
            out[i] = view.angle(hinge)
            i += 1
        return out
