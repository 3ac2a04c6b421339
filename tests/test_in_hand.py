"""In-hand manipulation tasks (Translate-v0, Rotate-v0, TranslateRotate-v0) and the sensitivity_planner expert."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import run_episode

import dexgym  # noqa: F401 - registers the environments
from dexgym.envs.in_hand import (
    COMBINED_FAMILIES,
    ROTATION_FAMILIES,
    SLIM_CYLINDER,
    TRANSLATION_FAMILIES,
    family_axes,
)
from dexgym.experts import make_expert
from dexgym.planner.pose import rotation
from dexgym.transforms import quat_to_mat

IDS = ("dexgym/Translate-v0", "dexgym/Rotate-v0", "dexgym/TranslateRotate-v0")


def _make(env_id: str = "dexgym/Translate-v0", **kwargs):
    return gym.make(env_id, disable_env_checker=True, **kwargs)


def test_family_axes():
    assert family_axes("x") == ([0], [])
    assert family_axes("rxrz") == ([], [0, 2])
    assert family_axes("yz+ry") == ([1, 2], [1])
    assert len(TRANSLATION_FAMILIES) == len(ROTATION_FAMILIES) == 6 and len(COMBINED_FAMILIES) == 18


@pytest.mark.parametrize("env_id", IDS)
def test_reset_is_a_settled_grasp_with_a_consistent_goal(env_id):
    env = _make(env_id)
    u = env.unwrapped
    placement = u.hand.in_hand_start("cylinder")
    centre = np.asarray(u.hand.grasp_centre_m) + np.asarray(placement.object_offset_m)
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        # the seed-002 cylinder at the hand's in-hand placement, moved back along the command by at most the
        # command, within the reset noise
        cmd = info["command"]
        reach = np.linalg.norm(cmd[:3]) + 0.05 * np.linalg.norm(cmd[3:])
        assert np.linalg.norm(obs["object_pos"] - centre) < 0.006 + reach
        assert info["thumb_contact"] and info["n_tip_contacts"] >= 3
        assert info["settle_attempts"] >= 1 and info["settle_action"].shape == env.action_space.shape
        goal, cmd = obs["goal"], info["command"]
        np.testing.assert_array_equal(goal[:6], cmd)
        np.testing.assert_allclose(goal[6:9], obs["object_pos"] + cmd[:3], atol=1e-12)
        target = rotation(cmd[3:]) @ quat_to_mat(obs["object_quat"])
        np.testing.assert_allclose(quat_to_mat(goal[9:13]), target, atol=1e-9)
        trans, rot = family_axes(info["family"])
        assert info["family"] in u.families
        assert set(np.nonzero(cmd[:3])[0]) == set(trans) and set(np.nonzero(cmd[3:])[0]) == set(rot)
        lo, hi = u.translation_range_m
        assert np.all((np.abs(cmd[trans]) >= lo) & (np.abs(cmd[trans]) <= hi))
        assert info["position_error_m"] == pytest.approx(np.linalg.norm(cmd[:3]), abs=1e-9)


def test_holding_still_succeeds_only_for_a_zero_command():
    env = _make()
    obs, info = env.reset(seed=0, options={"command": np.zeros(6)})
    action = info["settle_action"]
    for _ in range(20):
        obs, reward, term, trunc, info = env.step(action)
    assert not term and info["is_success"]
    assert info["reward_success"] > 0
    obs, info = env.reset(seed=0, options={"command": [0.0, 0.0, -0.01, 0.0, 0.0, 0.0]})
    for _ in range(5):
        obs, reward, term, trunc, info = env.step(action)
    assert not info["is_success"] and info["position_error_m"] > 0.008
    assert info["family"] == "custom"


def test_bad_arguments():
    with pytest.raises(ValueError, match="task='spin'.*rotate"):
        _make(task="spin")
    with pytest.raises(ValueError, match="families: 'w'"):
        _make(families=("x", "w"))
    with pytest.raises(ValueError, match="translation_range_m"):
        _make(translation_range_m=(0.005, 0.001))
    with pytest.raises(ValueError, match="start_offset_m"):
        _make(start_offset_m=(0.0, 0.0))
    env = _make()
    with pytest.raises(ValueError, match=r"options\['command'\]"):
        env.reset(seed=0, options={"command": [0.0, 1.0]})


def test_synergy_hand_settles_with_its_own_action_space():
    env = _make(hand="dlr_hit2_synergy")
    obs, info = env.reset(seed=1)
    assert env.action_space.shape == (4,)
    action = info["settle_action"]
    for _ in range(10):
        obs, _, term, _, info = env.step(action)
    assert not term and info["thumb_contact"] and info["n_tip_contacts"] >= 3
    assert np.linalg.norm(obs["object_pos"] - env.unwrapped._start_pos) < 0.002


def _run(env, expert, seed, command):
    return run_episode(env, expert, seed, options={"command": command})


def test_planner_expert_moves_the_slim_cylinder():
    """The planner's rolling grasp sequence, executed through the servo set-points, moves the object to the target
    without slip."""
    env = _make(object=SLIM_CYLINDER)
    expert = make_expert("sensitivity_planner", env)
    info = _run(env, expert, 5, np.array([0.0, 0.0, 0.004, 0.0, 0.0, 0.0]))
    assert info["is_success"], (info["position_error_m"], info["rotation_error_rad"])
    assert info["position_error_m"] < 0.001 and info["slip_distance_m"] < 0.002
    # one sensitivity step a control step through the commanded move (counted by HoldingPlanner.steps); after
    # it the planner may stop on a remainder it cannot reach by rolling (MuJoCo 4.2: at 96 % of the plan, the
    # object already within the success tolerance) and hold
    assert expert.holding.steps >= expert.n_move
    info = _run(env, expert, 6, np.array([0.0, 0.0, 0.0, np.deg2rad(6), 0.0, 0.0]))
    assert info["is_success"], (info["position_error_m"], info["rotation_error_rad"])


def test_planner_expert_on_the_seed_002_cylinder():
    """The seed-002 cylinder moved 4 mm along y and turned 6 deg about x: executed to well within the tolerance,
    contacts rolling (no slip)."""
    env = _make()
    expert = make_expert("sensitivity_planner", env)
    for seed, command in ((3, [0.0, -0.004, 0.0, 0.0, 0.0, 0.0]), (4, [0.0, 0.0, 0.0, np.deg2rad(6.0), 0.0, 0.0])):
        info = _run(env, expert, seed, np.array(command))
        assert info["is_success"], (info["position_error_m"], info["rotation_error_rad"])
        assert info["position_error_m"] < 0.001 and info["rotation_error_rad"] < np.deg2rad(0.5)
        assert info["slip_distance_m"] < 0.002


def test_a_command_out_of_reach_is_reported_infeasible_not_executed():
    """3 cm is beyond what the hand reaches by rolling: the start reports it, the expert reports infeasible steps,
    then stops and holds the grasp, returning valid actions all along."""
    env = _make()
    expert = make_expert("sensitivity_planner", env)
    obs, info = env.reset(seed=2, options={"command": [0.03, 0.0, 0.0, 0.0, 0.0, 0.0]})
    assert info["start_status"] == "out_of_reach"
    expert.reset(2)
    statuses = []
    for _ in range(60):  # 2.4 s: the reference has gone ~1 cm, past the reach
        action = expert.act(obs, info)
        assert env.action_space.contains(action)
        obs, _, term, _, info = env.step(action)
        statuses.append(info["expert_status"])
    assert "infeasible" in statuses and statuses[-1] == "stopped"
    assert not term and info["thumb_contact"] and info["n_tip_contacts"] >= 3  # the grasp is held


def test_expert_refuses_flat_observations_and_other_envs():
    with pytest.raises(ValueError, match="sensitivity_planner.*Grasp-v0"):
        make_expert("sensitivity_planner", gym.make("dexgym/Grasp-v0"))
    env = _make(flat_obs=True)
    expert = make_expert("sensitivity_planner", env)
    obs, info = env.reset(seed=0)
    with pytest.raises(ValueError, match="dict observations"):
        expert.act(obs, info)
    with pytest.raises(ValueError, match="synergy_planning"):
        make_expert("sensitivity_planner", _make(), synergy_planning="magic")


def test_synergy_holding_planner_never_lets_a_finger_go():
    """A synergy hand's fingers move together: an infeasible roll is reported, no finger is split off (a sub-hand
    of a synergy hand has no synergy matrix of its size), even with ``release`` switched back on."""
    env = _make(hand="dlr_hit2_synergy")
    env.reset(seed=1)
    holding = env.unwrapped.starts().holding
    holding.release = True  # what InHandStarts.reference restores after its own rolls
    holding._try = lambda *args: None  # every step infeasible (a pose-free synergy NLP rarely is)
    assert holding.step(holding.nlp.pose_of(holding.sol.p)) == "infeasible"
    assert len(holding._sets) == 1 and not holding.releases
