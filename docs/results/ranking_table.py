"""Print docs/results/ranking.md's table: every variant's ranking margin on the reference set.

    python docs/results/ranking_table.py [examples/ranking]

For each of the 12 paper failures it ranks the shipped traces (examples/ranking/<failure>/)
under M2, M3, M4 and the potential variant, with the spec's action penalties and without, and
prints one markdown row per failure: the margin (smallest recovering return minus the largest
other) and the behaviour that came closest. A positive margin is a variant that ranks.
"""

from __future__ import annotations

import sys
from pathlib import Path

from recospec.compiler.canonical import canonical_descriptor
from recospec.lang.specindex import load_task_spec
from recospec.reward.ranking import rank
from recospec.reward.trajectory import read_trajectory

VARIANTS = ["M2", "M3", "M4", "potential"]


def rows(root: Path):
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        paths = sorted(p for p in folder.iterdir() if p.suffix == ".npz")
        trajectories = [read_trajectory(p) for p in paths]
        task = str(trajectories[0].meta["task"])
        spec = load_task_spec(task)
        descriptor = canonical_descriptor(spec, task, folder.name)
        cells = []
        for penalties in (True, False):
            report = rank(spec, descriptor, trajectories, [p.name for p in paths],
                          variants=VARIANTS, penalties=penalties)
            for v in report.variants:
                cells.append(cell(report, v))
        yield task, folder.name, len(paths), cells


def cell(report, v) -> str:
    if v.margin is None:
        return "rejected"
    bad = [(r, b) for r, b, y in zip(v.returns, report.behaviours, report.recovering) if not y]
    rival = max(bad)[1]
    mark = "yes" if v.ranks else "**no**"
    return f"{mark} {v.margin:+.2f} ({rival})"


def main(argv: list[str]) -> int:
    root = Path(argv[0]) if argv else Path("examples/ranking")
    head = [f"{v} {p}" for p in ("pen.", "no pen.") for v in VARIANTS]
    print("| task | failure | traces | " + " | ".join(head) + " |")
    print("|---" * (3 + len(head)) + "|")
    totals = [0] * len(head)
    for task, failure, n, cells in rows(root):
        totals = [t + c.startswith("yes") for t, c in zip(totals, cells)]
        print(f"| {task} | {failure} | {n} | " + " | ".join(cells) + " |")
    print("| **ranks on** | | | " + " | ".join(f"**{t}/12**" for t in totals) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
