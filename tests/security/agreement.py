"""Bit-for-bit comparison of the reward's evaluation paths (issue 14, classes 6 and 7).

The paths: a bound expression's scalar closure, the fused per-step function, the numpy batch
and the torch batch (float64 on the CPU); a compiled reward one state at a time and as a batch
on numpy and on torch. :func:`bits` is the equality they must meet: the same float to the last
bit (``-0.0`` is not ``0.0``), any NaN equal to any NaN, a bool equal only to a bool.
"""

from __future__ import annotations

import math

import numpy as np

from recospec.engine.backends import ARRAY, SCALAR
from recospec.engine.fuse import fuse
from recospec.engine.state import make_view
from recospec.errors import DescriptorError
from recospec.reward.settle import compile_descriptor

try:
    import torch

    from recospec.engine.torch_backend import TORCH
except ImportError:  # pragma: no cover - torch is an optional extra
    torch, TORCH = None, None


def bits(value) -> str:
    """A value as text that is equal exactly when the values are the same bits."""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    x = float(value)
    return "nan" if math.isnan(x) else x.hex()


def rows(value, n: int) -> list[str]:
    """A batched value (array, tensor or a constant, or a vector of them) as n rows of bits."""
    if isinstance(value, tuple):
        parts = [rows(v, n) for v in value]
        return ["|".join(r) for r in zip(*parts)]
    if torch is not None and isinstance(value, torch.Tensor):
        value = value.cpu().numpy()
    arr = np.broadcast_to(np.asarray(value), (n,))
    return [bits(x) for x in arr]


def one(value) -> str:
    """A single state's value as bits (a vector as its three components)."""
    if isinstance(value, tuple):
        return "|".join(bits(v) for v in value)
    return bits(value)


def stacked(states: list[dict]) -> dict:
    """N single states as one batch (numpy arrays with a leading dimension N)."""
    def column(values):
        return np.asarray(values, dtype=bool if isinstance(values[0], bool) else np.float64)

    out: dict = {}
    for channel, table in states[0].items():
        out[channel] = {}
        for key, value in table.items():
            if isinstance(value, dict):
                out[channel][key] = {k: column([s[channel][key][k] for s in states])
                                     for k in value}
            else:
                out[channel][key] = column([s[channel][key] for s in states])
    return out


def bound_paths(make, trigger: dict, states: list[dict]) -> dict[str, list[str]]:
    """Each path's value of one expression on every state, as bits; ``make(backend)`` grounds
    it for a backend. Trigger slots are measured on ``trigger`` (every row the same)."""
    n = len(states)
    out: dict[str, list[str]] = {}
    scalar = make(SCALAR)
    for slot in scalar.triggers:
        slot.measure(make_view(trigger, slot.inner.reads.keys, False))
    keys = scalar.reads.keys
    fused = fuse([scalar])
    views = [make_view(s, keys, False) for s in states]
    out["closure"] = [one(scalar.fn(v)) for v in views]
    out["fused"] = [one(fused(v)[0]) for v in views]
    backends = [("numpy", ARRAY)] + ([("torch", TORCH)] if TORCH is not None else [])
    batch, triggers = stacked(states), stacked([trigger] * n)
    for name, xp in backends:
        with xp.quiet():  # as the reward grounds and evaluates a batch (constants fold too)
            bound = make(xp)
            for slot in bound.triggers:
                slot.measure(make_view(triggers, slot.inner.reads.keys, True, xp))
            out[name] = rows(bound.fn(make_view(batch, keys, True, xp)), n)
    return out


def _record(out, i: int | None, n: int) -> list[str]:
    """Everything one evaluation reports, for row ``i`` of a batch (None: a single state)."""
    pick = (lambda v: rows(v, n)[i]) if i is not None else one
    values = [out.total, out.stage_reward]
    for t in out.terms.values():
        values += [t.phi, t.next_phi, t.gate, t.contribution]
    values += list(out.penalties.values())
    return [pick(v) for v in values]


def reward_paths(spec, descriptor, trigger: dict, pairs: list[tuple[dict, dict]],
                 actions=None, variant: str = "M4") -> dict[str, list]:
    """Each path's evaluation of ``R(s, a, s')`` for every pair, each reset on ``trigger``:
    one reward per pair one state at a time, one batch of all pairs on numpy and on torch.
    A path whose reset rejects the trigger gives its rejection codes instead."""
    n = len(pairs)
    acts = [None] * n if actions is None else list(actions)
    out: dict[str, list] = {}
    single = []
    reward = compile_descriptor(spec, descriptor, variant=variant)
    for (s, s1), a in zip(pairs, acts):
        try:
            reward.reset(trigger)  # a fresh episode for every pair, as each batch row has
        except DescriptorError as exc:
            single.append(("rejected", exc.rejection.codes))
            continue
        single.append(_record(reward(s, None if a is None else np.asarray(a), s1), None, n))
    out["scalar"] = single
    batch_s, batch_s1 = stacked([s for s, _ in pairs]), stacked([s1 for _, s1 in pairs])
    batch_a = None if actions is None else np.asarray(acts, dtype=np.float64)
    for name in ("numpy", "torch") if TORCH is not None else ("numpy",):
        reward = compile_descriptor(spec, descriptor, variant=variant)
        reward.backend = name
        try:
            reward.reset(stacked([trigger] * n))
        except DescriptorError as exc:
            out[name] = [("rejected", exc.rejection.codes)] * n
            continue
        if name == "torch" and batch_a is not None:
            result = reward(batch_s, torch.as_tensor(batch_a), batch_s1)
        else:
            result = reward(batch_s, batch_a, batch_s1)
        out[name] = [_record(result, i, n) for i in range(n)]
    return out


def assert_agree(paths: dict[str, list], what: str = "") -> None:
    """Every path equals the first, row by row."""
    (first, expected), *others = paths.items()
    for name, got in others:
        for i, (x, y) in enumerate(zip(expected, got)):
            assert x == y, f"{what}: row {i}: {first} {x} != {name} {y}"
