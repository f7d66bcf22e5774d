"""Command-line options shared by ``recospec detect`` and ``recospec detector-eval``.

``--detector`` picks any :class:`~recospec.ports.Detector` factory, the convention of
``recospec evaluate``: a callable ``make(spec=, task=, env=, confusion=, seed=)``. ``vlm`` is
:func:`recospec.vlm.detector.make_detector` (configured by the ``--base-url`` ... options
below), ``sim`` the simulator-state detector ``recospec.fetch.detector:make_detector``,
``declared`` a perfect detector that reports the failure a live env was reset into (for failures
written in a ``--spec`` file alone, which ``sim`` cannot recognize), and ``MODULE:CALLABLE``
anything else. Standard library only at import: the commands import this
in ``register``.
"""

from __future__ import annotations

import argparse
import importlib.util
from typing import Any

from recospec.errors import UsageError
from recospec.vlm.frames import DEFAULT_FRAMES, DEFAULT_INTERVAL, STEPS_PER_SECOND

DETECTORS = {
    "vlm": "recospec.vlm.detector:make_detector",
    "sim": "recospec.fetch.detector:make_detector",
    "declared": "recospec.train.evaluation:declared_detector",
}


def add_detector_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--detector", default="vlm", metavar="vlm|sim|declared|MODULE:CALLABLE",
                        help="vlm: a chat-completions VLM (default); sim: the simulator-state "
                        "detector (shipped failures); declared: the failure the env was reset "
                        "into; or a factory make(spec=, task=, env=, confusion=, seed=)")
    from recospec.lang.specindex import SPEC_HELP

    parser.add_argument("--spec", action="append", default=[], metavar="FILE", help=SPEC_HELP)
    vlm = parser.add_argument_group("VLM detector (--detector vlm)")
    vlm.add_argument("--base-url", default=None, metavar="URL",
                     help="OpenAI-compatible server, e.g. http://127.0.0.1:8000/v1 (default: "
                     "$RECOSPEC_VLM_BASE_URL, else that)")
    vlm.add_argument("--model", default=None,
                     help="model name (default: $RECOSPEC_VLM_MODEL, else Qwen/Qwen3-VL-8B-Instruct)")
    vlm.add_argument("--api-key-env", default=None, metavar="VAR",
                     help="environment variable holding the API key (default "
                     "RECOSPEC_VLM_API_KEY, falling back to OPENAI_API_KEY)")
    vlm.add_argument("--timeout", type=float, default=None, help="seconds per request (default 60)")
    vlm.add_argument("--retries", type=int, default=None,
                     help="HTTP retries after a failed request (default 2)")
    vlm.add_argument("--tries", type=int, default=None,
                     help="answers asked of the model, re-prompting after rejections (default 3)")
    sim = parser.add_argument_group("simulator detector (--detector sim)")
    sim.add_argument("--confusion", choices=["on", "off"], default="on",
                     help="the simulator detector's confusion model (default on)")
    sim.add_argument("--detector-seed", type=int, default=0, metavar="S",
                     help="seed of the simulator detector's confusion draws")


def add_frame_options(parser: argparse.ArgumentParser, default_frames: int | None) -> None:
    shown = "5 for vlm, 0 otherwise" if default_frames is None else str(default_frames)
    parser.add_argument("--frames", type=int, default=default_frames, metavar="N",
                        help=f"frames in the history (default {shown})")
    parser.add_argument("--interval", type=int, default=DEFAULT_INTERVAL, metavar="STEPS",
                        help=f"env steps between frames (default {DEFAULT_INTERVAL}: 15 s at 25 "
                        "steps/s, the paper's interval)")
    parser.add_argument("--interval-s", type=float, default=None, metavar="SECONDS",
                        help="the frames' spacing as the prompt states it (default: --interval "
                        "at 25 steps/s)")
    parser.add_argument("--width", type=int, default=480, help="rendered frame width")
    parser.add_argument("--height", type=int, default=480, help="rendered frame height")


def frames_wanted(args) -> int:
    if args.frames is not None:
        if args.frames < 0:
            raise UsageError(f"expected --frames >= 0, found {args.frames}")
        return args.frames
    return DEFAULT_FRAMES if args.detector == "vlm" else 0


def interval_seconds(args) -> float:
    if args.interval_s is not None:
        return args.interval_s
    return args.interval / STEPS_PER_SECOND


def detector_target(name: str) -> str:
    """The ``MODULE:CALLABLE`` of a ``--detector`` value; a clear error if it is not installed."""
    target = DETECTORS.get(name, name)
    module = target.partition(":")[0]
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        if name == "sim":
            raise UsageError("the simulator-state detector (recospec.fetch.detector) is not "
                             "available in this installation; use --detector vlm or "
                             "MODULE:CALLABLE")
        raise UsageError(f"expected an importable detector factory, found no module {module!r}")
    return target


def build_detector(args, spec, task: str, env: Any = None):
    """The detector ``args`` ask for, for ``task`` of ``spec`` (``env``: a live env, if any)."""
    from recospec.ports import resolve_factory as resolve

    factory = resolve(detector_target(args.detector))
    kwargs: dict[str, Any] = {"spec": spec, "task": task, "env": env,
                              "confusion": args.confusion == "on", "seed": args.detector_seed}
    if args.detector == "vlm":
        kwargs.update(base_url=args.base_url, model=args.model, api_key_env=args.api_key_env,
                      timeout=args.timeout, retries=args.retries, max_tries=args.tries,
                      interval_s=interval_seconds(args))
    return factory(**kwargs)


def load_spec_for(task: str, specs) -> Any:
    """The checked spec defining ``task`` (explicit ``--spec`` files first, then shipped)."""
    from recospec.lang.specindex import load_task_spec

    return load_task_spec(task, specs)
