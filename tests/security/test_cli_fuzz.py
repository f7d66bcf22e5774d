"""A fuzz of the command line over hostile descriptors, traces and specs (issue 14, all classes).

Each case mutates a shipped example (examples/descriptors, examples/traces, specs/*.reco):
byte flips, truncation, huge numbers, deep nesting, odd Unicode (controls, bidi and zero-width
characters, compatibility forms, lone-surrogate escapes, markup), and runs the commands that
read it. Whatever the input, the answer is ours: an exit code in {0, 1, 2}, no traceback, and
an end within a generous bound (an in-process alarm; a few cases run as real processes with a
timeout). Hypothesis shrinks any failure to a small input. The examples are drawn the same way
every run (``derandomize``); about 20 s of CPU in all (``max_examples`` below).
"""

from __future__ import annotations

import contextlib
import signal
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from security_helpers import ROOT, SPECS, TRACE_DESC, cli, cli_proc

DESCRIPTORS = sorted((ROOT / "examples/descriptors").rglob("*.json")) + [
    ROOT / "examples/descriptors/vlm_replies_mixed.jsonl"]
TRACES = sorted((ROOT / "examples/traces").glob("*.jsonl"))
SPEC_FILES = sorted(SPECS.glob("*.reco"))
CASE_SECONDS = 60  # far above any real case (well under a second): only a hang reaches it

ODD = ["\x00", "\x1b[2J", "\r", "\x07", "\u200b", "\u202e", "\ufeff", "\u00a0", "\u212a",
       "\uff42", "\u2028", "\U0001f600", "[bold]", "[/]", ":smile:", "\\ud800", "\\u0000",
       "\xff\xfe", "\"", "\\", "{", "}", "[", "]", ",", ":", "\n"]
NUMBERS = ["1e400", "-1e400", "1" + "0" * 400, "9" * 5000, "NaN", "Infinity", "-0", "1e-400",
           "0x10", "1_000", "true", "null", '"0.5"']


def _mutation(kind: str):
    """One edit of the bytes ``data``, drawn by hypothesis."""
    opener, closer = ("(", ")") if kind == "spec" else ("[", "]")
    return st.one_of(
        st.tuples(st.just("flip"), st.integers(0), st.integers(0, 255)),
        st.tuples(st.just("truncate"), st.integers(0)),
        st.tuples(st.just("number"), st.integers(0), st.sampled_from(NUMBERS)),
        st.tuples(st.just("nest"), st.integers(0), st.sampled_from([40, 200, 5000, 100_000]),
                  st.just((opener, closer))),
        st.tuples(st.just("insert"), st.integers(0), st.sampled_from(ODD)),
        st.tuples(st.just("dup"), st.integers(0)),
    )


def _apply(data: bytes, edit) -> bytes:
    op, at = edit[0], edit[1] % (len(data) + 1)
    if op == "flip":
        return data[:at] + bytes([edit[2]]) + data[at + 1:]
    if op == "truncate":
        return data[:at]
    if op == "number":  # replace the digits at (or after) ``at`` with the hostile numeral
        start = next((i for i in range(at, len(data)) if data[i:i + 1].isdigit()), None)
        if start is None:
            return data
        end = start
        while end < len(data) and data[end:end + 1] in b"0123456789.eE-+":
            end += 1
        return data[:start] + edit[2].encode() + data[end:]
    if op == "nest":
        depth, (opener, closer) = edit[2], edit[3]
        return data[:at] + (opener * depth + "1" + closer * depth).encode() + data[at:]
    if op == "insert":
        odd = edit[2]
        raw = odd.encode("latin-1") if odd == "\xff\xfe" else odd.encode("utf-8")
        return data[:at] + raw + data[at:]
    line_start = data.rfind(b"\n", 0, at) + 1  # "dup": the line holding ``at``, twice
    line_end = data.find(b"\n", at)
    line_end = len(data) if line_end < 0 else line_end + 1
    return data[:line_end] + data[line_start:line_end] + data[line_end:]


@contextlib.contextmanager
def _deadline(seconds: int):
    """Fail (instead of hanging the suite) if the block runs past ``seconds``."""
    def expired(signum, frame):
        raise AssertionError(f"a case ran past {seconds} s: a hang")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _commands(kind: str, path: Path) -> list[list]:
    if kind == "descriptor":
        return [["check", path], ["check", "--json", "--quiet", path], ["explain", path]]
    if kind == "trace":
        return [["eval", "-d", TRACE_DESC, "-t", path], ["eval", "--json", "-d", TRACE_DESC,
                                                          "-t", path]]
    return [["lint", path], ["fmt", "--check", path], ["check", "--spec", path, TRACE_DESC]]


def _run_case(capsys, workdir: Path, kind: str, seed: Path, edits) -> None:
    data = seed.read_bytes()
    for edit in edits:
        data = _apply(data, edit)
    path = workdir / seed.name  # same name and suffix (.json, .jsonl, .reco) as the seed
    path.write_bytes(data)
    for argv in _commands(kind, path):
        with _deadline(CASE_SECONDS):
            code, out, err = cli(capsys, *argv)
        assert code in (0, 1, 2), (argv, err[-2000:])
        assert "Traceback" not in out + err, err[-2000:]


FUZZ = settings(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


SEEDS = {"descriptor": DESCRIPTORS, "trace": TRACES, "spec": SPEC_FILES}


@pytest.mark.parametrize("kind", SEEDS)
@settings(FUZZ, max_examples=50)
@given(data=st.data())
def test_fuzzed_inputs(capsys, workdir, kind, data):
    seed = data.draw(st.sampled_from(SEEDS[kind]), label="seed")
    edits = data.draw(st.lists(_mutation(kind), min_size=1, max_size=3), label="edits")
    _run_case(capsys, workdir, kind, seed, edits)


@settings(FUZZ, max_examples=4)
@given(kind_seed=st.sampled_from([("descriptor", DESCRIPTORS[0]), ("trace", TRACES[0]),
                                  ("spec", SPECS / "soda_can_disposal.reco")]),
       edits=st.lists(_mutation("any"), min_size=1, max_size=3))
def test_fuzzed_inputs_in_a_real_process(workdir, kind_seed, edits):
    """A few cases as a real ``python -m recospec``: a hang there is a TimeoutExpired."""
    kind, seed = kind_seed
    data = seed.read_bytes()
    for edit in edits:
        data = _apply(data, edit)
    path = workdir / f"proc-{seed.name}"
    path.write_bytes(data)
    argv = _commands(kind, path)[0]
    done = cli_proc(*argv, timeout=120, env={"RECOSPEC_CACHE_DIR": str(workdir / "cache")})
    assert done.returncode in (0, 1, 2), done.stderr[-2000:]
    assert "Traceback" not in done.stdout + done.stderr, done.stderr[-2000:]
