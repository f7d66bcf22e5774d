"""One writer per library entry: an advisory ``flock`` on ``<entry>/.lock``.

Two processes training the same entry (``--seed 0 0``, or ``--resume`` started while the first
run is still alive) would write the same checkpoint folders and overwrite each other's
``model.zip``; two evaluations recording into one ``meta.json`` would drop one's results. The
trainer holds the entry's lock for its whole run and refuses to start when another process holds
it; ``record_evaluation`` waits for it. The lock is released by the kernel when its holder dies,
so a SIGKILLed run never leaves a stale lock behind. On systems without ``fcntl`` (Windows) the
lock is a no-op.
"""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Iterator
from pathlib import Path

from recospec.errors import RecoError

LOCK = ".lock"

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]


class EntryBusy(RecoError):
    """Another process is training (or recording into) this library entry."""


@contextlib.contextmanager
def hold(folder: Path, what: str, *, wait: bool = False) -> Iterator[None]:
    """Hold the lock of the entry folder ``folder`` (created) for the ``with`` block."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK
    # never through a planted symlink, never a FIFO: the pid is written into a file of ours
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as exc:
        raise EntryBusy(f"expected to lock {what} with {path}, found {exc.strerror}") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise EntryBusy(f"expected {path} to be a lock file, found another kind of file")
    with os.fdopen(fd, "a+", encoding="utf-8") as fh:
        if fcntl is not None:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            except BlockingIOError:
                held = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
                holder = held if held.isdigit() else "unknown"  # the pid we write, or nothing
                raise EntryBusy(f"expected no other process using {what}, found pid {holder} "
                                f"holding {path}: wait for it to finish") from None
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        try:
            yield
        finally:
            if fcntl is not None:
                fcntl.flock(fh, fcntl.LOCK_UN)


def busy(folder: Path) -> bool:
    """Whether a live process holds the entry's lock (a training run in progress)."""
    path = folder / LOCK
    if fcntl is None:
        return False
    try:  # read-only is enough for flock: a library the user may only read is listed too
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    except OSError:
        return False
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        except OSError:
            return False
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    finally:
        os.close(fd)
