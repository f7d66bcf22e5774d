"""The recovery descriptor a residual policy is trained on, built from the spec alone.

Training needs one fixed descriptor per (task, failure): the compiled reward, and with it the
library entry's reward fingerprint, must not change from episode to episode. The *canonical*
descriptor is what a perfect detector would report for a failure the spec declares: its
category, its first declared stage (the stage recovery starts in), every entity of the task as
the pool (the pool is a candidate set; role filters and ``choose`` pick the failed object on
each trigger state), confidence 1 and the failure's declared mask (the task's mask when the
failure declares none). A detector's own descriptor can replace it (``descriptor=``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from recospec.compiler.algorithm import VARIANTS
from recospec.compiler.canonical import canonical_descriptor, failure_decl, task_decl
from recospec.errors import UsageError
from recospec.lang import ir

__all__ = ["VARIANTS", "canonical_descriptor", "compile_reward", "failure_decl", "task_decl"]


def compile_reward(spec: ir.Spec, task: str, failure: str, variant: str = "M4", *,
                   descriptor: Mapping[str, Any] | None = None, gamma: float = 0.99):
    """The compiled reward of ``variant`` for the canonical (or the given) descriptor."""
    from recospec.reward.settle import compile_descriptor

    if variant not in VARIANTS:
        raise UsageError(f"expected a variant in {', '.join(VARIANTS)}, found {variant!r}")
    desc = dict(descriptor) if descriptor is not None else canonical_descriptor(spec, task, failure)
    return compile_descriptor(spec, desc, variant=variant, gamma=gamma)
