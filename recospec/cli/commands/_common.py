"""What ``check``, ``explain`` and ``eval`` share: finding specs, reading inputs, printing.

Imported only when one of those commands runs; it loads the core (lark, pydantic, numpy) but
never the simulator or the trainer. Errors are raised, never printed here: ``recospec.cli.main``
prints the one line and picks the exit code.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from recospec import safeio
from recospec.compiler.algorithm import check
from recospec.compiler.plan import CheckResult
from recospec.descriptor.reading import read_descriptor_lines
from recospec.descriptor.rejection import Reason, Rejection
from recospec.errors import RecoError, SpecError, UsageError
from recospec.lang.specindex import SpecIndex
from recospec.reward.compiled import CompiledReward
from recospec.reward.settle import settle

MAX_INPUT_BYTES = 64 * 1024 * 1024  # a JSON Lines file may hold many descriptors
_CHUNK = 4096  # report lines printed per write
_MEMO = 4096  # outcomes (and their printed lines) remembered for repeated descriptors
_MEMO_TEXT = 64 * 1024  # a longer record's text is not kept as a key


MAX_JSON_FILE_BYTES = 16 * 1024 * 1024  # a trigger state or another small JSON input


def load_json_file(path: str, what: str) -> Any:
    """A small JSON input (trigger state, ...), read safely and parsed strictly (finite numbers,
    bounded nesting, unique keys); raises RecoError with a clear message."""
    from recospec import safeio

    try:
        if path == "-":
            data = safeio.read_stdin(MAX_JSON_FILE_BYTES, what)
        else:
            data = safeio.read_bytes(path, limit=MAX_JSON_FILE_BYTES, what=f"{what} file")
        return safeio.loads_json(data, what=f"{what} {path}")
    except (safeio.FileReadError, safeio.JSONInputError) as exc:
        raise RecoError(str(exc)) from None


def load_state_file(path: str) -> dict:
    """A trigger state file: :func:`load_json_file`, then checked as a state (finite numbers,
    no booleans or strings for numbers; recospec.engine.state.check_state)."""
    from recospec.engine.state import check_state
    from recospec.errors import StateError

    state = load_json_file(path, "trigger state")
    try:
        return check_state(state, f"trigger state {path}")
    except StateError as exc:
        raise RecoError(str(exc)) from None


@dataclass
class Outcome:
    result: CheckResult
    spec: Any = None
    reward: CompiledReward | None = None  # settled on the trigger state, when one was given

    @property
    def accepted(self) -> bool:
        return self.result.accepted


@dataclass
class Session:
    """One command's descriptor inputs, the specs they are checked against, and the printing.

    Bad usage and broken specs raise our errors (the entry point prints them, exit 2); a
    rejected descriptor is an outcome, reported and counted (exit 1 is the command's choice).
    """

    index: SpecIndex
    variant: str = "M4"
    gamma: float = 0.99
    trigger: Any = None
    json_out: bool = False
    counts: dict = field(default_factory=lambda: {"accepted": 0, "rejected": 0})
    _console: Any = None
    buffered: bool = False  # report() may hold lines back (flush() prints them): `check` only
    _pending: list = field(default_factory=list)  # escaped lines not printed yet
    _bodies: dict = field(default_factory=dict)  # (id(outcome), full) -> (outcome, lines)
    _checked: dict = field(default_factory=dict)  # a record's text -> its outcome
    _same: dict = field(default_factory=dict)  # a descriptor but its confidence -> outcome

    @classmethod
    def from_args(cls, args) -> Session:
        for path in args.spec:
            if not Path(path).is_file():
                raise UsageError(f"expected a spec file, found no file {path!r}")
        for d in args.search_path:
            if not Path(d).is_dir():
                raise UsageError(f"expected a search-path directory, found none at {d!r}")
        from recospec.compiler.plan import check_gamma

        session = cls(
            SpecIndex(specs=args.spec, search_path=args.search_path),
            variant=args.variant,
            gamma=check_gamma(args.gamma, "--gamma"),
            json_out=getattr(args, "json", False),
        )
        if getattr(args, "trigger", None):
            try:
                session.trigger = load_state_file(args.trigger)
            except RecoError as exc:
                raise UsageError(str(exc)) from None
        return session

    # ---- inputs ---------------------------------------------------------------------------

    def iter_inputs(self, paths: list[str]) -> Iterator[tuple[str, int | None, Any]]:
        """(source, line, record) for every descriptor in every input, in order."""
        for path in paths:
            try:
                if path == "-":
                    data = safeio.read_stdin(MAX_INPUT_BYTES, "descriptors")
                else:
                    data = safeio.read_bytes(path, limit=MAX_INPUT_BYTES, what="descriptor file")
            except safeio.FileReadError as exc:
                if exc.reason == "too_large":
                    yield path, None, _oversized()
                    continue
                raise UsageError(str(exc)) from None
            for record in read_descriptor_lines(data):
                yield path, record.line, record

    def one(self, path: str) -> tuple[str, int | None, Outcome]:
        """The one descriptor in ``path``, checked (and settled on the trigger, if given)."""
        records = list(self.iter_inputs([path]))
        if len(records) != 1:
            raise UsageError(f"expected one descriptor, found {len(records)}; use "
                             "`recospec check` for many")
        source, line, record = records[0]
        return source, line, self.check(record)

    # ---- checking -------------------------------------------------------------------------

    def check(self, record) -> Outcome:
        """Check one record; a spec that does not load raises :class:`SpecError`.

        A record whose text was checked a moment ago gets the same outcome back without a
        second check (JSON Lines of VLM replies repeat): checking is a pure function of the text
        and this session's spec, variant, gamma and trigger."""
        raw = record.raw
        if isinstance(raw, (bytes, str)) and len(raw) <= _MEMO_TEXT:
            hit = self._checked.get(raw)
            if hit is None:
                hit = self._check(record)
                if len(self._checked) >= _MEMO:
                    self._checked.pop(next(iter(self._checked)))
                self._checked[raw] = hit
            return hit
        return self._check(record)

    def _check(self, record) -> Outcome:
        if record.descriptor is None:
            return self._check_broken(record)
        desc = record.descriptor
        _, loaded = self.index.for_task(desc.task)
        if loaded is None:
            return Outcome(CheckResult(None, self._unknown_task(desc), desc))
        if not loaded.ok:
            raise _spec_error(loaded)
        spec = loaded.spec
        # the same report but for its confidence (a VLM's replies on one failure mostly differ
        # only there): everything but the threshold and the number shown is the same
        key = (desc.task, desc.failure, desc.stage, desc.entities, desc.reward_mask)
        same = self._same.get(key)
        if same is not None and same.spec is spec:
            reused = _with_confidence(same, desc)
            if reused is not None:
                return reused
        result = check(spec, desc, variant=self.variant, gamma=self.gamma)
        outcome = Outcome(result, spec)
        if self.trigger is not None:
            # a trigger state that lacks what the filters read is a StateError: the entry point's
            settled, reward = settle(spec, result, self.trigger)
            outcome = Outcome(settled, spec, reward)
        if result.rejection is None or "low_confidence" not in result.rejection.codes:
            if len(self._same) >= _MEMO:
                self._same.pop(next(iter(self._same)))
            self._same[key] = outcome
        return outcome

    def _check_broken(self, record) -> Outcome:
        """A descriptor with schema errors: still report what else is wrong with it."""
        rejection = Rejection(reasons=tuple(record.reasons))
        if record.raw is None or not all(r.code == "schema" for r in record.reasons):
            return Outcome(CheckResult(None, rejection))
        from recospec.compiler.algorithm import check_read

        valid = record.valid
        if valid is None:  # a record made by hand: read it for its valid fields
            from recospec.descriptor.reading import read_partial

            _, _, valid = read_partial(record.raw)
        _, loaded = self.index.for_task(valid.get("task"))
        if loaded is None or not loaded.ok:
            return Outcome(CheckResult(None, rejection))
        return Outcome(check_read(loaded.spec, None, list(record.reasons), valid,
                                  variant=self.variant, gamma=self.gamma), loaded.spec)

    def _unknown_task(self, desc) -> Rejection:
        known = self.index.tasks()
        if desc.task is None:
            reason = Reason(
                code="unknown_task", field="$.task", value=None,
                message=f"expected a task name (known tasks: {', '.join(known) or 'none'}), found none",
                hint="add \"task\" to the descriptor, or pass the one spec with --spec",
            )
        else:
            reason = Reason(
                code="unknown_task", field="$.task", value=desc.task,
                message=f"expected a known task ({', '.join(known) or 'none'}), found {desc.task!r}",
                hint="pass the spec that defines it with --spec or --search-path",
            )
        return Rejection(reasons=(reason,))

    # ---- output ---------------------------------------------------------------------------

    @property
    def console(self):
        if self._console is None:
            from recospec.cli.output import console

            self._console = console()
        return self._console

    def report(self, source: str, line: int | None, outcome: Outcome, *, quiet: bool = False,
               full: bool = False) -> None:
        where = source if line is None else f"{source}:{line}"
        result = outcome.result
        self.counts["accepted" if result.accepted else "rejected"] += 1
        if self.json_out:
            obj = {"source": source, "line": line, **result.to_json()}
            sys.stdout.write(json.dumps(obj) + "\n")
            return
        from recospec.cli.output import shown

        lines = self._pending
        if result.accepted:
            lines.append(("bold green", "accepted", shown(where)))
        else:
            n = len(result.rejection.reasons)
            lines.append(("bold red", "rejected",
                          f"{shown(where)} ({n} reason{'s' if n != 1 else ''})"))
        if not quiet:
            lines += self._body(outcome, full)
        if not self.buffered or len(lines) >= _CHUNK:
            self.flush()

    def _body(self, outcome: Outcome, full: bool) -> list[str]:
        """The escaped lines under a verdict, remembered for the outcomes :meth:`check` gave
        out last (a repeated descriptor is one outcome, rendered once)."""
        key = (id(outcome), full)
        hit = self._bodies.get(key)
        if hit is not None and hit[0] is outcome:
            return hit[1]
        from recospec.cli.output import shown
        from recospec.compiler.trace import accepted_lines, rejected_lines

        result = outcome.result
        texts = accepted_lines(result, full=full, spec=outcome.spec) if result.accepted \
            else rejected_lines(result)
        body = ["  " + shown(text) for text in texts]
        if len(self._bodies) >= _MEMO:
            self._bodies.pop(next(iter(self._bodies)))
        self._bodies[key] = (outcome, body)  # the outcome is held, so its id is not reused
        return body

    def flush(self) -> None:
        """Print the lines reported so far, in one write (recospec/cli/output.py)."""
        if self._pending:
            from recospec.cli.output import print_lines

            lines, self._pending = self._pending, []
            print_lines(self.console, lines)

    def finish(self) -> None:
        if self.json_out:
            return
        self.flush()
        a, r = self.counts["accepted"], self.counts["rejected"]
        if a + r > 1:
            self.console.print(f"{a} accepted, {r} rejected")  # our own text: no escaping


def _with_confidence(outcome: Outcome, desc) -> Outcome | None:
    """``outcome`` (of a descriptor equal to ``desc`` but for its confidence, which passed the
    task's threshold) for ``desc``; None when ``desc``'s confidence does not pass it."""
    result = outcome.result
    task = result.plan.task if result.plan is not None else result.rejection.task
    decl = outcome.spec.tasks.get(task) if task is not None else None
    if decl is None or desc.confidence < (decl.min_confidence or 0.0):
        return None
    plan = replace(result.plan, confidence=desc.confidence) if result.plan is not None else None
    return Outcome(CheckResult(plan, result.rejection, desc, result.bindings), outcome.spec,
                   outcome.reward)


def _spec_error(loaded) -> SpecError:
    """The spec a descriptor needs does not load: its errors (or, with none, every warning)."""
    from recospec.lang.diagnostics import has_errors

    shown = [d for d in loaded.diagnostics if d.level == "error" or not has_errors(loaded.diagnostics)]
    return SpecError(shown, loaded.sources)


def _oversized():
    from recospec.descriptor.reading import DescriptorRecord

    reason = Reason(code="too_large", field="$", value=None,
                    message=f"expected an input of at most {MAX_INPUT_BYTES} bytes, found more",
                    hint="split the file")
    return DescriptorRecord(None, None, [reason])
