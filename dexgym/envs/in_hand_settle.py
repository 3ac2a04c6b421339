"""The in-hand tasks' start: the object placed where the hand holds it, the start grasp solved and settled.

:class:`InHandSettle` is the part of :class:`~dexgym.envs.in_hand.InHandEnv` that produces an episode's settled
grasp at reset. The grasps themselves come from :mod:`dexgym.starts.in_hand` (the seed-002 grasp NLP), which the
env is given, so ``dexgym.envs`` imports neither the experts nor the planner.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from dexgym.transforms import mat_to_quat, quat_to_mat


class InHandSettle:
    """Mixin of :class:`~dexgym.envs.in_hand.InHandEnv` (needs its scene, palm pose, command, options and
    ``_starts``)."""

    def starts(self):
        """The start grasps of this hand and object (:class:`dexgym.starts.in_hand.InHandStarts`; built once)."""
        if self._starts is None:
            from dexgym.starts.in_hand import InHandStarts

            self._starts = InHandStarts(self.hand, self.obj)
        return self._starts

    def _object_pose_palm(self) -> tuple[np.ndarray, np.ndarray]:
        """Object centre (m) and orientation in the palm frame."""
        d, sc = self.data, self.scene
        pos_w = d.qpos[sc.object_qpos[:3]]
        rot_w = quat_to_mat(d.qpos[sc.object_qpos[3:]])
        return self._palm_rot_t @ (pos_w - self._palm_pos), self._palm_rot_t @ rot_w

    def _draw_object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The hand's in-hand placement (:meth:`HandModel.in_hand_start`) plus ``start_offset_m`` and the pose noise
        (world position noise, a turn about the world's vertical), in world coordinates."""
        rng = self.np_random
        pos_palm, rot_palm = self.starts().reference_pose(self._palm_rot_t)
        pos = self._palm_pos + self._palm_rot @ (pos_palm + self.start_offset_m)
        pos = pos + rng.uniform(-1.0, 1.0, 3) * self.object_pos_noise_m
        yaw = rng.uniform(-1.0, 1.0) * self.object_yaw_noise_rad
        c, s_ = math.cos(yaw), math.sin(yaw)
        turn = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
        return pos, mat_to_quat(turn @ self._palm_rot @ rot_palm)

    def _settle_once(self) -> bool:
        """Place the start grasp for the current object pose and command, command its forces, settle; True if it
        holds."""
        m, d, sc = self.model, self.data, self.scene
        pos, rot = self._object_pose_palm()
        start = self.starts().grasp(pos, rot, self._command, self._palm_rot_t, mass_kg=self.object_mass_kg())
        self._start_status = start.status
        if start.status == "reference_failed":
            return False
        nlp, sol = self.starts().holding.nlp, start.solution
        pos_s, rot_s = nlp.planned_pose(sol.x, sol.p)[:3], nlp.object_rotation(sol.p, sol.x)
        d.qpos[sc.object_qpos[:3]] = self._palm_pos + self._palm_rot @ pos_s
        d.qpos[sc.object_qpos[3:]] = mat_to_quat(self._palm_rot @ rot_s)
        d.qpos[sc.joint_qpos] = sc.coupling @ start.theta
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        if self.control == "position":
            ctrl = start.theta_cmd
        else:
            ctrl = start.tau + sc.coupling.T @ d.qfrc_bias[sc.joint_dof]
        # realisable controls only (a synergy hand's action space): through the action and back
        self._settle_action = np.clip(self.ctrl_to_action(ctrl), -1.0, 1.0)
        d.ctrl[:] = self.action_to_ctrl(self._settle_action)
        placed = d.qpos[sc.object_qpos[:3]].copy()
        mujoco.mj_step(m, d, nstep=int(round(self.settle_s / m.opt.timestep)))
        moved = float(np.linalg.norm(d.qpos[sc.object_qpos[:3]] - placed))
        touching = self._touching_now()
        holding = touching[[self.hand.finger_names.index(n) for n in start.holding]]
        return moved < 0.005 and bool(touching[0]) and int(holding.sum()) >= min(3, holding.size)

    def _touching_now(self) -> np.ndarray:
        sc = self.scene
        tc = self.data.sensordata[sc.sensor_tip_contact].reshape(sc.n_fingers, -1)
        return tc[:, 1] > self.tactile_options.contact_threshold_n
