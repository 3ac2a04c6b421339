"""dexgym environments and their registration (ids ``dexgym/<Task>-v<N>``).

The ids are registered without ``max_episode_steps``: an episode's length is a duration in seconds
(``episode_seconds``, a task constant and a constructor argument), and each env truncates its own
episodes after ``episode_seconds / dt`` control steps -- ``dt`` follows ``frame_skip``, so a registered
step count would be right only at the default. ``env.spec.max_episode_steps`` reports the env's own
count; ``gym.make(id, max_episode_steps=n)`` still adds Gymnasium's ``TimeLimit`` to end episodes sooner.
"""

from __future__ import annotations

import gymnasium as gym

#: id -> (entry point, episode length in control steps at the default frame_skip: informational, the env
#: truncates after its ``episode_seconds`` whatever the frame_skip)
ENV_SPECS: dict[str, tuple[str, int]] = {
    "dexgym/Grasp-v0": ("dexgym.envs.grasp:GraspEnv", 75),
    "dexgym/HoldForce-v0": ("dexgym.envs.hold_force:HoldForceEnv", 125),
    **{f"dexgym/Tactile{t}-v0": (f"dexgym.envs.tactile_{t.lower()}:Tactile{t}Env", 200) for t in ("Rotate", "Regrasp")},
    # in-hand manipulation of a grasped object (seed 002, Table 5-20's three task categories)
    "dexgym/Translate-v0": ("dexgym.envs.in_hand:TranslateEnv", 100),
    "dexgym/Rotate-v0": ("dexgym.envs.in_hand:RotateEnv", 100),
    "dexgym/TranslateRotate-v0": ("dexgym.envs.in_hand:TranslateRotateEnv", 100),
    # an arm reaches, grasps by touch and lifts (seed 003, sections 9.2-9.3)
    "dexgym/ReachGrasp-v0": ("dexgym.envs.reach_grasp:ReachGraspEnv", 200),
}

#: id -> native vector entry point (``gym.make_vec``; batched ``mujoco.batch`` simulation, see
#: :mod:`dexgym.vector`). Ids without one vectorise with Gymnasium's Sync/AsyncVectorEnv.
VECTOR_ENTRY_POINTS: dict[str, str] = {
    "dexgym/Grasp-v0": "dexgym.vector.tasks:GraspVectorEnv",
    "dexgym/HoldForce-v0": "dexgym.vector.tasks:HoldForceVectorEnv",
    "dexgym/ReachGrasp-v0": "dexgym.vector.reach_grasp:ReachGraspVectorEnv",
    "dexgym/Translate-v0": "dexgym.vector.tasks:TranslateVectorEnv",
    "dexgym/Rotate-v0": "dexgym.vector.tasks:RotateVectorEnv",
    "dexgym/TranslateRotate-v0": "dexgym.vector.tasks:TranslateRotateVectorEnv",
    # the two-finger tasks' own code, their physics batched (dexgym.vector.batched_physics)
    "dexgym/TactileRotate-v0": "dexgym.vector.batched_physics:TactileRotateVectorEnv",
    "dexgym/TactileRegrasp-v0": "dexgym.vector.batched_physics:TactileRegraspVectorEnv",
}


def register_envs() -> None:
    """Register every dexgym id with Gymnasium (idempotent)."""
    for env_id, (entry_point, _steps) in ENV_SPECS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=entry_point,
                max_episode_steps=None,  # each env truncates after its episode_seconds (module docstring)
                vector_entry_point=VECTOR_ENTRY_POINTS.get(env_id),
            )


__all__ = ["ENV_SPECS", "VECTOR_ENTRY_POINTS", "register_envs"]
