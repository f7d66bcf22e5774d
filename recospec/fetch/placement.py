"""Sampling object poses that do not overlap, on surfaces and inside receptacles.

Footprints are 2-D capsules (see :mod:`recospec.fetch.objects`); obstacles (receptacles, the
toolbox) are discs. Everything is drawn from the environment's seeded generator, so a seed
fixes the layout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from recospec.fetch.layout import Region
from recospec.fetch.objects import Footprint, ObjectKind

MARGIN = 0.008  # clearance kept between footprints


class PlacementError(RuntimeError):
    """No collision-free pose was found (a layout constant leaves too little room)."""


@dataclass(frozen=True)
class Pose:
    pos: np.ndarray
    quat: np.ndarray


@dataclass(frozen=True)
class _Shape:
    a: np.ndarray  # segment end points in the plane
    b: np.ndarray
    radius: float
    tag: object = None  # obstacles carry one; placing inside that obstacle ignores it


def _segment_distance(p1, q1, p2, q2) -> float:
    """Shortest distance between segments p1q1 and p2q2 in the plane."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    if a <= 1e-12 and e <= 1e-12:
        return float(np.linalg.norm(r))
    if a <= 1e-12:
        s, t = 0.0, np.clip(f / e, 0.0, 1.0)
    else:
        c = d1 @ r
        if e <= 1e-12:
            s, t = np.clip(-c / a, 0.0, 1.0), 0.0
        else:
            b = d1 @ d2
            denom = a * e - b * b
            s = np.clip((b * f - c * e) / denom, 0.0, 1.0) if denom > 1e-12 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = np.clip(-c / a, 0.0, 1.0), 0.0
            elif t > 1.0:
                s, t = np.clip((b - c) / a, 0.0, 1.0), 1.0
    return float(np.linalg.norm((p1 + d1 * s) - (p2 + d2 * t)))


def quat_mul(q1, q2) -> np.ndarray:
    w1, x1, y1, z1 = q1
    w2, x2, y2, z2 = q2
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])


def yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


class Placer:
    """Places objects one at a time, each clear of every footprint and obstacle placed before."""

    def __init__(self, rng: np.random.Generator, tries: int = 300):
        self.rng = rng
        self.tries = tries
        self._shapes: list[_Shape] = []

    def obstacle(self, centre_xy, radius: float, tag: object) -> None:
        """A disc nothing may overlap, except objects placed *inside* it (``inside=tag``)."""
        c = np.asarray(centre_xy, dtype=float)
        self._shapes.append(_Shape(c, c, radius, tag))

    def _shape(self, xy, yaw: float, fp: Footprint) -> _Shape:
        axis = np.array([math.cos(yaw), math.sin(yaw)]) * fp.half_length
        return _Shape(xy - axis, xy + axis, fp.radius)

    def _clear(self, shape: _Shape, inside: object = None) -> bool:
        return all(
            _segment_distance(shape.a, shape.b, s.a, s.b) > shape.radius + s.radius + MARGIN
            for s in self._shapes
            if inside is None or s.tag != inside
        )

    def _pose(self, kind: ObjectKind, xy, yaw: float, z: float, lying: bool) -> Pose:
        base = kind.lying[0] if lying else (1.0, 0.0, 0.0, 0.0)
        height = kind.lying[1] if lying else kind.rest_height
        quat = quat_mul(yaw_quat(yaw), base)
        return Pose(np.array([xy[0], xy[1], z + height + 0.001]), quat)

    def _yaw(self, kind: ObjectKind, max_yaw: float | None) -> float:
        limit = kind.max_yaw if max_yaw is None else max_yaw
        return float(self.rng.uniform(-limit, limit))

    def _footprint(self, kind: ObjectKind, lying: bool) -> Footprint:
        return kind.lying[2] if lying else kind.footprint

    def in_region(
        self, kind: ObjectKind, region: Region, surface_z: float, *, lying: bool = False,
        max_yaw: float | None = None,
    ) -> Pose:
        """A pose resting on a surface with the object's centre in ``region``."""
        fp = self._footprint(kind, lying)
        for _ in range(self.tries):
            xy, yaw = region.sample(self.rng), self._yaw(kind, max_yaw)
            shape = self._shape(xy, yaw, fp)
            if self._clear(shape):
                self._shapes.append(shape)
                return self._pose(kind, xy, yaw, surface_z, lying)
        raise PlacementError(f"no free spot for a {kind.name} in {region}")

    def in_rectangle(
        self, kind: ObjectKind, centre_xy, half: tuple[float, float], floor_z: float, *,
        lying: bool = False, max_yaw: float | None = None, inside: object = None,
    ) -> Pose | None:
        """A pose whose whole footprint lies within an axis-aligned rectangle; None if full."""
        fp = self._footprint(kind, lying)
        c, hx, hy = np.asarray(centre_xy, dtype=float), half[0], half[1]
        for _ in range(self.tries):
            xy = c + self.rng.uniform([-hx, -hy], [hx, hy])
            yaw = self._yaw(kind, max_yaw)
            shape = self._shape(xy, yaw, fp)
            within = all(
                abs(p[0] - c[0]) <= hx - fp.radius - MARGIN
                and abs(p[1] - c[1]) <= hy - fp.radius - MARGIN
                for p in (shape.a, shape.b)
            )
            if within and self._clear(shape, inside):
                self._shapes.append(shape)
                return self._pose(kind, xy, yaw, floor_z, lying)
        return None

    def in_disc(
        self, kind: ObjectKind, centre_xy, radius: float, floor_z: float, *, lying: bool = False,
        max_yaw: float | None = None, inside: object = None,
    ) -> Pose | None:
        """A pose whose whole footprint lies within a disc (a round receptacle); None if full."""
        fp = self._footprint(kind, lying)
        c = np.asarray(centre_xy, dtype=float)
        reach = radius - fp.radius - MARGIN
        if reach < fp.half_length:
            return None
        for _ in range(self.tries):
            rho, phi = reach * math.sqrt(self.rng.uniform()), self.rng.uniform(0, 2 * math.pi)
            xy = c + rho * np.array([math.cos(phi), math.sin(phi)])
            yaw = self._yaw(kind, max_yaw)
            shape = self._shape(xy, yaw, fp)
            within = all(np.linalg.norm(p - c) <= reach for p in (shape.a, shape.b))
            if within and self._clear(shape, inside):
                self._shapes.append(shape)
                return self._pose(kind, xy, yaw, floor_z, lying)
        return None
