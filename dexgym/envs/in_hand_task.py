"""The in-hand tasks' per-step logic on arrays (Translate-v0, Rotate-v0, TranslateRotate-v0): the errors to the
target pose, the grasp's contacts and slip, drops, success, reward terms and info.

One definition for both envs: :class:`~dexgym.envs.in_hand.InHandEnv` runs it with N = 1 and the native vector env
(:class:`~dexgym.vector.tasks.InHandVectorEnv`) with N simulations. The task owns no simulator: it is given the
object's pose (world), the fingertips' normal forces and slip speeds. The episode's target (from the reset's start
grasp and command) is loaded by :meth:`InHandTask.start_row`. Its state has a public :meth:`InHandTask.capture` /
:meth:`InHandTask.restore` per simulation. See :class:`~dexgym.envs.in_hand.InHandEnv` for the spec.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dexgym.envs.array_task import ArrayTask
from dexgym.envs.batch_math import column_sum, row_dots
from dexgym.transforms import mat_to_quat


@dataclass(frozen=True)
class InHandTaskSpec:
    """The constants of an in-hand episode (units in the names; see ``InHandEnv``)."""

    dt: float
    position_tolerance_m: float
    rotation_tolerance_rad: float
    slip_limit_m: float
    drop_distance_m: float
    lost_contact_steps: int
    contact_threshold_n: float
    n_actions: int
    reward_weights: dict[str, float]
    palm_rot: tuple[tuple[float, ...], ...]  #: world <- palm rotation (constant: the hand does not move)
    palm_pos: tuple[float, float, float]  #: the palm's origin (world, m)


def quats_to_mats(q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices of (N, 4) quaternions (w, x, y, z), normalised first."""
    q = q / np.sqrt(column_sum(q * q))[:, None]
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    out = np.empty((len(q), 3, 3))
    out[:, 0, 0], out[:, 0, 1], out[:, 0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    out[:, 1, 0], out[:, 1, 1], out[:, 1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    out[:, 2, 0], out[:, 2, 1], out[:, 2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    return out


class InHandTask(ArrayTask):
    """Episode state and per-step functions of the in-hand tasks for N simulations.

    State (per simulation): the target pose in the palm frame, the errors to it, the fingertips touching (how
    many, the thumb), the largest slip speed now and the slip distance so far, the steps with fewer than two
    contacts, and the last action.
    """

    state_names = (
        "command", "target_pos", "target_rot", "pos_err", "rot_err", "n_tips", "thumb", "max_slip_speed",
        "slip_distance", "lost_steps", "prev_action",
    )  # fmt: skip

    def __init__(self, spec: InHandTaskSpec, n: int) -> None:
        self.spec, self.n = spec, int(n)
        self.command = np.zeros((n, 6))
        self.target_pos = np.zeros((n, 3))
        self.target_rot = np.tile(np.eye(3), (n, 1, 1))
        self.pos_err = np.zeros(n)
        self.rot_err = np.zeros(n)
        self.n_tips = np.zeros(n, dtype=np.int64)
        self.thumb = np.zeros(n, dtype=bool)
        self.max_slip_speed = np.zeros(n)
        self.slip_distance = np.zeros(n)
        self.lost_steps = np.zeros(n, dtype=np.int64)
        self.prev_action = np.zeros((n, spec.n_actions))
        self._palm_rot_t = np.asarray(spec.palm_rot, dtype=float).T
        self._palm_pos = np.asarray(spec.palm_pos, dtype=float)

    # ------------------------------------------------------------------ episode state
    def start_row(
        self, i: int, command: np.ndarray, target_pos: np.ndarray, target_rot: np.ndarray, action: np.ndarray
    ) -> None:
        """Start simulation ``i``'s episode: its ``command`` (dx, dy, dz m; rx, ry, rz rad), the target pose (palm
        frame, m), ``action`` the last one applied."""
        self.command[i], self.target_pos[i], self.target_rot[i] = command, target_pos, target_rot
        self.slip_distance[i] = 0.0
        self.lost_steps[i] = 0
        self.prev_action[i] = action

    def goal(self) -> np.ndarray:
        """(N, 13) the observation's goal: the command, the target position (palm frame, m) and orientation
        (quaternion w, x, y, z)."""
        quats = np.array([mat_to_quat(r) for r in self.target_rot])
        return np.concatenate([self.command, self.target_pos, quats], axis=1)

    # ------------------------------------------------------------------ per step
    def object_pose_palm(self, pos_w: np.ndarray, quat_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) object centres (m) and (N, 3, 3) orientations in the palm frame, of world poses."""
        a, d = self._palm_rot_t, pos_w - self._palm_pos
        pos = d[:, None, 0] * a[None, :, 0] + d[:, None, 1] * a[None, :, 1] + d[:, None, 2] * a[None, :, 2]
        r = quats_to_mats(quat_w)  # palm_rot^T @ r, the sums written out: one order whatever N is
        rot = a[None, :, 0, None] * r[:, None, 0, :] + a[None, :, 1, None] * r[:, None, 1, :]
        return pos, rot + a[None, :, 2, None] * r[:, None, 2, :]

    def measure(self, pos_w: np.ndarray, quat_w: np.ndarray, normal_n: np.ndarray, slip_speed: np.ndarray) -> None:
        """The errors to the target and the grasp's contacts now.

        Args:
            pos_w, quat_w: (N, 3) / (N, 4) object poses (world); normal_n, slip_speed: (N, F) fingertip normal
            forces (N) and slip speeds (m/s).
        """
        pos, rot = self.object_pose_palm(pos_w, quat_w)
        self.pos_err = np.sqrt(column_sum((pos - self.target_pos) ** 2))
        c = 0.5 * (column_sum((self.target_rot * rot).reshape(self.n, 9)) - 1.0)  # trace(R_t^T R)
        self.rot_err = np.arccos(np.minimum(1.0, np.maximum(-1.0, c)))
        touching = normal_n > self.spec.contact_threshold_n
        self.n_tips = touching.sum(axis=1)
        self.thumb = touching[:, 0].copy()
        self.max_slip_speed = np.where(touching, slip_speed, 0.0).max(axis=1)

    def after_physics(
        self,
        pos_w: np.ndarray,
        quat_w: np.ndarray,
        normal_n: np.ndarray,
        slip_speed: np.ndarray,
        dropped: np.ndarray,
    ) -> np.ndarray:
        """After the physics: :meth:`measure`, the slip distance and lost contacts; returns the dropped flags."""
        s = self.spec
        self.measure(pos_w, quat_w, normal_n, slip_speed)
        self.slip_distance = self.slip_distance + self.max_slip_speed * s.dt
        self.lost_steps = np.where(self.n_tips < 2, self.lost_steps + 1, 0)
        return dropped | (self.pos_err > s.drop_distance_m) | (self.lost_steps >= s.lost_contact_steps)

    def grasp_kept(self, dropped: np.ndarray) -> np.ndarray:
        """(N,) not dropped, the thumb and at least two fingers touching, slipped at most ``slip_limit_m``."""
        return ~dropped & self.thumb & (self.n_tips >= 3) & (self.slip_distance <= self.spec.slip_limit_m)

    def success(self, dropped: np.ndarray) -> np.ndarray:
        """(N,) within the tolerances of the target with the grasp kept."""
        s = self.spec
        close = (self.pos_err <= s.position_tolerance_m) & (self.rot_err <= s.rotation_tolerance_rad)
        return close & self.grasp_kept(dropped)

    def reward_terms(self, action: np.ndarray, dropped: np.ndarray) -> dict[str, np.ndarray]:
        """The reward terms (N,) each (InHandEnv's docstring); remembers ``action`` for the next action rate."""
        s, w = self.spec, self.spec.reward_weights
        da = action - self.prev_action
        terms = {
            "position": -w["position"] * self.pos_err / 0.01,
            "rotation": -w["rotation"] * self.rot_err / math.radians(10.0),
            "success": np.where(self.success(dropped), w["success"], 0.0),
            "slip": -w["slip"] * self.max_slip_speed / 0.01,
            "drop": np.where(dropped, -w["drop"], 0.0),
            "action_rate": -w["action_rate"] * row_dots(da) / s.n_actions,
        }
        self.prev_action = np.array(action, dtype=np.float64)
        return terms

    def info(self) -> dict[str, np.ndarray]:
        """The task's per-step info keys (N,) each: ``position_error_m``, ``rotation_error_rad``,
        ``slip_distance_m``, ``n_tip_contacts``, ``thumb_contact``."""
        return {
            "position_error_m": self.pos_err.copy(),
            "rotation_error_rad": self.rot_err.copy(),
            "slip_distance_m": self.slip_distance.copy(),
            "n_tip_contacts": self.n_tips.copy(),
            "thumb_contact": self.thumb.copy(),
        }
