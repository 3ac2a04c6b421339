"""How a :class:`~dexgym.envs.base.DexHandEnv` episode draws its object: the pose about the task's nominal one and
the mass (``mass_noise``), with the model constants MuJoCo derives from the masses refreshed.

:class:`ObjectDraw` is a mixin of the env base; tasks override ``_object_offset_m`` / ``_object_yaw_rad`` (the
nominal pose) or ``_draw_object_pose`` (their own distribution).
"""

from __future__ import annotations

import mujoco
import numpy as np


class ObjectDraw:
    """Mixin of :class:`~dexgym.envs.base.DexHandEnv` (needs ``model``, ``scene``, ``np_random``, the noise
    arguments, and the nominal ``_mass0`` / ``_inertia0``)."""

    def _object_offset_m(self) -> np.ndarray:
        """World offset of the object's nominal centre from the hand's grasp centre (task hook)."""
        return np.zeros(3)

    def _object_yaw_rad(self) -> float:
        """Nominal yaw (rad) of the object about world z (task hook; the drawn noise is added to it)."""
        return 0.0

    def _draw_object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        rng = self.np_random
        centre = self.scene.object_centre_m + self._object_offset_m()
        pos = centre + rng.uniform(-1.0, 1.0, 3) * self.object_pos_noise_m
        yaw = self._object_yaw_rad() + rng.uniform(-1.0, 1.0) * self.object_yaw_noise_rad
        quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        return pos, quat

    def set_object_mass_scale(self, scale: float) -> None:
        """Scale the object's mass and inertia by ``scale`` (relative to the model's), and refresh the model constants
        derived from them.

        ``mj_setConst`` recomputes what the constraint solver derives from masses (e.g. the
        bodies' inverse weights); it overwrites the data it is given, hence a scratch ``MjData``.
        """
        m = self.model
        for b in self.scene.object_bodies:
            m.body_mass[b] = self._mass0[b] * scale
            m.body_inertia[b] = self._inertia0[b] * scale
        if self._const_data is None:
            self._const_data = mujoco.MjData(m)
        mujoco.mj_setConst(m, self._const_data)

    def object_mass_kg(self) -> float:
        return float(self.model.body_mass[self.scene.object_bodies].sum())
