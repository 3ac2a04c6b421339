"""What :class:`~dexgym.experts.tactile_two_finger.TactileTwoFingerExpert` reads: its observation and its pads.

:class:`TwoFingerPadReader` turns the observation into the joint angles, the texel forces and the task's command,
the SDH2 pads' texels into each pad's contact (seed 004, Algorithm 1, lines 6-7: the force-weighted barycentre of
the active texels and the pad total), and ``info`` into what a 3-axis skin would read (each pad's normal and
tangential force and slip speed, for the friction probe). It knows the hand's own pads only: their texel
layout, the sensor's noise and full scale.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.sdh2.pad import TEXEL_MASK, row_centres_m


class TwoFingerPadReader:
    """The two-finger expert's perception of one environment (``env.unwrapped`` of a two-finger task).

    Args:
        unwrapped: the environment (``dict_observation_space``, ``tactile_options``).
    """

    def __init__(self, unwrapped: Any) -> None:
        self.unwrapped = unwrapped
        self._rows = row_centres_m()
        self._mask = TEXEL_MASK
        self._threshold_n = 0.005
        self._contact_n = 0.05
        # texels count above the sensor's noise: only those reading over 3 noise standard deviations (the
        # pads' datasheet noise, TactileOptions.noise_std_n; 0 for a noise-free sensor), so that the noise of
        # the untouched texels neither fakes a contact nor drags the barycentre to the pad's middle
        self._floor_n = 3.0 * float(unwrapped.tactile_options.noise_std_n)

    def parse_obs(self, obs: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(joint_pos, tactile, goal)`` of a Dict observation (a flat one is unflattened first)."""
        if not isinstance(obs, Mapping):
            obs = gym.spaces.unflatten(self.unwrapped.dict_observation_space, np.asarray(obs, dtype=np.float64))
        return (
            np.asarray(obs["joint_pos"], dtype=float),
            np.asarray(obs["tactile"], dtype=float),
            np.asarray(obs["goal"], dtype=float),
        )

    def contacts_from_tactile(self, tactile: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per pad: total force F_i (N), barycentre s_i of the active texels (m), in contact, saturated."""
        raw = np.where(self._mask, tactile, 0.0)
        t = np.where(raw > self._floor_n, raw, 0.0) if self._floor_n > 0 else raw
        active = t > self._threshold_n
        f = np.where(active, t, 0.0)
        rows = f.sum(axis=2)
        total = rows.sum(axis=1)
        touching = total > self._contact_n
        s = np.where(touching, rows @ self._rows / np.maximum(total, 1e-12), 0.0)
        full = self.unwrapped.tactile_options.full_scale_n
        saturated = (raw >= 0.999 * full).any(axis=(1, 2))
        return total, s, touching, saturated

    @staticmethod
    def shear_reading(info: Mapping[str, Any] | None) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(normal, shear, slip speed)`` per pad from ``info`` (what a 3-axis skin would read), or None."""
        if not info:
            return None
        try:
            return (
                np.asarray(info["contact_normal_force"], dtype=float).reshape(2),
                np.asarray(info["contact_shear_force"], dtype=float).reshape(2),
                np.asarray(info["slip_speed"], dtype=float).reshape(2),
            )
        except (KeyError, ValueError):
            return None
