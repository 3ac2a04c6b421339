"""Grasp-v0's task on arrays (dexgym.envs.grasp_task), checked by hand and as the single env's N = 1 case."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401
from dexgym.envs.grasp_task import GraspTask, GraspTaskSpec
from dexgym.objects import OBJECTS


def _spec(**kw) -> GraspTaskSpec:
    base = dict(
        dt=0.04, release_s=1.2, support_drop_s=0.2, support_drop_m=0.05, hold_window_s=0.12,
        hold_tolerance_m=0.01, drop_distance_m=0.05, obj=OBJECTS["sphere"], tip_radii_m=(0.01, 0.01),
        n_actions=2, reward_weights={"reach": 1.0, "contact": 0.5, "hold": 2.0, "drop": 10.0, "action_rate": 0.05},
    )  # fmt: skip
    return GraspTaskSpec(**(base | kw))


def test_support_schedule_by_hand():
    """The support stays while a step ends before release_s, then drops 5 cm linearly over 0.2 s."""
    task = GraspTask(_spec(), 3)
    for i in range(3):
        task.reset_row(i, np.zeros(3), 0.3)
    t = np.array([1.0, 1.2, 1.32])  # stays through the step; first drop step; 3 steps in
    moves, z = task.support_heights(t, np.ones((3, 3)))
    np.testing.assert_array_equal(moves, [False, True, True])
    np.testing.assert_allclose(z[moves], [0.3 - 0.05 * 0.04 / 0.2, 0.3 - 0.05 * 0.16 / 0.2])
    np.testing.assert_array_equal(task.release_pos[0], [1.0, 1.0, 1.0])  # kept while the support stays
    np.testing.assert_array_equal(task.release_pos[1], [0.0, 0.0, 0.0])


def test_window_motion_success_and_drop_by_hand():
    """Window of 0.12 s / 0.04 s + 1 = 4 positions: motion is the largest distance from the oldest one."""
    spec = _spec()
    task = GraspTask(spec, 2)
    task.reset_row(0, np.zeros(3), 0.0)
    task.reset_row(1, np.zeros(3), 0.0)
    late = spec.hold_start_s + spec.hold_window_s
    path = [(0.0, 0.0, 0.001), (0.0, 0.004, 0.0), (0.003, 0.0, 0.0), (0.0, 0.0, 0.002)]
    dropped = np.zeros(2, dtype=bool)
    for k, p in enumerate(path):
        pos = np.array([p, (0.0, 0.0, 0.06 * (k == 3))])
        dropped = task.after_physics(np.full(2, late), pos, np.linalg.norm(pos, axis=1), dropped)
    # the ring holds the last 4 of the 5 positions (the start fell out): the oldest is (0, 0, 0.001)
    expected = max(np.linalg.norm(np.subtract(p, path[0])) for p in path)
    assert task.window_motion[0] == pytest.approx(expected)
    np.testing.assert_array_equal(dropped, [False, True])
    np.testing.assert_array_equal(task.success(np.full(2, late), dropped), [expected < 0.01, False])
    np.testing.assert_array_equal(task.success(np.full(2, late - 0.1), dropped), [False, False])


def test_reward_terms_by_hand():
    spec = _spec()
    task = GraspTask(spec, 1)
    task.reset_row(0, np.zeros(3), 0.0)
    r = OBJECTS["sphere"].size_m[0]
    tips = np.array([[[r + 0.01 + 0.02, 0.0, 0.0], [0.0, 0.0, r + 0.005]]])  # gaps 2 cm and 0 (touching)
    terms = task.reward_terms(
        np.array([1.3]), np.array([[0.5, -0.5]]), tips, np.array([[False, True]]), np.array([[0.0, 0.0, 0.004]]),
        np.array([False]),
    )  # fmt: skip
    assert terms["reach"][0] == pytest.approx(-100.0 * 0.02 / 2)
    assert terms["contact"][0] == pytest.approx(0.5 * 1 / 2)
    assert terms["hold"][0] == pytest.approx(2.0 * (1 - 0.4))
    assert terms["drop"][0] == 0.0
    assert terms["action_rate"][0] == pytest.approx(-0.05 * 0.25)
    np.testing.assert_array_equal(task.prev_action[0], [0.5, -0.5])


def test_capture_restore_round_trip_and_the_env_is_its_n1_case():
    env = gym.make("dexgym/Grasp-v0", quality_info=False)
    env.reset(seed=3)
    for _ in range(40):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    state = env.unwrapped.task.capture(0)
    other = GraspTask(env.unwrapped.task_spec(), 4)
    other.restore(2, state)
    for name, value in other.capture(2).items():
        np.testing.assert_array_equal(value, state[name], err_msg=name)
    assert env.unwrapped.task.n == 1 and int(state["window_written"]) > 1


def test_row_values_gives_a_single_envs_python_scalars_and_rows():
    from dexgym.envs.array_task import row_values

    out = row_values(
        {"b": np.array([True, False]), "k": np.array([3, 4]), "x": np.array([0.5, 1.5]), "v": np.ones((2, 3))}, 1
    )
    assert out == {"b": False, "k": 4, "x": 1.5, "v": out["v"]}
    assert type(out["b"]) is bool and type(out["k"]) is int and type(out["x"]) is float
    np.testing.assert_array_equal(out["v"], [1.0, 1.0, 1.0])
