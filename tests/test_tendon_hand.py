"""The ``tendon3`` hand as data and as a MuJoCo model: tendons (eq. 4), the differential and the screw (eqs. 3, 5)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dexgym.hands import HANDS, build_hand_spec, make_hand
from dexgym.hands.model import ActuatorSpec, BoxGeom, DHRow, FingerSpec, HandModel, JointSpec, TendonSpec
from dexgym.hands.tendon import PULLEY_RADII_M, SCREW_LEAD_M, THUMB_SCALE, TORQUE_LIMIT_NM


def test_registered_and_described_as_data():
    assert "tendon3" in HANDS
    hand = make_hand("tendon3")
    assert hand.n_joints == 6 and hand.n_actuators == 1 and len(hand.tendons) == 3
    assert hand.finger_names == ["thumb", "index", "middle"]
    act = hand.actuators[0]
    assert act.joint == "" and act.tendons == ("thumb_tendon", "index_tendon", "middle_tendon") and act.pull_only
    assert act.gear == pytest.approx(2 * np.pi / SCREW_LEAD_M)
    # eq. 4: one H_c row per finger, the pulley radii; the thumb's twice the fingers'
    h = hand.tendon_matrix()
    r1, r2 = PULLEY_RADII_M
    np.testing.assert_allclose(h[0, :2], [THUMB_SCALE * r1, THUMB_SCALE * r2])
    np.testing.assert_allclose(h[1, 2:4], [r1, r2])
    np.testing.assert_allclose(h[2, 4:], [r1, r2])
    assert np.count_nonzero(h) == 6
    # the differential: the nut travels the mean branch displacement
    np.testing.assert_allclose(hand.drive_matrix()[0], h.sum(axis=0) / 3)
    # no joint is positioned rigidly by the actuator; every joint has a torsional spring
    assert not hand.coupling_matrix().any()
    assert all(j.stiffness_nm > 0 and j.frictionloss_nm > 0 for f in hand.fingers for j in f.joints)
    assert hand.actuator_fingers.tolist() == [-1]
    np.testing.assert_array_equal(hand.tendon_actuators, [0])


def test_open_pose_is_the_springs_rest_and_close_pose_the_free_closing_line():
    hand = make_hand("tendon3")
    q_ref = np.array([j.springref_rad for f in hand.fingers for j in f.joints])
    np.testing.assert_allclose(hand.open_pose, q_ref)
    # a free finger under tension F closes along q = q_ref + (r / K) F: the close pose lies on that line
    k = np.array([j.stiffness_nm for f in hand.fingers for j in f.joints])
    rate = hand.tendon_matrix().sum(axis=0) / k
    delta = hand.close_pose - hand.open_pose
    for s in hand.finger_joint_slices():
        d, r = delta[s], rate[s]
        assert d[0] * r[1] - d[1] * r[0] == pytest.approx(0.0, abs=1e-12)
        assert np.all(delta[s] > 0)
    hi = hand.joint_ranges[:, 1]
    for s in hand.finger_joint_slices():  # it ends where a joint meets its upper stop
        assert np.isclose(hand.close_pose[s], hi[s]).any()


def test_compiled_tendons_and_screw_realise_eqs_3_to_5():
    hand = make_hand("tendon3")
    for control in ("torque", "position"):
        model = build_hand_spec(hand, control).compile()
        assert model.nq == hand.n_joints  # tendons and the actuator add no degree of freedom
        assert model.ntendon == 4
        assert model.actuator_trntype[0] == mujoco.mjtTrn.mjTRN_TENDON
        assert model.actuator_gear[0, 0] == pytest.approx(2 * np.pi / SCREW_LEAD_M)
        if control == "torque":
            np.testing.assert_allclose(model.actuator_ctrlrange[0], [0.0, TORQUE_LIMIT_NM])
        else:  # the servo only pulls
            np.testing.assert_allclose(model.actuator_forcerange[0], [0.0, TORQUE_LIMIT_NM])
    model = build_hand_spec(hand, "torque").compile()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    q = rng.uniform(hand.joint_ranges[:, 0], hand.joint_ranges[:, 1])
    data.qpos[:] = q
    data.ctrl[0] = 0.1
    mujoco.mj_forward(model, data)
    h = hand.tendon_matrix()
    np.testing.assert_allclose(data.ten_length[:3], h @ q, atol=1e-12)  # eq. 4: l = H_c theta
    np.testing.assert_allclose(data.ten_length[3], hand.drive_matrix()[0] @ q, atol=1e-12)
    # eqs. 3 and 5: T = sigma F_t with equal tensions F_t = gear T / 3, tau = H_c^T F_t
    tension = hand.actuators[0].gear * 0.1 / 3
    np.testing.assert_allclose(data.qfrc_actuator, h.T @ np.full(3, tension), rtol=1e-12)
    assert data.actuator_force[0] == pytest.approx(0.1)


def test_free_finger_closes_along_its_spring_line():
    """No object, no gravity: a held torque T closes each finger to q_ref + (r / K) gear T / 3."""
    hand = make_hand("tendon3")
    model = build_hand_spec(hand, "torque").compile()
    data = mujoco.MjData(model)
    data.qpos[:] = hand.open_pose
    torque = 0.012
    data.ctrl[0] = torque
    mujoco.mj_step(model, data, nstep=1500)
    k = np.array([j.stiffness_nm for f in hand.fingers for j in f.joints])
    tension = hand.actuators[0].gear * torque / 3
    expected = hand.open_pose + hand.tendon_matrix().T @ np.full(3, tension) / k
    assert np.all(expected < hand.joint_ranges[:, 1])  # the test stays off the stops
    # dry joint friction leaves the finger within +-frictionloss / K of the line
    tol = np.array([j.frictionloss_nm / j.stiffness_nm for f in hand.fingers for j in f.joints]) + 1e-4
    assert np.all(np.abs(data.qpos - expected) <= tol)
    assert np.abs(data.qvel).max() < 1e-3


def test_position_mode_servo_is_the_series_extension_spring():
    """kp * gear^2 is the nut's spring: at steady state T = kp (ctrl - gear * x)."""
    hand = make_hand("tendon3")
    model = build_hand_spec(hand, "position").compile()
    data = mujoco.MjData(model)
    data.qpos[:] = hand.open_pose
    act = hand.actuators[0]
    lo, hi = hand.actuated_ranges[0]
    assert lo == pytest.approx(act.gear * hand.drive_matrix()[0] @ hand.open_pose)  # taut at the open pose
    data.ctrl[0] = lo + 2.0
    mujoco.mj_step(model, data, nstep=2000)
    x = hand.drive_matrix()[0] @ data.qpos
    assert data.actuator_force[0] == pytest.approx(
        act.kp_nm_per_rad * (data.ctrl[0] - act.gear * x), rel=1e-3, abs=1e-6
    )
    assert act.kp_nm_per_rad * act.gear**2 == pytest.approx(4000.0)  # 4 N/mm at the nut
    data.ctrl[0] = lo - 5.0  # below the taut length: slack, never a push
    mujoco.mj_step(model, data, nstep=10)
    assert data.actuator_force[0] >= 0.0


def test_existing_hands_are_unchanged_by_the_tendon_fields():
    for name in ("dlr_hit2", "four_finger"):
        hand = make_hand(name)
        assert hand.tendons == () and hand.tendon_actuators.size == 0
        assert not hand.drive_matrix().any()
        model = build_hand_spec(hand).compile()
        assert model.ntendon == 0
        np.testing.assert_array_equal(model.actuator_gear[:, 0], 1.0)
        np.testing.assert_allclose(model.actuator_forcerange[:, 0], -hand.torque_limits)
    hand = make_hand("dlr_hit2")
    assert hand.coupling_matrix().sum() == 20
    assert np.rad2deg(hand.open_pose[1]) == pytest.approx(5.0)  # thumb flex1 at its open stop


def _finger() -> FingerSpec:
    joints = (JointSpec("a", DHRow(), (-1.0, 1.0)), JointSpec("b", DHRow(a_m=0.05), (-1.0, 1.0)))
    return FingerSpec("f", ((1.0, 0, 0, 0), (0, 1.0, 0, 0), (0, 0, 1.0, 0), (0, 0, 0, 1.0)), joints, (DHRow(a_m=0.03),))


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: TendonSpec("t", (("f_a", 0.0),)), "pulley radius"),
        (lambda: TendonSpec("t", ()), "at least one"),
        (lambda: TendonSpec("t", (("f_a", 0.01),), frictionloss_n=-1.0), "frictionloss_n"),
        (lambda: ActuatorSpec("f_a", 1.0, tendons=("t",)), "either joint"),
        (lambda: ActuatorSpec("", 1.0), "either joint"),
        (lambda: ActuatorSpec("", 1.0, tendons=("t",), gear=0.0), "gear"),
        (
            lambda: HandModel("h", (_finger(),), (ActuatorSpec("", 1.0, tendons=("t",)),), (BoxGeom((0.1, 0.1, 0.1)),)),
            "unknown tendon",
        ),
        (
            lambda: HandModel(
                "h",
                (_finger(),),
                (ActuatorSpec("", 1.0, tendons=("t",)),),
                (BoxGeom((0.1, 0.1, 0.1)),),
                tendons=(TendonSpec("t", (("f_zz", 0.01),)),),
            ),
            "unknown joint 'f_zz'",
        ),
        (
            lambda: HandModel(
                "h",
                (_finger(),),
                (ActuatorSpec("", 1.0, tendons=("t",)),),
                (BoxGeom((0.1, 0.1, 0.1)),),
                tendons=(TendonSpec("t", (("f_a", 0.01),)), TendonSpec("t", (("f_b", 0.01),))),
            ),
            "duplicate tendon",
        ),
    ],
)
def test_bad_tendon_descriptions_are_refused(build, match):
    with pytest.raises(ValueError, match=match):
        build()


def test_design_overrides_are_checked():
    with pytest.raises(ValueError, match="unknown design parameter"):
        make_hand("tendon3", lever=1.0)
    hand = make_hand("tendon3", pulleys=(0.01, 0.005))
    assert hand.tendon_matrix()[1, 2] == pytest.approx(0.01)
