"""Eq. 6 of seed 001: a case worked out by hand, the gravity term, and MuJoCo's own contact forces."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import dexgym  # noqa: F401 - registers the environments
from dexgym.hands import add_hand, make_hand
from dexgym.hands.tendon import DISTAL_LENGTH_M, PROXIMAL_LENGTH_M, PULLEY_RADII_M, THUMB_SCALE
from dexgym.kinematics import HandKinematics
from dexgym.scene import TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH
from dexgym.tendon import TendonStatics


def test_eq6_by_hand_thumb_at_right_angle():
    """Thumb at q = (0, 90 deg), force at the fingertip centre, palm frame = world, no gravity.

    Joint 1 at o, joint 2 at o + L1 x, fingertip at o + L1 x + L2 y (distal along +y). A planar force
    f balances the joint torques tau = J^T f when  tau_1 = L1 f_y - L2 f_x  and  tau_2 = -L2 f_x, so
    f_x = -tau_2 / L2,  f_y = (tau_1 - tau_2) / L1. The palmar normal points along -x, the in-plane
    tangent t = a x n = z x (-x) = -y: f_n = tau_2 / L2, f_t = -(tau_1 - tau_2) / L1.
    """
    hand = make_hand("tendon3")
    st = TendonStatics(hand)
    q = hand.open_pose.copy()
    q[:2] = [0.0, np.pi / 2]
    torque = 0.05
    gear = 2 * np.pi / 0.008
    tension = gear * torque / 3  # the differential's equal share (eq. 5)
    assert st.tensions(torque) == pytest.approx(np.full(3, tension))
    r1, r2 = THUMB_SCALE * np.array(PULLEY_RADII_M)
    thumb = hand.fingers[0]
    k1, k2 = (j.stiffness_nm for j in thumb.joints)
    q01, q02 = (j.springref_rad for j in thumb.joints)
    tau1 = r1 * tension - k1 * (0.0 - q01)  # eq. 3 minus the torsional springs tau_r
    tau2 = r2 * tension - k2 * (np.pi / 2 - q02)
    l1, l2 = PROXIMAL_LENGTH_M, DISTAL_LENGTH_M
    centre = HandKinematics(hand).fingertip_positions(q)
    normals = np.tile([-1.0, 0.0, 0.0], (3, 1))
    f = st.contact_forces(torque, q, contact_points=centre, normals=normals)
    assert f.normal[0] == pytest.approx(tau2 / l2, rel=1e-9)
    assert f.tangential[0] == pytest.approx(-(tau1 - tau2) / l1, rel=1e-9)
    np.testing.assert_allclose(f.world[0], [-tau2 / l2, (tau1 - tau2) / l1, 0.0], atol=1e-12)
    np.testing.assert_allclose(f.frames[0], [[-1, 0, 0], [0, -1, 0], [0, 0, 1]], atol=1e-12)
    # friction opposing the squeeze lowers the force by J^-T tau_f
    ff = st.contact_forces(torque, q, contact_points=centre, normals=normals, friction_sign=1.0)
    tf2 = thumb.joints[1].frictionloss_nm
    assert ff.normal[0] == pytest.approx((tau2 - tf2) / l2, rel=1e-9)
    np.testing.assert_allclose(
        st.friction_torques(-1.0), -np.array([j.frictionloss_nm for f_ in hand.fingers for j in f_.joints])
    )


def test_gravity_term_balances_a_free_finger():
    """Joint axes horizontal: a free finger settles where tendon = springs + weight, so eq. 6 reads ~0 there.

    Without g(theta) the same configuration would read a force of the fingers' weight.
    """
    hand = make_hand("tendon3")
    palm = np.eye(4)
    palm[:3, :3] = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # palm z (joint axes) horizontal
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.gravity = [0.0, 0.0, -9.81]
    add_hand(spec, hand, "torque", palm_pos_m=palm[:3, 3], palm_rot=palm[:3, :3])
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:] = hand.open_pose
    data.ctrl[0] = 0.01
    mujoco.mj_step(model, data, nstep=3000)
    st = TendonStatics(hand, palm, gravity=np.array([0.0, 0.0, -9.81]))
    g = st.gravity_torques(data.qpos)
    assert np.abs(g).max() > 1e-3  # the fingers' weight loads the joints
    with_g = st.contact_forces(0.01, data.qpos)
    without = TendonStatics(hand, palm).contact_forces(0.01, data.qpos)
    friction = np.array([j.frictionloss_nm for f in hand.fingers for j in f.joints])
    # residual: the joints' dry friction (the finger may rest anywhere within it)
    bound = np.abs(st.force_maps(data.qpos)[0][:, 0, :]) @ friction
    assert np.all(np.abs(with_g.normal) <= bound + 1e-6)
    assert np.max(np.abs(without.normal) - bound) > 0.01


@pytest.mark.parametrize(("obj", "yaw"), [("cylinder", 0.0), ("box", np.pi / 4)])
def test_eq6_matches_the_solver_in_a_static_grasp(obj, yaw):
    env = gym.make(
        "dexgym/Grasp-v0", hand="tendon3", control="torque", object=obj, object_pos_noise_m=(0, 0, 0),
        object_yaw_noise_rad=0.0, mass_noise=0.0, quality_info=False,
    )  # fmt: skip
    u = env.unwrapped
    env.reset(seed=0)
    u.data.qpos[u.scene.object_qpos[3:]] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    st = TendonStatics(u.hand, u.palm_pose, u.model.opt.gravity.copy())
    for k in range(28):  # ramp to 0.06 N m, hold; the support still carries the object
        obs, *_, info = env.step(u.torques_to_action(np.array([0.06 * min(1.0, (k + 1) / 15)])))
    slots = u.data.sensordata[u.scene.sensor_tip_contact].reshape(3, TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH)
    assert np.all(slots[:, 0, 0] >= 1)
    f = st.contact_forces(float(u.data.actuator_force[0]), obs["joint_pos"], slots[:, 0, 4:7], slots[:, 0, 7:10])
    np.testing.assert_allclose(f.normal, info["contact_normal_force"], rtol=0.01)
    # with the pads' centroids instead of the solver's contact points: within 5 %
    poses = HandKinematics(u.hand).fingertip_poses(obs["joint_pos"], u.palm_pose)
    local = np.einsum("nij,nj->ni", poses[:, :3, :3], obs["tactile_centroid"])
    fp = st.contact_forces(float(u.data.actuator_force[0]), obs["joint_pos"], poses[:, :3, 3] + local, local)
    np.testing.assert_allclose(fp.normal, obs["tactile_total"], rtol=0.05)


def test_torque_for_grip_inverts_eq6():
    hand = make_hand("tendon3")
    st = TendonStatics(hand)
    q = np.deg2rad([17.0, 27.0, 17.0, 27.0, 17.0, 27.0])
    torque = st.torque_for_grip(5.0, q)
    assert 0.5 * st.contact_forces(torque, q).normal.sum() == pytest.approx(5.0)
    slope, offset = st.normal_force_line(q)
    np.testing.assert_allclose(st.contact_forces(0.03, q).normal, slope * 0.03 + offset, rtol=1e-12)
    assert st.torque_for_grip(-1.0, hand.open_pose) == 0.0  # a tendon only pulls


def test_statics_refuses_bad_input():
    with pytest.raises(ValueError, match="no tendon actuator"):
        TendonStatics(make_hand("dlr_hit2"))
    st = TendonStatics(make_hand("tendon3"))
    with pytest.raises(ValueError, match=r"q must have shape \(6,\)"):
        st.contact_forces(0.01, np.zeros(5))
    with pytest.raises(ValueError, match="contact_points must have shape"):
        st.contact_forces(0.01, np.zeros(6), contact_points=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="actuator=3"):
        TendonStatics(make_hand("tendon3"), actuator=3)
