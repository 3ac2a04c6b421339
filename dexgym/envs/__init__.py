"""dexgym environments and their registration (ids ``dexgym/<Task>-v<N>``)."""

from __future__ import annotations

import gymnasium as gym

#: id -> (entry point, max_episode_steps at the default 25 Hz control)
ENV_SPECS: dict[str, tuple[str, int]] = {
    "dexgym/Grasp-v0": ("dexgym.envs.grasp:GraspEnv", 75),
    "dexgym/HoldForce-v0": ("dexgym.envs.hold_force:HoldForceEnv", 125),
    **{f"dexgym/Tactile{t}-v0": (f"dexgym.envs.tactile_two_finger:Tactile{t}Env", 200) for t in ("Rotate", "Regrasp")},
}


def register_envs() -> None:
    """Register every dexgym id with Gymnasium (idempotent)."""
    for env_id, (entry_point, steps) in ENV_SPECS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, max_episode_steps=steps)


__all__ = ["ENV_SPECS", "register_envs"]
