"""Evaluation results as the paper reports them: success rate, binomial SE, Q-score.

Rows are pooled per (task, method): every trial of every seed of that method counts once, so
the binomial standard error ``sqrt(p (1 - p) / n)`` is over all of them. Written as CSV (one
row per task, method and failure, plus the pooled rows with failure ``all``), Markdown in the
layout of the paper's tables (Task, Method, Trials, Success rate, Q-score), and a PNG in the
style of its Figure 4: bars for success with binomial-SE error bars, black diamonds for Q-score.
"""

from __future__ import annotations

import csv
import math
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

METHODS = ("M1", "M2", "M3", "M4", "potential")


@dataclass(frozen=True)
class TrialResult:
    task: str
    method: str
    seed: int | None  # the library seed (None for M1: no residual)
    failure: str
    trial: int
    env_seed: int
    success: bool
    qscore: float
    steps: int
    active_steps: int  # steps with beta = 1
    detected: str  # the categories the dispatcher saw, in order, "|"-joined
    learner: str


@dataclass(frozen=True)
class Summary:
    task: str
    method: str
    failure: str
    trials: int
    successes: int
    qscore: float
    learner: str
    seeds: str
    seed_rates: tuple[float, ...] = ()  # the success rate of each library seed's trials

    @property
    def success_rate(self) -> float:
        return self.successes / self.trials if self.trials else float("nan")

    @property
    def se(self) -> float:
        """Binomial standard error of the success rate."""
        if not self.trials:
            return float("nan")
        p = self.success_rate
        return math.sqrt(p * (1.0 - p) / self.trials)

    @property
    def seed_se(self) -> float:
        """Standard error of the mean of the per-seed success rates (NaN below two seeds).

        The binomial SE treats every trial as independent; the trials of one seed share one
        policy, and seeds' policies differ a lot, so this is the figure to compare methods by."""
        k = len(self.seed_rates)
        if k < 2:
            return float("nan")
        return statistics.stdev(self.seed_rates) / math.sqrt(k)


def _method_order(method: str) -> int:
    return METHODS.index(method) if method in METHODS else len(METHODS)


def summarize(results: Iterable[TrialResult]) -> list[Summary]:
    """Pooled rows per (task, method, failure) and per (task, method) with failure ``all``."""
    groups: dict[tuple[str, str, str], list[TrialResult]] = {}
    for r in results:
        groups.setdefault((r.task, r.method, r.failure), []).append(r)
        groups.setdefault((r.task, r.method, "all"), []).append(r)
    out = []
    for (task, method, failure), rows in groups.items():
        seeds = sorted({r.seed for r in rows if r.seed is not None})
        learners = sorted({r.learner for r in rows})
        per_seed = [[r.success for r in rows if r.seed == seed] for seed in seeds]
        out.append(Summary(task, method, failure, len(rows), sum(r.success for r in rows),
                           sum(r.qscore for r in rows) / len(rows), "+".join(learners),
                           " ".join(map(str, seeds)) or "-",
                           tuple(sum(x) / len(x) for x in per_seed)))
    return sorted(out, key=lambda s: (s.task, s.failure != "all", s.failure,
                                      _method_order(s.method)))


def write_trials_csv(results: Sequence[TrialResult], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = list(TrialResult.__dataclass_fields__)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        for r in results:
            writer.writerow(asdict(r))


def write_csv(summaries: Sequence[Summary], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["task", "method", "failure", "trials", "successes", "success_rate",
                         "binomial_se", "qscore", "learner", "seeds", "seed_se"])
        for s in summaries:
            writer.writerow([s.task, s.method, s.failure, s.trials, s.successes,
                             f"{s.success_rate:.4f}", f"{s.se:.4f}", f"{s.qscore:.4f}",
                             s.learner, s.seeds, _fixed(s.seed_se, 4)])


def _fixed(x: float, digits: int) -> str:
    return "-" if math.isnan(x) else f"{x:.{digits}f}"


def markdown(summaries: Sequence[Summary]) -> str:
    """The paper's table layout, pooled rows first, then one table per failure."""
    lines = ["| Task | Method | Trials | Success rate | Binomial SE | SE across seeds | Q-score "
             "| Learner | Seeds |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for s in (s for s in summaries if s.failure == "all"):
        lines.append(f"| {s.task} | {s.method} | {s.trials} | {s.success_rate:.2f} | "
                     f"{s.se:.2f} | {_fixed(s.seed_se, 2)} | {s.qscore:.2f} | {s.learner} | "
                     f"{s.seeds} |")
    per = [s for s in summaries if s.failure != "all"]
    if per:
        lines += ["", "Per failure (trials start in that failure's state):", "",
                  "| Task | Failure | Method | Trials | Success rate | Binomial SE | Q-score |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for s in per:
            lines.append(f"| {s.task} | {s.failure} | {s.method} | {s.trials} | "
                         f"{s.success_rate:.2f} | {s.se:.2f} | {s.qscore:.2f} |")
    return "\n".join(lines) + "\n"


def plot(summaries: Sequence[Summary], path: Path, title: str = "") -> None:
    """Figure 4 style: success bars with binomial-SE error bars, black diamonds for Q-score."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pooled = [s for s in summaries if s.failure == "all"]
    tasks = sorted({s.task for s in pooled})
    methods = sorted({s.method for s in pooled}, key=_method_order)
    fig, axes = plt.subplots(1, len(tasks), figsize=(3.2 + 1.1 * len(methods) * len(tasks), 3.4),
                             squeeze=False)
    colours = dict(zip(METHODS, ["#9e9e9e", "#6baed6", "#fd8d3c", "#31a354", "#756bb1"]))
    for ax, task in zip(axes[0], tasks):
        rows = {s.method: s for s in pooled if s.task == task}
        xs = range(len(methods))
        rates = [rows[m].success_rate if m in rows else 0.0 for m in methods]
        errs = [rows[m].se if m in rows else 0.0 for m in methods]
        qs = [rows[m].qscore if m in rows else float("nan") for m in methods]
        ax.bar(xs, rates, yerr=errs, capsize=4, color=[colours.get(m, "#bdbdbd") for m in methods],
               edgecolor="black", linewidth=0.6, label="success rate")
        ax.plot(list(xs), qs, linestyle="none", marker="D", color="black", markersize=6,
                label="Q-score")
        ax.set_xticks(list(xs), methods)
        ax.set_ylim(0, 1.05)
        ax.set_title(task.replace("_", " "))
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("success rate / Q-score")
    axes[0][-1].legend(loc="upper right", fontsize=8, framealpha=0.8)
    save_figure(fig, path, title, dpi=150)


def save_figure(fig, path: Path, title: str = "", *, dpi: int = 150) -> None:
    """Title, tight layout, write (creating the folder), and free the figure."""
    import matplotlib.pyplot as plt

    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
