"""Motion primitives of the scripted controllers: soft, clipped moves and a gripper by sign.

Both the scripted base policies (the frozen VLA's stand-in) and the scripted recoveries are
sequences of :class:`Phase` objects run by a :class:`Script`. Two rules keep the base's
commands from overpowering a residual ``a = clip(a_b + beta * scale * a_r)`` (facts.md,
"A residual-recovery experiment"):

- **Moves are soft.** ``a_xyz = clip(GAIN * (target - grip), -MAX_SPEED, MAX_SPEED)`` with
  ``GAIN = 8`` per metre: a residual of 0.25 shifts the base's resting point by 3.1 cm (gain 10
  would give 2.5 cm), which is what corrects each weakness of recospec/fetch/weakness.py, and
  ``MAX_SPEED = 0.8`` leaves a fifth of the action range free even while the base moves at full
  speed, so the sum is not clipped away. Off-nominal (a job with a weakness,
  recospec/fetch/weakness.py) the base is hesitant near contact: a pick's descent and the lid's
  push move with ``CONTACT_GAIN = 5``, where a residual of 0.25 holds the arm up to 5 cm from
  the base's aim.
- **The gripper is a sign.** Fetch's finger servos target the current opening plus the
  command, so any positive command opens fully and any negative one closes with full force
  (docs/fetch.md). The base commands ``+GRIP_COMMAND`` (open) or ``-GRIP_COMMAND`` (close),
  0.2 by default, never +-1: the fingers do what ``sign(a_b[3] + beta * scale_g * a_r[3])``
  says, so a residual whose gripper contribution exceeds 0.2 against the base flips the
  fingers (``|a_r[3]| > 0.8`` at the paper's uniform scale 0.25; ``> 0.4`` at
  ``recospec.train``'s gripper scale 0.5). ``ScriptedBasePolicy(gripper_command=...)`` changes
  it. While it reaches down to an object the base holds the fingers only as far open as the
  object needs (``Phase.opening``): the command is then ``opening - current opening``, clipped
  to +-``GRIP_COMMAND``, which the servo turns into that opening (and near 0 once there).

A phase ends when its ``until`` test holds (default: the grip site within ``tol`` of the
target) once ``min_steps`` have passed, or after ``max_steps`` whatever happened: a frozen
policy carries on with its plan, it does not wait for the world to agree.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from recospec.fetch.observation import ObsView

GAIN = 8.0  # action units per metre of error
#: The gentler gain of a hesitant base near contact, off-nominal (a pick's descent, the lid's
#: push, in a job with a weakness): a residual of 0.25 holds the arm up to 5 cm from its aim.
CONTACT_GAIN = 5.0
MAX_SPEED = 0.8  # largest |action| per axis the scripted moves command
GRIP_COMMAND = 0.2  # the base's open (+) / close (-) command magnitude
OPEN, CLOSE, KEEP = 1.0, -1.0, 0.0  # gripper intents; KEEP holds the last one
SETTLED_SPEED = 0.02  # m/s: the grip site has (nearly) stopped
SETTLE_MIN_STEPS = 3  # a phase is not judged settled before this many steps

#: Every phase name the scripted controllers use; the latent's one-hot follows this order.
PHASES = ("approach", "descend", "close", "lift", "carry", "lower", "release", "retreat",
          "lid_approach", "lid_push", "hold", "idle")

Target = Callable[[ObsView], np.ndarray]
Until = Callable[[ObsView], bool]


def move_action(grip, target, gain: float = GAIN, max_speed: float = MAX_SPEED) -> np.ndarray:
    """The soft, clipped Cartesian command from ``grip`` towards ``target``."""
    error = np.asarray(target, dtype=np.float64) - np.asarray(grip, dtype=np.float64)
    return np.clip(gain * error, -max_speed, max_speed)


def fixed(point) -> Target:
    p = np.asarray(point, dtype=np.float64)
    return lambda view: p.copy()


@dataclass(eq=False)
class Phase:
    """One leg of a script: go to ``target`` with the fingers ``gripper`` (OPEN/CLOSE/KEEP).

    ``bias`` is a weakness of the base (recospec/fetch/weakness.py): what it adds to the true
    target when it perceives it (a grasp point off to one side, a reach that stops short, a lid
    face seen too near). The phase aims at ``target + bias`` and judges its own end by that aim,
    as a policy with that error would; :meth:`Script.command` with ``ideal=True`` gives the action
    the same phase would command without the error (what a perfect residual restores).
    ``ideal_gripper`` is the same for the fingers: the intent the phase would have without the
    weakness (``OPEN`` for a base that never lets go of what it did not pick itself).
    ``settle``: the phase also ends once the grip site has stopped (< ``SETTLED_SPEED``) within
    this distance of its aim: an arm that came to rest short of its aim (held off by a residual,
    or blocked) is as close as it gets, and a closed-loop policy moves on from there.
    """

    name: str
    target: Target
    gripper: float
    tol: float = 0.015
    max_steps: int = 40
    min_steps: int = 0
    until: Until | None = None
    #: the object (and goal receptacle position) this phase works on, for the latent
    obj: str | None = None
    goal: Sequence[float] | None = None
    #: with ``gripper=OPEN``: hold each finger at this opening (m) instead of fully open
    opening: float | None = None
    bias: Target | None = None
    ideal_gripper: float | None = None
    settle: float | None = None
    #: this phase's move gain instead of the script's (``CONTACT_GAIN`` near contact)
    gain: float | None = None

    def aim(self, view: ObsView, ideal: bool = False) -> np.ndarray:
        target = self.target(view)
        if self.bias is None or ideal:
            return target
        return target + self.bias(view)

    def done(self, view: ObsView, steps: int) -> bool:
        if steps >= self.max_steps:
            return True
        if steps < self.min_steps:
            return False
        if self.settle is not None and steps >= SETTLE_MIN_STEPS and (
                np.linalg.norm(view.grip_vel) < SETTLED_SPEED
                and np.linalg.norm(self.aim(view) - view.grip) < self.settle):
            return True
        if self.until is not None:
            return bool(self.until(view))
        return bool(np.linalg.norm(self.aim(view) - view.grip) < self.tol)


class Script:
    """Runs phases in order; the last phase repeats until it is done, then the script is
    ``complete`` (a job's script; the base policy then plans its next job)."""

    def __init__(self, phases: Sequence[Phase], gripper_command: float = GRIP_COMMAND,
                 gain: float = GAIN, max_speed: float = MAX_SPEED):
        if not phases:
            raise ValueError("a script needs at least one phase")
        self.phases = list(phases)
        self.gripper_command = float(gripper_command)
        self.gain, self.max_speed = float(gain), float(max_speed)
        self.index = 0
        self.steps = 0
        self.grip_intent = OPEN
        self.last_target: np.ndarray | None = None
        self.complete = False

    @property
    def phase(self) -> Phase:
        return self.phases[self.index]

    @property
    def finished(self) -> bool:
        return self.index == len(self.phases) - 1

    def advance(self, view: ObsView) -> None:
        """Move past every phase that is done; the last one done makes the script complete."""
        while not self.complete and self.phase.done(view, self.steps):
            if self.finished:
                self.complete = True
            else:
                self.index += 1
                self.steps = 0

    def act(self, view: ObsView) -> np.ndarray:
        self.advance(view)
        phase = self.phase
        if phase.gripper != KEEP:
            self.grip_intent = phase.gripper
        self.steps += 1
        self.last_target = phase.aim(view)
        return self.command(view)

    def command(self, view: ObsView, ideal: bool = False) -> np.ndarray:
        """The action of the current phase (no state changes); ``ideal``: without the phase's
        weakness (its ``bias`` and ``ideal_gripper``), for the oracle residual."""
        phase = self.phase
        gain = self.gain if phase.gain is None else phase.gain
        move = move_action(view.grip, phase.aim(view, ideal), gain, self.max_speed)
        intent = self.grip_intent
        if ideal and phase.ideal_gripper is not None:
            intent = phase.ideal_gripper
        grip = intent * self.gripper_command
        if phase.opening is not None and intent == OPEN:
            # the servo targets the opening plus the command: this command holds `opening`
            error = phase.opening - float(np.mean(view.fingers))
            grip = float(np.clip(error, -self.gripper_command, self.gripper_command))
        return np.r_[move, grip]
