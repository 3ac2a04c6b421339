"""The in-hand tasks' logic on arrays (dexgym.envs.in_hand_task), checked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dexgym.envs.in_hand_task import InHandTask, InHandTaskSpec, quats_to_mats
from dexgym.transforms import quat_to_mat, rot_z

WEIGHTS = {"position": 1.0, "rotation": 1.0, "success": 5.0, "slip": 0.5, "drop": 10.0, "action_rate": 0.05}


def _task(n: int) -> InHandTask:
    spec = InHandTaskSpec(
        dt=0.04, position_tolerance_m=0.002, rotation_tolerance_rad=math.radians(2.0), slip_limit_m=0.01,
        drop_distance_m=0.03, lost_contact_steps=2, contact_threshold_n=0.05, n_actions=2, reward_weights=WEIGHTS,
        palm_rot=tuple(map(tuple, rot_z(math.pi / 2).tolist())), palm_pos=(0.0, 0.0, 0.3),
    )  # fmt: skip
    return InHandTask(spec, n)


def test_quaternions_to_matrices():
    q = np.random.default_rng(1).normal(size=(4, 4))
    np.testing.assert_allclose(quats_to_mats(q), [quat_to_mat(x) for x in q], atol=1e-15)


def test_errors_success_and_drops_by_hand():
    """Palm turned 90 deg about z at height 0.3: a world offset (0, 0.001, 0.3) is (0.001, 0, 0) in the palm."""
    task = _task(3)
    rot_palm_target = np.eye(3)
    for i in range(3):
        task.start_row(i, np.zeros(6), np.zeros(3), rot_palm_target, np.zeros(2))
    # the palm frame's identity orientation is world rot_z(90 deg): quaternion (cos 45, 0, 0, sin 45)
    q_palm = np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
    tilt = 3.0  # row 1 turned 3 deg further about z: beyond the 2 deg tolerance
    q_row1 = np.array([math.cos(math.radians(90 + tilt) / 2), 0.0, 0.0, math.sin(math.radians(90 + tilt) / 2)])
    pos = np.array([[0.0, 0.001, 0.3], [0.0, 0.0, 0.3], [0.0, 0.05, 0.3]])  # row 2: 5 cm off (dropped)
    quat = np.stack([q_palm, q_row1, q_palm])
    fn = np.array([[1.0, 1.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0], [1.0, 0.0, 0.0, 0.0]])
    slip = np.array([[0.002, 0.004, 0.0, 0.9], [0.0] * 4, [0.0] * 4])  # 0.9 m/s on a finger not touching
    dropped = task.after_physics(pos, quat, fn, slip, np.zeros(3, dtype=bool))
    np.testing.assert_allclose(task.pos_err, [0.001, 0.0, 0.05], atol=1e-12)
    np.testing.assert_allclose(task.rot_err, [0.0, math.radians(tilt), 0.0], atol=1e-7)
    np.testing.assert_array_equal(task.n_tips, [3, 4, 1])
    np.testing.assert_allclose(task.max_slip_speed, [0.004, 0.0, 0.0])
    assert task.slip_distance[0] == pytest.approx(0.004 * 0.04)
    np.testing.assert_array_equal(dropped, [False, False, True])
    np.testing.assert_array_equal(task.success(dropped), [True, False, False])
    terms = task.reward_terms(np.array([[1.0, 0.0]] * 3), dropped)
    assert terms["position"][0] == pytest.approx(-0.1) and terms["success"].tolist() == [5.0, 0.0, 0.0]
    assert terms["rotation"][1] == pytest.approx(-0.3, rel=1e-6) and terms["drop"].tolist() == [0.0, 0.0, -10.0]
    # fewer than two contacts for lost_contact_steps = 2 steps: dropped
    task.after_physics(pos[:1].repeat(3, 0), quat, np.array([[1.0, 0, 0, 0]] * 3), slip * 0, np.zeros(3, bool))
    again = task.after_physics(pos[:1].repeat(3, 0), quat, np.array([[1.0, 0, 0, 0]] * 3), slip * 0, np.zeros(3, bool))
    assert again.all()


def test_goal_and_capture_restore():
    task = _task(2)
    task.start_row(1, np.arange(6.0), np.array([0.01, 0.0, 0.0]), rot_z(0.1), np.zeros(2))
    goal = task.goal()
    np.testing.assert_allclose(goal[1, :9], [0, 1, 2, 3, 4, 5, 0.01, 0, 0])
    np.testing.assert_allclose(goal[1, 9:], [math.cos(0.05), 0, 0, math.sin(0.05)], atol=1e-12)
    other = _task(3)
    other.restore(2, task.capture(1))
    np.testing.assert_array_equal(other.goal()[2], goal[1])
