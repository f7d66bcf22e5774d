"""What one library entry is trained with: the run's key, the learner and its presets.

The PPO defaults are the paper's table ("Residual PPO"): n_steps 100, gamma 0.99, GAE 0.95,
clip 0.2, learning rate 3e-4, Tanh, MLP (4096, 1024, 128), one env. That network runs at about
26 env steps/s on one CPU core (facts.md), so it is the ``paper`` preset, for a GPU. The ``cpu``
preset keeps every PPO coefficient and changes only what the CPU forces: a (128, 128) MLP, two
envs and 512-step rollouts per env (1024 transitions per update instead of 100, so updates are
not dominated by Python overhead). ``--algo sac`` uses SB3's SAC beside PPO for CPU budgets.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from recospec.errors import UsageError
from recospec.train.descriptors import VARIANTS
from recospec.train.residual import GRIPPER_SCALE

ALGOS = ("ppo", "sac")


def recovery_horizon(task: str, fallback: int) -> int:
    """Env steps per recovery episode or trial for ``task``: its recovery horizon when it is a
    Fetch task (``recospec.fetch.registration.RECOVERY_HORIZON``: long enough for the oracle
    residual to repair the failure and the base to finish the task), else ``fallback``."""
    from recospec.fetch.registration import RECOVERY_HORIZON

    return int(RECOVERY_HORIZON.get(task, fallback))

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
    episode_steps: int | None = None  # None: the task's recovery horizon (100 for other tasks)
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
        if self.episode_steps is None:
            object.__setattr__(self, "episode_steps", recovery_horizon(self.task, 100))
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
        if self.seed < 0:
            problems.append(f"expected --seed >= 0, found {self.seed}")
        for name, v in (("--xyz-scale", self.xyz_scale), ("--gripper-scale", self.gripper_scale)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                problems.append(f"expected a finite {name} >= 0, found {v!r}")
        if problems:
            raise UsageError("; ".join(problems))
        self.hyperparameters()  # bad --set values fail here, before any folder is made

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
        problems = [why for name, value in sorted(hp.items())
                    if (why := _bad_hyperparameter(name, value)) is not None]
        if problems:
            raise UsageError("; ".join(problems))
        return {k: int(v) if _LIMITS.get(k, (None,))[0] is int else v for k, v in hp.items()}

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["specs"] = list(self.specs)
        return out


# (kind, lowest allowed, highest allowed); SB3 itself asserts n_steps * n_envs > 1, batch > 1
_LIMITS: dict[str, tuple[type, float, float]] = {
    "n_envs": (int, 1, 256), "n_steps": (int, 2, 10**7), "batch_size": (int, 2, 10**7),
    "n_epochs": (int, 1, 10**4), "buffer_size": (int, 1, 10**9), "learning_starts": (int, 0, 10**9),
    "gamma": (float, 0.0, 1.0), "gae_lambda": (float, 0.0, 1.0), "clip_range": (float, 1e-9, 10.0),
    "learning_rate": (float, 1e-12, 10.0),
}


def _bad_hyperparameter(name: str, value: Any) -> str | None:
    """Why ``value`` cannot be the hyperparameter ``name`` (None when it can)."""
    if name == "net_arch":
        ok = (isinstance(value, list) and value
              and all(isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= 65536 for w in value))
        return None if ok else f"expected net_arch as a list of layer widths (1-65536), found {value!r}"
    if name not in _LIMITS:
        return None
    kind, low, high = _LIMITS[name]
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    try:
        text = repr(value)
    except ValueError:  # an int past Python's 4,300-digit str limit
        text = "a number too long to print"
    shown = text if len(text) <= 40 else f"{text[:40]}..."
    if kind is int and not (number and (isinstance(value, int) or value.is_integer())):
        return f"expected an integer {name}, found {shown}"
    # Python compares an int of any size with a float exactly (float(value) would overflow)
    if not number or (isinstance(value, float) and not math.isfinite(value)) \
            or not low <= value <= high:
        return f"expected {name} in [{low:g}, {high:g}], found {shown}"
    return None

