"""Type inference over one expression in its scope, reporting every problem it meets.

One walk finds several kinds of problem (an unknown name, a call with the wrong number of
arguments, a bool where a number belongs, ...); each lint rule keeps the codes it owns from
:func:`expression_diagnostics`. The rules stay one per module, the walk happens in
one place, and an expression that fails to check has type ``UNKNOWN`` so enclosing expressions
do not report it again.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.callgraph import at_trigger_users, builtin_users
from recospec.lang.lint.hints import mismatch_hint
from recospec.lang.lint.infer_calls import CallChecks
from recospec.lang.lint.report import did_you_mean, error, ordinal
from recospec.lang.lint.scopes import Scope, Symbol
from recospec.lang.lint.sites import expression_sites
from recospec.lang.memo import by_identity
from recospec.lang.nesting import HINT as NESTING_HINT
from recospec.lang.nesting import MAX_NESTING
from recospec.lang.typesys import (
    ANY_ENTITY,
    BOOL,
    NUMBER,
    UNKNOWN,
    VECTOR,
    VECTOR_MEMBERS,
    Type,
    accepts,
    arithmetic_result,
    entity,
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


class ExprChecker(CallChecks):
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
                    f"expected an expression nested at most {MAX_NESTING} levels deep, found "
                    "one nested too deeply to check",
                    expr,
                    NESTING_HINT,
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
            "type-mismatch", f"expected {expected} {where}, found {found.describe()}", node,
            hint or mismatch_hint(expected, where, found),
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
                    did_you_mean(e.name, scope.symbols) or self.undefined_hint(e.name, scope),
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

    def undefined_hint(self, name: str, scope: Scope) -> str:
        if scope.function is not None:
            fn = self.functions.get(scope.function)
            params = ", ".join(p.name for p in fn.params) if fn is not None else ""
            return (f"a {fn.category if fn else 'function'} body sees only its parameters "
                    f"({params or 'it has none'}): add a parameter for '{name}' and pass the "
                    "entity where it is called")
        names = sorted(n for n, sym in scope.symbols.items() if sym.origin != "class")
        if not names:
            return f"nothing is in scope here: declare '{name}'"
        shown = ", ".join(names[:8]) + (f", and {len(names) - 8} more" if len(names) > 8 else "")
        return f"declare '{name}', or use a name in scope here: {shown}"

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
                "bad-member", f"expected .x, .y or .z after a vector, found '.{e.name}'", e,
                "a vector has three coordinates, .x, .y and .z; attributes belong to entities "
                "(e.radius)",
            )
            return UNKNOWN
        if t.is_entity:
            return self.attribute(e, t)
        self.report(
            "bad-member",
            f"expected a vector or an entity before '.{e.name}', found {t.describe()}",
            e,
            "members read a vector's coordinate, pos(e).z, or an entity's attribute, e.radius",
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
                did_you_mean(e.name, {a.name for k in self.kinds.values() for a in k.attrs})
                or hint,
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
                did_you_mean(e.name, attrs) or hint,
            )
        having = [k for k in declared if has(k)]
        return self.attr_type(having[0], e.name) if having else UNKNOWN

    @staticmethod
    def attr_type(kind: ir.KindDecl, name: str) -> Type:
        attr = next(a for a in kind.attrs if a.name == name)
        return value_type(attr.type)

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
        hint = did_you_mean(e.domain, scope.classes) or (
            f"declare 'class {e.domain}[N]: KIND' in the task; quantifiers range over a "
            "class's instances")
        if sym is not None and sym.origin in ("entity", "instance"):
            hint = f"'{e.domain}' is an entity; quantifiers range over a class's instances"
        classes = ", ".join(scope.classes) or "none declared"
        self.report("undefined-class", f"expected a class ({classes}), found '{e.domain}'", e, hint)
