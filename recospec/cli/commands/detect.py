"""``recospec detect``: ask a detector once; print its descriptor and the compile result.

Frames come from a folder of PNGs (``recospec detect FRAMES_DIR --task NAME``: the last
``--frames`` files in name order) or from a live env reset into a failure
(``--env recospec/SodaCanDisposal-v0 --failure F --seed S``: the reset frame, then one every
``--interval`` steps while the robot holds still). ``--detector vlm`` asks a chat-completions
server (``--base-url``); ``--detector sim`` is the simulator-state detector, live env only.
Every try of the VLM (reply, rejection reasons, errors) is printed to stderr.

Exit codes: 0 a descriptor the compiler accepts, 1 no descriptor or a rejected one, 2 usage.
"""

from __future__ import annotations

import argparse
import json


def register(parser: argparse.ArgumentParser) -> None:
    from recospec.vlm.options import add_detector_options, add_frame_options

    parser.add_argument("frames_dir", nargs="?", metavar="FRAMES_DIR",
                        help="a folder of PNG frames (file-name order is time order)")
    parser.add_argument("--task", help="the task the frames show (with FRAMES_DIR)")
    parser.add_argument("--env", metavar="ID", help="a live Fetch env id (or its task name)")
    parser.add_argument("--failure", help="the failure to reset the live env into")
    parser.add_argument("--seed", type=int, default=0, help="the live env's reset seed")
    add_detector_options(parser)
    add_frame_options(parser, default_frames=None)
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object: descriptor, result, attempts")


def _observation(args):
    """(task, observation, env or None) from the folder or the live env."""
    from recospec.errors import UsageError
    from recospec.ports import DetectorInput
    from recospec.vlm.options import frames_wanted

    count = frames_wanted(args)
    if (args.frames_dir is None) == (args.env is None):
        raise UsageError("expected FRAMES_DIR with --task, or --env with --failure, found "
                         + ("both" if args.env else "neither"))
    if args.frames_dir is not None:
        if not args.task:
            raise UsageError("expected --task NAME with FRAMES_DIR, found none")
        if args.detector in ("sim", "declared"):
            raise UsageError(f"the {args.detector} detector reads a live env: use --env")
        from recospec.vlm.frames import load_frames

        frames = load_frames(args.frames_dir, last=max(count, 1)) if count else []
        return args.task, DetectorInput(task=args.task, instruction="", frames=frames), None
    if not args.failure:
        raise UsageError("expected --failure NAME with --env, found none")
    from recospec.vlm.live import make_env, observe_failure, task_for
    from recospec.vlm.options import load_spec_for

    spec = load_spec_for(task_for(args.env), args.spec) if args.spec else None
    env = make_env(args.env, frames=count, interval=args.interval, width=args.width,
                   height=args.height, spec=spec)
    try:
        obs = observe_failure(env, args.failure, args.seed, frames=count, interval=args.interval)
    except BaseException:
        env.close()
        raise
    return obs.task, obs, env


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from recospec.cli.commands._specs import task_spec
    from recospec.reward.settle import check
    from recospec.vlm.options import build_detector, detector_target

    detector_target(args.detector)  # fail fast if it is not installed
    task, obs, env = _observation(args)
    try:
        if args.detector == "sim" and env is not None:
            from recospec.fetch.detector import require_known_failures

            require_known_failures(task, [args.failure])
        spec = task_spec(task, args.spec)
        if task not in spec.tasks:
            from recospec.errors import UsageError

            raise UsageError(f"expected a task the spec defines, found {task!r}")
        obs = replace(obs, instruction=obs.instruction or spec.tasks[task].instruction or "")
        detector = build_detector(args, spec, task, env.unwrapped if env is not None else None)
        descriptor = detector.detect(obs)
    finally:
        if env is not None:
            env.close()
    attempts = [a.to_json() for a in getattr(detector, "attempts", [])]
    result = check(spec, descriptor, trigger_state=obs.state) if descriptor is not None else None
    if args.json:
        print(json.dumps({"task": task, "descriptor": descriptor,
                          "result": result.to_json() if result is not None else None,
                          "attempts": attempts}))
    else:
        _print_attempts(attempts)
        _print_human(task, descriptor, result, spec)
    return 0 if result is not None and result.accepted else 1


def _print_attempts(attempts: list[dict]) -> None:
    """The VLM's tries on stderr; its replies and errors are the server's text: escaped."""
    from recospec.cli.output import echo

    for a in attempts:
        head = f"try {a['index']}: {a['status']}"
        if a["error"]:
            head += f": {a['error']}"
        echo(head, err=True)
        if a["reply"] is not None and a["status"] != "accepted":
            echo(f"  reply: {a['reply'][:300]}", err=True)
        for r in a["reasons"]:
            echo(f"  [{r['code']}] {r['field']}: {r['message']}", err=True)


def _print_human(task: str, descriptor, result, spec) -> None:
    from recospec.cli.output import echo
    from recospec.compiler.trace import accepted_lines, rejected_lines

    if descriptor is None:
        echo(f"no descriptor for task {task}: the detector saw no failure, or the model gave "
             "none it could stand by (the base policy keeps acting)")
        return
    print(json.dumps(descriptor, indent=2))
    if result.accepted:
        print("accepted")
        for line in accepted_lines(result, spec=spec):
            echo("  " + line)
    else:
        print(f"rejected ({len(result.rejection.reasons)} reason(s))")
        for line in rejected_lines(result):
            echo("  " + line)
