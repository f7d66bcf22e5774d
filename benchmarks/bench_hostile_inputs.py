"""Large hostile inputs to ``recospec check``: how long a 64 MiB input takes (issue 14, class 11).

Run ``python benchmarks/bench_hostile_inputs.py`` (``--mib 4`` for a short run). Each input is
written to a temporary folder, then ``python -m recospec check FILE`` runs on it as a user
would (default output, to /dev/null) and the script prints its wall time, the CPU time the
command used (user + system: what it costs on a core of its own, whatever else the machine
runs), MiB/s of CPU time and the CPU time a 64 MiB input of that kind takes at that rate. The
goal from the issue: under a minute at 64 MiB.

Inputs (JSON Lines, one descriptor per line):

- ``examples``: the shipped example descriptors, repeated (many VLM replies repeat);
- ``distinct``: the same, but no two lines equal (each line's confidence is drawn anew and its
  entities shuffled), so nothing is checked or printed twice for free;
- ``near_miss``: descriptors of about 0.9 MiB each holding 76,000 distinct near-miss entity
  labels ("brocxoli"), each an ``unresolved_entity`` with a did-you-mean search;
- ``bad_fields``: descriptors of about 0.9 MiB with 40,000 unknown keys and 40,000 entities
  that are numbers (schema reasons by the tens of thousands).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import resource
import string
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "descriptors"
GOAL_S = 60.0


def _examples() -> list[dict]:
    out = []
    for path in sorted(EXAMPLES.rglob("*.json")):
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except ValueError:
            continue
        if isinstance(data, dict):
            out.append(data)
    return out


def _lines_examples(rng: random.Random, size: int):
    lines = [json.dumps(d) for d in _examples()]
    total = 0
    while total < size:
        for line in lines:
            yield line
            total += len(line) + 1


def _lines_distinct(rng: random.Random, size: int):
    examples = _examples()
    total = 0
    while total < size:
        for d in examples:
            d = dict(d)
            if isinstance(d.get("confidence"), (int, float)) and not isinstance(
                    d.get("confidence"), bool):
                d["confidence"] = round(rng.uniform(0.5, 1.0), 9)
            if isinstance(d.get("entities"), list):
                d["entities"] = rng.sample(d["entities"], len(d["entities"]))
            line = json.dumps(d)
            yield line
            total += len(line) + 1


def _near_misses(rng: random.Random, n: int) -> list[str]:
    words = ["broccoli", "carrot", "pumpkin", "gripper", "yellow_bowl", "red_dish"]
    seen: set[str] = set()
    while len(seen) < n:
        w = list(rng.choice(words))
        for _ in range(2):
            w[rng.randrange(len(w))] = rng.choice(string.ascii_lowercase)
        seen.add("".join(w) + str(len(seen) % 10))
    return sorted(seen)


def _lines_near_miss(rng: random.Random, size: int):
    total = 0
    while total < size:
        line = json.dumps({"task": "sorting_vegetables", "failure": "wrong_broccoli_receptacle",
                           "stage": "grasp", "entities": _near_misses(rng, 76_000),
                           "confidence": 0.9, "reward_mask": [0, 1, 1, 0]},
                          separators=(",", ":"))
        yield line
        total += len(line) + 1


def _lines_bad_fields(rng: random.Random, size: int):
    total = 0
    while total < size:
        d = {"task": "soda_can_disposal", "failure": "fallen can", "stage": "reach",
             "entities": [rng.randrange(10 ** 6) for _ in range(40_000)], "confidence": 0.9,
             "reward_mask": [1, 1, 1, 0]}
        d.update({f"k{i}": 0 for i in range(40_000)})
        line = json.dumps(d, separators=(",", ":"))
        yield line
        total += len(line) + 1


KINDS = {"examples": _lines_examples, "distinct": _lines_distinct,
         "near_miss": _lines_near_miss, "bad_fields": _lines_bad_fields}


def _write(path: Path, lines, size: int) -> int:
    written = 0
    with path.open("w", encoding="utf-8") as f:
        for line in lines:
            if written + len(line) + 1 > size:
                break
            f.write(line + "\n")
            written += len(line) + 1
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mib", type=float, default=64.0, help="input size (default 64)")
    parser.add_argument("--kinds", nargs="+", default=list(KINDS), choices=list(KINDS))
    parser.add_argument("--timeout", type=float, default=1800.0, help="per run, seconds")
    args = parser.parse_args()
    size = int(args.mib * 1024 * 1024)
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    print(f"{'input':<12} {'MiB':>7} {'lines':>8} {'wall s':>8} {'cpu s':>8} {'MiB/s':>7} "
          f"{'64 MiB s':>9}  goal (< {GOAL_S:.0f} s of CPU at 64 MiB)")
    with tempfile.TemporaryDirectory() as tmp:
        for kind in args.kinds:
            path = Path(tmp) / f"{kind}.jsonl"
            written = _write(path, KINDS[kind](random.Random(0), size), size)
            lines = sum(1 for _ in path.open(encoding="utf-8"))
            start = time.perf_counter()
            used = resource.getrusage(resource.RUSAGE_CHILDREN)
            with open(os.devnull, "w") as sink:
                done = subprocess.run([sys.executable, "-m", "recospec", "check", str(path)],
                                      stdout=sink, stderr=subprocess.PIPE, text=True, env=env,
                                      timeout=args.timeout, check=False)
            wall = time.perf_counter() - start
            now = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (now.ru_utime - used.ru_utime) + (now.ru_stime - used.ru_stime)
            mib = written / 2 ** 20
            rate = mib / cpu
            at64 = 64 / rate
            status = "met" if at64 < GOAL_S else "NOT met"
            print(f"{kind:<12} {mib:7.1f} {lines:8d} {wall:8.2f} {cpu:8.2f} {rate:7.2f} "
                  f"{at64:9.1f}  {status} (exit {done.returncode})", flush=True)
            if done.returncode not in (0, 1):
                print(done.stderr[-2000:], file=sys.stderr)


if __name__ == "__main__":
    main()
