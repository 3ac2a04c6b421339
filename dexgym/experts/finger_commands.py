"""How the tactile force experts move the fingers (:mod:`dexgym.experts.grasp_force`, steps 1 and 5).

:class:`FingerCommandMixin` holds the joint side of :class:`~dexgym.experts.grasp_force.TactileForceController`:
the actuated state from the joint angles, each finger's closing path before touch (thumb first), the mapping of
solved actuated torques tau to commands -- torques in torque mode, servo set-points ``theta = q + K^-1 tau`` in
position mode (seed 003, eq. 9.27), taken about a held reference where ``stiffness_share`` keeps part of the
servos' stiffness -- and the motor torques read back from the last command (the hand's joint-torque sensing).

It is a mixin: the controller owns the state it reads (coupling pseudo-inverse ``_c_pinv``, gains ``kp``/``kv``,
limits ``tau_max``, the closing path ``theta_open``/``theta_close``, the pads) and the per-episode state it moves
(``progress``, ``touched``, ``last_ctrl``, ``theta_ref``, ``free_setpoints``).
"""

from __future__ import annotations

import numpy as np


class FingerCommandMixin:
    """The fingers' closing motion and the torque-to-command mapping (see the module docstring)."""

    #: close the thumb (finger 0) before the others
    thumb_first = True

    def actuated_state(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.asarray(obs["joint_pos"], dtype=float)
        qd = np.asarray(obs["joint_vel"], dtype=float)
        return q, self._c_pinv @ q, self._c_pinv @ qd

    def command(self, tau: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """The action applying actuated torques ``tau`` (torque mode) or holding them with the servos."""
        u = self.unwrapped
        if self.control == "torque":
            ctrl = np.clip(tau, -self.tau_max, self.tau_max)
        else:
            ctrl = theta + tau / self.kp  # seed 003, eq. 9.27
        self.last_ctrl = ctrl
        return u.ctrl_to_action(ctrl).clip(-1.0, 1.0)

    def motor_torques(self, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray | None:
        """The actuated torques the motors applied last step (from the last command)."""
        if self.last_ctrl is None:
            return None
        if self.control == "torque":
            return np.clip(self.last_ctrl, -self.tau_max, self.tau_max)
        return np.clip(self.kp * (self.last_ctrl - theta) - self.kv * theta_dot, -self.tau_max, self.tau_max)

    def closing_targets(self) -> np.ndarray:
        """Servo targets on each finger's closing path at its current progress."""
        s = self.progress[self.act_finger]
        return self.theta_open + s * (self.theta_close - self.theta_open)

    def closing_step(self, obs: dict[str, np.ndarray]) -> None:
        _, theta, _ = self.actuated_state(obs)
        where = self.path_position(theta)
        if self.last_ctrl is None:  # first step: start each finger's path where the finger is
            self.progress = where.copy()
        touching = self.pads.read(obs)[0] > self.threshold
        new = touching & ~self.touched
        self.progress[new] += self.preload / max(1e-9, float(np.linalg.norm(self.theta_close - self.theta_open)))
        # A finger without contact closes on from where it actually is (the object may have moved
        # away from it); a stale, further-closed target would make it strike the object.
        self.touched = touching
        # The thumb closes first and waits for the object; the fingers follow once it touches
        # (or once it has run its path), so they push the object into the thumb, not past it.
        speed = np.full(self.n_fingers, self.close_speed)
        if self.thumb_first and not touching[0] and where[0] < 0.999:
            speed[1:] = 0.0
        free = ~touching
        self.progress[free] = where[free] + speed[free]
        self.progress = np.clip(self.progress, 0.0, 1.0)

    def path_position(self, theta: np.ndarray) -> np.ndarray:
        """Each finger's position on its closing path (least-squares projection of its joints)."""
        d = self.theta_close - self.theta_open
        out = np.zeros(self.n_fingers)
        for k in range(self.n_fingers):
            sel = self.act_finger == k
            dk = d[sel]
            out[k] = np.clip((theta[sel] - self.theta_open[sel]) @ dk / max(dk @ dk, 1e-12), 0.0, 1.0)
        return out

    #: share s of the servos' stiffness kept about the hold's reference angles (position control)
    stiffness_share = 0.0
    #: fingers that do not touch keep closing (False: they keep the set-points they had when the
    #: solved hold began); with a held reference, a free finger's reference follows it, so the
    #: stiffness holds it where it touches again
    close_free_fingers = True

    @property
    def holds_reference(self) -> bool:
        """Whether set-points are taken about a held reference (position control, stiffness kept)."""
        return self.control == "position" and self.stiffness_share > 0

    def servo_reference(self, theta: np.ndarray) -> np.ndarray:
        """The angles the set-points theta_ref + tau / K are taken about (seed 003, eq. 9.27).

        Eq. 9.27 computes the motor set-points for the link angles q at contact detection; the
        servo stiffness K then holds the fingers about q while they exert tau. Taken about the
        current angles every step (``stiffness_share = 0``) the servos exert tau wherever the
        fingers are -- pure force control, under which the plan's errors (contact locations,
        phalanx contacts the pads do not see) make the object creep and turn until the grasp is
        lost. With ``stiffness_share = s`` they are taken about theta + s (theta_ref - theta), the
        reference theta_ref latched at the first solved step (and moved by the grip regulation).
        """
        if not self.holds_reference:
            return theta
        if self.theta_ref is None:
            self.theta_ref = theta.copy()
        return theta + self.stiffness_share * (self.theta_ref - theta)

    def blended_action(self, obs: dict[str, np.ndarray], tau: np.ndarray | None) -> np.ndarray:
        """Solved torques on touching fingers; closing motion on the others."""
        _, theta, theta_dot = self.actuated_state(obs)
        target = self.closing_targets()
        if self.control == "position":
            if tau is None:
                ctrl = target
            else:
                free = ~self.touched[self.act_finger]
                if self.close_free_fingers and self.theta_ref is not None:
                    self.theta_ref[free] = theta[free]  # re-latched where the finger touches again
                ctrl = self.servo_reference(theta) + tau / self.kp
                if self.close_free_fingers:
                    ctrl[free] = target[free]
                else:
                    if self.free_setpoints is None:
                        self.free_setpoints = (self.last_ctrl if self.last_ctrl is not None else target).copy()
                    ctrl[free] = self.free_setpoints[free]
            self.last_ctrl = ctrl
            return self.unwrapped.ctrl_to_action(ctrl).clip(-1.0, 1.0)
        # torque mode: a PD towards the closing target for free fingers, the solved torques otherwise
        g_act = self.C.T @ self.dyn.gravity_torques(np.asarray(obs["joint_pos"]))
        pd = self.kp * (target - theta) - 2.0 * np.sqrt(self.kp * 2e-3) * theta_dot + g_act
        ctrl = pd if tau is None else np.where(self.touched[self.act_finger], tau, pd)
        ctrl = np.clip(ctrl, -self.tau_max, self.tau_max)
        self.last_ctrl = ctrl
        return self.unwrapped.ctrl_to_action(ctrl).clip(-1.0, 1.0)
