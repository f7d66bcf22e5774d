"""Ctrl-C during training is never lost.

Python turns SIGINT into a ``KeyboardInterrupt`` at the next bytecode, wherever that is. When
it lands in a finalizer (``__del__``, a weakref callback, garbage collection), Python prints
"Exception ignored" and goes on, and training keeps running past the user's Ctrl-C. So the
handler also records the signal, and the checkpoint callback raises the interrupt again on
the next env step (recospec/train/callbacks.py).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_pending = False


def _handler(signum, frame):
    global _pending
    _pending = True
    raise KeyboardInterrupt


def check() -> None:
    """Raise the ``KeyboardInterrupt`` of a Ctrl-C that was swallowed since :func:`latched`."""
    if _pending:
        raise KeyboardInterrupt


@contextmanager
def latched() -> Iterator[None]:
    """SIGINT raises as usual and is also remembered until the block ends (main thread only;
    elsewhere Python's own handling stays). A SIGINT that is ignored stays ignored: a shell
    starts background jobs (``recospec train ... &``) that way, so that a Ctrl-C at the
    terminal does not reach them, and Python itself keeps such an ignore at startup."""
    global _pending
    previous = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or previous is signal.SIG_IGN:
        yield
        return
    _pending = False
    signal.signal(signal.SIGINT, _handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _pending = False
