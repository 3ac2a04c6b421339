"""Experts on batched observations: N instances of a registered expert acting on a vector env.

:class:`BatchedExpert` takes the vector env's batched observation (``Dict`` of (N, ...) arrays or a
flat (N, D) array) and ``info`` (dict of arrays with ``_key`` masks), hands simulation i's slice
to expert instance i, and stacks the N actions. Each instance keeps its own episode state
(closing progress, load estimate, grip integral), so the actions are exactly those N single-env
experts would take on the same observations.

The force-optimisation experts (``grasp_qp``, ``hold_qp``) solve one QP per simulation and step;
the instances share their :class:`~dexgym.grasp.ForceOptimizer` objects (one per contact count:
the built CasADi/DAQP structure, its buffers and constant constraint rows), so N experts cost one
solver build, not N. Grouping the N problems into one ``ForceOptimizer.solve_batch`` call would
not be faster: ``solve_batch`` is itself a loop over the buffered solver (~20 us a solve), and the
per-simulation perception around it (forward kinematics, grasp matrix, Jacobian) is what each
instance computes anyway.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.experts import make_expert


class BatchedExpert:
    """``num_envs`` instances of the expert ``name``, acting on batched observations.

    Args:
        name: a registered expert (see :func:`dexgym.experts.expert_names`).
        env: a single environment of the task (``gym.make(env_id, **kwargs)``, the same kwargs as the
            vector env), from which the experts read the hand, its kinematics and the control mapping.
        num_envs: number of instances (the vector env's ``num_envs``).
        envs: optional, one env per instance: instance i acts on ``envs[i]`` (a vector env that holds real
            sub-envs, :class:`~dexgym.vector.batched_physics.BatchedPhysicsVectorEnv`; experts that read their
            env's state, e.g. ``tactile_two_finger``, need their own); default: all act on ``env``.
        **config: the expert's configuration.

    Attributes:
        experts: the instances; ``diagnostics``: each instance's last diagnostics.
    """

    def __init__(
        self, name: str, env: gym.Env, num_envs: int, envs: Sequence[gym.Env] | None = None, **config: Any
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r} is invalid; expected an integer >= 1")
        if envs is not None and len(envs) != num_envs:
            raise ValueError(f"envs: {len(envs)} envs for num_envs={num_envs}; expected one per instance")
        self.name = name
        self.env = env
        self.num_envs = int(num_envs)
        targets = list(envs) if envs is not None else [env] * self.num_envs
        self.experts = [make_expert(name, target, **config) for target in targets]
        shared = getattr(self.experts[0], "_optimizers", None)
        if isinstance(shared, dict):  # one solver build per contact count for all instances
            for e in self.experts[1:]:
                e._optimizers = shared
        self._dict_space = env.unwrapped.dict_observation_space
        self._flat = bool(getattr(env.unwrapped, "flat_obs", False))

    @property
    def diagnostics(self) -> list[dict[str, Any]]:
        return [e.diagnostics for e in self.experts]

    def reset(self, i: int | None = None, seed: int | Sequence[int | None] | None = None) -> None:
        """Start a new episode for instance ``i`` (all if None; ``seed`` then one per instance or shared)."""
        if i is not None:
            self.experts[int(i)].reset(seed if not isinstance(seed, Sequence) else seed[int(i)])
            return
        seeds = list(seed) if isinstance(seed, Sequence) else [seed] * self.num_envs
        for e, s in zip(self.experts, seeds, strict=True):
            e.reset(s)

    def observation_row(self, obs: Any, i: int) -> dict[str, np.ndarray]:
        """Simulation ``i``'s observation as a single env's ``Dict`` observation."""
        if isinstance(obs, dict):
            return {k: v[i] for k, v in obs.items()}
        row = np.asarray(obs)[i]
        return gym.spaces.unflatten(self._dict_space, row) if self._flat else row

    def act(self, obs: Any, infos: Sequence[dict[str, Any]] | dict[str, Any] | None = None) -> np.ndarray:
        """(N, n_actuators) actions for batched observations.

        Args:
            obs: the vector env's observation.
            infos: the last reset/step info: the vector env's dict of arrays, or N single-env dicts.
        """
        if infos is None:
            rows: Sequence[dict[str, Any]] = [{}] * self.num_envs
        elif isinstance(infos, dict):
            rows = _info_rows(infos, self.num_envs)
        else:
            rows = infos
        return np.stack([e.act(self.observation_row(obs, i), rows[i]) for i, e in enumerate(self.experts)])

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3-style ``predict`` on batched observations (instances with ``episode_start`` are reset)."""
        if episode_start is not None:
            for i in np.flatnonzero(np.asarray(episode_start)):
                self.experts[int(i)].reset()
        infos = [e._last_info for e in self.experts] if hasattr(self.experts[0], "_last_info") else None
        return self.act(observation, infos), state


def _info_rows(info: dict[str, Any], n: int) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = [{} for _ in range(n)]
    for k, v in info.items():
        if k.startswith("_") or isinstance(v, dict):
            continue
        mask = info.get(f"_{k}")
        for i in range(n):
            if mask is None or mask[i]:
                x = v[i]
                rows[i][k] = x.item() if isinstance(x, np.generic) else x
    return rows
