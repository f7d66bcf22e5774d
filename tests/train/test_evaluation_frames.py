"""`recospec evaluate` gives image-reading detectors (the VLM) the env's recent frames."""

from __future__ import annotations

import numpy as np

from recospec.lang.specindex import spec_for as spec_of
from recospec.reward.metrics import TaskMetrics
from recospec.train.dispatcher import Dispatcher
from recospec.train.evaluation import run_trial
from recospec.train.trainer import make_task_env, scripted_base
from recospec.vlm.frames import FrameHistory


class _LooksAtFrames:
    needs_frames = True

    def __init__(self):
        self.seen: list[int] = []

    def detect(self, observation):
        self.seen.append(len(observation.frames))
        assert all(f.ndim == 3 and f.dtype == np.uint8 for f in observation.frames)
        # no failure reported: the base keeps acting


def test_run_trial_passes_frames_to_a_detector_that_needs_them():
    spec = spec_of("soda_can_disposal")
    decl = spec.tasks["soda_can_disposal"]
    env = make_task_env("soda_can_disposal", 20, render_mode="rgb_array")
    detector = _LooksAtFrames()
    run_trial(env, scripted_base(env.unwrapped), TaskMetrics(spec, decl.name),
              Dispatcher(decl, {}, 0.5, interval=4), detector, decl, "fallen_can_on_table",
              0, horizon=12, frames=FrameHistory(size=5, interval=4))
    env.close()
    assert detector.seen and detector.seen[-1] >= 2  # frames accumulate between queries
