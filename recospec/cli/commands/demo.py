"""``recospec demo``: a failure state, detected, compiled and recovered in the Fetch simulator.

Resets a task env into a failure (``--failure``, default the task's first), lets the
simulator-state detector write a descriptor, compiles it against the task's shipped spec, runs
the scripted recovery (``--policy base``: the frozen base policy alone) for ``--steps`` steps
under the compiled M4 reward, and writes ``frames.png`` (a strip of offscreen frames),
``trace.txt`` / ``trace.json`` (the compile trace) and ``rewards.csv`` into ``--out``, and with
``--save-trigger FILE`` the trigger state as a ``--trigger`` file for check/explain. Needs the
simulation extra (mujoco, gymnasium-robotics) and, for frames without a display, OSMesa
(``MUJOCO_GL=osmesa``, set by default). Exit codes: 0 written, 1 the descriptor was rejected or
no failure was seen, 2 usage.
"""

from __future__ import annotations

import argparse

from recospec.cli.commands._specs import add_spec_option, task_spec

TASKS = ("sorting_vegetables", "soda_can_disposal", "toolbox_organization")


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="soda_can_disposal", choices=TASKS,
                        help="the task (default soda_can_disposal)")
    parser.add_argument("--failure", help="the failure to reset into (default: the task's first)")
    parser.add_argument("--seed", type=int, default=0, help="reset seed (default 0)")
    parser.add_argument("--out", default="recospec-demo", metavar="DIR",
                        help="output folder (default ./recospec-demo)")
    parser.add_argument("--steps", type=int, default=120, help="env steps to run (default 120)")
    parser.add_argument("--policy", default=None, choices=["recovery", "base"],
                        help="the scripted recovery (default) or the base policy alone")
    parser.add_argument("--base", default=None, metavar="MODULE:CALLABLE|openpi://HOST:PORT|FILE",
                        help="the base policy for --policy base (default the scripted one; "
                             "implies --policy base; docs/vla.md)")
    parser.add_argument("--frames", type=int, default=8, help="frames in the strip (default 8)")
    parser.add_argument("--save-trigger", metavar="FILE", default=None,
                        help="also write the trigger state as JSON (docs/state.md), for "
                             "recospec check/explain --trigger FILE")
    add_spec_option(parser)


def run(args: argparse.Namespace) -> int:
    from recospec.errors import UsageError
    from recospec.fetch.demo import run_demo

    policy = args.policy or ("base" if args.base else "recovery")
    if args.base and policy != "base":
        raise UsageError("expected --policy base with --base (the recovery is scripted), found "
                         "--policy recovery")
    base = None
    if args.base:
        from recospec.train.trainer import base_factory

        base = base_factory(args.base)
    spec = task_spec(args.task, args.spec) if args.spec else None
    result = run_demo(args.task, args.failure, seed=args.seed, out=args.out,
                      steps=args.steps, policy=policy, frames=args.frames, base=base, spec=spec,
                      save_trigger=args.save_trigger)
    from recospec.cli.output import echo

    for name, path in result.files.items():
        echo(f"wrote {name:10s} {path}")
    if not result.accepted:
        echo(f"the descriptor was not accepted (or no failure was seen); see {result.out}")
        return 1
    print(f"{policy}: {result.steps} steps, Q-score {result.qscore_start:g} -> "
          f"{result.qscore_end:g}, success {result.success}, "
          f"summed reward {result.total_reward:+.3f}")
    if result.solved_at is not None:
        print(f"solved at step {result.solved_at} (the Q-score rose), reward summed to there "
              f"{result.reward_to_solve:+.3f}")
    return 0
