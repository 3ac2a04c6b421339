"""The force experts under a moving hand: ``hold_qp`` plans for gravity as the hand's frame sees it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import run_episode

import dexgym  # noqa: F401 - registers the environments
from dexgym.experts import make_expert

#: the hand lays the object's axis horizontal over 0.5 s (seed 003's first move), then keeps still
TILT = {
    "turn": {
        "tilt_deg": -90.0,
        "tilt_s": 0.5,
        "tilt_axis_palm": (0.0, 0.0, 1.0),
        "axis_palm": (0.0, 1.0, 0.0),
        "angles_deg": (0.0, 20.0),
        "dwell_s": 10.0,
    }
}


def test_turn_angle_counts_from_the_end_of_the_tilt_and_gravity_turns_by_the_tilt():
    turn = {**TILT["turn"], "dwell_s": 0.4}  # poses 0 deg over [0.5, 0.9) s, 20 deg over [0.9, 1.3) s
    env = gym.make("dexgym/HoldForce-v0", disturbances={"turn": turn}, quality_info=False)
    u = env.unwrapped
    _, info = env.reset(seed=0)
    g0 = u.model.opt.gravity.copy()
    a = info["settle_action"]
    angles = {}
    for _ in range(int(round(1.0 / u.dt))):
        _, _, _, _, info = env.step(a)
        angles[round(u.time_s, 2)] = info["turn_angle"]
        if np.isclose(u.time_s, 0.6):
            g = u.model.opt.gravity.copy()
    assert angles[0.2] == angles[0.6] == 0.0  # during the tilt, then the first pose
    assert np.isclose(angles[1.0], np.deg2rad(20.0))  # the second pose
    assert abs(float(g @ g0)) < 1e-9 and np.isclose(np.linalg.norm(g), np.linalg.norm(g0))  # turned 90 deg


def test_a_pose_change_ramps_over_step_s():
    """By hand: poses 0 then 20 deg, dwell 0.4 s from the end of the 0.5 s tilt, ``step_s`` 0.2 s: the second pose
    starts at 0.9 s and the angle is 10 deg at 1.0 s, 20 deg from 1.1 s; ``step_s`` 0 jumps at 0.9 s."""
    for step_s, expected in ((0.2, {0.88: 0.0, 1.0: 10.0, 1.12: 20.0}), (0.0, {0.88: 0.0, 0.92: 20.0, 1.0: 20.0})):
        turn = {**TILT["turn"], "dwell_s": 0.4, "step_s": step_s}
        env = gym.make("dexgym/HoldForce-v0", disturbances={"turn": turn}, quality_info=False)
        u = env.unwrapped
        _, info = env.reset(seed=0)
        a, angles = info["settle_action"], {}
        for _ in range(int(round(1.2 / u.dt))):
            _, _, _, _, info = env.step(a)
            angles[round(u.time_s, 2)] = np.rad2deg(info["turn_angle"])
        for t, deg in expected.items():
            assert np.isclose(angles[t], deg), (step_s, t, angles[t])
    with pytest.raises(ValueError, match="step_s"):
        gym.make("dexgym/HoldForce-v0", disturbances={"turn": {**TILT["turn"], "step_s": -0.1}})


def test_hold_qp_keeps_the_cylinder_through_a_90_degree_tilt():
    # Planning for a fixed -z gravity, the expert let the cylinder slide 12-17 mm on every seed of
    # this tilt (0/10 successful); planning for the gravity the hand's frame sees, it holds (10/10).
    env = gym.make("dexgym/HoldForce-v0", disturbances=TILT, quality_info=False)
    u = env.unwrapped
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        expert = make_expert("hold_qp", env)
        expert.reset(seed)
        done = False
        while not done:
            action = expert.act(obs, info)
            np.testing.assert_array_equal(expert.dyn.model.opt.gravity, u.model.opt.gravity)  # g(q) of now
            obs, _, term, trunc, info = env.step(action)
            done = term or trunc
        assert info["is_success"], (seed, info["max_displacement"])
        assert info["max_displacement"] < 0.005, (seed, info["max_displacement"])


def _hold_episode(env, seed: int, **attributes):
    expert = make_expert("hold_qp", env)
    for name, value in attributes.items():
        setattr(expert, name, value)
    return expert, run_episode(env, expert, seed)


def test_hold_qp_set_points_about_a_held_reference_stop_the_creep():
    # An undisturbed bottle, from a start where the fingertips touch it low, under MuJoCo's soft
    # friction (noslip=False; the env's default no-slip pass removes most of this creep): with the
    # set-points taken about the current angles (pure force control) and free fingers closing at
    # the grasp's speed, the object creeps 10-13 mm in 5 s (seeds 1021, 1030); about the held
    # reference, less.
    env = gym.make("dexgym/HoldForce-v0", object="bottle", disturbances=(), quality_info=False, noslip=False)
    _, pure = _hold_episode(env, 1021, stiffness_share=0.0, close_speed=0.02)
    expert, held = _hold_episode(env, 1021)
    assert expert.stiffness_share == 0.5 and expert.close_free_fingers and expert.close_speed == 0.002
    assert held["is_success"] and held["max_displacement"] < 0.006
    assert pure["max_displacement"] > 2 * held["max_displacement"]


def test_hold_qp_commands_about_its_reference_and_free_fingers_close_with_theirs_following():
    # four_finger's cylinder from a start where the middle finger loses touch
    env = gym.make("dexgym/HoldForce-v0", hand="four_finger", disturbances=(), quality_info=False)
    expert = make_expert("hold_qp", env)
    obs, info = env.reset(seed=1021)
    expert.reset(1021)
    first = None
    for _ in range(30):
        action = expert.act(obs, info)
        if expert.theta_ref is not None and first is None:
            first = expert.theta_ref.copy()
        obs, _, _, _, info = env.step(action)
    assert first is not None
    # the reference moved only along the squeeze (grip regulation), by a small amount
    assert np.abs(expert.theta_ref - first).max() < 0.05
    expert.act(obs, info)
    ctrl = expert.last_ctrl  # actuator set-points (rad) before the action's normalisation
    free = ~expert.touched[expert.act_finger]
    theta = expert._c_pinv @ np.asarray(obs["joint_pos"])
    assert free.any()  # closing on, the reference where the finger is (held there when it touches)
    np.testing.assert_allclose(ctrl[free], expert.closing_targets()[free], atol=1e-12)
    np.testing.assert_allclose(expert.theta_ref[free], theta[free], atol=1e-12)
    assert expert.diagnostics["status"] == "ok"
    touched = ~free
    about = theta + 0.5 * (expert.theta_ref - theta)  # theta + s (theta_ref - theta)
    tau = expert.last_feasible[1]  # this step's solved torques
    np.testing.assert_allclose(ctrl[touched], (about + tau / expert.kp)[touched], atol=1e-12)


def _box_episode_solves(retry_steps: int) -> tuple[bool, list[int]]:
    env = gym.make("dexgym/Grasp-v0", object="box")
    expert = make_expert("grasp_qp", env)
    expert.cascade_retry_steps = retry_steps
    obs, info = env.reset(seed=0)
    expert.reset(0)
    solves, done = [], False
    while not done:
        obs, _, term, trunc, info = env.step(expert.act(obs, info))
        done = term or trunc
        if "n_solves" in expert.diagnostics:
            solves.append(expert.diagnostics["n_solves"])
    return bool(info["is_success"]), solves


def test_sticky_cascade_costs_about_one_solve_where_the_full_margin_fails():
    """On the box the full friction margin is infeasible on most steps: re-running the whole safety cascade
    (``cascade_retry_steps=0``, the former behaviour) costs several force problems a step, starting at the stage
    that held last step about one -- and the box is still held."""
    held_full, full = _box_episode_solves(retry_steps=0)
    held_sticky, sticky = _box_episode_solves(retry_steps=10)
    assert held_full and held_sticky
    assert np.median(full) >= 2 and np.median(sticky) == 1
    assert np.mean(sticky) < 0.75 * np.mean(full)


def test_a_flickering_contact_keeps_each_finger_sets_cascade_stage():
    """On the box a finger's contact flickers between two sets of touching fingers; the cascade remembers the
    feasible stage of each set, so few steps re-run the whole cascade (five force problems)."""
    held, solves = _box_episode_solves(retry_steps=10)
    assert held
    assert np.mean(np.asarray(solves) == 5) < 0.15


def test_the_loosest_stage_alone_decides_a_cascade_that_was_infeasible():
    """The cascade's stages are nested, so after an all-infeasible step the loosest stage is solved first: if it
    is infeasible too, that one solve gives what the whole cascade gives (the same torques and status); if it is
    feasible, the cascade runs from the full margin as before and ends at the same stage."""
    env = gym.make("dexgym/Grasp-v0", object="box")
    expert = make_expert("grasp_qp", env)
    obs, info = env.reset(seed=0)
    expert.reset(0)
    checked = {"infeasible": 0, "ok": 0}
    for _ in range(40):
        sensed = expert.sense(obs)
        load = np.zeros(6)
        load[:3] = expert.load_safety * expert.mass_nominal * expert.gravity_now()
        before = (dict(expert.cascade_memory), expert.last_feasible)
        expert.cascade_memory = {}  # the whole cascade, from the full margin
        tau_full, diag_full = expert.solve_forces(sensed, load, None)
        if diag_full["status"] in checked:
            expert.cascade_memory = {k: (5, 0) for k in expert.cascade_memory}  # "none was feasible" last step
            expert.last_feasible = before[1]
            tau_probe, diag_probe = expert.solve_forces(sensed, load, None)
            assert diag_probe["status"] == diag_full["status"]
            assert diag_probe["mu_factor"] == diag_full["mu_factor"]
            assert diag_probe["min_normal_n"] == diag_full["min_normal_n"]
            if diag_full["status"] == "infeasible":
                assert (diag_full["n_solves"], diag_probe["n_solves"]) == (5, 1)
            else:
                assert diag_probe["n_solves"] == min(5, diag_full["n_solves"] + 1)
            if tau_full is None:
                assert tau_probe is None
            else:
                np.testing.assert_allclose(tau_probe, tau_full, atol=1e-9)
            checked[diag_full["status"]] += 1
        expert.cascade_memory, expert.last_feasible = before
        obs, _, term, trunc, info = env.step(expert.act(obs, info))
        if term or trunc:
            break
    assert checked["infeasible"] >= 1 and checked["ok"] >= 1
