"""Hardening (issue 16): fuzzed constructor calls, actions, seeds and options for every id; the issue's cases.

Fast by default (a few cases per id); ``-m expensive`` runs the longer campaign. The oracle of the fuzz
is :data:`dexgym.fuzzing.ARGUMENTS`, a model of the documented API independent of the envs' validation.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401 - registers the environments
from dexgym import fuzzing as fz
from dexgym.arguments import ArgumentError, ArgumentTypeError

FAST_IDS = (
    "dexgym/Grasp-v0",
    "dexgym/HoldForce-v0",
    "dexgym/TactileRotate-v0",
    "dexgym/TactileRegrasp-v0",
    "dexgym/ReachGrasp-v0",
)


def _failures(outcomes: list[fz.Outcome]) -> list[str]:
    return [f"{o.outcome}: {o.case.describe()} -> {o.detail}" for o in outcomes if o.failed]


@pytest.mark.parametrize("env_id", fz.ENV_IDS)
def test_constructor_fuzz(env_id):
    n = 4 if env_id in fz.IN_HAND else 8  # an in-hand reset solves the grasp NLP
    cases = fz.constructor_cases(np.random.default_rng(16), n, (env_id,))
    outcomes = [fz.run_constructor_case(c, steps=2) for c in cases]
    assert not _failures(outcomes)
    assert {o.outcome for o in outcomes} <= {"ok", "refused"}


@pytest.mark.expensive
@pytest.mark.parametrize("seed", range(3))
def test_constructor_fuzz_long(seed):
    cases = fz.constructor_cases(np.random.default_rng(1000 + seed), 70)
    assert not _failures([fz.run_constructor_case(c, steps=5) for c in cases])


@pytest.mark.parametrize("env_id", FAST_IDS)
def test_malformed_actions_odd_seeds_and_options(env_id):
    outcomes = fz.run_call_cases(fz.call_cases((env_id,)))
    assert not _failures(outcomes)
    refused = [o for o in outcomes if o.case.kind == "malformed_action"]
    assert refused and all(o.outcome == "refused" for o in refused)


@pytest.mark.expensive
@pytest.mark.parametrize("env_id", fz.IN_HAND)
def test_malformed_calls_in_hand(env_id):
    assert not _failures(fz.run_call_cases(fz.call_cases((env_id,))))


@pytest.mark.parametrize("env_id", FAST_IDS)
def test_extreme_action_episodes(env_id):
    cases = fz.episode_cases(np.random.default_rng(3), 3, (env_id,))
    assert not _failures([fz.run_episode_case(c) for c in cases])


@pytest.mark.expensive
def test_extreme_action_episodes_long():
    cases = fz.episode_cases(np.random.default_rng(7), 70)
    assert not _failures([fz.run_episode_case(c) for c in cases])


# ---------------------------------------------------------------------- the issue's reproductions
FIVE = ("dexgym/Grasp-v0", "dexgym/HoldForce-v0", *fz.IN_HAND)
#: (id, kwargs, what the message must name): each was accepted, crashed or gave NaN before issue 16
REFUSED = [
    ("dexgym/Translate-v0", {"object": "box"}, "object"),
    ("dexgym/Rotate-v0", {"hand": "tendon3"}, "hand"),
    ("dexgym/HoldForce-v0", {"frame_skip": 1000}, "frame_skip"),
    ("dexgym/HoldForce-v0", {"disturbances": {"turn": {"axis_palm": (0, 0, 0)}}}, "axis_palm"),
    ("dexgym/HoldForce-v0", {"disturbances": {"carry": {"amplitude_m": math.nan}}}, "amplitude_m"),
    ("dexgym/HoldForce-v0", {"disturbances": {"mass": {"scale": -5.0}}}, "scale"),
    ("dexgym/TactileRotate-v0", {"grip_force_n": 1e6}, "grip_force_n"),
    ("dexgym/Grasp-v0", {"tactile": {"noise_std_n": "0.02"}}, "noise_std_n"),
    ("dexgym/Grasp-v0", {"tactile": {"noise_std_n": None}}, "noise_std_n"),
    ("dexgym/Grasp-v0", {"tactile": {"noise_std_n": math.inf}}, "noise_std_n"),
    ("dexgym/Grasp-v0", {"tactile": {"full_scale_n": math.inf}}, "full_scale_n"),
    ("dexgym/HoldForce-v0", {"tactile": {"contact_threshold_n": math.inf}}, "contact_threshold_n"),
    ("dexgym/Grasp-v0", {"tactile": {"latency_steps": 10**9}}, "latency_steps"),
    ("dexgym/Translate-v0", {"translation_range_m": 0.004}, "translation_range_m"),
    ("dexgym/Translate-v0", {"families": [1]}, "families"),
    ("dexgym/Translate-v0", {"families": "xy"}, "families"),
    ("dexgym/TactileRegrasp-v0", {"mass_range_kg": (0.1, math.inf)}, "mass_range_kg"),
    ("dexgym/Grasp-v0", {"slip_speed_threshold": -1.0}, "slip_speed_threshold"),
    ("dexgym/Grasp-v0", {"slip_speed_threshold": math.nan}, "slip_speed_threshold"),
    ("dexgym/Grasp-v0", {"width": 0}, "width"),
    ("dexgym/TactileRotate-v0", {"height": -5}, "height"),
    ("dexgym/Grasp-v0", {"flat_obs": "false"}, "flat_obs"),
    ("dexgym/Grasp-v0", {"frame_skip": True}, "frame_skip"),
    ("dexgym/HoldForce-v0", {"friction": True}, "friction"),
    ("dexgym/HoldForce-v0", {"grip_target_n": None}, "grip_target_n"),
    # ReachGrasp-v0's own kwargs raised numpy/float errors naming nothing before the fuzz modelled them
    ("dexgym/ReachGrasp-v0", {"workspace": "abcd"}, "workspace"),
    ("dexgym/ReachGrasp-v0", {"workspace": 0.6}, "workspace"),
    ("dexgym/ReachGrasp-v0", {"object_pose_noise": "ab"}, "object_pose_noise"),
    ("dexgym/ReachGrasp-v0", {"object_yaw_range_rad": "0.3"}, "object_yaw_range_rad"),
    ("dexgym/ReachGrasp-v0", {"start_noise_rad": [1.0]}, "start_noise_rad"),
    ("dexgym/ReachGrasp-v0", {"object_yaw_noise_rad": 0.1}, "object_yaw_noise_rad"),
    ("dexgym/HoldForce-v0", {"grasp": "robust", "hand": "tendon3"}, "grasp='robust'.*hand='tendon3'"),
]


@pytest.mark.parametrize(("env_id", "kwargs", "name"), REFUSED)
def test_issue_cases_are_refused_naming_the_argument(env_id, kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make(env_id, **kwargs)


@pytest.mark.parametrize("env_id", fz.ENV_IDS)
def test_nan_reward_weight_is_refused_on_every_id(env_id):
    term = next(iter(gym.make(env_id).unwrapped.default_reward_weights))
    with pytest.raises(ValueError, match=rf"reward_weights\['{term}'\]=nan"):
        gym.make(env_id, reward_weights={term: math.nan})


def test_wrong_types_raise_type_errors_too():
    with pytest.raises(TypeError, match="noise_std_n"):
        gym.make("dexgym/Grasp-v0", tactile={"noise_std_n": "a lot"})
    with pytest.raises(ArgumentTypeError):
        gym.make("dexgym/Grasp-v0", mass_noise=None)
    with pytest.raises(ArgumentError, match="families"):  # a ValueError (a value, not a type)
        gym.make("dexgym/Translate-v0", families=["q"])


def test_reset_options_are_checked():
    env = gym.make("dexgym/Translate-v0")
    with pytest.raises(TypeError, match="options='string'"):
        env.reset(seed=0, options="string")
    with pytest.raises(ValueError, match="options has unknown key.*comand"):
        env.reset(seed=0, options={"comand": np.zeros(6)})
    with pytest.raises(ValueError, match="seed=-1"):
        gym.make("dexgym/Grasp-v0").reset(seed=-1)
    obs, _ = gym.make("dexgym/Grasp-v0").reset(seed=np.int64(3))  # numpy integers are seeds
    assert np.all(np.isfinite(obs["joint_pos"]))


def test_two_finger_start_does_not_depend_on_sensor_noise():
    clean = gym.make("dexgym/TactileRotate-v0").unwrapped
    noisy = gym.make("dexgym/TactileRotate-v0", tactile={"noise_std_n": 0.2}).unwrapped
    clean.reset(seed=2)
    noisy.reset(seed=2)
    np.testing.assert_array_equal(clean.data.qpos, noisy.data.qpos)  # the same blind grasp


# ---------------------------------------------------------------------- episodes follow frame_skip
@pytest.mark.parametrize(("frame_skip", "steps"), [(20, 75), (10, 150), (40, 38)])
def test_time_limit_follows_frame_skip(frame_skip, steps):
    env = gym.make("dexgym/Grasp-v0", frame_skip=frame_skip, quality_info=False)
    assert env.spec.max_episode_steps == env.unwrapped.max_episode_steps == steps
    assert gym.spec("dexgym/Grasp-v0").max_episode_steps is None  # no registered step count
    env.reset(seed=0)
    n, truncated = 0, False
    while not truncated:  # stepping on after the object is dropped (terminated) to the time limit
        _, _, _, truncated, _ = env.step(env.action_space.sample())
        n += 1
    assert n == steps
    assert env.unwrapped.time_s == pytest.approx(3.0, abs=env.unwrapped.dt)


def test_episode_seconds_and_a_shorter_time_limit():
    env = gym.make("dexgym/HoldForce-v0", episode_seconds=1.0, disturbances=())
    assert env.spec.max_episode_steps == 25
    short = gym.make("dexgym/Grasp-v0", max_episode_steps=5)
    assert short.spec.max_episode_steps == 5
    with pytest.raises(ValueError, match="episode_seconds"):
        gym.make("dexgym/Grasp-v0", episode_seconds=0.01)


def test_grasp_expert_succeeds_at_another_frame_skip():
    from conftest import run_episode

    from dexgym.experts import make_expert

    env = gym.make("dexgym/Grasp-v0", frame_skip=10)
    info = run_episode(env, make_expert("grasp_qp", env), seed=0)
    assert info["is_success"] and env.unwrapped.time_s == pytest.approx(3.0)


# ---------------------------------------------------------------------- divergence is an event
HUGE_PULSE = {"wrench": {"count": 1, "force_n": 1e9, "window_s": (0.0, 0.001), "duration_s": 0.2}}


def test_divergence_is_flagged_and_truncates():
    env = gym.make("dexgym/HoldForce-v0", disturbances=HUGE_PULSE)
    obs, info = env.reset(seed=0)
    assert info["physics_diverged"] is False and info["physics_warning"] == ""
    flagged, action = None, info["settle_action"]
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(action)
        if info["physics_diverged"]:
            flagged = (terminated, truncated, info)
            break
    assert flagged is not None, "a 1e9 N pulse must diverge"
    terminated, truncated, info = flagged
    assert truncated and not terminated and not info["is_success"]
    assert "mjWARN_BADQACC" in info["physics_warning"]
    assert all(np.all(np.isfinite(v)) for v in obs.values()) and math.isfinite(reward)
    obs, info = env.reset(seed=1)  # a fresh episode starts clean
    assert not info["physics_diverged"]


def test_vector_env_flags_divergence_per_simulation():
    kw = {"disturbances": HUGE_PULSE, "quality_info": False}
    native = gym.make_vec("dexgym/HoldForce-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec("dexgym/HoldForce-v0", num_envs=2, vectorization_mode="sync", **kw)
    native.reset(seed=0)
    sync.reset(seed=0)
    seen = False
    for _ in range(3):
        a = np.zeros(native.action_space.shape, dtype=np.float32)
        _, rn, tn, trn, info_n = native.step(a)
        _, rs, ts, trs, info_s = sync.step(a)
        np.testing.assert_array_equal(info_n["physics_diverged"], info_s["physics_diverged"])
        np.testing.assert_array_equal(trn, trs)
        np.testing.assert_array_equal(tn, ts)
        np.testing.assert_array_equal(rn, rs)
        assert list(info_n["physics_warning"]) == list(info_s["physics_warning"])
        seen |= bool(info_n["physics_diverged"].any())
    assert seen
    native.close()
    sync.close()


# ---------------------------------------------------------------------- experts under sensor imperfections
FAST_EXPERTS = [r for r in fz.EXPERT_ROWS if r[0] != "sensitivity_planner"]


@pytest.mark.parametrize(("expert", "env_id", "kwargs"), FAST_EXPERTS)
@pytest.mark.parametrize(
    "tactile",
    [
        {"noise_std_n": 0.2},
        {"dead_fraction": 0.2, "latency_steps": 2},
        {"bits": 4, "full_scale_n": 2.0},  # coarse codes and saturation
        {"contact_threshold_n": 1.0},  # pads that report contact late
    ],
)
def test_experts_run_under_sensor_imperfections(expert, env_id, kwargs, tactile):
    result = fz.run_expert_episode(expert, env_id, {**kwargs, "max_episode_steps": 15}, tactile, seed=0)
    assert result["outcome"] == "ok", result.get("detail")
    assert result["statuses"]


@pytest.mark.parametrize("noise", [0.02, 0.05, 0.5])
def test_force_experts_under_noise_report_a_status(noise):
    """The issue's reproduction: grasp_qp raised 'normals must be non-zero vectors' at step 1 with noise."""
    result = fz.run_expert_episode("grasp_qp", "dexgym/Grasp-v0", {"max_episode_steps": 30}, {"noise_std_n": noise}, 1)
    assert result["outcome"] == "ok", result.get("detail")


def test_hold_force_reset_with_a_high_contact_threshold():
    env = gym.make("dexgym/HoldForce-v0", tactile={"contact_threshold_n": 100.0}, disturbances=())
    obs, info = env.reset(seed=0)  # the settle's expert closes on pads that never report contact
    assert np.all(np.isfinite(info["settle_action"]))


@pytest.mark.expensive
@pytest.mark.parametrize(("expert", "env_id", "kwargs"), fz.EXPERT_ROWS)
@pytest.mark.parametrize(("label", "tactile"), fz.IMPERFECTIONS)
def test_experts_full_episodes_under_imperfections(expert, env_id, kwargs, label, tactile):
    result = fz.run_expert_episode(expert, env_id, kwargs, tactile, seed=5)
    assert result["outcome"] == "ok", result.get("detail")
