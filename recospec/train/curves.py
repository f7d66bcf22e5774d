"""Training curves read back from the library: what each variant learned, step by step.

A final evaluation says where a policy ended up; the curves say whether the reward taught it
anything on the way. Every entry's TensorBoard log (``tb/``, written by
:class:`~recospec.train.callbacks.RewardTermsCallback`) holds, per rollout, the mean of
``episode/success``, ``episode/qscore`` and ``episode/qscore_gain`` over the training episodes
that ended in it. This module reads those scalars (tensorboard's own ``Event`` protobuf, on
bytes read through recospec.safeio: recospec/train/tb_events.py), averages them per entry into
bins of env steps, then across seeds per (failure, variant), and writes a CSV and a PNG.
Entries without logs are reported, not guessed.
"""

from __future__ import annotations

import csv
import math
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from recospec.errors import UsageError
from recospec.train.library import Entry, PolicyLibrary
from recospec.train.report import save_figure

TAGS = ("episode/success", "episode/qscore_gain", "episode/qscore")
VARIANT_ORDER = ("M2", "M3", "M4", "potential")


@dataclass(frozen=True)
class CurvePoint:
    """The mean of one tag over the seeds of (failure, variant), in the bin ending at ``step``."""

    task: str
    failure: str
    variant: str
    learner: str
    tag: str
    step: int
    mean: float
    sd: float  # across seeds (0 with one seed)
    seeds: int


def read_scalars(entry: Entry, tags: Sequence[str] = TAGS) -> dict[str, list[tuple[int, float]]]:
    """Every (step, value) of ``tags`` in the entry's event files, in step order (each file read
    through recospec.safeio: recospec/train/tb_events.py)."""
    from recospec.train import tb_events

    out: dict[str, list[tuple[int, float]]] = {t: [] for t in tags}
    for events in sorted((entry.path / "tb").rglob("events.out.tfevents.*")):
        found = tb_events.read_scalars(events, set(tags), private=not entry.trusted)
        for tag in tags:
            out[tag] += found[tag]
    for tag in tags:
        # a resumed run writes a second file that may repeat steps; the later value wins
        out[tag] = sorted(dict(out[tag]).items())
    return out


def binned(points: Iterable[tuple[int, float]], bin_steps: int) -> dict[int, float]:
    """Mean value per bin of ``bin_steps`` env steps, keyed by the bin's last step."""
    sums: dict[int, list[float]] = {}
    for step, value in points:
        if math.isfinite(value):
            end = max(1, math.ceil(step / bin_steps)) * bin_steps
            sums.setdefault(end, []).append(value)
    return {end: sum(v) / len(v) for end, v in sorted(sums.items())}


def collect(library: PolicyLibrary, task: str, *, bin_steps: int = 8192,
            tags: Sequence[str] = TAGS) -> tuple[list[CurvePoint], list[str]]:
    """The curves of every entry of ``task``, and the entries that had no logs to read."""
    if bin_steps <= 0:
        raise UsageError(f"expected --bin > 0 env steps, found {bin_steps}")
    per_group: dict[tuple[str, str, str, str], dict[int, list[float]]] = {}
    missing: list[str] = []
    entries = [e for e in library.entries() if e.key.task == task]
    if not entries:
        raise UsageError(f"expected trained entries of task '{task}' in {library.root}, found none")
    for entry in entries:
        scalars = read_scalars(entry, tags)
        if not any(scalars.values()):
            missing.append(entry.key.label())
            continue
        for tag, points in scalars.items():
            group = per_group.setdefault((entry.key.failure, entry.key.variant, entry.learner, tag), {})
            for end, value in binned(points, bin_steps).items():
                group.setdefault(end, []).append(value)
    out = []
    for (failure, variant, learner, tag), bins in per_group.items():
        for end, values in sorted(bins.items()):
            sd = statistics.stdev(values) if len(values) > 1 else 0.0
            out.append(CurvePoint(task, failure, variant, learner, tag, end,
                                  sum(values) / len(values), sd, len(values)))
    out.sort(key=lambda p: (p.failure, _variant_rank(p.variant), _tag_rank(p.tag), p.step))
    return out, missing


def final_means(points: Sequence[CurvePoint], fraction: float = 0.2) -> list[CurvePoint]:
    """Per (failure, variant, tag): the mean over the last ``fraction`` of the bins."""
    groups: dict[tuple, list[CurvePoint]] = {}
    for p in points:
        groups.setdefault((p.failure, p.variant, p.learner, p.tag), []).append(p)
    out = []
    for rows in groups.values():
        tail = rows[-max(1, round(len(rows) * fraction)):]
        out.append(CurvePoint(rows[0].task, rows[0].failure, rows[0].variant, rows[0].learner,
                              rows[0].tag, tail[-1].step, sum(r.mean for r in tail) / len(tail),
                              sum(r.sd for r in tail) / len(tail), min(r.seeds for r in tail)))
    out.sort(key=lambda p: (p.failure, _tag_rank(p.tag), _variant_rank(p.variant)))
    return out


def write_csv(points: Sequence[CurvePoint], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["task", "failure", "variant", "learner", "tag", "step", "mean", "sd", "seeds"])
        for p in points:
            w.writerow([p.task, p.failure, p.variant, p.learner, p.tag, p.step,
                        f"{p.mean:.4f}", f"{p.sd:.4f}", p.seeds])


def markdown(finals: Sequence[CurvePoint]) -> str:
    """The last bins' means as a table: one row per (failure, variant), one column per tag."""
    tags = list(dict.fromkeys(p.tag for p in finals))
    rows: dict[tuple[str, str, str], dict[str, CurvePoint]] = {}
    for p in finals:
        rows.setdefault((p.failure, p.variant, p.learner), {})[p.tag] = p
    head = "| Failure | Variant | Learner | Seeds | " + " | ".join(tags) + " |"
    lines = [head, "|" + " --- |" * (4 + len(tags))]
    for (failure, variant, learner), by_tag in sorted(rows.items(),
                                                     key=lambda kv: (kv[0][0], _variant_rank(kv[0][1]))):
        seeds = min(p.seeds for p in by_tag.values())
        cells = [f"{by_tag[t].mean:.2f} ± {by_tag[t].sd:.2f}" if t in by_tag else "-" for t in tags]
        lines.append(f"| {failure} | {variant} | {learner} | {seeds} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(points: Sequence[CurvePoint], path: Path, title: str = "") -> None:
    """One panel per (tag, failure): a line per variant (mean over seeds), a band of +-1 sd."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tags = list(dict.fromkeys(p.tag for p in points))
    failures = sorted({p.failure for p in points})
    if not tags or not failures:
        raise UsageError("expected training curves to plot, found none")
    colours = {"M2": "#6baed6", "M3": "#fd8d3c", "M4": "#31a354", "potential": "#756bb1"}
    fig, axes = plt.subplots(len(tags), len(failures), figsize=(4.2 * len(failures), 2.6 * len(tags)),
                             squeeze=False, sharex=True)
    for i, tag in enumerate(tags):
        for j, failure in enumerate(failures):
            ax = axes[i][j]
            for variant in sorted({p.variant for p in points}, key=_variant_rank):
                rows = [p for p in points if (p.tag, p.failure, p.variant) == (tag, failure, variant)]
                if not rows:
                    continue
                xs = [p.step for p in rows]
                ys = [p.mean for p in rows]
                colour = colours.get(variant, "#636363")
                ax.plot(xs, ys, color=colour, label=f"{variant} ({rows[0].seeds} seeds)")
                ax.fill_between(xs, [p.mean - p.sd for p in rows], [p.mean + p.sd for p in rows],
                                color=colour, alpha=0.15, linewidth=0)
            if i == 0:
                ax.set_title(failure.replace("_", " "), fontsize=9)
            if j == 0:
                ax.set_ylabel(tag.split("/")[-1].replace("_", " "))
            ax.grid(alpha=0.3)
    from matplotlib.ticker import FuncFormatter

    thousands = FuncFormatter(lambda x, _: f"{x / 1000:g}k" if x else "0")
    for ax in axes[-1]:
        ax.set_xlabel("env steps")
        ax.xaxis.set_major_formatter(thousands)
    axes[0][-1].legend(fontsize=7, loc="best", framealpha=0.8)
    save_figure(fig, path, title, dpi=130)


def _variant_rank(variant: str) -> int:
    return VARIANT_ORDER.index(variant) if variant in VARIANT_ORDER else len(VARIANT_ORDER)


def _tag_rank(tag: str) -> int:
    return TAGS.index(tag) if tag in TAGS else len(TAGS)
