"""The LeRobot feature layout of a dexgym episode, and the conversion of a step into a frame.

Features (LeRobot v3, numeric only, no videos):

==========================  ==============================  ============================================
feature                     shape                           content
==========================  ==============================  ============================================
``observation.state``       (n_state,) float32              every non-tactile observation key, flattened
                                                            in the ``Dict``'s key order (names in
                                                            ``meta/info.json``)
``observation.tactile``     (n_fingers, rows, cols) float32 taxel normal forces (N)
``action``                  (n_actuators,) float32          the normalised action applied
``action.expert``           (n_actuators,) float32          the policy's own action (differs from
                                                            ``action`` when collection injects noise)
``next.reward``             (1,) float32                    reward of the step
``next.done``               (1,) bool                       episode ended (terminated or truncated)
``next.terminated``         (1,) bool                       terminated (e.g. dropped)
``next.success``            (1,) bool                       ``info["is_success"]`` after the step
``sim.qpos`` / ``sim.qvel`` (nq,), (nv,) float64            simulator state *before* the step
``sim.act``                 (na,) float64                   actuator activations (only if na > 0)
``sim.time``                (1,) float64                    simulator time (s)
``episode_seed``            (1,) int64                      the seed the episode was reset with
``expert.solve_time_s``     (1,) float32                    the policy's compute time for the action (s)
``expert.status``           (1,) int64                      policy status code (mapping in meta/dexgym.json)
==========================  ==============================  ============================================

Tactile layout and LeRobot's tactile proposal: LeRobot has no tactile schema yet; its open
proposal (huggingface/lerobot PR #4469, roadmap #3832) names per-sensor features
``observation.tactile.<sensor>`` holding point sets ``[dx, dy, dz, Fx, Fy, Fz]`` per sensing
point. ``meta/dexgym.json`` stores every taxel's position and normal in its fingertip frame, so
:func:`dexgym.data.tactile_point_sets` converts ``observation.tactile`` into exactly those
point sets (F = taxel force x taxel normal) without storing the geometry in every frame.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

TACTILE_KEY = "tactile"
STATUS_CODES = {"ok": 0, "infeasible": 1, "fallback": 2, "replay": 3, "none": 4, "error": 5}


def state_keys(env: gym.Env) -> list[str]:
    """The observation keys flattened into ``observation.state`` (all but the taxel array)."""
    space = env.unwrapped.dict_observation_space
    return [k for k in space.keys() if k != TACTILE_KEY]


def state_names(env: gym.Env) -> list[str]:
    """One name per ``observation.state`` component, e.g. ``joint_pos.thumb_aa``."""
    u = env.unwrapped
    space = u.dict_observation_space
    names: list[str] = []
    joints = list(u.hand.joint_names)
    fingers = list(u.hand.finger_names)
    for k in state_keys(env):
        size = int(np.prod(space[k].shape))
        if k in ("joint_pos", "joint_vel") and size == len(joints):
            names += [f"{k}.{j}" for j in joints]
        elif k == "tactile_total" and size == len(fingers):
            names += [f"{k}.{f}" for f in fingers]
        elif k == "tactile_centroid" and size == 3 * len(fingers):
            names += [f"{k}.{f}.{a}" for f in fingers for a in "xyz"]
        else:
            names += [f"{k}.{i}" for i in range(size)] if size > 1 else [k]
    return names


def lerobot_features(env: gym.Env) -> dict[str, dict[str, Any]]:
    """The LeRobot ``features`` dict for episodes of ``env``."""
    u = env.unwrapped
    space = u.dict_observation_space
    m = u.model
    n_state = int(sum(np.prod(space[k].shape) for k in state_keys(env)))
    feats: dict[str, dict[str, Any]] = {
        "observation.state": {"dtype": "float32", "shape": (n_state,), "names": state_names(env)},
        "action": {
            "dtype": "float32",
            "shape": tuple(env.action_space.shape),
            "names": [f"act.{a.joint}" for a in u.hand.actuators],
        },
        "action.expert": {
            "dtype": "float32",
            "shape": tuple(env.action_space.shape),
            "names": [f"act.{a.joint}" for a in u.hand.actuators],
        },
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
    if TACTILE_KEY in space.keys():
        feats["observation.tactile"] = {
            "dtype": "float32",
            "shape": tuple(space[TACTILE_KEY].shape),
            "names": ["finger", "row", "col"],
        }
    if m.na > 0:
        feats["sim.act"] = {"dtype": "float64", "shape": (m.na,), "names": None}
    return feats


def flatten_state(env: gym.Env, obs: dict[str, np.ndarray]) -> np.ndarray:
    return np.concatenate([np.ravel(obs[k]) for k in state_keys(env)]).astype(np.float32)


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
    """One LeRobot frame: the observation before the step, the action, and what followed."""
    frame: dict[str, Any] = {
        "observation.state": flatten_state(env, obs),
        "action": np.asarray(action, dtype=np.float32),
        "action.expert": np.asarray(action if expert_action is None else expert_action, dtype=np.float32),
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
    if TACTILE_KEY in obs:
        frame["observation.tactile"] = np.asarray(obs[TACTILE_KEY], dtype=np.float32)
    if "act" in sim_state:
        frame["sim.act"] = sim_state["act"]
    return frame


def sim_state(env: gym.Env) -> dict[str, np.ndarray]:
    d = env.unwrapped.data
    out = {"qpos": d.qpos.copy(), "qvel": d.qvel.copy(), "time": float(d.time)}
    if env.unwrapped.model.na > 0:
        out["act"] = d.act.copy()
    return out
