"""The uncertainty torque margin (eq. 9.24), the identified flexible-joint model (9.26-9.27), the tactile inner loop."""

from __future__ import annotations

import numpy as np
import pytest

from dexgym.experts.force_tracking import FlexibleJointModel, NormalForceTracker, identify_flexible_joints
from dexgym.grasp import contact_frames, grasp_matrix
from dexgym.grasp.uncertainty import Uncertainty, contact_joint_map, torque_margin
from dexgym.hands.library import make_hand


def _two_contact_grasp():
    """Two antipodal contacts 3 cm from the centre along x; contact i's forces drive actuators 3i..3i+2 one to one."""
    points = np.array([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]])
    frames = contact_frames(-points)
    G = grasp_matrix(points, frames, np.zeros(3))
    J = np.eye(6)  # tau = J^T f = f: each actuator carries one contact-frame component
    cmap = np.array([[1, 1, 1, 0, 0, 0], [0, 0, 0, 1, 1, 1]], dtype=float)
    return G, J, cmap


def test_contact_part_is_the_displacement_times_the_contact_force():
    G, J, cmap = _two_contact_grasp()
    f = np.array([3.0, 0.0, 4.0, 1.0, 0.0, 0.0])  # |f_1| = 5 N, |f_2| = 1 N
    d = torque_margin(G, J, f, cmap, np.zeros(3), np.full(6, 100.0), Uncertainty(contact_m=0.01, com_m=0.0))
    assert d == pytest.approx([0.05, 0.05, 0.05, 0.01, 0.01, 0.01])


def test_com_part_bounds_the_torques_of_a_displaced_centre_of_mass():
    G, J, cmap = _two_contact_grasp()
    weight = np.array([0.0, 0.0, -1.5])
    unc = Uncertainty(contact_m=0.0, com_m=0.03, max_fraction=0.99)
    d = torque_margin(G, J, np.zeros(6), cmap, weight, np.full(6, 100.0), unc)
    assert d[2] > 0 and d[5] > 0  # the moment of a horizontal shift is horizontal: balanced by f_t2 here
    gp = np.linalg.pinv(G)
    worst = np.zeros(6)
    for a in np.linspace(0, 2 * np.pi, 721):  # every displacement of 3 cm perpendicular to gravity
        dc = 0.03 * np.array([np.cos(a), np.sin(a), 0.0])
        dw = np.r_[np.zeros(3), np.cross(dc, weight)]
        worst = np.maximum(worst, np.abs(J.T @ (-gp @ dw)))
    assert np.all(worst <= d + 1e-12)
    assert worst == pytest.approx(d, rel=1e-3, abs=1e-12)  # and the bound is reached


def test_margin_is_zero_without_uncertainty_and_capped():
    G, J, cmap = _two_contact_grasp()
    f = np.ones(6)
    zero = torque_margin(G, J, f, cmap, np.array([0, 0, -1.0]), np.ones(6), Uncertainty(0.0, 0.0))
    assert np.all(zero == 0)
    capped = torque_margin(G, J, 1e3 * f, cmap, np.array([0, 0, -1.0]), np.ones(6), Uncertainty(0.01, 0.03, 0.5))
    assert capped == pytest.approx(np.full(6, 0.5))
    with pytest.raises(ValueError, match="contact_m"):
        Uncertainty(contact_m=-0.01)


def test_contact_joint_map_counts_the_joints_each_actuator_drives():
    hand = make_hand("dlr_hit2")
    m = contact_joint_map(hand.coupling_matrix(), hand.actuator_fingers, np.array([0, 2]))
    assert m.shape == (2, 15)
    assert m[0, :3].tolist() == [1.0, 1.0, 2.0]  # the thumb's flex2 drives the coupled distal joint too
    assert m[0, 3:].sum() == 0 and m[1, 6:9].tolist() == [1.0, 1.0, 2.0]


@pytest.mark.parametrize("name", ["dlr_hit2", "four_finger"])
def test_identified_stiffness_is_the_servo_gain(name):
    hand = make_hand(name)
    model = identify_flexible_joints(hand)
    kp = np.array([a.kp_nm_per_rad for a in hand.actuators])
    # the coupled distal joint's equality constraint adds a little compliance (dlr_hit2's flex2: 0.3 %)
    assert model.stiffness_nm_per_rad == pytest.approx(kp, rel=0.01)
    assert np.all(np.abs(model.offset_nm) < 1e-3)  # no dry friction in these joints
    assert np.all(model.residual_nm < 1e-3)


def test_setpoint_is_eq_9_27():
    m = FlexibleJointModel(np.array([2.0, 4.0]), np.array([0.1, 0.0]), np.zeros(2))
    assert m.setpoint(np.array([0.5, 0.2]), np.array([0.5, 0.8])) == pytest.approx([0.7, 0.4])


def test_tracker_integrates_clips_and_freezes():
    tr = NormalForceTracker(3, gain=0.5, limit_n=1.0)
    assert tr.update(np.array([0, 2]), np.array([2.0, 1.0]), np.array([1.0, 1.0])) == pytest.approx([0.5, 0.0])
    assert tr.update(np.array([0]), np.array([2.0]), np.array([1.5])) == pytest.approx([0.75])
    for _ in range(10):
        tr.update(np.array([0]), np.array([5.0]), np.array([0.0]))
    assert tr.integral_n[0] == 1.0  # anti-windup
    assert tr.integral_n[1] == 0.0  # a finger without contact keeps its integral
    tr.start(np.array([1]), np.array([-0.4]))
    assert tr.integral_n[1] == -0.4
    with pytest.raises(ValueError, match="gain"):
        NormalForceTracker(2, gain=0.0)
