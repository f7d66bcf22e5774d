"""Type inference over one expression in its scope, reporting every problem it meets.

One walk finds several kinds of problem (an unknown name, a call with the wrong number of
arguments, a bool where a number belongs, ...); each lint rule keeps the codes it owns from
:func:`expression_diagnostics`. The rules stay one per module, the walk happens in
one place, and an expression that fails to check has type ``UNKNOWN`` so enclosing expressions
do not report it again.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.builtins import BUILTINS, Builtin
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.callgraph import at_trigger_users, builtin_users
from recospec.lang.lint.report import did_you_mean, error, ordinal
from recospec.lang.lint.scopes import Scope, Symbol
from recospec.lang.lint.sites import expression_sites
from recospec.lang.memo import by_identity
from recospec.lang.typesys import (
    ANY_ENTITY,
    BOOL,
    NUMBER,
    SLOT_WORDS,
    UNKNOWN,
    VECTOR,
    VECTOR_MEMBERS,
    Type,
    accepts,
    arithmetic_result,
    entity,
    slot_accepts,
    value_type,
)


@by_identity(maxsize=8)
def expression_diagnostics(spec: ir.Spec) -> tuple[Diagnostic, ...]:
    """Every diagnostic the type walk finds in every expression of the spec.

    The walk runs once per spec: every rule that reports expression problems reads this and
    keeps its own codes.
    """
    checker = ExprChecker(spec)
    out: list[Diagnostic] = []
    for site in expression_sites(spec):
        out.extend(checker.check(site.expr, site.scope, site.expected))
    return tuple(out)


class ExprChecker:
    def __init__(self, spec: ir.Spec):
        self.spec = spec
        self.functions = spec.functions
        self.kinds = spec.kinds
        self.trigger_users = at_trigger_users(spec)
        self.latch_users = builtin_users(spec, frozenset({"latched"}))
        self.out: list[Diagnostic] = []

    def check(self, expr: ir.Expr, scope: Scope, expected: Type) -> list[Diagnostic]:
        self.out = []
        try:
            found = self.infer(expr, scope, False)
        except RecursionError:
            return [
                error(
                    "expression-too-deep",
                    "expected an expression of reasonable depth, found one nested too deeply",
                    expr,
                    "split it with a def",
                )
            ]
        if not accepts(expected, found):
            self.mismatch(expected.describe(), f"as {scope.context}", found, expr)
        return self.out

    # ---- helpers ------------------------------------------------------------------------

    def report(self, code: str, message: str, node: ir.Node, hint: str | None = None) -> None:
        self.out.append(error(code, message, node, hint))

    def mismatch(self, expected: str, where: str, found: Type, node: ir.Node, hint=None) -> None:
        self.report(
            "type-mismatch", f"expected {expected} {where}, found {found.describe()}", node, hint
        )

    def infer(self, e: ir.Expr, scope: Scope, in_trigger: bool) -> Type:
        if isinstance(e, ir.Num):
            return NUMBER
        if isinstance(e, ir.Bool):
            return BOOL
        if isinstance(e, ir.Ref):
            return self.ref(e, scope)
        if isinstance(e, ir.Vector):
            for i, item in enumerate(e.items):
                t = self.infer(item, scope, in_trigger)
                if not accepts(NUMBER, t):
                    self.mismatch("a number", f"as the {ordinal(i)} vector component", t, item)
            return VECTOR
        if isinstance(e, ir.Unary):
            return self.unary(e, scope, in_trigger)
        if isinstance(e, ir.Binary):
            return self.binary(e, scope, in_trigger)
        if isinstance(e, ir.Member):
            return self.member(e, scope, in_trigger)
        if isinstance(e, ir.Call):
            return self.call(e, scope, in_trigger)
        return self.quantifier(e, scope, in_trigger)

    # ---- names --------------------------------------------------------------------------

    def ref(self, e: ir.Ref, scope: Scope) -> Type:
        sym = scope.lookup(e.name)
        if sym is None:
            hidden = scope.hidden.get(e.name)
            if hidden is not None:
                self.report(hidden.code, hidden.message, e, hidden.hint)
            else:
                self.report(
                    "undefined-name",
                    f"expected {scope.what}, found '{e.name}'",
                    e,
                    did_you_mean(e.name, scope.symbols),
                )
            return UNKNOWN
        if sym.origin == "class":
            self.report(
                "class-as-value",
                f"expected an entity, found class '{e.name}'",
                e,
                f"quantify over its instances, e.g. all(x in {e.name}: ...), or name one "
                f"instance such as {e.name}_1",
            )
            return sym.type
        return sym.type

    # ---- operators ----------------------------------------------------------------------

    def unary(self, e: ir.Unary, scope: Scope, in_trigger: bool) -> Type:
        t = self.infer(e.operand, scope, in_trigger)
        if e.op == "not":
            if not accepts(BOOL, t):
                self.mismatch("a bool", "after 'not'", t, e.operand)
            return BOOL
        if t.is_unknown or t.shape in ("number", "vector"):
            return t
        self.mismatch("a number or a vector", "after unary '-'", t, e.operand)
        return UNKNOWN

    def binary(self, e: ir.Binary, scope: Scope, in_trigger: bool) -> Type:
        # ``a + b + c ...`` lowers to a left-deep chain as long as the source line: walk its
        # left spine in a loop, so a long sum never exhausts the stack.
        spine: list[ir.Binary] = []
        node: ir.Expr = e
        while isinstance(node, ir.Binary):
            spine.append(node)
            node = node.left
        left = self.infer(node, scope, in_trigger)
        for b in reversed(spine):
            left = self.combine(b, left, self.infer(b.right, scope, in_trigger))
        return left

    def combine(self, e: ir.Binary, left: Type, right: Type) -> Type:
        op = e.op
        if op in ("and", "or"):
            for side, t, node in (("left", left, e.left), ("right", right, e.right)):
                if not accepts(BOOL, t):
                    self.mismatch("a bool", f"on the {side} of '{op}'", t, node)
            return BOOL
        if op in ("<", "<=", ">", ">="):
            for side, t, node in (("left", left, e.left), ("right", right, e.right)):
                if not accepts(NUMBER, t):
                    self.mismatch("a number", f"on the {side} of '{op}'", t, node)
            return BOOL
        if op in ("==", "!="):
            return self.equality(e, left, right)
        return self.arithmetic(e, left, right)

    def equality(self, e: ir.Binary, left: Type, right: Type) -> Type:
        if left.is_unknown or right.is_unknown:
            return BOOL
        if (left.shape, right.shape) not in (("number", "number"), ("entity", "entity")):
            self.report(
                "type-mismatch",
                f"expected two numbers or two entities for '{e.op}', found {left.describe()} "
                f"and {right.describe()}",
                e,
                "compare bools with 'and', 'or' and 'not'; vectors through norm() or .x/.y/.z",
            )
        return BOOL

    def arithmetic(self, e: ir.Binary, left: Type, right: Type) -> Type:
        op = e.op
        sides = (("left", left, e.left), ("right", right, e.right))
        bad = False
        for side, t, node in sides:
            if not (t.is_unknown or t.shape in ("number", "vector")):
                self.mismatch("a number or a vector", f"on the {side} of '{op}'", t, node)
                bad = True
        if bad:
            return UNKNOWN
        if left.is_unknown or right.is_unknown:
            return UNKNOWN if op not in "+-" else (right if left.is_unknown else left)
        result = arithmetic_result(op, left, right)
        if result is None:
            allowed = {
                "+": "two numbers or two vectors",
                "-": "two numbers or two vectors",
                "*": "two numbers, or a number and a vector",
                "/": "a number or a vector divided by a number",
            }[op]
            self.report(
                "type-mismatch",
                f"expected {allowed} for '{op}', found {left.describe()} and {right.describe()}",
                e,
                "use norm() for a vector's length, or .x/.y/.z for one coordinate",
            )
            return UNKNOWN
        return result

    # ---- members ------------------------------------------------------------------------

    def member(self, e: ir.Member, scope: Scope, in_trigger: bool) -> Type:
        t = self.infer(e.target, scope, in_trigger)
        if t.is_unknown:
            return UNKNOWN
        if t.shape == "vector":
            if e.name in VECTOR_MEMBERS:
                return NUMBER
            self.report(
                "bad-member", f"expected .x, .y or .z after a vector, found '.{e.name}'", e
            )
            return UNKNOWN
        if t.is_entity:
            return self.attribute(e, t)
        self.report(
            "bad-member",
            f"expected a vector or an entity before '.{e.name}', found {t.describe()}",
            e,
        )
        return UNKNOWN

    def attribute(self, e: ir.Member, t: Type) -> Type:
        def has(kind: ir.KindDecl) -> bool:
            return any(a.name == e.name for a in kind.attrs)

        hint = f"declare '{e.name}' in the kind, or read it from an entity that has it"
        if t.kinds is None:  # goal(e): any kind that declares the attribute will do
            having = [k for k in self.kinds.values() if has(k)]
            if having:
                return self.attr_type(having[0], e.name)
            self.report(
                "unknown-attribute",
                f"expected an attribute some kind declares, found '{e.name}'",
                e,
                hint,
            )
            return UNKNOWN
        declared = [self.kinds[k] for k in sorted(t.kinds) if k in self.kinds]
        lacking = [k for k in declared if not has(k)]
        if lacking:
            attrs = sorted({a.name for k in lacking for a in k.attrs})
            listed = f"({', '.join(attrs)})" if attrs else "(it declares none)"
            self.report(
                "unknown-attribute",
                f"expected an attribute of kind {' | '.join(k.name for k in lacking)} "
                f"{listed}, found '{e.name}'",
                e,
                hint,
            )
        having = [k for k in declared if has(k)]
        return self.attr_type(having[0], e.name) if having else UNKNOWN

    @staticmethod
    def attr_type(kind: ir.KindDecl, name: str) -> Type:
        attr = next(a for a in kind.attrs if a.name == name)
        return value_type(attr.type)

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
        return self.user_call(e, fn, args)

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

    def arity_ok(self, e: ir.Call, wanted: int, variadic: bool, signature: str) -> bool:
        n = len(e.args)
        if n == wanted or (variadic and n >= wanted):
            return True
        plural = "s" if wanted != 1 else ""
        count = f"at least {wanted}" if variadic else str(wanted)
        self.report(
            "wrong-arity",
            f"expected {count} argument{plural} for {signature}, found {n}",
            e,
        )
        return False

    def builtin_call(self, e: ir.Call, b: Builtin, args: list[Type]) -> Type:
        signature = f"builtin {b.name}"
        if not self.arity_ok(e, len(b.slots), b.variadic, signature):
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

    def user_call(self, e: ir.Call, fn: ir.FunctionDecl, args: list[Type]) -> Type:
        result = value_type(fn.returns)
        params = ", ".join(p.name for p in fn.params)
        signature = f"{fn.category} {fn.name}({params})"
        if not self.arity_ok(e, len(fn.params), False, signature):
            return result
        for arg, t, param in zip(e.args, args, fn.params):
            self.entity_argument(arg, t, param, fn)
        return result

    def entity_argument(self, arg: ir.Expr, t: Type, param: ir.Param, fn: ir.FunctionDecl):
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
            self.report(
                "wrong-kind",
                f"expected an entity of kind {union} {where}, found {t.describe()}",
                arg,
                f"{fn.name} does not accept kind {' | '.join(bad)}",
            )

    # ---- quantifiers --------------------------------------------------------------------

    def quantifier(self, e: ir.Quantifier, scope: Scope, in_trigger: bool) -> Type:
        if scope.function is not None:
            self.report(
                "quantifier-outside-task",
                f"expected no quantifier in {scope.context}, found {e.quant}({e.var} in "
                f"{e.domain}: ...)",
                e,
                "a function sees only its parameters; quantify in the task's success, rubric, "
                "filters or gates, and pass instances to the function",
            )
            var_type = ANY_ENTITY
        else:
            klass = scope.classes.get(e.domain)
            if klass is None:
                self.undefined_class(e, scope)
                var_type = ANY_ENTITY
            else:
                var_type = entity({klass.kind.name})
        inner = scope.with_symbol(Symbol(e.var, var_type, "variable", e.span))
        body = self.infer(e.body, inner, in_trigger)
        wanted = NUMBER if e.quant == "sum" else BOOL
        if not accepts(wanted, body):
            self.mismatch(wanted.describe(), f"as the body of {e.quant}(...)", body, e.body)
        return NUMBER if e.quant in ("count", "sum") else BOOL

    def undefined_class(self, e: ir.Quantifier, scope: Scope) -> None:
        sym = scope.lookup(e.domain)
        hint = did_you_mean(e.domain, scope.classes)
        if sym is not None and sym.origin in ("entity", "instance"):
            hint = f"'{e.domain}' is an entity; quantifiers range over a class's instances"
        classes = ", ".join(scope.classes) or "none declared"
        self.report("undefined-class", f"expected a class ({classes}), found '{e.domain}'", e, hint)


_AT_TRIGGER_HINT = (
    "filters are evaluated on the trigger state itself and success and rubric have no "
    "trigger; use at_trigger in components, gates, defs and gate rules"
)
