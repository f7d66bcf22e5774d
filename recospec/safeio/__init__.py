"""Reading files we may not trust, writing files nobody can race, showing text we did not write.

Every file recospec reads (specs, ``-I`` directories' specs, descriptors, traces, trigger states,
``meta.json``, checkpoints, server files, cache entries) goes through :func:`read_bytes`:

- it is opened with ``O_NONBLOCK`` (a FIFO opens at once instead of waiting for a writer) and
  then ``fstat``-ed *on the open descriptor*, so what is checked is what is read: anything but a
  regular file (a FIFO, a device such as ``/dev/zero``, a directory, a socket) is refused;
- at most ``limit`` bytes are read; a larger file is refused (files in ``/proc`` report size 0,
  so the limit holds on what is read, not only on ``st_size``);
- ``private=True`` (cache entries, policy-library files) also refuses a symlink as the last
  component (``O_NOFOLLOW``) and a file that another user owns or that group or others may write.

:func:`loads_json` is the one strict JSON reader for files that are not descriptors: bounded
nesting (checked before parsing, so a 100k-deep array is our error, not a RecursionError), no
NaN or Infinity, no number that overflows a float (``1e400``, ``10**400``), no key given twice.

:func:`write_atomic` writes a file as a fresh temporary created exclusively (``O_EXCL``, a
random name, never through a symlink), fsynced, renamed over the target, and the folder fsynced.

:func:`printable` makes a string safe for a terminal: control characters (ESC, CR, BEL, ...), C1
controls, the bidirectional overrides and lone surrogates become visible ``\\x1b`` / ``\\u202e``
escapes.
docs/security.md says what is trusted and how each rule is enforced.
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
import secrets
import stat
import sys
from pathlib import Path
from typing import Any

from recospec.errors import RecoError

MAX_JSON_DEPTH = 64
_MAX_NUMBER_CHARS = 400  # longer numerals are refused unread (a float has at most ~310 digits)


class FileReadError(RecoError):
    """A file that cannot or may not be read: missing, not a regular file, too large, untrusted."""

    def __init__(self, message: str, path: str | os.PathLike | None = None, reason: str = "io"):
        self.path = None if path is None else str(path)
        #: "io" (missing, unreadable), "special" (not a regular file), "too_large",
        #: "untrusted" (UntrustedFileError), "encoding"
        self.reason = reason
        super().__init__(message)


class UntrustedFileError(FileReadError):
    """A file (or its folder) that another user owns or may write, where only ours is trusted."""


class JSONInputError(RecoError):
    """Text that is not the strict JSON recospec reads (a message naming what and where)."""


# ---- reading ------------------------------------------------------------------------------------


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISLNK, "a symbolic link")):
        if test(mode):
            return name
    return "not a regular file"


def _why(exc: OSError) -> str:
    return (exc.strerror or type(exc).__name__).lower()


def untrusted_reason(st: os.stat_result) -> str | None:
    """Why a file or folder with this status is not the user's own, or None when it is."""
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return f"owned by user id {st.st_uid}, not by you ({os.getuid()})"
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"writable by {'others' if st.st_mode & stat.S_IWOTH else 'its group'} (mode {stat.S_IMODE(st.st_mode):o})"
    return None


def open_regular(path: str | os.PathLike, *, what: str = "file", private: bool = False,
                 dir_fd: int | None = None) -> int:
    """An open descriptor on a regular file (checked with fstat after opening); see module doc."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    if private:
        flags |= getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(path, flags, dir_fd=dir_fd)
    except OSError as exc:
        if private and exc.errno == errno.ELOOP:
            raise UntrustedFileError(f"expected {what} to be a regular file of yours, found a "
                                     f"symbolic link: {path}", path, "untrusted") from None
        raise FileReadError(f"expected a readable {what}, found {_why(exc)}: {path}", path) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise FileReadError(f"expected {what} to be a regular file, found {_kind(st.st_mode)}: "
                                f"{path}", path, "special")
        if private:
            reason = untrusted_reason(st)
            if reason:
                raise UntrustedFileError(f"refusing {what} {path}: it is {reason}", path,
                                         "untrusted")
        return fd
    except BaseException:
        os.close(fd)
        raise


def read_fd(fd: int, limit: int) -> bytes:
    """At most ``limit + 1`` bytes from ``fd`` (so a caller can tell "more than limit")."""
    chunks, size = [], 0
    while size <= limit:
        chunk = os.read(fd, min(1 << 20, limit + 1 - size))
        if not chunk:
            break
        chunks.append(chunk)
        size += len(chunk)
    return b"".join(chunks)


def read_bytes(path: str | os.PathLike, *, limit: int, what: str = "file",
               private: bool = False, dir_fd: int | None = None) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, or :class:`FileReadError`."""
    fd = open_regular(path, what=what, private=private, dir_fd=dir_fd)
    try:
        size = os.fstat(fd).st_size
        if size > limit:
            raise FileReadError(f"expected {what} of at most {limit} bytes, found {size}: {path}",
                                path, "too_large")
        try:
            data = read_fd(fd, limit)
        except OSError as exc:
            raise FileReadError(f"expected a readable {what}, found {_why(exc)}: {path}",
                                path) from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise FileReadError(f"expected {what} of at most {limit} bytes, found more: {path}", path,
                            "too_large")
    return data


def read_text(path: str | os.PathLike, *, limit: int, what: str = "file",
              private: bool = False) -> str:
    """:func:`read_bytes` decoded as UTF-8 (a leading byte-order mark is dropped)."""
    return decode_utf8(read_bytes(path, limit=limit, what=what, private=private), f"{what} {path}")


def decode_utf8(data: bytes, where: str) -> str:
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise FileReadError(f"expected UTF-8 text in {where}, found byte 0x{data[exc.start]:02x} "
                            f"on line {line}", None, "encoding") from None


def read_stdin(limit: int, what: str = "input") -> bytes:
    data = sys.stdin.buffer.read(limit + 1)
    if len(data) > limit:
        raise FileReadError(f"expected {what} of at most {limit} bytes on standard input, found "
                            "more", None, "too_large")
    return data


def check_folder(path: str | os.PathLike, what: str = "folder") -> None:
    """Refuse a folder (not following a final symlink) that is not the user's own, or is
    writable by group or others: :class:`UntrustedFileError`."""
    try:
        st = os.lstat(path)
    except OSError as exc:
        raise FileReadError(f"expected a readable {what}, found {_why(exc)}: {path}", path) from None
    if stat.S_ISLNK(st.st_mode):
        st = os.stat(path)  # a link the user made to their own folder is fine; check the target
    if not stat.S_ISDIR(st.st_mode):
        raise FileReadError(f"expected {what} to be a directory, found {_kind(st.st_mode)}: {path}",
                            path)
    reason = untrusted_reason(st)
    if reason:
        raise UntrustedFileError(f"refusing {what} {path}: it is {reason}", path, "untrusted")


# ---- writing ------------------------------------------------------------------------------------


def umask() -> int:
    """The process umask (read once, restored at once)."""
    global _UMASK
    if _UMASK is None:
        old = os.umask(0o077)
        os.umask(old)
        _UMASK = old
    return _UMASK


_UMASK: int | None = None


def write_atomic(path: str | os.PathLike, data: bytes | str, *, mode: int = 0o666,
                 dir_fd: int | None = None) -> None:
    """Replace ``path`` with ``data`` atomically: an exclusive temporary (random name, O_EXCL,
    no symlink followed), fsynced, renamed over ``path``; the folder is fsynced after."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    path = Path(path)
    own_dir = dir_fd is None
    dfd = os.open(path.parent, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0)) if own_dir else dir_fd
    name = path.name
    tmp = f".{name}.{secrets.token_hex(8)}.tmp"
    flags = (os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
             | getattr(os, "O_CLOEXEC", 0))
    try:
        fd = os.open(tmp, flags, 0o600, dir_fd=dfd)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fchmod(fd, mode & ~umask())
            os.fsync(fd)
        finally:
            os.close(fd)
        try:
            os.replace(tmp, name, src_dir_fd=dfd, dst_dir_fd=dfd)
        except BaseException:
            os.unlink(tmp, dir_fd=dfd)
            raise
        try:
            os.fsync(dfd)
        except OSError:  # some filesystems cannot fsync a directory; the rename still happened
            pass
    finally:
        if own_dir:
            os.close(dfd)


def dumps_json(data: Any, **kwargs: Any) -> str:
    """JSON text that :func:`loads_json` reads back: NaN and infinity are refused, not written."""
    try:
        return json.dumps(data, allow_nan=False, **kwargs)
    except ValueError as exc:
        raise JSONInputError(f"expected finite numbers to write as JSON, found {exc}") from None


# ---- strict JSON --------------------------------------------------------------------------------

# a string token (possibly unterminated) or a bracket; possessive, so linear on any input
_TOKENS = re.compile(r'"(?:[^"\\]++|\\.)*+"?|[\[\]{}]', re.DOTALL)


def json_depth(text: str | bytes, limit: int) -> int:
    """Deepest bracket nesting outside strings, stopping early once past ``limit``."""
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    if text.count("[") + text.count("{") <= limit:
        return 0
    depth = deepest = 0
    for match in _TOKENS.finditer(text):
        token = match.group()
        if token in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > limit:
                    break
        elif token in "]}":
            depth = max(0, depth - 1)
    return deepest


class _Refused(ValueError):
    pass


def _constant(name: str):
    raise _Refused(f"{name}, a non-finite number")


def _float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _Refused(f"{text[:40]}, which overflows a float (a non-finite number)")
    return value


def _int(text: str) -> int:
    if len(text) > _MAX_NUMBER_CHARS:
        raise _Refused(f"an integer of {len(text)} digits, which overflows a float")
    value = int(text)
    if abs(value) > sys.float_info.max:
        raise _Refused(f"an integer of {len(text)} digits, which overflows a float")
    return value


def _pairs(pairs):
    out = {}
    for key, value in pairs:
        if key in out:
            raise _Refused(f"the key {json.dumps(key)[:60]} given twice")
        out[key] = value
    return out


def loads_json(text: str | bytes, *, what: str, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """Strict JSON (see the module docstring), or :class:`JSONInputError` naming ``what``."""
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise JSONInputError(f"expected UTF-8 JSON in {what}, found byte "
                                 f"0x{text[exc.start]:02x} at offset {exc.start}") from None
    text = text.removeprefix("\ufeff")
    if json_depth(text, max_depth) > max_depth:
        raise JSONInputError(f"expected JSON nested at most {max_depth} deep in {what}, found "
                             "deeper nesting")
    try:
        return json.loads(text, parse_constant=_constant, parse_float=_float, parse_int=_int,
                          object_pairs_hook=_pairs)
    except _Refused as exc:
        raise JSONInputError(f"expected finite numbers and unique keys in {what}, found {exc}") from None
    except json.JSONDecodeError as exc:
        raise JSONInputError(f"expected JSON in {what}, found {exc.msg} at line {exc.lineno} "
                             f"column {exc.colno}") from None
    except (RecursionError, ValueError) as exc:  # defensive: the depth scan comes first
        raise JSONInputError(f"expected JSON in {what}, found {type(exc).__name__}") from None


def read_json(path: str | os.PathLike, *, limit: int, what: str, private: bool = False,
              max_depth: int = MAX_JSON_DEPTH) -> Any:
    """:func:`read_bytes` then :func:`loads_json`."""
    data = read_bytes(path, limit=limit, what=what, private=private)
    return loads_json(data, what=f"{what} {path}", max_depth=max_depth)


# ---- showing ------------------------------------------------------------------------------------

# C0 controls but tab and newline, DEL, C1 controls, the invisible format characters that
# reorder or hide text (bidi embeddings/overrides/isolates, zero-width marks, BOM), and lone
# surrogates (a "\ud800" escape in JSON, an undecodable byte in a file name): no terminal
# shows them and UTF-8 cannot even encode them, so printing one raised UnicodeEncodeError
_UNPRINTABLE = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u061c\u200b-\u200f\u2028-\u202e"
                          "\u2060-\u2069\ud800-\udfff\ufeff\ufff9-\ufffb]")


def _escape(match: re.Match) -> str:
    code = ord(match.group())
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def printable(text: Any) -> str:
    """``text`` with every terminal control and invisible format character shown as an escape.

    Tabs and newlines are kept (multi-line diagnostics stay multi-line); rich markup is not
    touched here (``recospec.cli`` escapes that where it prints with rich).
    """
    text = text if isinstance(text, str) else str(text)
    return _UNPRINTABLE.sub(_escape, text)
