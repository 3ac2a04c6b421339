"""train.py: BC and SB3 for tiny budgets in subprocesses; config validation fails early and clearly."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")
pytest.importorskip("lerobot")

from agents.config import ConfigError, load_config  # noqa: E402
from dexgym.collect import collect  # noqa: E402
from dexgym.evaluation import evaluate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _run(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "train.py"), *args], capture_output=True, text=True, cwd=ROOT)


@pytest.fixture(scope="module")
def demo_dataset(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("demos") / "hold"
    collect("dexgym/HoldForce-v0", "hold_settle", 3, root, progress=False, env_kwargs={"disturbances": []})
    return root


def test_bc_from_config(tmp_path, demo_dataset):
    cfg = yaml.safe_load((ROOT / "configs/bc/hold_force.yaml").read_text())
    cfg["dataset"] = str(demo_dataset)
    cfg["training"].update(epochs=3, output_dir=str(tmp_path / "bc"), only_success=False, val_fraction=0.34)
    cfg["eval"]["episodes"] = 1
    path = tmp_path / "bc.yaml"
    path.write_text(yaml.safe_dump(cfg))
    proc = _run([str(path)])
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = tmp_path / "bc"
    for name in ("policy.pt", "metrics.json", "config.yaml", "command.txt"):
        assert (out / name).exists(), name
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["episodes"] == 3 and "evaluation" in metrics
    assert metrics["val_frames"] > 0 and np.isfinite(metrics["final_val_mse"])
    # the checkpoint alone is enough to evaluate
    from agents.loading import load_policy

    policy, kwargs = load_policy(out / "policy.pt", "dexgym/HoldForce-v0")
    res = evaluate(policy, "dexgym/HoldForce-v0", 1, **kwargs)
    assert res.n_episodes == 1


def test_previous_actions_by_hand():
    from agents.bc import previous_actions

    a = np.arange(10, dtype=np.float32).reshape(5, 2)
    ep = np.array([0, 0, 0, 1, 1])
    expected = np.array([[0, 0], [0, 1], [2, 3], [0, 0], [6, 7]], dtype=np.float32)
    np.testing.assert_array_equal(previous_actions(a, ep), expected)


def test_several_datasets_concatenate_with_distinct_episodes(demo_dataset):
    from agents.bc import load_frames

    one = load_frames(demo_dataset, only_success=False)
    two = load_frames([demo_dataset, demo_dataset], only_success=False)
    n = len(one["action"])
    assert len(two["action"]) == 2 * n and len(two["episodes"]) == 2 * len(one["episodes"])
    assert len(np.unique(two["episode_index"])) == 2 * len(np.unique(one["episode_index"]))
    np.testing.assert_allclose(two["stats"]["mean"], one["policy_input"].mean(0), rtol=1e-5, atol=1e-7)


def _train_prev_action_bc(tmp_path: Path, dataset: Path, epochs: int, eval_episodes: int) -> Path:
    """A small HoldForce BC run with ``use_prev_action``; returns its checkpoint."""
    from agents.bc import run_bc

    cfg = yaml.safe_load((ROOT / "configs/bc/hold_force.yaml").read_text())
    cfg["dataset"] = str(dataset)
    cfg["model"]["use_prev_action"] = True
    cfg["training"].update(epochs=epochs, output_dir=str(tmp_path / "bc"), only_success=False, val_fraction=0.34)
    cfg["eval"]["episodes"] = eval_episodes
    path = tmp_path / "bc.yaml"
    path.write_text(yaml.safe_dump(cfg))
    run_bc(load_config(path), str(path), log=lambda *_: None)
    return tmp_path / "bc" / "policy.pt"


def test_bc_with_previous_action_feeds_back_its_own_action(tmp_path, demo_dataset):
    from agents.bc import load_bc_policy

    policy = load_bc_policy(_train_prev_action_bc(tmp_path, demo_dataset, epochs=2, eval_episodes=1))
    assert policy.use_prev_action and policy.net.n_state == policy.net.state_mean.numel()
    import gymnasium as gym

    env = gym.make(policy.env_id, **policy.env_kwargs)
    obs, _ = env.reset(seed=0)
    a0, state = policy.predict(obs, None, np.ones(1, dtype=bool))
    np.testing.assert_array_equal(state, a0)  # the state handed back is the action
    a_fed, _ = policy.predict(obs, state, np.zeros(1, dtype=bool))
    a_new, _ = policy.predict(obs, state, np.ones(1, dtype=bool))  # a new episode forgets it
    np.testing.assert_array_equal(a_new, a0)
    assert not np.array_equal(a_fed, a0)


@pytest.mark.parametrize("algo", ["ppo", pytest.param("sac", marks=pytest.mark.expensive)])  # sac: ~50 s
def test_sb3_from_config(tmp_path, algo, demo_dataset):
    overrides = [
        "training.total_timesteps=256",
        f"training.output_dir={tmp_path / algo}",
        "training.eval_every_steps=128",
        "training.eval_episodes=1",
        "training.progress_bar=false",
        "env.n_envs=1",
    ]
    if algo == "ppo":
        overrides += ["hyperparams.n_steps=128", "hyperparams.batch_size=64", "hyperparams.n_epochs=1"]
        overrides += [f"warm_start.dataset={demo_dataset}", "warm_start.bc_epochs=1"]
    else:
        overrides += ["hyperparams.learning_starts=64", "hyperparams.buffer_size=5000"]
        overrides += [f"warm_start.dataset={demo_dataset}", "warm_start.mode=replay_buffer"]
    cfg_file = "configs/sb3/ppo_hold_force.yaml" if algo == "ppo" else "configs/sb3/sac_hold_force.yaml"
    proc = _run([cfg_file, *[a for o in overrides for a in ("--set", o)]])
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = tmp_path / algo
    for name in ("model.zip", "metrics.json", "config.yaml", "command.txt"):
        assert (out / name).exists(), name
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["timesteps"] >= 256
    assert metrics["evaluations"], "the common evaluator never ran"
    from dexgym.data import read_metadata

    assert metrics["warm_start"]["demo_frames"] == sum(e["length"] for e in read_metadata(demo_dataset)["episodes"])
    assert list((out / "tb").rglob("events.out.tfevents*")), "no TensorBoard log"


def _write(tmp_path: Path, cfg: dict) -> Path:
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_config_unknown_key_names_key_and_file(tmp_path):
    cfg = yaml.safe_load((ROOT / "configs/sb3/ppo_grasp.yaml").read_text())
    cfg["training"]["total_timestep"] = 5
    path = _write(tmp_path, cfg)
    with pytest.raises(ConfigError, match=r"cfg\.yaml.*total_timestep.*training"):
        load_config(path)
    proc = _run([str(path)])
    assert proc.returncode == 2 and "total_timestep" in proc.stderr and "cfg.yaml" in proc.stderr


def test_config_wrong_type_and_bad_hyperparam(tmp_path):
    cfg = yaml.safe_load((ROOT / "configs/sb3/ppo_grasp.yaml").read_text())
    cfg["training"]["total_timesteps"] = "lots"
    with pytest.raises(ConfigError, match=r"training\.total_timesteps.*integer.*'lots'"):
        load_config(_write(tmp_path, cfg))
    cfg = yaml.safe_load((ROOT / "configs/sb3/ppo_grasp.yaml").read_text())
    cfg["hyperparams"]["n_step"] = 128
    with pytest.raises(ConfigError, match=r"n_step.*hyperparams.*PPO"):
        load_config(_write(tmp_path, cfg))
    with pytest.raises(ConfigError, match="replay_buffer"):
        load_config(ROOT / "configs/sb3/ppo_grasp.yaml", ["warm_start.dataset=x", "warm_start.mode=replay_buffer"])


@pytest.mark.parametrize("path", sorted(str(p.relative_to(ROOT)) for p in (ROOT / "configs" / "sb3").glob("*.yaml")))
def test_shipped_sb3_configs_are_valid(path):
    cfg = load_config(ROOT / path)
    assert cfg.kind == "sb3"


def test_force_net_learns_the_optimiser_on_a_small_set(tmp_path):
    from agents.force_net import generate_patterns, time_inference, train_force_net

    patterns = generate_patterns(episodes=5, seed=0)
    assert patterns.inputs.shape[1] == 18 and patterns.outputs.shape[1] == 12
    assert len(patterns.inputs) > 100
    net, metrics = train_force_net(patterns, max_iter=200, log=lambda *a: None)
    assert metrics["test_rel_force_error_mean"] < 0.5  # learns something even from 3 episodes
    timing = time_inference(net, patterns.inputs, repeats=50)
    assert timing["batch1000_per_pattern_s"] < timing["single_torch_s"]


def test_force_net_config_runs(tmp_path):
    proc = _run(["configs/force_net/seed000.yaml", "--set", "episodes=5", "--set", "max_iter=60",
                 "--set", f"output_dir={tmp_path / 'fn'}"])  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    metrics = json.loads((tmp_path / "fn" / "metrics.json").read_text())
    assert metrics["optimizer_solve_median_s"] > 0 and "speedup_single_numpy" in metrics


def test_dagger_collection_executes_the_learner_and_records_expert_labels(tmp_path, demo_dataset):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from agents.bc import load_bc_policy
    from dexgym.data import read_metadata, replay

    ckpt = _train_prev_action_bc(tmp_path, demo_dataset, epochs=1, eval_episodes=0)
    root = tmp_path / "dagger"
    kw = {"disturbances": [], "max_episode_steps": 15}
    collect("dexgym/HoldForce-v0", "hold_settle", 1, root, seed=4, progress=False, env_kwargs=kw, executor=ckpt)
    hf = LeRobotDataset("dexgym/local", root=root, video_backend="pyav").hf_dataset.with_format("numpy")
    executed, label = np.asarray(hf["sim.action"]), np.asarray(hf["action"])
    # The learner's actions, fed back its own previous action, are what the env executed.
    import gymnasium as gym

    policy = load_bc_policy(ckpt)
    env = gym.make("dexgym/HoldForce-v0", **kw)
    obs, _ = env.reset(seed=4)
    state, start = None, np.ones(1, dtype=bool)
    for t in range(3):
        a, state = policy.predict(obs, state, start)
        start = np.zeros(1, dtype=bool)
        np.testing.assert_allclose(executed[t], a, atol=1e-6)
        obs, *_ = env.step(a)
    assert not np.allclose(executed, label)  # the labels are the expert's, not the learner's
    assert read_metadata(root)["policy_config"]["executor"] == str(ckpt)
    assert replay(root, 0).ok(atol=1e-5)


def _bad_sb3(tmp_path: Path, dataset: Path, change: str) -> list[str]:
    out = tmp_path / "run"
    sets = {
        "id": ["env.id=dexgym/Nope-v0"],
        "kwargs": ["env.kwargs={frictoin: 0.3}"],
        "eval_kwargs": ["env.eval_kwargs={friction: -1}"],
        "n_steps": ["hyperparams.n_steps=many"],
        "gamma": ["hyperparams.gamma=1.5"],
        "lr_nan": ["hyperparams.learning_rate=.nan"],
        "warm_missing": [f"warm_start.dataset={tmp_path / 'missing'}"],
        "warm_foreign": [f"warm_start.dataset={tmp_path}"],
        "warm_other_env": [f"warm_start.dataset={dataset}"],  # a HoldForce dataset for a Grasp run
        "device": ["training.device=cuda:7"],
        "target": ["training.target_success_rate=2"],
        "unclosed": ["hyperparams=[unclosed"],
    }[change]
    return ["configs/sb3/ppo_grasp.yaml", "--set", f"training.output_dir={out}", *_sets(sets)]


def _bad_bc(tmp_path: Path, dataset: Path, change: str) -> list[str]:
    out = tmp_path / "run"
    sets = {
        "lr_nan": [f"dataset={dataset}", "training.lr=.nan"],
        "dropout": [f"dataset={dataset}", "model.dropout=1.5"],
        "not_dataset": [f"dataset={tmp_path}"],
        "env": [f"dataset={dataset}", "env={friction: -1}"],
        "val_empty": [f"dataset={dataset}", "training.val_fraction=0.1"],  # 3 episodes: 0.3 rounds to 0
        "val_all": [f"dataset={dataset}", "training.val_fraction=0.9"],
        "unclosed": ["dataset=[unclosed"],
    }[change]
    return ["configs/bc/hold_force.yaml", "--set", f"training.output_dir={out}", *_sets(sets)]


def _sets(items: list[str]) -> list[str]:
    return [a for item in items for a in ("--set", item)]


BAD_SB3 = ["id", "kwargs", "eval_kwargs", "n_steps", "gamma", "lr_nan", "warm_missing", "warm_foreign",
           "warm_other_env", "device", "target", "unclosed"]  # fmt: skip
BAD_BC = ["lr_nan", "dropout", "not_dataset", "env", "val_empty", "val_all", "unclosed"]


@pytest.mark.parametrize(("kind", "change"), [("sb3", c) for c in BAD_SB3] + [("bc", c) for c in BAD_BC])
def test_bad_configs_fail_before_anything_is_written(tmp_path, demo_dataset, kind, change, capsys):
    import train

    (tmp_path / "notes.txt").write_text("not a dataset")
    args = (_bad_sb3 if kind == "sb3" else _bad_bc)(tmp_path, demo_dataset, change)
    assert train.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and len(err.splitlines()) == 1, err  # one line, no traceback
    assert not (tmp_path / "run").exists()


def test_bc_checkpoint_loads_with_weights_only_and_refuses_pickled_code(tmp_path, demo_dataset):
    import torch

    from agents.bc import load_bc_policy

    ckpt = _train_prev_action_bc(tmp_path, demo_dataset, epochs=1, eval_episodes=0)
    plain = torch.load(ckpt, map_location="cpu", weights_only=True)  # tensors and plain data only
    assert plain["format"] == "dexgym-bc-v3" and isinstance(plain["env_kwargs"], dict)
    evil = tmp_path / "evil.pt"
    torch.save({**plain, "payload": _Payload(tmp_path / "pwned")}, evil)
    with pytest.raises(ValueError, match="refused"):
        load_bc_policy(evil)
    assert not (tmp_path / "pwned").exists()
    torch.save({"format": "something else"}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a dexgym BC checkpoint"):
        load_bc_policy(tmp_path / "other.pt")


class _Payload:
    """An object whose unpickling would run code (here: create a file)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (Path.touch, (self.path,))


def test_evaluate_any_sb3_zip_with_algo(tmp_path):
    """A PPO model trained outside train.py (no config.yaml beside it), as rl_zoo3 leaves one."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    from agents.loading import load_policy

    env = gym.make("dexgym/HoldForce-v0", disturbances=[], max_episode_steps=8)
    model = PPO("MultiInputPolicy", env, n_steps=16, batch_size=16, n_epochs=1, seed=0)
    model.learn(16)
    model.save(tmp_path / "zoo_model.zip")
    with pytest.raises(ValueError, match="pass --algo"):
        load_policy(tmp_path / "zoo_model.zip", "dexgym/HoldForce-v0")
    with pytest.raises(ValueError, match="not an SB3 algorithm"):
        load_policy(tmp_path / "zoo_model.zip", "dexgym/HoldForce-v0", algo="nope")
    policy, kwargs = load_policy(tmp_path / "zoo_model.zip", "dexgym/HoldForce-v0", algo="ppo")
    assert kwargs == {}
    res = evaluate(policy, "dexgym/HoldForce-v0", 1, disturbances=[], max_episode_steps=8)
    assert res.n_episodes == 1
    with pytest.raises(ValueError, match="flat_obs"):  # a Dict-observation model on flat observations
        evaluate(policy, "dexgym/HoldForce-v0", 1, disturbances=[], max_episode_steps=8, flat_obs=True)


@pytest.mark.expensive
def test_rl_zoo3_trains_with_the_shipped_config(tmp_path):
    pytest.importorskip("rl_zoo3")
    args = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "dexgym/Grasp-v0", "--gym-packages",
            "dexgym", "--conf-file", str(ROOT / "configs/zoo/ppo.yml"), "-n", "512", "--log-folder",
            str(tmp_path / "logs"), "--eval-freq", "-1", "--hyperparams", "n_steps:256", "batch_size:64"]  # fmt: skip
    proc = subprocess.run(args, capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (model,) = (tmp_path / "logs" / "ppo").glob("dexgym-Grasp-v0_*/dexgym-Grasp-v0.zip")
    from agents.loading import load_policy

    policy, _ = load_policy(model, "dexgym/Grasp-v0", algo="ppo")
    assert evaluate(policy, "dexgym/Grasp-v0", 1, quality_info=False).n_episodes == 1


def test_posture_action_map_commands_the_observed_joint_angles():
    import gymnasium as gym

    env = gym.make("dexgym/Grasp-v0")
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    matrix, offset = u.posture_action_map()
    q = obs["joint_pos"]
    action = matrix @ q + offset
    # by hand: the servo targets of that action are the actuated angles theta of q = C theta
    np.testing.assert_allclose(u.action_to_ctrl(action), np.linalg.lstsq(u.scene.coupling, q, rcond=None)[0], atol=1e-6)
    np.testing.assert_allclose(u.scene.coupling @ u.action_to_ctrl(action), q, atol=1e-6)
    torque = gym.make("dexgym/Grasp-v0", control="torque")
    with pytest.raises(ValueError, match="needs control='position', not 'torque'"):
        torque.unwrapped.posture_action_map()


def test_bc_posture_relative_mean_std_head_adds_its_output_to_the_posture_action(tmp_path, demo_dataset):
    import gymnasium as gym
    import torch

    from agents.bc import load_bc_policy, run_bc

    cfg = yaml.safe_load((ROOT / "configs/bc/hold_force.yaml").read_text())
    cfg["dataset"] = str(demo_dataset)
    cfg["model"].update(action_head="mean_std", action_reference="joint_pos")
    cfg["training"].update(epochs=2, output_dir=str(tmp_path / "bc"), only_success=False, val_fraction=0.34)
    cfg["eval"]["episodes"] = 0
    path = tmp_path / "bc.yaml"
    path.write_text(yaml.safe_dump(cfg))
    run_bc(load_config(path), str(path), log=lambda *_: None)
    policy = load_bc_policy(tmp_path / "bc" / "policy.pt")
    env = gym.make(policy.env_id, **policy.env_kwargs)
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs, None, np.ones(1, dtype=bool))
    matrix, offset = env.unwrapped.posture_action_map()
    with torch.no_grad():
        s, t = policy._features(obs)
        lead = policy.net(s, t)[0].numpy()
    np.testing.assert_allclose(action, np.clip(matrix @ obs["joint_pos"] + offset + lead, -1, 1), atol=1e-5)
    # the head's statistics are the labels' (posture-relative, over the training frames), not the identity
    assert policy.net.action_head == "mean_std" and not torch.allclose(policy.net.action_std, torch.ones(1))


def test_bc_config_refuses_a_posture_reference_outside_position_control(tmp_path, demo_dataset):
    import train

    cfg = yaml.safe_load((ROOT / "configs/bc/hold_force.yaml").read_text())
    cfg["dataset"] = str(demo_dataset)
    cfg["model"]["action_reference"] = "joint_pos"
    cfg["env"] = {"control": "torque"}
    cfg["training"]["output_dir"] = str(tmp_path / "run")
    path = tmp_path / "bc.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert train.main([str(path)]) == 2
    cfg.pop("env")
    cfg["model"] = {"action_head": "softmax"}
    path.write_text(yaml.safe_dump(cfg))
    assert train.main([str(path)]) == 2
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("env_id", "kwargs", "first"),
    [
        ("dexgym/ReachGrasp-v0", {}, "act.arm_s1"),
        ("dexgym/Grasp-v0", {"hand": "dlr_hit2_synergy"}, "synergy.0"),
        ("dexgym/Grasp-v0", {}, None),
    ],
)
def test_action_names_match_the_action_shape(env_id, kwargs, first):
    """LeRobot refuses a dataset or env whose action names do not match the action's shape (ReachGrasp had the
    hand's 15 names for its 22 actions, a synergy hand its actuators' for 4 synergies)."""
    import gymnasium as gym

    from dexgym.data.features import action_names, lerobot_features

    env = gym.make(env_id, **kwargs)
    names = action_names(env)
    assert len(names) == env.action_space.shape[0] == len(set(names))
    assert lerobot_features(env)["action"]["names"] == names
    if first is not None:
        assert names[0] == first
