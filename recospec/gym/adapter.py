"""The adapter protocol: how an environment becomes the plain-data state a compiled reward reads.

A compiled reward never talks to a simulator (docs/state.md). An adapter is told, once, what
the reward reads (its ``requirements``) and resolves every name to simulator ids or
observation slices then; per step it only copies numbers. Two kinds exist:

- *environment* adapters read the simulator behind ``env`` (``MujocoAdapter``);
- *observation* adapters read the observation the env just returned (``DictObsAdapter``),
  which also makes them batch-capable for free: a vector env's batched observation gives a
  batched state.

The wrappers call ``state(env, obs)`` on both; each kind ignores what it does not need, so
``adapter.state(env)`` as written in docs/state.md works for environment adapters.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from recospec.engine.requirements import Requirements

CHANNELS = ("pos", "angle", "grasp", "contact", "touched")


def required(requirements: Requirements, channel: str) -> tuple:
    """The entities (or pairs) ``requirements`` lists for ``channel``; () when it has none.

    A compiled reward reads ``touched(e)`` as ``contact(gripper, e)``, so its requirements have
    no ``touched`` channel; adapters serve ``touched`` when a caller lists it.
    """
    return tuple(getattr(requirements, channel, ()))


@runtime_checkable
class Adapter(Protocol):
    """Turns an environment into states. ``bind`` resolves names once; ``state`` copies values.

    ``reads_observation`` is True for adapters that build the state from ``obs`` alone; those
    accept batched observations (a leading dimension N) and return batched states.
    """

    reads_observation: bool

    def bind(self, env: Any, requirements: Requirements) -> None: ...

    def state(self, env: Any, obs: Any = None) -> dict: ...


def empty_state() -> dict:
    return {channel: {} for channel in CHANNELS}


def stack_states(states: Sequence[Mapping]) -> dict:
    """N single states -> one batched state with a leading dimension N on every value.

    Every state must carry the same channels and entities (they come from one bound adapter).
    ``np.array`` over the rows is used rather than ``np.stack``: same result, a third the cost.
    """
    first = states[0]
    out: dict = {}
    for channel, values in first.items():
        if channel in ("pos", "angle", "touched"):
            out[channel] = {e: np.array([s[channel][e] for s in states]) for e in values}
        else:
            out[channel] = {
                a: {b: np.array([s[channel][a][b] for s in states]) for b in inner}
                for a, inner in values.items()
            }
    return out


def state_row(state: Mapping, i: int) -> dict:
    """Row ``i`` of a batched state, as a single state (the inverse of :func:`stack_states`)."""
    out: dict = {}
    for channel, values in state.items():
        if channel in ("pos", "angle", "touched"):
            out[channel] = {e: np.asarray(v)[i] for e, v in values.items()}
        else:
            out[channel] = {
                a: {b: np.asarray(v)[i] for b, v in inner.items()} for a, inner in values.items()
            }
    return out
