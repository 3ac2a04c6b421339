"""Resets of the native vector env: the scalar worker env resets, its state is copied into the batch row.

:class:`WorkerResetMixin` is the reset half of :class:`~dexgym.vector.env.DexHandVectorEnv` (it uses the env's
batch, worker and per-simulation arrays, made in its ``__init__``). Simulation ``i`` is reset by resetting the
worker with ``i``'s own random generator (seeding exactly that of a single env), then copying the worker's
integration state (``mjSTATE_INTEGRATION``), per-episode model fields (gravity, masses and the constants
``mj_setConst`` derives from them), step bookkeeping (:meth:`~dexgym.envs.base.DexHandEnv.step_state`), tactile
sensor state and task state into row ``i`` (:func:`~dexgym.vector.reset_pool.reset_worker_env`, then
:meth:`WorkerResetMixin._apply_reset`). Where a call resets several rows and the env has reset workers, the same
reset runs in their processes for a share of the rows, with the same results (:mod:`dexgym.vector.reset_pool`).
The autoresets of a step (``NEXT_STEP``, ``SAME_STEP``: see :mod:`dexgym.vector.env`) reset the finished rows of
its outputs in place.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import mujoco.batch
import numpy as np

from dexgym.envs.array_task import ArrayTask
from dexgym.vector.arguments import reset_options, reset_seeds
from dexgym.vector.batch_rows import clear_rows, copy_obs, empty_obs, info_row, obs_row, write_obs_row
from dexgym.vector.reset_pool import ResetResult, reset_worker_env, start_reset_scheduler

_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


def setconst_fields(m: mujoco.MjModel) -> list[str]:
    """The model fields ``mj_setConst`` derives from masses (inverse weights, subtree masses, ...) that a batch can
    expand: expanded the first time the worker's model holds other values than the batch's (a task that refreshes
    them when it changes a mass), then mirrored from the worker at every reset / mass change (``_mirror_model``)."""
    return [
        f
        for f in getattr(mujoco.MjModel, "_setconst_outputs", ())
        if f in mujoco.batch.MODEL_FIELDS and getattr(m, f).dtype.kind == "f" and getattr(m, f).size
    ]


class WorkerResetMixin:
    """``reset``, the autoresets and the per-simulation reset of :class:`~dexgym.vector.env.DexHandVectorEnv` (see
    the module docstring); also the mass changes a task makes mid-episode (:meth:`_set_object_mass_scales`)."""

    def _init_reset_pool(self, reset_workers: int | None) -> None:
        """The worker processes for parallel resets and their scheduler
        (:func:`~dexgym.vector.reset_pool.start_reset_scheduler`), started now, before the batch's threads."""
        self._resets, self.reset_workers = start_reset_scheduler(
            type(self).__name__, self.env_class, self.env_kwargs, reset_workers, self.costly_reset,
            setconst_fields(self.worker.model), self._reset_one, self._pool_job, self._apply_pool_reset,
        )  # fmt: skip

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ):
        """Reset all simulations, or those of ``options["reset_mask"]``.

        Args:
            seed: ``None`` (continue each simulation's random stream, or draw a fresh one), an int
                (simulation i gets ``seed + i``) or a list of N seeds/None.
            options: passed to each reset; ``"reset_mask"`` ((N,) bool numpy array) resets only those.

        Returns:
            (observations, info) as ``SyncVectorEnv``: batched observations and a dict of arrays
            with ``_<key>`` masks.
        """
        n = self.num_envs
        seeds = reset_seeds(seed, n)
        options, mask = reset_options(options, n)
        if self._resets is not None:
            self._resets.drop()  # resets started for the next step are not what this call asks for
        if self._obs is None or mask.all():
            self._obs = empty_obs(n, self._flat, self.single_observation_space, self.dict_observation_space)
        else:
            self._obs = copy_obs(self._obs)
        infos: dict[str, Any] = {}
        rows = np.flatnonzero(mask).tolist()
        for i, (obs_i, info_i) in zip(rows, self._reset_rows(rows, [seeds[i] for i in rows], options), strict=True):
            write_obs_row(self._obs, i, obs_i)
            infos = self._add_info(infos, info_i, i)
        self._autoreset[mask] = False
        return copy_obs(self._obs), infos

    def _carry_reset_info(self, info: dict[str, Any], stepping: np.ndarray) -> dict[str, Any]:
        """Add to a step's ``info`` the keys of each stepping simulation's reset info that the step did not compute
        (the task keeps them for the episode, as in DexHandEnv)."""
        step_keys = set(info)
        for i in np.flatnonzero(stepping):
            reset_info = self._reset_infos[i]
            if reset_info.keys() <= step_keys:  # the step computed every key (the common case): nothing to carry
                continue
            kept = {k: v for k, v in reset_info.items() if k not in step_keys and not k.startswith("_")}
            if kept:
                info = self._add_info(info, kept, int(i))
        return info

    def _autoreset_next_step(
        self,
        obs: Any,
        info: dict[str, Any],
        reward: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        resetting: np.ndarray,
    ) -> dict[str, Any]:
        """``NEXT_STEP``: reset the ``resetting`` rows in place (reward 0, not done, the reset's obs and info)."""
        reward[resetting] = 0.0
        terminated[resetting] = False
        truncated[resetting] = False
        clear_rows(info, resetting)
        rows = np.flatnonzero(resetting).tolist()
        for i, (obs_i, info_i) in zip(rows, self._reset_rows(rows, [None] * len(rows), None), strict=True):
            write_obs_row(obs, i, obs_i)
            info = self._add_info(info, info_i, i)
        return info

    def _autoreset_same_step(self, obs: Any, info: dict[str, Any], done: np.ndarray) -> dict[str, Any]:
        """``SAME_STEP``: reset the ``done`` rows in place, their last obs and info kept in ``info["final_*"]``."""
        rows = np.flatnonzero(done).tolist()
        finals = [(obs_row(obs, i), info_row(info, i)) for i in rows]  # before any row is overwritten
        resets = self._reset_rows(rows, [None] * len(rows), None)
        for i, (final_obs, final_info), (obs_i, info_i) in zip(rows, finals, resets, strict=True):
            info = self._add_info(info, {"final_obs": final_obs, "final_info": final_info}, i)
            clear_rows(info, i, keep=("final_obs", "final_info"))
            write_obs_row(obs, i, obs_i)
            info = self._add_info(info, info_i, i)
        return info

    def _reset_rows(
        self, rows: Sequence[int], seeds: Sequence[int | None], options: dict | None
    ) -> list[tuple[Any, dict[str, Any]]]:
        """Reset simulations ``rows`` (seeds per row); ``(obs, info)`` per row, bit-identical to resetting them one
        after another here. With a reset pool, shared with its processes (:class:`~dexgym.vector.reset_pool.
        ResetScheduler`)."""
        rows, seeds = [int(i) for i in rows], list(seeds)
        if self._resets is None:
            return [self._reset_one(i, s, options) for i, s in zip(rows, seeds, strict=True)]
        return self._resets.reset_rows(rows, seeds, options)

    def _prefetch_resets(self, rows: np.ndarray) -> None:
        """``NEXT_STEP``: start the pool's share of the next step's resets of ``rows`` now."""
        if self._resets is not None:
            self._resets.prefetch(rows.tolist())

    def _pool_job(self, i: int, seed: int | None, options: dict | None) -> tuple:
        return (self._rngs[i], self._rng_seeds[i], None, options) if seed is None else (None, None, seed, options)

    def _apply_pool_reset(self, i: int, r: ResetResult) -> tuple[Any, dict[str, Any]]:
        if self._quality is not None:
            self._quality[i].reset()  # the serial path resets it inside the worker's reset
        return self._apply_reset(i, r)

    def _reset_one(self, i: int, seed: int | None, options: dict | None) -> tuple[Any, dict[str, Any]]:
        """Reset simulation ``i`` with the local worker and copy its state into the batch."""
        w = self.worker
        if seed is None:
            w._np_random, w._np_random_seed = self._rngs[i], self._rng_seeds[i]
        if self._quality is not None:
            w._quality = self._quality[i]
        return self._apply_reset(i, reset_worker_env(w, seed, options, self._const_fields))

    def _apply_reset(self, i: int, r: ResetResult) -> tuple[Any, dict[str, Any]]:
        """Put a reset's result (made here or in a pool process) into simulation ``i``'s row."""
        self._rngs[i], self._rng_seeds[i] = r.rng, r.rng_seed
        self.batch.state[i] = r.state
        self.batch.warning[i, :, 1] = 0  # the state is the worker's: this simulation starts with no warnings
        self._mirror_fields(i, r.gravity, r.body_mass, r.body_inertia, r.const)
        st = r.step_state
        self._step_count[i] = st.step_count
        self._clipped_total[i] = st.clipped_total
        self._dropped[i] = st.dropped
        self._ref_pos[i] = st.ref_object_pos
        self._fn_tip[i] = st.fn_tip
        self._force_table[i] = st.force_table
        self._tac.set_row(i, st.tactile_frame)
        if self._tactile.tangential:
            self._tangential[i] = st.tangential
        if self._sensor_states is not None:
            self._sensor_states[i] = r.sensor
        self._diagnostics[i] = None
        self._has_reset[i] = True
        self._reset_infos[i] = r.info
        if r.task is not None and isinstance(getattr(self, "task", None), ArrayTask):
            self.task.restore(i, r.task)
        return r.obs, r.info

    def _mirror_model(self, i: int) -> None:
        """Copy the worker model's per-episode fields (gravity, masses, derived constants) into simulation ``i``."""
        wm = self.worker.model
        self._mirror_fields(
            i, wm.opt.gravity, wm.body_mass, wm.body_inertia, {f: getattr(wm, f) for f in self._const_fields}
        )

    def _mirror_fields(
        self, i: int, gravity: np.ndarray, body_mass: np.ndarray, body_inertia: np.ndarray, const: dict[str, np.ndarray]
    ) -> None:
        """Simulation ``i``'s per-episode model fields: gravity, masses, and the constants ``mj_setConst`` derives."""
        self._gravity[i] = gravity
        self._body_mass[i] = body_mass
        self._body_inertia[i] = body_inertia
        for f in self._const_fields:
            value = const[f]
            arr = self._model_fields.get(f)
            if arr is None:
                if np.array_equal(value, self._const_base[f]):
                    continue
                arr = self._model_fields[f] = self.batch.expand(f)  # every simulation keeps the base values
            arr[i] = value

    def _set_object_mass_scales(self, rows: np.ndarray, scales: np.ndarray) -> None:
        """Scale the object's mass in simulations ``rows`` with the scalar env's own code (and its constants)."""
        w = self.worker
        for i, scale in zip(rows.tolist(), scales.tolist(), strict=True):
            w.model.opt.gravity[:] = self._gravity[i]
            w.set_object_mass_scale(scale)
            self._mirror_model(i)
