"""``nf_reach_grasp``: seed 003's navigation-function reach in the synergy space, then the tactile grasp.

The reach follows the object's learned model (:func:`dexgym.planner.nf_models.load_nf_model`): at every
control step the commanded configuration x (the arm's joints and the hand's actuated coordinates,
the state the servos track) moves by ``x_dot dt`` with ``x_dot`` eq. 9.8's ``-K_p grad phi`` in the
3-component synergy space, eq. 9.9's phi with the B-spline-learned obstacle function, mapped back
to all 22 coordinates (:meth:`~dexgym.planner.navigation.NFReachModel.velocity`), towards the goal
configuration x_d that the vision estimate of the object's pose sets (re-solved as it improves).
In ``control="velocity"`` the env receives x_dot itself. Then, as every ReachGrasp expert
(:mod:`dexgym.experts.reach_grasp`): the tactile grasp with the seed-003 force LP, the lift, the hold.

Diagnostics (``expert.diagnostics``; ``status`` and ``solve_time_s`` are also ``info["expert_<key>"]``):
``status``, ``phase`` (reach, grasp, lift, hold), ``phi`` (eq.
9.9 at the commanded configuration), ``nf_distance`` (|z - z_d| in the synergy space),
``solve_time_s``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.experts.base import register_expert
from dexgym.experts.reach_grasp import ENV_ID, ReachGraspExpert
from dexgym.planner.navigation import NFReachModel
from dexgym.planner.nf_models import load_nf_model


@register_expert(
    "nf_reach_grasp",
    (ENV_ID,),
    "seed 003: navigation-function reach (eqs. 9.8-9.9) in a 3-synergy space learned from human-like "
    "demonstrations, then the tactile grasp with the force LP (eqs. 9.21-9.25) and the lift",
)
class NFReachGraspExpert(ReachGraspExpert):
    """See the module docstring; ``model`` overrides the shipped model of the env's object.

    Args:
        env: a ReachGrasp-v0 environment.
        model: an :class:`~dexgym.planner.navigation.NFReachModel` (default: the shipped one of the object).
        **kwargs: those of :class:`~dexgym.experts.reach_grasp.ReachGraspExpert`.
    """

    def __init__(self, env: gym.Env, model: NFReachModel | None = None, **kwargs: Any) -> None:
        self.model = model if model is not None else load_nf_model(env.unwrapped.obj.name)
        super().__init__(env, **kwargs)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.reach_start: int | None = None

    def plan_reach(self, x_now: np.ndarray) -> None:
        if self.reach_start is None:
            self.reach_start = self.reach_steps

    def reach_step(self, x_ref: np.ndarray) -> np.ndarray:
        elapsed = (self.reach_steps - self.reach_start) * self.dt
        xdot = self.model.velocity(x_ref, self.goal, elapsed, self.vmax)
        z, z_goal = self.model.project(x_ref), self.model.project(self.goal)
        self.nf_diag = {"phi": self.model.phi(x_ref, self.goal), "nf_distance": float(np.linalg.norm(z - z_goal))}
        return x_ref + xdot * self.dt

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        self.nf_diag: dict[str, float] = {}
        action = super().act(obs, info)
        if self.nf_diag:
            self.diagnostics.update(self.nf_diag)
        return action
