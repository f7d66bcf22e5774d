"""Pick, place and push skills as phase lists, from the scenes' own geometry (layout.py).

A skill is a list of :class:`~recospec.fetch.controllers.Phase` for a
:class:`~recospec.fetch.controllers.Script`. Targets are read from the live observation (an
object's position as it is now), except where a phase should keep heading for a fixed point
(a receptacle, a drop spot). Heights come from measurements in docs/fetch.md: over the table the
grip site stops at z ~ 0.417, over the floor patches at z ~ 0.019 (fingertips 0.0185 m lower).
"""

from __future__ import annotations

import functools

import numpy as np

from recospec.fetch import layout as L
from recospec.fetch.controllers import CLOSE, CONTACT_GAIN, KEEP, OPEN, SETTLED_SPEED, Phase, fixed
from recospec.fetch.observation import ObsView
from recospec.fetch.tasks import Receptacle, TaskDef

#: Transit heights over each task's scene (above every rim and every object carried).
TRANSIT = {"sorting_vegetables": 0.56, "soda_can_disposal": 0.62, "toolbox_organization": 0.66}
TABLE_GRIP_Z = 0.418  # lowest grip-site height over the table top
FLOOR_GRIP_Z = 0.02  # lowest grip-site height over the floor
#: An upright can is pinched with the grip site this far above its centre: the palm (5.2 cm
#: above the grip site) must clear the can's top (6 cm above its centre), or it tips the can.
CAN_GRIP_ABOVE = 0.02
#: A held object's lowest point is about this far below the grip site (an upright can: its
#: centre 2 cm below plus half its height; the rest hang at most ~2.5 cm).
HANG = {"can": 0.08}
DEFAULT_HANG = 0.03
RELEASE_CLEARANCE = 0.03  # the held object's lowest point this far above the rim at release
MAX_LOWER = 0.14  # never lower more than this below transit height to let go (the bin)
CLOSE_STEPS = 6  # Fetch's fingers take ~0.1 s (3 steps) to close; a margin
#: Finger opening (each finger, 0.05 fully open) while reaching down to an object of each kind:
#: its widest extent across y plus ~1 cm, so the fingers brush fewer neighbours.
OPENING = {"broccoli": 0.034, "pumpkin": 0.044, "can": 0.047}
RELEASE_STEPS = 5
#: A pick's approach and descent also end once the arm has stopped within this distance of
#: their aim (``Phase.settle``): held off by a residual or blocked, it closes where it is.
SETTLE = 0.07


def grasp_z(task: TaskDef, view: ObsView, obj: str) -> float:
    """The grip-site height for pinching ``obj`` where it lies now."""
    p = view.pos(obj)
    z = p[2]
    if task.objects[obj].lying is not None and view.axis_up(obj) > 0.7:  # an upright can
        z += CAN_GRIP_ABOVE
    floor = FLOOR_GRIP_Z if p[2] < L.TABLE_TOP - 0.05 else TABLE_GRIP_Z
    return float(max(z, floor))


def rim_z(receptacle: Receptacle) -> float:
    return receptacle.floor_z - L.RECEPTACLE_BASE + receptacle.rim


def inside(task: TaskDef, receptacle: str, pos) -> bool:
    """Geometric "in the receptacle" from the scene's layout (the policies' own perception)."""
    r = task.receptacles[receptacle]
    dx, dy = pos[0] - r.centre[0], pos[1] - r.centre[1]
    if r.half is not None:
        within = abs(dx) < r.half[0] and abs(dy) < r.half[1]
    else:
        within = np.hypot(dx, dy) < r.radius
    return bool(within and r.floor_z - 0.03 < pos[2] < rim_z(r) + 0.03)


#: Each finger's thickness along y (its closing axis): its outer face is this far beyond the
#: opening the finger joint reads (which is where its inner face is).
FINGER_THICKNESS = 0.014
FINGER_HALF_WIDTH = 0.0135  # each finger's half width along x
WALL_MARGIN = 0.006  # and the walls are polygons (16 boxes) inside their circle
MIN_OPENING = 0.012
OPENING_CLEARANCE = 0.012  # each finger this far outside the object's widest point
FULL_OPENING = 0.05


def _sphere_points(n: int = 96) -> np.ndarray:
    """``n`` points spread evenly over the unit sphere (a Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5 ** 0.5) * k
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


_UNIT = _sphere_points()
_BOX = np.array([[i, j, k] for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)], float)


def _quat_matrix(q) -> np.ndarray:
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _geom_points(geom) -> np.ndarray:
    """Points on a collision geom's surface, in its own frame."""
    size = np.asarray(geom.size, dtype=np.float64)
    if geom.type == "sphere":
        return size[0] * _UNIT
    if geom.type == "ellipsoid":
        return _UNIT * size[:3]
    if geom.type == "box":
        return _BOX * size[:3]
    ring = _UNIT[:, :2] / np.maximum(np.linalg.norm(_UNIT[:, :2], axis=1, keepdims=True), 1e-9)
    r, half = size[0], size[1]
    rings = [np.c_[r * ring, np.full(len(ring), t)] for t in np.linspace(-half, half, 21)]
    if geom.type == "capsule":
        rings.append(r * _UNIT + np.c_[np.zeros((len(_UNIT), 2)), half * np.sign(_UNIT[:, 2])])
    return np.concatenate(rings)


@functools.cache
def _kind_points(kind) -> np.ndarray:
    """Points on every collision geom of an object kind, in the object's own frame."""
    parts = [_geom_points(g) @ _quat_matrix(g.quat).T + np.asarray(g.pos)
             for g in kind.geoms if g.collides]
    return np.concatenate(parts)


def object_half_width(task: TaskDef, view: ObsView, obj: str) -> float:
    """How far the object reaches along y, to either side of its centre, where the fingers
    come down (within a finger's width in x of its centre): what an open finger must clear."""
    world = _kind_points(task.objects[obj]) @ _quat_matrix(view.quat(obj)).T
    slab = np.abs(world[:, 0]) <= FINGER_HALF_WIDTH + WALL_MARGIN
    return float(np.abs(world[slab, 1]).max()) if slab.any() else 0.0


def pick_opening(task: TaskDef, view: ObsView, obj: str) -> float:
    """How far each finger opens reaching down to ``obj``: its kind's :data:`OPENING` (fully
    open when none), wider where the object as it lies now reaches further along y where the
    fingers come down (a broccoli lying across y), fully open at most. Inside a receptacle
    the fingers open no wider than the room between the object and the inner wall along y
    allows (and never less than just clearing the object), so they reach down beside it
    instead of landing on the rim."""
    half = object_half_width(task, view, obj)
    kind = OPENING.get(task.objects[obj].name, FULL_OPENING)
    opening = float(np.clip(max(kind, half + OPENING_CLEARANCE), MIN_OPENING, FULL_OPENING))
    p = view.pos(obj)
    for name, r in task.receptacles.items():
        if not inside(task, name, p):
            continue
        dx, dy = p[0] - r.centre[0], p[1] - r.centre[1]
        if r.half is not None:
            room = r.half[1] - abs(dy)
        else:  # the wall's chord where a finger's far corner comes down
            edge = abs(dx) + FINGER_HALF_WIDTH
            room = float(np.sqrt(max(r.radius ** 2 - edge ** 2, 0.0))) - abs(dy)
        fit = room - FINGER_THICKNESS - WALL_MARGIN
        return min(opening, max(fit, half + 0.003))
    return opening


def drop_point(receptacle: Receptacle, slot: int = 0, slots: int = 1,
               hang: float = DEFAULT_HANG) -> np.ndarray:
    """Where the grip site lets go over ``receptacle``, spread over ``slots`` spots, for an
    object hanging ``hang`` below the grip site."""
    cx, cy = receptacle.centre
    if receptacle.half is not None:  # the toolbox: along y, the cable near the lid's wall
        hy = receptacle.half[1]
        offsets = np.linspace(-0.45 * hy, 0.45 * hy, max(slots, 1)) if slots > 1 else [0.0]
        xy = np.array([cx, cy + offsets[slot % len(offsets)]])
    elif slots > 1:
        angle = 2 * np.pi * slot / slots
        xy = np.array([cx, cy]) + 0.4 * receptacle.radius * np.array([np.cos(angle),
                                                                       np.sin(angle)])
    else:
        xy = np.array([cx, cy])
    return np.array([xy[0], xy[1], rim_z(receptacle) + hang + RELEASE_CLEARANCE])


def free_spot(task: TaskDef, view: ObsView, goal: str, obj: str,
              hang: float = DEFAULT_HANG) -> np.ndarray:
    """The drop spot of receptacle ``goal`` (one per object that belongs there) farthest from
    the other objects already in or near it, for ``obj`` hanging ``hang`` below the grip."""
    receptacle = task.receptacles[goal]
    slots = max(sum(1 for o in task.objects if task.goals[o] == goal), 1)
    spots = [drop_point(receptacle, k, slots, hang) for k in range(slots)]
    nearby = [view.pos(o) for o in task.objects if o != obj
              and np.linalg.norm(view.pos(o)[:2] - np.asarray(receptacle.centre)) < 0.15]
    if not nearby:
        return spots[0]
    return max(spots, key=lambda s: min(np.linalg.norm(s[:2] - p[:2]) for p in nearby))


#: The lowest the grip site goes into each receptacle to set an object down (the arm reaches
#: z ~0.2 inside the trash can, holding a can; elsewhere the floor of the receptacle decides).
LOWEST = {"trash_can": 0.25}
SET_DOWN_CLEARANCE = 0.02


def set_down_point(task: TaskDef, receptacle: str, obj: str, spot) -> np.ndarray:
    """``spot`` lowered so that ``obj``, still held, is inside ``receptacle`` (below its rim)."""
    r, kind = task.receptacles[receptacle], task.objects[obj]
    above_centre = CAN_GRIP_ABOVE if kind.lying is not None else 0.0
    z = r.floor_z + kind.rest_height + above_centre + SET_DOWN_CLEARANCE
    return np.array([spot[0], spot[1], max(z, LOWEST.get(receptacle, 0.0))])


class _Anchor:
    """A target fixed where the grip site was when the phase first asked (lift straight up)."""

    def __init__(self, z: float):
        self.z, self.point = z, None

    def __call__(self, view: ObsView) -> np.ndarray:
        if self.point is None:
            g = view.grip
            self.point = np.array([g[0], g[1], max(g[2], self.z)])
        return self.point.copy()


def lift(z: float, gripper: float = KEEP, name: str = "lift", slack: float = 0.04) -> Phase:
    """Straight up from wherever the grip site is when the phase starts, until ``slack`` below
    ``z`` (the next leg, across at ``z``, finishes the climb)."""
    return Phase(name, _Anchor(z), gripper, max_steps=20, until=lambda v: v.grip[2] > z - slack)


def _over(target, tol: float):
    """Done once the grip site is within ``tol`` of ``target`` horizontally."""
    return lambda v: bool(np.linalg.norm(target(v)[:2] - v.grip[:2]) < tol)


def pick(task: TaskDef, obj: str, safe_z: float, offset=None, short: float = 0.0,
         opening: float | None = None, gentle: bool = False) -> list[Phase]:
    """Up, across above ``obj``, down, close, up again: the object in the fingers.

    ``offset`` (x, y, z; metres) is a perception error of the grasp point, aimed at in the
    approach and the descent; ``short`` a descent that stops that much higher than the grasp
    height (recospec/fetch/weakness.py). Both are the phases' ``bias``: the true grasp point
    stays their ``target``. ``opening``: each finger's opening on the way down (default: the
    object kind's, see :data:`OPENING`; :func:`pick_opening` fits it into a receptacle).
    ``gentle``: the descent moves with ``CONTACT_GAIN`` (a hesitant base, off-nominal).
    """

    def above(view: ObsView) -> np.ndarray:
        p = view.pos(obj)
        return np.array([p[0], p[1], safe_z])

    def at(view: ObsView) -> np.ndarray:
        p = view.pos(obj)
        return np.array([p[0], p[1], grasp_z(task, view, obj)])

    xy = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64) * [1, 1, 0]
    down = xy + [0.0, 0.0, short + (0.0 if offset is None else float(offset[2]))]
    approach_bias = (lambda v: xy.copy()) if xy.any() else None
    descend_bias = (lambda v: down.copy()) if down.any() else None

    def high_or_over(view: ObsView) -> bool:  # no need to climb when right above it already
        return bool(view.grip[2] > safe_z - 0.04 or _over(lambda v: above(v) + xy, 0.04)(view))

    def reached(view: ObsView) -> bool:
        aim = at(view) + down
        return bool(np.linalg.norm(aim - view.grip) < 0.005
                    and np.linalg.norm(view.grip_vel) < SETTLED_SPEED)

    if opening is None:
        opening = OPENING.get(task.objects[obj].name)
    return [
        Phase("lift", _Anchor(safe_z), OPEN, max_steps=20, until=high_or_over),
        Phase("approach", above, OPEN, max_steps=40, obj=obj, opening=opening,
              until=_over(lambda v: above(v) + xy, 0.025), bias=approach_bias, settle=SETTLE),
        # the fingers set before going down (from a hover they start fully open)
        Phase("approach", _Anchor(0.0), OPEN, max_steps=8, obj=obj, opening=opening,
              until=lambda v: opening is None or float(np.mean(v.fingers)) < opening + 0.003),
        Phase("descend", at, OPEN, max_steps=35, obj=obj, opening=opening, until=reached,
              bias=descend_bias, settle=SETTLE, gain=CONTACT_GAIN if gentle else None),
        Phase("close", _Anchor(0.0), CLOSE, min_steps=CLOSE_STEPS, max_steps=CLOSE_STEPS,
              until=lambda v: True, obj=obj),
        Phase("lift", _Anchor(safe_z), CLOSE, max_steps=25, obj=obj,
              until=lambda v: v.grip[2] > safe_z - 0.02),
    ]


def carry(point, safe_z: float, obj: str | None, fingers: float = CLOSE,
          name: str = "carry") -> Phase:
    """Across at transit height to above ``point``."""
    p = np.asarray(point, dtype=np.float64)
    target = fixed([p[0], p[1], safe_z])
    return Phase(name, target, fingers, max_steps=40, until=_over(target, 0.025), obj=obj,
                 goal=p)


def place(point, safe_z: float, obj: str | None,
          max_lower: float | None = MAX_LOWER, hold: bool = False) -> list[Phase]:
    """Carry to above ``point``, lower to it (at most ``max_lower`` below transit height; None:
    all the way), open, back up a little. ``hold``: instead of opening, stay there with the
    fingers closed (a base that never lets go; the phase's ideal intent is still to open)."""
    p = np.asarray(point, dtype=np.float64).copy()
    if max_lower is not None:
        p[2] = max(p[2], safe_z - max_lower)
    phases = [carry(p, safe_z, obj),
              Phase("lower", fixed(p), CLOSE, tol=0.02, max_steps=25, obj=obj, goal=p)]
    if hold:
        return [*phases, Phase("hold", fixed(p), CLOSE, max_steps=10**9, until=lambda v: False,
                               obj=obj, goal=p, ideal_gripper=OPEN)]
    return [
        *phases,
        Phase("release", fixed(p), OPEN, min_steps=RELEASE_STEPS, max_steps=RELEASE_STEPS,
              until=lambda v: True, obj=obj, goal=p),
        Phase("retreat", fixed([p[0], p[1], max(p[2] + 0.06, safe_z)]), OPEN, max_steps=10,
              until=lambda v: v.grip[2] > p[2] + 0.04, goal=p),
    ]


def straight_up(z: float, fingers: float, obj: str | None = None, name: str = "lift") -> Phase:
    """Straight up to ``z`` (exactly) from where the grip site is when the phase starts."""
    return Phase(name, _Anchor(z), fingers, max_steps=20, obj=obj,
                 until=lambda v: v.grip[2] > z - 0.005)


def release_here(obj: str | None) -> Phase:
    """Open the fingers where the grip site is (a drop, on purpose or not)."""
    return Phase("release", _Anchor(0.0), OPEN, min_steps=RELEASE_STEPS,
                 max_steps=RELEASE_STEPS, until=lambda v: True, obj=obj)


def hold_forever(point, fingers: float, name: str = "hold", obj: str | None = None) -> Phase:
    """Stay near ``point`` (None: where the phase started) with the fingers as they are told."""
    target = _Anchor(0.0) if point is None else fixed(point)
    return Phase(name, target, fingers, max_steps=10**9, until=lambda v: False, obj=obj)


def idle() -> Phase:
    """Back to the home pose, fingers open, and stay: the plan is done (as the policy believes)."""
    return hold_forever(L.HOME_GRIP, OPEN, name="idle")


# ---- the toolbox lid ---------------------------------------------------------------------

def _hinge() -> np.ndarray:
    return np.array([L.TOOLBOX_CENTRE[0], L.TOOLBOX_CENTRE[1] + L.TOOLBOX_INNER_HALF[1]
                     + L.RECEPTACLE_WALL, L.TABLE_TOP + L.TOOLBOX_WALL_HEIGHT])


def lid_point(angle: float, along: float, out: float) -> np.ndarray:
    """A point ``along`` metres from the hinge on the lid, ``out`` off its outer face."""
    normal = np.array([0.0, np.sin(angle), np.cos(angle)])
    return _hinge() + along * np.array([0.0, -np.cos(angle), np.sin(angle)]) + out * normal


#: The lid spans x 1.19-1.41 and, open, rises up to z ~0.74 along the hinge (y ~0.69): a
#: gripper on the toolbox's side of it goes round it at this x to reach its outer face.
AROUND_X = 1.13
LID_OUTER_Y = 0.80  # a grip site beyond this y is already on the lid's outer side
ROUND_Y = 0.88


INNER_Y = 0.60  # where the way round ends on the toolbox's side of the lid


class _Around:
    """A waypoint of the way round the open lid, or the grip site itself when not needed.

    Needed when the grip site is on the other side of the lid from where it is going
    (``to_outer``: now on the toolbox's side, y below ``LID_OUTER_Y``; else now beyond it).
    The way round keeps x at most ``AROUND_X``, in front of the lid: ``y`` None keeps the grip's
    y (the first leg, along x), else the leg ends at ``y``.
    """

    def __init__(self, to_outer: bool, y: float | None, z: float):
        self.to_outer, self.y, self.z, self.point = to_outer, y, z, None

    def __call__(self, view: ObsView) -> np.ndarray:
        if self.point is None:
            g = view.grip
            other_side = g[1] < LID_OUTER_Y if self.to_outer else g[1] > LID_OUTER_Y - 0.1
            x = min(g[0], AROUND_X) if other_side else g[0]
            y = g[1] if self.y is None or not other_side else self.y
            self.point = np.array([x, y, self.z])
        return self.point.copy()


def round_lid(safe_z: float, to_outer: bool, fingers: float = KEEP) -> list[Phase]:
    """Two legs round the open toolbox lid at x = ``AROUND_X`` (no-ops when not needed)."""
    first = _Around(to_outer, None, safe_z)
    second = _Around(to_outer, ROUND_Y if to_outer else INNER_Y, safe_z)
    name = "lid_approach" if to_outer else "approach"
    return [Phase(name, first, fingers, max_steps=25, until=_over(first, 0.03)),
            Phase(name, second, fingers, max_steps=25, until=_over(second, 0.03))]


def push_lid(safe_z: float, hinge: str = "toolbox_lid", offset=None,
             gentle: bool = False) -> list[Phase]:
    """Fingers closed, round the open lid to its outer face, then push it down to closed.

    The push target leads the lid by 0.4 rad along its arc, 1.5 cm inside its face, as the
    physics test that closed it from 0.6-1.6 rad does (tests/fetch/test_physics.py).
    ``offset`` (x, y, z): a base that sees the lid there, off where it is: the bias of the
    approach to the lid and of the push (recospec/fetch/weakness.py); ``gentle``: the last
    approach and the push move with ``CONTACT_GAIN``.
    """
    gain = CONTACT_GAIN if gentle else None
    shift = None if offset is None else np.asarray(offset, dtype=np.float64)
    bias = None if shift is None or not shift.any() else (lambda v: shift.copy())
    def start(view: ObsView) -> np.ndarray:
        return lid_point(view.angle(hinge), 0.14, 0.08)

    def push(view: ObsView) -> np.ndarray:
        return lid_point(max(view.angle(hinge) - 0.4, -0.05), 0.14, 0.015)

    def closed(view: ObsView) -> bool:
        return view.angle(hinge) < 0.03

    return [
        lift(safe_z, CLOSE),
        *round_lid(safe_z, to_outer=True, fingers=CLOSE),
        Phase("lid_approach", lambda v: np.r_[start(v)[:2], safe_z], CLOSE, tol=0.03,
              max_steps=30, obj=hinge, bias=bias, settle=SETTLE),
        Phase("lid_approach", start, CLOSE, tol=0.02, max_steps=30, obj=hinge, bias=bias,
              settle=SETTLE, gain=gain),
        Phase("lid_push", push, CLOSE, max_steps=80, until=closed, obj=hinge, bias=bias,
              gain=gain),
        lift(safe_z, OPEN, name="retreat"),
    ]
