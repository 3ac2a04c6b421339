"""Forward kinematics and Jacobians of an arm with a hand on its flange, numpy and CasADi.

The arm's chain is evaluated by the hands' own :func:`dexgym.kinematics.finger_frames` (the same
modified DH rows the builder turned into MuJoCo bodies) with any backend: ``NUMPY`` for the
controllers, :class:`~dexgym.kinematics.CasadiOps` for the NLPs (the anthropomorphic mapping of
:mod:`dexgym.planner.anthropomorphic`). Tests hold the numpy results against MuJoCo's
``site_xpos``/``xpos`` and ``mj_jacSite``/``mj_jac``.

Frames: world = the arm's base frame. The system's joint vector is the arm's joints followed by
the hand's (:attr:`HandModel.joint_names` order, coupled joints included), MuJoCo's qpos order.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dexgym.arms.model import ArmModel
from dexgym.hands.model import HandModel
from dexgym.kinematics import NUMPY, CasadiOps, HandKinematics, finger_frames, point_jacobian


class ArmHandKinematics:
    """Kinematics of ``arm`` carrying ``hand``.

    Args:
        arm: the arm description.
        hand: the hand on its flange.
    """

    def __init__(self, arm: ArmModel, hand: HandModel) -> None:
        self.arm, self.hand = arm, hand
        self.hand_kin = HandKinematics(hand)
        self.n_arm = arm.n_joints
        self.n_hand = hand.n_joints
        self._base = np.eye(4)
        self._mount = arm.hand_mount_matrix

    def _check(self, q_arm: np.ndarray) -> np.ndarray:
        q = np.asarray(q_arm, dtype=float)
        if q.shape != (self.n_arm,):
            raise ValueError(f"q_arm must have shape ({self.n_arm},) for arm {self.arm.name!r}, got {q.shape}")
        return q

    def arm_frames(self, q_arm: Any, ops: Any = NUMPY) -> list[Any]:
        """4x4 world frames of the arm's joints (each rotates about its z axis), then the flange."""
        if ops is NUMPY:
            q_arm = self._check(q_arm)
            base = self._base
        else:
            base = ops.constant(self._base)
        return finger_frames(self.arm.chain, [q_arm[i] for i in range(self.n_arm)], base, ops)

    def palm_pose(self, q_arm: Any, ops: Any = NUMPY) -> Any:
        """4x4 world <- palm transform (the flange frame times the hand mount)."""
        flange = self.arm_frames(q_arm, ops)[-1]
        return ops.matmul(flange, ops.constant(self._mount))

    def joint_origins(self, q_arm: np.ndarray) -> np.ndarray:
        """(n_arm, 3) world positions of the joint frames' origins (m): the points of seed 003's eq. 9.4."""
        return np.stack([f[:3, 3] for f in self.arm_frames(q_arm)[:-1]])

    def palm_jacobian(self, q_arm: np.ndarray, point: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Translational and rotational Jacobians (3 x n_arm each) of a point fixed to the palm (default its origin)."""
        frames = self.arm_frames(q_arm)
        p = (frames[-1] @ self._mount)[:3, 3] if point is None else np.asarray(point, dtype=float)
        return point_jacobian(frames, p)

    def fingertip_poses(self, q_arm: np.ndarray, q_hand: np.ndarray) -> np.ndarray:
        """(n_fingers, 4, 4) world poses of the fingertip frames."""
        return self.hand_kin.fingertip_poses(q_hand, self.palm_pose(q_arm))

    def fingertip_jacobians(self, q_arm: np.ndarray, q_hand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians (n_fingers, 3, n_arm + n_hand) of the fingertip centres w.r.t. the system's joints."""
        frames = self.arm_frames(q_arm)
        palm = frames[-1] @ self._mount
        hp, hr = self.hand_kin.fingertip_jacobians(q_hand, palm)
        tips = self.hand_kin.fingertip_positions(q_hand, palm)
        n_f = len(tips)
        jacp = np.zeros((n_f, 3, self.n_arm + self.n_hand))
        jacr = np.zeros_like(jacp)
        for i in range(n_f):
            ap, ar = point_jacobian(frames, tips[i])
            jacp[i, :, : self.n_arm], jacr[i, :, : self.n_arm] = ap, ar
        jacp[:, :, self.n_arm :], jacr[:, :, self.n_arm :] = hp, hr
        return jacp, jacr

    def symbolic_palm_pose(self, q_arm: Any) -> Any:
        """CasADi 4x4 expression of the palm pose for a symbolic arm joint vector."""
        return self.palm_pose(q_arm, CasadiOps())

    def symbolic_arm_frames(self, q_arm: Any) -> list[Any]:
        """CasADi 4x4 expressions of the arm's joint frames and flange."""
        return self.arm_frames(q_arm, CasadiOps())
