"""The native vector env of ReachGrasp-v0: its task over N simulations, and the vision noise.

The task is written once, on arrays (:mod:`dexgym.envs.reach_grasp_task`): the single env runs it with N = 1,
:class:`ReachGraspVectorEnv` with N (bit-identical results, ``tests/test_reach_grasp.py``). The vision noise of
each simulation is drawn from that simulation's own generator in the scalar env's order (six normals per
observation), so observations match too.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from gymnasium.vector import AutoresetMode

from dexgym.envs.reach_grasp import ReachGraspEnv, vision_estimate
from dexgym.vector.env import DexHandVectorEnv


class ReachGraspVectorEnv(DexHandVectorEnv):
    """``dexgym/ReachGrasp-v0`` for N simulations (see :class:`~dexgym.envs.reach_grasp.ReachGraspEnv`)."""

    env_class: ClassVar[type[ReachGraspEnv]] = ReachGraspEnv
    computed_obs_keys = DexHandVectorEnv.computed_obs_keys | {"palm_pos", "palm_quat"}

    def _task_init(self) -> None:
        super()._task_init()
        self._grasp_slice = self.scene.sensor_grasp_centre
        self._table_adr = self.scene.sensor_table_contact

    def _after_physics(self) -> None:
        sd = self._sensordata
        self._dropped = self.task.after_physics(
            self.object_pos, sd[:, self._grasp_slice], sd[:, self._table_adr] > 0.0, self._dropped
        )

    def _reward_terms(self, action: np.ndarray) -> dict[str, np.ndarray]:
        return self.task.reward_terms(action, self._tac.in_contact, self._dropped)

    def _success(self) -> np.ndarray:
        return self.task.succeeded.copy()

    def _terminated(self) -> np.ndarray:
        return self.task.terminated(self._dropped)

    def _task_info(self) -> dict[str, np.ndarray]:
        return self.task.info(self._time)

    def _task_observation(self, obs: dict[str, np.ndarray]) -> None:
        palm = self._sensordata[:, self.scene.sensor_palm]
        obs["palm_pos"], obs["palm_quat"] = palm[:, 0:3].copy(), palm[:, 3:7].copy()
        sp, sr = self.worker.object_pose_noise
        if self._observe_state and (sp > 0 or sr > 0):
            # rows about to be reset (NEXT_STEP) get the reset's own observation: no draw from their stream
            skip = self._autoreset if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.zeros(self.num_envs, bool)
            pos, quat = obs["object_pos"], obs["object_quat"]
            for i in np.flatnonzero(~skip):
                pos[i], quat[i] = vision_estimate(self._rngs[i], pos[i], quat[i], sp, sr)
