"""Gymnasium environments for the paper's three tasks on the Fetch robot of gymnasium-robotics.

The action is Fetch's: ``Box(-1, 1, (4,))``, ``[dx, dy, dz, gripper]`` (see
:mod:`recospec.fetch.sim`), one step = 20 substeps of 2 ms (25 steps per second). The
observation is a flat ``float64`` vector whose named parts :attr:`FetchTaskEnv.obs_slices`
gives (docs/fetch.md); the environment's own reward is 0: a recospec reward wrapper supplies
the reward. ``reset(options={"failure": NAME})`` starts from a state that reproduces one of the
task's failures (:mod:`recospec.fetch.failures`); ``reset_info["failure"]`` and friends record
what was set up. :meth:`FetchTaskEnv.task_state` gives the docs/state.md state.

>>> import gymnasium as gym, recospec.fetch
>>> env = gym.make("recospec/SodaCanDisposal-v0", max_episode_steps=50)
>>> obs, info = env.reset(seed=0, options={"failure": "fallen_can_on_table"})
"""

from __future__ import annotations

from typing import ClassVar

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco import MujocoEnv

from recospec.errors import UsageError
from recospec.fetch.assets import fetch_scene_file
from recospec.fetch.collisions import filter_robot_collisions
from recospec.fetch.entities import ENTITY_MAPS
from recospec.fetch.failures import FAILURES, UnknownFailureError, failure_plan
from recospec.fetch.observation import obs_layout
from recospec.fetch.placement import PlacementError
from recospec.fetch.plan import SETTLE_STEPS, SettleError, execute
from recospec.fetch.rendering import ensure_offscreen_gl
from recospec.fetch.reset_cache import RESET_CACHE, ResetCache, model_fingerprint, restore, save
from recospec.fetch.scenes import SCENES
from recospec.fetch.sim import N_SUBSTEPS, FetchDriver, reset_to_home
from recospec.fetch.spec import task_metrics
from recospec.fetch.start_states import no_start_state, spec_initializers
from recospec.fetch.state import full_requirements, task_adapter
from recospec.fetch.tasks import TASKS
from recospec.lang import ir
from recospec.reward.metrics import TaskMetrics

RESET_ATTEMPTS = 4
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class FetchTaskEnv(MujocoEnv):
    """One of the paper's tasks; subclasses fix ``task_name``."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 25}
    task_name: ClassVar[str]

    def __init__(self, render_mode: str | None = None, width: int = 480, height: int = 480,
                 camera_name: str | None = None, default_camera_config: dict | None = None,
                 settle_steps: int = SETTLE_STEPS, collision_filter: bool = True,
                 reset_cache: ResetCache | None = RESET_CACHE,
                 reco_spec: ir.Spec | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise UsageError(
                f"expected render_mode None or one of {self.metadata['render_modes']}, "
                f"found {render_mode!r}"
            )
        if render_mode is not None:
            ensure_offscreen_gl()
        if reset_cache is not None and not isinstance(reset_cache, ResetCache):
            raise UsageError(f"expected reset_cache a ResetCache or None, found "
                             f"{type(reset_cache).__name__}")
        self.task = TASKS[self.task_name]
        # a user's spec (--spec): its start blocks, its failures, its success and rubric
        self.reco_spec = reco_spec
        self._starts = spec_initializers(self.task, reco_spec) if reco_spec is not None else {}
        self.settle_steps = int(settle_steps)
        self.collision_filter = bool(collision_filter)
        self.reset_cache = reset_cache
        self.reset_cached = False  # whether the last reset was restored from the cache
        super().__init__(
            str(fetch_scene_file()), N_SUBSTEPS, observation_space=None, render_mode=render_mode,
            width=width, height=height, camera_name=camera_name,
            default_camera_config=default_camera_config or self.task.camera,
        )
        self.driver = FetchDriver(self.model, self.data)
        self.entity_map = ENTITY_MAPS[self.task_name]
        self._adapter = None
        self.metrics = (task_metrics(self.task_name) if reco_spec is None
                        else TaskMetrics(reco_spec, self.task_name))
        self._metrics_adapter = None
        self._object_qpos = [self.model.joint(f"{n}:joint").qposadr[0] for n in self.task.objects]
        self._object_dof = [self.model.joint(f"{n}:joint").dofadr[0] for n in self.task.objects]
        self._hinges = [self.model.joint(h) for h in self.task.hinges]
        self.obs_slices = obs_layout(self.task)
        size = max(s.stop for s in self.obs_slices.values())
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)
        self.reset_info: dict = {}

    # -- MujocoEnv hooks ---------------------------------------------------------------------
    def _initialize_simulation(self):
        spec = SCENES[self.task_name]()
        if self.collision_filter:
            filter_robot_collisions(spec)
        model = spec.compile()
        self._fingerprint = model_fingerprint(model) if self.reset_cache is not None else ""
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        data = mujoco.MjData(model)
        reset_to_home(model, data)
        self._home = np.zeros(mujoco.mj_stateSize(model, _STATE))
        mujoco.mj_getState(model, data, self._home, _STATE)
        self._home_rgba = model.geom_rgba.copy()
        return model, data

    def _set_action_space(self):
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        return self.action_space

    # -- gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super(MujocoEnv, self).reset(seed=seed)
        options = dict(options or {})
        failure = options.pop("failure", None)
        if options:
            raise UsageError(f"expected reset options among ['failure'], found {sorted(options)}")
        key = None
        start = self._start_of(failure)
        if seed is not None and self.reset_cache is not None and start is not None:
            key = (self.task_name, failure, int(seed), self.settle_steps, self._fingerprint,
                   start[1])
            saved = self.reset_cache.get(key)
            if saved is not None:
                self.reset_info = restore(saved, self.model, self.data, self.np_random)
                self.reset_cached = True
                return self._get_obs(), {**self.reset_info, **self.metrics_info()}
        self.reset_cached = False
        error: Exception | None = None
        for _ in range(RESET_ATTEMPTS):
            self._restore_home()
            self._recolour()
            try:
                if failure is None:
                    plan = self.task.nominal(self.task, self.np_random)
                elif isinstance(failure, str) and failure in self._starts:  # the spec's wins
                    plan = self._starts[failure][0](self.task, self.np_random)
                    plan.info = {"failure": failure, **plan.info}
                else:
                    plan = failure_plan(self.task, failure, self.np_random)
                snapshot = execute(self.driver, plan, self.task.objects, self.settle_steps)
            except (PlacementError, SettleError) as exc:
                error = exc
                continue
            self.reset_info = {"failure": None, **plan.info}
            if key is not None and snapshot is not None:
                self.reset_cache.put(key, save(snapshot, self.model.geom_rgba, self.np_random,
                                               self.reset_info))
            return self._get_obs(), {**self.reset_info, **self.metrics_info()}
        raise RuntimeError(f"{self.task_name}: no settled reset in {RESET_ATTEMPTS} tries: {error}")

    def step(self, action):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (4,):
            raise UsageError(f"expected an action of shape (4,), found shape {action.shape}")
        self.driver.step(action)
        return self._get_obs(), 0.0, False, False, self.metrics_info()

    def render(self):
        if self.render_mode is None:
            return None
        return super().render()

    # -- recospec API ------------------------------------------------------------------------
    def task_state(self) -> dict:
        """The current docs/state.md state of every entity in the task's entity map.

        Every channel of every entity, through the generic MuJoCo adapter (bound on first
        use). A reward wrapper binds its own adapter with only what its reward reads.
        """
        if self._adapter is None:
            self._adapter = task_adapter(self.task)
            self._adapter.bind(self, full_requirements(self.task))
        return self._adapter.state(self)

    def metrics_info(self) -> dict:
        """``{"success": bool, "qscore": float}`` now, from the task's spec (TaskMetrics).

        The state comes from an adapter bound to exactly what the success predicate and the
        rubric read (positions and the lid's angle), so it costs a few copies per step.
        """
        if self._metrics_adapter is None:
            self._metrics_adapter = task_adapter(self.task)
            self._metrics_adapter.bind(self, self.metrics.requirements)
        state = self._metrics_adapter.state(self)
        return {"success": self.metrics.success(state), "qscore": self.metrics.qscore(state)}

    @property
    def failure_names(self) -> list[str]:
        """Every failure this env can reset into: the built-in ones and the spec's start blocks."""
        return sorted(set(FAILURES[self.task_name]) | set(self._starts))

    # -- internals ---------------------------------------------------------------------------
    def _start_of(self, failure) -> tuple[str, str] | None:
        """(source, digest) of how ``failure`` is reset into, or None for a name we raise on
        in the reset itself (not a string, or no failure of the task)."""
        if failure is None:
            return ("nominal", "")
        if not isinstance(failure, str):
            return None
        if failure in self._starts:
            return ("spec", self._starts[failure][1])
        if failure in FAILURES[self.task_name]:
            return ("builtin", "")
        spec = self.reco_spec
        decl = spec.tasks[self.task_name] if spec is not None else None
        if decl is not None and decl.failure(failure) is not None:
            raise no_start_state(self.task_name, failure, spec.root)
        if decl is not None:
            raise UnknownFailureError(
                f"expected one of the failures of {self.task_name} "
                f"({', '.join(self.failure_names)}), found {failure!r}")
        return None

    def _restore_home(self) -> None:
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_setState(self.model, self.data, self._home, _STATE)
        mujoco.mj_forward(self.model, self.data)

    def _recolour(self) -> None:
        """Objects whose kind lists colours get one drawn from the seed (the paper's cans)."""
        self.model.geom_rgba[:] = self._home_rgba
        for name, kind in self.task.objects.items():
            if kind.colours:
                colour = kind.colours[int(self.np_random.integers(len(kind.colours)))]
                body = self.model.body(name).id
                self.model.geom_rgba[self.model.geom_bodyid == body] = colour

    def _get_obs(self) -> np.ndarray:
        d, drv = self.data, self.driver
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_SITE, drv.grip_site, vel, 0)
        parts = [d.site_xpos[drv.grip_site], vel[3:], d.qpos[drv.finger_qpos],
                 d.qvel[drv.finger_dof]]
        for qa, va in zip(self._object_qpos, self._object_dof):
            quat = d.qpos[qa + 3:qa + 7]
            parts += [d.qpos[qa:qa + 3], quat if quat[0] >= 0 else -quat, d.qvel[va:va + 6]]
        for j in self._hinges:
            parts += [d.qpos[j.qposadr], d.qvel[j.dofadr]]
        return np.concatenate(parts).astype(np.float64)


class SortingVegetablesEnv(FetchTaskEnv):
    """Sort three broccoli pieces, two corns and two pumpkin pieces into a dish, a dish, a bowl."""

    task_name = "sorting_vegetables"


class SodaCanDisposalEnv(FetchTaskEnv):
    """Put three soda cans from the table into the trash can on the left of the table."""

    task_name = "soda_can_disposal"


class ToolboxOrganizationEnv(FetchTaskEnv):
    """Put the cable and the camera box from the ground into the toolbox; close its lid."""

    task_name = "toolbox_organization"


ENV_CLASSES = {cls.task_name: cls for cls in
               (SortingVegetablesEnv, SodaCanDisposalEnv, ToolboxOrganizationEnv)}
