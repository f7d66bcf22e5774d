"""``recospec detector-eval``: any detector over seeded failure resets, as a confusion matrix.

For each env (task) and each failure of the task's catalog, ``resets`` resets with seeds
``seed, seed + 1, ...`` (the same seeds for every failure) go through
:func:`recospec.vlm.live.observe_failure`, the detector is asked once, and the failure it names
is counted against the true one (:mod:`recospec.vlm.confusion`). The detector sees frames only
if ``frames > 0`` (the VLM needs them; the simulator-state detector reads the state).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from recospec.errors import UsageError
from recospec.vlm.confusion import ConfusionMatrix, Row, predicted_failure
from recospec.vlm.live import make_env, observe_failure, task_for


@dataclass(frozen=True)
class Detection:
    """One reset and what the detector said about it."""

    task: str
    failure: str
    seed: int
    predicted: str | None
    descriptor: dict | None

    def to_json(self) -> dict[str, Any]:
        return {"task": self.task, "failure": self.failure, "seed": self.seed,
                "predicted": self.predicted, "descriptor": self.descriptor}


def evaluate(envs: Sequence[str], load_spec: Callable[[str], Any],
             make_detector: Callable[[Any, str, Any], Any], *, resets: int, seed: int = 0,
             frames: int = 0, interval: int = 375, width: int = 480, height: int = 480,
             failures: Sequence[str] = (),
             progress: Callable[[Detection], None] | None = None
             ) -> tuple[ConfusionMatrix, list[Detection]]:
    """The confusion matrix over ``envs`` and every detection behind it.

    ``load_spec(task)`` gives the spec, ``make_detector(spec, task, env)`` the detector;
    ``failures`` (if given) keeps only those rows.
    """
    if resets < 1:
        raise UsageError(f"expected at least 1 reset per failure, found {resets}")
    tasks = [task_for(name) for name in envs]
    if len(set(tasks)) != len(tasks):
        raise UsageError(f"expected each task once, found {tasks}")
    specs = {t: load_spec(t) for t in tasks}
    decls = [specs[t].tasks[t] for t in tasks]
    rows = [Row(d.name, f.name) for d in decls for f in d.failures
            if not failures or f.name in failures]
    unknown = set(failures) - {r.failure for r in rows}
    if unknown:
        raise UsageError(f"expected failures of {', '.join(tasks)}, found {sorted(unknown)}")
    matrix = ConfusionMatrix(tuple(rows))
    detections: list[Detection] = []
    for decl in decls:
        env = make_env(decl.name, frames=frames, interval=interval, width=width, height=height)
        try:
            detector = make_detector(specs[decl.name], decl.name, env.unwrapped)
            for row in (r for r in rows if r.task == decl.name):
                for s in range(seed, seed + resets):
                    obs = observe_failure(env, row.failure, s, instruction=decl.instruction or "",
                                          frames=frames, interval=interval)
                    descriptor = detector.detect(obs)
                    predicted = predicted_failure(decl, descriptor)
                    matrix.add(decl.name, row.failure, predicted)
                    detection = Detection(decl.name, row.failure, s, predicted,
                                          dict(descriptor) if descriptor is not None else None)
                    detections.append(detection)
                    if progress is not None:
                        progress(detection)
        finally:
            env.close()
    return matrix, detections
