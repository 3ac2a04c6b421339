"""Record N episodes at once from a native vector env into one LeRobot dataset, crash-safely.

:class:`RecordVectorEpisodes` keeps one frame buffer per simulation and hands every finished
episode to :meth:`dexgym.data.recorder.RecordEpisodes.save_episode` -- the single-env recorder's own
writer: the same features, metadata (``meta/dexgym.json``), resume checks and the same crash safety
(each finished episode is saved and the dataset finalized before the next one starts, so a kill
loses only the up to N episodes in flight). Frames are made by :func:`dexgym.data.features.make_frame`
exactly as for a single env, from simulation i's observation, state (``sim.qpos``, ``sim.qvel``,
``sim.time`` before the step), the float32 action and what followed.

The vector env runs with ``autoreset_mode=DISABLED``: the recorder resets finished simulations
itself, each recorded episode with its own seed (``base_seed + k`` in the order episodes are
started, skipping seeds already in a resumed dataset), so every episode replays with
:func:`dexgym.data.replay` in a single env.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from dexgym.data.features import make_frame
from dexgym.data.recorder import RecordEpisodes
from dexgym.vector.env import DexHandVectorEnv


class RecordVectorEpisodes:
    """Record the episodes of a :class:`DexHandVectorEnv`'s simulations into a dataset at ``root``.

    Args:
        venv: the vector env, ``autoreset_mode=DISABLED``, ``Dict`` observations.
        env: a single env of the same id and kwargs (``gym.make``): it names the dataset's env id and
            kwargs and gives the feature layout (it is never stepped).
        root, repo_id, task, policy_name, policy_config, only_success, base_seed: as
            :class:`~dexgym.data.recorder.RecordEpisodes`.

    Simulations whose episode is not to be recorded (``start(..., record=False)``) run unrecorded.
    """

    def __init__(
        self,
        venv: DexHandVectorEnv,
        env: gym.Env,
        root: str | Path,
        repo_id: str = "dexgym/local",
        task: str | None = None,
        policy_name: str = "unknown",
        policy_config: dict[str, Any] | None = None,
        only_success: bool = False,
        base_seed: int = 0,
    ) -> None:
        if venv.autoreset_mode != AutoresetMode.DISABLED:
            raise ValueError(
                "RecordVectorEpisodes needs autoreset_mode=DISABLED (it resets with seeds), "
                f"got {venv.autoreset_mode.name}"
            )
        if venv.flat_obs:
            raise ValueError("recording needs Dict observations: make the vector env with flat_obs=False")
        self.venv, self.env = venv, env
        self.writer = RecordEpisodes(
            env,
            root,
            repo_id=repo_id,
            task=task,
            policy_name=policy_name,
            policy_config=policy_config,
            only_success=only_success,
            base_seed=base_seed,
        )
        self.task = self.writer.task
        n = venv.num_envs
        self.recording = np.zeros(n, dtype=bool)
        self.seeds: list[int | None] = [None] * n
        self._frames: list[list[dict[str, Any]]] = [[] for _ in range(n)]
        self._returns = np.zeros(n)
        self._states: list[dict[str, Any] | None] = [None] * n
        self._obs: dict[str, np.ndarray] | None = None
        meta = self.writer._meta
        self._used = {int(e["seed"]) for e in meta["episodes"]}
        done = len(meta["episodes"]) + int(meta["discarded_unsuccessful"])
        self._next_seed = max([self.writer.base_seed + done, *(s + 1 for s in self._used)])

    @property
    def num_episodes(self) -> int:
        """Episodes saved so far (including those of a resumed dataset)."""
        return self.writer.num_episodes

    def _take_seed(self) -> int:
        while self._next_seed in self._used:
            self._next_seed += 1
        seed = self._next_seed
        self._used.add(seed)
        self._next_seed += 1
        return seed

    def start(self, mask: np.ndarray, record: bool = True) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset the simulations of ``mask``: recorded episodes with fresh seeds, or unrecorded ones.

        Returns the vector env's (observation, info) after the reset.
        """
        mask = np.asarray(mask, dtype=bool)
        n = self.venv.num_envs
        seeds: list[int | None] = [None] * n
        for i in np.flatnonzero(mask):
            seeds[i] = self._take_seed() if record else None
            self.seeds[i] = seeds[i]
            self.recording[i] = record
            self._frames[i] = []
            self._returns[i] = 0.0
        obs, info = self.venv.reset(seed=seeds, options={"reset_mask": mask})
        for i in np.flatnonzero(mask):
            self._states[i] = self.venv.sim_state(int(i))
        self._obs = obs
        return obs, info

    def step(
        self,
        actions: np.ndarray,
        diagnostics: list[dict[str, Any]] | None = None,
        expert_actions: np.ndarray | None = None,
    ):
        """Step every simulation; record the recorded ones; save each recorded episode that ends.

        Args:
            actions: (N, n_actuators) actions (recorded as the float32 the env receives).
            diagnostics: per simulation the policy's diagnostics for this action (``solve_time_s``,
                ``status``), also passed to the env's ``info`` as ``expert_<key>``.
            expert_actions: (N, n_actuators) the policy's own actions when ``actions`` add noise to
                them (recorded as ``action``, the executed ones as ``sim.action``); default: ``actions``.

        Returns:
            (observations, rewards, terminated, truncated, info, finished) where ``finished`` lists
            ``(simulation, success, recorded)`` for every episode that ended.
        """
        if self._obs is None:
            raise RuntimeError("call start() before step()")
        venv, n = self.venv, self.venv.num_envs
        actions = np.asarray(actions, dtype=np.float32)
        diags = list(diagnostics) if diagnostics is not None else [{}] * n
        venv.set_policy_diagnostics(diags)
        prev_obs = self._obs
        obs, reward, terminated, truncated, info = venv.step(actions)
        success = np.asarray(info["is_success"], dtype=bool)
        finished = []
        for i in range(n):
            if self.recording[i]:
                self._frames[i].append(
                    make_frame(
                        self.env,
                        {k: v[i] for k, v in prev_obs.items()},
                        self._states[i],
                        actions[i],
                        float(reward[i]),
                        bool(terminated[i]),
                        bool(truncated[i]),
                        {"is_success": bool(success[i])},
                        int(self.seeds[i]),
                        diags[i] or {},
                        self.task,
                        None if expert_actions is None else expert_actions[i],
                    )
                )
                self._returns[i] += float(reward[i])
                self._states[i] = venv.sim_state(i)
            if terminated[i] or truncated[i]:
                if self.recording[i]:
                    frames, self._frames[i] = self._frames[i], []
                    self.writer.save_episode(frames, int(self.seeds[i]), float(self._returns[i]), bool(success[i]))
                finished.append((i, bool(success[i]), bool(self.recording[i])))
                self.recording[i] = False
        self._obs = obs
        return obs, reward, terminated, truncated, info, finished
