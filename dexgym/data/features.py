"""The LeRobot layout of a dexgym episode, and the conversion of a step into a frame (layout 2).

Features (LeRobot v3; numeric, plus optional camera images):

=================================  ============================  ===========================================
feature                            shape                         content
=================================  ============================  ===========================================
``observation.state``              (n_state,) float32            what the robot senses: joint angles and rates,
                                                                 the palm's world pose (an arm's forward
                                                                 kinematics, ReachGrasp), and each pad's
                                                                 total force, contact centroid
                                                                 (and tangential force) -- the keys of
                                                                 ``STATE_KEYS`` the env observes, in that order
``observation.environment_state``  (n_env,) float32              what only the simulator or the task knows:
                                                                 the episode clock, the goal, the object's pose
                                                                 and twist (every other observation key)
``observation.tactile.<finger>``   (rows * cols,) float32        one fingertip pad's taxel normal forces (N),
                                                                 row-major (names ``r<row>c<col>``)
``observation.images.<camera>``    (h, w, 3) image               MuJoCo's renderer, only with ``--camera``
``action``                         (n_actuators,) float32        the action to imitate: the expert's own
``sim.action``                     (n_actuators,) float32        the action the simulator executed (replay)
``next.reward``                    (1,) float32                  reward of the step
``next.done``                      (1,) bool                     episode ended (terminated or truncated)
``next.terminated``                (1,) bool                     terminated (e.g. dropped)
``next.success``                   (1,) bool                     ``info["is_success"]`` after the step
``sim.qpos`` / ``sim.qvel``        (nq,), (nv,) float64          simulator state *before* the step
``sim.act``                        (na,) float64                 actuator activations (only if na > 0)
``sim.time``                       (1,) float64                  simulator time (s)
``episode_seed``                   (1,) int64                    the seed the episode was reset with
``expert.solve_time_s``            (1,) float32                  the expert's compute time for the action (s)
``expert.status``                  (1,) int64                    expert status code (``meta/dexgym.json``)
=================================  ============================  ===========================================

Why this layout (decisions, 2026-12-18):

* LeRobot's policies (ACT, diffusion) read exactly two vectors, ``observation.state`` (the robot's
  own state) and ``observation.environment_state``, besides camera images; a policy refuses a
  dataset with neither images nor an environment state. The split follows LeRobot's own envs
  (``agent_pos`` / ``environment_state``). The pad totals and centroids are in the *state*: they
  are the robot's own sensors, and a feature of their own would be invisible to those policies.
  Every env observes a clock or a goal, so ``environment_state`` is never empty.
* Tactile: LeRobot's statistics (``meta/stats.json``) reduce a feature over every axis but the
  last, so the (fingers, rows, cols) grid of layout 1 got statistics of shape (cols,). One flat
  vector per fingertip gets one mean/std per taxel, which is what normalisation needs. The
  per-fingertip features follow LeRobot's open tactile proposal (huggingface/lerobot PR #4469,
  roadmap #3832: ``observation.tactile.<sensor>``); its point-set form ``[dx, dy, dz, Fx, Fy, Fz]``
  per sensing point comes from :func:`dexgym.data.tactile_point_sets` with the taxel geometry in
  ``meta/dexgym.json`` (stored once, not in every frame).
* ``action`` is what LeRobot's policies learn; it holds the expert's action. The executed action
  (expert + DART noise, or a DAgger learner's action) is ``sim.action``: LeRobot types every
  ``action*`` key as a policy output, ``sim.*`` keys it ignores. Without noise or a learner the two
  are equal.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

LAYOUT_VERSION = 2
TACTILE_KEY = "tactile"
#: Observation keys that go into ``observation.state``, in this order (those the env observes).
STATE_KEYS = (
    "joint_pos", "joint_vel", "palm_pos", "palm_quat", "tactile_total", "tactile_centroid", "tactile_tangential",
)  # fmt: skip
#: The order of the known ``observation.environment_state`` keys; other keys follow, sorted.
ENV_STATE_ORDER = ("time", "goal", "object_pos", "object_quat", "object_vel", "object_pose")
STATUS_CODES = {"ok": 0, "infeasible": 1, "fallback": 2, "replay": 3, "none": 4, "error": 5}
OBS_STATE, OBS_ENV_STATE = "observation.state", "observation.environment_state"
TACTILE_PREFIX, IMAGE_PREFIX = "observation.tactile.", "observation.images."


def _names(key: str, size: int, joints: list[str], fingers: list[str]) -> list[str]:
    if key in ("joint_pos", "joint_vel") and size == len(joints):
        return [f"{key}.{j}" for j in joints]
    if key == "palm_pos" and size == 3:
        return [f"{key}.{a}" for a in "xyz"]
    if key == "palm_quat" and size == 4:
        return [f"{key}.{a}" for a in "wxyz"]
    if key in ("tactile_total",) and size == len(fingers):
        return [f"{key}.{f}" for f in fingers]
    if key in ("tactile_centroid", "tactile_tangential") and size == 3 * len(fingers):
        return [f"{key}.{f}.{a}" for f in fingers for a in "xyz"]
    return [f"{key}.{i}" for i in range(size)] if size > 1 else [key]


@dataclass(frozen=True)
class DatasetLayout:
    """Where each observation key of an env goes in a dataset frame, and back.

    Attributes:
        state_keys: observation keys flattened into ``observation.state``, in order.
        env_state_keys: observation keys flattened into ``observation.environment_state``.
        shapes: the shape of every observation key.
        fingers: fingertip names, one ``observation.tactile.<finger>`` feature each (empty without
            the taxel grid).
        cameras: camera names, one ``observation.images.<camera>`` each.
        image_size: (height, width) of the camera images.
    """

    state_keys: tuple[str, ...]
    env_state_keys: tuple[str, ...]
    shapes: dict[str, tuple[int, ...]]
    fingers: tuple[str, ...] = ()
    state_names: tuple[str, ...] = ()
    env_state_names: tuple[str, ...] = ()
    cameras: tuple[str, ...] = ()
    image_size: tuple[int, int] = (96, 96)
    _sizes: dict[str, int] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        self._sizes.update({k: int(np.prod(s)) for k, s in self.shapes.items()})

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_env(cls, env: gym.Env, cameras: tuple[str, ...] = (), image_size: tuple[int, int] = (96, 96)):
        """The layout of ``env``'s ``Dict`` observation (``env.unwrapped.dict_observation_space``)."""
        u = env.unwrapped
        space = u.dict_observation_space
        shapes = {k: tuple(int(n) for n in space[k].shape) for k in space.keys()}
        state = tuple(k for k in STATE_KEYS if k in shapes)
        known = [k for k in ENV_STATE_ORDER if k in shapes]
        rest = sorted(k for k in shapes if k not in state and k not in known and k != TACTILE_KEY)
        env_state = tuple(known + rest)
        joints, fingers = list(u.hand.joint_names), list(u.hand.finger_names)
        tactile = TACTILE_KEY in shapes
        if tactile and shapes[TACTILE_KEY][0] != len(fingers):
            raise ValueError(f"tactile shape {shapes[TACTILE_KEY]} does not have one pad per finger {fingers}")
        return cls(
            state_keys=state,
            env_state_keys=env_state,
            shapes=shapes,
            fingers=tuple(fingers) if tactile else (),
            state_names=tuple(n for k in state for n in _names(k, int(np.prod(shapes[k])), joints, fingers)),
            env_state_names=tuple(n for k in env_state for n in _names(k, int(np.prod(shapes[k])), joints, fingers)),
            cameras=tuple(cameras),
            image_size=(int(image_size[0]), int(image_size[1])),
        )

    @classmethod
    def from_metadata(cls, meta: Mapping[str, Any]) -> DatasetLayout:
        """The layout recorded in a dataset's ``meta/dexgym.json``."""
        version = meta.get("layout", 1)
        if version != LAYOUT_VERSION:
            raise ValueError(
                f"dataset layout {version} is not supported (this dexgym reads layout {LAYOUT_VERSION}: "
                "observation.environment_state, observation.tactile.<finger>, sim.action); collect it again"
            )
        lay = meta["observation_layout"]
        return cls(
            state_keys=tuple(lay["state_keys"]),
            env_state_keys=tuple(lay["environment_state_keys"]),
            shapes={k: tuple(v) for k, v in lay["shapes"].items()},
            fingers=tuple(lay["fingers"]),
            state_names=tuple(lay["state_names"]),
            env_state_names=tuple(lay["environment_state_names"]),
            cameras=tuple(lay.get("cameras", ())),
            image_size=tuple(lay.get("image_size", (96, 96))),
        )

    def to_metadata(self) -> dict[str, Any]:
        return {
            "state_keys": list(self.state_keys),
            "environment_state_keys": list(self.env_state_keys),
            "shapes": {k: list(v) for k, v in self.shapes.items()},
            "fingers": list(self.fingers),
            "state_names": list(self.state_names),
            "environment_state_names": list(self.env_state_names),
            "cameras": list(self.cameras),
            "image_size": list(self.image_size),
        }

    # ------------------------------------------------------------------ features
    @property
    def tactile_shape(self) -> tuple[int, int, int] | None:
        return self.shapes.get(TACTILE_KEY)  # type: ignore[return-value]

    @property
    def tactile_features(self) -> list[str]:
        return [TACTILE_PREFIX + f for f in self.fingers]

    @property
    def image_features(self) -> list[str]:
        return [IMAGE_PREFIX + c for c in self.cameras]

    def observation_features(self) -> dict[str, dict[str, Any]]:
        """The ``observation.*`` part of the LeRobot ``features`` dict."""
        feats: dict[str, dict[str, Any]] = {
            OBS_STATE: {"dtype": "float32", "shape": (len(self.state_names),), "names": list(self.state_names)},
            OBS_ENV_STATE: {
                "dtype": "float32",
                "shape": (len(self.env_state_names),),
                "names": list(self.env_state_names),
            },
        }
        shape = self.tactile_shape
        if shape is not None:
            _, rows, cols = shape
            names = [f"r{r}c{c}" for r in range(rows) for c in range(cols)]
            for key in self.tactile_features:
                feats[key] = {"dtype": "float32", "shape": (rows * cols,), "names": names}
        h, w = self.image_size
        for key in self.image_features:
            feats[key] = {"dtype": "image", "shape": (h, w, 3), "names": ["height", "width", "channels"]}
        return feats

    # ------------------------------------------------------------------ conversion
    def observation_frame(self, obs: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``observation.state``, ``observation.environment_state`` and the tactile features of one observation."""
        out = {
            OBS_STATE: np.concatenate([np.ravel(obs[k]) for k in self.state_keys]).astype(np.float32),
            OBS_ENV_STATE: np.concatenate([np.ravel(obs[k]) for k in self.env_state_keys]).astype(np.float32),
        }
        if self.fingers:
            grid = np.asarray(obs[TACTILE_KEY], dtype=np.float32)
            for k, key in enumerate(self.tactile_features):
                out[key] = grid[k].ravel()
        return out

    def observation_dict(self, columns: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The inverse of :meth:`observation_frame` on a batch: ``{obs key: (N, *shape)}``.

        ``columns`` holds the dataset's ``observation.*`` columns, each (N, size).
        """
        out: dict[str, np.ndarray] = {}
        for feature, keys in ((OBS_STATE, self.state_keys), (OBS_ENV_STATE, self.env_state_keys)):
            flat = np.asarray(columns[feature])
            n, start = len(flat), 0
            for k in keys:
                size = self._sizes[k]
                out[k] = flat[:, start : start + size].reshape(n, *self.shapes[k])
                start += size
        if self.fingers:
            shape = self.tactile_shape
            assert shape is not None
            pads = [np.asarray(columns[key]).reshape(-1, *shape[1:]) for key in self.tactile_features]
            out[TACTILE_KEY] = np.stack(pads, axis=1)
        return out

    def flat_policy_input(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        """``observation.state`` then ``observation.environment_state`` of one observation, as one vector."""
        return np.concatenate([np.ravel(obs[k]) for k in (*self.state_keys, *self.env_state_keys)]).astype(np.float32)


_LAYOUTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def env_layout(env: gym.Env) -> DatasetLayout:
    """:meth:`DatasetLayout.from_env` of ``env``, built once per env (cameras: none)."""
    u = env.unwrapped
    layout = _LAYOUTS.get(u)
    if layout is None:
        layout = _LAYOUTS[u] = DatasetLayout.from_env(env)
    return layout


def action_names(env: gym.Env) -> list[str]:
    """One name per action component, the env's own (``env.unwrapped.action_names()``: ``act.<joint>``,
    ``synergy.<k>``, an arm's joints first). LeRobot refuses a dataset or env whose names do not match the
    action's shape, so a mismatch is an error here.

    Raises:
        ValueError: the env names another number of components than its action space has.
    """
    u = env.unwrapped
    names = list(u.action_names())
    dim = int(np.prod(env.action_space.shape))
    if len(names) != dim:
        raise ValueError(
            f"{type(u).__name__}.action_names() gives {len(names)} names for an action of {dim} components"
        )
    return names


def lerobot_features(env: gym.Env, layout: DatasetLayout | None = None) -> dict[str, dict[str, Any]]:
    """The LeRobot ``features`` dict for episodes of ``env`` (``layout``: with cameras, if any)."""
    u = env.unwrapped
    layout = layout or env_layout(env)
    m = u.model
    action = {
        "dtype": "float32",
        "shape": tuple(env.action_space.shape),
        "names": action_names(env),
    }
    feats: dict[str, dict[str, Any]] = {
        **layout.observation_features(),
        "action": action,
        "sim.action": dict(action),
        "next.reward": {"dtype": "float32", "shape": (1,), "names": None},
        "next.done": {"dtype": "bool", "shape": (1,), "names": None},
        "next.terminated": {"dtype": "bool", "shape": (1,), "names": None},
        "next.success": {"dtype": "bool", "shape": (1,), "names": None},
        "sim.qpos": {"dtype": "float64", "shape": (m.nq,), "names": None},
        "sim.qvel": {"dtype": "float64", "shape": (m.nv,), "names": None},
        "sim.time": {"dtype": "float64", "shape": (1,), "names": None},
        "episode_seed": {"dtype": "int64", "shape": (1,), "names": None},
        "expert.solve_time_s": {"dtype": "float32", "shape": (1,), "names": None},
        "expert.status": {"dtype": "int64", "shape": (1,), "names": None},
    }
    if m.na > 0:
        feats["sim.act"] = {"dtype": "float64", "shape": (m.na,), "names": None}
    return feats


def state_keys(env: gym.Env) -> list[str]:
    """The observation keys flattened into ``observation.state``."""
    return list(env_layout(env).state_keys)


def state_names(env: gym.Env) -> list[str]:
    """One name per ``observation.state`` component, e.g. ``joint_pos.thumb_aa``."""
    return list(env_layout(env).state_names)


def make_frame(
    env: gym.Env,
    obs: dict[str, np.ndarray],
    sim_state: dict[str, np.ndarray],
    action: np.ndarray,
    reward: float,
    terminated: bool,
    truncated: bool,
    info: dict[str, Any],
    seed: int,
    diagnostics: dict[str, Any],
    task: str,
    expert_action: np.ndarray | None = None,
) -> dict[str, Any]:
    """One LeRobot frame: the observation before the step, the actions, and what followed.

    ``action`` is what the env executed (``sim.action``); ``expert_action`` the expert's own action when
    it differs (DART noise, a DAgger learner), recorded as ``action``.
    """
    executed = np.asarray(action, dtype=np.float32)
    frame: dict[str, Any] = {
        **env_layout(env).observation_frame(obs),
        "action": executed if expert_action is None else np.asarray(expert_action, dtype=np.float32),
        "sim.action": executed,
        "next.reward": np.array([reward], dtype=np.float32),
        "next.done": np.array([terminated or truncated]),
        "next.terminated": np.array([terminated]),
        "next.success": np.array([bool(info.get("is_success", False))]),
        "sim.qpos": sim_state["qpos"],
        "sim.qvel": sim_state["qvel"],
        "sim.time": np.array([sim_state["time"]]),
        "episode_seed": np.array([seed], dtype=np.int64),
        "expert.solve_time_s": np.array([float(diagnostics.get("solve_time_s", 0.0))], dtype=np.float32),
        "expert.status": np.array([STATUS_CODES.get(str(diagnostics.get("status", "none")), 5)], dtype=np.int64),
        "task": task,
    }
    if "act" in sim_state:
        frame["sim.act"] = sim_state["act"]
    return frame


def flatten_state(env: gym.Env, obs: dict[str, np.ndarray]) -> np.ndarray:
    """``observation.state`` of one observation."""
    return env_layout(env).observation_frame(obs)[OBS_STATE]


def sim_state(env: gym.Env) -> dict[str, np.ndarray]:
    d = env.unwrapped.data
    out = {"qpos": d.qpos.copy(), "qvel": d.qvel.copy(), "time": float(d.time)}
    if env.unwrapped.model.na > 0:
        out["act"] = d.act.copy()
    return out
