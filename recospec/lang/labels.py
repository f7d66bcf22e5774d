"""Label normalization: the one rule that decides when two labels name the same thing.

The checker uses it to find stage and failure aliases that collide; the compiler uses it to
match a VLM's labels to the task vocabulary (docs/decisions.md, "Label normalization"). Keeping
it in one place means the two can never disagree.
"""

from __future__ import annotations

import functools
import re

_SEPARATORS = re.compile(r"[\W_]+")


@functools.lru_cache(maxsize=8192)  # labels repeat across descriptors; the result is a str
def normalize_label(s: str) -> str:
    """Lower-case ``s``; every run of non-alphanumerics becomes one ``_``; strip the ends.

    >>> normalize_label("  Re-Grasp!! ")
    're_grasp'
    >>> normalize_label("broccoli_1")
    'broccoli_1'
    """
    return _SEPARATORS.sub("_", s.lower()).strip("_")
