"""Scenes: built from the installed Fetch assets; every spec entity binds to the model by name."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from recospec.fetch import layout as L
from recospec.fetch.assets import fetch_assets_dir
from recospec.fetch.entities import ENTITY_MAPS
from recospec.fetch.scenes import SCENES
from recospec.fetch.tasks import TASKS
from recospec.lang.loader import load_spec, shipped_specs_dir

REPO = Path(__file__).resolve().parents[2]
OBJ = {"body": mujoco.mjtObj.mjOBJ_BODY, "site": mujoco.mjtObj.mjOBJ_SITE,
       "joint": mujoco.mjtObj.mjOBJ_JOINT}


def _spec_task(task: str):
    return load_spec(shipped_specs_dir() / f"{task}.reco").task(task)


def _spec_entities(task) -> set[str]:
    names = {e.name for e in task.entities}
    return names | {f"{c.name}_{i}" for c in task.classes for i in range(1, c.count + 1)}


def test_the_robot_comes_from_the_installed_package_not_from_this_repository():
    assets = fetch_assets_dir()
    assert "gymnasium_robotics" in str(assets)
    theirs = {p.name for p in assets.iterdir()} | {p.name for p in assets.parent.rglob("*.stl")}
    skip = {".git", ".venv", "site-packages"}  # a virtual environment inside the checkout holds theirs
    ours = [p for p in REPO.rglob("*") if p.name in theirs and not skip & set(p.parts)]
    assert ours == []


@pytest.mark.parametrize("task", sorted(SCENES))
def test_every_spec_entity_is_mapped_to_an_object_of_the_compiled_model(task):
    spec_task = _spec_task(task)
    model = SCENES[task]().compile()
    assert set(ENTITY_MAPS[task]) == _spec_entities(spec_task)
    for entity, (kind, name) in ENTITY_MAPS[task].items():
        assert mujoco.mj_name2id(model, OBJ[kind], name) >= 0, (entity, kind, name)
        if kind == "body" and entity != "gripper":
            assert name == entity  # an adapter binding by name alone finds it too


@pytest.mark.parametrize("task", sorted(TASKS))
def test_the_scenes_goals_are_the_specs(task):
    spec_task = _spec_task(task)
    expected = {}
    for goal in spec_task.goals:
        klass = spec_task.klass(goal.source.name)
        sources = ([f"{klass.name}_{i}" for i in range(1, klass.count + 1)] if klass
                   else [goal.source.name])
        expected.update({s: goal.target.name for s in sources})
    assert TASKS[task].goals == expected


def test_receptacles_stand_with_their_origin_at_their_bottom():
    for task in TASKS.values():
        model = SCENES[task.name]().compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        for name, r in task.receptacles.items():
            origin = data.body(name).xpos
            np.testing.assert_allclose(origin[:2], r.centre)
            assert origin[2] == pytest.approx(r.floor_z - L.RECEPTACLE_BASE)


def test_the_lid_is_a_hinge_closed_at_zero_and_open_when_positive():
    model = SCENES["toolbox_organization"]().compile()
    data = mujoco.MjData(model)
    lid = model.joint("toolbox_lid")
    assert lid.type[0] == mujoco.mjtJoint.mjJNT_HINGE
    assert model.body(lid.bodyid[0]).name == "toolbox_lid"
    np.testing.assert_allclose(lid.range, [0.0, L.LID_MAX_ANGLE])
    plate = model.geom("toolbox_lid:plate").id
    rim = L.TABLE_TOP + L.TOOLBOX_WALL_HEIGHT
    heights = []
    for angle in (0.0, 1.0):
        data.qpos[lid.qposadr[0]] = angle
        mujoco.mj_forward(model, data)
        heights.append(data.geom_xpos[plate][2])
    assert heights[0] == pytest.approx(rim + L.LID_THICKNESS / 2)  # resting on the walls
    assert heights[1] > heights[0] + 0.05  # positive angles lift it


def test_importing_the_package_registers_the_ids_without_importing_mujoco():
    code = (
        "import sys, recospec.fetch, gymnasium\n"
        "assert not [m for m in sys.modules if m.startswith('mujoco')], 'mujoco imported'\n"
        "assert all(i in gymnasium.registry for i in recospec.fetch.ENV_IDS.values())\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO)
