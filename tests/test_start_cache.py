"""HoldForce-v0's cache of settled starts (``start_cache=K``): exact, deterministic, settled once."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401 - registers the envs
from dexgym.envs.hold_force import HoldForceEnv


def _make(**kwargs) -> HoldForceEnv:
    return gym.make("dexgym/HoldForce-v0", quality_info=False, **kwargs).unwrapped


def _index(seed: int, k: int) -> int:
    """The start a cached ``reset(seed=seed)`` draws: the first integer of its generator."""
    return int(np.random.default_rng(seed).integers(k))


def test_cached_start_is_the_uncached_settle_of_its_index():
    # no disturbances: the episode from cached start i is the episode of an uncached reset(seed=i)
    cached, plain = _make(start_cache=4, disturbances=()), _make(disturbances=())
    seed = 11
    i = _index(seed, 4)
    obs_c, info_c = cached.reset(seed=seed)
    obs_p, info_p = plain.reset(seed=i)
    np.testing.assert_array_equal(cached.data.qpos, plain.data.qpos)
    np.testing.assert_array_equal(cached.data.ctrl, plain.data.ctrl)
    assert cached.object_mass_kg() == plain.object_mass_kg()
    for key in obs_p:
        np.testing.assert_array_equal(obs_c[key], obs_p[key], err_msg=key)
    np.testing.assert_array_equal(info_c["settle_action"], info_p["settle_action"])
    for _ in range(10):
        a = info_p["settle_action"]
        out_c, out_p = cached.step(a), plain.step(a)
        for key in out_p[0]:
            np.testing.assert_array_equal(out_c[0][key], out_p[0][key], err_msg=key)
        assert out_c[1] == out_p[1]


def test_cached_resets_are_deterministic_and_settle_each_start_once(monkeypatch):
    env = _make(start_cache=3)
    settles = []
    original = HoldForceEnv._settle
    monkeypatch.setattr(HoldForceEnv, "_settle", lambda self: (settles.append(1), original(self))[1])
    first = [env.reset(seed=s)[0]["joint_pos"] for s in range(12)]
    assert 1 <= len(settles) <= 3 * HoldForceEnv.settle_attempts and len(env._start_states) == 3
    n_settles = len(settles)
    again = [env.reset(seed=s)[0]["joint_pos"] for s in range(12)]
    assert len(settles) == n_settles  # all from the cache now
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    # same start, different episodes: the disturbances are the episode's own
    seeds = [s for s in range(40) if _index(s, 3) == 0][:2]
    env.reset(seed=seeds[0])
    drawn0 = env._drawn
    env.reset(seed=seeds[1])
    assert not np.array_equal(drawn0.carry_phase, env._drawn.carry_phase)


def test_native_vector_env_with_start_cache_equals_single_envs():
    kw = {"quality_info": False, "start_cache": 2, "max_episode_steps": 4}
    native = gym.make_vec("dexgym/HoldForce-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec("dexgym/HoldForce-v0", num_envs=2, vectorization_mode="sync", **kw)
    obs_n, _ = native.reset(seed=2)
    obs_s, _ = sync.reset(seed=2)
    for _ in range(9):  # two autoresets each, from the cache
        for key in obs_s:
            np.testing.assert_array_equal(obs_n[key], obs_s[key], err_msg=key)
        a = np.zeros(native.action_space.shape, dtype=np.float32)
        out_n, out_s = native.step(a), sync.step(a)
        np.testing.assert_array_equal(out_n[1], out_s[1])
        obs_n, obs_s = out_n[0], out_s[0]
    native.close()
    sync.close()


@pytest.mark.parametrize("bad", [-1, 2.5, True, "8"])
def test_bad_start_cache_is_refused(bad):
    with pytest.raises(ValueError, match="start_cache"):
        _make(start_cache=bad)


def test_in_hand_cached_start_is_the_uncached_start_of_its_index(monkeypatch):
    """Translate-v0 with ``start_cache``: start i is the grasp, command and targets of an uncached
    ``reset(seed=i)``; drawn again, it costs no NLP solve; a commanded reset makes a fresh start."""
    from dexgym.starts.in_hand import InHandStarts

    cached = gym.make("dexgym/Translate-v0", start_cache=2).unwrapped
    plain = gym.make("dexgym/Translate-v0").unwrapped
    solves = []
    original = InHandStarts.grasp
    monkeypatch.setattr(InHandStarts, "grasp", lambda self, *a, **k: (solves.append(1), original(self, *a, **k))[1])
    seed = next(s for s in range(50) if _index(s, 2) == 1)
    obs_c, info_c = cached.reset(seed=seed)
    obs_p, info_p = plain.reset(seed=1)
    for key in obs_p:
        np.testing.assert_array_equal(obs_c[key], obs_p[key], err_msg=key)
    np.testing.assert_array_equal(cached.data.qpos, plain.data.qpos)
    for key in ("command", "start_status", "settle_action"):
        np.testing.assert_array_equal(np.asarray(info_c[key]), np.asarray(info_p[key]), err_msg=key)
    out_c, out_p = cached.step(info_p["settle_action"]), plain.step(info_p["settle_action"])
    np.testing.assert_array_equal(out_c[0]["joint_pos"], out_p[0]["joint_pos"])
    assert out_c[1] == out_p[1]
    n = len(solves)
    again = next(s for s in range(seed + 1, 200) if _index(s, 2) == 1)
    obs_again, _ = cached.reset(seed=again)
    assert len(solves) == n and cached.cached_starts == 1  # from the cache
    np.testing.assert_array_equal(obs_again["joint_pos"], obs_p["joint_pos"])
    cached.reset(seed=again, options={"command": [0.004, 0.0, 0.0, 0.0, 0.0, 0.0]})
    assert len(solves) > n and cached.cached_starts == 1  # commanded: a fresh start, not cached


@pytest.mark.parametrize("env_id", ["dexgym/TactileRotate-v0", "dexgym/TactileRegrasp-v0"])
def test_two_finger_cached_start_is_the_blind_grasp_of_its_index(env_id):
    """Start i of a two-finger env's cache is the blind grasp of an uncached reset(seed=i): the object, the whole
    simulation state (contacts included: the reset's first reading is the same), the holding action."""
    cached = gym.make(env_id, start_cache=3, obs_mode="state+tactile").unwrapped
    plain = gym.make(env_id, obs_mode="state+tactile").unwrapped
    for seed in (5, 6, 7, 5):  # the last one restores a start made before
        i = _index(seed, 3)
        obs_c, info_c = cached.reset(seed=seed)
        obs_p, info_p = plain.reset(seed=i)
        assert cached.object == plain.object
        for name in ("qpos", "qvel", "act", "ctrl", "efc_force", "sensordata"):
            np.testing.assert_array_equal(getattr(cached.data, name), getattr(plain.data, name), err_msg=name)
        np.testing.assert_array_equal(cached.model.geom_size, plain.model.geom_size)
        np.testing.assert_array_equal(info_c["grasp_action"], info_p["grasp_action"])
        for key in ("joint_pos", "object_pose", "tactile"):  # default pads: no noise, so the reading agrees too
            np.testing.assert_array_equal(obs_c[key], obs_p[key], err_msg=key)
    assert cached.cached_starts == len({_index(s, 3) for s in (5, 6, 7)})
    cached.reset(seed=1, options={"object": "disc"})  # an explicit object: a fresh start, not cached
    assert cached.object.family == "disc" and cached.cached_starts == len({_index(s, 3) for s in (5, 6, 7)})
    # deterministic: the same seeds give the same episodes, cached or not yet
    again = gym.make(env_id, start_cache=3, obs_mode="state+tactile").unwrapped
    for seed in (7, 5):
        a, b = again.reset(seed=seed)[0], cached.reset(seed=seed)[0]
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        act = np.zeros(4, dtype=np.float32) + 0.1
        for _ in range(3):
            np.testing.assert_array_equal(again.step(act)[0]["tactile"], cached.step(act)[0]["tactile"])


def test_two_finger_bad_start_cache_is_refused():
    with pytest.raises(ValueError, match="start_cache"):
        gym.make("dexgym/TactileRotate-v0", start_cache=-1)
