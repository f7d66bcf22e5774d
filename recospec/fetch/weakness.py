"""What the frozen VLA's stand-in gets wrong off-nominal: one weakness per failure situation.

The scripted base (:mod:`recospec.fetch.base_policy`) acts in closed loop: every job is planned
from what it sees, so a dropped can is simply picked again. A closed-loop VLA is nonetheless
brittle in states its demonstrations never showed (the paper's M1 recovers 0.37): this module
says, for each such state, what the base gets wrong. Each weakness is

- **keyed off what the base perceives** when it starts a job (a lying can, an object on the
  floor, an object in a receptacle, an object right under its open hand, an object already in
  its fingers, a lid seen from its outer side), never off the env's ``info["failure"]``: the
  same state reached any other way (an injected drop, a residual's nudge) meets the same
  weakness;
- **consistent**: a fixed size and direction per situation, so that an actor that sees only
  the base's latent can learn the correction (the latent shows the biased aim beside the true
  object position, the phase and the lid angle);
- **small enough for a bounded residual**: off-nominal the base is hesitant near contact (a
  pick's descent and the lid's push move with ``CONTACT_GAIN`` = 5 per metre), so a residual of
  ``0.25 * a_r`` moves its aim there by up to 5 cm: enough for every shortfall and offset here
  but the lid's, of which it undoes enough; the held object is let go with ``|a_r[3]| > 0.4``
  at the gripper scale 0.5.

=========================== ================================= ===============================
situation the base sees      weakness                          failures that start there
=========================== ================================= ===============================
an object in a receptacle    the reach stops ``RIM_SHORT``     wrong_broccoli_receptacle,
that is not its goal         (4.5 cm) above the grasp height   wrong_corn_receptacle,
                                                               wrong_pumpkin_receptacle
an object on the floor, in   the reach stops ``FLOOR_SHORT``   dropped_vegetable_on_ground,
a task whose objects start   (5.5 cm) short                    dropped_can_on_ground
on the table
a can lying on the table     the grasp point ``LYING_OFFSET``  fallen_can_on_table
                             (6 cm, +y) off its axis
an object right under the    the reach stops                   dropped_vegetable_on_table,
open hand (just let go of)   ``UNDER_HAND_SHORT`` (5 cm) short dropped_box, dropped_cable
an object already in the     it carries it over its goal and   can_held_not_released,
fingers at the job start     lowers it, and never opens        object_grasped_not_inserted
the lid, the first lid job   it sees the lid ``LID_OFFSET``    unclosed_lid
begun on its outer side      (16 cm) along the hinge and
                             pushes beyond its end
=========================== ================================= ===============================

docs/fetch.md ("The base policy") says why a VLA would plausibly show each, and
docs/results/ceiling.md what each leaves of the base alone and what a bounded oracle gets back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from recospec.fetch import layout as L
from recospec.fetch import skills as S
from recospec.fetch.observation import ObsView
from recospec.fetch.skills import inside
from recospec.fetch.tasks import TaskDef

__all__ = ["BY_FAILURE", "Weakness", "held", "inside", "lid_weakness", "on_floor",
           "pick_weakness", "under_hand"]

#: Reaching into a receptacle the descent stops this much above the grasp height.
RIM_SHORT = 0.045
#: Reaching down to the floor (sorting, soda) the descent stops this much above it.
FLOOR_SHORT = 0.055
#: A lying can's grasp point is seen this far off its axis (world frame, m).
LYING_OFFSET = (0.0, 0.06, 0.0)
#: Reaching down to an object right under the open hand, the descent stops this much higher.
UNDER_HAND_SHORT = 0.05
#: Started on the lid's outer side, the base sees the lid this far along its hinge (+x, m):
#: it pushes beyond the lid's far end (x 1.41; the push point is the lid's middle, x 1.30),
#: where neither its fingers (2.7 cm wide) nor its palm touch the lid.
LID_OFFSET = (0.16, 0.0, 0.0)
#: "Right under the open hand", as right after it let go: within this distance sideways, and
#: this far below the grip site (the detector's attention window, recospec/fetch/detector.py:
#: a drop leaves the hand 6-10 cm over the table, 25-40 cm over the floor). A nominal job starts
#: from home (16 cm or more above the table's objects) or a drop spot, far from what it picks.
UNDER_HAND_SIDEWAYS = 0.06
UNDER_HAND_BELOW = {"table": (0.03, 0.13), "floor": (0.15, 0.45)}
FINGERS_OPEN = 0.04  # mean finger opening above which the hand counts as open


@dataclass(frozen=True)
class Weakness:
    """A base weakness: its name (the situation) and what it changes in the job's phases."""

    name: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # grasp-point perception error
    short: float = 0.0  # the descent stops this much higher
    never_releases: bool = False
    lid_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # where it sees the lid


IN_WRONG_RECEPTACLE = Weakness("in_wrong_receptacle", short=RIM_SHORT)
ON_FLOOR = Weakness("on_floor", short=FLOOR_SHORT)
LYING_CAN = Weakness("lying_can", offset=LYING_OFFSET)
UNDER_HAND = Weakness("under_hand", short=UNDER_HAND_SHORT)
HELD_AT_START = Weakness("held_at_start", never_releases=True)
LID_FROM_OUTSIDE = Weakness("lid_from_outside", lid_offset=LID_OFFSET)

#: Each failure of the three specs, and the weakness its state meets (docs and tests).
BY_FAILURE = {
    "wrong_broccoli_receptacle": IN_WRONG_RECEPTACLE,
    "wrong_corn_receptacle": IN_WRONG_RECEPTACLE,
    "wrong_pumpkin_receptacle": IN_WRONG_RECEPTACLE,
    "dropped_vegetable_on_table": UNDER_HAND,
    "dropped_vegetable_on_ground": ON_FLOOR,
    "fallen_can_on_table": LYING_CAN,
    "dropped_can_on_ground": ON_FLOOR,
    "can_held_not_released": HELD_AT_START,
    "dropped_box": UNDER_HAND,
    "dropped_cable": UNDER_HAND,
    "object_grasped_not_inserted": HELD_AT_START,
    "unclosed_lid": LID_FROM_OUTSIDE,
}


def on_floor(pos) -> bool:
    return bool(pos[2] < L.TABLE_TOP - 0.05)


def held(task: TaskDef, view: ObsView, obj: str, closing: bool = False) -> bool:
    """The base's own "it is in my fingers": the object between them and the fingers on it,
    not closed on nothing nor open. The fingers must be no wider than the object there, since
    a reach for it keeps them at least 3 mm wider (recospec/fetch/skills.py ``pick_opening``);
    ``closing`` (the base itself closed them on it) allows 12 mm, for a grip that has shifted
    on the object."""
    d = view.pos(obj) - view.grip
    if not (np.hypot(d[0], d[1]) < 0.04 and -0.10 < d[2] < 0.04):
        return False
    opening = float(np.mean(view.fingers))
    slack = 0.012 if closing else 0.002
    return bool(0.004 < opening < S.object_half_width(task, view, obj) + slack)


def under_hand(view: ObsView, obj: str) -> bool:
    d = view.grip - view.pos(obj)
    low, high = UNDER_HAND_BELOW["floor" if on_floor(view.pos(obj)) else "table"]
    return bool(np.hypot(d[0], d[1]) < UNDER_HAND_SIDEWAYS and low < d[2] < high
                and float(np.mean(view.fingers)) > FINGERS_OPEN)


def pick_weakness(task: TaskDef, view: ObsView, obj: str) -> Weakness | None:
    """The weakness a pick of ``obj`` starting now meets, or None (a nominal pick)."""
    p = view.pos(obj)
    if any(inside(task, r, p) for r in task.receptacles if r != task.goals[obj]):
        return IN_WRONG_RECEPTACLE
    if on_floor(p) and task.start_z > L.FLOOR_Z:
        return ON_FLOOR
    if task.objects[obj].lying is not None and view.axis_up(obj) < 0.5:
        return LYING_CAN
    if under_hand(view, obj):
        return UNDER_HAND
    return None


def lid_weakness(view: ObsView) -> Weakness | None:
    """Started on the lid's outer side (not, as always in nominal runs, from the toolbox)."""
    return LID_FROM_OUTSIDE if view.grip[1] > S.LID_OUTER_Y else None
