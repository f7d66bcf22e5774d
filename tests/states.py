"""Hypothesis strategies for plain-data states of a task (docs/state.md) and shared spec loading."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from hypothesis import strategies as st

from recospec.engine.entities import task_entities
from recospec.lang.loader import load_spec

ROOT = Path(__file__).resolve().parent.parent
SPECS = ROOT / "specs"
TASK_FILES = {
    "sorting_vegetables": SPECS / "sorting_vegetables.reco",
    "soda_can_disposal": SPECS / "soda_can_disposal.reco",
    "toolbox_organization": SPECS / "toolbox_organization.reco",
}


def plan_of(spec, descriptor, **kwargs):
    """The accepted plan of a descriptor (the compiler's check), or the rejection raised."""
    from recospec.compiler.algorithm import check
    from recospec.errors import DescriptorError

    result = check(spec, descriptor, **kwargs)
    if result.plan is None:
        raise DescriptorError(result.rejection)
    return result.plan


@functools.cache
def spec_of(task: str):
    return load_spec(TASK_FILES[task])


def entity_names(task: str) -> list[str]:
    spec = spec_of(task)
    return list(task_entities(spec, spec.tasks[task]))


def finite(lo: float = -1e6, hi: float = 1e6):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def any_finite():
    return st.floats(allow_nan=False, allow_infinity=False)


@st.composite
def states(draw, task: str, coords=None):
    """A full state over every entity of ``task`` (every pair for grasp and contact)."""
    coords = finite(-3, 3) if coords is None else coords
    names = entity_names(task)
    pos = {n: [draw(coords), draw(coords), draw(coords)] for n in names}
    angle = {n: draw(coords) for n in names}
    grasp = {a: {b: draw(st.floats(0, 1)) for b in names} for a in names if a == "gripper"}
    contact = {a: {b: draw(st.booleans()) for b in names} for a in names if a == "gripper"}
    return {"pos": pos, "angle": angle, "grasp": grasp, "contact": contact}


def stack(states_list: list[dict]) -> dict:
    """N single states -> one batched state (leading dimension N)."""
    first = states_list[0]
    out: dict = {}
    for channel, table in first.items():
        out[channel] = {}
        for k, v in table.items():
            if isinstance(v, dict):
                out[channel][k] = {
                    kk: np.asarray([s[channel][k][kk] for s in states_list]) for kk in v
                }
            else:
                out[channel][k] = np.asarray([s[channel][k] for s in states_list])
    return out
