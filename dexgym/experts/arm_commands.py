"""The arm-hand commands of the ReachGrasp-v0 experts (:mod:`dexgym.experts.reach_grasp`).

:class:`ArmCommandMixin` turns the reference configuration (the arm's joints and the hand's actuated coordinates)
into the env's action per its ``control`` -- ``position``: the reference as servo targets; ``velocity``: the
reference's rate; ``torque``: computed torque on the arm about the reference (M(q) from the robot's own model,
a critically damped PD with integral action, the fingers' and the lifted object's weight fed forward; see
:mod:`dexgym.experts.reach_grasp` for what it measured) -- and holds the palm's inverse kinematics the approach and
the lift move by. It is a mixin of :class:`~dexgym.experts.reach_grasp.ReachGraspExpert`, which owns the state it
reads (ranges, limits, gains, the kinematics) and moves (``x_ref``, ``ref_rate``, ``err_integral``).
"""

from __future__ import annotations

import mujoco
import numpy as np

from dexgym.arms.builder import build_arm_hand_spec


class ArmCommandMixin:
    """The reference's commands per control mode and the palm's inverse kinematics (see the module docstring)."""

    #: torque mode: the joint PD (run at the control rate) is critically damped at this bandwidth -- the
    #: servos' own 30-60 rad/s would be unstable sampled at 25 Hz
    torque_bandwidth_rad_s = 10.0
    #: ... with integral action at this rate (1/s)
    torque_integral_rate = 4.0

    def _inertia(self) -> np.ndarray:
        """The actuated coordinates' inertia (kg m^2; the arm's M_jj, the hand's diag(C^T M C)) at home, from
        the robot's own model (torque mode's PD)."""
        self._dyn_model = build_arm_hand_spec(self.arm, self.hand, "torque", gravity=True).compile()
        self._dyn_data = mujoco.MjData(self._dyn_model)
        data = self._dyn_data
        data.qpos[: self.n_arm] = self.arm.home_pose
        mujoco.mj_forward(self._dyn_model, data)
        full = np.zeros((self._dyn_model.nv, self._dyn_model.nv))
        mujoco.mj_fullM(self._dyn_model, data, full)
        n = self.n_arm
        hand = np.diag(self.c_hand.T @ full[n:, n:] @ self.c_hand)
        return np.concatenate([np.diag(full)[:n], hand])

    def load_torques(self, q: np.ndarray, palm: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Torque mode's feedforward (N m): on the arm's joints the share of the weight its controller does not
        compensate (the fingers'), and, once the object is lifted (``palm`` given), its nominal weight; on the
        hand's actuated coordinates the fingers' own weight, C^T g(q)."""
        m, d = self._dyn_model, self._dyn_data
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        bias = d.qfrc_bias - d.qfrc_gravcomp
        tau = bias[: self.n_arm].copy()
        if palm is not None:
            centre = palm[:3, :3] @ self.layout.grasp_centre_in_palm(self.hand, self.obj) + palm[:3, 3]
            jp, _ = self.kin.palm_jacobian(q[: self.n_arm], centre)
            tau -= jp.T @ (self.obj.total_mass_kg * self.g_world)
        return tau, self.c_hand.T @ bias[self.n_arm :]

    def arm_inertia(self) -> np.ndarray:
        """The arm's joint-space inertia block M_aa(q) (kg m^2) at the configuration the last
        :meth:`load_torques` set (the robot's own model: the arm's and the hand's links; the object not
        included)."""
        m, d = self._dyn_model, self._dyn_data
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        return full[: self.n_arm, : self.n_arm]

    def command(
        self, target: np.ndarray, obs: dict[str, np.ndarray], hand_ctrl: np.ndarray | None = None
    ) -> np.ndarray:
        """The action moving the reference to ``target`` (actuated coordinates); the hand's own command if given."""
        u = self.unwrapped
        target = np.clip(target, self.lo, self.hi)
        n = self.n_arm
        if self.control == "velocity":
            goal = target.copy()
            if hand_ctrl is not None:
                goal[n:] = hand_ctrl
            v = np.clip((goal - self.x_ref) / self.dt, -self.vmax, self.vmax)
            self.x_ref = np.clip(self.x_ref + v * self.dt, self.lo, self.hi)
            return (v / self.vmax).astype(np.float32)
        previous, self.x_ref = self.x_ref, target
        if self.control == "position":
            ctrl = target.copy()
            if hand_ctrl is not None:
                ctrl[n:] = hand_ctrl
            return u.ctrl_to_action(ctrl).clip(-1.0, 1.0)
        q = np.asarray(obs["joint_pos"], dtype=float)
        qd = np.asarray(obs["joint_vel"], dtype=float)
        ctrl = np.zeros(len(target))
        ref_rate = (target[:n] - previous[:n]) / self.dt  # the reference's rate: a velocity feedforward
        ref_accel = (ref_rate - self.ref_rate) / self.dt if self.ref_rate is not None else np.zeros(n)
        self.ref_rate = ref_rate
        palm = self.kin.palm_pose(q[:n]) if self.phase in ("lift", "hold") else None
        tau_arm, tau_hand = self.load_torques(q, palm)
        w = self.torque_bandwidth_rad_s
        err = target[:n] - q[:n]
        # integral action (rate torque_integral_rate / s): contact and unmodelled loads leave no steady error
        self.err_integral = np.clip(self.err_integral + err * self.dt, -0.05, 0.05)
        # computed torque: the arm's own inertia M(q) (its full block, the joints' coupling included) times the
        # reference's acceleration plus a critically damped PD at bandwidth w on the tracking error
        pd = w * w * (err + self.torque_integral_rate * self.err_integral) + 2.0 * w * (ref_rate - qd[:n])
        accel = ref_accel + pd
        ctrl[:n] = self.arm_inertia() @ accel + tau_arm
        kp, kd = self.kp_torque, self.kd_torque
        if hand_ctrl is not None:
            ctrl[n:] = hand_ctrl
        else:  # the same PD on the hand's actuated coordinates, with g(q)
            th, thd = self.c_hand_pinv @ q[n:], self.c_hand_pinv @ qd[n:]
            ctrl[n:] = kp[n:] * (target[n:] - th) - kd[n:] * thd + tau_hand
        return u.ctrl_to_action(np.clip(ctrl, -self.tau_max, self.tau_max)).clip(-1.0, 1.0)

    def palm_ik(self, q_arm: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Arm joints near ``q_arm`` putting the palm at the pose ``goal`` (damped least squares, 3 steps)."""
        q = q_arm.copy()
        for _ in range(3):
            pose = self.kin.palm_pose(q)
            err_p = goal[:3, 3] - pose[:3, 3]
            r = pose[:3, :3].T @ goal[:3, :3]
            err_r = pose[:3, :3] @ (0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]))
            jp, jr = self.kin.palm_jacobian(q)
            j = np.vstack([jp, jr])
            e = np.concatenate([err_p, err_r])
            q = q + j.T @ np.linalg.solve(j @ j.T + 1e-6 * np.eye(6), e)
        return np.clip(q, self.lo[: self.n_arm], self.hi[: self.n_arm])
