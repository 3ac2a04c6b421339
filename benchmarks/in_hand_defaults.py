"""What does a user get from the in-hand ids' defaults? Ten seeded episodes of each with its expert.

``gym.make(id)`` with default kwargs (the seed-002 cylinder in ``dlr_hit2``, the no-slip contact pass, the start
grasp fitted to the command), ``sensitivity_planner`` acting, episodes reset with seeds ``0 .. n-1``. Each episode
is classified as in ``manipulation_table.py`` (success, infeasible, dropped, slipped, stalled, inaccurate).
Target (issue 14): >= 9/10 on each id.

    python benchmarks/in_hand_defaults.py              # 10 episodes per id
    python benchmarks/in_hand_defaults.py --episodes 3 --ids dexgym/Rotate-v0

Writes ``benchmarks/results/in_hand_defaults.json``.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

try:
    from benchmarks._common import format_table, write_json
except ImportError:  # pragma: no cover - run as a script
    from _common import format_table, write_json

IDS = ("dexgym/Translate-v0", "dexgym/Rotate-v0", "dexgym/TranslateRotate-v0")


def run_episodes(job: tuple[str, list[int]]) -> list[dict[str, Any]]:
    """Seeded default episodes of one id with its expert (in a worker)."""
    import gymnasium as gym

    import dexgym  # noqa: F401
    from dexgym.experts import make_expert

    try:
        from benchmarks.manipulation_table import classify, execute_episode
    except ImportError:  # pragma: no cover - run as a script
        from manipulation_table import classify, execute_episode

    env_id, seeds = job
    env = gym.make(env_id)
    expert = make_expert("sensitivity_planner", env)
    out = []
    for seed in seeds:
        t0 = time.perf_counter()
        obs, info = env.reset(seed=seed)
        trial = {"seed": seed, **execute_episode(env, expert, seed, obs, info)}
        trial["planned"] = "infeasible" not in trial["expert_statuses"]
        trial["wall_s"] = time.perf_counter() - t0
        trial["outcome"] = classify(trial)
        print(f"  {env_id} seed {seed} ({trial['family']}): {trial['outcome']}", flush=True)
        out.append(trial)
    env.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10, help="seeded episodes per id (seeds 0 .. n-1)")
    parser.add_argument("--ids", nargs="+", default=list(IDS), choices=list(IDS))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    if args.episodes < 1:
        raise SystemExit(f"--episodes={args.episodes}: expected at least 1")
    t0 = time.time()
    seeds = list(range(args.episodes))
    jobs = [(i, seeds) for i in args.ids]
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        results = dict(zip(args.ids, pool.map(run_episodes, jobs), strict=True))
    rows = []
    for env_id, trials in results.items():
        outcomes: dict[str, int] = {}
        for t in trials:
            outcomes[t["outcome"]] = outcomes.get(t["outcome"], 0) + 1
        rows.append(
            {
                "id": env_id,
                "success": f"{outcomes.get('success', 0)}/{len(trials)}",
                "misses": ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items()) if k != "success") or "-",
                "max_pos_err_mm_success": max(
                    (1e3 * t["position_error_m"] for t in trials if t["success"]), default=float("nan")
                ),
            }
        )
    print(format_table(rows, ["id", "success", "misses", "max_pos_err_mm_success"]))
    path = write_json("in_hand_defaults", {"episodes": args.episodes, "rows": rows, "trials": results,
                                           "wall_s": time.time() - t0})  # fmt: skip
    print(f"wrote {path} in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
