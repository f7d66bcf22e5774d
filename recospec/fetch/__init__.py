"""The MuJoCo Fetch backend: the paper's three task scenes, their failures, Gymnasium envs.

Importing this package registers ``recospec/SortingVegetables-v0``,
``recospec/SodaCanDisposal-v0`` and ``recospec/ToolboxOrganization-v0`` with Gymnasium when
Gymnasium is installed; MuJoCo is imported only when an environment is built or one of the
lazily exported names below is first used: ``ScriptedBasePolicy`` (the frozen VLA's stand-in),
``SimStateDetector`` (the VLM's stand-in), ``ScriptedRecovery`` and ``run_demo``.
"""

from __future__ import annotations

import importlib

from recospec.fetch.registration import ENV_IDS, register_envs

_LAZY = {
    "ScriptedBasePolicy": "base_policy",
    "DEFAULT_RATES": "base_policy",
    "SimStateDetector": "detector",
    "ConfusionModel": "detector",
    "ScriptedRecovery": "recovery",
    "run_demo": "demo",
}

__all__ = ["DEFAULT_RATES", "ENV_IDS", "ConfusionModel", "ScriptedBasePolicy", "ScriptedRecovery",
           "SimStateDetector", "register_envs", "run_demo"]

try:
    register_envs()
except ModuleNotFoundError as exc:  # gymnasium absent: the package imports, nothing registers
    if exc.name != "gymnasium":
        raise


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'recospec.fetch' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])
