"""Vectorised task logic of ReachGrasp-v0 (lift tracking, drops, success, rewards, the vision noise).

Mirrors :class:`~dexgym.envs.reach_grasp.ReachGraspEnv`'s hooks over N simulations with the
per-episode state as (N,) arrays, in the scalar code's operation order (bit-identical results,
``tests/test_reach_grasp.py``). The vision noise of each simulation is drawn from that simulation's
own generator in the scalar env's order (six normals per observation), so observations match too.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from gymnasium.vector import AutoresetMode

from dexgym.envs.batch_math import row_dots
from dexgym.envs.reach_grasp import ReachGraspEnv, vision_estimate
from dexgym.vector.env import DexHandVectorEnv


class ReachGraspVectorEnv(DexHandVectorEnv):
    """``dexgym/ReachGrasp-v0`` for N simulations (see :class:`~dexgym.envs.reach_grasp.ReachGraspEnv`)."""

    env_class: ClassVar[type[ReachGraspEnv]] = ReachGraspEnv

    def _task_init(self) -> None:
        w, n = self.worker, self.num_envs
        self._z0 = np.zeros(n)
        self._xy0 = np.zeros((n, 2))
        self._max_lift = np.zeros(n)
        self._lift = np.zeros(n)
        self._hold_steps = np.zeros(n, dtype=np.int64)
        self._succeeded = np.zeros(n, dtype=bool)
        self._table = np.zeros(n, dtype=bool)
        self._distance = np.zeros(n)
        self._prev_action = np.zeros((n, self._n_act))
        self._grasp_slice = w.scene.sensor_grasp_centre
        self._table_adr = w.scene.sensor_table_contact
        self._pushed_sq = w.pushed_m**2

    def _capture_task(self, i: int) -> None:
        w = self.worker
        self._z0[i] = w._z0
        self._xy0[i] = w._xy0
        self._max_lift[i] = w._max_lift
        self._lift[i] = w._lift
        self._hold_steps[i] = w._hold_steps
        self._succeeded[i] = w._succeeded
        self._table[i] = w._table_contact
        self._distance[i] = w._distance
        self._prev_action[i] = w._prev_action

    def _after_physics(self) -> None:
        w = self.worker
        p = self.object_pos
        lift = p[:, 2] - self._z0
        self._lift = lift
        self._max_lift = np.where(lift > self._max_lift, lift, self._max_lift)
        self._hold_steps = np.where(lift >= w.lift_height_m, self._hold_steps + 1, 0)
        dx, dy = p[:, 0] - self._xy0[:, 0], p[:, 1] - self._xy0[:, 1]
        drop = (
            (lift < -w.fell_m)
            | ((self._max_lift >= w.fall_back_after_m) & (lift < self._max_lift - w.fall_back_m))
            | (dx * dx + dy * dy > self._pushed_sq)
        )
        self._dropped |= drop
        self._succeeded |= ~self._dropped & (self._hold_steps >= w._hold_steps_needed)
        self._table = self._sensordata[:, self._table_adr] > 0.0
        self._distance = self._grasp_distance()

    def _grasp_distance(self) -> np.ndarray:
        g = self._sensordata[:, self._grasp_slice]
        return np.sqrt(g[:, 0] * g[:, 0] + g[:, 1] * g[:, 1] + g[:, 2] * g[:, 2])

    def _reward_terms(self, action: np.ndarray) -> dict[str, np.ndarray]:
        w, wt = self.worker, self.reward_weights
        touching = self._tac.in_contact
        terms = {
            "reach": -wt["reach"] * self._distance,
            "contact": wt["contact"] * touching.sum(axis=1).astype(np.float64) / self.n_fingers,
            "lift": wt["lift"] * np.minimum(1.0, np.maximum(0.0, self._lift / w.lift_height_m)),
            "hold": np.where(self._hold_steps > 0, wt["hold"], 0.0),
            "success": np.where(self._succeeded, wt["success"], 0.0),
            "drop": np.where(self._dropped, -wt["drop"], 0.0),
            "action_rate": -wt["action_rate"] * (row_dots(action - self._prev_action) / self._n_act),
        }
        self._prev_action = action.copy()
        return terms

    def _success(self) -> np.ndarray:
        return self._succeeded.copy()

    def _terminated(self) -> np.ndarray:
        return self._dropped | self._succeeded

    def _task_info(self) -> dict[str, np.ndarray]:
        return {
            "time_s": self._time.copy(),
            "lift_m": self._lift.copy(),
            "hold_time_s": self._hold_steps * self.dt,
            "grasp_distance_m": self._distance.copy(),
            "table_contact": self._table.copy(),
        }

    def _observation(self):
        flat, self._flat = self._flat, False
        try:
            obs = super()._observation()
        finally:
            self._flat = flat
        sp, sr = self.worker.object_pose_noise
        if self._observe_state and (sp > 0 or sr > 0):
            # rows about to be reset (NEXT_STEP) get the reset's own observation: no draw from their stream
            skip = self._autoreset if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.zeros(self.num_envs, bool)
            pos, quat = obs["object_pos"], obs["object_quat"]
            for i in np.flatnonzero(~skip):
                pos[i], quat[i] = vision_estimate(self._rngs[i], pos[i], quat[i], sp, sr)
        if flat:
            n = self.num_envs
            return np.concatenate([obs[k].reshape(n, -1) for k in self._obs_keys], axis=1)
        return obs
