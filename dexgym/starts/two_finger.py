"""The two-finger tasks' start: an unknown object placed between the open fingers, and seed 004's blind grasp.

The env (:class:`dexgym.envs.tactile_two_finger.TactileTwoFingerEnv`) is the host: it draws the object and owns the
physics; :class:`BlindGraspStart` owns *how* a start is reached (Algorithm 1, lines 2-4: close along the predefined
path until the mean pad force reaches F_d), so the reset reads as the task's spec and the start can be tested and
changed on its own. It reads the pads without their noise, dead texels and latency (``ideal``), so that the start
does not depend on the sensor's imperfections.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from dexgym.sdh2.objects import UnknownObject
from dexgym.sdh2.pad import PAD_LENGTH_M, ROW_PITCH_M, PadReading, PadSensor
from dexgym.sdh2.scene import PadState, SDH2Scene


class BlindGraspStart:
    """Places an unknown object between the SDH2's open fingers and closes onto it (seed 004's blind grasp).

    Args:
        scene: the compiled two-finger scene.
        full_hand: the whole SDH2-like hand (its open pose parks axis 0 and the thumb).
        hand: the two-finger view the task drives (open and close poses of the predefined path).
        control: ``position`` or ``torque`` (torque mode closes by a PD law in torques).
        sensor: the pads' sensor model (read ideal here).
        grip_force_n: F_d, the mean pad force the grasp closes to (N).
        pos_noise_m: half-widths (across, height) of the object's placement noise (m).
        yaw_noise_rad: half-width of its orientation noise (rad).
        settle_s: how long the grasp settles under gravity before it is checked (s).
    """

    def __init__(
        self,
        scene: SDH2Scene,
        full_hand: Any,
        hand: Any,
        control: str,
        sensor: PadSensor,
        grip_force_n: float,
        pos_noise_m: np.ndarray,
        yaw_noise_rad: float,
        settle_s: float,
    ) -> None:
        self.scene, self.full_hand, self.hand, self.control = scene, full_hand, hand, control
        self.sensor, self.grip_force_n = sensor, float(grip_force_n)
        self.pos_noise_m, self.yaw_noise_rad = pos_noise_m, float(yaw_noise_rad)
        self.settle_s = float(settle_s)
        model = scene.model
        self.gravity = model.opt.gravity.copy()
        self._act_ctrl = np.nonzero(model.actuator_actadr >= 0)[0]  # actuators with a filtered set-point
        self._kp = np.array([a.kp_nm_per_rad for a in hand.actuators])
        self._kd = 2.0 * np.sqrt(self._kp * 0.021)
        self._torque_limits = np.array([a.torque_limit_nm for a in hand.actuators])

    def read(self, data: mujoco.MjData) -> tuple[PadState, PadReading]:
        """The pads' state and their ideal reading now."""
        state = self.scene.read_pads(data)
        return state, self.sensor.read_groups(state.groups, ideal=True)

    def servo(self, data: mujoco.MjData, targets: np.ndarray, steps: int) -> None:
        """Hold planar joint targets for ``steps`` physics steps (torque mode: a PD law in torques)."""
        m, d, sc = self.scene.model, data, self.scene
        if self.control == "position":
            d.ctrl[sc.planar_actuators] = targets
            mujoco.mj_step(m, d, nstep=steps)
            return
        for _ in range(steps):
            q, v = d.qpos[sc.joint_qpos], d.qvel[sc.joint_dof]
            d.ctrl[sc.planar_actuators] = np.clip(
                self._kp * (targets - q) - self._kd * v, -self._torque_limits, self._torque_limits
            )
            mujoco.mj_step(m, d)

    def place(self, data: mujoco.MjData, rng: np.random.Generator, obj: UnknownObject) -> None:
        """Reset the state: hand open, axis 0 and thumb parked, ``obj`` at a random pose, gravity off."""
        m, d, sc = self.scene.model, data, self.scene
        mujoco.mj_resetData(m, d)
        sc.set_object(d, obj)
        self.sensor.set_thickness(obj.thickness_m)
        hand = self.full_hand
        for name, val in zip(hand.joint_names, hand.open_pose, strict=True):
            d.qpos[sc.all_qpos[name]] = val
        d.ctrl[sc.park_actuators] = sc.park_targets
        d.ctrl[sc.planar_actuators] = self.hand.open_pose if self.control == "position" else 0.0
        if m.na:  # filtered set-points start at the commands
            d.act[m.actuator_actadr[self._act_ctrl]] = d.ctrl[self._act_ctrl]
        dx, dz = rng.uniform(-1.0, 1.0, 2) * self.pos_noise_m
        d.qpos[sc.object_qpos] = [dx, dz, rng.uniform(-1.0, 1.0) * self.yaw_noise_rad]
        m.opt.gravity[:] = 0.0
        mujoco.mj_forward(m, d)

    def touches(self, data: mujoco.MjData, q: np.ndarray) -> bool:
        """Whether the planar fingers at joint angles ``q`` would penetrate the object (collision only)."""
        m, d, sc = self.scene.model, data, self.scene
        saved = d.qpos[sc.joint_qpos].copy()
        d.qpos[sc.joint_qpos] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        n = d.ncon
        hit = False
        if n:
            geom = d.contact.geom[:n]
            obj = sc.geom_is_object
            hit = bool(np.any((obj[geom[:, 0]] | obj[geom[:, 1]]) & (d.contact.dist[:n] < 0)))
        d.qpos[sc.joint_qpos] = saved
        mujoco.mj_forward(m, d)
        return hit

    def close(self, data: mujoco.MjData) -> np.ndarray | None:
        """Close along the predefined path until the mean pad force reaches F_d (seed 004, Alg. 1 lines 2-4);
        returns the joint targets that hold it, or None if the path misses the object.

        The free-space part of the path is skipped: the first touching point of the path is found by
        collision checks (bisection), the fingers are put 0.6 deg before it, and from there they close
        in simulation -- 6.5 deg/s until both pads touch, then 3.3 deg/s -- until ``F_k >= F_d``.
        """
        q_open, q_close = self.hand.open_pose, self.hand.close_pose
        path = q_close - q_open
        lo, hi = 0.0, 1.0
        if self.touches(data, q_open) or not self.touches(data, q_close):
            return None
        for _ in range(14):
            mid = 0.5 * (lo + hi)
            if self.touches(data, q_open + mid * path):
                hi = mid
            else:
                lo = mid
        s = max(0.0, lo - 0.01)
        m, d, sc = self.scene.model, data, self.scene
        d.qpos[sc.joint_qpos] = q_open + s * path
        d.ctrl[sc.planar_actuators] = q_open + s * path if self.control == "position" else 0.0
        if m.na:
            d.act[m.actuator_actadr[self._act_ctrl]] = d.ctrl[self._act_ctrl]
        mujoco.mj_forward(m, d)
        both, substeps = False, 5
        while s < 1.0:
            s += 0.0005 if both else 0.0010
            self.servo(data, q_open + s * path, substeps)
            _, r = self.read(data)
            both = bool(r.in_contact.all())
            if both and r.total_n.mean() >= self.grip_force_n:
                return q_open + s * path
        return None

    def valid(self, data: mujoco.MjData) -> bool:
        """A blind grasp the task starts from: both pads press the object (at least 40 % of F_d each) on
        their sensing area (the solver's contact centroid at least one row inside it), and no other
        finger link touches it."""
        state, r = self.read(data)
        s = state.centroid_s()
        margin = ROW_PITCH_M
        link = self.scene.link_forces(data)
        return bool(
            np.all(r.total_n > 0.4 * self.grip_force_n)
            and np.all(np.isfinite(s))
            and np.all((s > margin) & (s < PAD_LENGTH_M - margin))
            and np.all(link < 0.1 * self.grip_force_n)
        )

    def grasp(self, data: mujoco.MjData) -> np.ndarray | None:
        """From :meth:`place`: the blind grasp, gravity on, ``settle_s`` of settling; the holding joint targets,
        or None where the grasp misses or is not :meth:`valid`."""
        q_hold = self.close(data)
        if q_hold is None:
            return None
        model = self.scene.model
        model.opt.gravity[:] = self.gravity
        self.servo(data, q_hold, int(round(self.settle_s / model.opt.timestep)))
        return q_hold if self.valid(data) else None
