"""Record the episodes of any policy into a LeRobot v3 dataset, crash-safely.

:class:`RecordEpisodes` is a Gymnasium wrapper: every ``step`` becomes a frame (see
:mod:`dexgym.data.features`), and at the end of an episode the frames go through LeRobot's own
writer (``LeRobotDataset.create``/``resume``, ``add_frame``, ``save_episode``, ``finalize``).

Crash safety. LeRobot keeps a parquet file open across episodes and writes its footer only in
``finalize``: a process killed mid-collection would leave every episode of that file
unreadable. We therefore finalize after *every* episode and resume for the next one, so each
episode lands in its own closed data file and a kill loses at most the episode in progress.
``meta/dexgym.json`` (written atomically) records the env id and kwargs, the policy and its
config, the seeds, the dexgym version and the tactile layout.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import dexgym
from dexgym.data.features import STATUS_CODES, lerobot_features, make_frame, sim_state, state_keys, state_names

META_FILE = "dexgym.json"
VIDEO_BACKEND = "pyav"  # numeric datasets need no video decoder; avoids probing torchcodec


def _json_default(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return str(x)


def _write_json_atomic(path: Path, payload: dict) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".dexgym", suffix=".json")
    with os.fdopen(fd, "w") as f:
        json.dump(payload, f, indent=2, default=_json_default)
    os.replace(tmp, path)


def read_metadata(root: str | Path) -> dict[str, Any]:
    """The dexgym metadata of a dataset folder (raises ValueError if it is not a dexgym dataset)."""
    path = Path(root) / "meta" / META_FILE
    if not path.exists():
        raise ValueError(f"{root} is not a dexgym dataset (no meta/{META_FILE})")
    return json.loads(path.read_text())


def env_identity(env: gym.Env) -> tuple[str, dict[str, Any]]:
    """(env id, kwargs) of a ``gym.make``-created environment."""
    if env.spec is None:
        raise ValueError("RecordEpisodes needs an environment created with gym.make (env.spec is None)")
    kwargs = json.loads(json.dumps(dict(env.spec.kwargs), default=_json_default))
    return env.spec.id, kwargs


def check_dataset_root(root: Path, env_id: str, env_kwargs: dict[str, Any]) -> bool:
    """True if ``root`` holds a dataset to append to, False if it is free to create.

    Raises:
        ValueError: the path holds something else (a file, a non-empty folder that is not a
            dexgym dataset, or a dexgym dataset of another environment or other kwargs).
    """
    if not root.exists():
        return False
    if not root.is_dir():
        raise ValueError(f"--out {root} exists and is not a folder; refusing to overwrite it")
    if not any(root.iterdir()):
        return False
    meta = read_metadata(root) if (root / "meta" / META_FILE).exists() else None
    if meta is None:
        raise ValueError(f"{root} is not empty and holds no dexgym dataset; refusing to overwrite it")
    if meta["env_id"] != env_id or meta["env_kwargs"] != env_kwargs:
        raise ValueError(
            f"{root} holds a dataset of {meta['env_id']} with kwargs {meta['env_kwargs']}, "
            f"not {env_id} with {env_kwargs}; refusing to mix them (choose another --out)"
        )
    return True


class RecordEpisodes(gym.Wrapper):
    """Record every episode of the wrapped env into a LeRobot v3 dataset at ``root``.

    Args:
        env: an environment made with ``gym.make`` (its id and kwargs go into the metadata).
        root: dataset folder; an existing dexgym dataset of the same env and kwargs is resumed
            (episodes are appended), anything else there is refused.
        repo_id: LeRobot repository id stored in the metadata.
        task: the task string of every frame (default: the env's task description).
        policy_name: name of the policy whose episodes are recorded.
        policy_config: its configuration (JSON-serialisable).
        diagnostics: a callable returning the policy's per-step diagnostics
            (``solve_time_s``, ``status``), read after each action is chosen.
        only_success: keep only episodes that end with ``info["is_success"]``.
        base_seed: the seed of episode k is ``base_seed + k`` when ``reset`` gets no seed.
    """

    def __init__(
        self,
        env: gym.Env,
        root: str | Path,
        repo_id: str = "dexgym/local",
        task: str | None = None,
        policy_name: str = "unknown",
        policy_config: dict[str, Any] | None = None,
        diagnostics: Callable[[], dict[str, Any]] | None = None,
        only_success: bool = False,
        base_seed: int = 0,
    ) -> None:
        super().__init__(env)
        self.root = Path(root)
        self.env_id, self.env_kwargs = env_identity(env)
        self._resume = check_dataset_root(self.root, self.env_id, self.env_kwargs)
        # A dexgym dataset folder holds meta/dexgym.json only once LeRobot has created the dataset.
        self.repo_id = repo_id
        self.task = task or env.unwrapped.describe_task()
        self.policy_name, self.policy_config = policy_name, dict(policy_config or {})
        self.diagnostics = diagnostics or (lambda: {})
        self.only_success = only_success
        self.base_seed = int(base_seed)
        self.features = lerobot_features(env)
        self.fps = int(round(1.0 / env.unwrapped.dt))
        self._meta = read_metadata(self.root) if self._resume else self._new_metadata()
        self._frames: list[dict[str, Any]] = []
        self._obs: Any = None
        self._state: dict[str, np.ndarray] | None = None
        self._seed = 0
        self._return = 0.0

    # ------------------------------------------------------------------ metadata
    def _new_metadata(self) -> dict[str, Any]:
        u = self.env.unwrapped
        return {
            "format": "dexgym LeRobot v3 dataset",
            "dexgym_version": dexgym.__version__,
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "policy": self.policy_name,
            "policy_config": self.policy_config,
            "base_seed": self.base_seed,
            "fps": self.fps,
            "task": self.task,
            "state_keys": state_keys(self.env),
            "state_names": state_names(self.env),
            "status_codes": STATUS_CODES,
            "tactile": u.tactile.metadata() if hasattr(u, "tactile") else None,
            "finger_names": list(u.hand.finger_names),
            "episodes": [],
            "discarded_unsuccessful": 0,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
        }

    @property
    def num_episodes(self) -> int:
        """Episodes saved so far (including those of a resumed dataset)."""
        return len(self._meta["episodes"])

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is None:
            seed = self.base_seed + self.num_episodes + self._meta["discarded_unsuccessful"]
        self._seed = int(seed)
        obs, info = self.env.reset(seed=self._seed, options=options)
        self._frames = []
        self._obs, self._state = obs, sim_state(self.env)
        self._return = 0.0
        return obs, info

    def step(self, action: Any, expert_action: Any = None):
        """Step and record. ``expert_action``: the policy's own action when ``action`` adds noise to it."""
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        # What is recorded is exactly what the env receives: float32, so a replay is bit-identical.
        action = np.asarray(action, dtype=np.float32)
        diag = self.diagnostics()
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._frames.append(
            make_frame(
                self.env,
                self._obs,
                self._state,
                action,
                reward,
                terminated,
                truncated,
                info,
                self._seed,
                diag,
                self.task,
                expert_action,
            )
        )
        self._return += float(reward)
        self._obs, self._state = obs, sim_state(self.env)
        if terminated or truncated:
            self._commit(bool(info.get("is_success", False)))
        return obs, reward, terminated, truncated, info

    def _commit(self, success: bool) -> None:
        frames, self._frames = self._frames, []
        self.save_episode(frames, self._seed, self._return, success)

    def save_episode(self, frames: list[dict[str, Any]], seed: int, episode_return: float, success: bool) -> None:
        """Write one finished episode (its frames, made by :func:`make_frame`) and finalize the dataset.

        The episode is readable the moment this returns (see the module docstring). With
        ``only_success`` an unsuccessful episode is counted in the metadata and dropped. Recorders of
        several environments (:mod:`dexgym.vector.record`) call this once per finished episode.
        """
        if not frames:
            return
        if self.only_success and not success:
            self._meta["discarded_unsuccessful"] += 1
            if self._resume:
                self._save_meta()
            return
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        import datasets

        if self._resume:
            ds = LeRobotDataset.resume(self.repo_id, root=self.root, video_backend=VIDEO_BACKEND)
        else:
            self.root.parent.mkdir(parents=True, exist_ok=True)
            if self.root.exists():  # an empty folder (checked in __init__); LeRobot creates it itself
                self.root.rmdir()
            ds = LeRobotDataset.create(
                self.repo_id,
                fps=self.fps,
                features=self.features,
                root=self.root,
                robot_type=self.env.unwrapped.hand.name,
                use_videos=False,
                video_backend=VIDEO_BACKEND,
            )
            self._resume = True
        for frame in frames:
            ds.add_frame(frame)
        datasets.disable_progress_bars()  # the collector has its own bar (LeRobot re-enables them on load)
        ds.save_episode()
        ds.finalize()  # closes the data file: this episode is now readable whatever happens next
        self._meta["episodes"].append(
            {
                "index": self.num_episodes,
                "seed": int(seed),
                "length": len(frames),
                "success": success,
                "return": float(episode_return),
            }
        )
        self._save_meta()

    def _save_meta(self) -> None:
        path = self.root / "meta" / META_FILE
        path.parent.mkdir(parents=True, exist_ok=True)
        _write_json_atomic(path, self._meta)
