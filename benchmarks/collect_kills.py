"""Is collection exactly-once under random SIGKILLs? (issue 16's target: >= 20 kills, 0 duplicated or lost episodes)

Starts ``python -m dexgym.collect`` on one dataset again and again and SIGKILLs it at a random moment
after it saved at least one new episode (uniform over the next ``--window`` seconds, so kills land in
the simulation, inside LeRobot's write and between it and ``meta/dexgym.json``), until ``--kills``
kills are done; then lets a last run add two episodes and checks the dataset:

* LeRobot's reader and ``meta/dexgym.json`` hold the same N episodes, indices 0..N-1, seeds 0..N-1
  (none lost: every seed is there; none duplicated: no seed twice, no two episodes with the same first
  state);
* every frame of an episode carries its seed, and every episode replays exactly.

Short HoldForce-v0 episodes (``hold_settle``, 10 steps) make the save window a large share of the run
time. Prints a table and writes ``benchmarks/results/collect_kills.json``.

    python benchmarks/collect_kills.py                 # 24 kills
    python benchmarks/collect_kills.py --kills 5
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

try:
    from benchmarks._common import format_table, write_json
except ImportError:  # pragma: no cover
    from _common import format_table, write_json

ROOT = Path(__file__).resolve().parents[1]


def _episodes(root: Path) -> int:
    try:
        return len(json.loads((root / "meta" / "dexgym.json").read_text())["episodes"])
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        return 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kills", type=int, default=24, help="SIGKILLs before the last run")
    parser.add_argument("--window", type=float, default=3.0, help="kill within this many seconds (uniform)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the kill times")
    args = parser.parse_args()
    if args.kills < 1:
        parser.error("--kills must be >= 1")
    rng = random.Random(args.seed)
    work = Path(tempfile.mkdtemp(prefix="collect_kills_"))
    root = work / "ds"

    def cmd(episodes: int) -> list[str]:
        return [sys.executable, "-m", "dexgym.collect", "--env", "dexgym/HoldForce-v0", "--expert", "hold_settle",
                "--episodes", str(episodes), "--out", str(root), "--no-progress",
                "--set", "disturbances=[]", "--set", "max_episode_steps=10"]  # fmt: skip

    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    kills: list[dict] = []
    t0 = time.time()
    while len(kills) < args.kills:
        before = _episodes(root)
        out = subprocess.DEVNULL
        proc = subprocess.Popen(cmd(10**6), cwd=ROOT, env=env, stdout=out, stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 600
        while _episodes(root) <= before and proc.poll() is None and time.time() < deadline:
            time.sleep(0.05)
        time.sleep(rng.uniform(0.0, args.window))
        if proc.poll() is not None:  # it finished (or failed) before the kill
            err = proc.stderr.read()
            if proc.returncode != 0:
                raise RuntimeError(f"collect failed: {err[-2000:]}")
            continue
        in_commit = (root / ".dexgym-txn").exists() or (work / ".ds.dexgym-new").exists()
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        kills.append({"saved_before": before, "saved_at_kill": _episodes(root), "journal_open": in_commit})
        print(f"kill {len(kills):2d}: {kills[-1]}", flush=True)
    target = _episodes(root) + 2  # counted before the last run repairs an interrupted commit: 2 or 3 new
    final = subprocess.run(cmd(target), cwd=ROOT, env=env, capture_output=True, text=True)
    if final.returncode != 0:
        raise RuntimeError(f"the last run failed: {final.stderr[-2000:]}")
    check = verify(root, target)
    wall = time.time() - t0
    if check["lost"] or check["duplicated"] or check["replay_failures"] or not check["metadata_consistent"]:
        print(f"kept the dataset for inspection: {root}")  # the failing episodes are in check["replay_failed"]
    else:
        shutil.rmtree(work)
    rows = [
        {"kills": len(kills), "kills with an open commit": sum(k["journal_open"] for k in kills),
         "episodes": check["episodes"], "lost": check["lost"], "duplicated": check["duplicated"],
         "replay failures": check["replay_failures"], "wall (min)": wall / 60},
    ]  # fmt: skip
    print(format_table(rows, list(rows[0])))
    path = write_json("collect_kills", {"rows": rows, "kills": kills, "check": check, "args": vars(args)})
    print(f"wrote {path}")


def verify(root: Path, n: int) -> dict:
    """Count lost and duplicated episodes and replay failures of the dataset at ``root`` (target ``n``)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from dexgym.data import read_metadata, replay

    meta = read_metadata(root)
    ds = LeRobotDataset("dexgym/local", root=root, video_backend="pyav")
    hf = ds.hf_dataset.with_format("numpy")
    ep = np.asarray(hf["episode_index"]).ravel()
    seeds = np.asarray(hf["episode_seed"]).ravel()
    qpos = np.asarray(hf["sim.qpos"])
    per_episode = [sorted(set(seeds[ep == k].tolist())) for k in range(ds.num_episodes)]
    episode_seeds = [s[0] if len(s) == 1 else None for s in per_episode]
    expected = set(range(meta["base_seed"], meta["base_seed"] + n))
    firsts = {qpos[ep == k][0].tobytes() for k in range(ds.num_episodes)}
    failed = [k for k in range(ds.num_episodes) if not replay(root, k).ok(atol=1e-5)]
    consistent = (
        ds.num_episodes == len(meta["episodes"])
        and [e["seed"] for e in meta["episodes"]] == episode_seeds
        and [e["length"] for e in meta["episodes"]] == [int((ep == k).sum()) for k in range(ds.num_episodes)]
    )
    return {
        "episodes": ds.num_episodes,
        "metadata_consistent": consistent,
        "lost": len(expected - set(s for s in episode_seeds if s is not None)),
        "duplicated": (ds.num_episodes - len(set(episode_seeds))) + (ds.num_episodes - len(firsts)),
        "mixed_seed_episodes": sum(s is None for s in episode_seeds),
        "replay_failures": len(failed),
        "replay_failed": failed,  # episode indices
    }


if __name__ == "__main__":
    main()
