"""How a :class:`~dexgym.envs.base.DexHandEnv`'s normalised actions map onto the hand's actuators, and back.

:class:`HandControl` is the part of the env base that converts between actions in [-1, 1], actuator controls
(servo targets in rad or torques in N m), actuated joint coordinates and the observed posture. The mapping itself
is :class:`~dexgym.envs.action_map.ActionMap` (affine per actuator, or through a hand's action transform such as
the DLR/HIT II synergies); the env owns one as ``self.action_map``. Experts and datasets call these methods to
express what they command as the env's action.
"""

from __future__ import annotations

import numpy as np

from dexgym.envs.action_map import ActionMap


class HandControl:
    """Mixin of :class:`~dexgym.envs.base.DexHandEnv`: the control mapping (needs ``self.action_map``,
    ``self.control``, ``self.hand``, ``self.scene``, ``self.data``, ``self.model``)."""

    def _make_action_map(self, control: str, ctrl_low: np.ndarray, ctrl_high: np.ndarray) -> ActionMap:
        """Hook: the action map of the scene's actuators (default: the hand's, :meth:`ActionMap.for_hand`)."""
        return ActionMap.for_hand(self.hand, control, ctrl_low, ctrl_high)

    def action_to_ctrl(self, action: np.ndarray) -> np.ndarray:
        """Actuator controls (rad targets or N m) of a normalised action (through the hand's action transform)."""
        return self.action_map.to_ctrl(action)

    def ctrl_to_action(self, ctrl: np.ndarray) -> np.ndarray:
        """Normalised action (unclipped) of actuator controls (rad targets or N m).

        With an action transform: the least-squares action, whose controls are the realisable ones
        nearest to ``ctrl``.
        """
        return self.action_map.from_ctrl(ctrl)

    def joint_targets_to_action(self, theta_rad: np.ndarray) -> np.ndarray:
        """Position mode: the action commanding actuated-joint targets ``theta_rad``."""
        if self.control != "position":
            raise ValueError("joint_targets_to_action needs control='position'")
        return np.clip(self.ctrl_to_action(theta_rad), -1.0, 1.0)

    def action_names(self) -> list[str]:
        """One name per action component: ``act.<joint>`` per actuator, or ``synergy.<k>`` through a hand's
        action transform (the dataset's and LeRobot's ``action`` names)."""
        return list(self.action_map.names)

    def posture_action_map(self) -> tuple[np.ndarray, np.ndarray]:
        """Position mode: ``(matrix, offset)`` with ``matrix @ obs["joint_pos"] + offset`` the (unclipped)
        action whose servo targets are the observed joint angles (least squares on q = C theta, then
        :meth:`ctrl_to_action`): the reference a joint-position-relative policy adds its output to.

        Raises:
            ValueError: not in position control, or the hand has tendon actuators (their controls are not
                joint angles).
        """
        if self.control != "position":
            raise ValueError(f"posture_action_map needs control='position', not {self.control!r}")
        if self.hand.tendon_actuators.size:
            raise ValueError(
                f"posture_action_map: hand {self.hand.name!r} has tendon actuators, whose controls are not joint angles"
            )
        theta_of_q = np.linalg.pinv(self.scene.coupling)  # (n_actuated, n_joints)
        n_ctrl = theta_of_q.shape[0]
        offset = self.ctrl_to_action(np.zeros(n_ctrl)).astype(float)
        per_ctrl = np.stack([self.ctrl_to_action(e).astype(float) - offset for e in np.eye(n_ctrl)], axis=1)
        return per_ctrl @ theta_of_q, offset

    def torques_to_action(self, tau_nm: np.ndarray) -> np.ndarray:
        """Torque mode: the action commanding actuator torques ``tau_nm`` (N m)."""
        if self.control != "torque":
            raise ValueError("torques_to_action needs control='torque'")
        return np.clip(self.ctrl_to_action(tau_nm), -1.0, 1.0)

    def actuated_joint_pos(self) -> np.ndarray:
        """Actuated coordinates theta (rad) of the current joint angles (least squares on q = C theta)."""
        c = self.scene.coupling
        return np.linalg.lstsq(c, self.joint_pos, rcond=None)[0]

    def _set_ctrl_for_pose(self, q: np.ndarray) -> None:
        """Position mode: servo targets at the pose q; torque mode: zero torque.

        Tendon actuators go to the bottom of their range: no pull (the fingers rest on their springs).
        """
        if self.control == "position":
            self.data.ctrl[:] = np.linalg.lstsq(self.scene.coupling, q, rcond=None)[0]
        else:
            self.data.ctrl[:] = 0.0
        tendon_acts = self.hand.tendon_actuators
        if tendon_acts.size:
            self.data.ctrl[tendon_acts] = self.model.actuator_ctrlrange[self.scene.actuator_id[tendon_acts], 0]
