"""Algorithm 1: a descriptor checked against a task's IR becomes a reward plan, or a rejection."""

from recospec.compiler.algorithm import (
    VARIANTS,
    CheckResult,
    Plan,
    TermPlan,
    check,
    spec_fingerprint,
    vocabulary,
)

__all__ = ["VARIANTS", "CheckResult", "Plan", "TermPlan", "check", "spec_fingerprint",
           "vocabulary"]
