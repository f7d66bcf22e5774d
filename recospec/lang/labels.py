"""Labels: which text may be one, and the one rule that decides when two name the same thing.

The checker uses it to find stage and failure aliases that collide and aliases no descriptor
could ever match; the descriptor reader refuses labels it would not match; the compiler matches
a VLM's labels to the task vocabulary with it (docs/decisions.md, "Labels"). Keeping it in one
place means the three can never disagree.

**What a label may hold.** Text a person reads the same way it is matched. Refused
(:func:`label_problem` says which character and why):

- control characters (Unicode category Cc: NUL, ESC, tab, newline, DEL, C1), format characters
  (Cf: zero-width space and joiners, bidi embeddings, overrides and isolates, soft hyphen, a
  byte-order mark inside the text), line and paragraph separators (Zl, Zp), private-use,
  surrogate and unassigned code points (Co, Cs, Cn): invisible, or shown differently by every
  terminal, so a label with one looks like another label;
- every space but U+0020 (NBSP, thin, ideographic spaces: Zs): a lookalike of a plain space;
- compatibility characters, those that NFKC normalization replaces when taken on their own
  (the Kelvin sign, the Ångström and Ohm signs, fullwidth letters, ligatures, superscripts,
  circled digits): ``"\\u212a"`` lower-cases to ``"k"``, so it matched ``k`` while looking like
  neither. NFKC is not applied instead, since folding them would make lookalikes match on
  purpose. A combining accent is no such character (NFKC keeps it), so ``"e\\u0301"`` is fine.

**How labels match** (:func:`normalize_label`): canonically equivalent spellings are one label
(NFC: ``"e\\u0301"`` is ``"é"``), then lower case, then every run of non-alphanumerics becomes
one ``_``, stripped at the ends. Nothing fuzzier.
"""

from __future__ import annotations

import functools
import re
import unicodedata

_SEPARATORS = re.compile(r"[\W_]+")
_ASCII_CONTROL = re.compile(r"[\x00-\x1f\x7f]")

#: Unicode general categories a label may not contain (see the module docstring)
REFUSED_CATEGORIES = {
    "Cc": "a control character",
    "Cf": "an invisible format character",
    "Zl": "a line separator",
    "Zp": "a paragraph separator",
    "Co": "a private-use character",
    "Cs": "a lone surrogate",
    "Cn": "an unassigned code point",
    "Zs": "a space other than U+0020",
}


def _name(ch: str) -> str:
    name = unicodedata.name(ch, "")
    return f"U+{ord(ch):04X}" + (f" {name}" if name else "")


def label_problem(label: str) -> str | None:
    """Why ``label`` cannot be a label (naming the first offending character), or None.

    >>> label_problem("soda can") is None
    True
    >>> label_problem("soda\\u00a0can")
    'U+00A0 NO-BREAK SPACE, a space other than U+0020'
    >>> label_problem("\\u212a")
    "U+212A KELVIN SIGN, a compatibility character (NFKC makes it 'K')"
    """
    if label.isascii():  # the common case: only the C0 controls and DEL can be wrong
        bad = _ASCII_CONTROL.search(label)
        return None if bad is None else f"{_name(bad.group())}, a control character"
    return _unicode_problem(label)


@functools.lru_cache(maxsize=8192)  # labels repeat across descriptors; the result is a str
def _unicode_problem(label: str) -> str | None:
    for ch in label:
        category = unicodedata.category(ch)
        if category in REFUSED_CATEGORIES and ch != " ":
            return f"{_name(ch)}, {REFUSED_CATEGORIES[category]}"
        if ord(ch) >= 0xA0:
            folded = unicodedata.normalize("NFKC", ch)
            if folded != ch:
                return f"{_name(ch)}, a compatibility character (NFKC makes it {folded!r})"
    return None


@functools.lru_cache(maxsize=8192)  # labels repeat across descriptors; the result is a str
def normalize_label(s: str) -> str:
    """NFC, lower case; every run of non-alphanumerics becomes one ``_``; strip the ends.

    >>> normalize_label("  Re-Grasp!! ")
    're_grasp'
    >>> normalize_label("broccoli_1")
    'broccoli_1'
    >>> normalize_label("Cafe\\u0301") == normalize_label("Café")
    True
    """
    if not s.isascii():
        s = unicodedata.normalize("NFC", s)
    return _SEPARATORS.sub("_", s.lower()).strip("_")
