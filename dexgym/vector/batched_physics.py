"""A native vector env for any dexgym task: the tasks' own code, their physics stepped together by ``mujoco.batch``.

:class:`BatchedPhysicsVectorEnv` holds N single envs (the class ``gym.make(id)`` builds) and steps them as
:class:`gymnasium.vector.SyncVectorEnv` does -- same autoreset modes, same ``info`` layout -- except for the
physics: each env's step is split into its three phases (``begin_step``: the action and the task's schedule;
the physics; ``finish_step``: contacts, task, reward, info, see :meth:`dexgym.envs.base.DexHandEnv.begin_step`),
and the middle one runs for all stepping envs in one ``mujoco.batch.Batch.step`` on ``nthread`` threads, the GIL
released. The batch is *persistent* (a whole ``MjData`` per simulation) and runs each simulation on its env's own
``MjModel`` (``Batch.set_models``, so per-episode masses, gravity, ... need no mirroring); after the step each env's
``data`` is the batch's copy (``Batch.get_data``), derived fields included.

There is no second copy of any task: the task code is the single env's, so the results are those of N single
envs by construction -- bit-identical, as ``mujoco.batch`` is to ``mj_step`` (``tests/test_vector.py``). What it
buys is the physics on several threads without processes; the per-step task code stays serial Python, and the
resets (the blind grasp) run in worker processes where a call resets several envs (``reset_workers=``,
:mod:`dexgym.vector.reset_pool`). The
five-finger ids, whose whole pipeline (contacts, pads, task) runs on arrays, use :mod:`dexgym.vector.env`
instead; this one serves the two-finger ids, whose tasks are on arrays (:mod:`dexgym.envs.two_finger_task`, each
env running its own with N = 1) but whose SDH2 pads are read env by env.
"""

from __future__ import annotations

import dataclasses
from copy import deepcopy
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import mujoco.batch
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array, iterate

from dexgym.vector.env import (
    DexHandVectorEnv,
    available_cpus,
    check_steppable,
    check_vector_arguments,
    parse_autoreset_mode,
)
from dexgym.vector.reset_pool import load_env_state, start_reset_scheduler

_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


class BatchedPhysicsVectorEnv(VectorEnv):
    """N single envs of one task, their physics stepped together (see the module docstring).

    Args:
        num_envs: number of simulations N (>= 1).
        nthread: threads of the batch: ``None`` for one per available CPU core (at most N), ``0`` for all CPUs
            (``mujoco.batch``'s convention) or a positive count.
        autoreset_mode: ``NEXT_STEP`` (default), ``SAME_STEP`` or ``DISABLED`` (as ``SyncVectorEnv``).
        max_episode_steps: truncation after this many steps, as ``gym.make``'s ``TimeLimit`` (``None``: the
            task's own ``episode_seconds``).
        copy: return copies of the observations (``SyncVectorEnv``'s ``copy``).
        reset_workers: processes that reset envs in parallel when a call resets several (each holds an env of the
            same kwargs and hands back the whole reset env's state, :mod:`dexgym.vector.reset_pool`; results
            identical); ``0``: every reset here; ``None`` (default): one per spare CPU core.
        **env_kwargs: the task's keyword arguments, exactly those of the single env.

    Attributes:
        envs: the N single envs (their task state is theirs; ``envs[i].data`` is simulation i).
        batch: the ``mujoco.batch.Batch``.
    """

    #: the single env class and its registered id (a subclass sets them)
    env_class: ClassVar[type[gym.Env]]
    env_id: ClassVar[str]
    #: whether the task's reset simulates (the two-finger blind grasp: ~40 ms): ``reset_workers=None`` then starts
    #: a pool (:mod:`dexgym.vector.reset_pool`)
    costly_reset: ClassVar[bool] = True

    def __init__(
        self,
        num_envs: int,
        *,
        nthread: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        max_episode_steps: int | None = None,
        copy: bool = True,
        reset_workers: int | None = None,
        **env_kwargs: Any,
    ) -> None:
        check_vector_arguments(num_envs, nthread, max_episode_steps)
        self.num_envs = n = int(num_envs)
        self.autoreset_mode = parse_autoreset_mode(autoreset_mode)
        self.copy = bool(copy)
        self.env_kwargs = dict(env_kwargs)
        self.envs = [self.env_class(**env_kwargs) for _ in range(n)]
        spec = dataclasses.replace(gym.spec(self.env_id), kwargs=dict(env_kwargs))
        for env in self.envs:
            env.spec = spec  # as gym.make sets it (experts check the id they are given)
        first = self.envs[0]
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.nthread = min(n, available_cpus()) if nthread is None else int(nthread)
        self.render_mode = first.render_mode
        self.metadata = {**first.metadata, "autoreset_mode": self.autoreset_mode}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, n)
        self.action_space = batch_space(first.action_space, n)
        self.frame_skip = int(first.frame_skip)
        # the reset processes, before the batch starts its threads
        self._resets, self.reset_workers = start_reset_scheduler(
            type(self).__name__, self.env_class, self.env_kwargs, reset_workers, self.costly_reset, None,
            self._reset_one, self._pool_job, self._apply_pool_reset,
        )  # fmt: skip
        self.batch = mujoco.batch.Batch(first.model, n, self.nthread, persistent=True)
        self._models = [e.model for e in self.envs]
        self._observations = create_empty_array(self.single_observation_space, n=n, fn=np.zeros)
        self._env_obs: list[Any] = [None] * n
        self._rewards = np.zeros(n, dtype=np.float64)
        self._terminations = np.zeros(n, dtype=np.bool_)
        self._truncations = np.zeros(n, dtype=np.bool_)
        self._autoreset_envs = np.zeros(n, dtype=np.bool_)
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._has_reset = np.zeros(n, dtype=np.bool_)

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset every sub-env (or those of ``options["reset_mask"]``), seeded as ``SyncVectorEnv`` seeds them."""
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed: a list of {len(seeds)} seeds for num_envs={n}; expected {n}")
        options = dict(options) if options else None
        mask = np.ones(n, dtype=bool)
        if options is not None and "reset_mask" in options:
            mask = options.pop("reset_mask")
            if not isinstance(mask, np.ndarray) or mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(
                    f"options['reset_mask']={mask!r} is invalid; expected a bool array of shape ({n},) with a True"
                )
        if self._resets is not None:
            self._resets.drop()  # resets started for the next step are not what this call asks for
        infos: dict[str, Any] = {}
        rows = np.flatnonzero(mask).tolist()
        for i, (obs_i, info) in zip(rows, self._reset_rows(rows, [seeds[i] for i in rows], options), strict=True):
            self._env_obs[i] = obs_i
            infos = self._add_info(infos, info, i)
        self._terminations[mask] = False
        self._truncations[mask] = False
        self._autoreset_envs[mask] = False
        self._observations = concatenate(self.single_observation_space, self._env_obs, self._observations)
        return (deepcopy(self._observations) if self.copy else self._observations), infos

    def _reset_rows(self, rows: list[int], seeds: list[int | None], options: dict | None) -> list[tuple[Any, Any]]:
        """Reset envs ``rows``: ``(obs, info)`` per row, here or shared with the reset pool (the same results)."""
        if self._resets is None:
            return [self._reset_one(i, s, options) for i, s in zip(rows, seeds, strict=True)]
        return self._resets.reset_rows(rows, seeds, options)

    def _reset_one(self, i: int, seed: int | None, options: dict | None) -> tuple[Any, dict[str, Any]]:
        obs, info = self.envs[i].reset(seed=seed, options=options)
        self._elapsed[i] = 0
        self._has_reset[i] = True
        return obs, info

    def _pool_job(self, i: int, seed: int | None, options: dict | None) -> tuple:
        """The pool's arguments for env ``i``'s reset: its generator (the reset continues its stream) or the seed."""
        env = self.envs[i]
        return (env._np_random, env._np_random_seed, None, options) if seed is None else (None, None, seed, options)

    def _apply_pool_reset(self, i: int, result: tuple) -> tuple[Any, dict[str, Any]]:
        """Env ``i`` becomes the env the pool reset (its whole state; the same object for whoever holds it)."""
        obs, info, state = result
        load_env_state(self.envs[i], state)
        self._models[i] = self.envs[i].model
        self._elapsed[i] = 0
        self._has_reset[i] = True
        return obs, info

    # ------------------------------------------------------------------ step
    def step(self, actions: Any):
        """Step every sub-env (``SyncVectorEnv``'s semantics), the physics of the stepping ones in one batch."""
        n = self.num_envs
        mode = self.autoreset_mode
        check_steppable(self._has_reset, self._autoreset_envs, mode)
        resetting = self._autoreset_envs.copy() if mode == AutoresetMode.NEXT_STEP else np.zeros(n, dtype=bool)
        per_env = list(iterate(self.action_space, actions))
        stepping = [i for i in range(n) if not resetting[i]]
        tokens = {i: self.envs[i].begin_step(per_env[i]) for i in stepping}
        if stepping:
            self._physics(stepping)
        finished: dict[int, tuple] = {}
        for i in stepping:
            obs, reward, terminated, truncated, info = self.envs[i].finish_step(tokens[i])
            self._elapsed[i] += 1
            if self.max_episode_steps is not None and self._elapsed[i] >= self.max_episode_steps:
                truncated = True  # gym.make's TimeLimit
            finished[i] = (obs, info)
            self._env_obs[i], self._rewards[i] = obs, reward
            self._terminations[i], self._truncations[i] = terminated, truncated
        # the envs reset by this step, all at once (NEXT_STEP: those that ended before; SAME_STEP: those that
        # ended now): independent of the others, so resetting them after every finish_step changes nothing
        same_step = mode == AutoresetMode.SAME_STEP
        rows = [i for i in range(n) if resetting[i] or (same_step and (self._terminations[i] or self._truncations[i]))]
        resets = dict(zip(rows, self._reset_rows(rows, [None] * len(rows), None), strict=True))
        infos: dict[str, Any] = {}
        for i in range(n):
            if resetting[i]:
                self._env_obs[i], info = resets[i]
                self._rewards[i], self._terminations[i], self._truncations[i] = 0.0, False, False
            else:
                obs, info = finished[i]
                if i in resets:  # SAME_STEP
                    infos = self._add_info(infos, {"final_obs": obs, "final_info": info}, i)
                    self._env_obs[i], info = resets[i]
            infos = self._add_info(infos, info, i)
        self._observations = concatenate(self.single_observation_space, self._env_obs, self._observations)
        self._autoreset_envs = np.logical_or(self._terminations, self._truncations)
        if mode == AutoresetMode.NEXT_STEP and self._resets is not None and self._autoreset_envs.any():
            self._resets.prefetch(np.flatnonzero(self._autoreset_envs).tolist())  # the next step's resets, started
        return (
            deepcopy(self._observations) if self.copy else self._observations,
            np.copy(self._rewards),
            np.copy(self._terminations),
            np.copy(self._truncations),
            infos,
        )

    def _physics(self, stepping: list[int]) -> None:
        """``frame_skip`` mj_steps of every stepping env's ``data``, in one batch call."""
        b = self.batch
        b.set_models(self._models)  # each simulation on its env's model (re-read: a task may have edited it)
        for i in stepping:
            d = self.envs[i].data
            mujoco.mj_getState(self._models[i], d, b.state[i], _STATE_SPEC)
            b.warning[i, :, 0] = d.warning.lastinfo  # the env's warning counters continue in the batch
            b.warning[i, :, 1] = d.warning.number
        ids = None if len(stepping) == self.num_envs else np.asarray(stepping, dtype=np.int32)
        b.step(ids, nstep=self.frame_skip)
        for i in stepping:
            b.get_data(i, self.envs[i].data)  # persistent batch: the whole MjData, derived fields included

    # ------------------------------------------------------------------ what collect, the SB3 adapter and experts use
    @property
    def worker(self) -> gym.Env:
        """A sub-env standing for the shared configuration (every simulation has the same kwargs)."""
        return self.envs[0]

    @property
    def flat_obs(self) -> bool:
        return bool(getattr(self.envs[0], "flat_obs", False))

    @property
    def dict_observation_space(self) -> gym.spaces.Dict:
        return self.envs[0].dict_observation_space

    def sim_state(self, i: int) -> dict[str, Any]:
        """Simulation ``i``'s state as :func:`dexgym.data.features.sim_state` gives a single env's."""
        from dexgym.data.features import sim_state

        return sim_state(self.envs[i])

    def set_policy_diagnostics(self, diagnostics: list[dict[str, Any] | None]) -> None:
        """Per simulation, the acting policy's diagnostics for the next ``info`` (as a single env's)."""
        for env, diag in zip(self.envs, diagnostics, strict=True):
            if diag:
                env.set_policy_diagnostics(diag)

    _info_row = staticmethod(DexHandVectorEnv._info_row)
    info_rows = DexHandVectorEnv.info_rows

    # ------------------------------------------------------------------ the rest of VectorEnv
    def render(self) -> tuple[Any, ...]:
        return tuple(env.render() for env in self.envs)

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        out = []
        for env in self.envs:
            attr = getattr(env, name)
            out.append(attr(*args, **kwargs) if callable(attr) else attr)
        return tuple(out)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        return self.call(name)

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        if not isinstance(values, list | tuple):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr: {len(values)} values for num_envs={self.num_envs}; expected {self.num_envs}")
        for env, value in zip(self.envs, values, strict=True):
            setattr(env, name, value)

    def close_extras(self, **kwargs: Any) -> None:
        if self._resets is not None:
            self._resets.close()
        for env in self.envs:
            env.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.env_class.__name__}, num_envs={self.num_envs}, nthread={self.nthread})"


def _batched(env_class: type[gym.Env], doc_id: str) -> type[BatchedPhysicsVectorEnv]:
    doc = f"``{doc_id}`` for N simulations (:class:`BatchedPhysicsVectorEnv`)."
    name = f"{env_class.__name__.removesuffix('Env')}VectorEnv"
    attrs = {"env_class": env_class, "env_id": doc_id, "__doc__": doc, "__module__": __name__}
    return type(name, (BatchedPhysicsVectorEnv,), attrs)


def _classes() -> dict[str, type[BatchedPhysicsVectorEnv]]:
    from dexgym.envs.tactile_regrasp import TactileRegraspEnv
    from dexgym.envs.tactile_rotate import TactileRotateEnv

    pairs = {
        "dexgym/TactileRotate-v0": TactileRotateEnv,
        "dexgym/TactileRegrasp-v0": TactileRegraspEnv,
    }
    return {env_id: _batched(cls, env_id) for env_id, cls in pairs.items()}


_CLASSES = _classes()
TactileRotateVectorEnv = _CLASSES["dexgym/TactileRotate-v0"]
TactileRegraspVectorEnv = _CLASSES["dexgym/TactileRegrasp-v0"]
