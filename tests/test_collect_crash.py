"""Exactly-once collection: a collection killed inside the save window (monkeypatched) keeps every episode once."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lerobot")

from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

from dexgym.collect import collect  # noqa: E402
from dexgym.data import read_metadata, recover, replay  # noqa: E402
from dexgym.data.journal import TXN, staging_dir  # noqa: E402

KW = {"disturbances": [], "max_episode_steps": 8}

# Run in a child: patch one function of the save path so the process SIGKILLs itself at its nth call.
DRIVER = r"""
import os, signal, sys
point, nth, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
calls = {"n": 0}

def hit():
    calls["n"] += 1
    if calls["n"] == nth:
        os.kill(os.getpid(), signal.SIGKILL)

if point == "after_lerobot_save":  # LeRobot's write is complete, dexgym.json does not know the episode yet
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    finalize = LeRobotDataset.finalize
    def patched(self):
        finalize(self)
        hit()
    LeRobotDataset.finalize = patched
elif point == "inside_lerobot_save":  # info.json counts the episode; stats and its metadata row are not written
    import lerobot.datasets.dataset_metadata as dm
    write_stats = dm.write_stats
    def patched(*args, **kwargs):
        hit()
        return write_stats(*args, **kwargs)
    dm.write_stats = patched
elif point == "before_dexgym_json":  # the journal says 'written', dexgym.json is not replaced yet
    import dexgym.data.journal as journal
    write = journal.write_json_atomic
    def patched(path, payload):
        if path.name == "dexgym.json":
            hit()
        return write(path, payload)
    journal.write_json_atomic = patched
else:
    raise SystemExit(f"unknown point {point}")

from dexgym.collect import main
main(["--env", "dexgym/HoldForce-v0", "--expert", "hold_settle", "--episodes", "3", "--out", out,
      "--set", "disturbances=[]", "--set", "max_episode_steps=8", "--no-progress"])
"""


def check_exactly_once(root: Path, n: int, base_seed: int = 0) -> None:
    """``root`` holds episodes ``0..n-1`` once each, seeded ``base_seed + k``, every frame readable and replayable."""
    meta = read_metadata(root)
    ds = LeRobotDataset("dexgym/local", root=root, video_backend="pyav")
    assert ds.num_episodes == len(meta["episodes"]) == n
    assert [e["index"] for e in meta["episodes"]] == list(range(n))
    assert [e["seed"] for e in meta["episodes"]] == [base_seed + k for k in range(n)]
    hf = ds.hf_dataset.with_format("numpy")
    ep = np.asarray(hf["episode_index"]).ravel()
    seeds = np.asarray(hf["episode_seed"]).ravel()
    firsts = []
    for k, entry in enumerate(meta["episodes"]):
        rows = ep == k
        assert rows.sum() == entry["length"]
        assert set(seeds[rows].tolist()) == {entry["seed"]}
        firsts.append(np.asarray(hf["sim.qpos"])[rows][0])
        assert replay(root, k).ok(atol=1e-5)
    assert len({f.tobytes() for f in firsts}) == n  # no episode is there twice
    assert not (root / TXN).exists() and not staging_dir(root).exists()


@pytest.mark.parametrize(
    ("point", "nth", "killed"),
    [
        # between LeRobot's save and dexgym.json, before the journal's 'written' mark: rolled back, collected again
        ("after_lerobot_save", 2, 1),
        # the first episode, still in its staging folder: collected again
        pytest.param("after_lerobot_save", 1, 0, marks=pytest.mark.expensive),
        ("inside_lerobot_save", 2, 1),  # inside LeRobot's write (info.json already counts it): rolled back
        # after the 'written' mark, before dexgym.json: rolled forward
        pytest.param("before_dexgym_json", 1, 1, marks=pytest.mark.expensive),
    ],
)
def test_kill_inside_the_save_window_keeps_every_episode_once(tmp_path, point, nth, killed):
    root = tmp_path / "ds"
    proc = subprocess.run([sys.executable, "-c", DRIVER, point, str(nth), str(root)], capture_output=True, text=True)
    assert proc.returncode == -9, proc.stderr[-3000:]  # it did die at the patched point
    if killed > 0:  # earlier episodes were committed; this one was being saved
        assert (root / TXN).exists()
        assert json.loads((root / TXN / "journal.json").read_text())["episode"] == killed
        with pytest.raises(ValueError, match="interrupted episode commit"):
            read_metadata(root)
    else:
        assert staging_dir(root).exists() and not root.exists()
    summary = collect("dexgym/HoldForce-v0", "hold_settle", 3, root, progress=False, env_kwargs=KW)
    check_exactly_once(root, 3)
    rolled_forward = point == "before_dexgym_json"
    assert summary["new_episodes"] == 3 - killed - int(rolled_forward)


def test_recover_alone_repairs_the_folder_for_lerobot(tmp_path):
    root = tmp_path / "ds"
    subprocess.run([sys.executable, "-c", DRIVER, "inside_lerobot_save", "2", str(root)], capture_output=True)
    assert recover(root, log=None) == "rolled back"
    check_exactly_once(root, 1)  # LeRobot reads it again: the half-written episode is gone, the first intact
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["total_episodes"] == 1
    assert recover(root, log=None) == "clean"


def test_a_second_collection_on_the_same_folder_is_refused(tmp_path):
    from dexgym.data.journal import DatasetLock

    root = tmp_path / "ds"
    collect("dexgym/HoldForce-v0", "hold_settle", 1, root, progress=False, env_kwargs=KW)
    lock = DatasetLock()
    lock.acquire(root)
    try:
        with pytest.raises(ValueError, match="another collection"):
            collect("dexgym/HoldForce-v0", "hold_settle", 2, root, progress=False, env_kwargs=KW)
    finally:
        lock.release()
    assert collect("dexgym/HoldForce-v0", "hold_settle", 2, root, progress=False, env_kwargs=KW)["new_episodes"] == 1
