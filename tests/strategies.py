"""Hypothesis strategies shared by the tests: random IR that parsing could produce, and random
`.reco` text generated from the grammar itself.

``expressions()`` and ``modules()`` build IR without spans, restricted to what the parser can
produce (names that are not reserved words, no ``Unary('-', Num)`` since lowering folds ``-2``
into a literal, non-empty lists where the grammar needs one entry, no NUL in strings), so that
printing and re-parsing must give the same IR back. ``grammar_programs()`` draws text from the
Lark grammar with ``hypothesis.extra.lark.from_lark``; every token is padded with spaces so that
keywords and names stay separate, and comments end their line.
"""

from __future__ import annotations

import functools

from hypothesis import strategies as st

from recospec.lang import ir
from recospec.lang.labels import label_problem
from recospec.lang.parser import keywords
from recospec.lang.shipped import grammar_path

_HEAD = "abcdefghijklmnopqrstuvwxyz_"
NAMES = st.builds(
    lambda head, tail: head + tail,
    st.sampled_from(_HEAD),
    st.text(_HEAD + "0123456789", max_size=5),
).filter(lambda n: n not in keywords())
IDENTS = NAMES.map(lambda n: ir.Ident(name=n))

# Characters that stress escaping and comment scanning, plus arbitrary text (no NUL, which the
# parser refuses, and no surrogates, which UTF-8 cannot hold).
_CHARS = st.one_of(
    st.sampled_from(['"', "\\", "\n", "\t", "#", " ", "\r"]),
    st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)),
)
STRINGS = st.text(_CHARS, max_size=12)

# Labels the label rule accepts (docs/decisions.md, "Labels"): drawn from the categories it
# allows, then the few compatibility characters left filtered out.
LABEL_CHARS = st.characters(blacklist_categories=("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp", "Zs"))
VALID_LABELS = st.text(st.one_of(LABEL_CHARS, st.just(" ")), min_size=1, max_size=12).filter(
    lambda s: s.strip() and label_problem(s) is None)

# Every float a NUMBER (or '-' NUMBER) can lower to: any sign, finite ("1e999" would be inf,
# which lowering refuses as out-of-range: issue 14, class 9), never NaN.
FLOATS = st.floats(allow_nan=False, allow_infinity=False)
COUNTS = st.integers(min_value=0, max_value=10**12)

BINARY_OPS = ["+", "-", "*", "/", "and", "or", "<", "<=", ">", ">=", "==", "!="]


def _tuples(strategy, min_size=0, max_size=3):
    return st.lists(strategy, min_size=min_size, max_size=max_size).map(tuple)


def _leaves():
    return st.one_of(
        FLOATS.map(lambda v: ir.Num(value=v)),
        st.booleans().map(lambda v: ir.Bool(value=v)),
        NAMES.map(lambda n: ir.Ref(name=n)),
    )


def _extend(children):
    return st.one_of(
        st.builds(ir.Binary, op=st.sampled_from(BINARY_OPS), left=children, right=children),
        st.builds(ir.Unary, op=st.just("not"), operand=children),
        st.builds(
            ir.Unary,
            op=st.just("-"),
            operand=children.filter(lambda e: not isinstance(e, ir.Num)),
        ),
        st.builds(ir.Member, target=children, name=NAMES),
        st.builds(ir.Call, func=NAMES, args=_tuples(children)),
        st.builds(ir.Vector, items=st.tuples(children, children, children)),
        st.builds(
            ir.Quantifier,
            quant=st.sampled_from(["all", "any", "count", "sum"]),
            var=NAMES,
            domain=NAMES,
            body=children,
        ),
    )


@functools.cache
def expressions(max_leaves: int = 16):
    """Random expression IR (no spans) that the parser can produce."""
    return st.recursive(_leaves(), _extend, max_leaves=max_leaves)


def _optional(strategy):
    return st.none() | strategy


def _kinds():
    return st.builds(
        ir.KindDecl,
        name=NAMES,
        attrs=_tuples(
            st.builds(
                ir.AttrDecl,
                name=NAMES,
                type=st.sampled_from(["number", "bool", "vector"]),
                default=_optional(FLOATS),
            )
        ),
    )


def _params():
    return _tuples(st.builds(ir.Param, name=NAMES, kinds=_tuples(IDENTS, 1, 3)))


@st.composite
def _functions(draw):
    category = draw(st.sampled_from(["component", "gate", "def"]))
    returns = {"component": "number", "gate": "bool"}.get(category) or draw(
        st.sampled_from(["number", "bool", "vector"])
    )
    return ir.FunctionDecl(
        category=category,
        name=draw(NAMES),
        params=draw(_params()),
        returns=returns,
        doc=draw(_optional(STRINGS)),
        body=draw(expressions(8)),
    )


def _mask():
    return st.builds(
        ir.Mask, entries=_tuples(st.builds(ir.MaskEntry, component=NAMES, value=COUNTS), 1, 4)
    )


def _entities():
    return st.builds(
        ir.EntityDecl,
        name=NAMES,
        kind=IDENTS,
        aliases=_tuples(STRINGS),
        attrs=_tuples(st.builds(ir.AttrValue, name=NAMES, value=FLOATS)),
    )


def _classes(max_count: int):
    return st.builds(
        ir.ClassDecl,
        name=NAMES,
        kind=IDENTS,
        count=st.integers(min_value=0, max_value=max_count),
        aliases=_tuples(STRINGS),
        attrs=_tuples(st.builds(ir.AttrValue, name=NAMES, value=FLOATS)),
    )


@st.composite
def _roles(draw):
    choose = draw(_optional(st.sampled_from(["lowest", "highest"])))
    return ir.RoleDecl(
        name=draw(NAMES),
        kinds=draw(_tuples(IDENTS, 1, 3)),
        source=draw(_optional(IDENTS)),
        where=draw(_optional(expressions(6))),
        choose=choose,
        choose_by=draw(expressions(4)) if choose else None,
    )


def _binds(with_gates: bool):
    gates = _tuples(
        st.builds(ir.GateRule, stages=_optional(_tuples(IDENTS, 1, 3)), expr=expressions(6))
    )
    return st.builds(
        ir.BindDecl,
        component=IDENTS,
        args=_tuples(IDENTS),
        gates=gates if with_gates else st.just(()),
    )


def _failures():
    return st.builds(
        ir.FailureDecl,
        name=NAMES,
        aliases=_tuples(STRINGS),
        description=_optional(STRINGS),
        stages=_tuples(IDENTS),
        roles=_tuples(_roles()),
        mask=_optional(_mask()),
        binds=_tuples(_binds(with_gates=True)),
    )


def _rubrics():
    credit = st.builds(
        ir.Credit, weight=FLOATS, per=_optional(IDENTS), when=expressions(6)
    )
    return st.builds(ir.Rubric, credits=_tuples(credit), complete=_optional(FLOATS))


def _tasks(max_count: int):
    return st.builds(
        ir.TaskDecl,
        name=NAMES,
        instruction=_optional(STRINGS),
        components=_tuples(IDENTS),
        min_confidence=_optional(FLOATS),
        entities=_tuples(_entities()),
        classes=_tuples(_classes(max_count)),
        goals=_tuples(st.builds(ir.GoalDecl, source=IDENTS, target=IDENTS)),
        stages=_tuples(st.builds(ir.StageDecl, name=NAMES, aliases=_tuples(STRINGS))),
        mask=_optional(_mask()),
        regularization=_tuples(st.builds(ir.RegEntry, name=NAMES, value=FLOATS)),
        success=_optional(expressions(8)),
        rubric=_optional(_rubrics()),
        binds=_tuples(_binds(with_gates=False)),
        failures=_tuples(_failures(), max_size=2),
    )


def modules(path: str = "<string>", max_count: int = 1000):
    """Random module IR (no spans) that the parser can produce, with ``path`` as its path.

    ``max_count`` bounds class sizes: the semantic checks unroll classes into instances.
    """
    return st.builds(
        ir.Module,
        path=st.just(path),
        imports=_tuples(st.builds(ir.ImportDecl, path=STRINGS), max_size=2),
        kinds=_tuples(_kinds()),
        functions=_tuples(_functions()),
        tasks=_tuples(_tasks(max_count), max_size=2),
    )


# ---- text from the grammar ----------------------------------------------------------------

_PLAIN = st.characters(codec="ascii", categories=("L", "N"))


@functools.lru_cache(maxsize=1)
def _grammar_lark():
    """A plain Lark instance of our grammar: from_lark needs ``.grammar``, which a parser
    loaded from Lark's cache (``recospec.lang.parser.get_parser``) does not keep."""
    from lark import Lark

    return Lark(grammar_path().read_text(encoding="utf-8"), parser="lalr", lexer="contextual")


def _terminal(definition):
    from lark.lexer import PatternStr

    pattern = definition.pattern
    if isinstance(pattern, PatternStr):
        return st.just(pattern.value)
    return st.from_regex(pattern.to_regexp(), fullmatch=True, alphabet=st.characters(codec="ascii"))


def grammar_programs():
    """Text the grammar accepts (up to keyword/name clashes the lexer resolves otherwise)."""
    from hypothesis.extra.lark import from_lark

    lark = _grammar_lark()
    explicit = {}
    for term in lark.terminals:
        if term.name in ("WS", "COMMENT"):
            continue
        explicit[term.name] = _terminal(term)
    explicit["NAME"] = NAMES
    pieces = _PLAIN | st.sampled_from([" ", "#", '\\"', "\\\\", "\\n", "\\t"])
    explicit["STRING"] = st.lists(pieces, max_size=8).map(lambda p: '"' + "".join(p) + '"')
    explicit = {k: v.map(lambda s: f" {s} ") for k, v in explicit.items()}
    explicit["WS"] = st.sampled_from([" ", "\n", "\t", "\r\n"])
    explicit["COMMENT"] = st.text(_PLAIN | st.just(" "), max_size=8).map(lambda s: f"#{s}\n")
    return from_lark(lark, explicit=explicit)
