"""ReachGrasp-v0: the arm-hand env's spec, its vision noise and control modes, the native vector env,
the demonstrations, the experts (nf_reach_grasp and its baselines) and a recorded dataset.

(``tests/test_envs.py`` gives the env, as every registered id, check_env, determinism, pickling, a
random rollout and make_vec.)"""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from conftest import run_episode
from gymnasium.vector import AutoresetMode

import dexgym  # noqa: F401 - registers the environments
from dexgym.arms.workspace import DEFAULT_LAYOUT, DEMO_REGION, region_contains
from dexgym.experts import make_expert

ENV = "dexgym/ReachGrasp-v0"


def test_spaces_and_start_state():
    wrapped = gym.make(ENV)
    env = wrapped.unwrapped
    obs, info = env.reset(seed=0)
    assert env.action_space.shape == (22,)
    keys = ["joint_pos", "joint_vel", "object_pos", "object_quat", "palm_pos", "palm_quat"]
    keys += ["tactile", "tactile_centroid", "tactile_total"]
    assert list(obs) == list(env.observation_space.spaces) == keys + ["time"]  # the space's (sorted) key order
    assert obs["joint_pos"].shape == (27,)
    assert wrapped.spec.max_episode_steps == env.max_episode_steps == 200
    assert region_contains(DEMO_REGION, env.object_pos)
    assert np.max(np.abs(env.arm_joint_pos - env.arm.home_pose)) <= DEFAULT_LAYOUT.start_noise_rad + 1e-12
    stand = env.data.mocap_pos[env.scene.stand_mocap]
    np.testing.assert_allclose(stand[:2], env.object_pos[:2])
    assert info["grasp_distance_m"] > 0.2 and not info["table_contact"] and not info["is_success"]


@pytest.mark.parametrize(
    ("kwargs", "names"),
    [
        ({"hand": "tendon3"}, ("hand", "tendon3", "dlr_hit2")),
        ({"arm": "ur5"}, ("arm", "ur5", "pa10")),
        ({"control": "impedance"}, ("control", "impedance", "velocity")),
        ({"workspace": (0.3, 0.9, -0.1, 0.1)}, ("workspace", "(0.3, 0.9, -0.1, 0.1)", "inside")),
        ({"object_pose_noise": (0.01,)}, ("object_pose_noise", "two non-negative")),
        ({"object_pos_noise_m": (0.0, 0.0, 0.0)}, ("object_pos_noise_m", "workspace")),
        ({"start_noise_rad": -1.0}, ("start_noise_rad", "-1.0")),
    ],
)
def test_bad_arguments_name_the_value(kwargs, names):
    with pytest.raises(ValueError) as err:
        gym.make(ENV, **kwargs)
    for n in names:
        assert n in str(err.value)


def test_palm_pose_observation_is_the_grasp_centre_site():
    env = gym.make(ENV).unwrapped
    obs, _ = env.reset(seed=4)
    for _ in range(3):
        obs, *_ = env.step(env.action_space.sample())
    site = env.scene.grasp_site
    np.testing.assert_allclose(obs["palm_pos"], env.data.site_xpos[site], atol=1e-12)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, env.data.site_xmat[site])
    assert abs(float(obs["palm_quat"] @ quat)) == pytest.approx(1.0, abs=1e-9)  # the same rotation (q or -q)
    assert env.observation_space["palm_pos"].contains(obs["palm_pos"])


def test_object_pose_reset_option_places_the_object():
    env = gym.make(ENV, object_pose_noise=(0.0, 0.0)).unwrapped
    obs, _ = env.reset(seed=0, options={"object_pose": (0.45, -0.2, 1.0)})
    np.testing.assert_allclose(env.object_pos[:2], (0.45, -0.2), atol=1e-3)
    with pytest.raises(ValueError, match="object_pose"):
        env.reset(seed=0, options={"object_pose": "x"})
    with pytest.raises(ValueError, match="reachable"):
        env.reset(seed=0, options={"object_pose": (0.0, 0.0, 0.0)})


def test_vision_noise_option():
    exact = gym.make(ENV, object_pose_noise=(0.0, 0.0)).unwrapped
    obs, _ = exact.reset(seed=3)
    np.testing.assert_array_equal(obs["object_pos"], exact.object_pos)
    noisy = gym.make(ENV, object_pose_noise=(0.01, 0.05)).unwrapped
    errors, angles = [], []
    obs, _ = noisy.reset(seed=3)
    for _ in range(40):
        errors.append(obs["object_pos"] - noisy.object_pos)
        dot = abs(float(obs["object_quat"] @ noisy.object_quat))
        angles.append(2 * np.arccos(min(1.0, dot)))
        obs, *_ = noisy.step(noisy.joint_targets_to_action(noisy.actuated_joint_pos()))
    std = np.std(np.array(errors), axis=0)
    assert np.all((std > 0.006) & (std < 0.014))  # 1 cm per axis
    assert 0.04 < np.mean(angles) < 0.15  # |N(0, 0.05^2 I_3)|: mean 0.08 rad


def test_zero_velocity_command_holds_the_arm():
    env = gym.make(ENV, control="velocity").unwrapped
    env.reset(seed=1)
    q0 = env.arm_joint_pos.copy()
    for _ in range(25):  # 1 s
        env.step(np.zeros(22))
    assert np.max(np.abs(env.arm_joint_pos - q0)) < 5e-3
    # a constant command moves a joint at that speed
    a = np.zeros(22)
    a[0] = 0.5
    env.step(a)
    env.step(a)
    q1 = env.arm_joint_pos.copy()
    env.step(a)
    assert (env.arm_joint_pos[0] - q1[0]) / env.dt == pytest.approx(0.5 * env.arm.velocity_limits[0], rel=0.15)


def _compare_native(n: int, steps: int, seed: int, autoreset_mode=AutoresetMode.NEXT_STEP, **kwargs) -> int:
    from test_vector import _assert_same, _policy

    native = gym.make_vec(
        ENV, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=autoreset_mode, **kwargs
    )
    sync = gym.make_vec(
        ENV, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": autoreset_mode}, **kwargs
    )
    from dexgym.vector.reach_grasp import ReachGraspVectorEnv

    assert isinstance(native.unwrapped, ReachGraspVectorEnv)
    _assert_same(native.reset(seed=seed), sync.reset(seed=seed), "reset")
    act = _policy(native.action_space, seed)
    dones = 0
    for k in range(steps):
        a = act(k)
        out_n, out_s = native.step(a), sync.step(a)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated", "info"), out_n, out_s, strict=True):
            _assert_same(x, y, f"step {k} {name}")
        dones += int(np.sum(out_n[2] | out_n[3]))
    return dones


@pytest.mark.parametrize(
    "kwargs", [{}, {"control": "velocity", "flat_obs": True}, {"control": "torque", "obs_mode": "tactile"}]
)
def test_native_vector_env_is_bit_identical(kwargs):
    assert _compare_native(3, 24, seed=2, max_episode_steps=9, **kwargs) >= 6  # with NEXT_STEP autoresets


def test_native_vector_env_same_step_autoreset_bit_identical():
    assert _compare_native(2, 14, seed=5, autoreset_mode=AutoresetMode.SAME_STEP, max_episode_steps=6) >= 2


def test_demonstration_is_human_like_and_ends_at_the_grasp():
    from dexgym.planner.demonstrations import DemoGenerator, DemoStyle, minimum_jerk
    from dexgym.planner.nf_models import generate_demonstrations

    demo = generate_demonstrations("cylinder", 1, seed=4)[0]
    env = gym.make(ENV).unwrapped
    gen = DemoGenerator(DEFAULT_LAYOUT, env.arm, env.hand.for_object("cylinder"))
    goal = DEFAULT_LAYOUT.palm_grasp_pose(gen.hand, env.obj, demo.object_pos_m, demo.object_yaw_rad)
    end = gen.kin.palm_pose(demo.q_arm[-1])
    assert np.linalg.norm(end[:3, 3] - goal[:3, 3]) < 1e-4
    assert np.max(demo.elbow_error_m) < 1e-3  # the robot elbow where the human's is (eq. 9.4, D = 0)
    # the approach: the last stretch runs along the fingers
    pre = gen.kin.palm_pose(demo.q_arm[demo.pregrasp_index])
    along = (end[:3, 3] - pre[:3, 3]) / np.linalg.norm(end[:3, 3] - pre[:3, 3])
    assert along @ goal[:3, 2] > 0.999
    # bell-shaped palm speed (minimum jerk): peak in the middle third, slow at both ends
    palm = np.array([gen.kin.palm_pose(q)[:3, 3] for q in demo.q_arm])
    speed = np.linalg.norm(np.diff(palm, axis=0), axis=1)
    assert len(speed) / 3 < np.argmax(speed) < 2 * len(speed) / 3
    assert speed[0] < 0.1 * speed.max() and speed[-1] < 0.1 * speed.max()
    # the aperture: the hand opens (to its open pose) before the pre-grasp, then closes a little
    closure = demo.theta_hand @ gen.synergy
    k_open = int(np.argmin(closure))
    assert 0 < k_open < demo.pregrasp_index
    assert closure[demo.pregrasp_index] > closure[k_open]
    assert minimum_jerk(0.5) == pytest.approx(0.5) and DemoStyle().duration_s > 1.0


@pytest.mark.parametrize("expert", ["nf_reach_grasp", "reach_grasp_linear", "reach_grasp_demo"])
def test_expert_reaches_grasps_and_lifts_the_cylinder(expert):
    env = gym.make(ENV, object="cylinder")
    ex = make_expert(expert, env)
    info = run_episode(env, ex, seed=11)
    assert info["is_success"] and info["lift_m"] >= 0.10 and not info["dropped"]
    assert info["expert_status"] in ("ok", "holding")


@pytest.mark.expensive
@pytest.mark.parametrize("obj", ["bottle", "sphere", "box"])
@pytest.mark.parametrize("control", ["position", "velocity"])
def test_nf_expert_every_object_and_control_mode(obj, control):
    env = gym.make(ENV, object=obj, control=control)
    ex = make_expert("nf_reach_grasp", env)
    assert sum(run_episode(env, ex, seed=s)["is_success"] for s in range(3)) >= 2


def test_nf_expert_velocity_mode_and_convergence_diagnostics():
    env = gym.make(ENV, object="cylinder", control="velocity")
    ex = make_expert("nf_reach_grasp", env)
    obs, info = env.reset(seed=12)
    ex.reset(12)
    phis = []
    while ex.phase in ("start", "reach"):
        obs, _, term, trunc, info = env.step(ex.act(obs, info))
        assert not (term or trunc)
        phis.append(ex.diagnostics["phi"])
    assert ex.phase == "approach" and phis[-1] < 1e-3
    assert np.all(np.diff(phis[5:]) <= 1e-9)  # phi decreases along the reach (once the goal has settled)


@pytest.mark.parametrize(("obs_mode", "status"), [("tactile", "no_vision"), ("state", "blind")])
def test_experts_degrade_without_vision_or_touch(obs_mode, status):
    env = gym.make(ENV, obs_mode=obs_mode)
    ex = make_expert("nf_reach_grasp", env)
    obs, info = env.reset(seed=0)
    ex.reset(0)
    seen = set()
    for _ in range(120):
        a = ex.act(obs, info)
        assert env.action_space.contains(a)
        obs, _, term, trunc, info = env.step(a)
        seen.add(info["expert_status"])
        if term or trunc:
            break
    assert status in seen


def test_expert_in_torque_mode_acts_validly_and_reports_its_phase():
    env = gym.make(ENV, control="torque")
    ex = make_expert("nf_reach_grasp", env)
    obs, info = env.reset(seed=0)
    ex.reset(0)
    for _ in range(60):
        a = ex.act(obs, info)
        assert env.action_space.contains(a)
        obs, _, term, trunc, info = env.step(a)
        assert ex.diagnostics["phase"] in ("reach", "approach", "grasp", "lift", "hold")
        assert info["expert_status"] == ex.diagnostics["status"]
        if term or trunc:
            break


@pytest.mark.parametrize("bad", [0.0, -0.01, float("nan"), float("inf")])
def test_expert_palm_tolerance_names_a_bad_value(bad):
    with pytest.raises(ValueError, match=f"palm_tol_m={bad!r}"):
        make_expert("nf_reach_grasp", gym.make(ENV), palm_tol_m=bad)


def test_expert_without_palm_tolerance_ends_the_reach_on_its_plan():
    """``palm_tol_m=None`` (the DAgger labeller): the reach ends when the reference converges, the task still done."""
    env = gym.make(ENV, object="cylinder")
    ex = make_expert("nf_reach_grasp", env, palm_tol_m=None)
    assert ex.palm_tol_m is None
    info = run_episode(env, ex, seed=11)
    assert info["is_success"] and not info["dropped"]


def test_expert_refuses_another_env():
    with pytest.raises(ValueError, match="solves"):
        make_expert("nf_reach_grasp", gym.make("dexgym/Grasp-v0"))


lerobot = pytest.importorskip("lerobot")


def test_demonstrations_recorded_with_collect(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from dexgym.collect import collect
    from dexgym.data import replay

    summary = collect(ENV, "reach_grasp_demo", 1, tmp_path / "demo", seed=3, progress=False)
    assert summary["episodes"] == 1
    ds = LeRobotDataset("dexgym/local", root=tmp_path / "demo", video_backend="pyav")
    frame = ds[0]
    assert tuple(frame["action"].shape) == (22,)
    pads = [k for k in frame if k.startswith("observation.tactile.")]  # one flat 4x4 pad per fingertip
    assert len(pads) == 5 and all(tuple(frame[k].shape) == (16,) for k in pads)
    assert replay(tmp_path / "demo", 0).ok(atol=1e-5)
