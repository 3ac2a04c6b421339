"""The native vector envs of Grasp-v0 and HoldForce-v0: their tasks over N simulations.

Grasp-v0's task is written once, on arrays (:mod:`dexgym.envs.grasp_task`): the single env runs it with N = 1,
:class:`GraspVectorEnv` with N. HoldForce-v0's is still a second copy here, mirroring
:class:`~dexgym.envs.hold_force.HoldForceEnv`'s hooks with its per-episode state (disturbance schedules,
grip-error averages) as (N, ...) arrays in the scalar code's operation order (bit-identical results).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, ClassVar

import numpy as np

from dexgym.envs.batch_math import row_dots
from dexgym.envs.grasp import GraspEnv
from dexgym.envs.grasp_task import GraspTask
from dexgym.envs.hold_force import HoldForceEnv
from dexgym.vector.env import DexHandVectorEnv


class GraspVectorEnv(DexHandVectorEnv):
    """``dexgym/Grasp-v0`` for N simulations: the single env's own task (:class:`~dexgym.envs.grasp_task.GraspTask`)
    on (N, ...) arrays (see :class:`~dexgym.envs.grasp.GraspEnv` for the task)."""

    env_class: ClassVar[type[GraspEnv]] = GraspEnv

    def _task_init(self) -> None:
        spec = self.worker.task_spec()
        self.task = GraspTask(replace(spec, reward_weights=self.reward_weights), self.num_envs)
        self._support = self.scene.support_mocap
        self._tips_slice = self.scene.sensor_tips_in_object

    def _capture_task(self, i: int) -> None:
        self.task.restore(i, self.worker.task.capture(0))

    def _before_physics(self) -> None:
        moves, z = self.task.support_heights(self._time, self.object_pos)
        self._mocap_pos[moves, self._support, 2] = z[moves]

    def _after_physics(self) -> None:
        self._dropped = self.task.after_physics(self._time, self.object_pos, self.object_displacement(), self._dropped)

    def _success(self) -> np.ndarray:
        return self.task.success(self._time, self._dropped)

    def _reward_terms(self, action: np.ndarray) -> dict[str, np.ndarray]:
        tips = self._sensordata[:, self._tips_slice].reshape(self.num_envs, self.n_fingers, 3)
        return self.task.reward_terms(self._time, action, tips, self._tac.in_contact, self.object_pos, self._dropped)

    def _task_info(self) -> dict[str, np.ndarray]:
        return self.task.info(self._time)


class HoldForceVectorEnv(DexHandVectorEnv):
    """``dexgym/HoldForce-v0`` for N simulations (see :class:`~dexgym.envs.hold_force.HoldForceEnv`).

    Each simulation's disturbance schedule (drawn by the worker at its reset) is held as arrays:
    mass-ramp start, duration and scale; force pulses (start, end, world force); carrying
    amplitudes, frequencies and phases; per step they set the simulation's ``body_mass`` /
    ``body_inertia``, ``opt.gravity`` (g - a(t)) and the object's ``xfrc_applied``. The ``turn``
    family rotates gravity per simulation in Python (it is off by default).
    """

    env_class: ClassVar[type[HoldForceEnv]] = HoldForceEnv

    def _task_init(self) -> None:
        w, n = self.worker, self.num_envs
        cfg = w.disturbance_config
        self._target = w.grip_target_n
        self._mass_start = np.full(n, np.inf)
        self._mass_ramp = np.full(n, 0.5)
        self._mass_scale = np.ones(n)
        count = cfg.get("wrench", {}).get("count", 0)
        self._max_pulses = max(1, int(max(count) if isinstance(count, tuple | list) else count))
        self._pulse_t0 = np.full((n, self._max_pulses), np.inf)
        self._pulse_t1 = np.full((n, self._max_pulses), -np.inf)
        self._pulse_f = np.zeros((n, self._max_pulses, 3))
        self._n_pulses = np.zeros(n, dtype=np.int64)
        self._carry_amp = np.zeros((n, 3))
        self._carry_freq = np.ones((n, 3))
        self._carry_phase = np.zeros((n, 3))
        self._turn = "turn" in cfg
        self._drawn: list[Any] = [None] * n
        self._mass_scale0 = np.ones(n)
        self._mass_factor = np.ones(n)
        self._gravity_varies = "carry" in cfg or "turn" in cfg
        self._err_len = int(w._grip_errors.maxlen)
        self._errs = np.zeros((n, self._err_len))
        self._err_count = np.zeros(n, dtype=np.int64)
        self._err_head = np.zeros(n, dtype=np.int64)
        self._err_sum = np.zeros(n)
        self._grip = np.zeros(n)
        self._disp = np.zeros(n)
        self._max_disp = np.zeros(n)
        self._prev_action = np.zeros((n, self._n_act))
        self._obj_body = self.scene.object_body

    def _capture_task(self, i: int) -> None:
        w = self.worker
        dr = w._drawn
        self._drawn[i] = dr
        self._mass_start[i], self._mass_ramp[i], self._mass_scale[i] = dr.mass_start_s, dr.mass_ramp_s, dr.mass_scale
        k = len(dr.pulses)
        if k > self._max_pulses:  # a custom count above the configured maximum: widen the arrays
            extra = k - self._max_pulses
            n = self.num_envs
            self._pulse_t0 = np.concatenate([self._pulse_t0, np.full((n, extra), np.inf)], axis=1)
            self._pulse_t1 = np.concatenate([self._pulse_t1, np.full((n, extra), -np.inf)], axis=1)
            self._pulse_f = np.concatenate([self._pulse_f, np.zeros((n, extra, 3))], axis=1)
            self._max_pulses = k
        self._pulse_t0[i], self._pulse_t1[i], self._pulse_f[i] = np.inf, -np.inf, 0.0
        for p, (t0, t1, vec) in enumerate(dr.pulses):
            self._pulse_t0[i, p], self._pulse_t1[i, p], self._pulse_f[i, p] = t0, t1, vec
        self._n_pulses[i] = k
        self._carry_amp[i], self._carry_freq[i], self._carry_phase[i] = (
            dr.carry_amp_m,
            dr.carry_freq_hz,
            dr.carry_phase,
        )
        self._mass_scale0[i] = w._mass_scale0
        self._mass_factor[i] = w._mass_factor
        self._err_count[i] = len(w._grip_errors)
        self._errs[i, : len(w._grip_errors)] = list(w._grip_errors)
        self._err_head[i] = 0
        self._err_sum[i] = w._grip_error_sum
        self._grip[i] = w._grip
        self._disp[i] = w._displacement
        self._max_disp[i] = w._max_displacement
        self._prev_action[i] = w._prev_action

    def _goal(self) -> np.ndarray:
        return np.array([self._target])

    # ------------------------------------------------------------------ schedule (DrawnDisturbances, batched)
    def _mass_factor_at(self, t: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):  # inf - inf where no mass change is drawn (masked below)
            frac = np.minimum(1.0, (t - self._mass_start) / np.maximum(self._mass_ramp, 1e-9))
            return np.where(t <= self._mass_start, 1.0, 1.0 + frac * (self._mass_scale - 1.0))

    def _force_at(self, t: np.ndarray) -> np.ndarray:
        f = np.zeros((self.num_envs, 3))
        for p in range(self._max_pulses):
            active = (self._pulse_t0[:, p] <= t) & (t < self._pulse_t1[:, p])
            f = np.where(active[:, None], f + self._pulse_f[:, p], f)
        return f

    def _carry_omega(self) -> np.ndarray:
        return 2 * np.pi * self._carry_freq

    def _apply_schedule(self) -> None:
        t = self._time
        factor = self._mass_factor_at(t)
        changed = factor != self._mass_factor
        if changed.any():  # the scalar env's own _set_object_mass per changed simulation (and its constants)
            self._set_object_mass(np.flatnonzero(changed), self._mass_scale0[changed] * factor[changed])
            self._mass_factor[changed] = factor[changed]
        if self._gravity_varies:
            g0 = self.worker._gravity0
            if self._turn:
                g = np.empty((self.num_envs, 3))
                for i, dr in enumerate(self._drawn):
                    ti = float(t[i])
                    g[i] = dr.rotation(ti).T @ g0 if dr is not None else g0  # the tilt, then the turn
            else:
                g = g0
            om = self._carry_omega()
            accel = -self._carry_amp * om**2 * np.sin(om * t[:, None] + self._carry_phase)
            self._gravity[:] = g - accel
        has = self._n_pulses > 0
        if has.any():
            self._xfrc[has, self._obj_body, :3] = self._force_at(t)[has]

    def _before_physics(self) -> None:
        self._apply_schedule()

    def _after_physics(self) -> None:
        w, n = self.worker, self.num_envs
        disp = self.object_displacement()
        self._disp = disp
        self._max_disp = np.where(disp > self._max_disp, disp, self._max_disp)
        self._dropped |= disp > w.drop_distance_m
        grip = self.grip_force()
        self._grip = grip
        full = self._err_count == self._err_len
        rows = np.arange(n)
        self._err_sum = np.where(full, self._err_sum - self._errs[rows, self._err_head], self._err_sum)
        err = np.abs(grip - self._target)
        pos = np.where(full, self._err_head, (self._err_head + self._err_count) % self._err_len)
        self._errs[rows, pos] = err
        self._err_head = np.where(full, (self._err_head + 1) % self._err_len, self._err_head)
        self._err_count = np.minimum(self._err_count + 1, self._err_len)
        self._err_sum = self._err_sum + err

    def _success(self) -> np.ndarray:
        w = self.worker
        ok = ~self._dropped & ~(self._max_disp > w.slip_tolerance_m) & (self._err_count > 0)
        mean = self._err_sum / np.maximum(self._err_count, 1)
        return ok & (mean <= w.grip_tolerance_n)

    def _reward_terms(self, action: np.ndarray) -> dict[str, np.ndarray]:
        w, wt = self.worker, self.reward_weights
        da = action - self._prev_action
        terms = {
            "grip": -wt["grip"] * np.abs(self._grip - self._target) / self._target,
            "slip": -wt["slip"] * self._disp / w.slip_tolerance_m,
            "drop": np.where(self._dropped, -wt["drop"], 0.0),
            "alive": np.where(self._dropped, 0.0, wt["alive"]),
            "action_rate": -wt["action_rate"] * row_dots(da) / self._n_act,
        }
        self._prev_action = action.copy()
        return terms

    def _task_info(self) -> dict[str, np.ndarray]:
        n, t = self.num_envs, self._time
        om = self._carry_omega()
        has = (self._n_pulses > 0)[:, None]
        turn = np.zeros(n)
        if self._turn:
            turn = np.array(
                [dr.turn_angle_at(float(t[i])) if dr is not None else 0.0 for i, dr in enumerate(self._drawn)]
            )
        return {
            "grip_target": np.full(n, self._target),
            "grip_error": self._grip - self._target,
            "mass_factor": self._mass_factor.copy(),
            "external_force": np.where(has, self._force_at(t), 0.0),
            "carry_offset": self._carry_amp * (np.sin(om * t[:, None] + self._carry_phase) - np.sin(self._carry_phase)),
            "turn_angle": turn,
            "max_displacement": self._max_disp.copy(),
        }
