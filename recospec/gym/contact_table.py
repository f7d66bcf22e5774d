"""Which named groups of MuJoCo geoms touch: every queried pair answered in one pass.

A group is a set of geoms (an entity's body subtree, one finger). At bind time each geom gets a
bitmask of the groups it belongs to; per state, ``touching`` reads ``data.contact.geom`` once
and answers every registered pair with a single short loop (Fetch has ~10 active contacts and the
budget per state is a few microseconds).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from recospec.errors import BindError

_MAX_GROUPS = 256  # one bit each in a Python int mask; a sanity bound, not a hard limit


class ContactTable:
    """Groups of geoms and the pairs of groups whose contact is queried."""

    def __init__(self, ngeom: int):
        self._bits = [0] * ngeom  # per geom: the bitmask of the groups it belongs to
        self._groups: dict[str, int] = {}
        self._pairs: list[tuple[int, int]] = []
        self._nothing: tuple = ()  # touching() with no contact between groups

    def add_group(self, name: str, geoms: Iterable[int]) -> None:
        """Register ``name`` as the set ``geoms``; re-adding a name keeps the first definition."""
        if name in self._groups:
            return
        if len(self._groups) >= _MAX_GROUPS:
            raise BindError(
                f"expected at most {_MAX_GROUPS} entities and fingers in contact queries, "
                f"found more (adding {name!r})"
            )
        bit = 1 << len(self._groups)
        self._groups[name] = bit
        for g in geoms:
            self._bits[g] |= bit

    def add_pair(self, a: str, b: str) -> int:
        """Register the query "does group a touch group b" and return its index in the result."""
        pair = (self._groups[a], self._groups[b])
        if pair not in self._pairs:
            self._pairs.append(pair)
            self._nothing = tuple(() for _ in self._pairs)
        return self._pairs.index(pair)

    @property
    def npairs(self) -> int:
        return len(self._pairs)

    def touching(self, data) -> Sequence[Sequence[tuple[int, bool]]]:
        """For every registered pair, the active contacts joining it: ``(row, forward)`` each.

        ``forward`` says the contact's geom1 is on side a; MuJoCo's normal points from geom1 to
        geom2, so the normal from a to b is ``frame[row, :3]`` when forward, negated otherwise.
        Only contacts the solver uses count (``exclude == 0``; MuJoCo also lists contacts inside
        a geom's margin or gap that exert no force). Most contacts (robot base on the floor,
        block on the table) involve no group and cost one lookup; the loop runs in Python
        because ~10 contacts are cheaper so than in numpy.
        """
        bits = self._bits
        contacts = data.contact
        hits = [row for row, (g1, g2) in enumerate(contacts.geom.tolist()) if bits[g1] and bits[g2]]
        if not hits:  # most steps: no contact joins two groups
            return self._nothing
        pairs = self._pairs
        found: list[list[tuple[int, bool]]] = [[] for _ in pairs]
        excluded = contacts.exclude.tolist()
        geoms = contacts.geom
        for row in hits:
            if excluded[row]:
                continue
            g1, g2 = geoms[row].tolist()
            x, y = bits[g1], bits[g2]
            for p, (a, b) in enumerate(pairs):
                if x & a and y & b:
                    found[p].append((row, True))
                elif x & b and y & a:
                    found[p].append((row, False))
        return found


def opposed(data, first: list[tuple[int, bool]], second: list[tuple[int, bool]], cos: float) -> bool:
    """Whether two pairs' summed contact normals (each from side a to b) are more than
    ``arccos(cos)`` apart: two fingers squeezing an object from opposite sides."""
    frame = data.contact.frame
    n1 = [0.0, 0.0, 0.0]
    n2 = [0.0, 0.0, 0.0]
    for contacts, acc in ((first, n1), (second, n2)):
        for row, fwd in contacts:
            nx, ny, nz = frame[row, :3].tolist()
            if fwd:
                acc[0] += nx
                acc[1] += ny
                acc[2] += nz
            else:
                acc[0] -= nx
                acc[1] -= ny
                acc[2] -= nz
    dot = n1[0] * n2[0] + n1[1] * n2[1] + n1[2] * n2[2]
    norm = math.sqrt((n1[0] ** 2 + n1[1] ** 2 + n1[2] ** 2) * (n2[0] ** 2 + n2[1] ** 2 + n2[2] ** 2))
    return dot < cos * max(norm, 1e-12)


def subtree_bodies(model, root: int) -> list[int]:
    """``root`` and every body below it (MuJoCo orders parents before children)."""
    inside = {root}
    for body in range(root + 1, model.nbody):
        if int(model.body_parentid[body]) in inside:
            inside.add(body)
    return sorted(inside)


def geoms_of_bodies(model, bodies: Iterable[int]) -> list[int]:
    wanted = set(bodies)
    return [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in wanted]
