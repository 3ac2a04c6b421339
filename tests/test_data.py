"""Datasets: collect -> LeRobot's own reader -> replay; the layout and its statistics; refusing foreign folders."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lerobot")

from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

from dexgym.collect import collect, main  # noqa: E402
from dexgym.data import DatasetLayout, read_metadata, recover, replay, tactile_point_sets, taxel_grid  # noqa: E402
from dexgym.evaluation import evaluate, wilson_interval  # noqa: E402

FINGERS = ["thumb", "index", "middle", "ring", "pinky"]


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("data") / "hold"
    summary = collect(
        "dexgym/HoldForce-v0", "hold_settle", 2, root, seed=5, progress=False, env_kwargs={"disturbances": []}
    )
    assert summary["episodes"] == 2
    return root


def test_collect_load_and_metadata(small_dataset):
    ds = LeRobotDataset("dexgym/local", root=small_dataset, video_backend="pyav")
    assert ds.num_episodes == 2
    meta = read_metadata(small_dataset)
    lengths = [e["length"] for e in meta["episodes"]]
    assert ds.num_frames == sum(lengths) and min(lengths) > 10
    frame = ds[3]
    lay = meta["observation_layout"]
    # joints and the pads' totals and centroids are the robot's state; clock, goal and object the environment's
    assert lay["state_keys"] == ["joint_pos", "joint_vel", "tactile_total", "tactile_centroid"]
    assert lay["environment_state_keys"] == ["time", "goal", "object_pos", "object_quat", "object_vel"]
    assert frame["observation.state"].shape == (20 + 20 + 5 + 15,) == (len(lay["state_names"]),)
    assert frame["observation.environment_state"].shape == (1 + 1 + 3 + 4 + 6,)
    for f in FINGERS:
        assert tuple(frame[f"observation.tactile.{f}"].shape) == (16,)
    assert "observation.tactile" not in frame
    assert frame["action"].shape[0] == 15 and frame["sim.action"].shape[0] == 15
    assert "hold" in frame["task"].lower()
    assert meta["env_id"] == "dexgym/HoldForce-v0" and meta["policy"] == "hold_settle"
    assert [e["seed"] for e in meta["episodes"]] == [5, 6]
    assert meta["dexgym_version"] and meta["layout"] == 2
    # only `action` is an action feature for LeRobot's policies; the executed action and diagnostics are not
    from lerobot.utils.feature_utils import dataset_to_policy_features

    kinds = {k: ft.type.name for k, ft in dataset_to_policy_features(ds.meta.features).items()}
    assert [k for k, t in kinds.items() if t == "ACTION"] == ["action"]
    assert kinds["observation.environment_state"] == "ENV" and kinds["observation.state"] == "STATE"


def test_stats_are_per_taxel_and_match_the_frames(small_dataset):
    ds = LeRobotDataset("dexgym/local", root=small_dataset, video_backend="pyav")
    hf = ds.hf_dataset.with_format("numpy")
    for f in FINGERS:
        key = f"observation.tactile.{f}"
        stats = ds.meta.stats[key]
        assert np.asarray(stats["mean"]).shape == (16,) and np.asarray(stats["std"]).shape == (16,)
        col = np.asarray(hf[key], dtype=np.float64)
        np.testing.assert_allclose(np.asarray(stats["mean"]), col.mean(axis=0), rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose(np.asarray(stats["max"]), col.max(axis=0), rtol=1e-5, atol=1e-7)
    state = np.asarray(hf["observation.state"], dtype=np.float64)
    np.testing.assert_allclose(np.asarray(ds.meta.stats["observation.state"]["mean"]), state.mean(0), atol=1e-5)


def test_delta_timestamps_action_chunks(small_dataset):
    """LeRobot's DataLoader with 10-step action chunks over the dataset (what ACT trains on)."""
    import torch

    fps = read_metadata(small_dataset)["fps"]
    ds = LeRobotDataset(
        "dexgym/local",
        root=small_dataset,
        video_backend="pyav",
        delta_timestamps={"action": [t / fps for t in range(10)]},
    )
    batch = next(iter(torch.utils.data.DataLoader(ds, batch_size=4, shuffle=False)))
    assert tuple(batch["action"].shape) == (4, 10, 15) and tuple(batch["observation.state"].shape) == (4, 60)
    np.testing.assert_allclose(batch["action"][0, 1].numpy(), ds[1]["action"][0].numpy())  # chunk of frame 0, step 1


def test_layout_round_trips_the_observation():
    import gymnasium as gym

    env = gym.make("dexgym/Grasp-v0")
    obs, _ = env.reset(seed=3)
    lay = DatasetLayout.from_env(env)
    frame = lay.observation_frame(obs)
    back = lay.observation_dict({k: v[None] for k, v in frame.items()})
    assert sorted(back) == sorted(obs)
    for k in obs:
        np.testing.assert_allclose(back[k][0], obs[k], rtol=1e-6, atol=1e-7)
    assert DatasetLayout.from_metadata({"layout": 2, "observation_layout": lay.to_metadata()}) == lay
    with pytest.raises(ValueError, match="layout 1 is not supported"):
        DatasetLayout.from_metadata({"observation_layout": lay.to_metadata()})


def test_two_finger_layout():
    import gymnasium as gym

    env = gym.make("dexgym/TactileRotate-v0")
    lay = DatasetLayout.from_env(env)
    assert lay.state_keys == ("joint_pos",) and lay.env_state_keys == ("goal",)
    feats = lay.observation_features()
    assert feats["observation.tactile.f1"]["shape"] == (13 * 6,) and "observation.tactile.f3" in feats


def test_replay_reproduces_observations(small_dataset):
    report = replay(small_dataset, 1)
    assert report.initial_state_matched
    assert report.n_frames == read_metadata(small_dataset)["episodes"][1]["length"]
    assert report.ok(atol=1e-5), report


def test_tactile_point_sets(small_dataset):
    ds = LeRobotDataset("dexgym/local", root=small_dataset, video_backend="pyav")
    meta = read_metadata(small_dataset)
    frame = ds[10]
    taxels = taxel_grid({k: np.asarray(v) for k, v in frame.items() if k.startswith("observation.tactile.")}, meta)
    assert taxels.shape == (5, 4, 4)
    np.testing.assert_array_equal(taxels[0].ravel(), np.asarray(frame["observation.tactile.thumb"]))
    sets = tactile_point_sets(taxels, meta)
    thumb = sets["observation.tactile.thumb"]
    assert thumb.shape == (16, 6)
    # force magnitudes equal the taxel readings; positions lie on the 10 mm fingertip sphere
    np.testing.assert_allclose(np.linalg.norm(thumb[:, 3:], axis=1), taxels[0].ravel(), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(thumb[:, :3], axis=1), 0.01, rtol=1e-6)


def test_camera_images(tmp_path):
    root = tmp_path / "cam"
    kw = {"disturbances": [], "max_episode_steps": 6}
    collect("dexgym/HoldForce-v0", "hold_settle", 1, root, progress=False, env_kwargs=kw, cameras=("overview",))
    ds = LeRobotDataset("dexgym/local", root=root, video_backend="pyav")
    img = ds[2]["observation.images.overview"]
    assert tuple(img.shape) == (3, 96, 96) and 0.02 < float(img.mean()) < 0.98  # a scene, not a blank
    assert np.asarray(ds.meta.stats["observation.images.overview"]["mean"]).shape == (3, 1, 1)
    with pytest.raises(ValueError, match="not a camera"):
        collect("dexgym/HoldForce-v0", "hold_settle", 1, tmp_path / "bad", progress=False, cameras=("nope",))


def test_refuses_foreign_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="refusing"):
        collect("dexgym/HoldForce-v0", "hold_settle", 1, tmp_path, progress=False)
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_resume_appends_and_refuses_other_kwargs_or_expert(tmp_path):
    root = tmp_path / "ds"
    kw = {"disturbances": [], "max_episode_steps": 10}
    collect("dexgym/HoldForce-v0", "hold_settle", 1, root, progress=False, env_kwargs=kw)
    summary = collect("dexgym/HoldForce-v0", "hold_settle", 2, root, progress=False, env_kwargs=kw)
    assert summary["new_episodes"] == 1 and summary["episodes"] == 2
    assert LeRobotDataset("dexgym/local", root=root, video_backend="pyav").num_episodes == 2
    with pytest.raises(ValueError, match="refusing to mix"):
        collect("dexgym/HoldForce-v0", "hold_settle", 3, root, progress=False)
    with pytest.raises(ValueError, match="policy"):
        collect("dexgym/HoldForce-v0", "hold_qp", 3, root, progress=False, env_kwargs=kw)


def _collect_cmd(root: Path, episodes: int = 50, steps: int = 0) -> list[str]:
    cmd = [sys.executable, "-m", "dexgym.collect", "--env", "dexgym/HoldForce-v0", "--expert", "hold_settle",
           "--episodes", str(episodes), "--out", str(root), "--no-progress", "--set", "disturbances=[]"]  # fmt: skip
    return cmd + (["--set", f"max_episode_steps={steps}"] if steps else [])


def _wait_for_episodes(root: Path, n: int, timeout: float = 180.0) -> None:
    meta = root / "meta" / "dexgym.json"
    deadline = time.time() + timeout
    while time.time() < deadline:
        if meta.exists():
            try:
                if len(json.loads(meta.read_text())["episodes"]) >= n:
                    return
            except json.JSONDecodeError:  # pragma: no cover - written atomically, never partial
                pass
        time.sleep(0.2)
    pytest.fail(f"collection did not finish {n} episodes in time")


def test_killed_collection_leaves_finished_episodes_readable(tmp_path):
    root = tmp_path / "killed"
    proc = subprocess.Popen(_collect_cmd(root), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for_episodes(root, 2)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    recover(root, log=None)  # finish or undo a commit the kill may have interrupted
    finished = len(read_metadata(root)["episodes"])
    ds = LeRobotDataset("dexgym/local", root=root, video_backend="pyav")
    assert ds.num_episodes == finished >= 2  # every finished episode is there, once
    for i in range(ds.num_frames):  # and every frame reads
        assert np.isfinite(np.asarray(ds[i]["observation.state"])).all()
    # and the same command resumes it
    summary = collect(
        "dexgym/HoldForce-v0", "hold_settle", finished + 1, root, progress=False, env_kwargs={"disturbances": []}
    )
    assert summary["new_episodes"] == 1


def test_sigint_stops_after_the_episode_with_a_message(tmp_path):
    root = tmp_path / "interrupted"
    proc = subprocess.Popen(_collect_cmd(root), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_episodes(root, 1)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:  # pragma: no cover
            proc.kill()
    assert proc.returncode == 130, err[-2000:]
    assert "stopping after the episode in progress" in err and "Traceback" not in err
    assert json.loads(out)["stopped"] is True
    meta = read_metadata(root)  # no open commit left behind
    ds = LeRobotDataset("dexgym/local", root=root, video_backend="pyav")
    assert ds.num_episodes == len(meta["episodes"]) >= 1 and len(meta["episodes"]) < 50


@pytest.mark.parametrize("out", ["/proc/nonexistent/x", "/proc/version/x"])
def test_unwritable_out_is_a_clean_error(out, capsys):
    assert main(["--env", "dexgym/HoldForce-v0", "--expert", "hold_settle", "--episodes", "1", "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --out") and out in err and "Traceback" not in err


def test_wilson_interval_by_hand():
    lo, hi = wilson_interval(8, 10)
    # p = 0.8, n = 10, z = 1.96: centre 0.7171..., half 0.2336... (worked out by hand)
    assert lo == pytest.approx(0.4902, abs=1e-3) and hi == pytest.approx(0.9433, abs=1e-3)
    assert wilson_interval(0, 5)[0] == 0.0 and wilson_interval(5, 5)[1] == 1.0


def test_evaluate_expert_by_name():
    res = evaluate("hold_settle", "dexgym/HoldForce-v0", n_episodes=2, seed=0, disturbances=[])
    assert res.n_episodes == 2 and 0.0 <= res.success_rate <= 1.0
    assert res.success_ci95[0] <= res.success_rate <= res.success_ci95[1]
    assert 0 < res.mean_length <= 125
    assert np.isfinite(res.mean_abs_grip_error_n)


def test_dart_noise_executes_perturbed_actions_and_keeps_expert_labels(tmp_path):
    root = tmp_path / "dart"
    kwargs = {"disturbances": [], "max_episode_steps": 60}
    collect("dexgym/HoldForce-v0", "hold_settle", 1, root, seed=3, progress=False, env_kwargs=kwargs, action_noise=0.1)
    ds = LeRobotDataset("dexgym/local", root=root, video_backend="pyav")
    hf = ds.hf_dataset.with_format("numpy")
    executed, label = np.asarray(hf["sim.action"]), np.asarray(hf["action"])
    assert executed.shape == label.shape and len(executed) >= 20
    gap = executed - np.clip(label, -1.0, 1.0)
    inside = np.abs(executed) < 1.0  # where the clip did not bite, the gap is the AR(1) noise itself
    assert 0.05 < gap[inside].std() < 0.2
    assert np.abs(gap).max() <= 1.0 and not np.allclose(gap, 0.0)
    # Consecutive noise samples are correlated (rho = 0.9), not white.
    g = gap[:, 0]
    assert np.corrcoef(g[:-1], g[1:])[0, 1] > 0.5
    assert read_metadata(root)["policy_config"]["action_noise"] == 0.1
    assert replay(root, 0).ok(atol=1e-5)  # the executed actions replay the episode exactly


def test_noise_free_collection_labels_equal_actions(small_dataset):
    from agents.bc import load_frames

    data = load_frames(small_dataset, only_success=False)
    np.testing.assert_array_equal(data["label"], data["action"])


@pytest.mark.parametrize("kw", [{"action_noise": -0.1}, {"action_noise": float("nan")}, {"action_noise_rho": 1.0}])
def test_bad_action_noise_is_refused(tmp_path, kw):
    with pytest.raises(ValueError, match="action_noise"):
        collect("dexgym/HoldForce-v0", "hold_settle", 1, tmp_path / "x", progress=False, **kw)


def test_dart_noise_is_the_same_in_the_vector_collection(tmp_path):
    kw = {"disturbances": [], "max_episode_steps": 30}
    common = dict(seed=7, progress=False, env_kwargs=kw, action_noise=0.05)
    collect("dexgym/HoldForce-v0", "hold_settle", 2, tmp_path / "one", **common)
    collect("dexgym/HoldForce-v0", "hold_settle", 2, tmp_path / "many", num_envs=2, **common)

    def by_seed(root):
        hf = LeRobotDataset("dexgym/local", root=root, video_backend="pyav").hf_dataset.with_format("numpy")
        seeds = np.asarray(hf["episode_seed"]).ravel()
        both = np.concatenate([np.asarray(hf["sim.action"]), np.asarray(hf["action"])], axis=1)
        return {int(s): both[seeds == s] for s in np.unique(seeds)}

    a, b = by_seed(tmp_path / "one"), by_seed(tmp_path / "many")
    assert sorted(a) == sorted(b) == [7, 8]
    for s in a:
        np.testing.assert_array_equal(a[s], b[s])


def test_the_console_entry_point_runs_every_command(capsys):
    """``dexgym`` is the one [project.scripts] entry; each of its commands imports and answers --help, and an
    unknown one is refused naming the choices."""
    import tomllib

    from dexgym.cli import COMMANDS, main

    scripts = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"dexgym": "dexgym.cli:main"}
    assert {"collect", "evaluate", "train", "bench"} <= set(COMMANDS)
    for name in COMMANDS:
        with pytest.raises(SystemExit) as exit_info:
            main([name, "--help"])
        assert exit_info.value.code == 0, name
        assert "usage" in capsys.readouterr().out, name
    assert main(["nope"]) == 2
    assert "unknown command 'nope'" in capsys.readouterr().err
    assert main(["bench", "nope"]) == 2
    assert "no benchmark 'nope'" in capsys.readouterr().err
    assert main(["bench"]) == 0
    assert "experts" in capsys.readouterr().out


def test_evaluate_video_and_render_episode(small_dataset, tmp_path):
    import av

    from dexgym.data.render_episode import render_episode

    res = evaluate(
        "hold_settle", "dexgym/HoldForce-v0", 2, seed=0, video_dir=tmp_path, video_episodes=1,
        disturbances=[], max_episode_steps=6,
    )  # fmt: skip
    videos = [e["video"] for e in res.episodes]
    assert videos[1] is None and Path(videos[0]).exists()
    with av.open(videos[0]) as c:
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    assert len(frames) == 7  # the reset and 6 steps
    n = read_metadata(small_dataset)["episodes"][0]["length"]
    path = render_episode(small_dataset, 0, tmp_path / "ep0.mp4", height=120)
    with av.open(str(path)) as c:
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    assert len(frames) == n and frames[0].shape[0] == 120 and frames[0].shape[1] > 160  # the tactile column
    assert frames[-1][:, :160].std() > 5  # a scene, not a blank
