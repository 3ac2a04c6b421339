"""The two-finger tasks on arrays (dexgym.envs.two_finger_task), checked by hand and as the envs' N = 1 case."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401
from dexgym.envs.two_finger_task import RegraspTask, RotateTask, TwoFingerTask, TwoFingerTaskSpec
from dexgym.sdh2.hand import DEG

WEIGHTS = {
    "orientation": 1.0, "index": 1.0, "success": 1.0, "grip": 0.5, "slip": 0.5, "drop": 10.0, "action_rate": 0.05,
}  # fmt: skip


def _spec(open_start: bool = False) -> TwoFingerTaskSpec:
    return TwoFingerTaskSpec(
        drop_distance_m=0.03, lost_contact_steps=3, grip_force_n=5.0, slip_speed_threshold=0.005,
        open_start=open_start, reward_weights=WEIGHTS,
    )  # fmt: skip


def test_drops_by_distance_and_by_lost_contact():
    """Row 0 moves 4 cm away (dropped at once); row 1 loses touch for 3 steps (dropped on the third)."""
    task = TwoFingerTask(_spec(), 2)
    for i in range(2):
        task.reset_row(i, np.zeros(2), 0.0, np.zeros(4))
    xy = np.array([[0.03, 0.02], [0.001, 0.0]])  # 3.6 cm, 1 mm
    dropped = np.zeros(2, dtype=bool)
    dropped = task.update_drops(xy, np.array([True, False]), dropped)
    assert dropped.tolist() == [True, False]
    assert task.displacement(xy) == pytest.approx([np.hypot(0.03, 0.02), 0.001])
    for _ in range(2):
        dropped = task.update_drops(xy, np.array([True, False]), dropped)
    assert dropped.tolist() == [True, True] and task.no_contact[1] == 3
    task.update_drops(xy, np.array([True, True]), dropped)
    assert task.no_contact[1] == 0  # a touch resets the count


def test_open_start_grasp_and_float_drift():
    """Open start: not grasped until both pads touch with mean >= F_d; before that only a 6 cm drift drops it."""
    task = TwoFingerTask(_spec(open_start=True), 2)
    for i in range(2):
        task.reset_row(i, np.zeros(2), 0.3, np.zeros(4))
    assert not task.grasped_ever.any()
    dropped = task.update_drops(np.array([[0.05, 0.0], [0.07, 0.0]]), np.array([False, False]), np.zeros(2, bool))
    assert dropped.tolist() == [False, True] and task.no_contact.tolist() == [0, 0]  # no count before the grasp
    made = task.grasps_made(np.array([True, True]), np.array([5.0, 4.9]))
    assert made.tolist() == [True, False] and task.grasped_ever.tolist() == [True, False]
    task.set_references(made, np.array([[0.05, 0.0], [0.0, 0.0]]), np.array([0.5, 0.0]))
    assert task.gamma(np.array([0.6, 0.4]))[0] == pytest.approx(0.1)  # gamma from the grasp's angle
    # row 0 is grasped already (made once), row 1's mean force is still below F_d
    assert task.grasps_made(np.array([True, True]), np.array([6.0, 4.0])).tolist() == [False, False]


def test_rotate_index_success_and_rewards_by_hand():
    """gamma_d 10 deg given at gamma 2 deg; at gamma 8 deg: I_oe = 2/8, not yet within 0.5 deg."""
    task = RotateTask(_spec(), 1, tolerance_rad=0.5 * DEG)
    task.reset_row(0, np.zeros(2), 0.0, np.zeros(4))
    task.set_gamma_d(0, 10 * DEG, 2 * DEG)
    gamma = np.array([8 * DEG])
    both, dropped = np.array([True]), np.array([False])
    assert task.orientation_index(gamma)[0] == pytest.approx(0.25)
    assert not task.success(gamma, both, dropped)[0]
    assert task.success(np.array([9.6 * DEG]), both, dropped)[0]
    assert not task.success(np.array([9.6 * DEG]), np.array([False]), dropped)[0]  # a pad off: no success
    action = np.array([[0.2, 0.0, 0.0, 0.0]])
    terms = task.reward_terms(action, gamma, both, np.array([4.0]), np.array([[0.01, 0.0]]), dropped)
    assert terms["orientation"][0] == pytest.approx(-0.25)
    assert terms["success"][0] == 0.0
    assert terms["grip"][0] == pytest.approx(-0.5 * 1.0 / 5.0)
    assert terms["slip"][0] == pytest.approx(-0.5 * 0.5)  # one pad of two slips
    assert terms["action_rate"][0] == pytest.approx(-0.05 * 0.04 / 4)
    assert task.prev_action[0].tolist() == action[0].tolist()
    info = task.info(gamma)
    assert info["orientation_error"][0] == pytest.approx(2 * DEG)
    # a set-point given at the orientation itself: I_oe is 0 there and 1 elsewhere (eq. 16 undefined)
    task.set_gamma_d(0, 8 * DEG, 8 * DEG)
    assert task.orientation_index(np.array([8 * DEG]))[0] == 0.0
    assert task.orientation_index(np.array([7 * DEG]))[0] == 1.0


def test_regrasp_combined_index_and_success_by_hand():
    """Weights (0.5, 0.5): I_cq = (I_hc + I_gq) / 2; success once 20 % below its start."""
    task = RegraspTask(_spec(), 1, improvement=0.2)
    task.reset_row(0, np.zeros(2), 0.0, np.zeros(4))
    task.weights[0] = (0.5, 0.5)
    task.set_start(np.array([0]), np.array([0.4]), np.array([0.2]))
    assert task.i_cq0[0] == pytest.approx(0.3)
    both, dropped = np.array([True]), np.array([False])
    i_cq = task.combined_index(np.array([0.3]), np.array([0.18]))
    assert i_cq[0] == pytest.approx(0.24) and task.success(i_cq, both, dropped)[0]  # exactly 20 % below
    assert not task.success(i_cq, both, np.array([True]))[0]
    terms = task.reward_terms(np.zeros((1, 4)), np.array([0.9]), both, np.array([5.0]), np.zeros((1, 2)), dropped)
    assert terms["index"][0] == pytest.approx(-2.0)  # capped at twice the start
    assert terms["grip"][0] == 0.0 and terms["slip"][0] == 0.0 and terms["action_rate"][0] == 0.0


@pytest.mark.parametrize("env_id", ["dexgym/TactileRotate-v0", "dexgym/TactileRegrasp-v0"])
def test_env_is_the_tasks_n1_case_and_state_restores(env_id):
    """The env's info comes from its task (N = 1); a captured row restored into a fresh task is the same state."""
    env = gym.make(env_id)
    obs, info = env.reset(seed=3)
    u = env.unwrapped
    obs, _, _, _, info = env.step(info["grasp_action"])
    assert info["object_displacement"] == pytest.approx(float(u.task.displacement(u._object_xy())[0]))
    state = u.task.capture(0)
    other = type(u.task)(u.task.spec, 2, *([u.orientation_tolerance_rad] if "Rotate" in env_id else [u.improvement]))
    other.restore(1, state)
    for name in u.task.state_names:
        np.testing.assert_array_equal(getattr(other, name)[1], getattr(u.task, name)[0])


def test_blind_grasp_start_on_its_own():
    """The start (dexgym.starts.two_finger) closes the open fingers onto a placed disc until the mean pad force
    reaches F_d: the open pose is clear of the object, the closed pose is not, and the settled grasp is valid."""
    from dexgym.sdh2.objects import generate_object

    env = gym.make("dexgym/TactileRotate-v0")
    u = env.unwrapped
    start, data = u.start_maker, u.data
    start.place(data, np.random.default_rng(0), generate_object(np.random.default_rng(1), "disc"))
    assert u.model.opt.gravity[2] == 0.0  # placed as on a support
    assert not start.touches(data, u.hand.open_pose) and start.touches(data, u.hand.close_pose)
    q_hold = start.grasp(data)
    assert q_hold is not None and u.model.opt.gravity[2] < 0
    _, reading = start.read(data)
    assert reading.in_contact.all() and reading.total_n.mean() > 0.5 * u.grip_force_n
    assert start.valid(data)
