"""The one builtins table (lang/builtins.py) ties the grammar, the type system and the engine.

Every builtin has a signature and an implementation; what the table says reads state is what
the static analysis and the grounded closure read; builtins are names, never keywords; the
keywords are the grammar's own terminals.
"""

from __future__ import annotations

import pytest
from states import ROOT, spec_of

from recospec.engine.builtins import IMPLEMENTATIONS
from recospec.lang import ir
from recospec.lang.analysis import reads_state
from recospec.lang.builtins import BUILTINS, IMPLICIT_GRIPPER, STATE_BUILTINS
from recospec.lang.parser import expression_words, get_parser, keywords


def test_every_builtin_has_an_implementation_and_nothing_else_does():
    assert set(IMPLEMENTATIONS) == set(BUILTINS)


def test_every_builtin_has_a_signature():
    for name, b in BUILTINS.items():
        assert b.name == name and b.slots, name
        assert b.result is not None or any(s in ("same", "value") for s in b.slots), name


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_reads_state_follows_the_table(name):
    spec = spec_of("soda_can_disposal")
    b = BUILTINS[name]
    args = tuple(ir.Ref(name="can_1") for _ in b.slots)
    call = ir.Call(func=name, args=args)
    assert reads_state(spec, call) == (name in STATE_BUILTINS)


def test_grounded_state_builtins_read_the_state_and_the_others_do_not():
    from recospec.engine.closures import Grounder

    spec = spec_of("soda_can_disposal")
    g = Grounder(spec, spec.tasks["soda_can_disposal"])
    for name in STATE_BUILTINS:
        n = len(BUILTINS[name].slots)
        call = ir.Call(func=name, args=tuple(ir.Ref(name=e) for e in ("gripper", "can_1")[:n]))
        assert g.bind(call).reads.keys, name
    assert IMPLICIT_GRIPPER <= STATE_BUILTINS


def test_builtins_are_names_not_expression_keywords():
    # `goal` is also a declaration keyword (`goal broccoli -> dish`), `held` a start-block
    # placement (`start { entity can held }`); the contextual lexer reads both as names inside
    # expressions, so only the expression words must stay clear
    assert not set(BUILTINS) & expression_words()
    assert set(BUILTINS) & keywords() == {"goal", "held"}


def test_keywords_are_the_grammars_terminals():
    grammar = (ROOT / "grammar" / "reco.lark").read_text(encoding="utf-8")
    for word in keywords():
        assert f'"{word}"' in grammar, word
    assert expression_words() <= keywords()
    assert {"and", "or", "not", "true", "false", "in", "all", "any", "count", "sum"} == \
        expression_words()
    assert get_parser() is get_parser()  # one cached parser answers both


def test_language_docs_list_every_builtin():
    doc = (ROOT / "docs" / "language.md").read_text(encoding="utf-8")
    for name in BUILTINS:
        assert f"`{name}" in doc, name
