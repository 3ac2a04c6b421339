"""The arm as data: PA10-7C rows, the MuJoCo build, the numpy/CasADi kinematics against MuJoCo, the layout."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from dexgym.arms import ArmHandKinematics, build_arm_hand_spec, pa10
from dexgym.arms.library import PA10_LENGTHS_M
from dexgym.arms.workspace import DEFAULT_LAYOUT
from dexgym.hands import make_hand
from dexgym.planner.anthropomorphic import AnthropomorphicIK, human_elbow, orientation_distance
from dexgym.transforms import rot_x, rot_z


@pytest.fixture(scope="module")
def system():
    arm, hand = DEFAULT_LAYOUT.make_arm(), make_hand("dlr_hit2")
    model = build_arm_hand_spec(arm, hand).compile()
    return arm, hand, model, ArmHandKinematics(arm, hand)


def test_pa10_rows_by_hand():
    """q = 0 (upright base): the arm stretched straight up, the flange at the sum of the four lengths."""
    kin = ArmHandKinematics(pa10(), make_hand("dlr_hit2"))
    frames = kin.arm_frames(np.zeros(7))
    d1, d3, d5, d7 = PA10_LENGTHS_M
    np.testing.assert_allclose(frames[0][:3, 3], [0, 0, d1], atol=1e-12)  # S1/S2 at the shoulder
    np.testing.assert_allclose(frames[3][:3, 3], [0, 0, d1 + d3], atol=1e-12)  # the elbow
    np.testing.assert_allclose(frames[5][:3, 3], [0, 0, d1 + d3 + d5], atol=1e-12)  # the wrist centre
    np.testing.assert_allclose(frames[-1][:3, 3], [0, 0, sum(PA10_LENGTHS_M)], atol=1e-12)
    # S2 at +90 deg lays the arm horizontal: the flange 1.0 m out, at the shoulder's height
    q = np.zeros(7)
    q[1] = np.pi / 2
    tip = kin.arm_frames(q)[-1][:3, 3]
    assert np.linalg.norm(tip[:2]) == pytest.approx(d3 + d5 + d7)
    assert tip[2] == pytest.approx(d1)


def test_fk_and_jacobians_match_mujoco(system):
    arm, hand, model, kin = system
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    tips = [model.site(f"{f.name}_tip").id for f in hand.fingers]
    palm = model.body("palm").id
    for _ in range(15):
        qa = rng.uniform(*arm.joint_ranges.T)
        qh = rng.uniform(*hand.joint_ranges.T)
        data.qpos[:7], data.qpos[7:] = qa, qh
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        pose = kin.palm_pose(qa)
        np.testing.assert_allclose(pose[:3, 3], data.xpos[palm], atol=1e-8)
        np.testing.assert_allclose(pose[:3, :3].ravel(), data.xmat[palm], atol=1e-8)
        flange = model.site("arm_tip").id
        np.testing.assert_allclose(kin.arm_frames(qa)[-1][:3, 3], data.site_xpos[flange], atol=1e-8)
        np.testing.assert_allclose(kin.fingertip_poses(qa, qh)[:, :3, 3], data.site_xpos[tips], atol=1e-8)
        jacp, jacr = kin.fingertip_jacobians(qa, qh)
        for i, sid in enumerate(tips):
            jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
            mujoco.mj_jacSite(model, data, jp, jr, sid)
            np.testing.assert_allclose(jacp[i], jp, atol=1e-8)
            np.testing.assert_allclose(jacr[i], jr, atol=1e-8)
        point = data.xpos[palm] + data.xmat[palm].reshape(3, 3) @ np.array([-0.06, 0.0, 0.2])  # the grasp centre
        jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jac(model, data, jp, jr, point, palm)
        ap, ar = kin.palm_jacobian(qa, point)
        np.testing.assert_allclose(ap, jp[:, :7], atol=1e-8)
        np.testing.assert_allclose(ar, jr[:, :7], atol=1e-8)


def test_symbolic_palm_pose_matches_numpy(system):
    import casadi as ca

    arm, _, _, kin = system
    q = ca.SX.sym("q", 7)
    f = ca.Function("palm", [q], [kin.symbolic_palm_pose(q)])
    qa = np.random.default_rng(1).uniform(*arm.joint_ranges.T)
    np.testing.assert_allclose(np.asarray(f(qa)), kin.palm_pose(qa), atol=1e-12)


@pytest.mark.parametrize("control", ["position", "velocity", "torque"])
def test_builder_control_modes(control):
    arm, hand = DEFAULT_LAYOUT.make_arm(), make_hand("dlr_hit2")
    m = build_arm_hand_spec(arm, hand, control).compile()
    assert m.nu == 7 + hand.n_actuators and m.njnt == 7 + hand.n_joints
    assert [m.actuator(i).name for i in range(3)] == ["act_arm_s1", "act_arm_s2", "act_arm_s3"]
    lo, hi = m.actuator_ctrlrange[:7].T
    if control == "position":
        np.testing.assert_allclose(np.stack([lo, hi], 1), arm.joint_ranges)
    elif control == "velocity":
        assert m.na == m.nu  # one integrated reference per actuator
        np.testing.assert_allclose(hi, arm.velocity_limits)
        np.testing.assert_allclose(m.actuator_actrange[:7], arm.joint_ranges)
    else:
        np.testing.assert_allclose(hi, arm.torque_limits)


def test_gravity_compensation_holds_the_unloaded_arm():
    """In torque mode with zero torques the compensated arm (links and palm) stays; uncompensated it falls."""
    arm, hand = DEFAULT_LAYOUT.make_arm(), make_hand("dlr_hit2")

    def drift(a) -> float:
        m = build_arm_hand_spec(a, hand, "torque", gravity=True).compile()
        palm = m.body("palm").id
        fingers = [b for b in range(m.nbody) if m.body_parentid[b] >= palm and b != palm]
        m.body_mass[fingers] = 1e-6  # the fingers are the hand's load, not the arm's: leave them out here
        m.body_inertia[fingers] = 1e-9
        d = mujoco.MjData(m)
        d.qpos[:7] = arm.home_pose
        mujoco.mj_step(m, d, nstep=250)  # 0.5 s
        return float(np.max(np.abs(d.qpos[:7] - arm.home_pose)))

    assert drift(arm) < 1e-3
    assert drift(dataclasses.replace(arm, gravity_compensation=False)) > 0.1


def test_arm_model_refuses_bad_data():
    arm = pa10()
    with pytest.raises(ValueError, match="actuators must drive the joints in order"):
        dataclasses.replace(arm, actuators=arm.actuators[::-1])
    with pytest.raises(ValueError, match="outside the joint ranges"):
        dataclasses.replace(arm, home_pose_rad=(0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="velocity_limits_rad_s must hold 7"):
        dataclasses.replace(arm, velocity_limits_rad_s=(1.0,))
    with pytest.raises(ValueError, match="tendons or synergies"):
        build_arm_hand_spec(arm, make_hand("tendon3"))


def test_orientation_distance_by_hand():
    # eq. 9.2: half the rotation angle, antipodal quaternions identified
    assert orientation_distance(np.eye(3), rot_z(0.6)) == pytest.approx(0.3)
    assert orientation_distance(np.eye(3), rot_x(np.pi)) == pytest.approx(np.pi / 2)
    assert orientation_distance(rot_z(0.2), rot_z(0.2)) == pytest.approx(0.0, abs=1e-7)


def test_human_elbow_lies_on_the_feasible_circle():
    s, w = np.array([0.0, 0.0, 0.6]), np.array([0.5, -0.1, 0.2])
    low = human_elbow(s, w, 0.45, 0.48, 0.0)
    out = human_elbow(s, w, 0.45, 0.48, np.pi / 3)
    for e in (low, out):
        assert np.linalg.norm(e - s) == pytest.approx(0.45)
        assert np.linalg.norm(e - w) == pytest.approx(0.48)
    assert low[2] < out[2]  # swivel 0 is the lowest point
    assert out[1] < low[1]  # turned out towards -y


def test_layout_home_is_the_anthropomorphic_posture(system):
    """The home joints put the palm where the layout says, and are the mapping's solution there (eq. 9.6)."""
    arm, hand, _, kin = system
    layout = DEFAULT_LAYOUT
    home = layout.home_palm_pose(hand)
    pose = kin.palm_pose(arm.home_pose)
    np.testing.assert_allclose(pose[:3, 3], home[:3, 3], atol=2e-4)
    assert orientation_distance(pose[:3, :3], home[:3, :3]) < 1e-3
    ik = AnthropomorphicIK(kin)
    from dexgym.planner.demonstrations import DemoGenerator

    gen = DemoGenerator(layout, arm, hand)
    res = ik.solve(home, gen.human_elbow_for(home, layout.elbow_swivel_rad), arm.home_pose + 0.05)
    assert res.position_error_m < 1e-5 and res.elbow_distance_m < 1e-3
    np.testing.assert_allclose(res.q, arm.home_pose, atol=2e-3)
