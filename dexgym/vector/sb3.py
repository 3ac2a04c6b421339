"""Stable-Baselines3 on the native vector env: :func:`make_sb3_vec_env` and :class:`NativeSb3VecEnv`.

``train.py`` (``agents/sb3.py``) calls :func:`make_sb3_vec_env` for SB3 configs with
``env.n_envs > 1`` (``env.vectorization: auto``, the default, or ``native``): all training
environments then step in one ``mujoco.batch`` (see :mod:`dexgym.vector.env`) instead of one
process each (``SubprocVecEnv``).

SB3's ``VecEnv`` contract is same-step autoreset: a finished environment is reset inside the step
that ended it, its last observation goes to ``info["terminal_observation"]`` and
``info["TimeLimit.truncated"]`` says whether a time limit (not a termination) ended it. The
adapter runs the vector env in ``SAME_STEP`` mode and translates. Episode statistics
(``info["episode"]``, with ``is_success``) come from SB3's ``VecMonitor``, the vector counterpart of
the ``Monitor`` wrapper ``agents/sb3`` puts on each single env. Seeding matches ``agents/sb3``'s
``DummyVecEnv``/``SubprocVecEnv``: environment i starts with seed ``seed + i`` and ``VecEnv.seed(s)``
sets ``s + i`` for the next reset -- with the vector env bit-identical to single envs, a PPO run is
then the same run whichever vectorisation steps it, only faster.

Envs without a native vector entry point (the two-finger tactile tasks), or options the native env
does not compute, fall back to ``SubprocVecEnv`` with a warning.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import SubprocVecEnv, VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from dexgym.vector.env import DexHandVectorEnv

#: info keys VecMonitor copies into ``info["episode"]``'s neighbours at the end of an episode
MONITOR_INFO_KEYWORDS = ("is_success",)


class NativeSb3VecEnv(VecEnv):
    """SB3 ``VecEnv`` over a :class:`~dexgym.vector.env.DexHandVectorEnv` in ``SAME_STEP`` autoreset mode.

    Args:
        venv: the vector env (made with ``autoreset_mode="same_step"``).

    ``get_attr``/``env_method`` read the shared configuration from the vector env's worker
    environment (every simulation has the same configuration); ``set_attr`` is refused, since a
    batched simulation cannot change one environment's configuration.
    """

    def __init__(self, venv: DexHandVectorEnv) -> None:
        if venv.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError(
                f"NativeSb3VecEnv needs autoreset_mode=SAME_STEP (SB3's contract), got {venv.autoreset_mode.name}"
            )
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self):
        n = self.num_envs
        seeds = list(self._seeds)
        options = [dict(o) for o in self._options]
        if all(o == options[0] for o in options):
            obs, info = self.venv.reset(seed=seeds, options=options[0] or None)
        else:  # per-env options: one masked reset per distinct options dict
            obs, info = None, {}
            for o in {repr(sorted(o.items())): o for o in options}.values():
                mask = np.array([oi == o for oi in options])
                obs, part = self.venv.reset(seed=seeds, options={**o, "reset_mask": mask})
                for i in np.flatnonzero(mask):
                    info = self.venv._add_info(info, self.venv._info_row(part, int(i)), int(i))
        self.reset_infos = self.venv.info_rows(info)
        self._reset_seeds()
        self._reset_options()
        assert len(self.reset_infos) == n
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        infos = self.venv.info_rows(info)
        if dones.any():
            final_info, final_obs = info["final_info"], info["final_obs"]
            for i in np.flatnonzero(dones):
                i = int(i)
                self.reset_infos[i] = infos[i]
                infos[i] = self.venv._info_row(final_info, i)
                infos[i]["terminal_observation"] = final_obs[i]
        for i in range(self.num_envs):
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def _indices(self, indices: VecEnvIndices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int | np.integer):
            return [int(indices)]
        return list(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.venv.worker, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise ValueError(
            f"set_attr({attr_name!r}) is not supported by the native vector env: its simulations share one "
            "configuration (make a new env with the wanted kwargs instead)"
        )

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        if method_name == "render":
            frames = self.venv.render() or (None,) * self.num_envs
            return [frames[i] for i in self._indices(indices)]
        method = getattr(self.venv.worker, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs


def _monitored_env(env_id: str, kwargs: dict[str, Any], seed: int):
    def thunk() -> gym.Env:
        from stable_baselines3.common.monitor import Monitor

        import dexgym  # noqa: F401 - registers the environments in the subprocess

        env = Monitor(gym.make(env_id, **kwargs), info_keywords=MONITOR_INFO_KEYWORDS)
        env.reset(seed=seed)
        return env

    return thunk


def make_sb3_vec_env(env_id: str, n_envs: int, seed: int = 0, **env_kwargs: Any) -> VecEnv:
    """An SB3 ``VecEnv`` of ``n_envs`` environments ``env_id``, natively batched where possible.

    Args:
        env_id: a registered dexgym id.
        n_envs: number of environments (>= 1).
        seed: environment i is first reset with ``seed + i``.
        **env_kwargs: the environments' kwargs (as for ``gym.make``).

    Returns:
        ``VecMonitor(NativeSb3VecEnv(...))`` for ids with a native vector entry point (the batch
        uses one thread per CPU core, at most ``n_envs``); otherwise, with a warning,
        ``SubprocVecEnv`` of ``Monitor``-wrapped single envs.
    """
    import dexgym  # noqa: F401 - registers the environments

    if isinstance(n_envs, bool) or not isinstance(n_envs, int | np.integer) or n_envs < 1:
        raise ValueError(f"n_envs={n_envs!r} is invalid; expected an integer >= 1")
    if env_id not in gym.registry:
        raise ValueError(f"env_id={env_id!r} is not registered; expected one of {sorted(dexgym.ENV_SPECS)}")
    reason = None
    if gym.spec(env_id).vector_entry_point is None:
        reason = f"{env_id} has no native vector entry point"
    else:
        try:
            venv = gym.make_vec(
                env_id,
                num_envs=int(n_envs),
                vectorization_mode="vector_entry_point",
                autoreset_mode=AutoresetMode.SAME_STEP,
                **env_kwargs,
            ).unwrapped
        except ValueError as err:
            if "not computed by the native vector env" not in str(err):
                raise
            reason = str(err)
    if reason is not None:
        warnings.warn(f"{reason}; using SB3's SubprocVecEnv instead", stacklevel=2)
        return SubprocVecEnv([_monitored_env(env_id, env_kwargs, seed + i) for i in range(n_envs)])
    vec = NativeSb3VecEnv(venv)
    vec.seed(seed)
    return VecMonitor(vec, info_keywords=MONITOR_INFO_KEYWORDS)
