"""The robot-hand constraints both grasp optimisations share: what keeps the hand out of the object and the
fingers out of each other.

Seed 002's grasp NLP (:class:`dexgym.planner.nlp.GraspNLP`, eqs. 4.13-4.14) and seed 003's grasp synthesis
(:class:`dexgym.grasp.synthesis.GraspSynthesis`, eqs. 9.13-9.14) write the same two things:

* **links outside the object**: sampled points on every phalanx (:func:`link_points`) and on the palm's boxes
  (:func:`palm_points`) keep a clearance from the object's surface;
* **no finger crossing**: the abduction angles of neighbouring fingers opposed to the thumb stay ordered,
  ``psi_i = splay_i + s_i theta_aa,i`` (:func:`finger_splay_offsets`, :func:`abduction_sign`), and their
  fingertips stay apart (:func:`neighbour_ordering`).

The functions take numeric or CasADi frames and joint vectors alike (they only add, scale and index).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from dexgym.hands.model import HandModel
from dexgym.kinematics import HandKinematics


def finger_splay_offsets(kin: HandKinematics, n_fingers: int) -> np.ndarray:
    """Base splay angle of every finger (rad): the angle of its proximal phalanx in the palm's y-z plane at zero
    joint angles, about the palm normal; its abduction angle adds to it (seed 002, eq. 4.13 / seed 003, eq. 9.13)."""
    frames = kin.finger_frames(np.zeros(kin.hand.n_joints))
    out = np.zeros(n_fingers)
    for i, fr in enumerate(frames):
        d = fr[2][:3, 3] - fr[1][:3, 3] if len(fr) > 3 else fr[-1][:3, 3] - fr[0][:3, 3]
        out[i] = np.arctan2(d[1], d[2])
    return out


def abduction_sign(kin: HandKinematics, coupling: np.ndarray, theta_mid: np.ndarray, finger: int, col: int) -> float:
    """+1 if increasing actuated joint ``col`` (the finger's first, its abduction) moves ``finger``'s tip towards
    +y of the palm, else -1 (at the mid-range posture ``theta_mid``)."""
    theta = theta_mid.copy()
    p0 = kin.fingertip_positions(coupling @ theta)[finger]
    theta[col] += 1e-4
    p1 = kin.fingertip_positions(coupling @ theta)[finger]
    return 1.0 if p1[1] >= p0[1] else -1.0


def link_points(frames: list[Any], finger: Any) -> list[Any]:
    """Sampled points on the phalanges (palm frame): the middle and end of every inner link, the middle of the
    distal capsule (which stops a tip radius short of the fingertip centre). ``frames``: the finger's joint frames
    then its tip (numeric or symbolic 4x4)."""
    pts = []
    origins = [fr[:3, 3] for fr in frames]
    n = len(frames) - 1  # joint frames; the last entry is the tip
    lengths = [np.linalg.norm(j.dh.a_m) + abs(j.dh.d_m) for j in finger.joints[1:]] + [
        sum(abs(r.a_m) + abs(r.d_m) for r in finger.tip)
    ]
    for k in range(n):
        if lengths[k] < 1e-3:
            continue
        start, end = origins[k], origins[k + 1]
        if k == n - 1:
            frac = 1.0 - float(finger.tip_radius_m) / lengths[k]
            pts.append(start + 0.5 * frac * (end - start))
        else:
            pts.append(start + 0.5 * (end - start))
            pts.append(end)
    return pts


def palm_points(hand: HandModel) -> list[np.ndarray]:
    """The corners, edge midpoints and face centres of the palm's boxes (palm frame, m)."""
    out = []
    for box in hand.palm:
        h, c = np.asarray(box.half_size_m), np.asarray(box.pos_m)
        for sx in (-1, 0, 1):
            for sy in (-1, 0, 1):
                for sz in (-1, 0, 1):
                    if (sx, sy, sz) != (0, 0, 0):
                        out.append(c + h * np.array([sx, sy, sz]))
    return out


def neighbour_ordering(
    kin: HandKinematics,
    coupling: np.ndarray,
    theta_mid: np.ndarray,
    actuator_fingers: np.ndarray,
    theta: Any,
    tips: list[Any],
    tip_gap_m: float,
) -> list[tuple[tuple[int, int], Any, Any]]:
    """Per pair of neighbouring fingers opposed to the thumb (finger 0): ``((i, j), psi_i - psi_j, gap)`` with
    ``psi_i - psi_j <= 0`` the abduction ordering (no crossing) and ``gap >= 0`` the fingertips apart by their radii
    and ``tip_gap_m`` (``|tip_i - tip_j|^2 - (r_i + r_j + tip_gap_m)^2``)."""
    hand = kin.hand
    splay = finger_splay_offsets(kin, len(hand.fingers))
    opposed = list(range(1, len(hand.fingers)))
    out = []
    for i, j in zip(opposed[:-1], opposed[1:], strict=True):
        ci, cj = (int(np.nonzero(actuator_fingers == k)[0][0]) for k in (i, j))
        psi_i = splay[i] + abduction_sign(kin, coupling, theta_mid, i, ci) * theta[ci]
        psi_j = splay[j] + abduction_sign(kin, coupling, theta_mid, j, cj) * theta[cj]
        gap = hand.fingers[i].tip_radius_m + hand.fingers[j].tip_radius_m + tip_gap_m
        out.append(((i, j), psi_i - psi_j, ca.sumsqr(tips[i] - tips[j]) - gap**2))
    return out
