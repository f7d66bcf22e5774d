"""Shared test material for the checks: a clean spec to vary, and a one-call loader."""

from __future__ import annotations

from recospec.lang.diagnostics import Diagnostic
from recospec.lang.loader import load

BASE = """\
import "stdlib.reco"

task pick {
  instruction "Pick up the can and put it in the bin."
  components dist, grasp, place
  stage reach
  stage grasp
  entity gripper: gripper
  entity table: surface { height = 0.4 }
  class can[2]: object { aliases "can", "soda can" }
  entity bin: receptacle { aliases "trash bin" radius = 0.1 height = 0.3 }
  goal can -> bin
  success all(c in can: inside(c, bin))
  failure dropped {
    stages reach, grasp
    role gripper: gripper
    role obj: object from can where not inside(obj, goal(obj))
    role target: receptacle where target == goal(obj)
    bind dist(gripper, obj)
    bind grasp(gripper, obj)
    bind place(obj, target) {
      gate reach: holding(obj)
    }
  }
}
"""


def diagnose(text: str) -> list[Diagnostic]:
    """The diagnostics of the spec ``text`` (named case.reco; it may import stdlib.reco)."""
    return load("case.reco", text=text).diagnostics


def codes(text: str) -> list[str]:
    return [d.code for d in diagnose(text)]


def vary(old: str, new: str) -> str:
    """BASE with one exact fragment replaced (which must occur, so a test cannot go stale)."""
    if old not in BASE:
        raise ValueError(f"{old!r} is not in BASE")
    return BASE.replace(old, new)
