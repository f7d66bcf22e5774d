"""The errors of the openpi-protocol client: every way a policy server can fail, as one of ours.

All are :class:`~recospec.errors.RecoError` subclasses, so the CLI prints one line and exits 2,
and a caller never sees a raw ``websockets``, ``msgpack`` or ``socket`` exception. Text that came
from the server (an error frame, a redirect's location) is escaped and cut short before it is
put in a message: it may hold terminal escapes.
"""

from __future__ import annotations

from recospec.errors import RecoError, UsageError

EXCERPT_CHARS = 300


class VLAError(RecoError):
    """A policy server that gave no usable answer."""


class VLAConnectionError(VLAError):
    """The server could not be reached, refused the handshake, redirected, or hung up."""


class VLATimeoutError(VLAError):
    """The server took longer than its deadline to connect, to send metadata or to answer."""


class VLAProtocolError(VLAError):
    """A message that is not what the protocol says: not msgpack, wrong types, non-finite
    numbers, wrong shapes, or larger than the size cap."""


class VLAServerError(VLAError):
    """The server answered with an error (openpi's servers send a text frame, a traceback)."""


class VLAConfigError(UsageError):
    """A server file or ``--base`` value that is wrong, e.g. a joint-space action codec."""


def excerpt(text: object, limit: int = EXCERPT_CHARS) -> str:
    """``text`` safe to print: control and non-ASCII characters escaped, at most ``limit``."""
    if isinstance(text, (bytes, bytearray)):
        text = bytes(text[: limit * 4]).decode("utf-8", "replace")
    s = str(text)
    cut = len(s) > limit
    s = s[:limit].encode("ascii", "backslashreplace").decode("ascii")
    s = "".join(c if c.isprintable() else f"\\x{ord(c):02x}" for c in s)
    return s + ("..." if cut else "")
