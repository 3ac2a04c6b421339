"""Kinematics from the HandModel rows against MuJoCo's own sites and Jacobians."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dexgym.hands import HANDS, build_hand_spec, make_hand
from dexgym.hands.model import DHRow
from dexgym.kinematics import HandKinematics, dh_transform
from dexgym.transforms import rot_x, rot_z


def test_dh_row_by_hand():
    # Rx(90 deg) Tx(a) Rz(q) Tz(d): worked out on paper.
    row = DHRow(alpha_rad=np.pi / 2, a_m=0.1, d_m=0.02, theta_rad=0.0)
    t = dh_transform(row, np.pi / 2)
    expected = np.eye(4)
    expected[:3, :3] = rot_x(np.pi / 2) @ rot_z(np.pi / 2)
    expected[:3, 3] = [0.1, -0.02, 0.0]  # Rx(90) maps d along z to -y
    np.testing.assert_allclose(t, expected, atol=1e-12)
    np.testing.assert_allclose(row.matrix(np.pi / 2), expected, atol=1e-12)


def _random_palm(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, q)
    pose = np.eye(4)
    pose[:3, :3] = mat.reshape(3, 3)
    pose[:3, 3] = rng.uniform(-0.3, 0.3, 3)
    return pose


@pytest.mark.parametrize("hand_name", sorted(HANDS))
def test_fk_and_jacobians_match_mujoco(hand_name):
    hand = make_hand(hand_name)
    kin = HandKinematics(hand)
    rng = np.random.default_rng(0)
    spec = build_hand_spec(hand)
    model = spec.compile()
    data = mujoco.MjData(model)
    ranges = hand.joint_ranges
    tip_ids = [model.site(f"{f.name}_tip").id for f in hand.fingers]
    for _ in range(20):
        q = rng.uniform(ranges[:, 0], ranges[:, 1])
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        poses = kin.fingertip_poses(q)
        np.testing.assert_allclose(poses[:, :3, 3], data.site_xpos[tip_ids], atol=1e-8)
        np.testing.assert_allclose(poses[:, :3, :3].reshape(-1, 9), data.site_xmat[tip_ids], atol=1e-8)
        jacp, jacr = kin.fingertip_jacobians(q)
        for i, sid in enumerate(tip_ids):
            jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
            mujoco.mj_jacSite(model, data, jp, jr, sid)
            np.testing.assert_allclose(jacp[i], jp, atol=1e-8)
            np.testing.assert_allclose(jacr[i], jr, atol=1e-8)


@pytest.mark.parametrize("hand_name", sorted(HANDS))
def test_palm_pose_and_contact_point_jacobian(hand_name):
    """A moved palm and a Jacobian at a point off the tip (a contact point), vs mj_jac."""
    hand = make_hand(hand_name)
    kin = HandKinematics(hand)
    rng = np.random.default_rng(1)
    palm = _random_palm(rng)
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    from dexgym.hands.builder import add_hand

    add_hand(spec, hand, palm_pos_m=palm[:3, 3], palm_rot=palm[:3, :3])
    model = spec.compile()
    data = mujoco.MjData(model)
    q = rng.uniform(hand.joint_ranges[:, 0], hand.joint_ranges[:, 1])
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    tips = kin.fingertip_positions(q, palm)
    points = tips + rng.normal(scale=0.01, size=tips.shape)
    jacp, _ = kin.fingertip_jacobians(q, palm, points)
    for i, f in enumerate(hand.fingers):
        body = int(model.site(f"{f.name}_tip").bodyid[0])
        jp = np.zeros((3, model.nv))
        mujoco.mj_jac(model, data, jp, None, points[i], body)
        np.testing.assert_allclose(jacp[i], jp, atol=1e-8)


@pytest.mark.parametrize("hand_name", sorted(HANDS))
def test_symbolic_kinematics_equal_numeric(hand_name):
    casadi = pytest.importorskip("casadi")
    hand = make_hand(hand_name)
    kin = HandKinematics(hand)
    q_sym = casadi.SX.sym("q", hand.n_joints)
    tips = casadi.Function("tips", [q_sym], [casadi.horzcat(*kin.symbolic_fingertip_positions(q_sym))])
    rng = np.random.default_rng(2)
    q = rng.uniform(hand.joint_ranges[:, 0], hand.joint_ranges[:, 1])
    np.testing.assert_allclose(np.array(tips(q)).T, kin.fingertip_positions(q), atol=1e-12)


def test_coupling_and_actuated_ranges():
    hand = make_hand("dlr_hit2")
    c = hand.coupling_matrix()
    assert c.shape == (20, 15)
    names = hand.joint_names
    k = [a.joint for a in hand.actuators].index("index_flex2")
    assert c[names.index("index_flex2"), k] == 1.0
    assert c[names.index("index_distal"), k] == 1.0
    np.testing.assert_allclose(np.rad2deg(hand.actuated_ranges[k]), [5.0, 65.0])
    assert c.sum() == 20


def test_numpy_cross_is_np_cross_bit_for_bit() -> None:
    """The backend's written-out 3-vector cross product (a speed-up) gives np.cross's bits; other shapes fall back."""
    from dexgym.kinematics import NUMPY, fixed_row_matrix

    rng = np.random.default_rng(7)
    for _ in range(2000):
        a, b = rng.normal(size=3) * 10.0 ** rng.uniform(-6, 3), rng.normal(size=3) * 10.0 ** rng.uniform(-6, 3)
        assert np.array_equal(NUMPY.cross(a, b), np.cross(a, b))
    rows = rng.normal(size=(4, 3))
    assert np.array_equal(NUMPY.cross(rows, rows[::-1]), np.cross(rows, rows[::-1]))
    row = DHRow(alpha_rad=0.3, a_m=0.02, theta_rad=-0.4, d_m=0.01)
    cached = fixed_row_matrix(row)
    assert np.array_equal(cached, row.matrix()) and not cached.flags.writeable
