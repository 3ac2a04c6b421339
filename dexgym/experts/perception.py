"""What an expert may know: its own kinematics and dynamics, and what its fingertips feel.

* :class:`~dexgym.hands.dynamics.HandDynamics` (in :mod:`dexgym.hands`) -- the hand's own gravity torques g(q): a robot
  knows its link masses and wrist pose; it does not know the object.
* :func:`tactile_contacts` -- contact points and normals in the world from the joint angles
  (forward kinematics) and the tactile centroids (seed 003, steps 4-8: the centroid of eq.
  9.19 mapped onto the fingertip surface gives the contact location). Where a pad's reading gives
  no usable centroid (a noisy or dead pad: none, or one off the fingertip sphere) the contact is
  taken at the pad's centre, its normal the pad's -- the fingertip geometry's best guess.
* :class:`PadDenoiser` -- pad totals and centroids robust to the sensor's noise: taxels are read
  above a floor of a few noise standard deviations (what a real sensor's datasheet gives), so the
  noise of untouched taxels neither fakes a contact nor drags its centroid to the pad's centre.
* :func:`finger_torques_from_actuators` -- the joint torques the motors apply, from the
  commanded servo targets (position mode) or torques (torque mode).
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass

import numpy as np

from dexgym.kinematics import HandKinematics
from dexgym.tactile import TactileSensor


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
    local = np.array(centroid_tip, dtype=float)[touching]
    # A centroid off the fingertip sphere (none, or a non-finite one) locates nothing: the pad's centre instead.
    fingers = kinematics.hand.fingers
    radii = np.array([fingers[k].tip_radius_m for k in touching])
    radius = np.linalg.norm(local, axis=1)
    bad = ~np.isfinite(radius) | (np.abs(radius - radii) > 0.5 * radii)
    if bad.any():
        pads = np.array([np.asarray(fingers[k].pad.normal_tip) * fingers[k].tip_radius_m for k in touching[bad]])
        local[bad], radius[bad] = pads, radii[bad]
    offsets = np.einsum("nij,nj->ni", rot, local)
    points = poses[touching, :3, 3] + offsets
    normals = offsets / radius[:, None]
    return TactileContacts(touching, points, normals, np.asarray(total_n)[touching])


class PadDenoiser:
    """Pad totals and centroids read above the sensor's noise (for experts under ``tactile`` noise options).

    A noise-free sensor's observation is passed through unchanged (unless the sensor's contact
    threshold is above the expert's: then the centroids are recomputed at the expert's). With Gaussian noise of standard
    deviation sigma per taxel (``TactileOptions.noise_std_n``, clipped at zero by the sensor), an
    untouched taxel reads max(0, N(0, sigma)): 16 of them sum to ~6 sigma on average, a fake contact at
    the expert's usual 0.1 N threshold once sigma exceeds ~0.02 N, with a centroid at the pad's centre.
    Here a taxel counts only when it reads above ``floor_sigmas`` sigma, and then at its reading (an
    untouched taxel passes 3 sigma in 0.13 % of the readings; a loaded one keeps its noise, zero on
    average), the centroid is recomputed from those taxels (seed 003, eq. 9.19, on the sensor's own pad
    geometry) and the contact threshold is at least ``floor_sigmas`` sigma. Counting a taxel by its excess
    over the floor instead biases every total low and measured worse (4 episodes a cell, seeds 100-103:
    grasp_qp at 0.1 / 0.2 N noise 1/4 and 0/4 successes against 4/4 and 3/4; hold_qp and tendon_grip on
    HoldForce at 0.1 N 0/4 against 3/4 and 4/4).

    Args:
        sensor: the env's :class:`~dexgym.tactile.TactileSensor` (its options and pad geometry).
        threshold_n: the expert's contact threshold on a pad total (N).
        floor_sigmas: the per-taxel floor in noise standard deviations.
    """

    def __init__(self, sensor: TactileSensor, threshold_n: float, floor_sigmas: float = 3.0) -> None:
        sigma = float(sensor.options.noise_std_n)
        # also when the sensor's own contact threshold is above the expert's: its centroids are zero below it
        self.active = sigma > 0.0 or sensor.options.contact_threshold_n > threshold_n
        self.floor_n = floor_sigmas * sigma
        self.threshold_n = max(float(threshold_n), self.floor_n)
        # a copy of the sensor's geometry for summarising (no noise, the expert's threshold)
        self._pads = copy.copy(sensor)
        self._pads.options = dataclasses.replace(sensor.options, contact_threshold_n=self.threshold_n)

    def read(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """``(tactile_total (n_f,), tactile_centroid (n_f, 3))`` of an observation, denoised when noisy."""
        if not self.active or "tactile" not in obs:
            return np.asarray(obs["tactile_total"], dtype=float), np.asarray(obs["tactile_centroid"], dtype=float)
        raw = np.asarray(obs["tactile"], dtype=float)
        frame = self._pads.summarise(np.where(raw > self.floor_n, raw, 0.0))
        return frame.total_n, frame.centroid_tip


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
