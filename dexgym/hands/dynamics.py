"""The hand's own dynamics: gravity torques g(q) from a hand-only MuJoCo model.

The model is built from the same :class:`~dexgym.hands.model.HandModel` by the same builder and mounted like the
real one (a robot knows its link masses and wrist pose; it does not know the object). Used by the experts
(:mod:`dexgym.experts.perception`) and by seed 001's statics (:mod:`dexgym.tendon.statics`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from dexgym.hands.builder import add_hand
from dexgym.hands.model import HandModel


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
