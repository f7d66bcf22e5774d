"""The two seats in the loop that a user fills with their own model: the base policy and the detector.

:class:`BasePolicy` is the frozen policy's interface, what the residual trainer and the
dispatcher call. In the paper it is a fine-tuned VLA (pi_0.5 or OpenVLA); here it is anything
that implements the protocol: the scripted Fetch controllers in ``recospec.fetch`` stand in for
it, and a real VLA can be wrapped the same way. ``act`` returns the action *and* the latent
feature vector h_t, because the residual actor sees only the latent (paper section 3.3).

:class:`Detector` is the VLM's seat. A detector looks at what the robot saw (and, for the
simulator stand-in, the simulator state) and answers with a recovery descriptor exactly as a VLM
would: plain JSON data that goes through the same compiler as any other. ``None`` means "no
failure seen" (or the model could not be reached): the base policy keeps acting. The dispatcher
and ``recospec evaluate`` take any :class:`Detector`, the simulator-state one and the VLM client
alike.

Neither protocol imports numpy, torch or a simulator: ``recospec.ports`` is safe to import from
every layer.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np


@runtime_checkable
class BasePolicy(Protocol):
    """A frozen policy: deterministic given its reset seed and the observations it sees."""

    #: length of the latent feature vector ``act`` returns
    latent_dim: int

    def reset(self, *, seed: int | None = None, info: dict[str, Any] | None = None) -> None:
        """Start an episode. ``info`` is the env's reset info (a scripted stand-in may plan
        from it; a VLA ignores it)."""

    def act(self, observation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The base action a_b for this observation and the latent h_t it computed it from."""


@dataclass(frozen=True)
class DetectorInput:
    """What a detector may look at."""

    task: str
    instruction: str
    frames: Sequence[Any] = ()  # recent RGB frames (H, W, 3) uint8, oldest first
    state: Mapping[str, Any] | None = None  # docs/state.md state; only simulator detectors
    info: Mapping[str, Any] = field(default_factory=dict)  # env info; only simulator detectors


@runtime_checkable
class Detector(Protocol):
    def detect(self, observation: DetectorInput) -> dict[str, Any] | None:
        """A descriptor (a JSON-ready dict) or None when no recoverable failure is seen."""


def resolve_factory(target: str) -> Callable:
    """``"package.module:callable"`` -> the callable: how a user names their own base policy or
    detector factory on the command line (it crosses process boundaries as a string)."""
    import importlib

    from recospec.errors import UsageError

    module, _, attr = target.partition(":")
    if not module or not attr:
        raise UsageError(f"expected 'module:callable', found {target!r}")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise UsageError(f"expected an importable callable {target!r}, found {exc}") from None
