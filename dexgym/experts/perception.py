"""What an expert may know: its own kinematics and dynamics, and what its fingertips feel.

* :class:`HandDynamics` -- the hand's own gravity torques g(q), from a hand-only MuJoCo model
  built from the same :class:`~dexgym.hands.model.HandModel` and mounted like the real one
  (a robot knows its link masses and wrist pose; it does not know the object).
* :func:`tactile_contacts` -- contact points and normals in the world from the joint angles
  (forward kinematics) and the tactile centroids (seed 003, steps 4-8: the centroid of eq.
  9.19 mapped onto the fingertip surface gives the contact location).
* :func:`finger_torques_from_actuators` -- the joint torques the motors apply, from the
  commanded servo targets (position mode) or torques (torque mode).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dexgym.hands.builder import add_hand
from dexgym.hands.model import HandModel
from dexgym.kinematics import HandKinematics


class HandDynamics:
    """Gravity torques of the hand alone (no object), in joint and actuated coordinates.

    Args:
        hand: the hand description.
        palm_pose: 4x4 world <- palm transform of the mounted hand.
        gravity: world gravity vector (m/s^2).
    """

    def __init__(self, hand: HandModel, palm_pose: np.ndarray, gravity: np.ndarray = (0.0, 0.0, -9.81)) -> None:
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        spec.option.gravity = np.asarray(gravity, dtype=float)
        add_hand(spec, hand, "torque", palm_pos_m=palm_pose[:3, 3], palm_rot=palm_pose[:3, :3])
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.coupling = hand.coupling_matrix()

    def set_gravity(self, gravity: np.ndarray) -> None:
        self.model.opt.gravity[:] = gravity

    def gravity_torques(self, q: np.ndarray) -> np.ndarray:
        """g(q): joint torques (N m) that hold the fingers still against gravity."""
        d = self.data
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_fwdPosition(self.model, d)
        mujoco.mj_fwdVelocity(self.model, d)
        return d.qfrc_bias.copy()

    def actuated_gravity_torques(self, q: np.ndarray) -> np.ndarray:
        """C^T g(q): the motor torques that hold the fingers (virtual work through couplings)."""
        return self.coupling.T @ self.gravity_torques(q)


@dataclass
class TactileContacts:
    """Contacts estimated from touch.

    Attributes:
        fingers: indices of the fingers in contact.
        points: (n, 3) contact points (world, m).
        normals: (n, 3) unit normals from the fingertip into the object (world).
        forces_n: (n,) pad totals (N): the measured normal forces.
    """

    fingers: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    forces_n: np.ndarray

    @property
    def n(self) -> int:
        return len(self.fingers)


def tactile_contacts(
    kinematics: HandKinematics,
    q: np.ndarray,
    palm_pose: np.ndarray,
    centroid_tip: np.ndarray,
    total_n: np.ndarray,
    threshold_n: float = 0.1,
) -> TactileContacts:
    """Contact points and normals from joint angles and tactile centroids.

    Args:
        kinematics: the hand's kinematics.
        q: hand joint angles (rad).
        palm_pose: 4x4 world <- palm transform.
        centroid_tip: (n_fingers, 3) tactile centroids on the fingertip spheres (fingertip frame, m).
        total_n: (n_fingers,) pad totals (N).
        threshold_n: a finger is in contact when its pad total exceeds this.
    """
    poses = kinematics.fingertip_poses(q, palm_pose)
    touching = np.nonzero(np.asarray(total_n) > threshold_n)[0]
    rot = poses[touching, :3, :3]
    local = np.asarray(centroid_tip)[touching]
    points = poses[touching, :3, 3] + np.einsum("nij,nj->ni", rot, local)
    radius = np.linalg.norm(local, axis=1, keepdims=True)
    normals = np.einsum("nij,nj->ni", rot, local) / np.maximum(radius, 1e-12)
    return TactileContacts(touching, points, normals, np.asarray(total_n)[touching])


def finger_torques_from_actuators(
    control: str,
    ctrl: np.ndarray,
    theta: np.ndarray,
    theta_dot: np.ndarray,
    kp: np.ndarray,
    kv: np.ndarray,
    torque_limits: np.ndarray,
) -> np.ndarray:
    """Actuated torques (N m) the motors apply: the commanded torque, or the servo law of position mode."""
    if control == "torque":
        return np.clip(ctrl, -torque_limits, torque_limits)
    return np.clip(kp * (ctrl - theta) - kv * theta_dot, -torque_limits, torque_limits)
