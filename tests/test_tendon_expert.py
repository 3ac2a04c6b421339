"""``tendon_grip``: grasps and holds with the one-motor hand; HoldForce settles it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401 - registers the environments
from dexgym.evaluation import evaluate
from dexgym.experts import make_expert
from dexgym.experts.base import expert_names


def test_registered_for_grasp_and_hold():
    assert "tendon_grip" in expert_names()
    env = gym.make("dexgym/Grasp-v0", hand="tendon3")
    expert = make_expert("tendon_grip", env)
    assert expert.name == "tendon_grip"
    with pytest.raises(ValueError, match="one tendon actuator"):
        make_expert("tendon_grip", gym.make("dexgym/Grasp-v0"))
    with pytest.raises(ValueError, match="ramp_s"):
        make_expert("tendon_grip", env, ramp_s=0.0)


@pytest.mark.parametrize("control", ["position", "torque"])
def test_grasps_the_cylinder(control):
    result = evaluate("tendon_grip", "dexgym/Grasp-v0", n_episodes=4, hand="tendon3", control=control)
    assert result.success_rate == 1.0
    # the weight-based target: mu * 2 * grip = 2 m g -> about 4.9 N for the 150 g cylinder at mu = 0.3
    assert 3.0 < result.mean_grip_force_n < 6.0


def test_ramp_reaches_the_grip_the_statics_predict():
    env = gym.make("dexgym/Grasp-v0", hand="tendon3", control="torque", mass_noise=0.0)
    expert = make_expert("tendon_grip", env, grip_integral_gain=0.0)
    obs, info = env.reset(seed=3)
    expert.reset(3)
    for _ in range(25):  # 1 s: ramped (0.5 s) and settled, the support still there
        obs, _, _, _, info = env.step(expert.act(obs, info))
    assert expert.diagnostics["status"] == "hold"
    target = expert.diagnostics["grip_target_n"]
    assert target == pytest.approx(2.0 * 0.15 * 9.81 / (2 * 0.3))
    assert info["grip_force"] == pytest.approx(target, rel=0.05)  # eq. 6 alone, no feedback


def test_hold_force_settles_and_holds_the_target():
    env = gym.make("dexgym/HoldForce-v0", hand="tendon3")
    obs, info = env.reset(seed=0)
    assert info["grip_force"] == pytest.approx(5.0, abs=0.5)  # the settle's squeeze through the one actuator
    assert info["settle_action"].shape == (1,)
    result = evaluate("tendon_grip", "dexgym/HoldForce-v0", n_episodes=2, hand="tendon3")
    assert result.success_rate == 1.0
    assert result.mean_abs_grip_error_n < 0.5


@pytest.mark.expensive
def test_grasp_success_rate_over_50_episodes():
    result = evaluate("tendon_grip", "dexgym/Grasp-v0", n_episodes=50, hand="tendon3")
    assert result.success_rate >= 0.9


@pytest.mark.expensive
def test_hold_force_success_rate_over_20_episodes():
    result = evaluate("tendon_grip", "dexgym/HoldForce-v0", n_episodes=20, hand="tendon3")
    assert result.success_rate >= 0.9
    assert np.isfinite(result.mean_abs_grip_error_n)
