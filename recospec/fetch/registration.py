"""Registering the three task environments with Gymnasium (ids ``recospec/...-v0``).

Gymnasium 1.x has no plugin entry points, so registration happens when ``recospec.fetch`` is
imported (or when :func:`register_envs` is called). Registering imports only Gymnasium's
registry; MuJoCo is imported when an environment is made.
"""

from __future__ import annotations

ENV_IDS = {
    "sorting_vegetables": "recospec/SortingVegetables-v0",
    "soda_can_disposal": "recospec/SodaCanDisposal-v0",
    "toolbox_organization": "recospec/ToolboxOrganization-v0",
}
_ENTRY_POINTS = {
    "sorting_vegetables": "recospec.fetch.env:SortingVegetablesEnv",
    "soda_can_disposal": "recospec.fetch.env:SodaCanDisposalEnv",
    "toolbox_organization": "recospec.fetch.env:ToolboxOrganizationEnv",
}
#: Default episode lengths in env steps (25 per second); ``gym.make(..., max_episode_steps=N)``
#: overrides them.
MAX_EPISODE_STEPS = {"sorting_vegetables": 600, "soda_can_disposal": 300,
                     "toolbox_organization": 400}
#: Env steps a recovery episode or trial gets from a failure state: the default of ``recospec
#: train --episode-steps`` and ``recospec evaluate --horizon`` for these tasks. Success is the
#: whole task's, so the horizon covers repairing the failure and the base finishing the other
#: objects: the longest oracle success seen was 578 steps (sorting), 295 (soda; the
#: hand-written recovery 310) and 328 (toolbox; the recovery 334), over 16 scenes per failure
#: (docs/results/ceiling.md).
RECOVERY_HORIZON = {"sorting_vegetables": 600, "soda_can_disposal": 350,
                    "toolbox_organization": 400}


def register_envs() -> list[str]:
    """Register every task id not yet registered; return the ids. Needs gymnasium."""
    from gymnasium.envs.registration import register, registry

    for task, env_id in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=_ENTRY_POINTS[task],
                     max_episode_steps=MAX_EPISODE_STEPS[task])
    return list(ENV_IDS.values())


def spec_kwargs(spec) -> dict:
    """The ``gym.make`` keyword that hands a user's spec to the env (its start blocks, success
    and rubric); nothing for no spec or a shipped one, so a shipped task's env is unchanged."""
    from recospec.lang.shipped import is_shipped

    if spec is None or is_shipped(spec.root):
        return {}
    return {"reco_spec": spec}
