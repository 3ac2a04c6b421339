"""The per-step pipeline every native vector task shares: divergence, contacts and pads, observations, info.

:class:`SharedPipelineMixin` is the step half of :class:`~dexgym.vector.env.DexHandVectorEnv` that no task
changes (it uses the env's batch bindings, constants and per-simulation arrays, made in its ``__init__``, and
calls the task hooks ``_goal``, ``_task_observation``, ``_success`` and ``_task_info``). Everything is vectorised
in numpy over the N simulations, and computed in the scalar env's floating-point operation order
(:mod:`dexgym.vector._exact`), so the results are bit-identical to :class:`~dexgym.envs.base.DexHandEnv`'s:

* :meth:`_physics_divergence` -- MuJoCo's divergence warnings of the step;
* :meth:`_update_contacts` -- the fingertip force table, slip and tactile pads (:mod:`dexgym.vector.tactile`);
* :attr:`object_pos`, :meth:`grip_force`, :meth:`object_displacement` -- quantities the tasks read;
* :meth:`_observation`, :meth:`_info` (with :meth:`_quality_info`, :meth:`_add_expert_defaults`,
  :meth:`_add_diagnostics`) -- the step's outputs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dexgym.envs.common import EXPERT_INFO_DEFAULTS, expert_info
from dexgym.envs.episode import DIVERGENCE_WARNINGS, MUJOCO_WARNING_NAMES
from dexgym.scene import TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH
from dexgym.vector._exact import masked_add, py_square, py_sum


class SharedPipelineMixin:
    """The shared per-step computations of :class:`~dexgym.vector.env.DexHandVectorEnv` (see the module docstring)."""

    # ------------------------------------------------------------------ physics
    def _physics_divergence(self, stepping: np.ndarray) -> None:
        """Per simulation, MuJoCo's divergence warnings of this step (``DexHandEnv._physics_divergence``)."""
        counts = self.batch.warning[:, DIVERGENCE_WARNINGS, 1]
        bad = (counts != 0).any(axis=1) & stepping
        self._diverged = bad
        self._physics_warning = np.full(self.num_envs, "", dtype=object)
        for i in np.flatnonzero(bad):
            self._physics_warning[i] = ",".join(
                MUJOCO_WARNING_NAMES[w] for w, c in zip(DIVERGENCE_WARNINGS, counts[i], strict=True) if c
            )
            self.batch.warning[i, DIVERGENCE_WARNINGS, 1] = 0

    # ------------------------------------------------------------------ shared quantities
    @property
    def object_pos(self) -> np.ndarray:
        """(N, 3) object centres, world frame (m)."""
        return self._qpos[:, self._obj_qpos3]

    def grip_force(self) -> np.ndarray:
        """(N,) grip forces (N): half the sum of the fingertip normal forces above the contact threshold."""
        fn = self._fn_tip
        cols = [fn[:, f] for f in range(self.n_fingers)]
        return 0.5 * py_sum(cols, [c > self._contact_thr for c in cols])

    def object_displacement(self) -> np.ndarray:
        """(N,) distances (m) of the object centres from the episodes' reference positions."""
        p, r = self.object_pos, self._ref_pos
        return np.sqrt(py_square(p[:, 0] - r[:, 0]) + py_square(p[:, 1] - r[:, 1]) + py_square(p[:, 2] - r[:, 2]))

    # ------------------------------------------------------------------ contacts and pads
    def _update_contacts(self, stepping: np.ndarray) -> None:
        """Per-fingertip forces, slip and tactile readings of every simulation (``DexHandEnv._update_contacts``)."""
        n, nf = self.num_envs, self.n_fingers
        sd = self._sensordata
        slots = sd[:, self._tip_slice].reshape(n, nf, TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH)
        nets = sd[:, self._nets_slice].reshape(n, nf, 6)
        found = slots[:, :, 0, 0].astype(np.int64)
        n_read = np.minimum(found, TIP_CONTACT_SLOTS)
        fn_tip = np.zeros((n, nf))
        ft = np.zeros((n, nf))
        slip = np.zeros((n, nf))
        for s in range(TIP_CONTACT_SLOTS):
            visit = s < n_read
            if not visit.any():
                continue
            sl = slots[:, :, s]
            fn = np.where(sl[..., 1] > 0.0, sl[..., 1], 0.0)
            fn_tip = masked_add(fn_tip, fn, visit)
            t_sq = np.zeros((n, nf))
            v_sq = np.zeros((n, nf))
            t_sq[visit] = py_square(sl[..., 2][visit]) + py_square(sl[..., 3][visit])
            v_sq[visit] = py_square(sl[..., 14][visit]) + py_square(sl[..., 15][visit])
            ft = masked_add(ft, np.sqrt(t_sq), visit)
            slip = masked_add(slip, fn * np.sqrt(v_sq), visit)
        touching = (found != 0) & (fn_tip > 0.0)
        slip = np.where(touching, slip / np.where(touching, fn_tip, 1.0), slip)
        lx = nets[:, :, 3] - nets[:, :, 0]
        ly = nets[:, :, 4] - nets[:, :, 1]
        lz = nets[:, :, 5] - nets[:, :, 2]
        link = np.sqrt(lx * lx + ly * ly + lz * lz)
        self._fn_tip = fn_tip
        self._force_table = np.stack([fn_tip, ft, link, slip], axis=1)
        any_contact = (found != 0).any(axis=1)
        xmat = self._site_xmat[:, self._tip_site]
        self._tac, tangential = self._tactile.read_all(
            slots, xmat, any_contact, self._observe_tactile, self._sensor_states, active=stepping
        )
        if tangential is not None:
            self._tangential = tangential

    # ------------------------------------------------------------------ outputs
    def _observation(self) -> dict[str, np.ndarray] | np.ndarray:
        """The step's (N, ...) observations: the shared keys, the task's goal and own keys (flat if ``flat_obs``)."""
        n = self.num_envs
        obs: dict[str, np.ndarray] = {
            "joint_pos": self._qpos[:, self._jq].copy(),
            "joint_vel": self._qvel[:, self._jv].copy(),
            "time": np.minimum(1.0, self._step_count / self._episode_steps)[:, None],
        }
        if self._observe_state:
            so = self._sensordata[:, self._obj_slice]
            obs["object_pos"] = so[:, 0:3].copy()
            obs["object_quat"] = so[:, 3:7].copy()
            obs["object_vel"] = so[:, 7:13].copy()
        if self._observe_tactile:
            tb = self._tac
            obs["tactile"] = tb.taxels.copy()
            obs["tactile_total"] = tb.total_n.copy()
            obs["tactile_centroid"] = tb.centroid_tip.copy()
            if self._tactile.tangential:
                obs["tactile_tangential"] = self._tangential.copy()
        goal = self._goal()
        if goal is not None:  # (G,) for every simulation, or (N, G) per simulation
            goal = np.asarray(goal, dtype=np.float64)
            obs["goal"] = goal.copy() if goal.ndim == 2 else np.broadcast_to(goal, (n, *goal.shape)).copy()
        self._task_observation(obs)
        if self._flat:
            return np.concatenate([obs[k].reshape(n, -1) for k in self._obs_keys], axis=1)
        return {k: obs[k] for k in self._obs_keys}

    def _info(self, terms: dict[str, np.ndarray], clipped: np.ndarray, stepping: np.ndarray) -> dict[str, Any]:
        """The step's vector info: contacts, grip, bookkeeping, quality, reward terms and the task's keys (masked)."""
        f = self._force_table
        info: dict[str, Any] = {
            "is_success": self._success(),
            "contact_normal_force": f[:, 0].copy(),
            "contact_tangential_force": f[:, 1].copy(),
            "link_contact_force": f[:, 2].copy(),
            "slip_speed": f[:, 3].copy(),
            "slip": f[:, 3] > self._slip_thr,
            "grip_force": self.grip_force(),
            "object_displacement": self.object_displacement(),
            "dropped": self._dropped.copy(),
            "action_clipped": clipped,
            "action_clipped_total": self._clipped_total.copy(),
            "physics_diverged": self._diverged.copy(),
            "physics_warning": self._physics_warning.copy(),
        }
        info["is_success"] = info["is_success"] & ~self._diverged
        if self._quality is not None:
            info.update(self._quality_info(stepping))
        for k, v in terms.items():
            info[f"reward_{k}"] = v
        info.update(self._task_info())
        for k in list(info):
            info[f"_{k}"] = stepping.copy()
        return info

    def _quality_info(self, stepping: np.ndarray) -> dict[str, np.ndarray]:
        """``quality_info=True``: the grasp-quality keys of the stepping simulations (per simulation, in Python)."""
        n = self.num_envs
        out = {
            "force_closure": np.zeros(n, dtype=bool),
            "epsilon": np.zeros(n),
            "epsilon_error_bound": np.zeros(n),
            "friction_margin": np.zeros(n),
        }
        body = self.scene.object_body
        for i in np.flatnonzero(stepping):
            q = self._quality[i](self._sensordata[i], self._xipos[i, body])
            for k, v in q.items():
                out[k][i] = v
        return out

    def _add_expert_defaults(self, info: dict[str, Any]) -> None:
        """The expert keys of every step's info, as DexHandEnv (0.0 / "none" when none acted)."""
        n_envs = self.num_envs
        info["expert_solve_time_s"] = np.full(n_envs, EXPERT_INFO_DEFAULTS["expert_solve_time_s"])
        info["expert_status"] = np.full(n_envs, EXPERT_INFO_DEFAULTS["expert_status"], dtype=object)
        info["_expert_solve_time_s"] = np.ones(n_envs, dtype=bool)
        info["_expert_status"] = np.ones(n_envs, dtype=bool)

    def _add_diagnostics(self, info: dict[str, Any], stepping: np.ndarray) -> None:
        """Add the policy diagnostics given for this step (``set_policy_diagnostics``) to ``info``, then forget them."""
        for i, diag in enumerate(self._diagnostics):
            if diag and stepping[i]:
                self._add_info(info, expert_info(diag), i)
        self._diagnostics = [None] * self.num_envs
