"""Simple scripted policies registered as experts (baselines and smoke tests, not analytic experts)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.experts.base import ExpertBase, register_expert


@register_expert(
    "hold_settle",
    ("dexgym/HoldForce-v0",),
    "replays the settle squeeze of HoldForce's reset (no regulation): the do-nothing baseline",
)
class HoldSettleExpert(ExpertBase):
    """Repeat ``info["settle_action"]`` from the reset: the grasp the environment settled into.

    Reads nothing a real robot would not have (its own last command).
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._action: np.ndarray | None = None

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._action = None

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        if "settle_action" in info:
            self._action = np.asarray(info["settle_action"], dtype=np.float32)
        if self._action is None:
            raise ValueError("hold_settle needs the reset info (call act(obs, info) with the info of env.reset)")
        self.diagnostics = {"solve_time_s": 0.0, "status": "replay"}
        return self._action.copy()
