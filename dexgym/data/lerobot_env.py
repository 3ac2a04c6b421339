"""dexgym as a LeRobot simulator: ``lerobot-eval`` rolls out a LeRobot policy in a dexgym env.

    lerobot-eval --env.discover_packages_path=dexgym.data --env.type=dexgym --env.task=Grasp-v0 \\
        --env.dataset=datasets/grasp_qp --policy.path=outputs/act_grasp/checkpoints/last/pretrained_model \\
        --eval.n_episodes=50 --eval.batch_size=1 --policy.device=cpu

How it plugs in (LeRobot 0.7's ``lerobot.sim``): ``--env.discover_packages_path=dexgym.data`` imports
this module, which registers the env config ``dexgym`` (:class:`DexgymEnvConfig`, LeRobot's draccus
choice registry) and the simulator integration ``dexgym`` -- this module, with the interface of
LeRobot's in-tree integrations (``env_fns``, ``canonical_observation``, ``sim_settings``), under the
name ``lerobot.sim.integrations.dexgym`` that ``SimConfig`` looks it up by. LeRobot's own
``LocalVectorEnv`` then runs the envs (in worker processes with ``--eval.use_async_envs``; the
factories are this module's functions, importable there), checks the checkpoint's features against
the env's, and records metrics and videos as for its own benchmarks.

The observations are exactly a dataset's frames (:class:`dexgym.data.DatasetLayout`):
``observation.state``, ``observation.environment_state``, ``observation.tactile.<finger>`` and the
dataset's cameras, so a policy trained by ``lerobot-train`` on a ``dexgym.collect`` dataset runs
without ``--rename_map``. ``--env.dataset`` takes the env id, kwargs and layout (cameras, image
size) from that dataset's ``meta/dexgym.json``; without it the env is ``dexgym/<task>`` with
``--env.env_kwargs``. ``observation.images.view`` (``--env.view_height``, 0 to drop it) is the scene
with the tactile heat maps beside it: LeRobot's evaluation videos are made from the first image
observation, so without it (and without a dataset camera) ``lerobot-eval`` has nothing to film;
policies that did not train on it ignore it.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import dexgym
from dexgym.data.features import IMAGE_PREFIX, TACTILE_KEY, DatasetLayout, action_names

VIEW_KEY = IMAGE_PREFIX + "view"


def _env_spec(task: str, dataset: str | None, env_kwargs: dict[str, Any] | None) -> tuple[str, dict, dict | None]:
    """(env id, kwargs, dataset metadata or None) of a task, from the dataset if given."""
    meta = None
    if dataset:
        from dexgym.data.recorder import read_metadata

        meta = read_metadata(dataset)
        env_id, kwargs = meta["env_id"], dict(meta["env_kwargs"])
        if task and env_id.split("/")[-1] != task.split("/")[-1]:
            raise ValueError(f"--env.task={task!r} but --env.dataset={dataset} holds {env_id} episodes")
    else:
        env_id = task if "/" in task else f"dexgym/{task}"
        kwargs = {}
    if env_id not in gym.registry:
        raise ValueError(
            f"--env.task={task!r}: {env_id} is not a dexgym env; expected one of {sorted(dexgym.ENV_SPECS)}"
        )
    return env_id, {**kwargs, **(env_kwargs or {})}, meta


class LeRobotView(gym.Env):
    """A dexgym env whose observations are a dataset's frames (LeRobot's keys), for ``lerobot-eval``.

    Args:
        task: env name (``Grasp-v0``) or id (``dexgym/Grasp-v0``).
        dataset: a dexgym dataset folder; its env id, kwargs and layout are used.
        env_kwargs: kwargs overriding (or, without a dataset, giving) the env's.
        view_height: height of ``observation.images.view`` (pixels; 0: none).
    """

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(
        self,
        task: str,
        dataset: str | None = None,
        env_kwargs: dict[str, Any] | None = None,
        view_height: int = 240,
    ) -> None:
        env_id, kwargs, meta = _env_spec(task, dataset, env_kwargs)
        self.env = gym.make(env_id, **kwargs)
        self.layout = DatasetLayout.from_metadata(meta) if meta else DatasetLayout.from_env(self.env)
        if self.layout != DatasetLayout.from_env(self.env, self.layout.cameras, self.layout.image_size):
            raise ValueError(f"{env_id} with {kwargs} does not observe what {dataset} recorded")
        u = self.env.unwrapped
        self.task_description = u.describe_task()
        self.task = env_id
        self._max_episode_steps = self.env.spec.max_episode_steps
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / u.dt))}
        self.action_space = spaces.Box(-1.0, 1.0, self.env.action_space.shape, np.float32)
        obs_spaces: dict[str, spaces.Space] = {}
        for key, ft in self.layout.observation_features().items():
            if ft["dtype"] == "image":
                obs_spaces[key] = spaces.Box(0, 255, tuple(ft["shape"]), np.uint8)
            else:
                obs_spaces[key] = spaces.Box(-np.inf, np.inf, tuple(ft["shape"]), np.float32)
        self.view_height = int(view_height)
        self._renderers: dict[tuple[int, int], Any] = {}
        self._camera = self._first_camera()
        if self.view_height > 0:
            obs_spaces[VIEW_KEY] = spaces.Box(0, 255, self._view_shape(), np.uint8)
        self.observation_space = spaces.Dict(obs_spaces)

    def _first_camera(self) -> str:
        import mujoco

        m = self.env.unwrapped.model
        return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, 0)

    def _view_shape(self) -> tuple[int, int, int]:
        shape = self.env.unwrapped.dict_observation_space.get(TACTILE_KEY)
        return self._view(None if shape is None else np.zeros(shape.shape), self.view_height).shape

    def _render(self, camera: str, h: int, w: int) -> np.ndarray:
        from dexgym.data.video import SceneRenderer

        renderer = self._renderers.get((h, w))
        if renderer is None:
            renderer = self._renderers[(h, w)] = SceneRenderer(self.env.unwrapped.model, h, w)
        return renderer.render(self.env.unwrapped.data, camera)

    def _view(self, taxels: np.ndarray | None, h: int, scene: np.ndarray | None = None) -> np.ndarray:
        from dexgym.data.video import side_by_side

        w = h * 4 // 3
        scene = np.zeros((h, w, 3), np.uint8) if scene is None else scene
        return side_by_side(scene, taxels, list(self.layout.fingers))

    def _observation(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = dict(self.layout.observation_frame(obs))
        h, w = self.layout.image_size
        for cam, key in zip(self.layout.cameras, self.layout.image_features, strict=True):
            out[key] = self._render(cam, h, w)
        if self.view_height > 0:
            vh = self.view_height
            scene = self._render(self._camera, vh, vh * 4 // 3)
            out[VIEW_KEY] = self._view(obs.get(TACTILE_KEY), vh, scene)
        return out

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        return self._observation(obs), {"is_success": bool(info.get("is_success", False))}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(np.asarray(action, dtype=np.float32))
        metrics = {"dropped": float(info.get("dropped", False)), "grip_force_n": float(info.get("grip_force", 0.0))}
        out = {"is_success": bool(info.get("is_success", False)), "metrics": metrics}
        return self._observation(obs), float(reward), bool(terminated), bool(truncated), out

    def render(self) -> np.ndarray:
        vh = self.view_height or 240
        return self._view(None, vh, self._render(self._camera, vh, vh * 4 // 3))

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers = {}
        self.env.close()


# ---------------------------------------------------------------------- the simulator integration
def _make(task: str, dataset: str | None, env_kwargs: dict[str, Any] | None, view_height: int) -> LeRobotView:
    return LeRobotView(task, dataset, env_kwargs, view_height)


def env_fns(
    task: str,
    n_envs: int,
    dataset: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    view_height: int = 240,
) -> dict[str, dict[int, list[Callable[[], gym.Env]]]]:
    """``n_envs`` factories of :class:`LeRobotView`, as ``{task: {0: [factory, ...]}}`` (LeRobot's integration API)."""
    _env_spec(task, dataset, env_kwargs)  # fail here, in the main process, on a bad task or dataset
    make = partial(_make, task, dataset, dict(env_kwargs or {}), int(view_height))
    return {task: {0: [make] * n_envs}}


def canonical_observation(obs: dict[str, Any]) -> dict[str, np.ndarray]:
    """The observation with LeRobot keys: a :class:`LeRobotView` already has them (images uint8, the rest float32)."""
    out = {}
    for key, value in obs.items():
        value = np.asarray(value)
        out[key] = np.ascontiguousarray(value if value.dtype == np.uint8 else value.astype(np.float32))
    return out


def sim_settings(task: str, dataset: str | None = None, env_kwargs: dict[str, Any] | None = None, **_: Any) -> dict:
    """The task's control rate, state and action names and robot (LeRobot's ``sim_settings``)."""
    env_id, kwargs, meta = _env_spec(task, dataset, env_kwargs)
    env = gym.make(env_id, **kwargs)
    try:
        u = env.unwrapped
        layout = DatasetLayout.from_metadata(meta) if meta else DatasetLayout.from_env(env)
        control = getattr(u, "control", "position")
        return {
            "fps": int(round(1.0 / u.dt)),
            "control_mode": "position",  # normalised joint set-points (torque mode: normalised torques)
            "semantics": f"dexgym-{control}-v1",
            "state_names": list(layout.state_names),
            "action_names": action_names(env),
            "robot_type": u.hand.name,
        }
    finally:
        env.close()


# ---------------------------------------------------------------------- the env config
try:
    from lerobot.envs.configs import EnvConfig
except ImportError:  # lerobot is not installed: the module still gives LeRobotView
    EnvConfig = None

if EnvConfig is not None:
    # SimConfig finds an integration as the module lerobot.sim.integrations.<type>: this one.
    sys.modules.setdefault("lerobot.sim.integrations.dexgym", sys.modules[__name__])

if EnvConfig is not None and "dexgym" not in EnvConfig.get_known_choices():

    @EnvConfig.register_subclass("dexgym")
    @dataclass
    class DexgymEnvConfig(EnvConfig):
        """A dexgym env for ``lerobot-eval``: ``--env.type=dexgym --env.task=Grasp-v0 [--env.dataset=DIR]``.

        ``task``: the env name or id; ``dataset``: the dexgym dataset the policy was trained on (its env
        kwargs and observation layout are used); ``env_kwargs``: env kwargs on top (JSON on the command
        line, e.g. ``--env.env_kwargs='{"object": "bottle"}'``); ``view_height``: pixels of the video view
        (0: none).
        """

        task: str | None = "Grasp-v0"
        fps: int = 25
        dataset: str | None = None
        env_kwargs: dict[str, Any] = field(default_factory=dict)
        view_height: int = 240

        def __post_init__(self) -> None:
            if self.dataset is not None:
                if not Path(self.dataset).is_dir():
                    raise ValueError(f"--env.dataset={self.dataset}: no such dataset folder")
                self.dataset = str(Path(self.dataset).resolve())  # worker processes may start elsewhere
            if self.view_height < 0:
                raise ValueError(f"--env.view_height={self.view_height} must be >= 0")

        @property
        def gym_id(self) -> str:
            return self.task if "/" in (self.task or "") else f"dexgym/{self.task}"

        def sim_settings(self) -> dict[str, Any]:
            kwargs = {"dataset": self.dataset, "env_kwargs": dict(self.env_kwargs), "view_height": self.view_height}
            return {"type": "dexgym", "task": self.task, "kwargs": kwargs}
