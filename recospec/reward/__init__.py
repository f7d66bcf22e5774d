"""The executable reward compiled from a plan, with its metrics and recorded trajectories."""

from recospec.reward.compiled import CompiledReward
from recospec.reward.output import RewardOutput, TermValue
from recospec.reward.settle import check, compile_descriptor, settle

__all__ = ["CompiledReward", "RewardOutput", "TermValue", "check", "compile_descriptor", "settle"]
