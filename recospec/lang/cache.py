"""An on-disk cache of lowered modules, check results and the built parser, stored as data.

Parsing (and importing Lark) dominates the start-up of ``recospec check``; the specs rarely
change. Entries are keyed by the exact source text, the file name and a stamp of recospec's own
front-end code, so any edit to a spec or to recospec invalidates them. Nothing in the cache ever
comes from a descriptor. docs/security.md says why each rule below exists.

- **Data, never code.** An entry is JSON: the pydantic IR and diagnostics, or Lark's parse
  tables as plain lists and dicts. Nothing is unpickled; reading an entry can only give a
  spec's IR, which is then validated by the same pydantic models that lowering builds.
- **Re-verified.** Every entry records its own key and kind; one copied or renamed onto
  another's name does not match and is ignored.
- **The user's own, private.** The directory is opened once (``O_NOFOLLOW | O_DIRECTORY``) and
  checked on that descriptor: owned by the user and writable by no one else (it is created
  0700). Entries are opened relative to it with ``O_NOFOLLOW`` and checked on their descriptor
  too (owned by the user, not group- or world-writable; they are written 0600). A check and a
  later open of the same path cannot be raced.
- **Bounded.** An entry is at most :data:`MAX_ENTRY_BYTES`; past ``$RECOSPEC_CACHE_MAX_BYTES``
  (default 64 MiB) in all, the least recently used entries are removed.
- **Rebuilt.** Anything unreadable (corrupt, truncated, of an older format, refused) is a
  miss; the fresh result is written over it.

The directory is ``$RECOSPEC_CACHE_DIR``, else ``$XDG_CACHE_HOME/recospec``, else
``~/.cache/recospec``; ``RECOSPEC_NO_CACHE=1`` turns the cache off.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from pathlib import Path
from typing import Any

from recospec import safeio
from recospec.lang.shipped import grammar_path

_PACKAGE = Path(__file__).resolve().parent
# the modules whose code decides what a spec lowers and checks to
_FRONT_END = ("ir.py", "lower.py", "lower_expr.py", "lower_start.py", "parser.py", "diagnostics.py", "typesys.py",
              "labels.py", "shipped.py", "loader.py", "cache.py", "nesting.py")

MAX_ENTRY_BYTES = 16 * 1024 * 1024
DEFAULT_MAX_BYTES = 64 * 1024 * 1024
SUFFIX = ".json"
_DIR_FLAGS = (os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_NOFOLLOW", 0)
              | getattr(os, "O_CLOEXEC", 0))


def cache_dir() -> Path | None:
    if os.environ.get("RECOSPEC_NO_CACHE"):
        return None
    base = os.environ.get("RECOSPEC_CACHE_DIR")
    if base:
        return Path(base)
    xdg = os.environ.get("XDG_CACHE_HOME")
    root = Path(xdg) if xdg else Path.home() / ".cache"
    return root / "recospec"


def max_bytes() -> int:
    try:
        return max(0, int(os.environ.get("RECOSPEC_CACHE_MAX_BYTES", DEFAULT_MAX_BYTES)))
    except ValueError:
        return DEFAULT_MAX_BYTES


def _stamp() -> str:
    global _STAMP
    if _STAMP is None:
        parts = []
        files = [_PACKAGE / f for f in _FRONT_END]
        files += sorted((_PACKAGE / "lint").glob("*.py"))
        files.append(grammar_path())
        for f in files:
            try:
                st = f.stat()
                parts.append(f"{f.name}:{st.st_size}:{st.st_mtime_ns}")
            except OSError:
                parts.append(f"{f.name}:missing")
        from recospec import __version__

        parts.append(__version__)
        _STAMP = hashlib.sha256("|".join(parts).encode()).hexdigest()[:16]
    return _STAMP


_STAMP: str | None = None


def key(kind: str, *texts: str) -> str:
    h = hashlib.sha256(f"{kind}|{_stamp()}".encode())
    for t in texts:
        h.update(b"\x00")
        h.update(t.encode("utf-8", errors="surrogatepass"))
    return h.hexdigest()


def trusted(directory: Path) -> bool:
    """Whether ``directory`` is a real directory (not a symlink) of the user's, writable by no
    one else. Used for reporting; reads and writes check the open descriptor instead."""
    fd = _open_dir(directory, create=False)
    if fd is None:
        return False
    os.close(fd)
    return True


def _open_dir(directory: Path | None, *, create: bool) -> int | None:
    """The cache directory, opened without following a symlink and checked on the descriptor."""
    if directory is None:
        return None
    try:
        if create:
            directory.parent.mkdir(parents=True, exist_ok=True)
            try:
                directory.mkdir(mode=0o700)
            except FileExistsError:
                pass
        fd = os.open(directory, _DIR_FLAGS)
    except OSError:
        return None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode) and safeio.untrusted_reason(st) is None:
            return fd
    except OSError:
        pass
    os.close(fd)
    return None


# ---- what an entry holds ------------------------------------------------------------------------


def _adapters() -> dict[str, Any]:
    global _ADAPTERS
    if _ADAPTERS is None:
        from pydantic import TypeAdapter

        from recospec.lang import ir
        from recospec.lang.diagnostics import Diagnostic

        _ADAPTERS = {"module": TypeAdapter(tuple[ir.Module, list[Diagnostic]]),
                     "checks": TypeAdapter(list[Diagnostic])}
    return _ADAPTERS


_ADAPTERS: dict[str, Any] | None = None


_TYPED = ("module", "checks")  # kinds validated by pydantic; any other kind is plain data


def _encode(value: Any, cache_key: str, kind: str) -> bytes:
    adapter = _adapters()[kind] if kind in _TYPED else None
    body = adapter.dump_json(value) if adapter is not None else json.dumps(
        encode_plain(value), separators=(",", ":")).encode()
    head = json.dumps({"key": cache_key, "kind": kind})[:-1].encode()
    return head + b', "value": ' + body + b"}"


def _decode(data: bytes, cache_key: str, kind: str) -> Any:
    doc = json.loads(data)
    if not isinstance(doc, dict) or doc.get("kind") != kind or doc.get("key") != cache_key:
        raise ValueError("an entry of another key or kind")
    adapter = _adapters()[kind] if kind in _TYPED else None
    return adapter.validate_python(doc["value"]) if adapter is not None else decode_plain(doc["value"])


def encode_plain(x: Any) -> Any:
    """Plain Python data (dicts with str or int keys, lists, tuples, scalars) as JSON data that
    :func:`decode_plain` turns back into exactly the same value: tuples and dicts whose keys
    are not all strings are tagged; so is any dict that has a key starting with ``#``."""
    if isinstance(x, tuple):
        return {"#t": [encode_plain(v) for v in x]}
    if isinstance(x, list):
        return [encode_plain(v) for v in x]
    if isinstance(x, dict):
        if all(isinstance(k, str) and not k.startswith("#") for k in x):
            return {k: encode_plain(v) for k, v in x.items()}
        return {"#d": [[encode_plain(k), encode_plain(v)] for k, v in x.items()]}
    if x is None or isinstance(x, (str, bool, int, float)):
        return x
    raise TypeError(f"expected plain data, found {type(x).__name__}")


def decode_plain(x: Any) -> Any:
    if isinstance(x, list):
        return [decode_plain(v) for v in x]
    if isinstance(x, dict):
        if len(x) == 1 and "#t" in x:
            return tuple(decode_plain(v) for v in x["#t"])
        if len(x) == 1 and "#d" in x:
            return {decode_plain(k): decode_plain(v) for k, v in x["#d"]}
        return {k: decode_plain(v) for k, v in x.items()}
    return x


# ---- get and put --------------------------------------------------------------------------------


def get(cache_key: str, kind: str) -> Any | None:
    """The value cached under ``cache_key`` (of ``kind``), or None: a miss, or an entry that is
    unreadable, refused or not what it claims (each is rebuilt by the next :func:`put`)."""
    fd = _open_dir(cache_dir(), create=False)
    if fd is None:
        return None
    name = cache_key + SUFFIX
    try:
        data = safeio.read_bytes(name, limit=MAX_ENTRY_BYTES, what="cache entry", private=True,
                                 dir_fd=fd)
        value = _decode(data, cache_key, kind)
        try:
            os.utime(name, dir_fd=fd, follow_symlinks=False)  # recently used: pruned last
        except (OSError, NotImplementedError):
            pass
        return value
    except Exception:  # noqa: BLE001 - a cache entry that fails in any way is a miss, rebuilt
        return None
    finally:
        os.close(fd)


def put(cache_key: str, kind: str, value: Any) -> None:
    """Store ``value``; never raises (a value that cannot be stored is simply not cached)."""
    fd = _open_dir(cache_dir(), create=True)
    if fd is None:
        return
    try:
        data = _encode(value, cache_key, kind)
        if len(data) > MAX_ENTRY_BYTES:
            return
        name = cache_key + SUFFIX
        try:
            os.unlink(name, dir_fd=fd)  # a refused entry (a symlink, another's file) goes first
        except FileNotFoundError:
            pass
        safeio.write_atomic(name, data, mode=0o600, dir_fd=fd)
        _prune(fd, max_bytes())
    except Exception:  # noqa: BLE001 - e.g. a pathologically deep expression: not cached
        return
    finally:
        os.close(fd)


def _prune(fd: int, limit: int) -> None:
    """Remove the least recently used entries until the cache holds at most ``limit`` bytes;
    pickles of older recospec versions (never read) go first."""
    entries, total = [], 0
    with os.scandir(fd) as it:
        for item in it:
            try:
                st = item.stat(follow_symlinks=False)
            except OSError:
                continue
            if item.name.endswith((".pickle", ".cache")) and stat.S_ISREG(st.st_mode):
                os.unlink(item.name, dir_fd=fd)
                continue
            if item.name.endswith(SUFFIX) and stat.S_ISREG(st.st_mode):
                entries.append((st.st_mtime_ns, item.name, st.st_size))
                total += st.st_size
    if total <= limit:
        return
    for _, name, size in sorted(entries):
        if total <= limit * 0.8:
            break
        try:
            os.unlink(name, dir_fd=fd)
            total -= size
        except OSError:
            continue
