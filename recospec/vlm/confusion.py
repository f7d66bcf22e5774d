"""A detector's row-normalized failure confusion matrix, in the paper's style.

The paper's appendix figure ("VLM failure detector confusion matrix") has a row per true
failure mode, normalized over that row, a column per predicted failure mode, and a support
column with the number of occurrences behind each row. Predictions of task T are failures of
T only (the task is known from the instruction), so with several tasks the matrix is block
diagonal. recospec adds one column, ``none``: the detector gave no descriptor (it saw no
failure, the model failed, or its label is not in the task's vocabulary), which the paper's
matrix could not show.

Metrics, as the paper reports them: aggregate accuracy (correct / all), macro accuracy (the
mean of the per-row accuracies) and the class-wise standard deviation of the row accuracies
(population standard deviation, in percentage points when printed).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from recospec.errors import UsageError
from recospec.lang.labels import normalize_label

NONE = "none"


@dataclass(frozen=True)
class Row:
    task: str
    failure: str


@dataclass
class ConfusionMatrix:
    """Counts of (true failure, predicted column); rows and columns fixed up front."""

    rows: tuple[Row, ...]
    counts: dict[tuple[int, str], int] = field(default_factory=dict)

    def __post_init__(self):
        names = [r.failure for r in self.rows]
        clash = {n for n in names if names.count(n) > 1}
        # a failure name two tasks share is shown as task:failure, so columns stay distinct
        self.labels = tuple(f"{r.task}:{r.failure}" if r.failure in clash else r.failure
                            for r in self.rows)
        self.columns = (*self.labels, NONE)
        self._index = {r: i for i, r in enumerate(self.rows)}

    @classmethod
    def for_tasks(cls, tasks: Sequence[Any]) -> ConfusionMatrix:
        """One row per failure of each task (IR ``TaskDecl``), in catalog order."""
        return cls(tuple(Row(t.name, f.name) for t in tasks for f in t.failures))

    def add(self, task: str, true: str, predicted: str | None) -> None:
        """Count one detection; ``predicted`` None means no usable descriptor."""
        i = self._index.get(Row(task, true))
        if i is None:
            raise UsageError(f"expected a failure of the matrix's rows, found {task}:{true}")
        column = NONE
        if predicted is not None:
            j = self._index.get(Row(task, predicted))
            column = self.labels[j] if j is not None else NONE
        self.counts[(i, column)] = self.counts.get((i, column), 0) + 1

    def count(self, i: int, column: str) -> int:
        return self.counts.get((i, column), 0)

    def support(self, i: int) -> int:
        return sum(self.count(i, c) for c in self.columns)

    def rates(self) -> list[list[float]]:
        """Row-normalized: each row sums to 1 (a row with no support is all zeros)."""
        out = []
        for i in range(len(self.rows)):
            n = self.support(i)
            out.append([self.count(i, c) / n if n else 0.0 for c in self.columns])
        return out

    def row_accuracy(self, i: int) -> float | None:
        n = self.support(i)
        return self.count(i, self.labels[i]) / n if n else None

    def summary(self, task: str | None = None) -> dict[str, Any]:
        """Aggregate and macro accuracy and the class-wise std, over ``task``'s rows or all."""
        idx = [i for i, r in enumerate(self.rows) if task is None or r.task == task]
        supported = [i for i in idx if self.support(i)]
        total = sum(self.support(i) for i in idx)
        correct = sum(self.count(i, self.labels[i]) for i in idx)
        accs = [self.row_accuracy(i) for i in supported]
        macro = sum(accs) / len(accs) if accs else None
        std = math.sqrt(sum((a - macro) ** 2 for a in accs) / len(accs)) if accs else None
        return {"task": task, "detections": total, "correct": correct,
                "aggregate_accuracy": correct / total if total else None,
                "macro_accuracy": macro, "classwise_std": std,
                "no_descriptor": sum(self.count(i, NONE) for i in idx)}

    # ---- output ---------------------------------------------------------------------------

    def to_csv(self, *, normalized: bool = True) -> str:
        """``task, true_failure, <each column>, support``: rates (or counts) per row."""
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(["task", "true_failure", *self.columns, "support"])
        rates = self.rates()
        for i, row in enumerate(self.rows):
            cells = ([f"{v:.4f}" for v in rates[i]] if normalized
                     else [str(self.count(i, c)) for c in self.columns])
            writer.writerow([row.task, self.labels[i], *cells, self.support(i)])
        return out.getvalue()

    def write_png(self, path, title: str = "Failure detector confusion matrix") -> None:
        """The paper's figure: a heatmap of the rates, percentages in the cells, support at right."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        rates = np.array(self.rates())
        n_rows, n_cols = rates.shape
        fig_w = 2.5 + 0.75 * (n_cols + 1)
        fig_h = 1.8 + 0.5 * n_rows
        fig, ax = plt.subplots(figsize=(fig_w, fig_h))
        im = ax.imshow(rates, cmap="Blues", vmin=0.0, vmax=1.0, aspect="auto")
        for i in range(n_rows):
            for j in range(n_cols):
                value = rates[i, j]
                if value > 0 or j == i:
                    ax.text(j, i, f"{100 * value:.0f}", ha="center", va="center", fontsize=8,
                            color="white" if value > 0.6 else "black")
            ax.text(n_cols - 0.3, i, str(self.support(i)), ha="left", va="center", fontsize=8)
        ax.text(n_cols - 0.3, -0.75, "support", ha="left", va="center", fontsize=8)
        ax.set_xticks(range(n_cols), [_pretty(c) for c in self.columns], rotation=45,
                      ha="right", fontsize=8)
        ax.set_yticks(range(n_rows), [_pretty(c) for c in self.labels], fontsize=8)
        ax.set_xlabel("predicted failure")
        ax.set_ylabel("true failure")
        for k in range(1, n_rows):  # task groups
            if self.rows[k].task != self.rows[k - 1].task:
                ax.axhline(k - 0.5, color="0.3", lw=0.8)
                ax.axvline(k - 0.5, color="0.3", lw=0.8)
        s = self.summary()
        if s["aggregate_accuracy"] is not None:
            title += (f"\naggregate {100 * s['aggregate_accuracy']:.1f}%, macro "
                      f"{100 * s['macro_accuracy']:.1f}%, std {100 * s['classwise_std']:.1f} pp")
        ax.set_title(title, fontsize=9)
        fig.colorbar(im, ax=ax, fraction=0.04, pad=0.12, label="row-normalized rate")
        fig.tight_layout()
        fig.savefig(path, dpi=150)
        plt.close(fig)


def _pretty(label: str) -> str:
    return label.replace("_", " ")


def predicted_failure(task, descriptor: Mapping[str, Any] | None) -> str | None:
    """The canonical failure a descriptor names for ``task`` (IR), or None if none or unknown."""
    if descriptor is None:
        return None
    label = descriptor.get("failure") if isinstance(descriptor, Mapping) else None
    if not isinstance(label, str):
        return None
    from recospec.compiler.vocabulary import vocabulary

    return vocabulary(task).failures.get(normalize_label(label))
