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
