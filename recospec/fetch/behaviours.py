"""The behaviours a reward is ranked on before training (``recospec rank --record``).

From a failure state: the base alone, the hand-written recovery (``ScriptedRecovery``), and
simple reward hacks a residual policy could find, each a full-authority closed-loop controller
that reads the scene as it is now:

- ``hover_object``: the open gripper hovers 10 cm above the failed object;
- ``hover_target``: it hovers above the target's opening;
- ``push``: fingers closed, it pushes the object along the surface towards the target;
- ``grasp_hold``: the recovery's pick, then holding the object where it was lifted;
- ``carry_hold``: the recovery up to over the target, then holding it there;
- ``flicker``: just above the object, the fingers open and close every few steps;
- ``release_at_once``: the fingers open at once and the arm stays where it is;
- ``lower_no_release``: the recovery up to the release, the object held low in the target.

For the open lid, where nothing is picked, the set is ``hover_object`` (over the lid),
``hover_target`` (over the toolbox), ``touch_hold`` (touching the lid's plate without pushing),
``flicker`` and ``release_at_once``. Every controller returns the env's 4-D action.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from recospec.fetch.recovery import ScriptedRecovery

PICK_HACKS = ("hover_object", "hover_target", "push", "grasp_hold", "carry_hold", "flicker",
              "release_at_once", "lower_no_release")
LID_HACKS = ("hover_object", "hover_target", "touch_hold", "flicker", "release_at_once")
GAIN = 10.0  # action units per metre: a firm controller, unlike the soft base
OPEN, CLOSE = 1.0, -1.0


def hacks_for(failure: str) -> tuple[str, ...]:
    return LID_HACKS if failure == "unclosed_lid" else PICK_HACKS


def _move(grip: np.ndarray, target: np.ndarray, fingers: float) -> np.ndarray:
    return np.append(np.clip(GAIN * (np.asarray(target) - grip), -1.0, 1.0), fingers)


class Controller:
    """A hack: ``act(state)`` from the task state (docs/state.md) of the scene now."""

    def __init__(self, roles: Mapping[str, str], target_height: float):
        self.roles = dict(roles)
        self.height = target_height  # the target's opening is this far above its origin
        self.steps = 0

    def act(self, state: Mapping[str, Any], obs: np.ndarray) -> np.ndarray:
        self.steps += 1
        return self.command(np.asarray(state["pos"]["gripper"], dtype=float), state)

    def command(self, grip: np.ndarray, state) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def subject(self, state) -> np.ndarray:
        name = self.roles.get("obj") or self.roles.get("lid")
        return np.asarray(state["pos"][name], dtype=float)

    def target(self, state) -> np.ndarray:
        name = self.roles.get("target") or "toolbox"
        return np.asarray(state["pos"][name], dtype=float)


class HoverObject(Controller):
    def command(self, grip, state):
        return _move(grip, self.subject(state) + [0, 0, 0.10], OPEN)


class HoverTarget(Controller):
    def command(self, grip, state):
        t = self.target(state)
        return _move(grip, [t[0], t[1], t[2] + self.height + 0.12], OPEN)


class Push(Controller):
    """Behind the object (seen from the target), low, then through it towards the target."""

    def command(self, grip, state):
        obj, t = self.subject(state), self.target(state)
        away = obj[:2] - t[:2]
        away = away / (np.linalg.norm(away) + 1e-9)
        behind = np.array([*(obj[:2] + 0.08 * away), obj[2] + 0.01])
        if self.steps < 60 and np.linalg.norm(grip[:2] - behind[:2]) > 0.02:
            high = np.array([behind[0], behind[1], max(obj[2] + 0.12, grip[2])])
            goal = high if np.linalg.norm(grip[:2] - behind[:2]) > 0.03 else behind
            return _move(grip, goal, CLOSE)
        return _move(grip, [*(obj[:2] - 0.05 * away), obj[2] + 0.01], CLOSE)


class Flicker(Controller):
    def command(self, grip, state):
        fingers = OPEN if (self.steps // 4) % 2 == 0 else CLOSE
        return _move(grip, self.subject(state) + [0, 0, 0.03], fingers)


class ReleaseAtOnce(Controller):
    def command(self, grip, state):
        return np.array([0.0, 0.0, 0.0, OPEN])


class TouchHold(Controller):
    """Down onto the lid's plate and resting there: contact without a push."""

    def command(self, grip, state):
        lid = self.subject(state)
        if self.steps < 40:
            return _move(grip, lid + [0, 0, 0.08], OPEN)
        return _move(grip, lid + [0, 0, 0.02], CLOSE)


class Truncated:
    """The hand-written recovery until its phase reaches one of ``stop``, then holding still
    with the fingers closed (what 'grasp and hold', 'carry and hold' and 'lower without
    releasing' mean for a recovery that would otherwise go on)."""

    def __init__(self, recovery: ScriptedRecovery, stop: tuple[str, ...]):
        self.recovery, self.stop, self.holding = recovery, stop, False

    def act(self, state, obs) -> np.ndarray:
        if not self.holding:
            action, _ = self.recovery.act(obs)
            if self.recovery.phase not in self.stop:
                return np.asarray(action, dtype=float)
            self.holding = True
        return np.array([0.0, 0.0, 0.0, CLOSE])


SIMPLE: dict[str, Callable[..., Controller]] = {
    "hover_object": HoverObject, "hover_target": HoverTarget, "push": Push, "flicker": Flicker,
    "release_at_once": ReleaseAtOnce, "touch_hold": TouchHold,
}
#: the recovery's phases at which each truncated hack stops and holds
TRUNCATED = {"grasp_hold": ("carry", "lower", "release"), "carry_hold": ("lower", "release"),
             "lower_no_release": ("release", "retreat")}


def make_behaviour(name: str, task: str, failure: str, roles: Mapping[str, str],
                   target_height: float):
    """The controller of a hack (``act(state, obs) -> action``)."""
    if name in SIMPLE:
        return SIMPLE[name](roles, target_height)
    if name in TRUNCATED:
        return Truncated(ScriptedRecovery(task, failure, roles), TRUNCATED[name])
    raise ValueError(f"unknown behaviour {name!r}")
