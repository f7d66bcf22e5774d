"""Hand-written recovery controllers, one per failure, driven by the compiled reward's roles.

A :class:`ScriptedRecovery` is what a perfectly trained residual policy would do from a
failure state: it reads the roles the compiled descriptor settled on the trigger state
(``reward.bindings[0]``: ``obj``, ``target``, ``lid``) and fixes exactly that failure:

- an object on the table, on the floor or in the wrong receptacle: pick it up again, carry it
  over its target receptacle (a free spot), set it down inside and let go;
- ``can_held_not_released``: carry the held can over the bin's opening, lower it in, let go;
- ``object_grasped_not_inserted``: carry the held object over the toolbox, set it in, let go;
- ``unclosed_lid``: go round the open lid and push it shut.

Like the base it is closed-loop: when its plan runs out without repairing the failure (a grasp
that missed), or the object it carries slips out, it plans again from what it sees
(``attempts`` counts its plans). Objects are set down inside (still held when they pass below
the rim) rather than dropped from above, so the Q-score rises while the gripper is still at the object: the compiled reward's
grasp and distance potentials then show the recovery's progress.

It has the :class:`recospec.ports.BasePolicy` shape (``reset``, ``act`` -> action and latent)
so that a demo or an evaluation can swap it for the base policy; its latent is empty
(``latent_dim = 0``): it is a stand-in for the whole corrected policy, not for a VLA. With full
authority it replaces the base until it is :attr:`~ScriptedRecovery.done`; the closed-loop base
then plans the rest of the task from the state the recovery left (recospec/fetch/ceiling.py).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from recospec.errors import UsageError
from recospec.fetch import skills as S
from recospec.fetch import weakness as W
from recospec.fetch.controllers import CLOSE, OPEN, Phase, Script, fixed
from recospec.fetch.failures import FAILURES
from recospec.fetch.observation import ObsView, obs_layout
from recospec.fetch.tasks import TASKS

HELD = ("can_held_not_released", "object_grasped_not_inserted")
BIN_OPENING_Z = 0.45  # a held can goes over the bin's opening at least this high
SETTLED = 0.05  # m/s: a let-go object this slow has come to rest where it is


class ScriptedRecovery:
    """The recovery of ``failure`` in ``task`` for the roles ``bindings`` (role -> entity)."""

    latent_dim = 0

    def __init__(self, task: str, failure: str, bindings: Mapping[str, str]):
        if task not in TASKS or failure not in FAILURES.get(task, {}):
            raise UsageError(f"expected a failure of a Fetch task, found {task!r} / {failure!r}")
        needed = ("lid",) if failure == "unclosed_lid" else ("obj", "target")
        missing = [r for r in needed if r not in bindings]
        if missing:
            raise UsageError(f"expected the roles {list(needed)} in the bindings, found "
                             f"{sorted(bindings)} (missing {missing})")
        self.task, self.failure, self.bindings = TASKS[task], failure, dict(bindings)
        self.layout = obs_layout(self.task)
        self.safe_z = S.TRANSIT[task]
        self.script: Script | None = None
        self.attempts = 0
        self._done = False
        self._carrying = (0, 0)

    def reset(self, *, seed: int | None = None, info: Mapping[str, Any] | None = None) -> None:
        self.script = None
        self.attempts = 0
        self._done = False

    def act(self, observation) -> tuple[np.ndarray, np.ndarray]:
        view = ObsView(self.layout, observation)
        repaired = self.repaired(view)
        if self.script is None or (not repaired and self._retry(view)):
            self.script = Script(self._plan(view))
            self.attempts += 1
        obj = self.bindings.get("obj")
        self._done = repaired and (self.failure == "unclosed_lid" or (
            not W.held(self.task, view, obj) and np.linalg.norm(view.vel(obj)) < SETTLED))
        return self.script.act(view).astype(np.float32), np.zeros(0)

    @property
    def phase(self) -> str:
        return "idle" if self.script is None else self.script.phase.name

    @property
    def done(self) -> bool:
        """The failure is repaired, as of the last observation acted on: the object let go and
        at rest inside its target, or the lid shut. Where a controller hands back to the
        closed-loop base policy."""
        return self._done

    def repaired(self, view: ObsView) -> bool:
        """The failure's own condition: the object inside its target, or the lid shut (within
        the spec's closed tolerance, 0.1 rad)."""
        if self.failure == "unclosed_lid":
            return abs(view.angle(self.bindings["lid"])) < 0.1
        return S.inside(self.task, self.bindings["target"], view.pos(self.bindings["obj"]))

    def _retry(self, view: ObsView) -> bool:
        """Closed loop, like the base: plan again from what it sees when the plan has run out
        without repairing the failure, or when the object it is carrying is no longer held."""
        if self.script.finished:
            return not self.repaired(view)
        start, end = self._carrying
        return (start <= self.script.index < end
                and not W.held(self.task, view, self.bindings["obj"], closing=True))

    # ---- plans ------------------------------------------------------------------------------

    def _plan(self, view: ObsView) -> list[Phase]:
        z = self.safe_z
        self._carrying = (0, 0)  # phase indices during which the object must stay held
        if self.failure == "unclosed_lid":
            return [*S.push_lid(z, self.bindings["lid"]), S.hold_forever(None, OPEN)]
        obj, target = self.bindings["obj"], self.bindings["target"]
        hang = S.HANG.get(self.task.objects[obj].name, S.DEFAULT_HANG)
        spot = S.set_down_point(self.task, target, obj,
                                S.free_spot(self.task, view, target, obj, hang))
        holding = self.failure in HELD and W.held(self.task, view, obj, closing=True)
        if self.failure == "can_held_not_released" and holding:
            over = np.array([spot[0], spot[1], max(view.grip[2], BIN_OPENING_Z)])
            self._carrying = (0, 2)
            return [Phase("carry", fixed(over), CLOSE, tol=0.02, max_steps=40, obj=obj,
                          goal=spot),
                    *S.place(spot, over[2], obj, max_lower=None)[1:],
                    S.hold_forever(None, OPEN)]
        phases: list[Phase] = []
        if not holding:
            if self.task.hinges:
                phases += [S.lift(z, OPEN), *S.round_lid(z, to_outer=False, fingers=OPEN)]
            pick = S.pick(self.task, obj, z, opening=S.pick_opening(self.task, view, obj))
            phases += pick
            start = len(phases) - 1  # the pick's lift, after its close
        else:
            phases.append(S.lift(z, CLOSE))
            start = 0
        self._carrying = (start, len(phases) + 2)  # until the place's release
        return [*phases, *S.place(spot, z, obj, max_lower=None), S.hold_forever(None, OPEN)]
