"""The closed-loop base and its weaknesses (issue 12): it re-plans from what it sees, each
failure's state meets a weakness that makes the base alone fail, and the bounded oracle residual
(Eq. 1, the trainer's composition) repairs the failure from the same scenes.

The scenes are seeds 0 and 1; docs/results/ceiling.md measures the same on 40 held-out scenes
per failure with the whole task's success. Here "repaired" is the failure's own condition (the
failed object in its goal receptacle, or the lid shut), within a horizon a little longer than the
oracle needs, which keeps the test short.
"""

from __future__ import annotations

import numpy as np
import pytest

from recospec.fetch import weakness as W
from recospec.fetch.base_policy import ScriptedBasePolicy
from recospec.fetch.failures import FAILURES
from recospec.fetch.observation import ObsView
from recospec.fetch.oracle import OracleResidual
from recospec.train.residual import ResidualScales, compose_action

CASES = [(task, failure) for task in sorted(FAILURES) for failure in FAILURES[task]]
#: Steps within which the oracle repairs each kind of failure on these scenes (it needs at most
#: ~110 from the floor beside the toolbox, where the way there goes round the open lid).
HORIZON = {"sorting_vegetables": 120, "soda_can_disposal": 120, "toolbox_organization": 130}
SCALES = ResidualScales.fetch().array()
#: Seed 1 of wrong_pumpkin_receptacle puts the pumpkin against the dish wall, diagonally: the
#: fingers land on the rim whoever steers them, as in some held-out scenes of ceiling.md.
SEEDS = {"wrong_pumpkin_receptacle": (0, 2)}


def _repaired(env, view: ObsView, obj: str) -> bool:
    if obj in env.task.hinges:
        return abs(view.angle(obj)) < 0.1
    return W.inside(env.task, env.task.goals[obj], view.pos(obj))


def _episode(env, task: str, failure: str, seed: int, oracle: bool):
    """Steps until repaired (None: not within the horizon) and the weaknesses met."""
    obs, info = env.reset(seed=seed, options={"failure": failure})
    base = ScriptedBasePolicy(task, rates={})
    base.reset(seed=seed, info=info)
    helper = OracleResidual(base, SCALES)
    met = set()
    for t in range(HORIZON[task]):
        a_b, _ = base.act(obs)
        if base.job.weakness is not None:
            met.add(base.job.weakness.name)
        action = a_b
        if oracle:
            action = compose_action(a_b, helper.residual(obs, a_b), 1, SCALES, -1.0, 1.0)
        obs, *_ = env.step(np.asarray(action, dtype=np.float32))
        if _repaired(env, ObsView(env.obs_slices, obs), info["object"]):
            return t + 1, met
    return None, met


@pytest.mark.parametrize(("task", "failure"), CASES)
def test_the_weakness_is_present_and_a_bounded_residual_corrects_it(envs, task, failure):
    env = envs[task]
    for seed in SEEDS.get(failure, (0, 1)):
        alone, met = _episode(env, task, failure, seed, oracle=False)
        assert alone is None, f"{failure} seed {seed}: the base alone repaired it at {alone}"
        assert W.BY_FAILURE[failure].name in met  # the weakness its state is documented to meet
        fixed, _ = _episode(env, task, failure, seed, oracle=True)
        assert fixed is not None, f"{failure} seed {seed}: the oracle did not repair it"


def test_the_oracle_adds_nothing_where_the_base_has_no_weakness(envs):
    env = envs["soda_can_disposal"]
    obs, info = env.reset(seed=0)
    base = ScriptedBasePolicy("soda_can_disposal", rates={})
    base.reset(seed=0, info=info)
    helper = OracleResidual(base, SCALES)
    for _ in range(150):
        a_b, _ = base.act(obs)
        assert base.job.weakness is None
        np.testing.assert_allclose(helper.residual(obs, a_b), 0.0, atol=1e-6)
        obs, *_ = env.step(a_b)


@pytest.mark.parametrize("task", sorted(FAILURES))
def test_nominal_jobs_meet_no_weakness(envs, task):
    env = envs[task]
    for seed in (2, 3):
        obs, info = env.reset(seed=seed)
        base = ScriptedBasePolicy(task, rates={})
        base.reset(seed=seed, info=info)
        for _ in range(200):
            a_b, _ = base.act(obs)
            assert base.job.weakness is None, (seed, base.job.obj, base.job.weakness)
            obs, *_ = env.step(a_b)


def test_the_weakness_comes_from_what_it_sees_not_from_the_reset_info(envs):
    env = envs["soda_can_disposal"]
    runs = []
    for info in ("given", None):
        obs, reset_info = env.reset(seed=1, options={"failure": "fallen_can_on_table"})
        base = ScriptedBasePolicy("soda_can_disposal", rates={})
        base.reset(seed=1, info=reset_info if info else None)
        actions = []
        for _ in range(30):
            a_b, latent = base.act(obs)
            actions.append(a_b)
            obs, *_ = env.step(a_b)
        runs.append(np.array(actions))
        assert base.job.weakness is W.LYING_CAN
        # the latent shows it: the aim is off the object by the offset in y
        assert abs((latent[17:20] - latent[20:23])[1] - W.LYING_OFFSET[1]) < 0.02
    np.testing.assert_array_equal(runs[0], runs[1])


def _stand_on_table(env, can: str, xy) -> np.ndarray:
    """Put ``can`` upright on the table at ``xy`` (as a person would) and return the obs."""
    import mujoco

    joint = env.model.joint(f"{can}:joint")
    a, v = joint.qposadr[0], joint.dofadr[0]
    env.data.qpos[a:a + 7] = [xy[0], xy[1], 0.4605, 1.0, 0.0, 0.0, 0.0]
    env.data.qvel[v:v + 6] = 0.0
    mujoco.mj_forward(env.model, env.data)
    return env._get_obs()


def _free_spot(env, obs, can: str, candidates) -> list[float]:
    others = [ObsView(env.obs_slices, obs).pos(o)[:2] for o in env.task.objects if o != can]
    return max(candidates, key=lambda p: min(np.linalg.norm(np.subtract(p, q)) for q in others))


def test_the_base_follows_an_object_that_was_moved_and_goes_back_for_one_taken_out(envs):
    env = envs["soda_can_disposal"]
    obs, info = env.reset(seed=0)
    base = ScriptedBasePolicy("soda_can_disposal", rates={})
    base.reset(seed=0, info=info)
    while base.phase != "approach" or base.script.steps < 3:
        obs, *_ = env.step(base.act(obs)[0])
    can = base.job.obj
    before = ObsView(env.obs_slices, obs).pos(can)
    spot = _free_spot(env, obs, can, [[x, y] for x in (1.15, 1.3, 1.42) for y in (0.55, 0.75)])
    assert np.linalg.norm(np.subtract(spot, before[:2])) > 0.1
    obs = _stand_on_table(env, can, spot)
    for _ in range(60):  # it keeps going for the same can, where it is now
        obs, *_ = env.step(base.act(obs)[0])
        if W.held(env.task, ObsView(env.obs_slices, obs), can):
            break
    assert base.job.obj == can and W.held(env.task, ObsView(env.obs_slices, obs), can)
    for _ in range(80):  # into the bin
        obs, *_ = env.step(base.act(obs)[0])
        if W.inside(env.task, "trash_can", ObsView(env.obs_slices, obs).pos(can)):
            break
    for _ in range(15):
        obs, *_ = env.step(base.act(obs)[0])
    assert base.job.obj != can
    # taken out again, onto the table near the bin (the nearest job from there)
    obs = _stand_on_table(env, can, _free_spot(env, obs, can, [[1.2, 1.0], [1.38, 1.0]]))
    jobs = base.jobs
    for _ in range(80):
        obs, *_ = env.step(base.act(obs)[0])
        if base.jobs > jobs and base.job.obj == can:
            break
    assert base.job.obj == can  # it re-planned and went back for it
