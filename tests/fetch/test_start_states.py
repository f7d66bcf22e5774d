"""Start states declared in a spec (recospec/fetch/start_states.py, docs/language.md "Start states").

The property: any start block that lints clean and compiles against the Fetch scene yields an
initializer whose plan puts the declared entity where the block says (on the surface, in or
beside the receptacle, or in the gripper), in the declared pose. Then the env: a spec-only
failure resets into a settled state that shows it, is cached like the built-ins, a declared
failure without a start state is refused with our error, and the shipped failures reset
exactly as they do without a spec.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recospec.errors import UsageError
from recospec.fetch import layout as L
from recospec.fetch import start_states as S
from recospec.fetch.placement import PlacementError
from recospec.fetch.plan import Plan
from recospec.fetch.tasks import TASKS
from recospec.lang.diagnostics import has_errors
from recospec.lang.loader import load, load_spec
from recospec.lang.shipped import shipped_specs_dir

ROOT = Path(__file__).resolve().parents[2]
TUTORIAL = ROOT / "examples" / "tutorial" / "fetch" / "soda_beside_bin.reco"
NAMES = {
    "soda_can_disposal": ["can", "can_2", "trash_can", "table", "floor", "gripper"],
    "sorting_vegetables": ["broccoli", "corn_1", "pumpkin", "yellow_bowl", "middle_red_dish",
                           "table", "floor"],
    "toolbox_organization": ["cable", "camera_box", "toolbox", "table", "floor"],
}


def _spec_with(task: str, block: str):
    """The shipped spec of ``task`` with one more failure carrying ``block``; None if it does
    not lint clean."""
    path = shipped_specs_dir() / f"{task}.reco"
    text = path.read_text(encoding="utf-8").rstrip()
    assert text.endswith("}")
    text = text[:-1] + ("  failure probe {\n    stages reach\n    role obj: object\n"
                        f"    start {{ {block} }}\n  }}\n}}\n")
    result = load(path, text=text)
    return None if result.spec is None or has_errors(result.diagnostics) else result.spec


@st.composite
def blocks(draw):
    task = draw(st.sampled_from(sorted(NAMES)))
    names = NAMES[task]
    lines = [f"entity {draw(st.sampled_from(names))}"]
    where = draw(st.sampled_from(["on", "in", "beside", "held"]))
    lines.append(where if where == "held" else f"{where} {draw(st.sampled_from(names))}")
    if draw(st.booleans()):
        lines.append(f"pose {draw(st.sampled_from(['upright', 'lying']))}")
    if draw(st.booleans()):
        lines.append(f"progress {draw(st.sampled_from(['0', '0.3', '1', '1.5']))}")
    return task, "  ".join(lines), draw(st.integers(0, 2**16))


def _plan(init, task, seed) -> Plan | None:
    for k in range(4):  # as the env does: a plan with no free spot is redrawn
        try:
            return init(task, np.random.default_rng(seed + k))
        except PlacementError:
            continue
    return None


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(blocks())
def test_a_clean_block_places_its_entity_where_declared(case):
    task_name, block, seed = case
    spec = _spec_with(task_name, block)
    if spec is None:
        return  # the linter refused it (tests/golden/diagnostics/start-*.reco)
    task, decl = TASKS[task_name], spec.tasks[task_name]
    failure = decl.failure("probe")
    try:
        init = S.compile_start(task, decl, failure)
    except UsageError:
        return  # what the scene cannot show (a corn lying, a dish as a surface): refused early
    plan = _plan(init, task, seed)
    assert plan is not None, f"no plan for {block!r}"
    start, obj = failure.start, plan.info["object"]
    klass = decl.klass(start.entity.name)
    assert obj in (klass.instances if klass is not None else (start.entity.name,))
    if start.where == "held":
        assert plan.held == obj and obj not in plan.poses and plan.grip is not None
        return
    pos = plan.poses[obj].pos
    kind = task.objects[obj]
    lying = start.pose == "lying"
    height = kind.lying[1] if lying else kind.rest_height
    upright = np.allclose(np.abs(plan.poses[obj].quat[[1, 2]]), 0.0)
    assert upright != lying
    if start.where == "in":
        r = task.receptacles[start.place.name]
        assert np.linalg.norm(pos[:2] - np.asarray(r.centre)) < max(r.radius, *(r.half or (0,)),
                                                                  np.hypot(*(r.half or (0, 0))))
        assert pos[2] == pytest.approx(r.floor_z + height + 0.001)
        return
    if start.where == "beside":
        r = task.receptacles[start.place.name]
        assert r.outer < np.linalg.norm(pos[:2] - np.asarray(r.centre)) <= S.BESIDE_REACH
        surface = r.floor_z - L.RECEPTACLE_BASE
    else:
        surface = L.TABLE_TOP if start.place.name == "table" else L.FLOOR_Z
    assert pos[2] == pytest.approx(surface + height + 0.001)
    for r in task.receptacles.values():  # never inside a receptacle
        assert np.linalg.norm(pos[:2] - np.asarray(r.centre)) > r.outer


def test_a_missing_hook_names_the_group_and_an_installed_one_makes_the_plan(monkeypatch):
    spec = _spec_with("soda_can_disposal", 'hook "lid_trick"')
    task, decl = TASKS["soda_can_disposal"], spec.tasks["soda_can_disposal"]
    monkeypatch.setattr(S, "entry_points", lambda group: [])
    with pytest.raises(UsageError, match="recospec.start_states; installed: none"):
        S.compile_start(task, decl, decl.failure("probe"))

    class Point:  # an installed entry point, as importlib.metadata gives it
        name, group = "lid_trick", S.ENTRY_POINT_GROUP

        @staticmethod
        def load():
            return lambda task_def, rng, start: Plan(info={"object": "can_1", "hook": start.hook})

    calls = []
    monkeypatch.setattr(S, "entry_points", lambda group: calls.append(group) or [Point])
    plan = S.compile_start(task, decl, decl.failure("probe"))(task, np.random.default_rng(0))
    assert plan.info == {"object": "can_1", "hook": "lid_trick"} and calls == [S.ENTRY_POINT_GROUP]


@pytest.fixture(scope="module")
def tutorial_env():
    env = gym.make("recospec/SodaCanDisposal-v0", reco_spec=load_spec(TUTORIAL),
                   max_episode_steps=20)
    yield env.unwrapped
    env.close()


@pytest.mark.parametrize("seed", [0, 1])
def test_a_spec_only_failure_resets_into_a_settled_state_that_shows_it(tutorial_env, seed):
    # the reset cache is per process: other tests (the CLI's detect) may have reset this scene
    tutorial_env.reset_cache.clear()
    _, info = tutorial_env.reset(seed=seed, options={"failure": "can_lying_beside_bin"})
    assert info["failure"] == "can_lying_beside_bin" and info["start"] == "spec"
    state = tutorial_env.task_state()
    pos = np.asarray(state["pos"][info["object"]])
    assert pos[2] < 0.05  # lying on the floor (a lying can's centre is 0.033 up)
    assert np.linalg.norm(pos[:2] - np.asarray(L.BIN_CENTRE)) <= S.BESIDE_REACH + 0.02
    assert not tutorial_env.reset_cached
    _, again = tutorial_env.reset(seed=seed, options={"failure": "can_lying_beside_bin"})
    assert tutorial_env.reset_cached and again == info


def test_a_declared_failure_without_a_start_state_is_refused_with_our_error(tutorial_env):
    with pytest.raises(S.NoStartStateError, match="'can_crushed'.*no start block.*start \\{"):
        tutorial_env.reset(seed=0, options={"failure": "can_crushed"})
    with pytest.raises(UsageError, match="can_lying_beside_bin"):
        tutorial_env.reset(seed=0, options={"failure": "nope"})


def test_the_shipped_failures_reset_as_without_a_spec(tutorial_env):
    plain = gym.make("recospec/SodaCanDisposal-v0", max_episode_steps=20).unwrapped
    try:
        a, info_a = plain.reset(seed=3, options={"failure": "fallen_can_on_table"})
        b, info_b = tutorial_env.reset(seed=3, options={"failure": "fallen_can_on_table"})
        assert np.array_equal(a, b) and info_a == info_b
    finally:
        plain.close()
