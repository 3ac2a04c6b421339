"""The force experts under a moving hand: ``hold_qp`` plans for gravity as the hand's frame sees it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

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
