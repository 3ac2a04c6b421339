"""How well do the analytic experts solve Grasp-v0 and HoldForce-v0?

For every (environment, hand, object) row, seeded episodes of the expert (``grasp_qp`` on
Grasp-v0, ``hold_qp`` on HoldForce-v0) through the common evaluator: success rate with a 95 %
Wilson interval, mean grip force (N), slip steps per episode, the expert's median solve time.

Usage::

    python benchmarks/experts.py                 # 200 episodes per row, both hands (~30 min on one worker)
    python benchmarks/experts.py --episodes 20   # a quick look
    python benchmarks/experts.py --hands dlr_hit2 --objects cylinder box
    python benchmarks/experts.py --envs dexgym/HoldForce-v0 --merge   # rerun some rows, keep the others

``--merge`` keeps the rows of the existing ``results/experts.json`` that this run does not redo
(same env, hand, object and control); every row carries the date it was measured.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

try:
    from benchmarks._common import RESULTS_DIR, format_table, write_json
except ImportError:  # pragma: no cover - run as a script
    from _common import RESULTS_DIR, format_table, write_json

EXPERT_OF = {"dexgym/Grasp-v0": "grasp_qp", "dexgym/HoldForce-v0": "hold_qp"}


def run_row(env_id: str, hand: str, obj: str, episodes: int, seed: int, control: str) -> dict:
    import gymnasium as gym

    import dexgym  # noqa: F401
    from dexgym.evaluation import wilson_interval
    from dexgym.experts import make_expert

    env = gym.make(env_id, hand=hand, object=obj, control=control)
    expert = make_expert(EXPERT_OF[env_id], env)
    succ, grips, slips, solve, dropped = 0, [], [], [], 0
    t0 = time.time()
    for k in range(episodes):
        obs, info = env.reset(seed=seed + k)
        expert.reset(seed + k)
        done, ep_slip, ep_grip = False, 0, []
        while not done:
            obs, _, terminated, truncated, info = env.step(expert.act(obs, info))
            done = terminated or truncated
            ep_slip += int(np.any(info["slip"]))
            ep_grip.append(info["grip_force"])
            if info.get("expert_solve_time_s", 0) > 0:
                solve.append(info["expert_solve_time_s"])
        succ += bool(info["is_success"])
        dropped += bool(info["dropped"])
        slips.append(ep_slip)
        grips.append(float(np.mean(ep_grip[-25:])))
    lo, hi = wilson_interval(succ, episodes)
    return {
        "env": env_id.split("/")[1],
        "hand": hand,
        "object": obj,
        "control": control,
        "episodes": episodes,
        "success": succ / episodes,
        "ci95_lo": lo,
        "ci95_hi": hi,
        "dropped": dropped,
        "grip_n": float(np.mean(grips)),
        "slip_steps": float(np.mean(slips)),
        "solve_us_median": 1e6 * float(np.median(solve)) if solve else float("nan"),
        "wall_s": time.time() - t0,
        "measured": time.strftime("%Y-%m-%d %H:%M"),
    }


def merged_with_previous(rows: list[dict]) -> list[dict]:
    """``rows`` plus the rows of the previous results file that they do not redo (in the previous order)."""
    path = RESULTS_DIR / "experts.json"
    if not path.exists():
        return rows
    previous = json.loads(path.read_text())
    key = lambda r: (r["env"], r["hand"], r["object"], r["control"])  # noqa: E731
    new = {key(r): r for r in rows}
    out = []
    for r in previous.get("rows", []):
        r.setdefault("measured", previous.get("machine", {}).get("date", "")[:16])
        out.append(new.pop(key(r), r))
    return out + list(new.values())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--hands", nargs="+", default=["dlr_hit2", "four_finger"])
    parser.add_argument("--objects", nargs="+", default=["cylinder", "bottle", "sphere", "box"])
    parser.add_argument("--envs", nargs="+", default=list(EXPERT_OF))
    parser.add_argument("--control", default="position")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--merge", action="store_true", help="keep the previous results' rows this run does not redo")
    args = parser.parse_args()
    for name in ("episodes", "workers"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} {getattr(args, name)} must be at least 1")
    jobs = [
        (e, h, o, args.episodes, args.seed, args.control) for e in args.envs for h in args.hands for o in args.objects
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run_row, *zip(*jobs, strict=True)))
    if args.merge:
        rows = merged_with_previous(rows)
    cols = ["env", "hand", "object", "episodes", "success", "ci95_lo", "ci95_hi", "dropped", "grip_n", "slip_steps"]
    cols += ["solve_us_median", "measured"]
    print(format_table(rows, cols))
    print(f"wrote {write_json('experts', {'rows': rows, 'args': vars(args)})}")


if __name__ == "__main__":
    main()
