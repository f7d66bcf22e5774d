"""What recovery is within reach from each failure state: the base alone, a bounded oracle
residual, the hand-written recovery with full authority. No learning is involved.

Each trial is a ``recospec evaluate`` trial (:func:`recospec.train.evaluation.failure_reset`
from env seed ``seed0 + i``, the frozen base acting every step, the trial ending when the task's
success predicate holds or at the horizon; success and Q-score from the spec's
:class:`~recospec.reward.metrics.TaskMetrics`) with one of these controllers:

- ``base``: the base alone (M1 from the failure state).
- ``oracle``: the base plus the oracle residual (:class:`recospec.fetch.oracle.OracleResidual`)
  composed by :func:`recospec.train.residual.compose_action` with beta = 1 throughout, exactly
  as :class:`~recospec.train.env.ResidualRecoveryEnv` composes a residual in training.
- ``recovery``: :class:`recospec.fetch.recovery.ScriptedRecovery` in place of the base (full
  authority, driven by the roles the compiled M4 reward settles on the trigger state) until it
  is done; then the closed-loop base finishes the task from where it left it.
- ``oracle_dispatched``: the oracle residual behind the deployment rule of ``recospec
  evaluate`` (:class:`recospec.train.dispatcher.Dispatcher` with the exact simulator-state
  detector asked every ``interval`` steps): beta = 1 only while the detector reports the
  failure.

``fixed`` records whether the failure itself was repaired by the end (the failed object in its
goal receptacle, or the lid within the spec's closed tolerance), which task success also needs.
``examples/residual_ceiling.py`` runs this over many scenes and writes docs/results/ceiling.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from recospec.errors import UsageError
from recospec.ports import DetectorInput
from recospec.train.descriptors import compile_reward
from recospec.train.evaluation import failure_reset
from recospec.train.residual import ResidualScales, compose_action

CONTROLLERS = ("base", "oracle", "recovery", "oracle_dispatched")
LID_CLOSED_TOLERANCE = 0.1  # rad: the spec's closed(toolbox_lid) tolerance


@dataclass(frozen=True)
class Outcome:
    success: bool  # the task's success predicate, as recospec evaluate judges a trial
    fixed: bool  # the failure itself repaired at the end
    qscore: float
    steps: int
    seed: int  # the env seed the trial ran on (a substitute where the first did not settle)


class _Switch:
    """What the dispatcher switches on: the residual itself comes from the oracle."""

    def act(self, latent):  # pragma: no cover - never called, the trial composes the action
        raise NotImplementedError


class CeilingTrials:
    """Trials of one task's failures with one env, spec and set of residual scales."""

    def __init__(self, task: str, horizon: int, *, xyz_scale: float = 0.25,
                 gripper_scale: float = 0.5, interval: int = 10):
        from recospec.reward.metrics import TaskMetrics
        from recospec.train.trainer import load_task_spec, make_task_env

        if horizon < 1 or interval < 1:
            raise UsageError(f"expected a horizon and an interval >= 1, found {horizon}, "
                             f"{interval}")
        self.task, self.horizon, self.interval = task, int(horizon), int(interval)
        self.spec = load_task_spec(task)
        self.decl = self.spec.tasks[task]
        self.metrics = TaskMetrics(self.spec, task)
        self.env = make_task_env(task, self.horizon)
        self.scales = ResidualScales.for_space(self.env.action_space, xyz_scale,
                                               gripper_scale).array()
        self._low = self.env.action_space.low.astype(np.float64)
        self._high = self.env.action_space.high.astype(np.float64)

    def close(self) -> None:
        self.env.close()

    def run(self, failure: str, controller: str, env_seed: int) -> Outcome:
        from recospec.fetch.base_policy import ScriptedBasePolicy
        from recospec.fetch.oracle import OracleResidual
        from recospec.fetch.recovery import ScriptedRecovery

        if controller not in CONTROLLERS:
            raise UsageError(f"expected a controller in {', '.join(CONTROLLERS)}, found "
                             f"{controller!r}")
        env, unwrapped = self.env, self.env.unwrapped
        obs, info, seed = failure_reset(env, failure, env_seed)
        base = ScriptedBasePolicy(self.task, rates={})
        base.reset(seed=seed, info=info)
        oracle = OracleResidual(base, self.scales)
        recovery = dispatcher = None
        if controller == "recovery":
            reward = compile_reward(self.spec, self.task, failure, "M4")
            reward.reset(unwrapped.task_state())  # settles the roles the recovery acts on
            recovery = ScriptedRecovery(self.task, failure, reward.bindings[0])
        elif controller == "oracle_dispatched":
            dispatcher = self._dispatcher(failure, seed, info)
        steps = 0
        for t in range(self.horizon):
            a_b, _ = base.act(obs)  # every step: the base keeps its closed loop in step
            if controller == "oracle":
                action = compose_action(a_b, oracle.residual(obs, a_b), 1, self.scales,
                                        self._low, self._high)
            elif controller == "oracle_dispatched":
                beta = dispatcher.step(t).beta
                action = compose_action(a_b, oracle.residual(obs, a_b) if beta else None, beta,
                                        self.scales, self._low, self._high)
            elif recovery is not None and not recovery.done:
                action = np.clip(recovery.act(obs)[0], self._low, self._high)
            else:
                action = np.clip(a_b, self._low, self._high)
            obs, _, terminated, _, _ = env.step(np.asarray(action, dtype=np.float32))
            steps = t + 1
            if self.metrics.success(unwrapped.task_state()) or terminated:
                break
        state = unwrapped.task_state()
        return Outcome(bool(self.metrics.success(state)), self._fixed(obs, info),
                       float(self.metrics.qscore(state)), steps, seed)

    def _dispatcher(self, failure: str, seed: int, info):
        from recospec.fetch.detector import SimStateDetector
        from recospec.train.dispatcher import Dispatcher

        detector = SimStateDetector(self.task, confusion=False, seed=seed)
        threshold = float(self.decl.min_confidence or 0.5)
        inner = Dispatcher(self.decl, {failure: _Switch()}, threshold, self.interval)
        unwrapped = self.env.unwrapped

        def ask():
            return detector.detect(DetectorInput(self.task, self.decl.instruction or "",
                                                 state=unwrapped.task_state(), info=info))

        class _Bound:
            def step(self, t):
                return inner.step(t, ask)

        inner.reset()
        return _Bound()

    def _fixed(self, obs, info) -> bool:
        from recospec.fetch.observation import ObsView
        from recospec.fetch.weakness import inside

        unwrapped = self.env.unwrapped
        view = ObsView(unwrapped.obs_slices, obs)
        obj = info.get("object")
        if obj in unwrapped.task.hinges:
            return abs(view.angle(obj)) < LID_CLOSED_TOLERANCE
        return inside(unwrapped.task, unwrapped.task.goals[obj], view.pos(obj))
