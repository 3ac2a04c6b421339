"""Grasp-v0 and HoldForce-v0 with ``hand="tendon3"``: the 1-D action and the shear channel.

The checks every env gets (check_env, determinism, pickling, rollouts, make_vec) run for ``tendon3``
as variants of tests/test_envs.py.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401 - registers the environments
from dexgym.tactile import TactileOptions

ENV_IDS = ["dexgym/Grasp-v0", "dexgym/HoldForce-v0"]
TENDON = {"hand": "tendon3"}


def _make(env_id: str, **kwargs) -> gym.Env:
    return gym.make(env_id, disable_env_checker=True, **{**TENDON, **kwargs})


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spaces_one_actuator_and_tangential_channel(env_id):
    env = _make(env_id)
    assert env.action_space.shape == (1,)
    space = env.unwrapped.dict_observation_space
    assert space["joint_pos"].shape == (6,)
    assert space["tactile_tangential"].shape == (3, 3)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert obs["tactile_tangential"].shape == (3, 3)
    state_only = _make(env_id, obs_mode="state")
    assert "tactile_tangential" not in state_only.unwrapped.dict_observation_space.spaces


def test_torque_action_maps_onto_the_pull_only_range():
    env = _make("dexgym/Grasp-v0", control="torque")
    u = env.unwrapped
    env.reset(seed=0)
    limit = u.hand.actuators[0].torque_limit_nm
    assert u.action_to_ctrl(np.array([-1.0]))[0] == pytest.approx(0.0)
    assert u.action_to_ctrl(np.array([1.0]))[0] == pytest.approx(limit)
    assert u.data.ctrl[0] == 0.0  # reset: no pull
    pos = _make("dexgym/Grasp-v0")
    pos.reset(seed=0)
    pu = pos.unwrapped
    lo = pu.model.actuator_ctrlrange[0, 0]
    assert pu.data.ctrl[0] == pytest.approx(lo)  # the nut at home: the tendons just taut at the open pose
    *_, info = pos.step(np.array([-1.0]))
    assert info["contact_normal_force"].sum() == 0.0


def test_tangential_channel_is_the_solver_shear_and_carries_the_weight():
    """Held after the support drops: per pad |f_t| is the solver's, and it pushes the object up."""
    env = _make("dexgym/Grasp-v0", control="torque", mass_noise=0.0)
    u = env.unwrapped
    obs, _ = env.reset(seed=1)
    for k in range(60):
        obs, *_, info = env.step(u.torques_to_action(np.array([0.06 * min(1.0, (k + 1) / 15)])))
    assert info["support_removed"] and not info["dropped"]
    ft = obs["tactile_tangential"]
    np.testing.assert_allclose(np.linalg.norm(ft, axis=1), info["contact_tangential_force"], rtol=1e-6, atol=1e-9)
    rot = u.data.site_xmat[u.scene.tip_site].reshape(-1, 3, 3)
    world = np.einsum("nij,nj->ni", rot, ft)
    assert np.all(world[:, 2] > 0.05)  # every pad lifts the object
    normals = u.data.sensordata[u.scene.sensor_tip_contact].reshape(3, -1)[:, 7:10]
    np.testing.assert_allclose(np.einsum("ni,ni->n", world, normals), 0.0, atol=1e-9)  # tangential
    assert world[:, 2].sum() < u.object_mass_kg() * 9.81  # the palm carries the rest


def test_tangential_channel_options():
    dlr = gym.make("dexgym/Grasp-v0", disable_env_checker=True)
    assert "tactile_tangential" not in dlr.unwrapped.dict_observation_space.spaces  # off for existing hands
    on = gym.make("dexgym/Grasp-v0", disable_env_checker=True, tactile={"tangential": True})
    assert on.unwrapped.dict_observation_space["tactile_tangential"].shape == (5, 3)
    off = _make("dexgym/Grasp-v0", tactile={"tangential": False})
    assert "tactile_tangential" not in off.unwrapped.dict_observation_space.spaces
    with pytest.raises(ValueError, match="tangential"):
        TactileOptions(tangential="yes")
    noisy = _make("dexgym/Grasp-v0", tactile={"tangential": True, "noise_std_n": 0.05, "latency_steps": 1})
    obs, _ = noisy.reset(seed=0)
    assert obs["tactile_tangential"].shape == (3, 3)
    obs, *_ = noisy.step(np.array([0.0]))
    assert np.any(obs["tactile_tangential"] != 0.0)  # the noise reaches the channel


def test_bad_hand_name_lists_tendon3():
    with pytest.raises(ValueError, match="tendon3"):
        gym.make("dexgym/Grasp-v0", hand="tendon4")
