"""The type walk's calls: builtins and user functions, their arity, argument kinds and the
placement of ``at_trigger`` and ``latched`` (a part of :class:`~recospec.lang.lint.infer.ExprChecker`,
kept apart to keep modules short)."""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.builtins import BUILTINS, Builtin
from recospec.lang.lint.report import did_you_mean, ordinal
from recospec.lang.lint.scopes import Scope, Symbol
from recospec.lang.typesys import SLOT_WORDS, UNKNOWN, Type, slot_accepts, value_type


class CallChecks:
    """Mixed into ExprChecker: uses its report, mismatch, infer, functions and call graphs."""

    # ---- calls --------------------------------------------------------------------------

    def call(self, e: ir.Call, scope: Scope, in_trigger: bool) -> Type:
        builtin = BUILTINS.get(e.func)
        if e.func == "at_trigger":
            self.check_at_trigger(e, scope, in_trigger)
            in_trigger = True
        if (e.func == "latched" or e.func in self.latch_users) and not scope.at_trigger_allowed:
            what = "one" if e.func == "latched" else f"a call to '{e.func}', which uses latched"
            self.report("misplaced-latched", f"expected no latched in {scope.context}, found {what}",
                        e, "latched remembers the steps since the trigger: use it in gates, gate "
                        "rules, completions, components and defs")
        args = [self.infer(a, scope, in_trigger) for a in e.args]
        if builtin is not None:
            return self.builtin_call(e, builtin, args)
        fn = self.functions.get(e.func)
        if fn is None:
            known = [*BUILTINS, *self.functions]
            self.report(
                "undefined-function",
                f"expected a builtin, component, gate or def, found '{e.func}'",
                e,
                did_you_mean(e.func, known) or "declare it, or import the file that does",
            )
            return UNKNOWN
        if e.func in self.trigger_users:
            if in_trigger:
                self.report(
                    "misplaced-at-trigger",
                    f"expected no at_trigger inside at_trigger, found a call to '{e.func}', "
                    "which uses at_trigger",
                    e,
                    "at_trigger already reads the whole argument at the trigger",
                )
            elif not scope.at_trigger_allowed:
                self.report(
                    "misplaced-at-trigger",
                    f"expected no at_trigger in {scope.context}, found a call to '{e.func}', "
                    "which uses at_trigger",
                    e,
                    _AT_TRIGGER_HINT,
                )
        return self.user_call(e, fn, args, scope)

    def check_at_trigger(self, e: ir.Call, scope: Scope, in_trigger: bool) -> None:
        if in_trigger:
            self.report(
                "misplaced-at-trigger",
                "expected no at_trigger inside at_trigger, found one",
                e,
                "at_trigger already reads the whole argument at the trigger",
            )
        elif not scope.at_trigger_allowed:
            self.report(
                "misplaced-at-trigger",
                f"expected no at_trigger in {scope.context}, found one",
                e,
                _AT_TRIGGER_HINT,
            )

    def arity_ok(self, e: ir.Call, wanted: int, variadic: bool, signature: str,
                 usage: str) -> bool:
        n = len(e.args)
        if n == wanted or (variadic and n >= wanted):
            return True
        plural = "s" if wanted != 1 else ""
        count = f"at least {wanted}" if variadic else str(wanted)
        self.report(
            "wrong-arity",
            f"expected {count} argument{plural} for {signature}, found {n}",
            e,
            f"call it as {usage}",
        )
        return False

    def builtin_call(self, e: ir.Call, b: Builtin, args: list[Type]) -> Type:
        signature = f"builtin {b.name}"
        if not self.arity_ok(e, len(b.slots), b.variadic, signature, _builtin_usage(b)):
            return self.builtin_result(b, args)
        for i, (arg, t) in enumerate(zip(e.args, args)):
            slot = b.slots[min(i, len(b.slots) - 1)]
            if not slot_accepts(slot, t):
                self.mismatch(
                    SLOT_WORDS[slot], f"as the {ordinal(i)} argument of {b.name}", t, arg
                )
        if b.name == "select" and len(args) == 3:
            a, c = args[1], args[2]
            if not (a.is_unknown or c.is_unknown) and a.shape != c.shape:
                self.report(
                    "type-mismatch",
                    f"expected both branches of select to have one type, found "
                    f"{a.describe()} and {c.describe()}",
                    e,
                    "select(c, a, b) is a or b: make both numbers, both bools or both vectors",
                )
                return UNKNOWN
        return self.builtin_result(b, args)

    @staticmethod
    def builtin_result(b: Builtin, args: list[Type]) -> Type:
        if b.result is not None:
            return b.result
        index = 1 if b.name == "select" else 0
        if len(args) > index and args[index].shape in ("number", "bool", "vector"):
            return args[index]
        return UNKNOWN

    def user_call(self, e: ir.Call, fn: ir.FunctionDecl, args: list[Type], scope: Scope) -> Type:
        result = value_type(fn.returns)
        params = ", ".join(p.name for p in fn.params)
        signature = f"{fn.category} {fn.name}({params})"
        if not self.arity_ok(e, len(fn.params), False, signature, signature.split(" ", 1)[1]):
            return result
        if self.swapped(e, fn, args):
            return result
        for arg, t, param in zip(e.args, args, fn.params):
            self.entity_argument(arg, t, param, fn, scope)
        return result

    def rejects(self, t: Type, param: ir.Param) -> bool:
        """Whether ``entity_argument`` would report a wrong kind for ``t``."""
        allowed = {k.name for k in param.kinds}
        if not t.is_entity or not t.kinds or not all(k in self.kinds for k in allowed):
            return False
        return any(k in self.kinds and k not in allowed for k in t.kinds)

    def swapped(self, e: ir.Call, fn: ir.FunctionDecl, args: list[Type]) -> bool:
        """Two arguments in each other's place (``near(o, g)``): one diagnostic, not two."""
        bad = [i for i, (t, p) in enumerate(zip(args, fn.params)) if self.rejects(t, p)]
        if len(bad) != 2:
            return False
        i, j = bad
        if self.rejects(args[i], fn.params[j]) or self.rejects(args[j], fn.params[i]):
            return False
        texts = [a.name if isinstance(a, ir.Ref) else f"argument {n + 1}"
                 for n, a in enumerate(e.args)]
        order = ", ".join(f"{p.name}: {' | '.join(k.name for k in p.kinds)}" for p in fn.params)
        fixed = list(texts)
        fixed[i], fixed[j] = texts[j], texts[i]
        self.report(
            "wrong-kind",
            f"expected the arguments of {fn.name} in the order of its parameters ({order}), "
            f"found {texts[i]} and {texts[j]} in each other's place",
            e,
            f"swap them: {fn.name}({', '.join(fixed)})",
        )
        return True

    def entity_argument(
        self, arg: ir.Expr, t: Type, param: ir.Param, fn: ir.FunctionDecl, scope: Scope
    ):
        allowed = {k.name for k in param.kinds}
        union = " | ".join(k.name for k in param.kinds)
        where = f"for parameter '{param.name}' of {fn.name}"
        if t.is_unknown:
            return
        if not t.is_entity:
            self.mismatch(f"an entity of kind {union}", where, t, arg)
            return
        if t.kinds is None:
            return  # goal(e): any kind; checked when a reward is bound
        bad = sorted(k for k in t.kinds - allowed if k in self.kinds)
        if bad and all(k in self.kinds for k in allowed):
            sym = scope.lookup(arg.name) if isinstance(arg, ir.Ref) else None
            found = t.describe()
            hint = f"{fn.name} does not accept kind {' | '.join(bad)}"
            fitting = sorted(n for n, s in scope.symbols.items() if s.origin != "class"
                             and s.type.kinds is not None and s.type.kinds and
                             s.type.kinds <= allowed)
            such = f" ({', '.join(fitting[:3])})" if fitting else ""
            if sym is not None and sym.origin in _NAMED:
                found = f"{_NAMED[sym.origin]} '{arg.name}', {found}"
                hint = f"pass an entity of kind {union}{such}"
                if sym.origin == "role":
                    hint = (f"role '{arg.name}' is declared with kind {' | '.join(sorted(t.kinds))}"
                            f"{_line(sym)}: pass an entity of kind {union}{such}, or change the "
                            "role's kinds")
            self.report(
                "wrong-kind", f"expected an entity of kind {union} {where}, found {found}", arg,
                hint,
            )


_SLOT_NAMES = {"entity": "e", "vector": "v", "number": "x", "bool": "condition", "same": "a",
               "value": "x"}


def _builtin_usage(b: Builtin) -> str:
    """``clip(x, lo, hi)`` from the builtin's doc where it shows one, else from its slots."""
    if b.doc.startswith(f"{b.name}("):
        return b.doc
    names = [_SLOT_NAMES[s] for s in b.slots]
    names = [f"{n}{i + 1}" if names.count(n) > 1 else n for i, n in enumerate(names)]
    return f"{b.name}({', '.join(names)}{', ...' if b.variadic else ''})"


_NAMED = {"role": "role", "param": "parameter", "entity": "entity", "instance": "instance",
          "variable": "quantifier variable"}


def _line(sym: Symbol) -> str:
    return f" (line {sym.span.line})" if sym.span is not None else ""


_AT_TRIGGER_HINT = (
    "filters are evaluated on the trigger state itself and success and rubric have no "
    "trigger; use at_trigger in components, gates, defs and gate rules"
)
