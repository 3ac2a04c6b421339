"""Grasp-v0 and HoldForce-v0 with ``hand="tendon3"``: the test_envs.py checks, the 1-D action, the shear channel."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dexgym  # noqa: F401 - registers the environments
from dexgym.tactile import TactileOptions

ENV_IDS = ["dexgym/Grasp-v0", "dexgym/HoldForce-v0"]
TENDON = {"hand": "tendon3"}


def _make(env_id: str, **kwargs) -> gym.Env:
    return gym.make(env_id, disable_env_checker=True, **{**TENDON, **kwargs})


def _flatten(obs) -> np.ndarray:
    return np.concatenate([np.ravel(obs[k]) for k in sorted(obs)]) if isinstance(obs, dict) else obs


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id, **TENDON)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_check_env(env_id):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id, flat_obs=True, **TENDON)
    sb3_checker.check_env(env.unwrapped, warn=False)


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


def _rollout(env: gym.Env, seed: int, n: int) -> tuple[list, list]:
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    observations, rewards = [obs], []
    for _ in range(n):
        obs, reward, term, trunc, _ = env.step(env.action_space.sample())
        observations.append(obs)
        rewards.append(reward)
        if term or trunc:
            break
    return observations, rewards


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_trajectory(env_id):
    o1, r1 = _rollout(_make(env_id), seed=7, n=30)
    o2, r2 = _rollout(_make(env_id), seed=7, n=30)
    assert len(o1) == len(o2)
    for a, b in zip(o1, o2, strict=True):
        np.testing.assert_array_equal(_flatten(a), _flatten(b))
    assert r1 == r2
    o3, _ = _rollout(_make(env_id), seed=8, n=1)
    assert not np.array_equal(_flatten(o1[0]), _flatten(o3[0]))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickle_round_trip(env_id):
    env = _make(env_id)
    env.reset(seed=2)
    env.action_space.seed(2)
    for _ in range(3):
        env.step(env.action_space.sample())
    clone = pickle.loads(pickle.dumps(env))
    action = env.action_space.sample()
    a, b = env.step(action), clone.step(action)
    np.testing.assert_array_equal(_flatten(a[0]), _flatten(b[0]))
    assert a[1] == b[1]


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("kwargs", [{}, {"control": "torque", "obs_mode": "tactile"}])
def test_random_rollout_no_nan_and_reward_terms(env_id, kwargs):
    env = _make(env_id, **kwargs)
    obs, info = env.reset(seed=0)
    env.action_space.seed(0)
    for step in range(300):
        obs, reward, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(_flatten(obs))), f"NaN/inf in observation at step {step}"
        assert env.observation_space.contains(obs)
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert terms and reward == sum(terms.values())
        for key in ("is_success", "contact_normal_force", "contact_tangential_force", "slip", "grip_force"):
            assert key in info
        if term or trunc:
            obs, info = env.reset()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_vec_and_flat_obs(env_id):
    envs = gym.make_vec(env_id, num_envs=2, **TENDON)
    envs.reset(seed=0)
    for _ in range(3):
        _, rew, *_ = envs.step(envs.action_space.sample())
    assert rew.shape == (2,)
    envs.close()
    e_dict, e_flat = _make(env_id), _make(env_id, flat_obs=True)
    od, _ = e_dict.reset(seed=4)
    of, _ = e_flat.reset(seed=4)
    np.testing.assert_array_equal(gym.spaces.flatten(e_dict.unwrapped.dict_observation_space, od), of)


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
