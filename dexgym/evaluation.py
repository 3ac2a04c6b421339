"""One evaluator for every policy: experts, behaviour cloning, SB3 agents.

:func:`evaluate` runs seeded episodes and reports the success rate with a 95 % Wilson
interval, the return, the grip-force error, the episode length and the policy's inference
time per step. A *policy* is anything with ``predict(obs, deterministic=True) -> (action, state)``
(SB3 models, :mod:`agents` policies) or an expert (``act(obs, info)``), or an expert's name.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import dexgym  # noqa: F401 - registers the environments


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (default 95 %)."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass
class EvaluationResult:
    """Aggregate and per-episode results of :func:`evaluate`."""

    env_id: str
    policy: str
    n_episodes: int
    success_rate: float
    success_ci95: tuple[float, float]
    mean_return: float
    std_return: float
    mean_length: float
    mean_grip_force_n: float
    mean_abs_grip_error_n: float
    mean_inference_time_s: float
    slip_steps: float
    episodes: list[dict[str, Any]] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def summary(self) -> str:
        lo, hi = self.success_ci95
        return (
            f"{self.policy} on {self.env_id}: success {self.success_rate:.3f} [{lo:.3f}, {hi:.3f}] over "
            f"{self.n_episodes} episodes, return {self.mean_return:.2f} +- {self.std_return:.2f}, "
            f"grip {self.mean_grip_force_n:.2f} N (|error| {self.mean_abs_grip_error_n:.2f} N), "
            f"{1e6 * self.mean_inference_time_s:.0f} us/step"
        )


def _space(space: gym.spaces.Space) -> str:
    """A short description of an observation space: ``Box(154,)`` or ``Dict(joint_pos: (20,), ...)``."""
    if isinstance(space, gym.spaces.Dict):
        return "Dict(" + ", ".join(f"{k}: {v.shape}" for k, v in space.spaces.items()) + ")"
    return f"{type(space).__name__}{space.shape}"


def _is_expert(policy: Any) -> bool:
    return hasattr(policy, "act") and hasattr(policy, "reset")


def evaluate(
    policy: Any,
    env_id: str,
    n_episodes: int = 20,
    seed: int = 0,
    deterministic: bool = True,
    progress: bool = False,
    policy_name: str | None = None,
    video_dir: str | Path | None = None,
    video_episodes: int = 3,
    **env_kwargs: Any,
) -> EvaluationResult:
    """Evaluate a policy on ``n_episodes`` episodes seeded ``seed, seed + 1, ...``.

    Args:
        policy: an expert, an expert's name, or anything with SB3's ``predict``.
        env_id: environment id.
        n_episodes: episodes to run.
        seed: seed of the first episode.
        deterministic: passed to ``predict``.
        progress: show a progress bar (needs tqdm).
        policy_name: label in the result (default: the expert name or class name).
        video_dir: write MP4s of the first ``video_episodes`` episodes here (the scene with the
            tactile heat maps beside it, ``<policy>_seed<seed>.mp4``; headless through ``MUJOCO_GL=egl``).
        video_episodes: how many episodes to film.
        **env_kwargs: environment kwargs (e.g. ``flat_obs=True`` for MLP policies).
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes={n_episodes} must be at least 1")
    if video_episodes < 0:
        raise ValueError(f"video_episodes={video_episodes} must be >= 0")
    env = gym.make(env_id, **env_kwargs)
    wanted = getattr(policy, "observation_space", None)
    if isinstance(wanted, gym.spaces.Space) and wanted != env.observation_space:
        env.close()
        hint = ""
        if isinstance(wanted, gym.spaces.Box) and isinstance(env.observation_space, gym.spaces.Dict):
            hint = " (a flat observation: evaluate with flat_obs=True, e.g. --set flat_obs=true)"
        elif isinstance(wanted, gym.spaces.Dict) and isinstance(env.observation_space, gym.spaces.Box):
            hint = " (a Dict observation: evaluate without flat_obs)"
        raise ValueError(
            f"the policy observes {_space(wanted)}, but {env_id} with {env_kwargs} gives "
            f"{_space(env.observation_space)}{hint}"
        )
    if isinstance(policy, str):
        from dexgym.experts import make_expert

        policy = make_expert(policy, env)
    name = policy_name or getattr(policy, "name", None) or type(policy).__name__
    episodes = []
    it = range(n_episodes)
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(it, desc=f"evaluate {name}", unit="ep")
    fps = 1.0 / env.unwrapped.dt
    for k in it:
        obs, info = env.reset(seed=seed + k)
        film = None
        if video_dir is not None and k < video_episodes:
            from dexgym.data.video import EnvFilm

            film = EnvFilm(env)
            film.capture()
        if _is_expert(policy):
            policy.reset(seed + k)
        done, ret, length, t_inf = False, 0.0, 0, 0.0
        grips, grip_errors, slips = [], [], 0
        state = None
        episode_start = np.ones((1,), dtype=bool)
        while not done:
            t0 = time.perf_counter()
            if _is_expert(policy):
                action = policy.act(obs, info)
            else:
                action, state = policy.predict(
                    obs, state=state, episode_start=episode_start, deterministic=deterministic
                )
            t_inf += time.perf_counter() - t0
            episode_start = np.zeros((1,), dtype=bool)
            obs, reward, terminated, truncated, info = env.step(action)
            if film is not None:
                film.capture()
            ret += float(reward)
            length += 1
            done = terminated or truncated
            grips.append(float(info.get("grip_force", np.nan)))
            if "grip_error" in info:
                grip_errors.append(abs(float(info["grip_error"])))
            slips += int(np.any(info.get("slip", False)))
        video = None
        if film is not None:
            safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in str(name))
            video = str(film.save(Path(video_dir) / f"{safe}_seed{seed + k}.mp4", fps))
        episodes.append(
            {
                "seed": seed + k,
                "video": video,
                "success": bool(info.get("is_success", False)),
                "return": ret,
                "length": length,
                "dropped": bool(info.get("dropped", False)),
                "mean_grip_force_n": float(np.nanmean(grips)) if grips else float("nan"),
                "mean_abs_grip_error_n": float(np.mean(grip_errors)) if grip_errors else float("nan"),
                "inference_time_s": t_inf / max(length, 1),
                "slip_steps": slips,
            }
        )
    env.close()
    succ = sum(e["success"] for e in episodes)
    returns = np.array([e["return"] for e in episodes])

    def mean(key: str) -> float:
        vals = np.array([e[key] for e in episodes], dtype=float)
        return float(np.nanmean(vals)) if np.isfinite(vals).any() else float("nan")

    return EvaluationResult(
        env_id=env_id,
        policy=str(name),
        n_episodes=n_episodes,
        success_rate=succ / n_episodes,
        success_ci95=wilson_interval(succ, n_episodes),
        mean_return=float(returns.mean()),
        std_return=float(returns.std()),
        mean_length=mean("length"),
        mean_grip_force_n=mean("mean_grip_force_n"),
        mean_abs_grip_error_n=mean("mean_abs_grip_error_n"),
        mean_inference_time_s=mean("inference_time_s"),
        slip_steps=mean("slip_steps"),
        episodes=episodes,
    )
