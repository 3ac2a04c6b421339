"""The robot-hand constraints both grasp optimisations share (dexgym.grasp.hand_clearance), checked by hand."""

from __future__ import annotations

import numpy as np
import pytest

from dexgym.grasp.hand_clearance import abduction_sign, link_points, neighbour_ordering, palm_points
from dexgym.hands.library import make_hand
from dexgym.kinematics import HandKinematics


def test_palm_points_are_a_boxs_corners_edges_and_faces():
    hand = make_hand("dlr_hit2")
    pts = np.array(palm_points(hand))
    assert len(pts) == 26 * len(hand.palm)
    box = hand.palm[0]
    c, h = np.asarray(box.pos_m), np.asarray(box.half_size_m)
    first = pts[:26]
    assert np.allclose(first.min(axis=0), c - h) and np.allclose(first.max(axis=0), c + h)
    assert not np.any(np.all(np.isclose(first, c), axis=1))  # the centre is not a point on the box


def test_link_points_sample_each_link_and_stop_short_of_the_tip():
    hand = make_hand("dlr_hit2")
    kin = HandKinematics(hand)
    theta = hand.actuated_ranges.mean(axis=1)
    frames = kin.finger_frames(hand.coupling_matrix() @ theta)[1]
    finger = hand.fingers[1]
    pts = link_points(frames, finger)
    origins = [fr[:3, 3] for fr in frames]
    # the distal sample: half way along the distal link less the tip radius
    start, end = origins[-2], origins[-1]
    length = sum(abs(r.a_m) + abs(r.d_m) for r in finger.tip)
    expected = start + 0.5 * (1.0 - finger.tip_radius_m / length) * (end - start)
    np.testing.assert_allclose(pts[-1], expected)
    for p in pts[:-1]:  # every other sample lies on a link between two joint origins
        assert any(
            np.isclose(np.linalg.norm(p - a) + np.linalg.norm(b - p), np.linalg.norm(b - a))
            for a, b in zip(origins[:-1], origins[1:], strict=False)
        )


def test_neighbour_ordering_of_the_opposed_fingers():
    """dlr_hit2: fingers 1-2, 2-3 and 3-4 are neighbours; the ordering is the splay difference, the gap the tips'
    distance less their radii and the margin, squared."""
    hand = make_hand("dlr_hit2")
    kin, c = HandKinematics(hand), hand.coupling_matrix()
    theta = hand.actuated_ranges.mean(axis=1)
    tips = list(kin.fingertip_positions(c @ theta))
    rows = neighbour_ordering(kin, c, theta, hand.actuator_fingers, theta, tips, 0.002)
    assert [pair for pair, _, _ in rows] == [(1, 2), (2, 3), (3, 4)]
    for (i, j), _, gap in rows:
        r = hand.fingers[i].tip_radius_m + hand.fingers[j].tip_radius_m + 0.002
        assert float(gap) == pytest.approx(float(np.sum((tips[i] - tips[j]) ** 2)) - r**2)
    for finger in (1, 2, 3, 4):
        col = int(np.nonzero(hand.actuator_fingers == finger)[0][0])
        assert abduction_sign(kin, c, theta, finger, col) in (-1.0, 1.0)
