"""ReachGrasp-v0's task on arrays: lift tracking, drops, success, reward terms and info.

One definition for both envs: :class:`~dexgym.envs.reach_grasp.ReachGraspEnv` runs it with N = 1 and the native
vector env (:class:`~dexgym.vector.reach_grasp.ReachGraspVectorEnv`) with N simulations. The task owns no
simulator: each hook is given what it reads (object positions, the grasp centre's offset, table contact, contact
flags, the action). Its episode state has a public :meth:`ReachGraspTask.capture` /
:meth:`ReachGraspTask.restore` per simulation. See :class:`~dexgym.envs.reach_grasp.ReachGraspEnv` for the spec.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dexgym.envs.array_task import ArrayTask
from dexgym.envs.batch_math import row_dots


@dataclass(frozen=True)
class ReachGraspTaskSpec:
    """The constants of a ReachGrasp-v0 episode (units in the names; see ``ReachGraspEnv``)."""

    dt: float
    lift_height_m: float
    hold_steps: int  #: control steps the object must stay lifted for success
    fell_m: float
    fall_back_m: float
    fall_back_after_m: float
    pushed_m: float
    n_actions: int
    reward_weights: dict[str, float]


class ReachGraspTask(ArrayTask):
    """Episode state and per-step functions of ReachGrasp-v0 for N simulations.

    State (per simulation): the object's start height and table position, its lift now and at most, the
    consecutive steps it has been lifted, whether it has succeeded, the arm-hand's table contact, the grasp
    centre's distance from the object, and the last action.
    """

    state_names = (
        "z0", "xy0", "max_lift", "lift", "lifted_steps", "succeeded", "table_contact", "distance", "prev_action",
    )  # fmt: skip

    def __init__(self, spec: ReachGraspTaskSpec, n: int) -> None:
        self.spec, self.n = spec, int(n)
        self.z0 = np.zeros(n)
        self.xy0 = np.zeros((n, 2))
        self.max_lift = np.zeros(n)
        self.lift = np.zeros(n)
        self.lifted_steps = np.zeros(n, dtype=np.int64)
        self.succeeded = np.zeros(n, dtype=bool)
        self.table_contact = np.zeros(n, dtype=bool)
        self.distance = np.zeros(n)
        self.prev_action = np.zeros((n, spec.n_actions))

    def reset_row(self, i: int, object_pos: np.ndarray, table_contact: bool, grasp_offset: np.ndarray) -> None:
        """Start simulation ``i``'s episode: the object at ``object_pos`` (world, m), the grasp centre
        ``grasp_offset`` (m) from it."""
        self.z0[i] = object_pos[2]
        self.xy0[i] = object_pos[:2]
        self.max_lift[i] = self.lift[i] = 0.0
        self.lifted_steps[i] = 0
        self.succeeded[i] = False
        self.table_contact[i] = table_contact
        self.distance[i] = _norm(np.asarray(grasp_offset, dtype=float)[None])[0]
        self.prev_action[i] = 0.0

    def after_physics(
        self, object_pos: np.ndarray, grasp_offset: np.ndarray, table_contact: np.ndarray, dropped: np.ndarray
    ) -> np.ndarray:
        """After the physics: lift, drops, success, table contact and grasp distance; returns the dropped flags.

        Args:
            object_pos: (N, 3) object centres (world, m); grasp_offset: (N, 3) the grasp centre's offset from the
            object (m); table_contact: (N,) arm or hand touching the table; dropped: (N,) flags so far.
        """
        s = self.spec
        lift = object_pos[:, 2] - self.z0
        self.lift = lift
        self.max_lift = np.maximum(self.max_lift, lift)
        self.lifted_steps = np.where(lift >= s.lift_height_m, self.lifted_steps + 1, 0)
        dx, dy = object_pos[:, 0] - self.xy0[:, 0], object_pos[:, 1] - self.xy0[:, 1]
        dropped = (
            dropped
            | (lift < -s.fell_m)  # fell off the table's level
            | ((self.max_lift >= s.fall_back_after_m) & (lift < self.max_lift - s.fall_back_m))  # fell back
            | (dx * dx + dy * dy > s.pushed_m * s.pushed_m)  # pushed away
        )
        self.succeeded = self.succeeded | (~dropped & (self.lifted_steps >= s.hold_steps))
        self.table_contact = np.asarray(table_contact, dtype=bool)
        self.distance = _norm(grasp_offset)
        return dropped

    def reward_terms(self, action: np.ndarray, in_contact: np.ndarray, dropped: np.ndarray) -> dict[str, np.ndarray]:
        """The reward terms (N,) each (ReachGraspEnv's docstring); remembers ``action`` for the next action rate."""
        s, w = self.spec, self.spec.reward_weights
        terms = {
            "reach": -w["reach"] * self.distance,
            "contact": w["contact"] * in_contact.sum(axis=1).astype(np.float64) / in_contact.shape[1],
            "lift": w["lift"] * np.minimum(1.0, np.maximum(0.0, self.lift / s.lift_height_m)),
            "hold": np.where(self.lifted_steps > 0, w["hold"], 0.0),
            "success": np.where(self.succeeded, w["success"], 0.0),
            "drop": np.where(dropped, -w["drop"], 0.0),
            "action_rate": -w["action_rate"] * (row_dots(action - self.prev_action) / s.n_actions),
        }
        self.prev_action = np.array(action, dtype=np.float64)
        return terms

    def terminated(self, dropped: np.ndarray) -> np.ndarray:
        """(N,) the episode ends: dropped, or lifted and held (success)."""
        return dropped | self.succeeded

    def info(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The task's info keys (N,) each: ``time_s``, ``lift_m``, ``hold_time_s``, ``grasp_distance_m``,
        ``table_contact``."""
        return {
            "time_s": np.array(t, dtype=np.float64),
            "lift_m": self.lift.copy(),
            "hold_time_s": self.lifted_steps * self.spec.dt,
            "grasp_distance_m": self.distance.copy(),
            "table_contact": self.table_contact.copy(),
        }


def _norm(v: np.ndarray) -> np.ndarray:
    """Row lengths of (N, 3) vectors, in one fixed order per row."""
    return np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2])
