"""Where the files that ship with recospec are: the grammar and the spec library.

In a wheel they are the data packages ``recospec.grammar`` and ``recospec.specs``; in a
checkout, the repository's top-level ``grammar/`` and ``specs/`` (where authors look for them).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_REPO = Path(__file__).resolve().parents[2]


def grammar_path() -> Path:
    """The grammar shipped in the wheel (``recospec.grammar``), else the repository's copy."""
    try:
        shipped = resources.files("recospec.grammar").joinpath("reco.lark")
        if shipped.is_file():
            return Path(str(shipped))
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError):
        pass
    return _REPO / "grammar" / "reco.lark"


def shipped_specs_dir() -> Path:
    """The directory of specs that ship with recospec (wheel data, else the repo's specs/)."""
    try:
        # recospec.specs is a namespace package in the wheel: resources.files() gives a
        # MultiplexedPath whose str() is no path, so go through a file inside it
        stdlib = resources.files("recospec.specs").joinpath("stdlib.reco")
        if stdlib.is_file():
            return Path(str(stdlib)).parent
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError):
        pass
    return _REPO / "specs"


def is_shipped(path: str | Path) -> bool:
    """Whether ``path`` is one of the specs that ship with recospec (not a user's copy)."""
    try:
        return Path(path).resolve().parent == shipped_specs_dir().resolve()
    except OSError:
        return False
