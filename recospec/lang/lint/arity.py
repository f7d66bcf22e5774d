"""Rule: calls and binds pass exactly as many arguments as the signature takes.

Calls are counted by the type walk (builtins: ``min``/``max`` take two or more, the rest a
fixed number); binds are counted here against the component's parameters.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.infer import expression_diagnostics
from recospec.lang.lint.report import error
from recospec.lang.lint.sites import all_binds, all_tasks

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"wrong-arity": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out = [d for d in expression_diagnostics(spec) if d.code == "wrong-arity"]
    for task in all_tasks(spec):
        for _, bind in all_binds(task):
            fn = spec.functions.get(bind.component.name)
            if fn is None or len(fn.params) == len(bind.args):
                continue
            n = len(fn.params)
            params = ", ".join(p.name for p in fn.params)
            out.append(
                error(
                    "wrong-arity",
                    f"expected {n} argument{'s' if n != 1 else ''} for {fn.category} "
                    f"{fn.name}({params}), found {len(bind.args)}",
                    bind,
                    f"bind one role or entity per parameter: {fn.name}({params})",
                )
            )
    return out
