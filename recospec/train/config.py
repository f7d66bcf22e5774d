"""What one library entry is trained with: the run's key, the learner and its presets.

The PPO defaults are the paper's table ("Residual PPO"): n_steps 100, gamma 0.99, GAE 0.95,
clip 0.2, learning rate 3e-4, Tanh, MLP (4096, 1024, 128), one env. That network runs at about
26 env steps/s on one CPU core (facts.md), so it is the ``paper`` preset, for a GPU. The ``cpu``
preset keeps every PPO coefficient and changes only what the CPU forces: a (128, 128) MLP, two
envs and 512-step rollouts per env (1024 transitions per update instead of 100, so updates are
not dominated by Python overhead). ``--algo sac`` uses SB3's SAC beside PPO for CPU budgets.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from ..errors import UsageError
from .descriptors import VARIANTS
from .residual import GRIPPER_SCALE

ALGOS = ("ppo", "sac")

PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "paper": {
        "ppo": {"n_envs": 1, "n_steps": 100, "batch_size": 100, "n_epochs": 10, "gamma": 0.99,
                "gae_lambda": 0.95, "clip_range": 0.2, "learning_rate": 3e-4,
                "net_arch": [4096, 1024, 128]},
        "sac": {"n_envs": 1, "gamma": 0.99, "learning_rate": 3e-4, "batch_size": 256,
                "buffer_size": 300_000, "learning_starts": 1000, "net_arch": [4096, 1024, 128]},
    },
    "cpu": {
        "ppo": {"n_envs": 2, "n_steps": 512, "batch_size": 256, "n_epochs": 10, "gamma": 0.99,
                "gae_lambda": 0.95, "clip_range": 0.2, "learning_rate": 3e-4,
                "net_arch": [128, 128]},
        "sac": {"n_envs": 1, "gamma": 0.99, "learning_rate": 3e-4, "batch_size": 256,
                "buffer_size": 100_000, "learning_starts": 1000, "net_arch": [128, 128]},
    },
}


@dataclass(frozen=True)
class EntryKey:
    """A library index: (task, failure, variant, seed)."""

    task: str
    failure: str
    variant: str
    seed: int

    def relpath(self) -> str:
        return f"{self.task}/{self.failure}/{self.variant}/seed-{self.seed}"

    def label(self) -> str:
        return f"{self.task}/{self.failure}/{self.variant}/seed {self.seed}"


@dataclass(frozen=True)
class TrainConfig:
    """Everything one training run needs; plain data, so it crosses process boundaries."""

    task: str
    failure: str
    variant: str
    steps: int
    seed: int = 0
    library: str = "library"
    preset: str = "cpu"
    algo: str = "ppo"
    episode_steps: int = 100
    checkpoint_every: int = 20_000
    resume: bool = False
    specs: tuple[str, ...] = ()
    xyz_scale: float = 0.25
    gripper_scale: float = GRIPPER_SCALE
    overrides: dict[str, Any] = field(default_factory=dict)
    tensorboard: bool = True
    progress: bool = True
    log_every: int = 0  # env steps between plain log lines (0: at every checkpoint)

    def __post_init__(self):
        problems = []
        if self.variant not in VARIANTS:
            problems.append(f"expected a variant in {', '.join(VARIANTS)}, found {self.variant!r}")
        if self.algo not in ALGOS:
            problems.append(f"expected --algo in {', '.join(ALGOS)}, found {self.algo!r}")
        if self.preset not in PRESETS:
            problems.append(f"expected --preset in {', '.join(PRESETS)}, found {self.preset!r}")
        if self.steps <= 0:
            problems.append(f"expected --steps > 0, found {self.steps}")
        if self.episode_steps <= 0:
            problems.append(f"expected --episode-steps > 0, found {self.episode_steps}")
        if self.checkpoint_every <= 0:
            problems.append(f"expected --checkpoint-every > 0, found {self.checkpoint_every}")
        if problems:
            raise UsageError("; ".join(problems))

    @property
    def key(self) -> EntryKey:
        return EntryKey(self.task, self.failure, self.variant, self.seed)

    def hyperparameters(self) -> dict[str, Any]:
        """The preset for the learner with ``overrides`` applied (what the metadata records)."""
        hp = dict(PRESETS[self.preset][self.algo])
        unknown = sorted(set(self.overrides) - set(hp))
        if unknown:
            raise UsageError(f"expected overrides among {sorted(hp)}, found {unknown}")
        hp.update(self.overrides)
        return hp

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["specs"] = list(self.specs)
        return out
