"""Rule: every alias is a label a descriptor could match (docs/decisions.md, "Labels").

An alias with a zero-width space, a bidi control, a no-break space or a compatibility
character such as the Kelvin sign looks like another alias on screen, and the descriptor reader
refuses a label with such a character (:func:`recospec.lang.labels.label_problem`), so no VLM
reply could ever match it: a mistake in the spec, reported where it is written. Blank aliases
are refused the same way (they normalize to nothing).
"""

from __future__ import annotations

import json

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.labels import label_problem, normalize_label
from recospec.lang.lint.report import error
from recospec.lang.lint.sites import all_tasks

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"bad-label": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out = []
    for task in all_tasks(spec):
        owners = [*(("entity", e) for e in task.entities), *(("class", c) for c in task.classes),
                  *(("stage", s) for s in task.stages), *(("failure", f) for f in task.failures)]
        for what, node in owners:
            for alias in node.aliases:
                problem = label_problem(alias)
                if problem is None and normalize_label(alias):
                    continue
                found = json.dumps(alias[:80])
                found += f", with {problem}" if problem else ", which has no letter or digit"
                out.append(error(
                    "bad-label",
                    f"expected aliases of {what} '{node.name}' that a descriptor can match, "
                    f"found {found}",
                    node,
                    "write the alias in plain visible characters, spaces as U+0020; a label "
                    "must have a letter or digit",
                ))
    return out
