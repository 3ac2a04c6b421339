"""The datasets in the clients people use: LeRobot's env machinery and policies, Minari's reader."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lerobot")

from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

from dexgym.collect import collect  # noqa: E402
from dexgym.data import DatasetLayout, read_metadata  # noqa: E402

GRASP = {"max_episode_steps": 20}


@pytest.fixture(scope="module")
def grasp_dart(tmp_path_factory) -> Path:
    """Two short Grasp-v0 episodes with DART noise (so the expert's label and the executed action differ)."""
    root = tmp_path_factory.mktemp("lr") / "grasp"
    collect("dexgym/Grasp-v0", "grasp_qp", 2, root, seed=11, progress=False, env_kwargs=GRASP, action_noise=0.05)
    return root


def _lerobot_frames(root: Path) -> dict[str, np.ndarray]:
    hf = LeRobotDataset("dexgym/local", root=root, video_backend="pyav").hf_dataset.with_format("numpy")
    return {c: np.asarray(hf[c]) for c in hf.column_names if c != "task"}


def _check_minari_equals_lerobot(root: Path, dataset_id: str) -> None:
    import minari

    meta = read_metadata(root)
    layout = DatasetLayout.from_metadata(meta)
    frames = _lerobot_frames(root)
    mds = minari.load_dataset(dataset_id)
    assert mds.total_episodes == len(meta["episodes"])
    for k, ep in enumerate(mds.iterate_episodes()):
        rows = frames["episode_index"].ravel() == k
        n = int(rows.sum())
        assert len(ep.actions) == n and len(ep.rewards) == n
        # the observations before each step are the LeRobot frames, bit for bit (float32)
        for t in range(n):
            obs_t = {key: np.asarray(v[t]) for key, v in ep.observations.items()}
            for key, value in layout.observation_frame(obs_t).items():
                np.testing.assert_array_equal(value, frames[key][rows][t])
        assert len(next(iter(ep.observations.values()))) == n + 1  # Minari also keeps the final observation
        np.testing.assert_array_equal(np.asarray(ep.actions, dtype=np.float32), frames["sim.action"][rows])
        np.testing.assert_allclose(ep.rewards, frames["next.reward"][rows].ravel(), rtol=1e-6, atol=1e-6)
        assert bool(ep.terminations[-1] or ep.truncations[-1])
        # infos: reset's and every step's, the same keys; the expert's label beside the executed action
        assert len(ep.infos["is_success"]) == n + 1
        np.testing.assert_array_equal(np.asarray(ep.infos["expert_action"][1:]), frames["action"][rows])
        assert np.isnan(np.asarray(ep.infos["expert_action"][0])).all()
        assert float(ep.infos["reward_hold"][0]) == 0.0  # reward terms are 0.0 in reset's info
        assert ep.id == k
        assert int(next(iter(mds.storage.get_episode_metadata([k])))["seed"]) == meta["episodes"][k]["seed"]
    env = mds.recover_environment()
    assert env.spec.id == meta["env_id"]
    assert {**env.spec.kwargs, "max_episode_steps": env.spec.max_episode_steps} == {
        "max_episode_steps": env.spec.max_episode_steps,
        **meta["env_kwargs"],
    }
    obs, _ = env.reset(seed=meta["episodes"][0]["seed"])
    np.testing.assert_array_equal(
        layout.observation_frame(obs)["observation.state"], frames["observation.state"][0]
    )  # the recovered env starts the first episode again


def test_minari_round_trip(grasp_dart, tmp_path, monkeypatch):
    pytest.importorskip("minari")
    from dexgym.data import to_minari

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    out = to_minari(grasp_dart, "dexgym/grasp/test-v0")
    assert out.total_episodes == 2
    _check_minari_equals_lerobot(grasp_dart, "dexgym/grasp/test-v0")


def test_minari_export_survives_rl_zoo3s_time_limit_patch(grasp_dart, tmp_path, monkeypatch):
    """rl_zoo3 patches Gymnasium's TimeLimit on import to add ``info["TimeLimit.truncated"]`` on some steps only
    (a test that imports rl_zoo3 does it for the whole pytest process); Minari refuses infos whose keys change, so
    the export drops that key. Here the patch is imitated on every other step."""
    pytest.importorskip("minari")
    import gymnasium as gym

    from dexgym.data import to_minari

    step = gym.wrappers.TimeLimit.step

    def patched(self, action):
        obs, reward, terminated, truncated, info = step(self, action)
        if self._elapsed_steps % 2:
            info["TimeLimit.truncated"] = truncated and not terminated
        return obs, reward, terminated, truncated, info

    monkeypatch.setattr(gym.wrappers.TimeLimit, "step", patched)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    assert to_minari(grasp_dart, "dexgym/grasp/zoo-v0").total_episodes == 2
    _check_minari_equals_lerobot(grasp_dart, "dexgym/grasp/zoo-v0")


def test_minari_export_refuses_a_dataset_that_does_not_replay(grasp_dart, tmp_path, monkeypatch):
    pytest.importorskip("minari")
    import shutil

    from dexgym.data import to_minari

    bad = tmp_path / "bad"
    shutil.copytree(grasp_dart, bad)
    meta = json.loads((bad / "meta" / "dexgym.json").read_text())
    meta["env_kwargs"]["friction"] = 1.0  # another env than the one that recorded the episodes
    (bad / "meta" / "dexgym.json").write_text(json.dumps(meta))
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    with pytest.raises(ValueError, match="does not replay"):
        to_minari(bad, "dexgym/grasp/bad-v0")


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_minari_datacollector_records_infos_on_every_env(tmp_path, monkeypatch):
    """What failed before (pytree structure error): DataCollector(record_infos=True) with an expert acting."""
    minari = pytest.importorskip("minari")
    import gymnasium as gym

    import dexgym
    from dexgym.experts import make_expert

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    experts = {
        "dexgym/Grasp-v0": "grasp_qp",
        "dexgym/HoldForce-v0": "hold_qp",
        "dexgym/TactileRotate-v0": "tactile_two_finger",
    }
    for env_id in sorted(dexgym.ENV_SPECS):
        env = minari.DataCollector(gym.make(env_id, max_episode_steps=3), record_infos=True)
        expert = make_expert(experts[env_id], env) if env_id in experts else None
        obs, info = env.reset(seed=0)
        keys = set(info)
        for _ in range(3):
            action = expert.act(obs, info) if expert else env.action_space.sample()
            obs, _, term, trunc, info = env.step(action)
            assert set(info) == keys, (env_id, sorted(set(info) ^ keys))
            if term or trunc:
                break
        name = env_id.split("/")[1].removesuffix("-v0").lower()
        assert env.create_dataset(f"dexgym/{name}/dc-v0", algorithm_name="test").total_episodes == 1
        env.close()


def test_lerobot_env_matches_the_dataset_features(grasp_dart):
    from lerobot.envs import make_env

    from dexgym.data.lerobot_env import DexgymEnvConfig

    cfg = DexgymEnvConfig(task="Grasp-v0", dataset=str(grasp_dart), view_height=48)
    envs = make_env(cfg, n_envs=2, use_async_envs=False)
    env = envs["Grasp-v0"][0]
    try:
        obs, info = env.reset(seed=[11, 12])
        features = LeRobotDataset("dexgym/local", root=grasp_dart, video_backend="pyav").meta.features
        for key, ft in features.items():
            if key.startswith("observation."):
                assert tuple(obs[key].shape) == (2, *ft["shape"]), key
        assert obs["observation.images.view"].dtype == np.uint8
        frames = _lerobot_frames(grasp_dart)
        # seeded as in the dataset, the first observation is the first frame of the episode
        np.testing.assert_array_equal(obs["observation.state"][0], frames["observation.state"][0])
        names = [f.name for f in env.descriptor.features if f.name == "observation.state"]
        assert names and env.descriptor.fps == 25 and env.call("_max_episode_steps")[0] == 20
        obs, reward, term, trunc, info = env.step(np.zeros((2, 15), dtype=np.float32))
        assert reward.shape == (2,) and info["is_success"].shape == (2,)
    finally:
        env.close()


def _lerobot(cmd: str, args: list[str], tmp_path: Path) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name(cmd)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run([str(exe), *args], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=3000)


@pytest.mark.expensive
@pytest.mark.parametrize("policy", ["act", "diffusion"])
def test_lerobot_train_and_eval_run_out_of_the_box(grasp_dart, tmp_path, policy):
    """``lerobot-train`` on a collected dataset as written, then ``lerobot-eval`` in the dexgym env."""
    small = {
        "act": ["--policy.chunk_size=10", "--policy.n_action_steps=10", "--policy.dim_model=64",
                "--policy.dim_feedforward=128", "--policy.n_heads=2"],
        "diffusion": ["--policy.horizon=8", "--policy.n_action_steps=4", "--policy.down_dims=[32,64]",
                      "--policy.num_inference_steps=4"],
    }[policy]  # fmt: skip
    out = tmp_path / "train"
    train = _lerobot(
        "lerobot-train",
        [f"--policy.type={policy}", "--dataset.repo_id=dexgym/local", f"--dataset.root={grasp_dart}",
         "--policy.device=cpu", "--policy.push_to_hub=false", "--steps=4", "--batch_size=4", "--num_workers=0",
         "--save_freq=4", "--log_freq=2", "--trackio.enable=false", f"--output_dir={out}", *small],
        tmp_path,
    )  # fmt: skip
    assert train.returncode == 0, train.stderr[-4000:]
    model = out / "checkpoints" / "last" / "pretrained_model"
    cfg = json.loads((model / "config.json").read_text())
    assert set(cfg["output_features"]) == {"action"}  # sim.action and the diagnostics are not policy outputs
    assert "observation.environment_state" in cfg["input_features"]
    evaluation = _lerobot(
        "lerobot-eval",
        ["--env.discover_packages_path=dexgym.data", "--env.type=dexgym", "--env.task=Grasp-v0",
         f"--env.dataset={grasp_dart}", "--env.view_height=48", f"--policy.path={model}", "--policy.device=cpu",
         "--eval.n_episodes=2", "--eval.batch_size=2", "--eval.use_async_envs=false",
         f"--output_dir={tmp_path / 'eval'}"],
        tmp_path,
    )  # fmt: skip
    assert evaluation.returncode == 0, evaluation.stderr[-4000:]
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 2
    assert list((tmp_path / "eval" / "videos").rglob("*.mp4"))


@pytest.mark.expensive
def test_minari_export_of_50_grasp_episodes(tmp_path, monkeypatch):
    """The issue's target: a 50-episode Grasp-v0 export with infos loads back and equals the LeRobot frames."""
    pytest.importorskip("minari")
    from dexgym.data import to_minari

    root = tmp_path / "grasp50"
    collect("dexgym/Grasp-v0", "grasp_qp", 50, root, progress=False, num_envs=8)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    assert to_minari(root, "dexgym/grasp/grasp_qp-v0").total_episodes == 50
    _check_minari_equals_lerobot(root, "dexgym/grasp/grasp_qp-v0")
