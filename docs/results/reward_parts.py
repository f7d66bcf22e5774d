"""Print what a library's entries were paid for in training: each logged reward part, early and late.

    python docs/results/reward_parts.py LIBRARY TASK FAILURE [VARIANT ...]

For each variant (default M2 M3 M4) it reads every ``reco/`` scalar the entries of
TASK/FAILURE logged (``reco/total``, ``reco/penalty/*``, ``reco/term/*/...``,
``reco/stage_reward``: per-step means over each logging interval), averages each over the first
and the last tenth of that entry's points, and prints the mean over the variant's seeds as
``first -> last``. The sorting section of README.md reads it to say whether a rising episode
reward came from the recovery's terms or from smaller action penalties.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

from recospec.train import tb_events


def entry_points(seed_dir: Path) -> dict[str, list[tuple[int, float]]]:
    """Every reward part's (step, value) points in one entry's event files, in step order (a
    resumed run's repeated steps: the later value wins, as in recospec library curves)."""
    found: dict[str, list[tuple[int, float]]] = {}
    for path in sorted((seed_dir / "tb").rglob("events.out.tfevents.*")):
        for tag, points in tb_events.read_scalars(path, set(), private=True,
                                                  prefix="reco/").items():
            found.setdefault(tag, []).extend(points)
    return {tag: sorted(dict(points).items()) for tag, points in found.items()}


def early_late(points: list[tuple[int, float]]) -> tuple[float, float]:
    tenth = max(1, len(points) // 10)
    values = [v for _, v in points]
    return statistics.fmean(values[:tenth]), statistics.fmean(values[-tenth:])


def main(argv: list[str]) -> int:
    if len(argv) < 3:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    library, task, failure, *variants = argv
    for variant in variants or ["M2", "M3", "M4"]:
        seeds = sorted(Path(library, task, failure, variant).glob("seed-*"))
        per_tag: dict[str, list[tuple[float, float]]] = {}
        for seed_dir in seeds:
            for tag, points in entry_points(seed_dir).items():
                if points:
                    per_tag.setdefault(tag, []).append(early_late(points))
        cells = [f"{tag.removeprefix('reco/')} {statistics.fmean(a for a, _ in v):+.4f} -> "
                 f"{statistics.fmean(b for _, b in v):+.4f}" for tag, v in sorted(per_tag.items())
                 if not tag.endswith(("/delta", "/gate"))]
        print(f"{variant} ({len(seeds)} seeds): " + "; ".join(cells))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
