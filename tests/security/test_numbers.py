"""Class 9: every number recospec reads is finite and in range, or an error of ours.

The attacks: ``--gamma nan`` (NaN times a potential is NaN, which the reward's sanitizing made
0: every potential term silently vanished), ``inf``, ``-5`` or ``1.5``; traces holding 1e400
(read as inf), null (NaN), numeric strings or booleans where numbers belong; specs with a
radius, lambda, credit, completion payment or complete score of 1e400 (inf passes every
"non-negative" check); ``library ls --json`` printing NaN from a ``meta.json``.
"""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from security_helpers import SPECS, TRACE, TRACE_DESC, cli, fake_entry, one_error_line, trace_lines

from recospec import safeio
from recospec.errors import UsageError

BAD_GAMMAS = ["nan", "inf", "-inf", "-5", "1.5", "-0.01"]


@pytest.mark.parametrize("gamma", BAD_GAMMAS)
@pytest.mark.parametrize("command", ["check", "explain", "eval", "rank"])
def test_a_gamma_that_is_no_discount_is_a_usage_error(capsys, gamma, command):
    argv = {"check": ["check", TRACE_DESC, "--variant", "potential"],
            "explain": ["explain", TRACE_DESC, "--variant", "potential"],
            "eval": ["eval", "-d", TRACE_DESC, "-t", TRACE, "--variant", "potential"],
            "rank": ["rank", TRACE, "-d", TRACE_DESC]}[command]
    code, out, err = cli(capsys, *argv, f"--gamma={gamma}")
    assert code == 2, out + err
    line = one_error_line(err)
    assert "--gamma" in line and "[0, 1]" in line


@pytest.mark.parametrize("gamma", [math.nan, math.inf, -5.0, 1.5, True, "0.9"])
def test_the_compiler_refuses_such_a_gamma_from_python_too(gamma):
    from recospec import check, load_spec

    spec = load_spec(SPECS / "soda_can_disposal.reco")
    with pytest.raises(UsageError, match=r"\[0, 1\]"):
        check(spec, TRACE_DESC.read_text(), variant="potential", gamma=gamma)


@pytest.mark.parametrize("gamma", ["0", "0.5", "1"])
def test_a_gamma_in_range_still_works(capsys, gamma):
    code, out, err = cli(capsys, "check", "--variant", "potential", "--gamma", gamma, TRACE_DESC)
    assert code == 0, out + err


# (what replaces the gripper's first coordinate on line 2, or the action's first entry)
BAD_VALUES = ["1e400", "-1e400", "1" + "0" * 400, "null", '"1.0"', "true", "false", "[1.0]",
              "{}", "NaN", "Infinity"]


@pytest.mark.parametrize("where", ["pos", "action", "grasp"])
@pytest.mark.parametrize("value", BAD_VALUES)
def test_a_trace_number_that_is_not_a_finite_number_is_our_error(tmp_path, capsys, where,
                                                                 value):
    lines = trace_lines()
    state = json.loads(lines[1])
    {"pos": state["pos"]["gripper"], "action": state["action"]}.get(where, [0])[0] = "@@"
    if where == "grasp":
        state["grasp"]["gripper"]["can_1"] = "@@"
    lines[1] = json.dumps(state).replace('"@@"', value, 1)
    trace = tmp_path / "trace.jsonl"
    trace.write_text("\n".join(lines) + "\n")
    code, out, err = cli(capsys, "eval", "-d", TRACE_DESC, "-t", trace, "--json")
    assert code == 2, out
    assert "trace.jsonl" in one_error_line(err)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=st.one_of(st.none(), st.booleans(), st.text(max_size=5),
                       st.floats(allow_nan=True, allow_infinity=True),
                       st.integers(min_value=-10 ** 500, max_value=10 ** 500)))
def test_any_value_in_a_trace_gives_finite_rewards_or_our_error(tmp_path_factory, capsys, value):
    lines = trace_lines()
    state = json.loads(lines[1])
    state["pos"]["gripper"][1] = value
    lines[1] = json.dumps(state)  # NaN and Infinity as Python writes them
    trace = tmp_path_factory.mktemp("trace") / "trace.jsonl"
    trace.write_text("\n".join(lines) + "\n")
    code, out, err = cli(capsys, "eval", "-d", TRACE_DESC, "-t", trace, "--json")
    assert code in (0, 2), err
    if code == 0:
        report = safeio.loads_json(out, what="eval output")  # strict: no NaN, no Infinity
        assert all(math.isfinite(step["total"]) for step in report["steps"])
    else:
        one_error_line(err)


SPEC_NUMBERS = [
    ("soda_can_disposal.reco", "radius = 0.11", "radius = {}"),
    ("soda_can_disposal.reco", "credit 0.3 per can", "credit {} per can"),
    ("soda_can_disposal.reco", "complete 1\n", "complete {}\n"),
    ("soda_can_disposal.reco", "placed(obj, target) pays 1", "placed(obj, target) pays {}"),
    ("soda_can_disposal.reco", "min_confidence 0.5", "min_confidence {}"),
    ("fetch_push.reco", "lambda1 = 0.01", "lambda1 = {}"),
]


@pytest.mark.parametrize("number", ["1e400", "9" * 400, "1" * 5000 + ".5", "0.5e999"])
@pytest.mark.parametrize("file, old, new", SPEC_NUMBERS, ids=lambda x: str(x)[:16])
def test_a_spec_number_that_overflows_a_float_is_out_of_range(tmp_path, capsys, file, old, new,
                                                              number):
    source = (SPECS / file).read_text()
    assert old in source
    spec = tmp_path / file
    spec.write_text(source.replace(old, new.format(number), 1))
    code, out, err = cli(capsys, "lint", spec)
    assert code == 1, out + err
    assert "out-of-range" in out and "fits a float" in out
    if file == "soda_can_disposal.reco":
        code, out, err = cli(capsys, "check", "--spec", spec, TRACE_DESC)
        assert code == 2
        one_error_line(err)


@pytest.mark.parametrize("bad", ["NaN", "Infinity", "-Infinity", "1e400", "1" + "0" * 400])
def test_library_ls_json_never_prints_a_non_finite_number(tmp_path, capsys, bad):
    lib = tmp_path / "lib"
    fake_entry(lib, json.dumps({"task": "soda_can_disposal", "failure": "fallen_can_on_table",
                                "variant": "M4", "seed": 0, "steps": 32,
                                "evaluation": {"x": {"success_rate": 0.5}}}).replace("0.5", bad))
    fake_entry(lib, {"evaluation": {"x": {"success_rate": 0.5, "qscore": 1.0}}}, seed=1)
    code, out, err = cli(capsys, "library", "ls", "--library", lib, "--json")
    assert code == 0, err
    listing = safeio.loads_json(out, what="library ls --json")  # strict: refuses NaN/Infinity
    assert [e["seed"] for e in listing["entries"]] == [1]
    assert len(listing["unreadable"]) == 1
