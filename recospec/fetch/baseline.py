"""The no-recovery baseline (M1): the scripted base policy alone, failure injection on.

Each trial resets a task env at its nominal start (seed ``seed + i``), seeds the base policy
with the same number, and runs the full default episode (600 / 300 / 400 steps). Reported per
task: success rate with its binomial standard error ``sqrt(p (1 - p) / n)``, mean Q-score (both
from the spec, via the env's info), and how often each failure occurred: *injected* counts the
failures the policy injected and reached, *at the end* counts the trials whose final state shows
that failure to the simulator-state detector (``scope="all"``: every object not in its goal
counts, so objects never reached, e.g. after a timeout, show up there too).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

TASK_ORDER = ("sorting_vegetables", "soda_can_disposal", "toolbox_organization")


@dataclass
class TaskBaseline:
    task: str
    trials: int = 0
    successes: int = 0
    qscores: list[float] = field(default_factory=list)
    injected: Counter = field(default_factory=Counter)
    clean: int = 0  # trials in which no injected failure occurred
    clean_successes: int = 0
    at_end: Counter = field(default_factory=Counter)
    steps: int = 0
    seconds: float = 0.0
    #: the policy says what it injected (the scripted base); a remote base does not
    injection_known: bool = True

    @property
    def success_rate(self) -> float:
        return self.successes / self.trials if self.trials else 0.0

    @property
    def stderr(self) -> float:
        p = self.success_rate
        return math.sqrt(p * (1 - p) / self.trials) if self.trials else 0.0

    @property
    def mean_q(self) -> float:
        return sum(self.qscores) / len(self.qscores) if self.qscores else 0.0

    def to_json(self) -> dict:
        return {"task": self.task, "trials": self.trials, "successes": self.successes,
                "success_rate": self.success_rate, "stderr": self.stderr, "mean_q": self.mean_q,
                "injected": dict(self.injected), "at_end": dict(self.at_end),
                "clean": self.clean, "clean_successes": self.clean_successes,
                "steps": self.steps, "seconds": self.seconds,
                "injection_known": self.injection_known}


def run_task(task: str, trials: int = 20, seed: int = 0,
             rates: Mapping[str, float] | None = None,
             base: Callable | None = None, spec=None) -> TaskBaseline:
    """``trials`` nominal-start episodes of ``task``'s base policy with failure injection.

    ``spec``: a user's spec of the task (``--spec``), whose success and rubric score the runs.

    ``base``: a base-policy factory called with the unwrapped env instead of the scripted base
    (e.g. a remote base, recospec/vla/; its failures are its own, ``rates`` does not apply).
    """
    import gymnasium as gym

    from recospec.fetch.base_policy import ScriptedBasePolicy
    from recospec.fetch.detector import SimStateDetector
    from recospec.fetch.registration import ENV_IDS, spec_kwargs

    env = gym.make(ENV_IDS[task], **spec_kwargs(spec))
    policy = base(env.unwrapped) if base is not None else ScriptedBasePolicy(task, rates=rates)
    judge = SimStateDetector(task, scope="all")
    out = TaskBaseline(task, injection_known=hasattr(policy, "occurred"))
    start = time.perf_counter()
    try:
        for i in range(trials):
            obs, info = env.reset(seed=seed + i)
            policy.reset(seed=seed + i, info=info)
            done = False
            while not done:
                obs, _, terminated, truncated, info = env.step(policy.act(obs)[0])
                out.steps += 1
                done = terminated or truncated
            out.trials += 1
            out.successes += bool(info["success"])
            out.qscores.append(float(info["qscore"]))
            occurred = policy.occurred() if out.injection_known else []
            out.injected.update(inj.failure for inj in occurred)
            if out.injection_known and not occurred:
                out.clean += 1
                out.clean_successes += bool(info["success"])
            out.at_end.update({f.failure for f in judge.findings(env.unwrapped.task_state())})
    finally:
        if callable(getattr(policy, "close", None)):
            policy.close()
        env.close()
    out.seconds = time.perf_counter() - start
    return out


def run_baseline(tasks: Iterable[str] = TASK_ORDER, trials: int = 20, seed: int = 0,
                 inject: bool = True, base: Callable | None = None,
                 specs: Mapping[str, object] | None = None) -> list[TaskBaseline]:
    """:func:`run_task` for each task; ``inject=False`` turns failure injection off; ``specs``
    maps a task to the user's spec of it."""
    specs = specs or {}
    return [run_task(t, trials, seed, rates=None if inject else {}, base=base,
                     spec=specs.get(t)) for t in tasks]


def markdown(results: list[TaskBaseline]) -> str:
    """The result table, then each task's failure counts."""
    from recospec.fetch.failures import FAILURES

    head = ("| task | trials | M1 success | binomial s.e. | mean Q-score | no failure injected "
            "(succeeded) | env steps | wall s |")
    lines = [head,
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in results:
        clean = f"{r.clean} ({r.clean_successes})" if r.injection_known else "unknown"
        lines.append(f"| {r.task} | {r.trials} | {r.success_rate:.2f} ({r.successes}/{r.trials})"
                     f" | {r.stderr:.3f} | {r.mean_q:.3f} | {clean} "
                     f"| {r.steps} | {r.seconds:.1f} |")
    if results:
        mean_s = sum(r.success_rate for r in results) / len(results)
        mean_q = sum(r.mean_q for r in results) / len(results)
        lines.append(f"| average | | {mean_s:.2f} | | {mean_q:.3f} | | | |")
    for r in results:
        lines += ["", f"**{r.task}**: how often each failure occurred ({r.trials} trials)", "",
                  "| failure | injected (times) | at the end (trials) |", "| --- | --- | --- |"]
        for name in FAILURES[r.task]:
            injected = r.injected.get(name, 0) if r.injection_known else "unknown"
            lines.append(f"| {name} | {injected} | {r.at_end.get(name, 0)} |")
    return "\n".join(lines) + "\n"
