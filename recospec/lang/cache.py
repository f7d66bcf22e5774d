"""An on-disk cache of lowered modules and check results, so a cold ``recospec check`` is fast.

Parsing (and importing Lark) dominates the start-up of ``recospec check``; the specs rarely
change. Entries are keyed by the exact source text, the file name and a stamp of recospec's own
front-end code, so any edit to a spec or to recospec invalidates them; a corrupt or stale entry
is ignored and rebuilt. Nothing in the cache ever comes from a descriptor.

The directory is ``$RECOSPEC_CACHE_DIR``, else ``$XDG_CACHE_HOME/recospec``, else
``~/.cache/recospec``; ``RECOSPEC_NO_CACHE=1`` turns the cache off. Because entries are pickles,
the cache is used only when the directory belongs to the current user and is writable by no one
else (it is created with mode 0700).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import stat
import tempfile
from pathlib import Path
from typing import Any

from recospec.lang.shipped import grammar_path

_PACKAGE = Path(__file__).resolve().parent
# the modules whose code decides what a spec lowers and checks to
_FRONT_END = ("ir.py", "lower.py", "parser.py", "diagnostics.py", "typesys.py", "labels.py",
              "shipped.py", "loader.py", "cache.py")


def cache_dir() -> Path | None:
    if os.environ.get("RECOSPEC_NO_CACHE"):
        return None
    base = os.environ.get("RECOSPEC_CACHE_DIR")
    if base:
        return Path(base)
    xdg = os.environ.get("XDG_CACHE_HOME")
    root = Path(xdg) if xdg else Path.home() / ".cache"
    return root / "recospec"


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
    try:
        st = directory.stat()
    except OSError:
        return False
    if not stat.S_ISDIR(st.st_mode):
        return False
    owner_ok = not hasattr(os, "getuid") or st.st_uid == os.getuid()
    return owner_ok and not (st.st_mode & (stat.S_IWGRP | stat.S_IWOTH))


def get(cache_key: str) -> Any | None:
    directory = cache_dir()
    if directory is None or not trusted(directory):
        return None
    path = directory / f"{cache_key}.pickle"
    try:
        with path.open("rb") as fh:
            return pickle.load(fh)
    except (OSError, pickle.PickleError, EOFError, AttributeError, ImportError, TypeError,
            ValueError, RecursionError):
        return None


def put(cache_key: str, value: Any) -> None:
    directory = cache_dir()
    if directory is None:
        return
    try:
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        if not trusted(directory):
            return
        data = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
    except (OSError, pickle.PickleError, TypeError, AttributeError, RecursionError):
        return  # e.g. a pathologically deep expression: simply not cached
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, directory / f"{cache_key}.pickle")
    except OSError:
        return
