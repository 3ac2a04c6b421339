"""Where ``robust_grasp`` plans its contacts and the normal forces it senses there (:mod:`dexgym.experts.robust_grasp`).

:class:`PlanContactsMixin` refines the contacts touch locates (seed 003, steps 4-8;
:func:`dexgym.experts.perception.tactile_contacts`) before the LP is set up on them:

* a pad reading whose centroid sits at the fingertip's centre (noise) is taken at the pad's centre;
* a contact whose centroid lies near the pad's rim (beyond :attr:`~PlanContactsMixin.pad_trust_rad`) is only
  partly on the pad: where the observation has the object's pose it is taken where the fingertip meets the
  object's surface;
* fingers hovering within :attr:`~PlanContactsMixin.hover_gap_m` of the surface join the plan as contacts sensing
  0 N (so the LP may load them again);

and senses each contact's normal force for the inner loop (the pad where the contact is well on it, else the
flexible-joint model, eq. 9.26). It is a mixin of :class:`~dexgym.experts.robust_grasp.RobustGraspExpert`, whose
state (the hand's kinematics, the palm pose, the object) it reads.
"""

from __future__ import annotations

import numpy as np

from dexgym.experts.perception import TactileContacts
from dexgym.grasp.surface import ContactGeometry
from dexgym.transforms import quat_to_mat


class PlanContactsMixin:
    """The contacts of ``robust_grasp``'s plan and their sensed normal forces (see the module docstring)."""

    #: a pad's reading is trusted where its centroid lies within this of the pad's centre (rad); farther out part of
    #: the contact falls off the pad, which then reads too little
    pad_trust_rad = np.deg2rad(20.0)

    #: a finger whose fingertip is within this of the object's surface (and that the pad does not feel) is
    #: planned as a contact at the surface point nearest its fingertip (where the observation has the object's pose)
    hover_gap_m = 0.003

    def _sensed_normal_forces(
        self, obs: dict[str, np.ndarray], tc: TactileContacts, J: np.ndarray, g_act: np.ndarray
    ) -> np.ndarray:
        """Each contact's normal force as sensed: the pad's total where the contact is well on the pad, else the
        force the finger's servos exert by the flexible-joint model, ``J_i^T f_i = K (theta_cmd - q) - g(q)``
        (eq. 9.26; the hand's own joint-torque sensing)."""
        sensed = np.asarray(tc.forces_n, dtype=float).copy()
        _, theta, theta_dot = self.actuated_state(obs)
        tau_m = self.motor_torques(theta, theta_dot)
        centroids = np.asarray(obs["tactile_centroid"], dtype=float)
        for k, finger in enumerate(tc.fingers):
            if not self._off_pad(finger, centroids[finger]) and np.linalg.norm(centroids[finger]) > 0:
                continue
            if tau_m is None or sensed[k] <= 0:
                continue
            cols = self.act_finger == finger
            jt = J[3 * k : 3 * k + 3][:, cols].T
            f_k = np.linalg.lstsq(jt, (tau_m - g_act)[cols], rcond=None)[0]
            sensed[k] = max(sensed[k], float(f_k[0]))
        return sensed

    def _pad_normals_where_degenerate(self, q: np.ndarray, tc: TactileContacts) -> TactileContacts:
        """A contact whose centroid sits at the fingertip's centre (a noisy pad reading) has no direction: it is
        taken at the pad's centre instead."""
        bad = np.linalg.norm(tc.normals, axis=1) < 0.5
        if not bad.any():
            return tc
        poses = self.kin.fingertip_poses(q, self.palm_pose)
        normals, points = tc.normals.copy(), tc.points.copy()
        for k in np.nonzero(bad)[0]:
            finger = tc.fingers[k]
            pad = self.hand.fingers[finger].pad
            n_tip = np.asarray(pad.normal_tip if pad is not None else (1.0, 0.0, 0.0), dtype=float)
            normals[k] = poses[finger, :3, :3] @ n_tip
            points[k] = poses[finger, :3, 3] + self.hand.fingers[finger].tip_radius_m * normals[k]
        return TactileContacts(tc.fingers, points, normals, tc.forces_n)

    def _object_frame(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
        """``(world <- object rotation, object centre (world))`` from the observation, None where it has no pose."""
        if "object_pos" not in obs or "object_quat" not in obs:
            return None
        rot_w = self.palm_pose[:3, :3]
        return rot_w @ quat_to_mat(obs["object_quat"]), rot_w @ np.asarray(obs["object_pos"]) + self.palm_pose[:3, 3]

    def _surface_contact(self, r_wo: np.ndarray, p_w: np.ndarray, tip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The object's surface point nearest a fingertip centre and the inward normal there (world)."""
        local = r_wo.T @ (tip - p_w)
        geo = ContactGeometry.for_points(self.obj, local[None])
        return r_wo @ geo.project(local, 0) + p_w, -(r_wo @ np.asarray(geo.normal(local, 0)))

    def _geometric_where_off_pad(
        self, obs: dict[str, np.ndarray], q: np.ndarray, tc: TactileContacts
    ) -> TactileContacts:
        """Contacts whose pad centroid lies beyond :attr:`pad_trust_rad` from the pad's centre: the pad sees only
        part of them and its centroid is pulled to its rim, so where the observation has the object's pose the
        contact is taken where the fingertip meets the object's surface instead."""
        frame = self._object_frame(obs)
        if frame is None or tc.n == 0:
            return tc
        centroids = np.asarray(obs["tactile_centroid"], dtype=float)
        tips = self.kin.fingertip_positions(q, self.palm_pose)
        points, normals, changed = tc.points.copy(), tc.normals.copy(), False
        for k, finger in enumerate(tc.fingers):
            if not self._off_pad(finger, centroids[finger]):
                continue
            points[k], normals[k] = self._surface_contact(*frame, tips[finger])
            changed = True
        return TactileContacts(tc.fingers, points, normals, tc.forces_n) if changed else tc

    def _off_pad(self, finger: int, centroid: np.ndarray) -> bool:
        pad = self.hand.fingers[finger].pad
        norm = float(np.linalg.norm(centroid))
        if pad is None or norm == 0:
            return False
        c = float(centroid @ np.asarray(pad.normal_tip)) / norm
        return bool(np.arccos(np.clip(c, -1.0, 1.0)) > self.pad_trust_rad)

    def _with_hovering(self, obs: dict[str, np.ndarray], q: np.ndarray, tc: TactileContacts) -> TactileContacts:
        """``tc`` plus the fingers hovering on the object (:attr:`hover_gap_m`), as contacts sensing 0 N.

        The LP's least forces leave some fingers unloaded; the inner loop then holds them just on the surface,
        where the pads feel nothing. Planned as contacts, the LP can load them again when the load turns (the
        inner loop presses them in); otherwise the plan would have the touching fingers alone.
        """
        if self.hover_gap_m <= 0 or "object_pos" not in obs or "object_quat" not in obs:
            return tc
        rot_w = self.palm_pose[:3, :3]
        r_wo = rot_w @ quat_to_mat(obs["object_quat"])
        p_w = rot_w @ np.asarray(obs["object_pos"]) + self.palm_pose[:3, 3]
        tips = self.kin.fingertip_positions(q, self.palm_pose)
        fingers, points, normals = list(tc.fingers), list(tc.points), list(tc.normals)
        forces = list(tc.forces_n)
        for k in range(self.n_fingers):
            if k in fingers:
                continue
            local = r_wo.T @ (tips[k] - p_w)
            gap = float(self.obj.surface_distance(local)[0]) - self.hand.fingers[k].tip_radius_m
            if gap > self.hover_gap_m:
                continue
            geo = ContactGeometry.for_points(self.obj, local[None])
            n_out = np.asarray(geo.normal(local, 0))
            fingers.append(k)
            points.append(r_wo @ geo.project(local, 0) + p_w)
            normals.append(-(r_wo @ n_out))
            forces.append(0.0)
        if len(fingers) == tc.n:
            return tc
        order = np.argsort(fingers)
        return TactileContacts(
            np.asarray(fingers)[order],
            np.asarray(points)[order],
            np.asarray(normals)[order],
            np.asarray(forces)[order],
        )
