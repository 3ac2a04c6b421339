"""ReachGrasp-v0's task on arrays (dexgym.envs.reach_grasp_task), checked by hand."""

from __future__ import annotations

import numpy as np
import pytest

from dexgym.envs.reach_grasp_task import ReachGraspTask, ReachGraspTaskSpec

WEIGHTS = {"reach": 1.0, "contact": 0.5, "lift": 2.0, "hold": 1.0, "success": 10.0, "drop": 10.0, "action_rate": 0.1}


def _task(n: int) -> ReachGraspTask:
    spec = ReachGraspTaskSpec(
        dt=0.05, lift_height_m=0.10, hold_steps=3, fell_m=0.03, fall_back_m=0.05, fall_back_after_m=0.03,
        pushed_m=0.20, n_actions=2, reward_weights=WEIGHTS,
    )  # fmt: skip
    task = ReachGraspTask(spec, n)
    for i in range(n):
        task.reset_row(i, np.array([0.5, 0.0, 0.02]), False, np.array([0.3, 0.4, 0.0]))
    return task


def test_lift_hold_success_and_the_three_drops_by_hand():
    task = _task(4)
    assert task.distance[0] == pytest.approx(0.5)
    dropped = np.zeros(4, dtype=bool)
    # row 0 lifted 11 cm for 3 steps: success; row 1 falls below the table level; row 2 lifted 4 cm then back
    # down by 6 cm (fell back); row 3 pushed 25 cm along the table
    paths = {
        0: [0.13, 0.13, 0.13],
        1: [0.02, -0.02, -0.02],
        2: [0.06, 0.0, 0.0],
    }
    for k in range(3):
        pos = np.tile([0.5, 0.0, 0.02], (4, 1))
        for row, z in paths.items():
            pos[row, 2] = z[k]
        pos[3, 0] = 0.5 + 0.25 * (k == 2)
        dropped = task.after_physics(pos, np.zeros((4, 3)), np.zeros(4, dtype=bool), dropped)
    np.testing.assert_array_equal(dropped, [False, True, True, True])
    np.testing.assert_array_equal(task.succeeded, [True, False, False, False])
    np.testing.assert_array_equal(task.terminated(dropped), [True, True, True, True])
    terms = task.reward_terms(np.zeros((4, 2)), np.array([[True, False]] * 4), dropped)
    assert terms["lift"][0] == pytest.approx(2.0) and terms["hold"][0] == 1.0 and terms["success"][0] == 10.0
    assert terms["drop"].tolist() == [0.0, -10.0, -10.0, -10.0]
    assert terms["contact"][0] == pytest.approx(0.25) and terms["reach"][0] == 0.0
    assert task.info(np.full(4, 0.15))["hold_time_s"][0] == pytest.approx(0.15)
