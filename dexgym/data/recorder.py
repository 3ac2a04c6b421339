"""Record the episodes of any policy into a LeRobot v3 dataset, crash-safely and exactly once.

:class:`RecordEpisodes` is a Gymnasium wrapper: every ``step`` becomes a frame (see
:mod:`dexgym.data.features`), and at the end of an episode the frames go through LeRobot's own
writer (``LeRobotDataset.create``/``resume``, ``add_frame``, ``save_episode``, ``finalize``).

Crash safety. LeRobot keeps a parquet file open across episodes and writes its footer only in
``finalize``: a process killed mid-collection would leave every episode of that file unreadable.
We therefore finalize after *every* episode and resume for the next one, so each episode lands in
its own closed data file. Each episode is committed exactly once (:mod:`dexgym.data.journal`): a kill
at any point -- during the simulation, inside LeRobot's write, between it and ``meta/dexgym.json`` --
leaves every finished episode in the dataset once, and the next collection (or :func:`recover`)
finishes or undoes the interrupted commit. ``meta/dexgym.json`` records the env id and kwargs, the
policy and its config, the seeds, the dexgym version, the observation layout and the tactile
geometry, and one entry per episode (index, seed, length, return, success).
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import dexgym
from dexgym.data import journal
from dexgym.data.features import (
    LAYOUT_VERSION,
    STATUS_CODES,
    DatasetLayout,
    lerobot_features,
    make_frame,
    sim_state,
)
from dexgym.data.journal import META_FILE, DatasetLock, staging_dir, write_json_atomic

VIDEO_BACKEND = "pyav"  # numeric datasets need no video decoder; avoids probing torchcodec


def _plain(x: Any) -> Any:
    """JSON-compatible plain data (lists for arrays and tuples) for comparisons with stored metadata."""
    return json.loads(json.dumps(x, default=journal._json_default))


def read_metadata(root: str | Path) -> dict[str, Any]:
    """The dexgym metadata of a dataset folder.

    Raises:
        ValueError: ``root`` is not a dexgym dataset, or holds an interrupted episode commit (run
            :func:`recover` or the collection again first).
    """
    root = Path(root)
    path = root / "meta" / META_FILE
    if not path.exists():
        raise ValueError(f"{root} is not a dexgym dataset (no meta/{META_FILE})")
    if journal.has_open_commit(root):
        raise ValueError(
            f"{root} holds an interrupted episode commit (a collection was killed while saving, or is saving "
            f"now); repair it with `python -m dexgym.collect --recover --out {root}` or by running the "
            "collection again"
        )
    return json.loads(path.read_text())


def recover(root: str | Path, log: Callable[[str], None] | None = print) -> str:
    """Repair a dataset left by a killed collection (:func:`dexgym.data.journal.recover`), under its lock."""
    root = Path(root)
    lock = DatasetLock()
    if root.is_dir():
        lock.acquire(root)
    try:
        return journal.recover(root, log)
    finally:
        lock.release()


def env_identity(env: gym.Env) -> tuple[str, dict[str, Any]]:
    """(env id, kwargs) of a ``gym.make``-created environment: ``gym.make(id, **kwargs)`` makes it again.

    ``max_episode_steps`` is ``gym.make``'s own argument, not in ``env.spec.kwargs``; it is added when
    it is not the registered one.
    """
    if env.spec is None:
        raise ValueError("RecordEpisodes needs an environment created with gym.make (env.spec is None)")
    kwargs = dict(env.spec.kwargs)
    if env.spec.max_episode_steps != gym.spec(env.spec.id).max_episode_steps:
        kwargs["max_episode_steps"] = env.spec.max_episode_steps
    return env.spec.id, _plain(kwargs)


def prepare_out(root: Path) -> None:
    """Check that a dataset can be written at ``root`` (its parent creatable and writable), or say why not."""
    parent = root.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"--out {root}: cannot create the folder {parent} ({err.strerror})") from None
    if not parent.is_dir():
        raise ValueError(f"--out {root}: {parent} is not a folder")
    for folder in (parent, root) if root.is_dir() else (parent,):
        if not os.access(folder, os.W_OK | os.X_OK):
            raise ValueError(f"--out {root}: {folder} is not writable")


def check_dataset_root(root: Path, env_id: str, env_kwargs: dict[str, Any], expect: dict[str, Any]) -> bool:
    """True if ``root`` holds a dataset to append to, False if it is free to create.

    ``expect`` holds further metadata that must match a resumed dataset (policy, layout).

    Raises:
        ValueError: the path holds something else (a file, a non-empty folder that is not a
            dexgym dataset, or a dexgym dataset of another environment, kwargs, policy or layout).
    """
    if not root.exists():
        return False
    if not root.is_dir():
        raise ValueError(f"--out {root} exists and is not a folder; refusing to overwrite it")
    if not any(root.iterdir()):
        return False
    if not (root / "meta" / META_FILE).exists():
        raise ValueError(f"{root} is not empty and holds no dexgym dataset; refusing to overwrite it")
    meta = json.loads((root / "meta" / META_FILE).read_text())
    if meta["env_id"] != env_id or meta["env_kwargs"] != env_kwargs:
        raise ValueError(
            f"{root} holds a dataset of {meta['env_id']} with kwargs {meta['env_kwargs']}, "
            f"not {env_id} with {env_kwargs}; refusing to mix them (choose another --out)"
        )
    if meta.get("layout", 1) != LAYOUT_VERSION:
        raise ValueError(
            f"{root} holds a dataset of layout {meta.get('layout', 1)}, not {LAYOUT_VERSION}; "
            "refusing to mix them (choose another --out)"
        )
    for key, value in expect.items():
        if meta.get(key) != value:
            raise ValueError(
                f"{root} holds a dataset with {key} = {meta.get(key)!r}, not {value!r}; "
                "refusing to mix them (choose another --out)"
            )
    return True


class RecordEpisodes(gym.Wrapper):
    """Record every episode of the wrapped env into a LeRobot v3 dataset at ``root``.

    Args:
        env: an environment made with ``gym.make`` (its id and kwargs go into the metadata).
        root: dataset folder; an existing dexgym dataset of the same env, kwargs, policy and layout
            is resumed (episodes are appended), anything else there is refused.
        repo_id: LeRobot repository id stored in the metadata.
        task: the task string of every frame (default: the env's task description).
        policy_name: name of the policy whose episodes are recorded.
        policy_config: its configuration (JSON-serialisable).
        diagnostics: a callable returning the policy's per-step diagnostics
            (``solve_time_s``, ``status``), read after each action is chosen.
        only_success: keep only episodes that end with ``info["is_success"]``.
        base_seed: the seed of episode k is ``base_seed + k`` when ``reset`` gets no seed.
        cameras: MuJoCo camera names recorded as ``observation.images.<camera>``.
        image_size: (height, width) of those images, pixels.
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
        cameras: tuple[str, ...] | list[str] = (),
        image_size: tuple[int, int] = (96, 96),
    ) -> None:
        super().__init__(env)
        self.root = Path(root)
        self.env_id, self.env_kwargs = env_identity(env)
        self.layout = DatasetLayout.from_env(env, tuple(cameras), image_size)
        self._check_cameras()
        self.repo_id = repo_id
        self.task = task or env.unwrapped.describe_task()
        self.policy_name, self.policy_config = policy_name, _plain(dict(policy_config or {}))
        self.diagnostics = diagnostics or (lambda: {})
        self.only_success = only_success
        self.base_seed = int(base_seed)
        self.features = lerobot_features(env, self.layout)
        self.fps = int(round(1.0 / env.unwrapped.dt))
        prepare_out(self.root)
        self._lock = DatasetLock()
        expect = {
            "policy": self.policy_name,
            "policy_config": self.policy_config,
            "observation_layout": self.layout.to_metadata(),
        }
        if self.root.is_dir():
            self._lock.acquire(self.root)
        staging = staging_dir(self.root)
        if staging.exists():  # left by a killed first episode, unless another collection is creating it now
            DatasetLock().acquire(staging)
        journal.recover(self.root, log=print)
        self._resume = check_dataset_root(self.root, self.env_id, self.env_kwargs, expect)
        self._meta = json.loads((self.root / "meta" / META_FILE).read_text()) if self._resume else self._new_metadata()
        self._frames: list[dict[str, Any]] = []
        self._obs: Any = None
        self._state: dict[str, np.ndarray] | None = None
        self._images: dict[str, np.ndarray] = {}
        self._renderer: Any = None
        self._seed = 0
        self._return = 0.0

    def _check_cameras(self) -> None:
        import mujoco

        m = self.env.unwrapped.model
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, k) for k in range(m.ncam)]
        for cam in self.layout.cameras:
            if cam not in names:
                raise ValueError(f"--camera {cam!r} is not a camera of {self.env.spec.id}; expected one of {names}")
        h, w = self.layout.image_size
        if self.layout.cameras and not (0 < h <= m.vis.global_.offheight and 0 < w <= m.vis.global_.offwidth):
            raise ValueError(
                f"image size {h}x{w} is invalid; expected 1..{m.vis.global_.offheight} x 1..{m.vis.global_.offwidth}"
            )

    # ------------------------------------------------------------------ metadata
    def _new_metadata(self) -> dict[str, Any]:
        u = self.env.unwrapped
        return {
            "format": "dexgym LeRobot v3 dataset",
            "layout": LAYOUT_VERSION,
            "dexgym_version": dexgym.__version__,
            "repo_id": self.repo_id,
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "policy": self.policy_name,
            "policy_config": self.policy_config,
            "base_seed": self.base_seed,
            "fps": self.fps,
            "task": self.task,
            "observation_layout": self.layout.to_metadata(),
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
    def _render_cameras(self) -> dict[str, np.ndarray]:
        if not self.layout.cameras:
            return {}
        from dexgym.data.video import SceneRenderer

        u = self.env.unwrapped
        if self._renderer is None:
            self._renderer = SceneRenderer(u.model, *self.layout.image_size)
        return {
            key: self._renderer.render(u.data, cam)
            for cam, key in zip(self.layout.cameras, self.layout.image_features, strict=True)
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is None:
            seed = self.base_seed + self.num_episodes + self._meta["discarded_unsuccessful"]
        self._seed = int(seed)
        obs, info = self.env.reset(seed=self._seed, options=options)
        self._frames = []
        self._obs, self._state = obs, sim_state(self.env)
        self._images = self._render_cameras()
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
        frame = make_frame(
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
        frame.update(self._images)
        self._frames.append(frame)
        self._return += float(reward)
        self._obs, self._state = obs, sim_state(self.env)
        self._images = self._render_cameras()
        if terminated or truncated:
            self._commit(bool(info.get("is_success", False)))
        return obs, reward, terminated, truncated, info

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._lock.release()
        super().close()

    def _commit(self, success: bool) -> None:
        frames, self._frames = self._frames, []
        self.save_episode(frames, self._seed, self._return, success)

    def save_episode(self, frames: list[dict[str, Any]], seed: int, episode_return: float, success: bool) -> None:
        """Write one finished episode (its frames, made by :func:`make_frame`), exactly once.

        The episode is readable the moment this returns (see the module docstring). With
        ``only_success`` an unsuccessful episode is counted in the metadata and dropped. Recorders of
        several environments (:mod:`dexgym.vector.record`) call this once per finished episode.
        """
        if not frames:
            return
        if self.only_success and not success:
            self._meta["discarded_unsuccessful"] += 1
            if self._resume:
                write_json_atomic(self.root / "meta" / META_FILE, self._meta)
            return
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        import datasets

        entry = {
            "index": self.num_episodes,
            "seed": int(seed),
            "length": len(frames),
            "success": bool(success),
            "return": float(episode_return),
        }

        def write(ds: Any) -> None:
            for frame in frames:
                ds.add_frame(frame)
            datasets.disable_progress_bars()  # the collector has its own bar (LeRobot re-enables them on load)
            ds.save_episode()
            ds.finalize()  # closes the data file: this episode is now complete on disk

        if self._resume:
            with journal.commit(self.root, entry["index"], entry, self._meta):
                write(LeRobotDataset.resume(self.repo_id, root=self.root, video_backend=VIDEO_BACKEND))
            return
        # The first episode: the dataset is made in a staging folder and renamed into place whole.
        staging = staging_dir(self.root)
        if staging.exists():
            shutil.rmtree(staging)
        ds = LeRobotDataset.create(
            self.repo_id,
            fps=self.fps,
            features=self.features,
            root=staging,
            robot_type=self.env.unwrapped.hand.name,
            use_videos=False,
            video_backend=VIDEO_BACKEND,
        )
        self._lock.release()
        self._lock.acquire(staging)
        write(ds)
        self._meta["episodes"].append(entry)
        write_json_atomic(staging / "meta" / META_FILE, self._meta)
        os.rename(staging, self.root)  # replaces an empty --out folder; the lock follows the folder
        self._resume = True
