"""The MuJoCo adapter: spec entities bound to bodies, sites, joints and geoms by name.

Names are resolved to ids once, in :meth:`MujocoAdapter.bind`; a state then costs a few
fancy-indexed copies out of ``mjData`` and one vectorized pass over the active contacts.

Grasp quality ``q_grasp(gripper, o)`` comes from finger contacts, the trustworthy signal (a
tilted block's height fakes a lift). With two fingers: 1.0 when both touch ``o`` from opposite
sides (their contact normals towards ``o`` more than 120 degrees apart), 0.5 when one touches
it or both press on the same side (a push with the closed fingers' flat face), 0 otherwise; the
stdlib's ``holding`` gate (``q_grasp > 0.5``) then means a two-sided grasp. With another
number of fingers it is the fraction of fingers touching ``o``. ``touched(e)`` is true when
any finger (or, without fingers, any geom of the gripper entity) touches ``e``.
"""

from __future__ import annotations

import difflib
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

from recospec.engine.requirements import Requirements
from recospec.errors import BindError, BindWarning, StateError, UsageError
from recospec.gym.adapter import empty_state, required
from recospec.gym.collision_check import colliding_geoms, never_colliding_message
from recospec.gym.contact_table import ContactTable, geoms_of_bodies, opposed, subtree_bodies
from recospec.gym.mujoco_sources import CONTACT_SEARCH_ORDER, SEARCH_ORDER, parse_sources

ObjType = str  # "body" | "site" | "joint" | "geom"
EntitySource = str | tuple[ObjType, str] | Callable[[Any], Any] | Mapping[str, Any]

_OBJ = {
    "body": mujoco.mjtObj.mjOBJ_BODY,
    "site": mujoco.mjtObj.mjOBJ_SITE,
    "joint": mujoco.mjtObj.mjOBJ_JOINT,
    "geom": mujoco.mjtObj.mjOBJ_GEOM,
}
_SEARCH_ORDER = SEARCH_ORDER
_ANGLE_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
_OPPOSED = -0.5  # cos(120 deg): two finger normals at least this far apart grip from both sides


def model_and_data(env_or_model: Any) -> tuple[Any, Any]:
    """(model, data) from a MuJoCo env (``env.unwrapped.model/.data``), a pair, or a bare model."""
    if isinstance(env_or_model, mujoco.MjModel):
        return env_or_model, None
    if isinstance(env_or_model, tuple) and len(env_or_model) == 2:
        return env_or_model
    inner = getattr(env_or_model, "unwrapped", env_or_model)
    model, data = getattr(inner, "model", None), getattr(inner, "data", None)
    if not isinstance(model, mujoco.MjModel):
        raise UsageError(
            f"expected a MuJoCo env (env.unwrapped.model is an MjModel), an MjModel or a "
            f"(model, data) pair, found {type(env_or_model).__name__}"
        )
    return model, data


def model_names(model, obj: ObjType) -> list[str]:
    count = {"body": model.nbody, "site": model.nsite, "joint": model.njnt, "geom": model.ngeom}[obj]
    names = (mujoco.mj_id2name(model, _OBJ[obj], i) for i in range(count))
    return [n for n in names if n]


class _Binding:
    """One entity resolved: where its position comes from (``obj`` ``"call"`` for a callable,
    ``"none"`` when no position is read), which geoms are its contacts and which joint its
    angle; ``contact_given`` / ``angle_obj`` mark contacts and angles from their own sources."""

    def __init__(self, obj: str, ident: int, geoms: list[int], joint: int | None,
                 call: Callable | None = None):
        self.obj, self.id, self.geoms, self.joint, self.call = obj, ident, geoms, joint, call
        self.contact_given = False
        self.angle_obj: str | None = None


class MujocoAdapter:
    """States from a MuJoCo simulation, entities mapped to model objects by name.

    ``entities`` maps a spec entity to ``(kind, name)`` with kind ``body``, ``site``, ``joint``
    or ``geom``; to a bare model name (searched among bodies, then sites, then joints); or to a
    callable ``f(inner) -> xyz`` for positions the model does not hold, called with
    ``env.unwrapped`` (gymnasium-robotics keeps the Fetch goal in ``env.unwrapped.goal``), or
    with the MjData or (model, data) pair ``state`` was given. An entity absent from the map is looked up under
    its own name. ``fingers`` name the gripper's finger bodies (or geoms) for grasp quality and
    ``touched``; ``gripper`` is the spec entity those fingers belong to.

    An entity whose channels live in different objects maps to ``{"pos": SOURCE, "contact":
    SOURCE or [SOURCE, ...], "angle": SOURCE}`` (recospec/gym/mujoco_sources.py): contacts
    from the union of the listed objects' geoms (a bare contact name is also searched among
    geoms), the angle from its own joint; a key left out follows ``pos``, and ``pos`` left out
    is the entity's own name.

    >>> adapter = MujocoAdapter({"gripper": ("site", "robot0:grip"), "block": "object0"},
    ...     fingers=("robot0:l_gripper_finger_link", "robot0:r_gripper_finger_link"))
    """

    reads_observation = False

    def __init__(
        self,
        entities: Mapping[str, EntitySource] | None = None,
        *,
        fingers: Sequence[str] = (),
        gripper: str = "gripper",
    ):
        self.entities = dict(entities or {})
        self._sources = {e: parse_sources(e, source) for e, source in self.entities.items()}
        self.fingers = tuple(fingers)
        self.gripper = gripper
        self.requirements: Requirements | None = None
        self._inners: dict[int, tuple[Any, tuple[Any, Any]]] = {}
        self._warned: set[str] = set()  # never-colliding warnings already given, once each

    # ---- binding ------------------------------------------------------------------------

    def bind(self, env: Any, requirements: Requirements) -> None:
        """Resolve every name the reward reads to model ids; raise one BindError for all misses."""
        model, _ = model_and_data(env)
        problems: list[str] = []
        needs_geoms = {e for pair in requirements.contact for e in pair}
        touched = required(requirements, "touched")
        needs_geoms |= set(touched) | {o for _, o in requirements.grasp}
        touch_by_gripper = bool(touched) and not self.fingers
        if touch_by_gripper:
            needs_geoms.add(self.gripper)
        wanted = dict.fromkeys((*requirements.pos, *requirements.angle, *sorted(needs_geoms)))
        bindings: dict[str, _Binding] = {}
        for entity in wanted:
            found = self._resolve(model, entity, problems, pos=entity in requirements.pos,
                                  angle=entity in requirements.angle, geoms=entity in needs_geoms)
            if found is not None:
                bindings[entity] = found
        for entity in (*requirements.angle, *sorted(needs_geoms)):
            self._check_usable(entity, bindings.get(entity), entity in requirements.angle,
                               entity in needs_geoms, problems)
        fingers = self._resolve_fingers(model, requirements, problems)
        if problems:
            raise BindError("cannot bind the reward to this MuJoCo model:\n  " + "\n  ".join(problems))
        self._plan(model, requirements, bindings, fingers)
        uses_fingers = bool(requirements.grasp) or bool(touched)
        self._warn_never_colliding(model, bindings, needs_geoms, fingers if uses_fingers else [])
        self._inners.clear()
        self.requirements = requirements

    def _warn_never_colliding(self, model, bindings, needs_geoms, fingers) -> None:
        """Warn (once per adapter and entity) about contact sources no geom of which can
        collide: their contacts would read False forever, and a gate on them never opens."""
        owners = [(f"entity {e!r}", bindings[e].geoms) for e in sorted(needs_geoms)
                  if e in bindings]
        owners += [(f"finger {name!r} of {self.gripper!r}", geoms)
                   for name, geoms in zip(self.fingers, fingers)]
        can = None
        for owner, geoms in owners:
            if owner in self._warned:
                continue
            can = colliding_geoms(model) if can is None else can
            message = never_colliding_message(model, owner, geoms, can)
            if message:
                self._warned.add(owner)
                warnings.warn(message, BindWarning, stacklevel=3)

    def _resolve(self, model, entity: str, problems: list[str], *, pos: bool, angle: bool,
                 geoms: bool) -> _Binding | None:
        """The entity's binding, each channel from its own source; only the sources of the
        channels the reward reads are looked up (the others may name nothing in this model)."""
        src = self._sources[entity] if entity in self._sources else parse_sources(entity, entity)
        follows_pos = (angle and src.angle is None) or (geoms and src.contact is None)
        base = None
        if pos or follows_pos:
            if callable(src.pos):
                base = _Binding("call", -1, [], None, call=src.pos)
            else:
                base = self._lookup(model, entity, src.pos, _SEARCH_ORDER, "position", problems)
                if base is None:
                    return None
        binding = base or _Binding("none", -1, [], None)
        if geoms and src.contact is not None:
            parts = [self._lookup(model, entity, c, CONTACT_SEARCH_ORDER, "contact", problems)
                     for c in src.contact]
            if any(p is None for p in parts):
                return None
            binding.geoms = sorted({g for p in parts for g in p.geoms})
            binding.contact_given = True
        if angle and src.angle is not None:
            joint = self._lookup(model, entity, src.angle, _SEARCH_ORDER, "angle", problems)
            if joint is None:
                return None
            binding.joint, binding.angle_obj = joint.joint, joint.obj
        return binding

    def _lookup(self, model, entity: str, source, kinds, channel: str,
                problems: list[str]) -> _Binding | None:
        if isinstance(source, tuple):
            kinds, name = (source[0],), source[1]
        else:
            name = source
        for obj in kinds:
            ident = mujoco.mj_name2id(model, _OBJ[obj], name)
            if ident >= 0:
                return self._binding(model, obj, ident)
        candidates = sorted({n for k in (*_SEARCH_ORDER, "geom") for n in model_names(model, k)})
        close = difflib.get_close_matches(name, candidates, n=3, cutoff=0.4)
        where = " or ".join(kinds)
        hint = f"; closest names in the model: {', '.join(close)}" if close else ""
        key = {"position": "pos", "contact": "contact", "angle": "angle"}[channel]
        split = entity in self._sources and self._sources[entity].split
        usage = (f"fix its {key!r} source" if split else
                 f"map it with MujocoAdapter(entities={{{entity!r}: ('body', '<name>')}})")
        of = f" for its {channel} source" if split else ""
        problems.append(
            f"entity {entity!r}: expected a {where} named {name!r}{of}, found none{hint} "
            f"({usage})"
        )
        return None

    @staticmethod
    def _binding(model, obj: str, ident: int) -> _Binding:
        if obj == "geom":
            return _Binding(obj, ident, [ident], None)
        body = {
            "body": lambda: ident,
            "site": lambda: int(model.site_bodyid[ident]),
            "joint": lambda: int(model.jnt_bodyid[ident]),
        }[obj]()
        geoms = geoms_of_bodies(model, subtree_bodies(model, body))
        if obj == "joint":
            joint = ident
        else:
            joints = [j for j in range(model.njnt) if int(model.jnt_bodyid[j]) == body
                      and int(model.jnt_type[j]) in _ANGLE_JOINTS]
            joint = joints[0] if len(joints) == 1 else None
        return _Binding(obj, ident, geoms, joint)

    def _check_usable(self, entity, binding, angle: bool, geoms: bool, problems) -> None:
        if binding is None:
            return
        if binding.obj == "call" and ((angle and binding.angle_obj is None)
                                      or (geoms and not binding.contact_given)):
            problems.append(
                f"entity {entity!r}: expected a model object for angles and contacts, "
                f"found a callable (it can only give positions; map it to "
                f"{{'pos': <callable>, 'contact': ..., 'angle': ...}} for the others)"
            )
            return
        if angle and binding.joint is None:
            obj = binding.angle_obj or binding.obj
            problems.append(
                f"entity {entity!r}: expected a hinge or slide joint for its angle, found a "
                f"{obj} with none or several (map it to ('joint', '<name>'))"
            )
        if geoms and not binding.geoms:
            problems.append(f"entity {entity!r}: expected geoms for contacts, found none")

    def _resolve_fingers(self, model, requirements, problems) -> list[list[int]]:
        grippers = {g for g, _ in requirements.grasp}
        for g in sorted(grippers - {self.gripper}):
            problems.append(
                f"entity {g!r}: expected the gripper whose fingers this adapter knows "
                f"({self.gripper!r}) for grasp quality, found {g!r}"
            )
        if grippers and not self.fingers:
            problems.append(
                "grasp quality: expected finger bodies or geoms (MujocoAdapter(fingers=...)), "
                "found none"
            )
        out = []
        for name in self.fingers:
            body = mujoco.mj_name2id(model, _OBJ["body"], name)
            geom = mujoco.mj_name2id(model, _OBJ["geom"], name)
            if body >= 0:
                out.append(geoms_of_bodies(model, [body]))
            elif geom >= 0:
                out.append([geom])
            else:
                close = difflib.get_close_matches(name, model_names(model, "body"), n=3, cutoff=0.4)
                hint = f"; closest body names: {', '.join(close)}" if close else ""
                problems.append(f"finger {name!r}: expected a body or geom, found none{hint}")
        return out

    def _plan(self, model, req: Requirements, bindings, fingers: list[list[int]]) -> None:
        """Precompute what :meth:`view` reads, so that a state only copies numbers."""
        attr = {"body": "xpos", "site": "site_xpos", "joint": "xanchor", "geom": "geom_xpos"}
        self._pos_reads: list[tuple[str, str, int]] = []
        self._pos_calls: list[tuple[str, Callable]] = []
        for e in req.pos:
            b = bindings[e]
            if b.call is not None:
                self._pos_calls.append((e, b.call))
            else:
                self._pos_reads.append((e, attr[b.obj], b.id))
        self._angle_reads = [(e, int(model.jnt_qposadr[bindings[e].joint])) for e in req.angle]
        table = ContactTable(model.ngeom)
        for e, b in bindings.items():
            if b.geoms:
                table.add_group(e, b.geoms)
        finger_names = [f"finger:{i}" for i in range(len(fingers))]
        for name, geoms in zip(finger_names, fingers):
            table.add_group(name, geoms)
        touch_geoms = sorted({g for f in fingers for g in f})
        if not fingers and self.gripper in bindings:
            touch_geoms = bindings[self.gripper].geoms
        table.add_group("gripper:touch", touch_geoms)
        self._contact_idx = [(a, b, table.add_pair(a, b)) for a, b in req.contact]
        touched = required(req, "touched")
        self._touched_idx = [(e, table.add_pair("gripper:touch", e)) for e in touched]
        self._grasp_idx = [
            (g, o, [table.add_pair(f, o) for f in finger_names]) for g, o in req.grasp
        ]
        self._table = table
        # the engine's view keys (engine/requirements.py): contact pairs sorted
        self._view_contact = [(("contact", *sorted((a, b))), i) for a, b, i in self._contact_idx]
        self._view_grasp = [(("grasp", g, o), idx) for g, o, idx in self._grasp_idx]

    # ---- states -------------------------------------------------------------------------

    def _inner(self, env: Any) -> tuple[Any, Any, list, list]:
        """(data, the object callables receive, position rows, angle reads) for ``env``,
        remembered per env object, so a step pays one dict lookup instead of walking the
        wrapper chain (sub-envs of a vector env each get their own entry). The rows are views
        of ``mjData``'s arrays, whose memory MuJoCo never moves; each state copies them."""
        hit = self._inners.get(id(env))
        if hit is not None and hit[0] is env:
            return hit[1]
        if isinstance(env, mujoco.MjData):
            data, arg = env, env
        elif isinstance(env, tuple):
            data, arg = model_and_data(env)[1], env
        else:
            unwrapped = getattr(env, "unwrapped", env)
            data, arg = model_and_data(unwrapped)[1], unwrapped
        rows = [(e, getattr(data, field)[ident]) for e, field, ident in self._pos_reads]
        qpos = data.qpos
        angles = [(e, qpos, adr) for e, adr in self._angle_reads]
        inner = (data, arg, rows, angles)
        self._inners[id(env)] = (env, inner)
        return inner

    def view(self, env: Any, obs: Any = None) -> dict:
        """The current state as the engine's flat view (engine/state.py: ``make_view``), keyed
        by the reward's requirements: what the wrappers hand the reward, without building the
        nested state and reading it back. :meth:`state` is the same numbers, nested."""
        if self.requirements is None:
            raise UsageError("expected bind(env, reward.requirements) before view(), found none")
        data, arg, rows, angles = self._inner(env)
        view: dict = {}
        for e, row in rows:
            x, y, z = row.tolist()
            view["pos", e] = (x, y, z)
        for e, fn in self._pos_calls:
            x, y, z = _xyz(e, fn(arg)).tolist()
            view["pos", e] = (x, y, z)
        for e, qpos, adr in angles:
            view["angle", e] = qpos.item(adr)
        if self._table.npairs:
            found = self._table.touching(data)
            for key, i in self._view_contact:
                view[key] = bool(found[i])
            for key, idx in self._view_grasp:
                view[key] = self._grasp(data, [found[i] for i in idx])
        return view

    def state(self, env: Any, obs: Any = None) -> dict:
        """The current state of ``env`` (a MuJoCo env, an MjData or a (model, data) pair)."""
        if self.requirements is None:
            raise UsageError("expected bind(env, reward.requirements) before state(), found none")
        data, arg, rows, angles = self._inner(env)
        out = empty_state()
        pos = out["pos"]
        for e, row in rows:  # arrays, as before the flat view (docs/state.md: a 3-vector)
            pos[e] = np.array(row, dtype=np.float64)
        for e, fn in self._pos_calls:
            pos[e] = _xyz(e, fn(arg))
        out["angle"] = {e: qpos.item(adr) for e, qpos, adr in angles}
        if self._table.npairs:
            found = self._table.touching(data)
            for a, b, i in self._contact_idx:
                out["contact"].setdefault(a, {})[b] = bool(found[i])
            out["touched"] = {e: bool(found[i]) for e, i in self._touched_idx}
            for g, o, idx in self._grasp_idx:
                out["grasp"].setdefault(g, {})[o] = self._grasp(data, [found[i] for i in idx])
        return out

    @staticmethod
    def _grasp(data, fingers: list[Sequence[tuple[int, bool]]]) -> float:
        touching = sum(1 for contacts in fingers if contacts)
        if len(fingers) != 2 or touching < 2:
            return touching / len(fingers)
        return 1.0 if opposed(data, fingers[0], fingers[1], _OPPOSED) else 0.5


def _xyz(entity: str, value: Any) -> np.ndarray:
    """A callable entity's position as a float64 3-vector (shape (3,), else a StateError)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,):
        raise StateError(f"expected pos of '{entity}' of shape (3,), found shape {arr.shape}")
    return arr.copy()
