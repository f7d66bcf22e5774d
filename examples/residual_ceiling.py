"""The ceiling of a bounded residual, per failure: the table of docs/results/ceiling.md.

A trained residual can do no better than the best residual, so before reading a training result
it helps to know what the best one achieves. For every failure of the three Fetch tasks this
runs, from the same failure states (env seeds ``seed0 .. seed0 + trials - 1``, as ``recospec
evaluate`` draws them), the controllers of :mod:`recospec.train.ceiling` (no learning in any):

- ``base``: the closed-loop base alone (M1 from the failure state);
- ``oracle``: the base plus the oracle residual (:mod:`recospec.fetch.oracle`) composed by Eq. 1
  at the trainer's scales, beta = 1 throughout as in training;
- ``recovery``: the hand-written recovery with full authority, then the base;
- ``oracle_dispatched`` (not run by default): the oracle behind ``recospec evaluate``'s
  deployment rule (the exact detector asked every ``--interval`` steps).

A trial succeeds when the task's success predicate holds within the horizon (default: the task's
recovery horizon, ``recospec.fetch.registration.RECOVERY_HORIZON``); the table also gives how
often the failure itself was repaired, and whether each row meets issue 12's targets (base alone
<= 0.40, oracle >= 0.80, full recovery >= 0.90).

Run: ``python examples/residual_ceiling.py [--task T ...] [--failure F ...] [--trials 40]
[--seed0 20000] [--horizon N] [--controllers base oracle recovery] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from recospec.fetch.failures import FAILURES
from recospec.fetch.registration import RECOVERY_HORIZON
from recospec.fetch.weakness import BY_FAILURE
from recospec.train.ceiling import CONTROLLERS, CeilingTrials

DEFAULT_CONTROLLERS = ("base", "oracle", "recovery")
TITLES = {"base": "base alone", "oracle": "oracle residual", "recovery": "full recovery",
          "oracle_dispatched": "oracle, dispatched"}
TARGETS = {"base": (None, 0.40), "oracle": (0.80, None), "recovery": (0.90, None)}


def ceiling(task: str, failures: list[str], trials: int, horizon: int | None = None, *,
            controllers=DEFAULT_CONTROLLERS, xyz: float = 0.25, gripper: float = 0.5,
            seed0: int = 20_000, interval: int = 10, progress=None) -> list[dict]:
    """One row per failure: for each controller its success rate, repair rate and Q-score."""
    horizon = horizon or RECOVERY_HORIZON[task]
    runner = CeilingTrials(task, horizon, xyz_scale=xyz, gripper_scale=gripper,
                           interval=interval)
    rows = []
    try:
        for failure in failures:
            row = {"task": task, "failure": failure, "weakness": BY_FAILURE[failure].name,
                   "horizon": horizon, "trials": trials}
            for controller in controllers:
                start = time.perf_counter()
                out = [runner.run(failure, controller, seed0 + i) for i in range(trials)]
                row[controller] = {"success": sum(o.success for o in out) / trials,
                                   "fixed": sum(o.fixed for o in out) / trials,
                                   "qscore": sum(o.qscore for o in out) / trials,
                                   "substituted": sum(o.seed != seed0 + i
                                                      for i, o in enumerate(out))}
                if progress is not None:
                    progress(f"{task} {failure} {controller}: {row[controller]['success']:.2f} "
                             f"({time.perf_counter() - start:.0f} s)")
            rows.append(row)
    finally:
        runner.close()
    return rows


def verdict(row: dict) -> str:
    """Whether the row meets the targets, naming each one it misses."""
    missed = []
    for controller, (low, high) in TARGETS.items():
        if controller not in row:
            continue
        value = row[controller]["success"]
        if low is not None and value < low:
            missed.append(f"{TITLES[controller]} {value:.2f} < {low:.2f}")
        if high is not None and value > high:
            missed.append(f"{TITLES[controller]} {value:.2f} > {high:.2f}")
    return "yes" if not missed else "no: " + "; ".join(missed)


def markdown(rows: list[dict], controllers=DEFAULT_CONTROLLERS) -> str:
    head = ["task", "failure", "weakness met", "horizon", "scenes",
            *(TITLES[c] for c in controllers), "targets met"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for r in rows:
        cells = [r["task"], r["failure"], r["weakness"], str(r["horizon"]), str(r["trials"])]
        cells += [f"{r[c]['success']:.2f} ({r[c]['fixed']:.2f})" for c in controllers]
        lines.append("| " + " | ".join([*cells, verdict(r)]) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", nargs="+", default=list(FAILURES), choices=list(FAILURES))
    parser.add_argument("--failure", nargs="+", default=None,
                        help="failures to run (default: every failure of each task)")
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--seed0", type=int, default=20_000)
    parser.add_argument("--horizon", type=int, default=None,
                        help="env steps per trial (default: the task's recovery horizon)")
    parser.add_argument("--controllers", nargs="+", default=list(DEFAULT_CONTROLLERS),
                        choices=list(CONTROLLERS))
    parser.add_argument("--xyz-scale", type=float, default=0.25)
    parser.add_argument("--gripper-scale", type=float, default=0.5)
    parser.add_argument("--interval", type=int, default=10)
    parser.add_argument("--out", default=None, help="also write the table to this file")
    args = parser.parse_args(argv)
    if args.trials < 1:
        parser.error(f"expected --trials >= 1, found {args.trials}")
    unknown = [f for f in args.failure or [] if not any(f in FAILURES[t] for t in args.task)]
    if unknown:
        parser.error(f"expected failures of {', '.join(args.task)}, found {unknown}")
    rows = []
    for task in args.task:
        failures = [f for f in FAILURES[task] if args.failure is None or f in args.failure]
        if failures:
            rows += ceiling(task, failures, args.trials, args.horizon,
                            controllers=args.controllers, xyz=args.xyz_scale,
                            gripper=args.gripper_scale, seed0=args.seed0,
                            interval=args.interval,
                            progress=lambda line: print(line, file=sys.stderr, flush=True))
    table = markdown(rows, args.controllers)
    print(table, end="")
    if args.out:
        Path(args.out).write_text(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
