"""The collision filter: robot contacts that cost simulation time and decide nothing in the tasks.

Much of ``mj_step``'s collision work in these scenes is the Fetch robot against itself and the
floor (``benchmarks/collision_survey.py``; docs/fetch.md, "Speed"): its arm's mesh links sit
next to its head and torso mesh links, and rub them when the arm folds, and its base rests on
the floor with three contacts in every substep. Neither decides anything in a task. The base
does not need the floor: its slide joints have a damping of 1e11, so without the floor the
120 kg robot sinks 1.2e-8 m/s (measured: 2.5e-7 m in 600 idle steps, 24 s), and every reset
restores it. The arm's self-contacts change only how the arm folds; the gripper follows its
mocap weld either way.

Three groups of robot bodies get collision bits (``contype``/``conaffinity``, which MuJoCo
tests before any narrow phase, so filtered pairs cost nothing):

- ``BODY`` (base, torso, head, e-stop, laser; ``contype`` 2, ``conaffinity`` 1): they do not
  move against each other (the head turns only when pushed, and the arm no longer can), and no
  contact among them was ever seen; they keep colliding with
  everything of bit 1 (objects, receptacles, the table, the lid, the gripper and fingers), so a
  can that rolls to the robot's base still stops there (seen with a random residual). They
  never reach the scenery; the pairs stay on anyway, at no cost.
- ``ARM`` (shoulder to wrist; ``contype`` 4, ``conaffinity`` 5): they keep colliding with each
  other and with everything of bit 1 (the table edge, the lid, the bin's rim, objects), and stop
  colliding with ``BODY``: the arm's self-contacts with the head and torso are what goes.
- The gripper link and the fingers are not touched (``contype`` = ``conaffinity`` = 1, as
  every object and piece of scenery): every contact they had, they still have.

And one exclusion: the base and the floor. Exact equality with the unfiltered scene is
impossible (the arm's self-contacts do happen, and contact dynamics are chaotic, so trajectories
drift apart); outcome equality on reference rollouts is what is checked
(``benchmarks/check_collision_filter.py``, ``tests/fetch/test_collision_filter.py``).
"""

from __future__ import annotations

import mujoco

BODY = ("robot0:base_link", "robot0:torso_fixed_link", "robot0:estop_link", "robot0:laser_link",
        "robot0:torso_lift_link", "robot0:head_pan_link", "robot0:head_tilt_link")
ARM = ("robot0:shoulder_pan_link", "robot0:shoulder_lift_link", "robot0:upperarm_roll_link",
       "robot0:elbow_flex_link", "robot0:forearm_roll_link", "robot0:wrist_flex_link",
       "robot0:wrist_roll_link")
UNTOUCHED = ("robot0:gripper_link", "robot0:r_gripper_finger_link",
             "robot0:l_gripper_finger_link")
BODY_BITS = (2, 1)  # (contype, conaffinity)
ARM_BITS = (4, 5)
EXCLUDED = (("robot0:base_link", "floor"),)


def filter_robot_collisions(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """Apply the filter of the module docstring to a scene spec (in place; returned)."""
    for names, (contype, conaffinity) in ((BODY, BODY_BITS), (ARM, ARM_BITS)):
        for name in names:
            for geom in spec.body(name).geoms:
                if geom.contype or geom.conaffinity:  # purely visual geoms stay so
                    geom.contype, geom.conaffinity = contype, conaffinity
    for first, second in EXCLUDED:
        spec.add_exclude(bodyname1=first, bodyname2=second)
    return spec
