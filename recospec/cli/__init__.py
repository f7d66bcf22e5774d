"""The ``recospec`` command line: a thin argparse dispatcher over ``recospec.cli.commands``.

Each subcommand lives in its own module exposing ``register(subparsers)`` and ``run(args) ->
int``; modules are imported only when their command runs, so ``recospec check`` never pays for
(or imports) the simulator or the trainer. Exit codes: 0 ok, 1 findings/rejections, 2 usage.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from recospec.errors import RecoError

# command name -> (module under recospec.cli.commands, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "lint": ("lint", "check .reco files and print every diagnostic"),
    "fmt": ("fmt", "rewrite .reco files in canonical form"),
    "lsp": ("lsp", "the .reco language server for editors, over stdio (docs/editors.md)"),
    "check": ("check", "check VLM recovery descriptors against a spec"),
    "explain": ("explain", "print the full compile trace of one descriptor"),
    "schema": ("schema", "print the descriptor JSON Schema of a task"),
    "eval": ("evaluate_trajectory", "evaluate a compiled reward on a recorded trajectory"),
    "rank": ("rank", "test a reward before training: does every recovery outrank every other rollout"),
    "demo": ("demo", "run a failure, its detected descriptor and a recovery in the Fetch simulator"),
    "baseline": ("baseline", "the no-recovery (M1) baseline of the scripted base policy"),
    "train": ("train", "train residual recovery policies into the policy library"),
    "library": ("library", "list or show the entries of a policy library"),
    "evaluate": ("evaluate", "evaluate M1-M4 with the detector in the loop (table and plot)"),
    "report": ("report", "pool several evaluations' trials into one table and plot"),
    "detect": ("detect", "ask a failure detector (VLM or simulator) once; print its descriptor"),
    "detector-eval": ("detector_eval", "a detector's failure confusion matrix over env resets"),
}


# optional dependencies -> the extra that installs them (pyproject.toml)
_EXTRAS = {
    "mujoco": "sim", "gymnasium": "sim", "gymnasium_robotics": "sim",
    "torch": "train", "stable_baselines3": "train", "tensorboard": "train",
    "matplotlib": "train", "PIL": "vlm", "ray": "ray",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # usage errors exit 2, as documented
        from recospec.cli.output import shown

        self.print_usage(sys.stderr)
        print(f"recospec: error: {shown(message)}", file=sys.stderr)
        raise SystemExit(2)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The full parser, or (``only``) one whose other subcommands are listed but not loaded."""
    parser = _Parser(prog="recospec", description="Check .reco specs and compile VLM recovery "
                     "descriptors into stage-gated residual-RL rewards.")
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    for name, (module, help_text) in COMMANDS.items():
        sp = sub.add_parser(name, help=help_text, description=help_text)
        if only is not None and name != only:
            continue
        mod = importlib.import_module(f"recospec.cli.commands.{module}")
        mod.register(sp)
        sp.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(only=first if first in COMMANDS else None)
    args = parser.parse_args(argv)
    if args.version:
        from recospec import __version__

        print(f"recospec {__version__}")
        return 0
    if not getattr(args, "_run", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        code = int(args._run(args) or 0)
        sys.stdout.flush()
        return code
    except KeyboardInterrupt:
        return 130
    except RecoError as exc:
        # every command's errors of ours end here: one line (or a diagnostic block), exit 2
        # unless the error says otherwise (NotFoundError: 1); escaped, since it quotes paths,
        # labels and file contents (recospec/cli/output.py)
        from recospec.cli.output import shown

        print(f"recospec: error: {shown(exc)}", file=sys.stderr)
        return exc.exit_code
    except ModuleNotFoundError as exc:
        extra = _EXTRAS.get((exc.name or "").split(".")[0])
        if extra is None:
            raise
        print(f"recospec: error: `recospec {args.command}` needs the '{extra}' extra "
              f"({exc.name} is missing): pip install 'recospec[{extra}]'", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader (e.g. `| head`) left: not an error of ours; silence the final flush too
        import os

        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
