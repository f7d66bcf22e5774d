"""recospec's compiled reward and compiler, timed side by side with a hand-written numpy reward.

Run ``python benchmarks/bench_compiler.py`` (``--quick`` for a short run, ``--profile`` to
print where recospec's time goes). It prints a table of absolute numbers and ratios:

(a) per step on single states: recospec vs. a hand-written per-step reward using numpy on
    single states as a typical user would write it (goal: recospec no slower);
(b) batched over 1M transitions: recospec's array backend vs. the same reward vectorized by
    hand (goal: at least 0.8 of its throughput);
(c) compile latency per descriptor: ``recospec.compiler.check`` on the JSON text plus
    ``CompiledReward`` construction, for every accepted example of the three tasks;
(d) ``check`` throughput over 10,000 descriptors (in-process, on JSON strings; the shipped
    examples cycled, so repeats meet the binding memo as a VLM's repeated answers do, and
    again with the memo cleared before every check), and the cold
    start of ``python -m recospec check`` on one file (goal from the issue: well under 0.5 s).

The reward is soda_can_disposal / fallen_can_on_table, variant M4, from stage transport, with
its stage machine: dist(gripper, can) off from transport on, grasp(gripper, can) off in
release, place(can, trash_can) gated by grasp_before_place(can) (latched in release), the
stage tracked per state (completions checked on every next state; release pays 1), and the
four action penalties. The hand-written version has the same terms and stage machine, the same safe division (|d| < 1e-9 divides by
+-1e-9), the same clipping to [-1e12, 1e12] with NaN -> 0, and the same order of summation;
before anything is timed the script asserts that both give the same rewards on the data.

Timing: time.perf_counter, a warm-up call, several repeats alternating the two sides, median.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import os
import pstats
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from recospec.compiler.algorithm import check
from recospec.compiler.binding_memo import BINDINGS
from recospec.lang.specindex import spec_for
from recospec.reward.compiled import CompiledReward
from recospec.reward.settle import compile_descriptor

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "descriptors"
TASKS = ("sorting_vegetables", "soda_can_disposal", "toolbox_organization")
CAN = "can_2"
ACTION_DIM = 4  # Fetch: dx, dy, dz, gripper
EPS, BIG = 1e-9, 1e12  # recospec.engine.runtime's safe-division and clipping constants
LAMBDA1, LAMBDA2, ACTION_DELTA, SIGN_FLIP = 0.01, 0.01, 0.005, 0.01  # the task's `regularize`

# The VLM names the can, so the role is settled statically and a batched reset binds once.
DESCRIPTOR = json.dumps({
    "task": "soda_can_disposal", "failure": "Fallen can", "stage": "transport",
    "entities": ["gripper", "can_2", "trash can", "table"], "confidence": 0.9,
    "reward_mask": [1, 1, 1, 0],
})


# ---- the hand-written reward ------------------------------------------------------------------


def _safe(b):
    """recospec's division rule: a denominator closer to 0 than EPS becomes +-EPS."""
    if not (b >= EPS or b <= -EPS):
        b = -EPS if b < 0 or math.isnan(b) else EPS
    return b


def _clean(x: float) -> float:
    x = float(x)
    if math.isnan(x):
        return 0.0
    return min(max(x, -BIG), BIG)


# The failure's stage machine (specs/soda_can_disposal.reco, fallen_can_on_table): stages
# reach, grasp, transport, release (4 = done), tracked from the descriptor's stage; dist is off
# in transport and release, grasp off in release, place gated by holding(can) until release and
# by latched(holding(can)) in it; completing release pays 1; every term is off once done.
REACH, GRASP, TRANSPORT, RELEASE, DONE = range(5)
PAID = (0.0, 0.0, 0.0, 0.0, 1.0)  # paid before each stage (release pays 1)
RADIUS, HEIGHT, NEAR = 0.11, 0.3, 0.04  # the trash can's radius and height; near's 4 cm


class HandWrittenStep:
    """fallen_can_on_table, M4, from stage transport, one state at a time, numpy as users
    write it."""

    def reset(self, trigger: dict) -> None:
        p = trigger["pos"]
        self.d0_dist = np.linalg.norm(np.asarray(p["gripper"]) - np.asarray(p[CAN]))
        self.d0_place = np.linalg.norm(np.asarray(p[CAN]) - np.asarray(p["trash_can"]))
        self.prev = None
        self.seen = float(trigger["grasp"]["gripper"][CAN]) > 0.5  # latched(holding(can))
        self.u = self._advance(TRANSPORT, trigger)

    @staticmethod
    def _done(u: int, s: dict) -> bool:
        p = s["pos"]
        g, c, t = np.asarray(p["gripper"]), np.asarray(p[CAN]), np.asarray(p["trash_can"])
        holding = float(s["grasp"]["gripper"][CAN]) > 0.5
        if u == REACH:
            return bool(np.linalg.norm(g - c) < NEAR) or holding
        if u == GRASP:
            return holding
        over = np.hypot(c[0] - t[0], c[1] - t[1]) < RADIUS
        if u == TRANSPORT:
            return bool(over)
        return bool(over and t[2] - 0.05 < c[2] < t[2] + HEIGHT) and not holding

    def _advance(self, u: int, s: dict) -> int:
        while u < DONE and self._done(u, s):
            u += 1
        return u

    def _potentials(self, s: dict):
        p = s["pos"]
        g, c, t = np.asarray(p["gripper"]), np.asarray(p[CAN]), np.asarray(p["trash_can"])
        q = float(s["grasp"]["gripper"][CAN])
        dist = _clean(max(-1.0, 1.0 - np.linalg.norm(g - c) / _safe(self.d0_dist)))
        place = _clean(max(-1.0, 1.0 - np.linalg.norm(c - t) / _safe(self.d0_place)))
        return dist, _clean(q), place, q > 0.5

    def __call__(self, s: dict, a, s2: dict):
        u = self.u
        nu = self._advance(u, s2)
        dist, grasp, place, holding = self._potentials(s)
        dist2, grasp2, place2, holding2 = self._potentials(s2)
        place_gate = holding if u < RELEASE else (self.seen or holding) if u == RELEASE else False
        terms = {
            "dist": (1.0 if u < TRANSPORT else 0.0) * (dist2 - dist),
            "grasp": (1.0 if u < RELEASE else 0.0) * (grasp2 - grasp),
            "place": (1.0 if place_gate else 0.0) * (place2 - place),
        }
        self.seen = self.seen or holding2
        self.u = nu
        a = np.asarray(a, dtype=np.float64)
        prev = self.prev if self.prev is not None else np.zeros_like(a)
        self.prev = a.copy()
        diff = a - prev
        penalties = {
            "residual": _clean(LAMBDA1 * np.sum(a * a)),
            "smoothness": _clean(LAMBDA2 * np.sum(diff * diff)),
            "action_delta": _clean(ACTION_DELTA * np.sum(np.abs(diff))),
            "sign_flip": _clean(SIGN_FLIP * np.sum(a * prev < 0)),
        }
        total = terms["dist"] + terms["grasp"] + terms["place"] + (PAID[nu] - PAID[u])
        for value in penalties.values():
            total -= value
        return _clean(total), terms, penalties


def _safe_v(b: np.ndarray) -> np.ndarray:
    return np.where(np.abs(b) >= EPS, b, np.where(b >= 0, EPS, -EPS))


def _clean_v(x: np.ndarray) -> np.ndarray:
    return np.nan_to_num(np.clip(x, -BIG, BIG), nan=0.0)


class HandWrittenBatch:
    """The same reward over a batch: every value has a leading dimension N, a stage per row."""

    PAID = np.asarray(PAID)

    @staticmethod
    def norm(d: np.ndarray) -> np.ndarray:
        return np.linalg.norm(d, axis=1)

    def reset(self, trigger: dict) -> None:
        p = trigger["pos"]
        self.d0_dist = self.norm(p["gripper"] - p[CAN])
        self.d0_place = self.norm(p[CAN] - p["trash_can"])
        self.prev = None
        self.seen = trigger["grasp"]["gripper"][CAN] > 0.5
        self.u = self._advance(np.full(len(self.d0_dist), TRANSPORT), trigger)

    def _advance(self, u: np.ndarray, s: dict) -> np.ndarray:
        p = s["pos"]
        g, c, t = p["gripper"], p[CAN], p["trash_can"]
        holding = s["grasp"]["gripper"][CAN] > 0.5
        for stage in range(DONE):  # ascending: a row may complete several stages at once
            here = u == stage
            if not here.any():
                continue
            if stage == REACH:
                done = (self.norm(g - c) < NEAR) | holding
            elif stage == GRASP:
                done = holding
            else:
                over = np.hypot(c[:, 0] - t[:, 0], c[:, 1] - t[:, 1]) < RADIUS
                done = over if stage == TRANSPORT else (
                    over & (c[:, 2] < t[:, 2] + HEIGHT) & (c[:, 2] > t[:, 2] - 0.05) & ~holding)
            u = np.where(here & done, stage + 1, u)
        return u

    def _potentials(self, s: dict):
        p = s["pos"]
        g, c, t = p["gripper"], p[CAN], p["trash_can"]
        q = s["grasp"]["gripper"][CAN]
        dist = _clean_v(np.maximum(-1.0, 1.0 - self.norm(g - c) / _safe_v(self.d0_dist)))
        place = _clean_v(np.maximum(-1.0, 1.0 - self.norm(c - t) / _safe_v(self.d0_place)))
        return dist, _clean_v(q), place, q > 0.5

    def __call__(self, s: dict, a: np.ndarray, s2: dict):
        u = self.u
        nu = self._advance(u, s2)
        dist, grasp, place, holding = self._potentials(s)
        dist2, grasp2, place2, holding2 = self._potentials(s2)
        place_gate = np.where(u < RELEASE, holding, (u == RELEASE) & (self.seen | holding))
        terms = {
            "dist": (u < TRANSPORT) * (dist2 - dist),
            "grasp": (u < RELEASE) * (grasp2 - grasp),
            "place": place_gate * (place2 - place),
        }
        self.seen = self.seen | holding2
        self.u = nu
        prev = self.prev if self.prev is not None else np.zeros_like(a)
        self.prev = a.copy()
        diff = a - prev
        penalties = {
            "residual": _clean_v(LAMBDA1 * np.sum(a * a, axis=1)),
            "smoothness": _clean_v(LAMBDA2 * np.sum(diff * diff, axis=1)),
            "action_delta": _clean_v(ACTION_DELTA * np.sum(np.abs(diff), axis=1)),
            "sign_flip": _clean_v(SIGN_FLIP * np.sum(a * prev < 0, axis=1)),
        }
        total = terms["dist"] + terms["grasp"] + terms["place"] + (self.PAID[nu] - self.PAID[u])
        for value in penalties.values():
            total = total - value
        return _clean_v(total), terms, penalties


class HandWrittenBatchTuned(HandWrittenBatch):
    """The batch reward as a numpy expert writes it: row norms without np.linalg.norm."""

    @staticmethod
    def norm(d: np.ndarray) -> np.ndarray:
        return np.sqrt(np.einsum("ij,ij->i", d, d))


# ---- data -------------------------------------------------------------------------------------


def make_batch(n: int, seed: int) -> tuple[dict, dict, dict, np.ndarray]:
    """(trigger, states, next states, residual actions) of n transitions near the scene."""
    rng = np.random.default_rng(seed)
    centers = {"gripper": (0.45, -0.30, 0.75), CAN: (0.60, 0.10, 0.43), "trash_can": (0.20, -0.55, 0.0)}

    def state(scale: float) -> dict:
        pos = {k: np.asarray(c) + rng.normal(0.0, scale, size=(n, 3)) for k, c in centers.items()}
        return {"pos": pos, "grasp": {"gripper": {CAN: rng.uniform(0.0, 1.0, size=n)}}}

    trigger = state(0.05)
    trigger["pos"][CAN][:, 2] = 0.43  # the fallen can lies on the table: the failure's filter holds
    s = state(0.05)
    s2 = {"pos": {k: v + rng.normal(0.0, 0.01, size=(n, 3)) for k, v in s["pos"].items()},
          "grasp": {"gripper": {CAN: np.clip(s["grasp"]["gripper"][CAN] + rng.normal(0, 0.1, n), 0, 1)}}}
    actions = rng.normal(0.0, 0.3, size=(n, ACTION_DIM))
    return trigger, s, s2, actions


def row(state: dict, i: int) -> dict:
    """Row i as an adapter gives one state: numpy 3-vectors and Python floats."""
    return {"pos": {k: v[i].copy() for k, v in state["pos"].items()},
            "grasp": {"gripper": {CAN: float(state["grasp"]["gripper"][CAN][i])}}}


# ---- timing -----------------------------------------------------------------------------------


def alternate(fns: dict, repeats: int) -> tuple[dict[str, float], dict[str, float]]:
    """(median, best) seconds per call of each fn, after one warm-up, calls interleaved A B A B.

    The best of the repeats is printed next to the median: on a shared machine the median
    carries the other processes' load, the best is closer to what the code itself costs.
    """
    for fn in fns.values():
        fn()
    samples: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            samples[name].append(time.perf_counter() - t0)
    return ({name: statistics.median(v) for name, v in samples.items()},
            {name: min(v) for name, v in samples.items()})


def profile(label: str, fn, top: int = 12) -> None:
    prof = cProfile.Profile()
    prof.enable()
    fn()
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(top)
    print(f"\n--- cProfile: {label} (top {top} by own time) ---")
    lines = out.getvalue().splitlines()
    start = next(i for i, line in enumerate(lines) if line.lstrip().startswith("ncalls"))
    print("\n".join(lines[start:start + top + 1]))


# ---- the four measurements --------------------------------------------------------------------


def bench_per_step(spec, steps: int, repeats: int, want_profile: bool) -> dict:
    trigger, s, s2, actions = make_batch(steps, seed=1)
    rows = [(row(s, i), actions[i], row(s2, i)) for i in range(steps)]
    trig = row(trigger, 0)
    reco = compile_descriptor(spec, DESCRIPTOR, trigger_state=trig)
    hand = HandWrittenStep()

    def run_reco():
        return [reco(a, u, b).total for a, u, b in rows]

    def run_hand():
        return [hand(a, u, b)[0] for a, u, b in rows]

    reco.reset(trig)
    hand.reset(trig)  # same action history on both sides for the comparison
    diff = max(abs(x - y) for x, y in zip(run_reco(), run_hand()))
    assert diff <= 1e-12, f"per-step rewards differ by {diff}"
    t, best = alternate({"reco": run_reco, "hand": run_hand}, repeats)
    if want_profile or t["reco"] > t["hand"]:
        profile("recospec per step", run_reco)
    return {"reco": t["reco"] / steps, "hand": t["hand"] / steps, "diff": diff,
            "best": best["hand"] / best["reco"]}


def bench_batched(spec, n: int, repeats: int, want_profile: bool) -> dict:
    trigger, s, s2, actions = make_batch(n, seed=2)
    reco = compile_descriptor(spec, DESCRIPTOR)
    hand, tuned = HandWrittenBatch(), HandWrittenBatchTuned()
    tuned.reset(trigger)
    t0 = time.perf_counter()
    reco.reset(trigger)
    reset_reco = time.perf_counter() - t0
    t0 = time.perf_counter()
    hand.reset(trigger)
    reset_hand = time.perf_counter() - t0
    r = reco(s, actions, s2).total
    diff = max(float(np.max(np.abs(r - h(s, actions, s2)[0]))) for h in (hand, tuned))
    assert diff <= 1e-12, f"batched rewards differ by {diff}"
    t, best = alternate({"reco": lambda: reco(s, actions, s2), "hand": lambda: hand(s, actions, s2),
                   "tuned": lambda: tuned(s, actions, s2)}, repeats)
    if want_profile or n / t["reco"] < 0.8 * n / t["hand"]:
        profile(f"recospec batched, {n:,} transitions", lambda: reco(s, actions, s2))
    return {"reco": n / t["reco"], "hand": n / t["hand"], "tuned": n / t["tuned"], "diff": diff,
            "best": best["hand"] / best["reco"], "best_tuned": best["tuned"] / best["reco"],
            "reset_reco": reset_reco, "reset_hand": reset_hand}


def accepted_examples() -> list[tuple[str, str]]:
    return [(task, p.read_text(encoding="utf-8"))
            for task in TASKS for p in sorted((EXAMPLES / task).glob("accepted_*.json"))]


def bench_compile(specs: dict, repeats: int) -> dict:
    per_check, per_build = [], []
    for task, text in accepted_examples():
        spec = specs[task]
        result = check(spec, text)
        assert result.accepted, text

        def do_check(spec=spec, text=text):
            check(spec, text)

        def do_build(spec=spec, plan=result.plan):
            CompiledReward(spec, plan)

        t, _ = alternate({"check": do_check, "build": do_build}, repeats)
        per_check.append(t["check"])
        per_build.append(t["build"])
    total = [a + b for a, b in zip(per_check, per_build)]
    return {"n": len(total), "check": statistics.median(per_check),
            "build": statistics.median(per_build), "median": statistics.median(total),
            "max": max(total)}


def descriptor_corpus(n: int) -> list[tuple[str, str]]:
    """n JSON strings cycled from every shipped-task example (accepted and rejected)."""
    base = []
    for task in TASKS:
        for p in sorted((EXAMPLES / task).glob("*.json")):
            base.append((task, p.read_bytes().decode("utf-8", "replace")))
    return [base[i % len(base)] for i in range(n)]


def bench_throughput(specs: dict, n: int, repeats: int) -> dict:
    corpus = [(specs[task], text) for task, text in descriptor_corpus(n)]
    accepted = sum(check(spec, text).accepted for spec, text in corpus)

    def run():
        for spec, text in corpus:
            check(spec, text)

    def run_unremembered():  # every descriptor new to the binding memo (compiler/binding_memo.py)
        for spec, text in corpus:
            BINDINGS.clear()
            check(spec, text)

    t = alternate({"check": run, "cold": run_unremembered}, repeats)[0]
    return {"n": n, "rate": n / t["check"], "per": t["check"] / n, "accepted": accepted,
            "cold": n / t["cold"]}


def bench_cold_start(runs: int) -> dict:
    path = EXAMPLES / "soda_can_disposal" / "accepted_fallen_can_on_table.json"

    # As an installed package runs: byte-code caches written (a warm-up run writes them), even
    # where the environment sets PYTHONDONTWRITEBYTECODE (then every run recompiles recospec).
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}

    def timed(argv: list[str]) -> float:
        t0 = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False,
                       env=env)
        return time.perf_counter() - t0

    cli_argv = [sys.executable, "-m", "recospec", "check", str(path)]
    timed(cli_argv)
    python = [timed([sys.executable, "-c", "pass"]) for _ in range(runs)]
    cli = [timed(cli_argv) for _ in range(runs)]
    return {"runs": runs, "cli": statistics.median(cli), "python": statistics.median(python)}


# ---- report -----------------------------------------------------------------------------------


def fmt_time(seconds: float) -> str:
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} µs"
    if seconds < 1:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds:.2f} s"


def fmt_rate(rate: float, unit: str) -> str:
    if rate >= 1e6:
        return f"{rate / 1e6:.2f} M {unit}/s"
    if rate >= 1e3:
        return f"{rate / 1e3:.1f} k {unit}/s"
    return f"{rate:.0f} {unit}/s"


def table(rows: list[tuple[str, ...]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, smaller inputs")
    parser.add_argument("--profile", action="store_true", help="print cProfile top entries")
    args = parser.parse_args(argv)
    quick = args.quick
    steps, n_batch, n_desc = (500, 100_000, 1_000) if quick else (5_000, 1_000_000, 10_000)
    repeats, cli_runs = (3, 3) if quick else (11, 9)

    specs = {task: spec_for(task) for task in TASKS}
    spec = specs["soda_can_disposal"]
    print(f"recospec benchmark{' (--quick)' if quick else ''}: python {sys.version.split()[0]}, "
          f"numpy {np.__version__}, median of {repeats} repeats")
    a = bench_per_step(spec, steps, repeats, args.profile)
    b = bench_batched(spec, n_batch, repeats, args.profile)
    c = bench_compile(specs, repeats)
    d = bench_throughput(specs, n_desc, max(3, repeats // 2))
    e = bench_cold_start(cli_runs)

    step_ratio = a["hand"] / a["reco"]
    batch_ratio = b["reco"] / b["hand"]

    def verdict(ok: bool, by: str) -> str:
        return "met" if ok else f"MISSED ({by})"

    rows = [
        ("measure", "recospec", "hand-written", "ratio", "goal"),
        (f"(a) per step, single states ({steps:,} steps)", fmt_time(a["reco"]), fmt_time(a["hand"]),
         f"recospec {step_ratio:.2f}x as fast (best {a['best']:.2f})", "no slower: " + verdict(step_ratio >= 1.0,
                                                                  f"{1 / step_ratio:.2f}x slower")),
        (f"(b) batched, {n_batch:,} transitions", fmt_rate(b["reco"], "tr"), fmt_rate(b["hand"], "tr"),
         f"{batch_ratio:.2f} of hand-written (best {b['best']:.2f})", ">= 0.8: " + verdict(batch_ratio >= 0.8,
                                                                       f"{batch_ratio:.2f}")),
        ("    vs. hand-written with einsum row norms", fmt_rate(b["reco"], "tr"),
         fmt_rate(b["tuned"], "tr"),
         f"{b['reco'] / b['tuned']:.2f} of hand-written (best {b['best_tuned']:.2f})",
         ">= 0.8: " + verdict(b["reco"] >= 0.8 * b["tuned"], f"{b['reco'] / b['tuned']:.2f}")),
        ("    batched reset (trigger measured)", fmt_time(b["reset_reco"]), fmt_time(b["reset_hand"]),
         f"{b['reset_reco'] / b['reset_hand']:.1f}x hand time", "-"),
        (f"(c) compile: check + CompiledReward ({c['n']} descriptors)", fmt_time(c["median"]), "-",
         f"max {fmt_time(c['max'])}", "-"),
        ("    of which check / CompiledReward", f"{fmt_time(c['check'])} / {fmt_time(c['build'])}",
         "-", "-", "-"),
        (f"(d) check throughput ({d['n']:,} JSON strings, {d['accepted']:,} accepted)",
         fmt_rate(d["rate"], "desc"), "-", f"{fmt_time(d['per'])} each",
         ">= 10k/s: " + verdict(d["rate"] >= 10_000, f"{d['rate'] / 1000:.1f}k/s")),
        ("    the same, binding memo cleared before every check", fmt_rate(d["cold"], "desc"), "-",
         "-", "-"),
        (f"    CLI cold start, python -m recospec check (median of {e['runs']})", fmt_time(e["cli"]),
         f"python -c pass: {fmt_time(e['python'])}", f"{e['cli'] - e['python']:.3f} s over bare python",
         "< 0.5 s: " + verdict(e["cli"] < 0.5, f"{e['cli']:.2f} s")),
    ]
    print()
    print(table(rows))
    print(f"\nsame rewards: per-step max |diff| {a['diff']:.1e}, batched max |diff| {b['diff']:.1e} "
          f"(asserted <= 1e-12 before timing)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
