"""``recospec detector-eval``: a detector's confusion matrix over seeded failure resets.

``recospec detector-eval --env recospec/SodaCanDisposal-v0 --detector sim --resets 20`` resets
the env into every failure of its task ``--resets`` times (seeds ``--seed`` upwards), asks the
detector once per reset and writes, under ``--out``:

- ``confusion.csv``: rows = true failure, columns = predicted failure and ``none``, each row
  normalized, plus the support (resets behind the row);
- ``confusion_counts.csv``: the same as counts;
- ``confusion.png``: the paper's figure (heatmap, percentages, support column);
- ``summary.json``: aggregate and macro accuracy and the class-wise std, overall and per task;
- ``detections.jsonl``: every reset, its seed, the prediction and the descriptor.

``--env`` may be given once per task; predictions stay within each task's catalog (block
diagonal), as in the paper. Exit codes: 0 written, 2 usage error.
"""

from __future__ import annotations

import argparse
import json


def register(parser: argparse.ArgumentParser) -> None:
    from recospec.vlm.options import add_detector_options, add_frame_options

    parser.add_argument("--env", action="append", required=True, metavar="ID",
                        help="a Fetch env id or task name (repeatable: one matrix over all)")
    parser.add_argument("--resets", type=int, default=10, metavar="N",
                        help="resets per failure (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first reset")
    parser.add_argument("--failure", action="append", default=[], metavar="NAME",
                        help="only these failures (repeatable; default: the whole catalog)")
    parser.add_argument("--out", default="detector_eval", metavar="DIR",
                        help="output folder (default detector_eval)")
    add_detector_options(parser)
    add_frame_options(parser, default_frames=None)
    parser.add_argument("--quiet", "-q", action="store_true", help="no per-reset progress")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from recospec.errors import UsageError
    from recospec.vlm.evaluation import evaluate
    from recospec.vlm.options import build_detector, detector_target, frames_wanted, load_spec_for

    detector_target(args.detector)  # fail fast if it is not installed
    frames = frames_wanted(args)
    if args.interval < 1:
        raise UsageError(f"expected --interval >= 1, found {args.interval}")

    from recospec.cli.output import echo

    def progress(d):
        if not args.quiet:
            echo(f"{d.task} {d.failure} seed {d.seed}: {d.predicted or 'none'}", err=True)

    matrix, detections = evaluate(
        args.env, lambda task: load_spec_for(task, args.spec),
        lambda spec, task, env: build_detector(args, spec, task, env),
        resets=args.resets, seed=args.seed, frames=frames, interval=args.interval,
        width=args.width, height=args.height, failures=args.failure, progress=progress)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "confusion.csv").write_text(matrix.to_csv(), encoding="utf-8")
        (out / "confusion_counts.csv").write_text(matrix.to_csv(normalized=False),
                                                  encoding="utf-8")
        tasks = list(dict.fromkeys(r.task for r in matrix.rows))
        summary = {"detector": args.detector, "resets": args.resets, "seed": args.seed,
                   "frames": frames, "interval": args.interval, "overall": matrix.summary(),
                   "tasks": [matrix.summary(t) for t in tasks]}
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        with (out / "detections.jsonl").open("w", encoding="utf-8") as fh:
            for d in detections:
                fh.write(json.dumps(d.to_json()) + "\n")
        matrix.write_png(out / "confusion.png",
                         title=f"Failure detector confusion matrix ({args.detector})")
    except OSError as exc:
        raise UsageError(f"expected a writable output folder, found {exc.strerror or exc}: "
                         f"{out}") from None
    print(matrix.to_csv(), end="")
    s = summary["overall"]
    if s["aggregate_accuracy"] is not None:
        print(f"{s['detections']} detections: aggregate {100 * s['aggregate_accuracy']:.1f}%, "
              f"macro {100 * s['macro_accuracy']:.1f}%, class-wise std "
              f"{100 * s['classwise_std']:.1f} pp; written to {out}/")
    return 0
