"""Physics the tasks rely on: objects can be grasped, receptacles hold, the lid can be pushed shut.

Each check drives the gripper with the Fetch action through a few lines of scripted control
(proportional moves of at most 5 cm a step), as a base policy or a recovery would.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from fetch_geometry import grasp, inside, lid_angle, pos

from recospec.fetch import layout as L
from recospec.fetch.placement import yaw_quat
from recospec.fetch.sim import CLOSED, N_SUBSTEPS, OPEN


def _pick(env, obj: str, lift: float = 0.15) -> tuple[float, float]:
    """Grasp ``obj`` from above at its centre and lift it; (grasp quality, height gained)."""
    drv, p = env.driver, pos(env, obj)
    drv.travel([p[0], p[1], p[2] + 0.12], OPEN)
    drv.move_to([p[0], p[1], max(p[2], 0.02)], OPEN, max_steps=40)
    for _ in range(6):
        drv.step(np.array([0.0, 0.0, 0.0, CLOSED]))
    drv.move_to([p[0], p[1], p[2] + lift], CLOSED, max_steps=30, tol=0.01)
    return grasp(env, obj), pos(env, obj)[2] - p[2]


ONE_OF_EACH_KIND = [
    ("sorting_vegetables", "broccoli_1"), ("sorting_vegetables", "corn_1"),
    ("sorting_vegetables", "pumpkin_1"), ("soda_can_disposal", "can_1"),
    ("toolbox_organization", "cable"), ("toolbox_organization", "camera_box"),
]


@pytest.mark.parametrize(("task", "obj"), ONE_OF_EACH_KIND)
def test_each_kind_of_object_can_be_picked_up_where_the_task_starts_it(envs, task, obj):
    env = envs[task]
    env.reset(seed=0)
    quality, lifted = _pick(env, obj)
    assert quality == 1.0 and lifted > 0.12


@pytest.mark.parametrize(("task", "failure"), [
    ("soda_can_disposal", "fallen_can_on_table"),
    ("soda_can_disposal", "dropped_can_on_ground"),
    ("sorting_vegetables", "dropped_vegetable_on_ground"),
])
def test_a_failed_object_can_be_picked_up_again(envs, task, failure):
    env = envs[task]
    _, info = env.reset(seed=0, options={"failure": failure})
    quality, lifted = _pick(env, info["object"])
    assert quality == 1.0 and lifted > 0.12


DROPS = [
    ("sorting_vegetables", "broccoli_1", "middle_red_dish"),
    ("sorting_vegetables", "corn_1", "right_red_dish"),
    ("sorting_vegetables", "pumpkin_1", "yellow_bowl"),
    ("soda_can_disposal", "can_1", "trash_can"),
    ("toolbox_organization", "camera_box", "toolbox"),
    ("toolbox_organization", "cable", "toolbox"),
]


@pytest.mark.parametrize(("task", "obj", "receptacle"), DROPS)
def test_an_object_dropped_into_its_receptacle_stays_inside(envs, task, obj, receptacle):
    env = envs[task]
    env.reset(seed=0)
    r = env.task.receptacles[receptacle]
    above = np.array([r.centre[0] + 0.02, r.centre[1] - 0.02, r.floor_z + r.rim + 0.06])
    env.driver.set_free_pose(f"{obj}:joint", above, yaw_quat(0.3))
    for _ in range(25):
        env.step(np.zeros(4))
    assert inside(env, obj, receptacle)
    assert np.linalg.norm(env.data.joint(f"{obj}:joint").qvel[:3]) < 0.05


def test_a_held_can_released_over_the_trash_can_falls_in(envs):
    env = envs["soda_can_disposal"]
    _, info = env.reset(seed=3, options={"failure": "can_held_not_released"})
    drv = env.driver
    drv.move_to([*L.BIN_CENTRE, 0.50], CLOSED, max_steps=30, tol=0.01)
    for _ in range(20):
        drv.step(np.array([0.0, 0.0, 0.0, OPEN]))
    assert inside(env, info["object"], "trash_can")


def _lid_point(angle: float, along: float, out: float) -> np.ndarray:
    """A point ``along`` metres from the hinge on the lid, ``out`` off its outer face."""
    hinge = np.array([L.TOOLBOX_CENTRE[0], L.TOOLBOX_CENTRE[1] + L.TOOLBOX_INNER_HALF[1]
                      + L.RECEPTACLE_WALL, L.TABLE_TOP + L.TOOLBOX_WALL_HEIGHT])
    normal = np.array([0.0, np.sin(angle), np.cos(angle)])
    return hinge + along * np.array([0.0, -np.cos(angle), np.sin(angle)]) + out * normal


@pytest.mark.parametrize("seed", [0, 1])
def test_the_open_lid_can_be_pushed_shut_by_the_gripper(envs, seed):
    env = envs["toolbox_organization"]
    env.reset(seed=seed, options={"failure": "unclosed_lid"})
    drv, touched = env.driver, False
    drv.travel(_lid_point(lid_angle(env), 0.14, 0.08), CLOSED)
    for _ in range(60):
        target = _lid_point(max(lid_angle(env) - 0.4, -0.05), 0.14, 0.015)
        # a finger's touch on the lid lasts a few substeps: looked at once per env step it was
        # missed in 2 of 6 pushes (seeds 0-5, with or without the collision filter), so look at
        # every substep
        drv.apply(np.r_[np.clip(10 * (target - drv.grip_pos), -1, 1), CLOSED])
        for _ in range(N_SUBSTEPS):
            mujoco.mj_step(env.model, env.data)
            touched |= env.task_state()["touched"]["toolbox_lid"]
        if lid_angle(env) < 0.05:
            break
    assert touched and abs(lid_angle(env)) < 0.1  # the spec's closed_tolerance
    assert all(inside(env, o, "toolbox") for o in env.task.objects)
