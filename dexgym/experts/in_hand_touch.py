"""Where ``sensitivity_planner``'s fingers hold the object, from touch (:mod:`dexgym.experts.sensitivity_planner`).

:class:`HeldContactsMixin` gives the first grasp's held contacts (step 1): which of the placement's fingers touch
the object (their pads feel it, or without tactile observations their fingertip lies within 1 mm of its surface)
and, for each, the contact on the fingertip and on the object -- the tactile centroid mapped onto the fingertip
sphere (seed 003, eq. 9.19) where the pad feels the object, else the fingertip point facing its nearest surface
point. It is a mixin of :class:`~dexgym.experts.sensitivity_planner.SensitivityPlannerExpert`, whose kinematics,
hand, object and NLP it reads.
"""

from __future__ import annotations

import numpy as np


class HeldContactsMixin:
    """The held contacts of the first grasp, located by touch (see the module docstring)."""

    def held_contacts(
        self, obs: dict[str, np.ndarray], q: np.ndarray, pos: np.ndarray, rot: np.ndarray, fingers: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(c_ref, d_ref)`` of ``fingers``: where the pads feel the object (the tactile centroid, on the fingertip
        sphere), else the fingertip's point nearest the object, and the object's surface point there."""
        surf = self.nlp.surface
        poses = self.kin.fingertip_poses(q)[fingers]
        totals = np.asarray(obs["tactile_total"], dtype=float)[fingers] if "tactile_total" in obs else None
        centroids = np.asarray(obs["tactile_centroid"], dtype=float)[fingers] if totals is not None else None
        c_ref, d_ref = np.zeros((len(fingers), 3)), np.zeros((len(fingers), 3))
        for i, pose in enumerate(poses):
            tip, tip_rot = pose[:3, 3], pose[:3, :3]
            c_ref[i] = surf.point(surf.project(rot.T @ (tip - pos), i), i)
            r = float(self.hand.fingers[fingers[i]].tip_radius_m)
            felt = totals is not None and totals[i] > 0.05 and np.linalg.norm(centroids[i]) > 0.5 * r
            if felt:
                d_ref[i] = centroids[i] * (r / np.linalg.norm(centroids[i]))
            else:  # the fingertip point facing the object's surface point
                toward = pos + rot @ c_ref[i] - tip
                d_ref[i] = r * tip_rot.T @ (toward / max(np.linalg.norm(toward), 1e-12))
            c_world = tip + tip_rot @ d_ref[i]
            c_ref[i] = surf.point(surf.project(rot.T @ (c_world - pos), i), i)
        return c_ref, d_ref

    def touching_fingers(self, obs: dict[str, np.ndarray], q: np.ndarray, pos: np.ndarray, rot: np.ndarray):
        """Indices of the placement's fingers that touch the object: their pads feel it, or (without tactile
        observations) their fingertip lies within 1 mm of the surface."""
        names = self.hand.finger_names
        fingers = np.array([names.index(n) for n in self.placement_fingers])
        if "tactile_total" in obs:
            felt = np.asarray(obs["tactile_total"], dtype=float)[fingers] > 0.05
        else:
            tips = self.kin.fingertip_positions(q)[fingers]
            dist = self.obj.surface_distance((tips - pos) @ rot)
            radius = np.array([self.hand.fingers[f].tip_radius_m for f in fingers])
            felt = dist < radius + 1e-3
        return fingers[felt] if felt.sum() >= 2 else fingers
