"""Resets of the native vector env: the scalar worker env resets, its state is copied into the batch row.

:class:`WorkerResetMixin` is the reset half of :class:`~dexgym.vector.env.DexHandVectorEnv` (it uses the env's
batch, worker and per-simulation arrays, made in its ``__init__``). Simulation ``i`` is reset by resetting the
worker with ``i``'s own random generator (seeding exactly that of a single env), then copying the worker's
integration state (``mjSTATE_INTEGRATION``), per-episode model fields (gravity, masses and the constants
``mj_setConst`` derives from them), step bookkeeping (:meth:`~dexgym.envs.base.DexHandEnv.step_state`), tactile
sensor state and task state into row ``i``. Serial Python, one simulation at a time. The autoresets of a step
(``NEXT_STEP``, ``SAME_STEP``: see :mod:`dexgym.vector.env`) reset the finished rows of its outputs in place.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import mujoco.batch
import numpy as np

from dexgym.vector.arguments import reset_options, reset_seeds
from dexgym.vector.batch_rows import clear_rows, copy_obs, empty_obs, info_row, obs_row, write_obs_row
from dexgym.vector.tactile import fresh_buffers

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
        if self._obs is None or mask.all():
            self._obs = empty_obs(n, self._flat, self.single_observation_space, self.dict_observation_space)
        else:
            self._obs = copy_obs(self._obs)
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            obs_i, info_i = self._reset_one(int(i), seeds[i], options)
            write_obs_row(self._obs, int(i), obs_i)
            infos = self._add_info(infos, info_i, int(i))
        self._autoreset[mask] = False
        return copy_obs(self._obs), infos

    def _carry_reset_info(self, info: dict[str, Any], stepping: np.ndarray) -> dict[str, Any]:
        """Add to a step's ``info`` the keys of each stepping simulation's reset info that the step did not compute
        (the task keeps them for the episode, as in DexHandEnv)."""
        step_keys = set(info)
        for i in np.flatnonzero(stepping):
            kept = {k: v for k, v in self._reset_infos[i].items() if k not in step_keys and not k.startswith("_")}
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
        for i in np.flatnonzero(resetting):
            obs_i, info_i = self._reset_one(int(i), None, None)
            write_obs_row(obs, int(i), obs_i)
            info = self._add_info(info, info_i, int(i))
        return info

    def _autoreset_same_step(self, obs: Any, info: dict[str, Any], done: np.ndarray) -> dict[str, Any]:
        """``SAME_STEP``: reset the ``done`` rows in place, their last obs and info kept in ``info["final_*"]``."""
        for i in np.flatnonzero(done):
            i = int(i)
            final_info = info_row(info, i)
            info = self._add_info(info, {"final_obs": obs_row(obs, i), "final_info": final_info}, i)
            clear_rows(info, i, keep=("final_obs", "final_info"))
            obs_i, info_i = self._reset_one(i, None, None)
            write_obs_row(obs, i, obs_i)
            info = self._add_info(info, info_i, i)
        return info

    def _reset_one(self, i: int, seed: int | None, options: dict | None) -> tuple[Any, dict[str, Any]]:
        """Reset simulation ``i`` with the worker and copy its state into the batch."""
        w = self.worker
        if seed is None:
            w._np_random, w._np_random_seed = self._rngs[i], self._rng_seeds[i]
        fresh_buffers(w.tactile)
        if self._quality is not None:
            w._quality = self._quality[i]
        w.set_policy_diagnostics({})
        obs, info = w.reset(seed=seed, options=options)
        self._rngs[i], self._rng_seeds[i] = w._np_random, w._np_random_seed
        mujoco.mj_getState(w.model, w.data, self.batch.state[i], _STATE_SPEC)
        self.batch.warning[i, :, 1] = 0  # the state is the worker's: this simulation starts with no warnings
        self._mirror_model(i)
        st = w.step_state()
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
            self._sensor_states[i].save(w.tactile)
        self._diagnostics[i] = None
        self._has_reset[i] = True
        self._reset_infos[i] = info
        self._capture_task(i)
        return obs, info

    def _mirror_model(self, i: int) -> None:
        """Copy the worker model's per-episode fields (gravity, masses, derived constants) into simulation ``i``."""
        wm = self.worker.model
        self._gravity[i] = wm.opt.gravity
        self._body_mass[i] = wm.body_mass
        self._body_inertia[i] = wm.body_inertia
        for f in self._const_fields:
            value = getattr(wm, f)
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
