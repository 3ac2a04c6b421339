"""The native vector envs of Grasp-v0, HoldForce-v0 and the in-hand ids: their tasks over N simulations.

Each task is written once, on arrays (:mod:`dexgym.envs.grasp_task`, :mod:`dexgym.envs.hold_force_task`,
:mod:`dexgym.envs.in_hand_task`): the
single env runs it with N = 1, the classes here with N, around :class:`~dexgym.vector.env.DexHandVectorEnv`'s
batched physics, contacts, tactile readings and observations. A reset is the worker's (the single env's own
reset), its task state copied into row i by the task's public ``capture`` / ``restore``.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from dexgym.envs.grasp import GraspEnv
from dexgym.envs.hold_force import HoldForceEnv
from dexgym.envs.in_hand import InHandEnv, RotateEnv, TranslateEnv, TranslateRotateEnv
from dexgym.vector.env import DexHandVectorEnv


class GraspVectorEnv(DexHandVectorEnv):
    """``dexgym/Grasp-v0`` for N simulations: the single env's own task (:class:`~dexgym.envs.grasp_task.GraspTask`)
    on (N, ...) arrays (see :class:`~dexgym.envs.grasp.GraspEnv` for the task)."""

    env_class: ClassVar[type[GraspEnv]] = GraspEnv

    def _task_init(self) -> None:
        super()._task_init()
        self._support = self.scene.support_mocap
        self._tips_slice = self.scene.sensor_tips_in_object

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
    """``dexgym/HoldForce-v0`` for N simulations: the single env's own task
    (:class:`~dexgym.envs.hold_force_task.HoldForceTask`) on (N, ...) arrays; each simulation's disturbances are
    drawn by the worker at its reset, and per step the schedule sets the simulation's ``body_mass`` /
    ``body_inertia``, ``opt.gravity`` (g - a(t), turned with the hand) and the object's ``xfrc_applied``
    (see :class:`~dexgym.envs.hold_force.HoldForceEnv` for the task)."""

    env_class: ClassVar[type[HoldForceEnv]] = HoldForceEnv
    costly_reset: ClassVar[bool] = True  # the settled grasp: 1.3 s simulated with grasp_qp acting (~0.2 s of CPU)

    def _task_init(self) -> None:
        super()._task_init()
        self._obj_body = self.scene.object_body

    def _goal(self) -> np.ndarray:
        return np.array([self.task.spec.grip_target_n])

    def _before_physics(self) -> None:
        sch = self.task.schedule(self._time)
        if sch.mass_changed.any():  # the scalar env's own set_object_mass_scale per changed simulation
            rows = np.flatnonzero(sch.mass_changed)
            self._set_object_mass_scales(rows, sch.mass_scale[rows])
        if sch.gravity is not None:
            self._gravity[:] = sch.gravity
        if sch.force is not None:
            self._xfrc[sch.has_pulses, self._obj_body, :3] = sch.force[sch.has_pulses]

    def _after_physics(self) -> None:
        self._dropped = self.task.after_physics(self.object_displacement(), self.grip_force(), self._dropped)

    def _success(self) -> np.ndarray:
        return self.task.success(self._dropped)

    def _reward_terms(self, action: np.ndarray) -> dict[str, np.ndarray]:
        return self.task.reward_terms(action, self._dropped)

    def _task_info(self) -> dict[str, np.ndarray]:
        return self.task.info(self._time)


class InHandVectorEnv(DexHandVectorEnv):
    """The in-hand tasks for N simulations: the single env's own task (:class:`~dexgym.envs.in_hand_task.InHandTask`)
    on (N, ...) arrays; each reset (the start grasp: an NLP solve, or a ``start_cache`` draw) is the worker's (see
    :class:`~dexgym.envs.in_hand.InHandEnv` for the task)."""

    env_class: ClassVar[type[InHandEnv]] = InHandEnv
    costly_reset: ClassVar[bool] = True  # the start grasp: an ipopt solve of the seed-002 NLP (0.3-6 s)

    def _task_init(self) -> None:
        super()._task_init()
        self._object_qpos = self.scene.object_qpos

    def _goal(self) -> np.ndarray:
        return self.task.goal()

    def _after_physics(self) -> None:
        q, f = self._qpos[:, self._object_qpos], self._force_table
        self._dropped = self.task.after_physics(q[:, :3], q[:, 3:], f[:, 0], f[:, 3], self._dropped)

    def _success(self) -> np.ndarray:
        return self.task.success(self._dropped)

    def _reward_terms(self, action: np.ndarray) -> dict[str, np.ndarray]:
        return self.task.reward_terms(action, self._dropped)

    def _task_info(self) -> dict[str, np.ndarray]:
        return self.task.info()


class TranslateVectorEnv(InHandVectorEnv):
    """``dexgym/Translate-v0`` for N simulations (:class:`InHandVectorEnv`)."""

    env_class: ClassVar[type[InHandEnv]] = TranslateEnv


class RotateVectorEnv(InHandVectorEnv):
    """``dexgym/Rotate-v0`` for N simulations (:class:`InHandVectorEnv`)."""

    env_class: ClassVar[type[InHandEnv]] = RotateEnv


class TranslateRotateVectorEnv(InHandVectorEnv):
    """``dexgym/TranslateRotate-v0`` for N simulations (:class:`InHandVectorEnv`)."""

    env_class: ClassVar[type[InHandEnv]] = TranslateRotateEnv
