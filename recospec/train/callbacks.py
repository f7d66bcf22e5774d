"""SB3 callbacks of a residual run: per-term reward logging, checkpoints, progress.

- :class:`RewardTermsCallback` averages every ``reco/...`` value the reward wrapper puts in
  ``info`` (each term's delta, gate and contribution, each penalty, the total) and the episode
  Q-score, and records them in SB3's logger, so TensorBoard shows one curve per term.
- :class:`ResumableCheckpoint` saves a complete checkpoint (recospec/train/checkpoint.py) at the
  first rollout start after each ``every`` env steps. A rollout start comes after the previous
  update and before new data, so nothing half-collected is lost: a kill costs at most one
  interval (plus the rollout in flight).
- :class:`ProgressCallback` draws a rich progress bar on a terminal and prints a plain line
  every ``log_every`` steps otherwise (a ``nohup`` log file).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from recospec.train import checkpoint, interrupt

LOGGED_PREFIXES = ("reco/", "episode/")
_SKIP = ("reco/active", "reco/env_reward")


class RewardTermsCallback(BaseCallback):
    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            for key, value in info.items():
                if key.startswith(LOGGED_PREFIXES) and key not in _SKIP:
                    try:
                        self.logger.record_mean(key, float(value))
                    except (TypeError, ValueError):
                        continue
        return True


class ResumableCheckpoint(BaseCallback):
    def __init__(self, folder: Path, every: int, meta: Callable[[], dict], venv=None):
        super().__init__()
        self.folder = Path(folder)
        self.every = int(every)
        self.meta = meta
        self.venv = venv
        self.last: checkpoint.Checkpoint | None = None
        self._next = None

    def _on_training_start(self) -> None:
        self._next = (self.num_timesteps // self.every + 1) * self.every

    def _on_rollout_start(self) -> None:
        if self._next is not None and self.num_timesteps >= self._next:
            self.save()

    def save(self) -> checkpoint.Checkpoint:
        self.last = checkpoint.save(self.folder, self.model, self.venv, self.num_timesteps,
                                    self.meta())
        self._next = (self.num_timesteps // self.every + 1) * self.every
        return self.last

    def _on_step(self) -> bool:
        interrupt.check()  # a Ctrl-C a finalizer swallowed stops the run here (train/interrupt.py)
        return True


class ProgressCallback(BaseCallback):
    def __init__(self, total: int, label: str, log_every: int, stream=None):
        super().__init__()
        self.total = int(total)
        self.label = label
        self.log_every = max(1, int(log_every))
        self.stream = stream or sys.stderr
        self._bar = None
        self._task = None
        self._t0 = 0.0
        self._n0 = 0
        self._next_line = 0

    def _on_training_start(self) -> None:
        self._t0, self._n0 = time.monotonic(), self.num_timesteps
        self._next_line = self.num_timesteps + self.log_every
        if getattr(self.stream, "isatty", lambda: False)():
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._bar = Progress(TextColumn("{task.description}"), BarColumn(),
                                 MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn(),
                                 TextColumn("{task.fields[fps]}"),
                                 console=Console(file=self.stream))
            self._task = self._bar.add_task(self.label, total=self.total,
                                            completed=self.num_timesteps, fps="")
            self._bar.start()

    def fps(self) -> float:
        dt = time.monotonic() - self._t0
        return (self.num_timesteps - self._n0) / dt if dt > 0 else 0.0

    def _episode_reward(self) -> str:
        buf = getattr(self.model, "ep_info_buffer", None)
        if not buf:
            return "n/a"
        return f"{np.mean([e['r'] for e in buf]):.3f}"

    def _on_step(self) -> bool:
        if self._bar is not None:
            self._bar.update(self._task, completed=self.num_timesteps, fps=f"{self.fps():.0f} steps/s")
        elif self.num_timesteps >= self._next_line:
            self._next_line = self.num_timesteps + self.log_every
            fps = self.fps()
            left = (self.total - self.num_timesteps) / fps if fps > 0 else float("nan")
            print(f"[{self.label}] {self.num_timesteps}/{self.total} steps, {fps:.0f} steps/s, "
                  f"ep_rew_mean {self._episode_reward()}, eta {left / 60:.1f} min",
                  file=self.stream, flush=True)
        return True

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.stop()
