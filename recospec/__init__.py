"""recospec: a declarative language and deterministic compiler for ReCoVLA recovery rewards.

    >>> import recospec
    >>> spec = recospec.load_spec("specs/soda_can_disposal.reco")          # doctest: +SKIP
    >>> reward = recospec.compile_descriptor(spec, descriptor_json)        # doctest: +SKIP
    >>> reward.reset(trigger_state); out = reward(state, residual_action, next_state)  # doctest: +SKIP

The names below are imported lazily, so ``import recospec`` stays cheap and never pulls in the
simulator or the trainer.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "load_spec": "recospec.lang.loader",
    "load": "recospec.lang.loader",
    "check": "recospec.reward.settle",
    "CheckResult": "recospec.compiler.plan",
    "Plan": "recospec.compiler.plan",
    "compile_descriptor": "recospec.reward.settle",
    "CompiledReward": "recospec.reward.compiled",
    "RewardOutput": "recospec.reward.output",
    "read_descriptor": "recospec.descriptor.reading",
    "Descriptor": "recospec.descriptor.reading",
    "Rejection": "recospec.descriptor.rejection",
    "Reason": "recospec.descriptor.rejection",
    "RecoError": "recospec.errors",
    "RecoSyntaxError": "recospec.errors",
    "SpecError": "recospec.errors",
    "DescriptorError": "recospec.errors",
    "StateError": "recospec.errors",
    "BindError": "recospec.errors",
    "spec_for": "recospec.lang.specindex",
    "state_to_json": "recospec.engine.state_json",
    "save_state": "recospec.engine.state_json",
    "RecoWarning": "recospec.errors",
    "BindWarning": "recospec.errors",
}

__all__ = [
    "BindError",
    "BindWarning",
    "CheckResult",
    "CompiledReward",
    "Descriptor",
    "DescriptorError",
    "Plan",
    "Reason",
    "RecoError",
    "RecoSyntaxError",
    "RecoWarning",
    "Rejection",
    "RewardOutput",
    "SpecError",
    "StateError",
    "__version__",
    "check",
    "compile_descriptor",
    "load",
    "load_spec",
    "read_descriptor",
    "save_state",
    "spec_for",
    "state_to_json",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'recospec' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
