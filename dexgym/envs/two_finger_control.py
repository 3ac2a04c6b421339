"""How the two-finger envs' normalised actions map to the four planar actuators (position targets or torques).

:class:`TwoFingerControl` is a mixin of :class:`~dexgym.envs.tactile_two_finger.TactileTwoFingerEnv`; the map itself
is the env's :class:`~dexgym.envs.action_map.ActionMap` (``action_map``), as in the five-finger envs.
"""

from __future__ import annotations

import numpy as np


class TwoFingerControl:
    """Mixin of :class:`~dexgym.envs.tactile_two_finger.TactileTwoFingerEnv` (needs ``action_map``, ``control``)."""

    def action_names(self) -> list[str]:
        """One name per action component: ``act.<joint>`` of the four planar actuators (the dataset's and LeRobot's
        ``action`` names, as :meth:`dexgym.envs.base.DexHandEnv.action_names`)."""
        return list(self.action_map.names)

    def joint_targets_to_action(self, q_rad: np.ndarray) -> np.ndarray:
        """Position mode: the action commanding planar joint targets ``q_rad`` (4,), clipped to [-1, 1]."""
        if self.control != "position":
            raise ValueError(f"joint_targets_to_action needs control='position', not {self.control!r}")
        return np.clip(self.action_map.from_ctrl(q_rad), -1.0, 1.0)

    def action_to_ctrl(self, action: np.ndarray) -> np.ndarray:
        """Controls of the planar actuators (rad targets or N m) for a normalised action."""
        return self.action_map.to_ctrl(action)
