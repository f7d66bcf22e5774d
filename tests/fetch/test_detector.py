"""The simulator-state failure detector: no failure at the nominal start or at success, labels as
a VLM writes them, distractors that never change the bindings, and a confusion model that
reproduces the paper's per-task accuracies (synthetic calls: its statistics, no simulation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import recospec
from recospec.compiler.vocabulary import vocabulary
from recospec.errors import UsageError
from recospec.fetch.detector import PAPER_ACCURACY, RELATED, ConfusionModel, SimStateDetector
from recospec.fetch.failures import FAILURES
from recospec.fetch.spec import failure_mask, task_decl, task_spec
from recospec.lang.labels import normalize_label
from recospec.ports import Detector, DetectorInput

TASKS = sorted(FAILURES)


def _inp(task, state, info=None):
    return DetectorInput(task, task_decl(task).instruction, state=state, info=info or {})


def _named(task: str, label: str) -> str:
    return vocabulary(task_decl(task)).failures[normalize_label(label)]


@pytest.mark.parametrize("task", TASKS)
def test_the_nominal_start_shows_no_failure(envs, task):
    detector = SimStateDetector(task)
    assert isinstance(detector, Detector)
    for seed in (0, 1):
        envs[task].reset(seed=seed)
        assert detector.detect(_inp(task, envs[task].task_state())) is None


@pytest.mark.parametrize("task", TASKS)
def test_scope_all_counts_objects_never_picked(envs, task):
    envs[task].reset(seed=0)
    finding = SimStateDetector(task, scope="all").classify(envs[task].task_state())
    assert finding is not None and finding.failure in FAILURES[task]


def test_a_solved_toolbox_shows_no_failure(envs):
    env = envs["toolbox_organization"]
    env.reset(seed=0, options={"failure": "unclosed_lid"})
    env.driver.set_hinge("toolbox_lid", 0.0)
    env.step(np.zeros(4))
    assert env.metrics_info()["success"]
    assert SimStateDetector("toolbox_organization").detect(
        _inp("toolbox_organization", env.task_state())) is None


@pytest.mark.parametrize("task", TASKS)
def test_descriptors_speak_like_a_vlm_and_carry_the_declared_mask(envs, task):
    env, detector = envs[task], SimStateDetector(task, seed=3)
    decl = task_decl(task)
    instance_names = {i for c in decl.classes for i in c.instances}
    for failure in FAILURES[task]:
        env.reset(seed=0, options={"failure": failure})
        d = detector.detect(_inp(task, env.task_state()))
        assert set(d) == {"task", "failure", "stage", "entities", "confidence", "reward_mask"}
        assert d["reward_mask"] == failure_mask(task, failure)
        assert decl.min_confidence <= d["confidence"] <= 1.0
        assert not instance_names & {e for e in d["entities"]}  # "can", never "can_2"
        stage = vocabulary(decl).stages[normalize_label(d["stage"])]
        assert stage in {s.name for s in decl.failure(failure).stages}


def test_labels_vary_in_case_and_alias_across_seeds(envs):
    env = envs["soda_can_disposal"]
    env.reset(seed=0, options={"failure": "fallen_can_on_table"})
    state = env.task_state()
    said = [SimStateDetector("soda_can_disposal", seed=s).detect(_inp("soda_can_disposal", state))
            for s in range(12)]
    failures = {d["failure"] for d in said}
    assert len(failures) > 3 and any(f != f.lower() for f in failures)
    assert len({d["entities"][1] for d in said}) > 2  # "can", "Soda can", "can of soda", ...


@pytest.mark.parametrize("task", TASKS)
def test_distractors_never_change_the_bindings(envs, task):
    env = envs[task]
    spec = task_spec(task)
    for failure in FAILURES[task]:
        env.reset(seed=1, options={"failure": failure})
        state = env.task_state()
        plain = SimStateDetector(task, seed=0, distractor_rate=0.0).detect(_inp(task, state))
        expected = recospec.check(spec, plain, trigger_state=state).bindings
        for seed in range(6):
            d = SimStateDetector(task, seed=seed, distractor_rate=1.0).detect(_inp(task, state))
            assert recospec.check(spec, d, trigger_state=state).bindings == expected


def test_bad_inputs_are_usage_errors():
    with pytest.raises(UsageError, match="expected a task"):
        SimStateDetector("bowl_stacking")
    with pytest.raises(UsageError, match="scope"):
        SimStateDetector("soda_can_disposal", scope="some")
    detector = SimStateDetector("soda_can_disposal")
    with pytest.raises(UsageError, match="state"):
        detector.detect(DetectorInput("soda_can_disposal", "", state=None))
    with pytest.raises(UsageError, match="toolbox_organization"):
        detector.detect(DetectorInput("toolbox_organization", "", state={}))
    with pytest.raises(UsageError, match="accuracy"):
        ConfusionModel("soda_can_disposal", accuracy=1.5)


# ---- the confusion model ---------------------------------------------------------------------

N_CALLS = 4000


def _within_binomial_error(hits: int, n: int, p: float, sigmas: float = 4.0) -> bool:
    return abs(hits / n - p) <= sigmas * math.sqrt(p * (1 - p) / n)


@pytest.mark.parametrize("task", TASKS)
def test_confusion_reproduces_the_papers_accuracy_within_binomial_error(task):
    model = ConfusionModel(task, seed=11)
    failures = sorted(RELATED[task])
    truth = [failures[i % len(failures)] for i in range(N_CALLS)]
    said = [model(f) for f in truth]
    hits = sum(s == t for s, t in zip(said, truth))
    assert _within_binomial_error(hits, N_CALLS, PAPER_ACCURACY[task])
    for s, t in zip(said, truth):  # mistakes stay among related failures of the same task
        assert s == t or s in RELATED[task][t]


def test_confusion_is_seeded():
    a = [ConfusionModel("toolbox_organization", seed=5)("dropped_box") for _ in range(50)]
    b = [ConfusionModel("toolbox_organization", seed=5)("dropped_box") for _ in range(50)]
    assert a == b


@pytest.mark.parametrize("task", TASKS)
def test_the_detector_with_confusion_keeps_the_accuracy_and_its_descriptors_compile(envs, task):
    env, spec, n = envs[task], task_spec(task), 600
    failure = min(FAILURES[task])
    env.reset(seed=0, options={"failure": failure})
    state = env.task_state()
    detector = SimStateDetector(task, confusion=True, seed=2)
    said = [detector.detect(_inp(task, state)) for _ in range(n)]
    hits = sum(_named(task, d["failure"]) == failure for d in said)
    assert _within_binomial_error(hits, n, PAPER_ACCURACY[task])
    for d in said[:60]:  # wrong or right, a detector's descriptor passes the static check
        assert recospec.check(spec, d).accepted


def test_reseed_restarts_every_draw_including_the_confusion_model(envs):
    task = "soda_can_disposal"
    env = envs[task]
    env.reset(seed=0, options={"failure": "fallen_can_on_table"})
    state = env.task_state()
    detector = SimStateDetector(task, confusion=True, seed=11)
    first = [detector.detect(_inp(task, state)) for _ in range(30)]
    for _ in range(7):  # another method made other queries meanwhile
        detector.detect(_inp(task, state))
    detector.reseed(11)
    assert [detector.detect(_inp(task, state)) for _ in range(30)] == first
    assert detector.confusion.rng is detector.rng
