"""Datasets: collect -> load with LeRobotDataset -> replay; crash safety; refusing foreign folders."""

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

from dexgym.collect import collect  # noqa: E402
from dexgym.data import read_metadata, replay, tactile_point_sets  # noqa: E402
from dexgym.evaluation import evaluate, wilson_interval  # noqa: E402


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
    lengths = [e["length"] for e in read_metadata(small_dataset)["episodes"]]
    assert ds.num_frames == sum(lengths) and min(lengths) > 10
    frame = ds[3]
    assert frame["observation.state"].shape[0] == len(read_metadata(small_dataset)["state_names"])
    assert tuple(frame["observation.tactile"].shape) == (5, 4, 4)
    assert frame["action"].shape[0] == 15
    assert "hold" in frame["task"].lower()
    meta = read_metadata(small_dataset)
    assert meta["env_id"] == "dexgym/HoldForce-v0"
    assert meta["policy"] == "hold_settle"
    assert [e["seed"] for e in meta["episodes"]] == [5, 6]
    assert meta["dexgym_version"]


def test_replay_reproduces_observations(small_dataset):
    report = replay(small_dataset, 1)
    assert report.initial_state_matched
    assert report.n_frames == read_metadata(small_dataset)["episodes"][1]["length"]
    assert report.ok(atol=1e-5), report


def test_tactile_point_sets(small_dataset):
    ds = LeRobotDataset("dexgym/local", root=small_dataset, video_backend="pyav")
    meta = read_metadata(small_dataset)
    taxels = np.asarray(ds[10]["observation.tactile"])
    sets = tactile_point_sets(taxels, meta)
    thumb = sets["observation.tactile.thumb"]
    assert thumb.shape == (16, 6)
    # force magnitudes equal the taxel readings; positions lie on the 10 mm fingertip sphere
    np.testing.assert_allclose(np.linalg.norm(thumb[:, 3:], axis=1), taxels[0].ravel(), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(thumb[:, :3], axis=1), 0.01, rtol=1e-6)


def test_refuses_foreign_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="refusing"):
        collect("dexgym/HoldForce-v0", "hold_settle", 1, tmp_path, progress=False)
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_resume_appends_and_refuses_other_kwargs(tmp_path):
    root = tmp_path / "ds"
    collect("dexgym/HoldForce-v0", "hold_settle", 1, root, progress=False, env_kwargs={"disturbances": []})
    summary = collect("dexgym/HoldForce-v0", "hold_settle", 2, root, progress=False, env_kwargs={"disturbances": []})
    assert summary["new_episodes"] == 1 and summary["episodes"] == 2
    assert LeRobotDataset("dexgym/local", root=root, video_backend="pyav").num_episodes == 2
    with pytest.raises(ValueError, match="refusing to mix"):
        collect("dexgym/HoldForce-v0", "hold_settle", 3, root, progress=False)


def test_killed_collection_leaves_finished_episodes_readable(tmp_path):
    root = tmp_path / "killed"
    cmd = [
        sys.executable, "-m", "dexgym.collect", "--env", "dexgym/HoldForce-v0", "--expert", "hold_settle",
        "--episodes", "50", "--out", str(root), "--no-progress",
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    meta = root / "meta" / "dexgym.json"
    deadline = time.time() + 120
    try:
        while time.time() < deadline:
            if meta.exists() and len(json.loads(meta.read_text())["episodes"]) >= 2:
                break
            time.sleep(0.2)
        else:
            pytest.fail("collection did not finish two episodes in time")
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    finished = len(json.loads(meta.read_text())["episodes"])
    ds = LeRobotDataset("dexgym/local", root=root, video_backend="pyav")
    assert ds.num_episodes >= 2 and ds.num_episodes >= finished - 0  # every finished episode is there
    for i in range(ds.num_frames):  # and every frame reads
        assert np.isfinite(np.asarray(ds[i]["observation.state"])).all()
    # and the same command resumes it
    summary = collect("dexgym/HoldForce-v0", "hold_settle", ds.num_episodes + 1, root, progress=False)
    assert summary["new_episodes"] == 1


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
    executed, label = np.asarray(hf["action"]), np.asarray(hf["action.expert"])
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
        both = np.concatenate([np.asarray(hf["action"]), np.asarray(hf["action.expert"])], axis=1)
        return {int(s): both[seeds == s] for s in np.unique(seeds)}

    a, b = by_seed(tmp_path / "one"), by_seed(tmp_path / "many")
    assert sorted(a) == sorted(b) == [7, 8]
    for s in a:
        np.testing.assert_array_equal(a[s], b[s])
