"""The exceptions recospec raises at its public API.

Every error a user can cause is a subclass of :class:`RecoError`, so callers can catch one type
and never see a raw Lark, pydantic or KeyError escaping from user input.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from recospec.lang.diagnostics import Diagnostic


class RecoError(Exception):
    """Root of every error recospec raises on bad input.

    The command line prints one line, its error prefix and the message, for any of them (in
    ``recospec.cli.main``, the one place that prints errors) and exits with
    ``exit_code`` (2: bad usage or unreadable input; subclasses may say 1).
    """

    exit_code = 2


class RecoSyntaxError(RecoError):
    """A `.reco` file that does not parse; carries one diagnostic with file:line:col."""

    def __init__(self, diagnostic: Diagnostic, source: str | None = None):
        self.diagnostic = diagnostic
        self.source = source
        super().__init__(diagnostic.render(source))


class SpecError(RecoError):
    """A spec that parsed but failed its semantic checks (or could not be read / imported)."""

    def __init__(self, diagnostics: Sequence[Diagnostic], sources: dict[str, str] | None = None):
        self.diagnostics = list(diagnostics)
        self.sources = dict(sources or {})
        errors = [d for d in self.diagnostics if d.level == "error"]
        shown = errors or self.diagnostics
        text = "\n".join(d.render(self.sources.get(d.span.file) if d.span else None) for d in shown)
        super().__init__(f"{len(errors)} error(s) in spec:\n{text}")


class DescriptorError(RecoError):
    """A descriptor rejected by the compiler; carries the structured rejection."""

    def __init__(self, rejection):
        self.rejection = rejection
        super().__init__(str(rejection))


class StateError(RecoError):
    """A state given to a compiled reward lacks a value it needs, or has the wrong shape."""


class BindError(RecoError):
    """An adapter could not bind a spec entity to the environment (e.g. no such body)."""


class UsageError(RecoError):
    """A command-line or API call used wrongly (bad flags, missing task name, ...)."""


class NotFoundError(RecoError):
    """What a command was asked to show does not exist (a library entry, a task's logs): exit 1."""

    exit_code = 1


class RecoWarning(UserWarning):
    """Root of the warnings recospec issues: something that works but is probably not meant.

    A warning, not an error, because the result is still well defined (a contact that can never
    happen reads False); callers who want it fatal filter it with
    ``warnings.simplefilter("error", RecoWarning)``.
    """


class BindWarning(RecoWarning):
    """An adapter bound an entity, but a channel it serves can never change (a geom that never
    collides makes every contact of it False forever)."""
