"""Algorithm 1: a descriptor checked against a task's IR becomes a reward plan, or a rejection."""

from recospec.compiler.algorithm import VARIANTS, check
from recospec.compiler.fingerprint import spec_fingerprint
from recospec.compiler.plan import CheckResult, Plan, TermPlan
from recospec.compiler.vocabulary import vocabulary

__all__ = ["VARIANTS", "CheckResult", "Plan", "TermPlan", "check", "spec_fingerprint",
           "vocabulary"]
