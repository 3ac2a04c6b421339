"""Every registered environment: Gymnasium/SB3 checkers, determinism, pickling, rollouts, bad input."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dexgym
from dexgym.envs import ENV_SPECS
from dexgym.envs.common import COMMON_INFO_KEYS

ENV_IDS = sorted(ENV_SPECS)
IN_HAND_IDS = ("dexgym/Translate-v0", "dexgym/Rotate-v0", "dexgym/TranslateRotate-v0")
#: every registered id with its default hand, plus the hands that change the spaces of Grasp/HoldForce
#: (``tendon3``: one screw actuator, a tangential tactile channel)
VARIANTS = [pytest.param(env_id, {}, id=env_id) for env_id in ENV_IDS] + [
    pytest.param(env_id, {"hand": "tendon3"}, id=f"{env_id}-tendon3")
    for env_id in ("dexgym/Grasp-v0", "dexgym/HoldForce-v0")
]
#: ids whose reset or step costs seconds (the in-hand start grasp is an NLP solve; the two-finger pads are fine):
#: the fast suite gives each of them Gymnasium's checker, the determinism test and a default-kwargs random
#: rollout; the repeats (SB3's checker, make_vec, the torque + tactile rollout) are ``expensive``.
SLOW_IDS = (*IN_HAND_IDS, "dexgym/TactileRegrasp-v0", "dexgym/TactileRotate-v0")


def variants_fast_except(slow: tuple[str, ...]) -> list:
    """:data:`VARIANTS`, those of the ids in ``slow`` marked ``expensive``."""
    return [
        pytest.param(*p.values, id=p.id, marks=[pytest.mark.expensive] if p.values[0] in slow else []) for p in VARIANTS
    ]


#: random-rollout cases: every variant with default kwargs, and in torque control with tactile observations
ROLLOUTS = [pytest.param(*p.values, {}, id=f"{p.id}-default") for p in VARIANTS] + [
    pytest.param(
        *p.values,
        {"control": "torque", "obs_mode": "tactile"},
        id=f"{p.id}-torque-tactile",
        marks=[pytest.mark.expensive] if p.values[0] in SLOW_IDS or p.values[1] else [],
    )
    for p in VARIANTS
]


def _unwrapped_check(env_id: str, **kwargs) -> gym.Env:
    return gym.make(env_id, disable_env_checker=True, **kwargs)


@pytest.mark.parametrize(("env_id", "variant"), VARIANTS)
def test_gymnasium_check_env(env_id, variant):
    env = gym.make(env_id, **variant)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize(("env_id", "variant"), variants_fast_except(IN_HAND_IDS))
def test_sb3_check_env(env_id, variant):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id, flat_obs=True, **variant)
    sb3_checker.check_env(env.unwrapped, warn=False)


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


def _flatten(obs) -> np.ndarray:
    return np.concatenate([np.ravel(obs[k]) for k in sorted(obs)]) if isinstance(obs, dict) else obs


@pytest.mark.parametrize(("env_id", "variant"), VARIANTS)
def test_same_seed_same_trajectory(env_id, variant):
    o1, r1 = _rollout(_unwrapped_check(env_id, **variant), seed=7, n=30)
    o2, r2 = _rollout(_unwrapped_check(env_id, **variant), seed=7, n=30)
    assert len(o1) == len(o2)
    for a, b in zip(o1, o2, strict=True):
        np.testing.assert_array_equal(_flatten(a), _flatten(b))
    assert r1 == r2
    o3, _ = _rollout(_unwrapped_check(env_id, **variant), seed=8, n=1)
    assert not np.array_equal(_flatten(o1[0]), _flatten(o3[0]))


@pytest.mark.parametrize(("env_id", "variant"), VARIANTS)
def test_pickle_round_trip(env_id, variant):
    env = _unwrapped_check(env_id, **variant)
    env.reset(seed=2)
    env.action_space.seed(2)
    for _ in range(3):
        env.step(env.action_space.sample())
    clone = pickle.loads(pickle.dumps(env))
    action = env.action_space.sample()
    a = env.step(action)
    b = clone.step(action)
    np.testing.assert_array_equal(_flatten(a[0]), _flatten(b[0]))
    assert a[1] == b[1]


@pytest.mark.parametrize(("env_id", "variant", "kwargs"), ROLLOUTS)
def test_random_rollout_no_nan_and_reward_terms(env_id, variant, kwargs):
    """500 random steps, resetting when an episode ends -- at most 3 resets for the in-hand ids, whose reset
    solves the start grasp (seconds each), and 10 for HoldForce, whose reset settles a grasp; random actions
    drop their objects within a few steps."""
    env = _unwrapped_check(env_id, **variant, **kwargs)
    obs, info = env.reset(seed=0)
    env.action_space.seed(0)
    steps, resets = 0, 0
    max_resets = 3 if env_id in IN_HAND_IDS else 10 if env_id == "dexgym/HoldForce-v0" else 10**6
    while steps < 500 and resets <= max_resets:
        obs, reward, term, trunc, info = env.step(env.action_space.sample())
        steps += 1
        flat = _flatten(obs)
        assert np.all(np.isfinite(flat)), f"NaN/inf in observation at step {steps}"
        assert env.observation_space.contains(obs)
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert terms, "reward terms missing from info"
        assert reward == sum(terms.values())  # exactly their sum
        missing = set(COMMON_INFO_KEYS) - set(info)  # the keys every env returns, defined once
        assert not missing, f"common info keys missing: {sorted(missing)}"
        n_tips = len(info["contact_normal_force"])
        assert info["slip"].shape == info["slip_speed"].shape == info["link_contact_force"].shape == (n_tips,)
        if term or trunc:
            obs, info = env.reset()
            resets += 1
    assert steps == 500 or resets > max_resets


@pytest.mark.parametrize(("env_id", "variant"), variants_fast_except(IN_HAND_IDS))
def test_make_vec(env_id, variant):
    envs = gym.make_vec(env_id, num_envs=2, **variant)
    obs, _ = envs.reset(seed=0)
    for _ in range(3):
        obs, rew, term, trunc, _ = envs.step(envs.action_space.sample())
    assert rew.shape == (2,)
    envs.close()


@pytest.mark.parametrize(("env_id", "variant"), VARIANTS)
def test_flat_obs_matches_dict(env_id, variant):
    e_dict = _unwrapped_check(env_id, **variant)
    e_flat = _unwrapped_check(env_id, flat_obs=True, **variant)
    od, _ = e_dict.reset(seed=4)
    of, _ = e_flat.reset(seed=4)
    space = e_dict.unwrapped.dict_observation_space
    np.testing.assert_array_equal(gym.spaces.flatten(space, od), of)
    assert e_flat.observation_space.contains(of)


def test_env_attributes():
    env = gym.make("dexgym/Grasp-v0")
    u = env.unwrapped
    assert u.dt == pytest.approx(0.04)
    assert u.model.nu == 15 and u.data.qpos.shape[0] == u.model.nq
    assert env.spec.max_episode_steps == u.max_episode_steps


@pytest.mark.parametrize(
    ("kwargs", "names"),
    [
        ({"hand": "shadow"}, ("hand", "shadow", "dlr_hit2")),
        ({"object": "teapot"}, ("object", "teapot", "cylinder")),
        ({"obs_mode": "pixels"}, ("obs_mode", "pixels", "state+tactile")),
        ({"control": "velocity"}, ("control", "velocity", "torque")),
        ({"friction": -0.1}, ("friction", "-0.1", "non-negative")),
        ({"frame_skip": 0}, ("frame_skip", "0", "positive")),
        ({"reward_weights": {"bogus": 1.0}}, ("reward_weights", "bogus", "reach")),
    ],
)
def test_bad_constructor_arguments(kwargs, names):
    with pytest.raises(ValueError) as err:
        gym.make("dexgym/Grasp-v0", **kwargs)
    for n in names:
        assert n in str(err.value)


def test_bad_actions_and_clipping():
    env = _unwrapped_check("dexgym/Grasp-v0")
    env.reset(seed=0)
    n = env.action_space.shape[0]
    with pytest.raises(ValueError, match=r"shape \(3,\).*expected \(15,\)"):
        env.step(np.zeros(3))
    bad = np.zeros(n)
    bad[4] = np.nan
    with pytest.raises(ValueError, match=r"non-finite.*index \[4\]"):
        env.step(bad)
    bad[4] = np.inf
    with pytest.raises(ValueError, match="non-finite"):
        env.step(bad)
    big = np.zeros(n)
    big[[0, 3]] = [2.0, -5.0]
    *_, info = env.step(big)
    assert info["action_clipped"] == 2
    *_, info = env.step(np.zeros(n))
    assert info["action_clipped"] == 0 and info["action_clipped_total"] == 2


def test_hold_force_bad_disturbance():
    with pytest.raises(ValueError, match="quake"):
        gym.make("dexgym/HoldForce-v0", disturbances=("quake",))
    with pytest.raises(ValueError, match="amplitude"):
        gym.make("dexgym/HoldForce-v0", disturbances={"carry": {"amplitud": 1}})


def test_import_does_not_import_torch():
    import subprocess
    import sys

    code = "import sys, dexgym, gymnasium as gym; gym.make('dexgym/Grasp-v0'); print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_version():
    assert dexgym.__version__


def test_state_observation_frames():
    """object_pos/quat are the object's pose in the palm frame (checked against MuJoCo's poses)."""
    import mujoco

    env = _unwrapped_check("dexgym/Grasp-v0")
    obs, _ = env.reset(seed=3)
    u = env.unwrapped
    d = u.data
    rot, pos = u.palm_pose[:3, :3], u.palm_pose[:3, 3]
    np.testing.assert_allclose(obs["object_pos"], rot.T @ (d.xpos[u.scene.object_body] - pos), atol=1e-12)
    palm_q = np.zeros(4)
    mujoco.mju_mat2Quat(palm_q, rot.ravel())
    rel = np.zeros(4)
    mujoco.mju_negQuat(palm_q, palm_q)
    mujoco.mju_mulQuat(rel, palm_q, d.xquat[u.scene.object_body])
    np.testing.assert_allclose(np.abs(obs["object_quat"] @ rel), 1.0, atol=1e-9)


def test_quality_info_keys_opt_in():
    env = _unwrapped_check("dexgym/HoldForce-v0", disturbances=[], quality_info=True)
    _, info = env.reset(seed=0)
    _, _, _, _, info = env.step(info["settle_action"])
    for key in ("force_closure", "epsilon", "epsilon_error_bound", "friction_margin"):
        assert key in info
    assert info["force_closure"] is True and info["epsilon"] > 0
    assert info["epsilon_error_bound"] >= 0
    # epsilon is the Ferrari-Canny epsilon of the 4-edge primitive wrenches of the fingertip contacts
    from dexgym.grasp.matrices import grasp_matrix
    from dexgym.grasp.quality import grasp_epsilon
    from dexgym.scene import TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH

    u = env.unwrapped
    slots = u.data.sensordata[u.scene.sensor_tip_contact].reshape(-1, TIP_CONTACT_WIDTH)
    used = (slots[:, 0] > np.tile(np.arange(TIP_CONTACT_SLOTS), u.scene.n_fingers)) & (slots[:, 1] > 0)
    s = slots[used]
    frames = np.stack([s[:, 7:10], s[:, 10:13], np.cross(s[:, 7:10], s[:, 10:13])], axis=1)
    g = grasp_matrix(s[:, 4:7], frames, u.data.xipos[u.scene.object_body])
    exact = grasp_epsilon(g, u.obj.friction, 4, u.obj.bounding_radius_m)
    assert exact - 1e-9 <= info["epsilon"] <= exact + info["epsilon_error_bound"] + 1e-9
    assert grasp_epsilon(g, u.obj.friction, 8, u.obj.bounding_radius_m) >= exact  # 4 edges: a subset of the 8
    quiet = _unwrapped_check("dexgym/HoldForce-v0", disturbances=[])  # off by default
    _, info = quiet.reset(seed=0)
    _, _, _, _, info = quiet.step(info["settle_action"])
    assert "epsilon" not in info


@pytest.mark.parametrize("obj", ["cylinder", "bottle", "sphere", "box"])
def test_every_object_builds_and_steps(obj):
    env = _unwrapped_check("dexgym/Grasp-v0", object=obj)
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape))


def test_per_object_grasp_offsets_move_only_that_object():
    import dataclasses

    from dexgym.hands import make_hand

    base = make_hand("four_finger")
    moved = dataclasses.replace(base, grasp_object_offsets_m={"box": (0.0, -0.01, 0.0)})
    assert moved.object_offset_m("box") == (0.0, -0.01, 0.0)
    assert moved.object_offset_m("sphere") == tuple(base.grasp_object_offset_m)
    kw = {"object_pos_noise_m": (0.0, 0.0, 0.0), "object_yaw_noise_rad": 0.0}
    for obj, shift in (("box", 0.01), ("sphere", 0.0)):
        a = _unwrapped_check("dexgym/Grasp-v0", hand=base, object=obj, **kw).unwrapped
        b = _unwrapped_check("dexgym/Grasp-v0", hand=moved, object=obj, **kw).unwrapped
        a.reset(seed=0)
        b.reset(seed=0)
        z = a.scene.object_qpos[2]
        # palm y is world z for the default mount: the box starts 1 cm lower, the sphere where it was
        assert a.data.qpos[z] - b.data.qpos[z] == pytest.approx(shift, abs=1e-9)
    with pytest.raises(ValueError, match="grasp_object_offsets_m"):
        dataclasses.replace(base, grasp_object_offsets_m={"box": (0.0, 1.0)})


def test_per_object_preshape_offsets_turn_only_that_objects_preshape():
    import dataclasses

    from dexgym.hands import make_hand

    base = make_hand("four_finger")
    offsets = {"index_aa": -0.1, "ring_aa": 0.05}
    hand = dataclasses.replace(base, grasp_preshape_offsets_rad={"box": offsets})
    names = base.joint_names
    boxed = hand.for_object("box")
    for joint, angle in offsets.items():
        i = names.index(joint)
        assert boxed.open_pose[i] == pytest.approx(base.open_pose[i] + angle)
        assert boxed.close_pose[i] == pytest.approx(base.close_pose[i] + angle)
    others = [i for i, n in enumerate(names) if n not in offsets]
    np.testing.assert_array_equal(boxed.open_pose[others], base.open_pose[others])
    np.testing.assert_array_equal(boxed.for_object("box").close_pose, boxed.close_pose)  # applied once
    assert hand.for_object("sphere") is hand
    # the grasping tasks preshape for their object; the in-hand tasks keep the hand's own poses
    box = gym.make("dexgym/HoldForce-v0", hand=hand, object="box").unwrapped
    np.testing.assert_array_equal(box.hand.open_pose, boxed.open_pose)
    sphere = gym.make("dexgym/Grasp-v0", hand=hand, object="sphere").unwrapped
    np.testing.assert_array_equal(sphere.hand.open_pose, base.open_pose)
    # (the in-hand tasks refuse the box: a hand with a sphere preshape shows they keep the hand's own poses)
    spherical = dataclasses.replace(base, grasp_preshape_offsets_rad={"sphere": offsets})
    inhand = gym.make("dexgym/Translate-v0", hand=spherical, object="sphere").unwrapped
    np.testing.assert_array_equal(inhand.hand.open_pose, base.open_pose)
    with pytest.raises(ValueError, match="unknown joint 'index_ab'"):
        dataclasses.replace(base, grasp_preshape_offsets_rad={"box": {"index_ab": 0.1}})
    with pytest.raises(ValueError, match="not finite"):
        dataclasses.replace(base, grasp_preshape_offsets_rad={"box": {"index_aa": float("nan")}})
