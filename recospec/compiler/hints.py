"""The hints of the compiler's rejections: what to write instead, as a VLM could act on it.

Kept apart from the algorithm (recospec/compiler/algorithm.py) because they are text, not
decisions: a did-you-mean over the task's entity labels, remembered per vocabulary and label
(searched only for the reasons a rejection lists: docs/rejections.md), and what a role that
stayed empty needs.
"""

from __future__ import annotations

from recospec.compiler.roles import RoleResult
from recospec.compiler.vocabulary import Vocabulary
from recospec.lang import ir
from recospec.lang.labels import normalize_label
from recospec.lang.memo import by_first_identity


@by_first_identity(maxsize=4096)
def closest_entities(vocab: Vocabulary, label: str) -> str:
    """The did-you-mean hint for an unresolved label (remembered per vocabulary and label;
    computed only for listed reasons, so at most MAX_REASONS_PER_CODE per descriptor)."""
    import difflib

    close = difflib.get_close_matches(normalize_label(label), list(vocab.entities), n=3, cutoff=0.6)
    if close:
        return "did you mean " + " or ".join(repr(c) for c in close) + "? (aliases are matched exactly)"
    return "use an entity name or alias declared in the task"


def role_hint(failure: ir.FailureDecl, role_name: str, result: RoleResult | None = None) -> str:
    role = failure.role(role_name)
    if role is None:
        return "the failure's binding names a role it does not declare"
    kinds = " | ".join(k.name for k in role.kinds)
    src = f" ({role.source.name})" if role.source else ""
    cause = result.cause if result is not None else None
    if cause == "filtered":
        from recospec.lang.fmt.expr import expr as fmt

        return f"add the entity that satisfies `{fmt(role.where)}` to the descriptor's entities"
    if cause == "taken":
        return f"add another entity of kind {kinds}{src}: the ones given fill other roles"
    return f"add an entity of kind {kinds}{src} to the descriptor's entities"
