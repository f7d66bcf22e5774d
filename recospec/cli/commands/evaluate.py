"""``recospec evaluate``: M1-M4 with the detector in the loop; CSV, Markdown and a PNG plot.

``recospec evaluate --task T --failure A B --method M1 M2 M3 M4 --seed 0 1 --library DIR
--out DIR`` runs ``--trials`` trials (default 20) per method and library seed, each from a
failure state (failures taken in turn), and writes ``<name>.csv`` (pooled and per failure:
success rate, binomial SE, Q-score), ``<name>_trials.csv``, ``<name>.md`` (the paper's table
layout) and ``<name>.png`` (its Figure 4 style). Exit 0 done, 2 usage error or missing entries.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from recospec.cli.commands._specs import add_spec_option
from recospec.errors import UsageError


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", required=True)
    parser.add_argument("--failure", nargs="+", required=True, metavar="F",
                        help="failures whose states trials start from (in turn)")
    parser.add_argument("--method", nargs="+", default=["M1", "M2", "M3", "M4"], metavar="M",
                        choices=["M1", "M2", "M3", "M4", "potential"])
    parser.add_argument("--seed", nargs="+", type=int, default=[0], metavar="S",
                        help="library seeds (each gives its own set of trials)")
    parser.add_argument("--trials", type=int, default=20, help="trials per method and seed")
    parser.add_argument("--library", default="library", metavar="DIR")
    parser.add_argument("--trust-library", action="store_true",
                        help="read library entries another user owns or may write (docs/security.md)")
    parser.add_argument("--out", default="results", metavar="DIR")
    parser.add_argument("--name", default=None, help="output file stem (default: the task)")
    parser.add_argument("--horizon", type=int, default=None,
                        help="env steps per trial (default: the task's recovery horizon)")
    parser.add_argument("--interval", type=int, default=10,
                        help="monitoring interval: env steps between detector queries")
    parser.add_argument("--threshold", type=float, default=None,
                        help="deployment threshold (default: the task's min_confidence)")
    parser.add_argument("--confusion", choices=["on", "off"], default="on",
                        help="the simulator detector's confusion model")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed0", type=int, default=10_000, help="env seed of the first trial")
    add_spec_option(parser)
    parser.add_argument("--base", default=None, metavar="MODULE:CALLABLE|openpi://HOST:PORT|FILE",
                        help="the base policy the entries were trained behind (docs/vla.md)")
    parser.add_argument("--detector", default=None, metavar="sim|declared|MODULE:CALLABLE",
                        help="sim: the simulator-state detector (default; shipped failures only); "
                        "declared: a perfect one that reports the failure each trial was reset "
                        "into (for failures written in a --spec file alone); or a factory "
                        "make(spec=, task=, env=, confusion=, seed=)")


def run(args: argparse.Namespace) -> int:
    if args.trust_library:  # the environment carries it into worker processes too
        import os

        os.environ["RECOSPEC_TRUST_LIBRARY"] = "1"
    from recospec.train.config import recovery_horizon

    if args.horizon is None:
        args.horizon = recovery_horizon(args.task, 300)
    problems = [why for bad, why in (
        (args.trials < 1, f"expected --trials >= 1, found {args.trials}"),
        (args.horizon < 1, f"expected --horizon >= 1, found {args.horizon}"),
        (args.interval < 1, f"expected --interval >= 1, found {args.interval}"),
        (args.seed0 < 0, f"expected --seed0 >= 0, found {args.seed0}"),
        (any(s < 0 for s in args.seed), f"expected --seed values >= 0, found {args.seed}"),
        (Path(args.out).exists() and not Path(args.out).is_dir(),
         f"expected --out to be a folder, found the file {args.out}"),
    ) if bad]
    if problems:
        raise UsageError("; ".join(problems))
    return _run(args)


def _run(args: argparse.Namespace) -> int:
    from recospec.cli.commands._specs import task_spec
    from recospec.train import evaluation, report
    from recospec.train.library import PolicyLibrary
    from recospec.train.trainer import DEFAULT_BASE, base_factory, check_failures

    base_factory(args.base or DEFAULT_BASE)  # a bad --base fails before anything runs
    spec = task_spec(args.task, args.spec)
    decl = spec.tasks[args.task]
    check_failures(spec, args.task, args.failure)
    from recospec.fetch.start_states import check_start_states

    check_start_states(spec, args.task, args.failure)
    detector = {"sim": evaluation.DEFAULT_DETECTOR, "declared": evaluation.DECLARED_DETECTOR,
                None: evaluation.DEFAULT_DETECTOR}.get(args.detector, args.detector)
    if detector == evaluation.DEFAULT_DETECTOR:
        from recospec.fetch.detector import require_known_failures

        require_known_failures(args.task, args.failure)
    elif detector != evaluation.DECLARED_DETECTOR:
        from recospec.ports import resolve_factory

        resolve_factory(detector)  # a bad --detector fails here, not inside a worker
    for flag, values in (("--method", args.method), ("--seed", args.seed),
                         ("--failure", args.failure)):
        if len(set(values)) != len(values):  # a repeated seed would count its trials twice
            raise UsageError(f"expected {flag} values given once each, found "
                             f"{' '.join(map(str, values))}")
    threshold = args.threshold if args.threshold is not None else float(decl.min_confidence or 0.5)
    jobs = []
    for method in args.method:
        seeds = [None] if method == "M1" else args.seed
        for seed in seeds:
            jobs.append(evaluation.EvalJob(
                task=args.task, method=method, seed=seed, failures=tuple(args.failure),
                trials=args.trials, library=args.library, horizon=args.horizon,
                interval=args.interval, threshold=threshold, confusion=args.confusion == "on",
                seed0=args.seed0, specs=tuple(args.spec), base=args.base or "",
                detector=detector))
    library = PolicyLibrary(args.library)
    for job in jobs:  # fail before any trial runs when an entry is missing or stale
        if job.method != "M1":
            evaluation.load_policies(library, spec, job.task, job.method, job.seed, job.failures,
                                     job.base or DEFAULT_BASE)
    results = evaluation.run_jobs(jobs, workers=args.workers)
    summaries = report.summarize(results)
    out, name = Path(args.out), args.name or args.task
    report.write_csv(summaries, out / f"{name}.csv")
    report.write_trials_csv(results, out / f"{name}_trials.csv")
    (out / f"{name}.md").write_text(report.markdown(summaries))
    report.plot(summaries, out / f"{name}.png", title=plot_title(args, detector))
    evaluation.record_in_library(results, library, name)
    from recospec.cli.output import echo

    echo(report.markdown(summaries))
    echo(f"wrote {out / name}.csv, .md, .png and {name}_trials.csv")
    return 0


def plot_title(args, detector: str) -> str:
    """The plot's title names the detector that ran: ``--confusion`` means something only for
    the simulator-state detector (the declared one is perfect, a custom one is its own)."""
    from recospec.train import evaluation

    if detector == evaluation.DEFAULT_DETECTOR:
        seen = f"detector confusion {args.confusion}"
    elif detector == evaluation.DECLARED_DETECTOR:
        seen = "perfect detector (declared)"
    else:
        seen = f"detector {detector}"
    return f"{args.task}: {args.trials} trials per method and seed, {seen}"
