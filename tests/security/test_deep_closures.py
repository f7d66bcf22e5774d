"""Class 6: a spec that lints clean never crashes its reward on how long or deep it is.

The issue: ``component dist`` with a body of 500 added terms linted clean, then building its
reward raised RecursionError in engine/closures.py ``_bind``. Decided (docs/decisions.md):

- a chain (``a + b - c ...``, ``and``/``or``, ``* /``, ``max(a, b, ...)``, a quantifier over a
  class of any size) is grounded and evaluated as one node with a loop (engine/chains.py): any
  length builds, and every path gives the value the nested tree gives, bit for bit;
- nesting is bounded: 100 levels, with every call inlined (lang/nesting.py). Past it the linter
  reports ``nesting-too-deep`` at file:line:col; every stage handles 100 levels.

So a body either lints with that diagnostic or builds and evaluates to the bits of a short
equivalent body, on the scalar closures, the fused per-step path, numpy and torch.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from agreement import assert_agree, bound_paths, reward_paths
from security_helpers import SPECS, TRACE, TRACE_DESC, cli

from recospec.engine.bound import GroundingError
from recospec.engine.closures import Grounder
from recospec.lang import ir
from recospec.lang.loader import load
from recospec.lang.nesting import MAX_NESTING, function_depths

ROOT = Path(__file__).resolve().parents[2]
D = "norm(pos(a) - pos(b))"
DIST = f"max(-1, 1 - {D} / at_trigger({D}))"  # the shipped body of component dist
TASK = "soda_can_disposal"


def _spec_dir(tmp_path: Path, body: str, extra: str = "") -> Path:
    """The shipped specs with ``component dist``'s body replaced (and ``extra`` declarations
    added to stdlib.reco); returns the soda-can task file."""
    folder = tmp_path / "specs"
    if folder.exists():
        shutil.rmtree(folder)
    shutil.copytree(SPECS, folder)
    stdlib = folder / "stdlib.reco"
    text = stdlib.read_text(encoding="utf-8")
    assert DIST in text
    stdlib.write_text(text.replace(DIST, body) + extra, encoding="utf-8")
    return folder / f"{TASK}.reco"


def _trace():
    rows = [json.loads(line) for line in TRACE.read_text(encoding="utf-8").splitlines()]
    actions = [row.pop("action", None) for row in rows]
    return rows, actions


def evaluations(spec: ir.Spec, pairs: int) -> dict[str, list]:
    """Every path's values on the recorded recovery: the reward (one state at a time, numpy and
    torch batches) on the first ``pairs`` transitions, and dist(gripper, can_1) itself."""
    rows, actions = _trace()
    descriptor = json.loads(TRACE_DESC.read_text(encoding="utf-8"))
    out = reward_paths(spec, descriptor, rows[0], list(zip(rows, rows[1:]))[:pairs],
                       actions[:pairs])
    task = spec.tasks[TASK]
    dist = bound_paths(lambda xp: Grounder(spec, task, xp).bind_call("dist", ("gripper", "can_1")),
                       rows[0], rows[: pairs + 1])
    return {**{f"reward/{k}": v for k, v in out.items()},
            **{f"dist/{k}": v for k, v in dist.items()}}


def _short(tmp_path: Path, body: str, pairs: int) -> dict[str, list]:
    result = load(_spec_dir(tmp_path / "short", body))
    assert result.ok, result.diagnostics
    return evaluations(result.spec, pairs)


def assert_lints_or_builds_like(tmp_path: Path, body: str, short: str, pairs: int = 3) -> bool:
    """``body`` either lints with located ``nesting-too-deep`` / ``syntax-too-deep`` errors
    (returns False) or lints clean and gives the bits ``short`` gives on every path (True)."""
    path = _spec_dir(tmp_path, body)
    result = load(path)
    errors = [d for d in result.diagnostics if d.level == "error"]
    if errors:
        assert {d.code for d in errors} <= {"nesting-too-deep", "syntax-too-deep"}, errors
        for d in errors:  # in the body, at the place: file:line:col, not the file's start
            assert d.span.file.endswith("stdlib.reco") and d.span.line == 21, d
            assert d.span.column > 1, d
        return False
    got = evaluations(result.spec, pairs)
    expected = _short(tmp_path, short, pairs)
    for name in got:
        assert_agree({f"short {name}": expected[name], name: got[name]}, name)
        if name.startswith("dist/"):  # and the paths agree with each other
            assert got[name] == got["dist/closure"], name
    return True


@pytest.mark.parametrize("terms", [500, 5000])
def test_a_long_sum_builds_and_evaluates_like_the_short_body(tmp_path, terms):
    body = f"max(-1, 1 - ({D} + {' + '.join(['0 * ' + D] * (terms - 1))}) / at_trigger({D}))"
    assert assert_lints_or_builds_like(tmp_path, body, DIST, pairs=3 if terms == 500 else 1)


@pytest.mark.parametrize("levels", [300, 5000])
def test_parentheses_alone_add_no_depth(tmp_path, levels):
    body = f"max(-1, 1 - {'(' * levels}{D}{')' * levels} / at_trigger({D}))"
    assert assert_lints_or_builds_like(tmp_path, body, DIST)


@pytest.mark.parametrize("body", [
    f"max(-1, 1 - {'(0 + ' * 300}{D}{')' * 300} / at_trigger({D}))",
    f"max(-1, 1 - {'- ' * 300}{D} / at_trigger({D}))",
    f"max(-1, 1 - select({'not ' * 300}true, {D}, 0) / at_trigger({D}))",
    f"max(-1, 1 - {'abs(' * 300}{D}{')' * 300} / at_trigger({D}))",
    f"max(-1, 1 - {'(0 + ' * 5000}{D}{')' * 5000} / at_trigger({D}))",
], ids=["right-nested-300", "minus-300", "not-300", "abs-300", "right-nested-5000"])
def test_deep_nesting_is_a_located_lint_error(tmp_path, body):
    assert not assert_lints_or_builds_like(tmp_path, body, DIST)


def test_the_issues_reproduction_evaluates(tmp_path, capsys):
    numerator = "(" + " + ".join([D] * 500) + ") / 500"
    path = _spec_dir(tmp_path, f"max(-1, 1 - {numerator} / at_trigger({D}))")
    code, out, err = cli(capsys, "lint", path)
    assert code == 0, out + err
    code, out, err = cli(capsys, "eval", "--spec", path, "-d", TRACE_DESC, "-t", TRACE)
    assert code == 0 and "Traceback" not in out + err and "RecursionError" not in out + err


def test_too_deep_is_our_error_at_the_place_never_a_traceback(tmp_path, capsys):
    path = _spec_dir(tmp_path, f"max(-1, 1 - select({'not ' * 300}true, {D}, 0) / at_trigger({D}))")
    code, out, err = cli(capsys, "lint", path)
    assert code == 1 and "stdlib.reco:21:" in out and "error[nesting-too-deep]" in out
    code, out, err = cli(capsys, "eval", "--spec", path, "-d", TRACE_DESC, "-t", TRACE)
    assert code == 2 and "nesting-too-deep" in err and "Traceback" not in out + err


# ---- the bound is the same for every stage --------------------------------------------------

SHAPES = {  # n -> a body nesting about n levels, and the short body it equals
    "right-nested": (lambda n: f"max(-1, 1 - {'(0 + ' * n}{D}{')' * n} / at_trigger({D}))", DIST),
    "minus": (lambda n: f"max(-1, 1 - {'- - ' * n}{D} / at_trigger({D}))", DIST),
    "not": (lambda n: f"max(-1, 1 - select({'not not ' * n}true, {D}, 0) / at_trigger({D}))",
            f"max(-1, 1 - select(true, {D}, 0) / at_trigger({D}))"),
    "abs": (lambda n: f"max(-1, 1 - {'abs(' * n}{D}{')' * n} / at_trigger({D}))", DIST),
    "clip": (lambda n: f"max(-1, 1 - {'clip(' * n}{D}{', 0, 1e300)' * n} / at_trigger({D}))",
             DIST),
    "mixed-precedence": (
        lambda n: f"max(-1, 1 - {'(' * n}{D}{''.join(' * 1 + 0)' for _ in range(n))} / "
                  f"at_trigger({D}))", DIST),
    "vector-member": (lambda n: f"max(-1, 1 - {'[' * n}{D}{', 0, 0].x' * n} / at_trigger({D}))",
                      DIST),
}


def _dist_depth(tmp_path: Path, body: str) -> int:
    result = load(_spec_dir(tmp_path / "probe", body), check=False)
    return function_depths(result.spec)["dist"]


def _at_the_bound(tmp_path: Path, make) -> int:
    """The largest n whose body nests at most MAX_NESTING levels (measured, not guessed)."""
    lo, hi = 1, MAX_NESTING
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if _dist_depth(tmp_path, make(mid)) <= MAX_NESTING:
            lo = mid
        else:
            hi = mid - 1
    return lo


def _on_a_deep_stack(frames: int, fn):
    """``fn()`` called with ``frames`` more frames on the stack: the bound leaves that room."""
    return fn() if frames == 0 else _on_a_deep_stack(frames - 1, fn)


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_the_deepest_body_that_lints_clean_builds_and_one_more_level_is_an_error(tmp_path,
                                                                                 shape):
    make, short = SHAPES[shape]
    n = _at_the_bound(tmp_path, make)
    assert _dist_depth(tmp_path, make(n + 1)) > MAX_NESTING >= _dist_depth(tmp_path, make(n))
    assert _on_a_deep_stack(300, lambda: assert_lints_or_builds_like(tmp_path, make(n), short,
                                                                      pairs=2))
    assert not assert_lints_or_builds_like(tmp_path, make(n + 1), short)


def _chain_of_defs(count: int, levels: int) -> str:
    """``count`` defs, each ``levels`` unary minus pairs around a call of the one before."""
    out = [f"\ndef d0(a: gripper | object, b: object | receptacle | articulated) -> number = {D}\n"]
    for i in range(1, count + 1):
        out.append(f"def d{i}(a: gripper | object, b: object | receptacle | articulated) -> "
                   f"number = {'- - ' * levels}d{i - 1}(a, b)\n")
    return "".join(out)


def test_calls_count_inlined(tmp_path):
    """Moving nesting into defs does not hide it: each inlined body counts at its call."""
    body = f"max(-1, 1 - d3(a, b) / at_trigger({D}))"
    path = _spec_dir(tmp_path, body, _chain_of_defs(3, 20))  # 3 x 40 levels: past the bound
    errors = [d for d in load(path).diagnostics if d.level == "error"]
    assert [d.code for d in errors] == ["nesting-too-deep"]
    assert "inlined" in errors[0].message and errors[0].span.column > 1
    path = _spec_dir(tmp_path, body, _chain_of_defs(3, 12))  # 3 x 24 levels: within it
    result = load(path)
    assert result.ok, result.diagnostics
    paths = evaluations(result.spec, 2)
    assert paths == _short(tmp_path, DIST, 2)


def test_an_ir_built_by_hand_too_deep_is_our_error():
    from states import spec_of

    spec = spec_of(TASK)
    deep: ir.Expr = ir.Member(target=ir.Call(func="pos", args=(ir.Ref(name="can_1"),)), name="x")
    for _ in range(20000):
        deep = ir.Unary(op="-", operand=deep)
    with pytest.raises(GroundingError, match="nested too deeply"):
        Grounder(spec, spec.tasks[TASK]).bind(deep)


def test_the_docs_state_the_bound_the_code_has():
    for doc in ("language.md", "diagnostics.md"):
        assert f"at most {MAX_NESTING} levels" in (ROOT / "docs" / doc).read_text("utf-8")
