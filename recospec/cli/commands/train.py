"""``recospec train``: train residual recovery policies into the policy library.

``recospec train --task T --failure F --variant V --steps N --seed S`` trains one entry in this
process with a progress bar. Several failures, variants or seeds (``--failure A B``,
``--variant M2 M3 M4``, ``--seed 0 1``) train every combination, in worker processes (default,
``--workers``) or as Ray tasks (``--backend ray``). ``--resume`` continues interrupted runs from
their newest checkpoint and skips finished entries. Exit 0 when every entry trained, 1 when one
failed, 2 on a usage error.
"""

from __future__ import annotations

import argparse
import itertools
import sys

from recospec.cli.commands._specs import add_spec_option


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", required=True, help="the task (a spec defines it)")
    parser.add_argument("--failure", nargs="+", required=True, metavar="F",
                        help="failure(s) whose initializer episodes start from")
    parser.add_argument("--variant", nargs="+", default=["M4"], metavar="V",
                        choices=["M2", "M3", "M4", "potential"], help="reward variant(s)")
    parser.add_argument("--seed", nargs="+", type=int, default=[0], metavar="S", help="seed(s)")
    parser.add_argument("--steps", type=int, required=True, help="env steps per entry")
    parser.add_argument("--preset", default="cpu", choices=["cpu", "paper"],
                        help="cpu: (128, 128) MLP, 2 envs; paper: (4096, 1024, 128), for a GPU")
    parser.add_argument("--algo", default="ppo", choices=["ppo", "sac"], help="the learner")
    parser.add_argument("--library", default="library", metavar="DIR", help="policy library")
    parser.add_argument("--trust-library", action="store_true",
                        help="read library entries another user owns or may write (docs/security.md)")
    parser.add_argument("--resume", action="store_true",
                        help="continue unfinished runs from their last checkpoint")
    parser.add_argument("--episode-steps", type=int, default=None,
                        help="steps per episode (default: the task's recovery horizon)")
    parser.add_argument("--checkpoint-every", type=int, default=20_000, metavar="STEPS")
    parser.add_argument("--log-every", type=int, default=0, metavar="STEPS",
                        help="plain progress lines when not on a terminal (default: per checkpoint)")
    parser.add_argument("--backend", default="process", choices=["process", "ray"])
    parser.add_argument("--workers", type=int, default=None, help="parallel processes")
    add_spec_option(parser)
    parser.add_argument("--base", default=None, metavar="MODULE:CALLABLE|openpi://HOST:PORT|FILE",
                        help="base-policy factory called with the task env, or a policy server "
                             "(openpi://HOST:PORT, or a server .toml file: docs/vla.md)")
    parser.add_argument("--xyz-scale", type=float, default=0.25)
    parser.add_argument("--gripper-scale", type=float, default=0.5,
                        help="residual scale of the gripper dimension (default 0.5, for a +-0.2 base)")
    parser.add_argument("--device", default="cpu", help="torch device (cpu, cuda)")
    parser.add_argument("--no-tensorboard", action="store_true")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a preset hyperparameter (n_envs=4, n_steps=256, ...)")


def parse_overrides(items: list[str]) -> dict:
    """``["n_steps=256", "learning_rate=1e-4"]`` -> values parsed as JSON (numbers, lists)."""
    import json

    from recospec.errors import UsageError

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageError(f"expected --set KEY=VALUE, found {item!r}")
        try:
            out[key] = json.loads(value)
        except ValueError:
            raise UsageError(f"expected a JSON value in --set {item!r}, found {value!r}") from None
    return out


def configs_from_args(args: argparse.Namespace) -> list:
    from recospec.train.config import TrainConfig

    overrides = parse_overrides(args.set)
    return [
        TrainConfig(task=args.task, failure=f, variant=v, steps=args.steps, seed=s,
                    library=args.library, preset=args.preset, algo=args.algo,
                    episode_steps=args.episode_steps, checkpoint_every=args.checkpoint_every,
                    resume=args.resume, specs=tuple(args.spec), xyz_scale=args.xyz_scale,
                    gripper_scale=args.gripper_scale, tensorboard=not args.no_tensorboard,
                    log_every=args.log_every, overrides=dict(overrides))
        for f, v, s in itertools.product(args.failure, args.variant, args.seed)
    ]


def run(args: argparse.Namespace) -> int:
    from recospec.cli.output import echo

    if args.trust_library:  # the environment carries it into worker processes too
        import os

        os.environ["RECOSPEC_TRUST_LIBRARY"] = "1"
    try:
        from recospec.train.trainer import DEFAULT_BASE, base_factory

        base = args.base or DEFAULT_BASE
        base_factory(base)  # a bad --base (or server file) fails before any entry starts
        configs = configs_from_args(args)
        from recospec.cli.commands._specs import task_spec
        from recospec.train.trainer import check_failures

        spec = task_spec(args.task, args.spec)
        check_failures(spec, args.task, args.failure)
        from recospec.fetch.start_states import check_start_states

        check_start_states(spec, args.task, args.failure)  # a Fetch task: each can be reset into
        if len(configs) == 1 and args.backend == "process":
            from recospec.train.interrupt import latched
            from recospec.train.trainer import train

            with latched():
                entry = train(configs[0], base=base, device=args.device)
            echo(f"trained {entry.key.label()}: {entry.steps} steps ({entry.learner}) -> "
                 f"{entry.path}")
            return 0
        from recospec.train.parallel import train_many

        def report(result):
            label = result.config.key.label()
            if result.ok:
                echo(f"trained {label}: {result.steps} steps -> {result.path}", flush=True)
            else:
                echo(f"failed {label}: {result.error}", err=True, flush=True)

        results = train_many(configs, backend=args.backend, workers=args.workers, base=base,
                             on_done=report, device=args.device)
    except KeyboardInterrupt:
        every = args.checkpoint_every
        print(f"recospec: interrupted; the same command with --resume continues each unfinished "
              f"entry from its last checkpoint (one every {every} env steps)", file=sys.stderr)
        return 130
    failed = [r for r in results if not r.ok]
    print(f"{len(results) - len(failed)} of {len(results)} entries trained")
    return 1 if failed else 0
