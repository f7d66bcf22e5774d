"""From a descriptor to a reward, the one way: check, then settle on the trigger state.

The compiler's :func:`~recospec.compiler.check` decides everything that needs no simulator
state. What only a trigger state can decide (role filters that read positions or grasps, the
``at_trigger`` normalizers) is settled here, by building the reward and resetting it on that
state: one construction serves both the verdict and the reward (``recospec explain --trigger``
builds exactly one).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from recospec.compiler.algorithm import check as check_static
from recospec.compiler.plan import CheckResult
from recospec.errors import DescriptorError
from recospec.lang import ir
from recospec.reward.compiled import CompiledReward


def settle(spec: ir.Spec, result: CheckResult,
           trigger_state: Mapping) -> tuple[CheckResult, CompiledReward | None]:
    """An accepted result settled on a trigger state: (verdict with bindings, reset reward).

    A trigger state that leaves a role without a candidate (the scene does not show the
    failure) turns the verdict into a rejection; the reward is then None.
    """
    if result.plan is None:
        return result, None
    try:
        reward = CompiledReward(spec, result.plan).reset(trigger_state)
    except DescriptorError as exc:
        return CheckResult(None, exc.rejection, result.descriptor), None
    return CheckResult(result.plan, None, result.descriptor, tuple(reward.bindings)), reward


def check(spec: ir.Spec, descriptor: Any, *, variant: str = "M4", gamma: float = 0.99,
          trigger_state: Mapping | None = None) -> CheckResult:
    """The verdict on a descriptor; with a trigger state, settled on it. Never raises on bad
    descriptor input (a trigger state that lacks a value the filters read is a StateError)."""
    result = check_static(spec, descriptor, variant=variant, gamma=gamma)
    if trigger_state is None:
        return result
    return settle(spec, result, trigger_state)[0]


def compile_descriptor(spec: ir.Spec, descriptor: Any, *, variant: str = "M4",
                       gamma: float = 0.99,
                       trigger_state: Mapping | None = None) -> CompiledReward:
    """Descriptor -> :class:`CompiledReward`; raises :class:`DescriptorError` with every reason."""
    result = check_static(spec, descriptor, variant=variant, gamma=gamma)
    if result.plan is None:
        raise DescriptorError(result.rejection)
    reward = CompiledReward(spec, result.plan)
    if trigger_state is not None:
        reward.reset(trigger_state)
    return reward
