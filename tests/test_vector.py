"""The native vector env (dexgym.vector): bit-identical to single envs, autoreset modes, SB3, experts, collection."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import dexgym  # noqa: F401 - registers the environments
from dexgym.vector import DexHandVectorEnv, GraspVectorEnv
from dexgym.vector.batched_physics import BatchedPhysicsVectorEnv
from dexgym.vector.tactile import BatchTactile

# Disturbances that all act within the first few steps (mass ramp, force pulses, carrying).
EARLY_DISTURBANCES = {
    "mass": {"start_s": (0.05, 0.1), "ramp_s": 0.1},
    "wrench": {"count": (2, 3), "window_s": (0.0, 0.2)},
    "carry": {},
}


def _assert_same(a, b, what: str) -> None:
    """Exact equality of nested observations / infos (dicts, object arrays, arrays, scalars)."""
    if isinstance(a, tuple) or isinstance(b, tuple):
        assert isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b), what
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{what}[{k}]")
        return
    if isinstance(a, dict) or isinstance(b, dict):
        assert isinstance(a, dict) and isinstance(b, dict), what
        assert set(a) == set(b), f"{what}: keys differ: {sorted(set(a) ^ set(b))}"
        for k in a:
            _assert_same(a[k], b[k], f"{what}.{k}")
        return
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype == object or b.dtype == object:
        assert a.shape == b.shape, what
        for i, (x, y) in enumerate(zip(a.ravel(), b.ravel(), strict=True)):
            if x is None or y is None:
                assert x is None and y is None, f"{what}[{i}]"
            else:
                _assert_same(x, y, f"{what}[{i}]")
        return
    np.testing.assert_array_equal(a, b, err_msg=what)


@pytest.fixture(params=["numpy-pads", "scalar-pads"])
def pads(request, monkeypatch):
    """Run a test with the pads read vectorised in numpy and with the scalar code per simulation (few envs)."""
    monkeypatch.setattr(BatchTactile, "scalar_below", 0 if request.param == "numpy-pads" else 10**6)
    return request.param


def _policy(space: gym.Space, seed: int):
    """Smooth random actions, a few components pushed past [-1, 1] (clipping is counted)."""
    rng = np.random.default_rng(seed)
    state = {"a": np.zeros(space.shape)}

    def act(k: int) -> np.ndarray:
        state["a"] = np.clip(state["a"] + rng.normal(0.0, 0.25, space.shape), -1.1, 1.1)
        return state["a"].astype(np.float32)

    return act


def _compare(
    env_id: str,
    n: int,
    steps: int,
    seed: int = 0,
    autoreset_mode=AutoresetMode.NEXT_STEP,
    native_kwargs: dict | None = None,
    **kwargs,
):
    """Step the native vector env (with ``native_kwargs``, e.g. its reset processes) and SyncVectorEnv side by side;
    everything must be equal. Returns #dones."""
    native = gym.make_vec(
        env_id,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        nthread=2,
        autoreset_mode=autoreset_mode,
        **(native_kwargs or {}),
        **kwargs,
    )
    sync = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": autoreset_mode}, **kwargs
    )
    assert isinstance(native.unwrapped, DexHandVectorEnv | BatchedPhysicsVectorEnv)
    assert native.metadata["autoreset_mode"] == autoreset_mode
    assert native.observation_space == sync.observation_space and native.action_space == sync.action_space
    obs_n, info_n = native.reset(seed=seed)
    obs_s, info_s = sync.reset(seed=seed)
    _assert_same(obs_n, obs_s, "reset obs")
    _assert_same(info_n, info_s, "reset info")
    assert native.observation_space.contains(obs_n)
    act = _policy(native.action_space, seed)
    dones = 0
    for k in range(steps):
        a = act(k)
        out_n, out_s = native.step(a), sync.step(a)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated", "info"), out_n, out_s, strict=True):
            _assert_same(x, y, f"step {k} {name}")
        dones += int(np.sum(out_n[2] | out_n[3]))
    native.close()
    sync.close()
    return dones


def test_grasp_position_dict_obs_bit_identical_with_autoresets(pads):
    # terminations (drops) and truncations (a short time limit) with NEXT_STEP autoresets; quality info on
    dones = _compare("dexgym/Grasp-v0", 3, 30, seed=3, max_episode_steps=9, quality_info=True)
    assert dones >= 6


def test_grasp_saturated_pads_bit_identical(pads):
    """Pads that saturate (a low full scale) under a closing hand: the native env summarises the clipped rows all
    at once, exactly as each scalar env summarises its own."""
    kw = {"tactile": {"full_scale_n": 0.05}}
    native = gym.make_vec("dexgym/Grasp-v0", num_envs=4, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec("dexgym/Grasp-v0", num_envs=4, vectorization_mode="sync", **kw)
    _assert_same(native.reset(seed=5), sync.reset(seed=5), "reset")
    rng = np.random.default_rng(5)
    saturated = 0
    for k in range(30):
        a = np.clip(0.8 + 0.2 * rng.standard_normal(native.action_space.shape), -1.0, 1.0).astype(np.float32)
        out_n, out_s = native.step(a), sync.step(a)
        _assert_same(out_n, out_s, f"step {k}")
        saturated += int((out_n[0]["tactile"].reshape(4, -1).max(axis=1) >= 0.05).sum())
    native.close()
    sync.close()
    assert saturated >= 10, f"only {saturated} saturated readings: the test does not reach the saturated path"


def test_grasp_torque_flat_obs_tactile_only_bit_identical(pads):
    dones = _compare(
        "dexgym/Grasp-v0", 3, 24, seed=11, control="torque", flat_obs=True, obs_mode="tactile", max_episode_steps=10
    )
    assert dones >= 3


@pytest.mark.parametrize(("control", "scalar_below"), [("position", 0), ("torque", 10**6)])
def test_hold_force_disturbed_bit_identical(control, scalar_below, monkeypatch):
    # mass ramp, force pulses and carrying all act within the episode; truncation then autoreset
    monkeypatch.setattr(BatchTactile, "scalar_below", scalar_below)  # numpy pads / scalar pads
    dones = _compare(
        "dexgym/HoldForce-v0",
        2,
        9,
        seed=5,
        control=control,
        quality_info=False,
        disturbances=EARLY_DISTURBANCES,
        max_episode_steps=7,
    )
    assert dones >= 2


def test_hold_force_tilt_then_turn_bit_identical():
    # the seed-003 schedule compressed into a few steps: a tilt ramp, then turn poses; the vector
    # env must turn gravity through the tilt as the single env does (it once skipped the tilt)
    turn = {"tilt_deg": -90.0, "tilt_s": 0.05, "tilt_axis_palm": (0.0, 0.0, 1.0), "axis_palm": (0.0, 1.0, 0.0)}
    turn |= {"angles_deg": (0.0, 20.0), "dwell_s": 0.04, "rate_deg_s": -20.0}
    _compare("dexgym/HoldForce-v0", 2, 8, seed=2, quality_info=False, disturbances={"turn": turn})


def test_grasp_full_episode_held_by_the_expert_bit_identical(pads):
    # support drop, the hold window, success at the end, then the autoreset
    from dexgym.vector.experts import BatchedExpert

    kw = {"quality_info": False}
    native = gym.make_vec("dexgym/Grasp-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec("dexgym/Grasp-v0", num_envs=2, vectorization_mode="sync", **kw)
    expert = BatchedExpert("grasp_qp", gym.make("dexgym/Grasp-v0", **kw), 2)
    expert.reset(seed=[0, 1])
    obs, info = native.reset(seed=0)
    _assert_same((obs, info), sync.reset(seed=0), "reset")
    successes = 0
    for k in range(77):
        a = expert.act(obs, info)
        out = native.step(a)
        _assert_same(out, sync.step(a), f"step {k}")
        obs, info = out[0], out[4]
        if k == 74:
            assert out[3].all() and info["support_removed"].all()
            successes = int(info["is_success"].sum())
    assert successes >= 1


def test_same_step_autoreset_bit_identical():
    dones = _compare(
        "dexgym/Grasp-v0",
        3,
        16,
        seed=2,
        autoreset_mode=AutoresetMode.SAME_STEP,
        quality_info=False,
        max_episode_steps=6,
    )
    assert dones >= 3


def test_disabled_autoreset_and_reset_mask():
    kw = {"quality_info": False, "max_episode_steps": 3}
    native = gym.make_vec(
        "dexgym/Grasp-v0", num_envs=3, vectorization_mode="vector_entry_point", autoreset_mode="disabled", **kw
    )
    sync = gym.make_vec(
        "dexgym/Grasp-v0",
        num_envs=3,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": AutoresetMode.DISABLED},
        **kw,
    )
    _assert_same(native.reset(seed=[4, 5, 6]), sync.reset(seed=[4, 5, 6]), "reset")
    w = native.unwrapped.worker  # hold the hand open: the episodes run into the time limit
    a = np.tile(w.ctrl_to_action(np.linalg.lstsq(w.scene.coupling, w.hand.open_pose, rcond=None)[0]), (3, 1))
    for _ in range(3):
        out_n, out_s = native.step(a), sync.step(a)
        _assert_same(out_n, out_s, "step")
    assert out_n[3].all() and not out_n[2].any()
    with pytest.raises(RuntimeError, match="DISABLED"):
        native.step(a)
    mask = np.array([True, False, True])
    _assert_same(
        native.reset(seed=[7, None, 8], options={"reset_mask": mask}),
        sync.reset(seed=[7, None, 8], options={"reset_mask": mask}),
        "masked reset",
    )
    with pytest.raises(RuntimeError, match=r"\[1\]"):  # env 1 still needs its reset
        native.step(a)


def test_thread_count_does_not_change_results():
    kw = {"quality_info": False, "flat_obs": True}
    outs = []
    for nthread in (1, 2):
        env = GraspVectorEnv(4, nthread=nthread, **kw)
        obs, _ = env.reset(seed=9)
        act = _policy(env.action_space, 9)
        for k in range(5):
            obs, reward, *_ = env.step(act(k))
        outs.append((obs, reward))
        assert env.batch.nthread == nthread
    _assert_same(outs[0], outs[1], "nthread 1 vs 2")


def test_tactile_sensor_model_per_simulation_matches(pads):
    # noise, quantisation, dead taxels and latency draw from each simulation's own generator; shear channel too
    tactile = {"noise_std_n": 0.02, "bits": 8, "dead_fraction": 0.1, "latency_steps": 1, "tangential": True}
    _compare("dexgym/Grasp-v0", 2, 8, seed=1, quality_info=False, tactile=tactile)


@pytest.mark.parametrize(
    ("hand", "obj"),
    [("four_finger", "box"), ("dlr_hit2", "sphere"), ("dlr_hit2", "bottle"), ("dlr_hit2_synergy", "cylinder")],
)
def test_other_hands_and_objects_bit_identical(hand, obj, pads):
    _compare("dexgym/Grasp-v0", 2, 8, seed=4, hand=hand, object=obj, quality_info=False, max_episode_steps=5)


def test_continued_random_streams_without_seed():
    # reset() without a seed continues each simulation's stream, as a single env
    kw = {"quality_info": False}
    native = gym.make_vec("dexgym/Grasp-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec("dexgym/Grasp-v0", num_envs=2, vectorization_mode="sync", **kw)
    native.reset(seed=21)
    sync.reset(seed=21)
    _assert_same(native.reset(), sync.reset(), "second reset without seed")


def test_invalid_arguments_raise_clear_errors():
    with pytest.raises(ValueError, match="num_envs=0"):
        GraspVectorEnv(0)
    with pytest.raises(ValueError, match="nthread=-1"):
        GraspVectorEnv(2, nthread=-1)
    with pytest.raises(ValueError, match="autoreset_mode='sometimes'.*next_step"):
        GraspVectorEnv(2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="max_episode_steps=0"):
        GraspVectorEnv(2, max_episode_steps=0)
    with pytest.raises(ValueError, match="control='speed'"):  # the single env's own validation
        GraspVectorEnv(2, control="speed")
    env = GraspVectorEnv(2, quality_info=False)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((2, 15)))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(15,\).*\(2, 15\)"):
        env.step(np.zeros(15))
    bad = np.zeros((2, 15))
    bad[1, 4] = np.nan
    with pytest.raises(ValueError, match=r"actions\[1\].*index \[4\]"):
        env.step(bad)
    with pytest.raises(ValueError, match="seed has 3 entries"):
        env.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": np.zeros(2, dtype=bool)})


def test_render_one_frame_per_simulation():
    env = GraspVectorEnv(2, quality_info=False, render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    env.step(np.zeros((2, 15)))
    frames = env.render()
    assert len(frames) == 2 and frames[0].ndim == 3 and frames[0].shape[1] == 64
    assert not np.array_equal(frames[0], np.zeros_like(frames[0]))


# ---------------------------------------------------------------------------------------- SB3
sb3 = pytest.importorskip("stable_baselines3")


@pytest.mark.parametrize(
    ("env_id", "kw"),
    [
        ("dexgym/Grasp-v0", {"flat_obs": True, "quality_info": False, "max_episode_steps": 8}),
        ("dexgym/TactileRotate-v0", {"flat_obs": True, "max_episode_steps": 8}),  # batched physics
    ],
)
def test_sb3_adapter_equals_dummy_vec_env(env_id, kw):
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from dexgym.vector.sb3 import NativeSb3VecEnv, make_sb3_vec_env

    native = make_sb3_vec_env(env_id, 3, seed=7, **kw)
    assert isinstance(native.venv, NativeSb3VecEnv)

    def thunk(i):
        def make():
            env = Monitor(gym.make(env_id, **kw), info_keywords=("is_success",))
            env.reset(seed=7 + i)
            return env

        return make

    dummy = DummyVecEnv([thunk(i) for i in range(3)])
    dummy.seed(7)
    np.testing.assert_array_equal(native.reset(), dummy.reset())
    act = _policy(gym.spaces.Box(-1, 1, (3, *native.action_space.shape)), 0)
    ends = 0
    for k in range(20):
        a = act(k)
        (o1, r1, d1, i1), (o2, r2, d2, i2) = native.step(a), dummy.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for x, y in zip(i1, i2, strict=True):
            assert set(x) == set(y)
            for key in x:
                if key == "episode":
                    assert x[key]["l"] == y[key]["l"] and x[key]["r"] == pytest.approx(y[key]["r"], abs=1e-4)
                else:
                    _assert_same(x[key], y[key], key)
        ends += int(d1.sum())
    assert ends >= 3
    assert native.get_attr("render_mode") == [None] * 3
    with pytest.raises(ValueError, match="set_attr"):
        native.set_attr("frame_skip", 10)
    native.close()


def test_ppo_learns_the_same_on_native_and_dummy_vec_env():
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from dexgym.vector.sb3 import make_sb3_vec_env

    kw = {"flat_obs": True, "quality_info": False, "max_episode_steps": 12}

    def thunk(i):
        def make():
            env = Monitor(gym.make("dexgym/Grasp-v0", **kw), info_keywords=("is_success",))
            env.reset(seed=i)
            return env

        return make

    params = []
    for venv in (make_sb3_vec_env("dexgym/Grasp-v0", 2, seed=0, **kw), DummyVecEnv([thunk(i) for i in range(2)])):
        model = PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=2, seed=0, device="cpu")
        model.learn(64)
        params.append(torch.nn.utils.parameters_to_vector(model.policy.parameters()).detach().numpy())
        venv.close()
    np.testing.assert_array_equal(params[0], params[1])


def test_make_sb3_vec_env_falls_back_without_a_native_entry_point(monkeypatch):
    from stable_baselines3.common.vec_env import DummyVecEnv

    import dexgym.vector.sb3 as vsb3

    monkeypatch.setattr(vsb3, "SubprocVecEnv", DummyVecEnv)  # no subprocesses in the test
    monkeypatch.setattr(gym.spec("dexgym/TactileRotate-v0"), "vector_entry_point", None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = vsb3.make_sb3_vec_env("dexgym/TactileRotate-v0", 2, seed=0)
    assert isinstance(env, DummyVecEnv)
    assert any("no native vector entry point" in str(w.message) for w in caught)
    env.close()
    with pytest.raises(ValueError, match="n_envs=0"):
        vsb3.make_sb3_vec_env("dexgym/Grasp-v0", 0)


def test_train_config_uses_native_vec_env():
    from agents.config import load_config
    from agents.sb3 import make_vec_env
    from dexgym.vector.sb3 import NativeSb3VecEnv

    cfg = load_config("configs/sb3/ppo_grasp.yaml", ["env.n_envs=2"])
    env = make_vec_env(cfg, 0)
    assert isinstance(env.venv, NativeSb3VecEnv) and env.venv.num_envs == 2
    assert env.observation_space.shape == gym.make(cfg.env.id, **cfg.env.kwargs).observation_space.shape
    env.close()


# ---------------------------------------------------------------------------------------- experts, collection
def test_batched_expert_acts_as_single_experts():
    from dexgym.experts import make_expert
    from dexgym.vector.experts import BatchedExpert

    n, kw = 2, {"quality_info": False}
    venv = gym.make_vec("dexgym/Grasp-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw)
    singles = [gym.make("dexgym/Grasp-v0", **kw) for _ in range(n)]
    batched = BatchedExpert("grasp_qp", gym.make("dexgym/Grasp-v0", **kw), n)
    experts = [make_expert("grasp_qp", e) for e in singles]
    assert batched.experts[0]._optimizers is batched.experts[1]._optimizers  # one solver build per size
    obs, info = venv.reset(seed=[3, 4])
    single_obs = [e.reset(seed=s)[0] for e, s in zip(singles, (3, 4), strict=True)]
    batched.reset(seed=[3, 4])
    for e, s in zip(experts, (3, 4), strict=True):
        e.reset(s)
    for _ in range(30):
        a = batched.act(obs, info)
        for i, (env, e) in enumerate(zip(singles, experts, strict=True)):
            np.testing.assert_array_equal(a[i], e.act(single_obs[i], {}))
            single_obs[i] = env.step(a[i])[0]
        obs, _, _, _, info = venv.step(a)
    assert any(d.get("status") == "ok" for d in batched.diagnostics)  # the QP ran


lerobot = pytest.importorskip("lerobot")


def test_collect_num_envs_equals_sequential_collection(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from dexgym.collect import collect, main
    from dexgym.data import read_metadata, replay

    kw = {"disturbances": []}
    one = collect("dexgym/HoldForce-v0", "hold_settle", 2, tmp_path / "one", seed=5, progress=False, env_kwargs=kw)
    many = collect(
        "dexgym/HoldForce-v0", "hold_settle", 2, tmp_path / "many", seed=5, progress=False, env_kwargs=kw, num_envs=2
    )
    assert one["episodes"] == many["episodes"] == 2 and many["attempts"] == 2
    meta_one, meta_many = read_metadata(tmp_path / "one"), read_metadata(tmp_path / "many")
    assert meta_one["env_kwargs"] == meta_many["env_kwargs"]
    assert sorted(e["seed"] for e in meta_many["episodes"]) == [5, 6]

    def by_seed(root):
        ds = LeRobotDataset("dexgym/local", root=root, video_backend="pyav")
        out: dict[int, list] = {}
        for i in range(ds.num_frames):
            f = ds[i]
            out.setdefault(int(f["episode_seed"]), []).append(
                np.concatenate([np.asarray(f[k]).ravel() for k in ("observation.state", "action", "sim.qpos")])
            )
        return {s: np.stack(v) for s, v in out.items()}

    a, b = by_seed(tmp_path / "one"), by_seed(tmp_path / "many")
    assert sorted(a) == sorted(b)
    for s in a:
        np.testing.assert_array_equal(a[s], b[s])
    assert replay(tmp_path / "many", 1).ok(atol=1e-5)
    # resuming with --num-envs tops up with fresh seeds
    args = ["--env", "dexgym/HoldForce-v0", "--expert", "hold_settle", "--episodes", "3", "--num-envs", "2"]
    args += ["--out", str(tmp_path / "many"), "--set", "disturbances=[]", "--seed", "5", "--no-progress"]
    assert main(args) == 0
    assert sorted(e["seed"] for e in read_metadata(tmp_path / "many")["episodes"]) == [5, 6, 7]


def test_collect_num_envs_on_a_batched_physics_id_equals_sequential_collection(tmp_path):
    """The two-finger expert reads its own env's state: with --num-envs each instance acts on its own sub-env."""
    from dexgym.collect import collect
    from dexgym.data import read_metadata

    kw = {"max_episode_steps": 40}
    one = collect("dexgym/TactileRotate-v0", "tactile_two_finger", 2, tmp_path / "one", seed=3, progress=False,
                  env_kwargs=kw)  # fmt: skip
    many = collect("dexgym/TactileRotate-v0", "tactile_two_finger", 2, tmp_path / "many", seed=3, progress=False,
                   env_kwargs=kw, num_envs=2)  # fmt: skip
    assert one["episodes"] == many["episodes"] == 2
    eps_one = {e["seed"]: e for e in read_metadata(tmp_path / "one")["episodes"]}
    eps_many = {e["seed"]: e for e in read_metadata(tmp_path / "many")["episodes"]}
    assert sorted(eps_one) == sorted(eps_many) == [3, 4]
    for seed, e in eps_one.items():
        assert e["length"] == eps_many[seed]["length"] and e["return"] == eps_many[seed]["return"], seed


# ---------------------------------------------------------------------- every id has a native vector path
@pytest.mark.parametrize(
    ("env_id", "n", "steps", "mode", "kwargs"),
    [
        ("dexgym/TactileRotate-v0", 3, 30, AutoresetMode.NEXT_STEP, {"max_episode_steps": 12}),
        ("dexgym/TactileRegrasp-v0", 2, 20, AutoresetMode.SAME_STEP, {"max_episode_steps": 7}),
        ("dexgym/TactileRotate-v0", 3, 24, AutoresetMode.NEXT_STEP, {"start_cache": 2, "max_episode_steps": 6}),
        ("dexgym/Translate-v0", 2, 10, AutoresetMode.NEXT_STEP, {"start_cache": 1, "max_episode_steps": 4}),
        pytest.param(
            "dexgym/Rotate-v0",
            2,
            8,
            AutoresetMode.SAME_STEP,
            {"start_cache": 1, "max_episode_steps": 4},
            marks=pytest.mark.expensive,
        ),
        pytest.param(
            "dexgym/TranslateRotate-v0",
            2,
            8,
            AutoresetMode.NEXT_STEP,
            {"start_cache": 1, "max_episode_steps": 4},
            marks=pytest.mark.expensive,
        ),
    ],
)
def test_in_hand_and_two_finger_vector_envs_are_bit_identical_to_sync(env_id, n, steps, mode, kwargs):
    """The in-hand ids (their task on arrays over N, dexgym.vector.tasks) and the two-finger ids (the tasks' own
    code, their physics in one mujoco.batch step): terminations, truncations and both autoreset modes included."""
    dones = _compare(env_id, n, steps, seed=3, autoreset_mode=mode, **kwargs)
    assert dones >= 2


def test_every_registered_id_has_a_native_vector_entry_point():
    ids = [i for i in gym.registry if i.startswith("dexgym/")]
    assert len(ids) == 8
    for env_id in ids:
        assert gym.spec(env_id).vector_entry_point, env_id


def test_batched_physics_refuses_bad_arguments():
    with pytest.raises(ValueError, match="num_envs=0"):
        gym.make_vec("dexgym/TactileRotate-v0", num_envs=0, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="nthread=-1"):
        gym.make_vec("dexgym/TactileRotate-v0", num_envs=2, vectorization_mode="vector_entry_point", nthread=-1)
    env = gym.make_vec("dexgym/TactileRotate-v0", num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=[1, 2, 3])
    env.close()


# ---------------------------------------------------------------- resets in worker processes (dexgym.vector.reset_pool)
def test_resets_in_worker_processes_bit_identical_next_step():
    """Several simulations reset in one call (the first here, the others in a worker process): the same episodes as
    SyncVectorEnv, with HoldForce's settle, tactile noise and dead taxels (the generator the env and its sensor share
    crosses the process boundary as one object) and NEXT_STEP autoresets of all rows at once."""
    kw = {"max_episode_steps": 5, "tactile": {"noise_std_n": 0.02, "dead_fraction": 0.1}}
    dones = _compare("dexgym/HoldForce-v0", 3, 12, seed=4, native_kwargs={"reset_workers": 1}, **kw)
    assert dones >= 6


def test_resets_in_worker_processes_bit_identical_same_step_and_quality():
    dones = _compare(
        "dexgym/Grasp-v0", 3, 14, seed=6, autoreset_mode=AutoresetMode.SAME_STEP,
        native_kwargs={"reset_workers": 2}, quality_info=True, max_episode_steps=4,
    )  # fmt: skip
    assert dones >= 6


def test_reset_workers_default_and_masked_reset():
    """HoldForce's costly reset gets worker processes by default where there are spare cores, Grasp's cheap one
    none; a masked reset with seeds through the workers equals the serial one; a bad count is refused."""
    from dexgym.vector.env import available_cpus

    hold = gym.make_vec("dexgym/HoldForce-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert hold.unwrapped.reset_workers == (max(available_cpus() - 1, 1) if available_cpus() > 1 else 0)
    hold.close()
    grasp = gym.make_vec("dexgym/Grasp-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert grasp.unwrapped.reset_workers == 0
    grasp.close()
    kw = {
        "num_envs": 4,
        "vectorization_mode": "vector_entry_point",
        "autoreset_mode": "disabled",
        "quality_info": False,
    }
    pooled = gym.make_vec("dexgym/Grasp-v0", reset_workers=1, **kw)
    serial = gym.make_vec("dexgym/Grasp-v0", reset_workers=0, **kw)
    _assert_same(pooled.reset(seed=3), serial.reset(seed=3), "reset")
    mask = np.array([True, False, True, True])
    options = {"reset_mask": mask}
    _assert_same(
        pooled.reset(seed=[9, None, None, 11], options=options),
        serial.reset(seed=[9, None, None, 11], options=options),
        "masked reset",
    )
    a = np.zeros((4, *pooled.single_action_space.shape), dtype=np.float32)
    _assert_same(pooled.step(a), serial.step(a), "step after the masked reset")
    pooled.close()
    serial.close()
    for bad in (-1, 1.5, "2"):
        with pytest.raises(ValueError, match="reset_workers"):
            gym.make_vec("dexgym/Grasp-v0", num_envs=2, vectorization_mode="vector_entry_point", reset_workers=bad)


def test_started_resets_are_dropped_by_an_explicit_reset():
    """Resets started at the end of a step for the next one (NEXT_STEP) are dropped when the caller resets
    explicitly instead: the same episodes as the serial path, before and after."""
    kw = {"num_envs": 3, "vectorization_mode": "vector_entry_point", "quality_info": False, "max_episode_steps": 3}
    pooled = gym.make_vec("dexgym/Grasp-v0", reset_workers=1, **kw)
    serial = gym.make_vec("dexgym/Grasp-v0", reset_workers=0, **kw)
    _assert_same(pooled.reset(seed=1), serial.reset(seed=1), "reset")
    act = _policy(pooled.action_space, 1)
    for k in range(3):  # every simulation ends by step 3: the pool's share of their next resets is started
        a = act(k)
        _assert_same(pooled.step(a), serial.step(a), f"step {k}")
    assert pooled.unwrapped._resets.prefetched
    _assert_same(pooled.reset(seed=[5, None, 7]), serial.reset(seed=[5, None, 7]), "explicit reset")
    assert not pooled.unwrapped._resets.prefetched
    for k in range(5):  # and through the next autoresets, which the pool makes
        a = act(k)
        _assert_same(pooled.step(a), serial.step(a), f"step {k} after")
    pooled.close()
    serial.close()


def test_two_finger_resets_in_worker_processes_bit_identical():
    """The two-finger envs reset in a worker hand back their whole state (a new unknown object: the env's own model
    changes): the same episodes as SyncVectorEnv through NEXT_STEP autoresets and an explicit seeded reset, and the
    sub-envs stay the objects an expert holds."""
    kw = {"max_episode_steps": 5}
    native = gym.make_vec("dexgym/TactileRotate-v0", num_envs=3, vectorization_mode="vector_entry_point",
                          reset_workers=1, **kw)  # fmt: skip
    sync = gym.make_vec("dexgym/TactileRotate-v0", num_envs=3, vectorization_mode="sync", **kw)
    envs = list(native.unwrapped.envs)
    _assert_same(native.reset(seed=2), sync.reset(seed=2), "reset")
    act = _policy(native.action_space, 2)
    for k in range(12):
        a = act(k)
        _assert_same(native.step(a), sync.step(a), f"step {k}")
    _assert_same(native.reset(seed=[8, None, 9]), sync.reset(seed=[8, None, 9]), "explicit reset")
    for k in range(6):
        a = act(k)
        _assert_same(native.step(a), sync.step(a), f"step {k} after")
    assert native.unwrapped.envs == envs and native.unwrapped.reset_workers == 1
    native.close()
    sync.close()


def test_reset_scheduler_shares_takes_back_and_drops():
    """The scheduler's bookkeeping with a fake pool: a call's rows are shared (every workers+1-th here), a started
    reset no worker has begun is taken back and made here, one a worker has finished is collected, and a drop cancels
    what was started."""
    from concurrent.futures import Future

    from dexgym.vector.reset_pool import ResetScheduler

    class FakePool:
        workers = 2

        def __init__(self):
            self.begin = True  # whether the "workers" run a job as soon as it is submitted
            self.futures = []

        def submit_many(self, jobs):
            out = []
            for i, seed in jobs:
                f = Future()
                if self.begin:
                    f.set_running_or_notify_cancel()
                    f.set_result(("done", i, seed))
                out.append(f)
            self.futures += out
            return out

    pool = FakePool()
    sched = ResetScheduler(
        pool, lambda i, seed, options: ("here", i, seed), lambda i, seed, options: (i, seed), lambda i, r: r
    )
    # one call of 5 rows: rows 0 and 3 here (every 3rd), 1, 2 and 4 in the pool
    out = sched.reset_rows([0, 1, 2, 3, 4], [10, 11, 12, 13, 14], None)
    assert out == [("here", 0, 10), ("done", 1, 11), ("done", 2, 12), ("here", 3, 13), ("done", 4, 14)]
    # NEXT_STEP: rows 5-7 end; the pool's share (6, 7) is started; 6 finishes in a worker, 7 has not begun
    pool.begin = False
    sched.prefetch([5, 6, 7])
    assert sorted(sched.prefetched) == [6, 7]
    f6, f7 = sched.prefetched[6], sched.prefetched[7]
    f6.set_running_or_notify_cancel()
    f6.set_result(("done", 6, None))
    out = sched.reset_rows([5, 6, 7], [None] * 3, None)
    assert out == [("here", 5, None), ("done", 6, None), ("here", 7, None)] and f7.cancelled()
    assert not sched.prefetched
    # a drop (an explicit reset came first) cancels what was started
    sched.prefetch([1, 2])
    started = sched.prefetched[2]
    sched.drop()
    assert not sched.prefetched and started.cancelled()
