"""``recospec schema``: print a task's descriptor JSON Schema, for constrained decoding.

``recospec schema --task NAME`` looks the task up among the shipped specs; ``--spec FILE`` reads
it from a spec of yours (``--task`` may then be left out when the spec holds one task).
``--validation`` prints the generic schema every descriptor must satisfy instead. Exit codes: 0
printed, 2 for a usage error (unknown or missing task) or a broken spec.
"""

from __future__ import annotations

import argparse
import json

from recospec.errors import SpecError, UsageError


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--spec", metavar="FILE", help="a .reco spec (default: the shipped specs)")
    parser.add_argument("--task", metavar="NAME", help="the task (optional if the spec has one)")
    parser.add_argument(
        "--validation",
        action="store_true",
        help="print the generic descriptor validation schema instead of a task's",
    )


def run(args: argparse.Namespace) -> int:
    if args.validation:
        if args.spec or args.task:
            raise UsageError("--validation prints the generic schema; drop --spec and --task")
        from recospec.descriptor.schema import VALIDATION_SCHEMA

        return _print(VALIDATION_SCHEMA)
    from recospec.descriptor.schema import task_output_schema

    found = _task_from_spec(args.spec, args.task) if args.spec else _shipped_task(args.task)
    return _print(task_output_schema(found))


def _task_from_spec(path: str, name: str | None):
    """The named task of the spec at ``path`` (or its only task)."""
    from recospec.lang.loader import load

    result = load(path)
    if not result.ok:
        raise _broken(result)
    tasks = result.spec.tasks
    if name is None:
        if len(tasks) == 1:
            return next(iter(tasks.values()))
        raise UsageError(f"expected --task NAME for {path}, which holds {_names(tasks)}")
    if name not in tasks:
        raise UsageError(f"expected a task of {path}, found {name!r}; its tasks: {_names(tasks)}")
    return tasks[name]


def _shipped_task(name: str | None):
    """The named task from the shipped specs (every one but stdlib.reco)."""
    from recospec.lang.loader import load
    from recospec.lang.shipped import shipped_specs_dir

    paths = sorted(p for p in shipped_specs_dir().glob("*.reco") if p.name != "stdlib.reco")
    if name is not None:  # the shipped files are named after their task: try that one first
        paths.sort(key=lambda p: p.stem != name)
    known: dict[str, object] = {}
    for path in paths:
        result = load(path)
        if result.spec is not None and name in result.spec.tasks:
            if not result.ok:
                raise _broken(result)
            return result.spec.tasks[name]
        if result.spec is not None:
            known.update(result.spec.tasks)
    if name is None:
        raise UsageError(f"expected --task NAME (or --spec FILE); shipped tasks: {_names(known)}")
    raise UsageError(f"expected a shipped task, found {name!r}; shipped tasks: {_names(known)}")


def _names(tasks) -> str:
    return ", ".join(sorted(tasks)) or "none"


def _broken(result) -> SpecError:
    return SpecError(result.diagnostics, result.sources)


def _print(schema: dict) -> int:
    print(json.dumps(schema, indent=2))
    return 0
