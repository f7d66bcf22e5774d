"""The three task scenes, composed with ``mujoco.MjSpec`` on the installed Fetch scene.

Every scene starts from gymnasium-robotics' ``pick_and_place.xml`` (robot, table, floor, light),
drops its block and target marker, renames the table body ``table`` and the floor body ``floor``
(so the spec's surface entities bind by name; the floor plane moves into the ``floor`` body so
contacts with the floor are contacts with that body), and adds the task's objects and
receptacles as primitive geoms. Receptacles are static bodies whose origin is the centre of
their bottom, which is what the spec's ``inside`` gate measures height from.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco

from recospec.fetch import layout as L
from recospec.fetch.assets import fetch_scene_file
from recospec.fetch.objects import BROCCOLI, CABLE, CAMERA_BOX, CAN, CORN, PUMPKIN, ObjectKind

_GEOM_TYPES = {
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
}
_BOX = mujoco.mjtGeom.mjGEOM_BOX
_CYLINDER = mujoco.mjtGeom.mjGEOM_CYLINDER

#: Stiff contacts for graspable objects: Fetch's finger servos squeeze with several hundred
#: newtons, which sinks default-soft geoms ~3 cm deep and pops cylinders out of the grip.
OBJECT_SOLREF = (0.005, 1.0)
OBJECT_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)

RED = (0.78, 0.12, 0.10, 1.0)
YELLOW = (0.95, 0.82, 0.10, 1.0)
BIN_GREY = (0.30, 0.32, 0.34, 1.0)
TOOLBOX_RED = (0.70, 0.08, 0.06, 1.0)
LID_RED = (0.60, 0.06, 0.05, 1.0)


def _pad(size) -> list[float]:
    return [*size, *([0.0] * (3 - len(size)))]


def base_spec() -> mujoco.MjSpec:
    """The Fetch scene without its block: robot, ``table``, ``floor`` and the light."""
    spec = mujoco.MjSpec.from_file(str(fetch_scene_file()))
    spec.modelname = "recospec_fetch"
    spec.delete(spec.body("object0"))
    spec.delete(spec.site("target0"))
    spec.delete(spec.geom("floor0"))
    for geom in spec.body("robot0:mocap").geoms:  # the mocap's debug crosshair: not scenery
        geom.rgba = [0, 0, 0, 0]
    spec.body("table0").name = "table"
    floor = spec.body("floor0")
    floor.name = "floor"
    floor.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.2, 1.0, 1.0], material="floor_mat"
    )
    return spec


def add_object(spec: mujoco.MjSpec, name: str, kind: ObjectKind) -> mujoco.MjsBody:
    """A free body ``name`` (free joint ``name:joint``) made of the kind's geoms.

    Its model position is a parking spot on the floor behind the robot; resets always place it.
    """
    park = L.park_position(sum(1 for _ in spec.worldbody.bodies))
    body = spec.worldbody.add_body(name=name, pos=[park[0], park[1], kind.rest_height])
    body.add_freejoint(name=f"{name}:joint")
    for i, g in enumerate(kind.geoms):
        body.add_geom(
            name=f"{name}:geom{i}",
            type=_GEOM_TYPES[g.type],
            size=_pad(g.size),
            pos=list(g.pos),
            quat=list(g.quat),
            rgba=list(g.rgba),
            mass=g.mass,
            contype=1 if g.collides else 0,
            conaffinity=1 if g.collides else 0,
            condim=4,
            solref=list(OBJECT_SOLREF),
            solimp=list(OBJECT_SOLIMP),
        )
    return body


def add_ring_container(
    spec: mujoco.MjSpec,
    name: str,
    centre: tuple[float, float, float],
    inner_radius: float,
    wall_height: float,
    rgba,
    segments: int = 16,
) -> mujoco.MjsBody:
    """A static round receptacle: a floor plate and a ring of wall boxes (origin: bottom centre)."""
    wall, base = L.RECEPTACLE_WALL, L.RECEPTACLE_BASE
    body = spec.worldbody.add_body(name=name, pos=list(centre))
    body.add_geom(
        name=f"{name}:base", type=_CYLINDER, size=[inner_radius + wall, base / 2, 0],
        pos=[0, 0, base / 2], rgba=list(rgba),
    )
    ring = inner_radius + wall / 2
    half_len = ring * math.tan(math.pi / segments) + wall / 2
    for k in range(segments):
        a = 2 * math.pi * k / segments
        body.add_geom(
            name=f"{name}:wall{k}", type=_BOX, size=[wall / 2, half_len, wall_height / 2],
            pos=[ring * math.cos(a), ring * math.sin(a), wall_height / 2],
            quat=[math.cos(a / 2), 0, 0, math.sin(a / 2)], rgba=list(rgba),
        )
    return body


def add_toolbox(spec: mujoco.MjSpec) -> mujoco.MjsBody:
    """The toolbox, fixed on the table, with its lid on a hinge along the wall on the robot's left.

    The lid is body ``toolbox_lid`` (origin: the plate's centre, so its position is where the
    gripper pushes) on hinge joint ``toolbox_lid``: 0 closed, positive open (the free edge rises
    and the lid swings towards +y), up to ``LID_MAX_ANGLE``. Hinge friction holds the lid at any
    angle against gravity, so a lid stays where it was left and closing it takes a push.
    """
    ix, iy = L.TOOLBOX_INNER_HALF
    w, base, h, t = L.RECEPTACLE_WALL, L.RECEPTACLE_BASE, L.TOOLBOX_WALL_HEIGHT, L.LID_THICKNESS
    cx, cy = L.TOOLBOX_CENTRE
    box = spec.worldbody.add_body(name="toolbox", pos=[cx, cy, L.TABLE_TOP])
    colour = list(TOOLBOX_RED)
    box.add_geom(name="toolbox:base", type=_BOX, size=[ix + w, iy + w, base / 2],
                 pos=[0, 0, base / 2], rgba=colour)
    for sx in (-1, 1):
        box.add_geom(name=f"toolbox:wall_x{sx:+d}", type=_BOX, size=[w / 2, iy + w, h / 2],
                     pos=[sx * (ix + w / 2), 0, h / 2], rgba=colour)
    for sy in (-1, 1):
        box.add_geom(name=f"toolbox:wall_y{sy:+d}", type=_BOX, size=[ix, w / 2, h / 2],
                     pos=[0, sy * (iy + w / 2), h / 2], rgba=colour)
    lid = box.add_body(name="toolbox_lid", pos=[0, 0, h + t / 2])
    lid.add_joint(
        name="toolbox_lid", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[-1, 0, 0],
        pos=[0, iy + w, -t / 2], range=[0, L.LID_MAX_ANGLE],
        damping=0.2, frictionloss=0.35, armature=0.002,
    )
    lid.add_geom(name="toolbox_lid:plate", type=_BOX, size=[ix + w, iy + w, t / 2],
                 rgba=list(LID_RED), mass=0.2)
    lid.add_geom(name="toolbox_lid:handle", type=_BOX, size=[0.04, 0.008, 0.008],
                 pos=[0, -(iy - 0.01), t / 2 + 0.008], rgba=[0.1, 0.1, 0.1, 1], mass=0.02)
    return box


def sorting_vegetables_spec() -> mujoco.MjSpec:
    spec = base_spec()
    top = L.TABLE_TOP
    for name, (x, y) in L.SORTING_RECEPTACLES.items():
        if name == "yellow_bowl":
            add_ring_container(spec, name, (x, y, top), L.BOWL_INNER_RADIUS, L.BOWL_WALL_HEIGHT,
                               YELLOW)
        else:
            add_ring_container(spec, name, (x, y, top), L.DISH_INNER_RADIUS, L.DISH_WALL_HEIGHT,
                               RED)
    for kind, count in ((BROCCOLI, 3), (CORN, 2), (PUMPKIN, 2)):
        for i in range(1, count + 1):
            add_object(spec, f"{kind.name}_{i}", kind)
    return spec


def soda_can_disposal_spec() -> mujoco.MjSpec:
    spec = base_spec()
    add_ring_container(spec, "trash_can", (*L.BIN_CENTRE, L.FLOOR_Z), L.BIN_INNER_RADIUS,
                       L.BIN_HEIGHT, BIN_GREY, segments=20)
    for i in range(1, 4):
        add_object(spec, f"can_{i}", CAN)
    return spec


def toolbox_organization_spec() -> mujoco.MjSpec:
    spec = base_spec()
    add_toolbox(spec)
    add_object(spec, "cable", CABLE)
    add_object(spec, "camera_box", CAMERA_BOX)
    return spec


SCENES: dict[str, Callable[[], mujoco.MjSpec]] = {
    "sorting_vegetables": sorting_vegetables_spec,
    "soda_can_disposal": soda_can_disposal_spec,
    "toolbox_organization": toolbox_organization_spec,
}
