"""Which geoms can never collide, found at bind time so a dead contact is reported, not silent.

MuJoCo lets two geoms collide when ``(contype_a & conaffinity_b) | (contype_b & conaffinity_a)``
is non-zero, or when an explicit ``<pair>`` names them. A geom whose masks match no other
geom's (``contype = conaffinity = 0``, or bits a collision filter left with no partner) never
appears in ``data.contact``, so every contact the adapter reads for it is False forever. That
is a legitimate scene (visual geoms), but an entity whose every contact geom is such a geom is
almost always a mistake: the adapter warns once per entity (``BindWarning``) instead of letting
the reward's contact gates stay shut without a word.

The test is conservative: it ignores MuJoCo's parent-child and weld filters, so it only ever
warns about a geom that truly cannot collide with any geom of another body.
"""

from __future__ import annotations

import numpy as np

_SHOWN = 4  # geoms named in one warning; the rest are counted


def colliding_geoms(model) -> np.ndarray:
    """A boolean per geom: True when some geom of another body has matching masks, or an
    explicit contact pair names it."""
    contype = np.asarray(model.geom_contype, dtype=np.int64)
    conaff = np.asarray(model.geom_conaffinity, dtype=np.int64)
    body = np.asarray(model.geom_bodyid)
    match = ((contype[:, None] & conaff[None, :]) | (contype[None, :] & conaff[:, None])) != 0
    match &= body[:, None] != body[None, :]
    out = match.any(axis=1)
    for g in (*np.asarray(model.pair_geom1).tolist(), *np.asarray(model.pair_geom2).tolist()):
        out[int(g)] = True
    return out


def never_colliding_message(model, owner: str, geoms: list[int], can: np.ndarray) -> str | None:
    """The warning for ``owner`` (an entity or finger) when none of its ``geoms`` can collide,
    naming the geoms, their masks and why; None when one of them can (or it has none)."""
    if not geoms or any(bool(can[g]) for g in geoms):
        return None
    import mujoco

    parts = []
    for g in geoms[:_SHOWN]:
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"#{g}"
        ct, ca = int(model.geom_contype[g]), int(model.geom_conaffinity[g])
        why = ("contype = conaffinity = 0: collisions are switched off" if ct == 0 and ca == 0
               else "its contype/conaffinity bits match no geom of another body")
        parts.append(f"geom {name!r} (contype {ct}, conaffinity {ca}; {why})")
    more = f" and {len(geoms) - _SHOWN} more" if len(geoms) > _SHOWN else ""
    return (
        f"{owner}: its contacts can never be True: no geom of it can collide, "
        f"{'; '.join(parts)}{more}. Read its contacts from geoms that collide "
        f"({{'pos': ..., 'contact': ('geom', '<name>')}} in MujocoAdapter's entities), or give "
        f"the geoms matching contype/conaffinity bits"
    )
