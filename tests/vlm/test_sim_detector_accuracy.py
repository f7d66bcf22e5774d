"""The simulator-state detector's confusion model reproduces its per-task accuracies.

Three seeded resets per failure of each paper task (``observe_failure``, as detector-eval
does); on each state the exact detector must name the reset's failure, and the detector with
its confusion model on is asked 30 times. The share of correct answers must lie within three
binomial standard errors of the configured accuracy (``PAPER_ACCURACY``: 87.5 %, 86.8 %,
79.5 %). All draws are seeded, so the test is deterministic; the bound says the model is
calibrated, not that this run was lucky.
"""

from __future__ import annotations

import math

import pytest

pytest.importorskip("mujoco")
detector_module = pytest.importorskip("recospec.fetch.detector")

from recospec.lang.specindex import spec_for
from recospec.vlm.confusion import ConfusionMatrix, predicted_failure
from recospec.vlm.live import make_env, observe_failure

SEEDS = range(3)
ASKS = 30


def failure_states(task: str):
    decl = spec_for(task).tasks[task]
    env = make_env(task, frames=0)
    try:
        return decl, [(f.name, observe_failure(env, f.name, s, frames=0))
                      for f in decl.failures for s in SEEDS]
    finally:
        env.close()


@pytest.mark.parametrize("task", sorted(detector_module.PAPER_ACCURACY))
def test_confusion_model_accuracy_within_binomial_error(task):
    decl, states = failure_states(task)
    exact = detector_module.SimStateDetector(task, confusion=False, seed=0)
    assert [predicted_failure(decl, exact.detect(obs)) for _, obs in states] == \
        [failure for failure, _ in states]
    noisy = detector_module.SimStateDetector(task, confusion=True, seed=0)
    matrix = ConfusionMatrix.for_tasks([decl])
    for failure, obs in states:
        for _ in range(ASKS):
            matrix.add(task, failure, predicted_failure(decl, noisy.detect(obs)))
    summary = matrix.summary(task)
    n, p = summary["detections"], detector_module.PAPER_ACCURACY[task]
    assert n == len(states) * ASKS
    assert abs(summary["aggregate_accuracy"] - p) <= 3 * math.sqrt(p * (1 - p) / n)
    # every confusion stays inside the task's catalog: nothing lands in "none"
    assert summary["no_descriptor"] == 0
