"""Re-simulate a recorded episode from its stored states and actions and check its observations."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.data.features import OBS_ENV_STATE, OBS_STATE, TACTILE_KEY, DatasetLayout
from dexgym.data.recorder import VIDEO_BACKEND, read_metadata


@dataclass
class ReplayReport:
    """Outcome of :func:`replay`.

    Attributes:
        episode: episode index.
        n_frames: frames replayed.
        max_state_error: largest |recorded - replayed| over ``observation.state`` and
            ``observation.environment_state``.
        max_tactile_error: the same over the ``observation.tactile.<finger>`` taxels (N).
        max_qpos_error: the same over the simulator positions.
        initial_state_matched: the reset with the recorded seed reproduced frame 0's state
            (if not, the recorded state was set and the replay went on from it).
        reward_error: largest |recorded - replayed| reward.
    """

    episode: int
    n_frames: int
    max_state_error: float
    max_tactile_error: float
    max_qpos_error: float
    initial_state_matched: bool
    reward_error: float
    errors_per_frame: list[float] = field(default_factory=list)

    def ok(self, atol: float = 1e-5) -> bool:
        return max(self.max_state_error, self.max_tactile_error, self.max_qpos_error, self.reward_error) <= atol


def _episode_frames(dataset: Any, episode: int) -> dict[str, np.ndarray]:
    hf = dataset.hf_dataset
    idx = np.nonzero(np.asarray(hf["episode_index"]) == episode)[0]
    if idx.size == 0:
        raise ValueError(f"episode={episode} is not in the dataset (it has {dataset.num_episodes} episodes)")
    rows = hf.select(idx.tolist()).with_format("numpy")
    cols = [
        c
        for c in rows.column_names
        if c.startswith(("observation.", "action", "sim.", "next.", "episode_seed")) and ".images." not in c
    ]
    return {c: np.asarray(rows[c]) for c in cols}


def replay(dataset: str | Path | Any, episode: int) -> ReplayReport:
    """Replay ``episode`` of a dexgym LeRobot dataset and compare its observations.

    The environment is rebuilt from ``meta/dexgym.json`` (id and kwargs), reset with the
    episode's recorded seed (which redraws the same randomisation), checked against the recorded
    initial simulator state, and stepped with the executed actions (``sim.action``).

    Args:
        dataset: a dataset folder or a loaded ``LeRobotDataset``.
        episode: episode index.
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if isinstance(dataset, str | Path):
        root = Path(dataset)
        meta = read_metadata(root)
        dataset = LeRobotDataset(meta.get("repo_id", "dexgym/local"), root=root, video_backend=VIDEO_BACKEND)
    else:
        root = Path(dataset.root)
        meta = read_metadata(root)
    layout = DatasetLayout.from_metadata(meta)
    frames = _episode_frames(dataset, episode)
    recorded = layout.observation_dict(frames)
    env = gym.make(meta["env_id"], **meta["env_kwargs"])
    seed = int(frames["episode_seed"][0].ravel()[0])
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    q0 = frames["sim.qpos"][0]
    matched = bool(
        np.allclose(u.data.qpos, q0, atol=1e-9) and np.allclose(u.data.qvel, frames["sim.qvel"][0], atol=1e-9)
    )
    if not matched:  # e.g. another MuJoCo build: go on from the recorded state
        u.data.qpos[:] = q0
        u.data.qvel[:] = frames["sim.qvel"][0]
        u.data.time = float(frames["sim.time"][0].ravel()[0])
        import mujoco

        mujoco.mj_forward(u.model, u.data)
    executed = frames["sim.action"]
    n = len(executed)
    err_state = err_tactile = err_qpos = err_reward = 0.0
    per_frame = []
    for t in range(n):
        now = layout.observation_frame(obs)
        e = max(float(np.max(np.abs(now[k] - frames[k][t]))) for k in (OBS_STATE, OBS_ENV_STATE))
        if layout.fingers:
            err_tactile = max(err_tactile, float(np.max(np.abs(obs[TACTILE_KEY] - recorded[TACTILE_KEY][t]))))
        err_qpos = max(err_qpos, float(np.max(np.abs(u.data.qpos - frames["sim.qpos"][t]))))
        err_state = max(err_state, e)
        per_frame.append(e)
        obs, reward, term, trunc, _ = env.step(executed[t])
        err_reward = max(err_reward, abs(float(reward) - float(frames["next.reward"][t].ravel()[0])))
        if (term or trunc) and t < n - 1:
            break
    env.close()
    return ReplayReport(episode, n, err_state, err_tactile, err_qpos, matched, err_reward, per_frame)
