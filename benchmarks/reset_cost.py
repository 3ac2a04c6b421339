"""What does a reset cost, and what does ``start_cache`` buy for reinforcement learning?

Three measurements, side by side in one run:

1. Reset time (ms) of a single HoldForce-v0 per hand: uncached (``start_cache=0``: the settle simulates 1.3 s
   every reset), cached on first use of each start (the settle plus a state copy), and cached once
   every start has been drawn (a state copy).
1b. The same for the in-hand ids (their reset solves the seed-002 grasp NLP with ipopt), with a smaller cache
   (``--in-hand-cache``, 4) and fewer uncached resets (``--in-hand-resets``, 6): a cold start costs seconds;
   and for the two-finger ids (their reset closes seed 004's blind grasp in simulation).
2. Env steps per second of the native vector env (16 simulations, 2 threads, flat observations,
   ``quality_info=False``: the PPO config's setting) under uniformly random actions -- which drop the
   object within a few steps, so resets dominate: uncached vs a warm cache of 512 starts (what
   ``configs/sb3/ppo_hold_force_native.yaml`` uses).

Usage::

    python benchmarks/reset_cost.py              # ~4 minutes on 2 cores
    python benchmarks/reset_cost.py --resets 20 --seconds 10
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import dexgym  # noqa: F401 - registers the environments

try:
    from benchmarks._common import format_table, write_json
except ImportError:  # pragma: no cover - run as a script
    from _common import format_table, write_json

ENV_ID = "dexgym/HoldForce-v0"


def reset_times(hand: str, resets: int, cache: int, env_id: str = ENV_ID) -> dict:
    """Median reset time (ms): uncached, cached and cold (each start settled on first draw), cached and warm."""
    kwargs = {} if hand == "sdh2" else {"hand": hand, "quality_info": False}  # the two-finger ids have one hand
    plain = gym.make(env_id, **kwargs)
    cached = gym.make(env_id, start_cache=cache, **kwargs)

    def timed(env: gym.Env, seeds: range) -> list[float]:
        out = []
        for s in seeds:
            t0 = time.perf_counter()
            env.reset(seed=s)
            out.append(1e3 * (time.perf_counter() - t0))
        return out

    uncached = timed(plain, range(resets))
    cold, seed = [], 0
    while cached.unwrapped.cached_starts < cache:  # every start drawn once: the cache is full
        n_before = cached.unwrapped.cached_starts
        t = timed(cached, range(seed, seed + 1))
        if cached.unwrapped.cached_starts > n_before:
            cold += t
        seed += 1
    warm = timed(cached, range(seed, seed + resets))
    return {
        "env": env_id.split("/")[1],
        "hand": hand,
        "uncached_ms": float(np.median(uncached)),
        "cache_cold_ms": float(np.median(cold)),
        "cache_warm_ms": float(np.median(warm)),
        "speedup_warm": float(np.median(uncached) / np.median(warm)),
        "cache_size": cache,
    }


def vector_throughput(cache: int, seconds: float, n_envs: int = 16) -> dict:
    """Env steps/s of the native vector env under random actions (after filling the cache, if any)."""
    env = gym.make_vec(
        ENV_ID,
        num_envs=n_envs,
        vectorization_mode="vector_entry_point",
        flat_obs=True,
        quality_info=False,
        start_cache=cache,
    )
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    worker = env.unwrapped.worker
    while cache and worker.cached_starts < cache:  # fill (not timed)
        env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    steps, resets = 0, 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        steps += n_envs
        resets += int(np.sum(term | trunc))
    elapsed = time.perf_counter() - t0
    env.close()
    return {"start_cache": cache, "env_steps_per_s": steps / elapsed, "episodes_per_s": resets / elapsed}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--resets", type=int, default=30, help="timed resets per row")
    parser.add_argument("--cache", type=int, default=16, help="start-cache size of the reset-time rows")
    parser.add_argument("--seconds", type=float, default=20.0, help="timed seconds per throughput row")
    parser.add_argument("--in-hand-resets", type=int, default=6, help="timed uncached resets per in-hand row")
    parser.add_argument("--in-hand-cache", type=int, default=4, help="start-cache size of the in-hand rows")
    args = parser.parse_args()
    resets = [reset_times(h, args.resets, args.cache) for h in ("dlr_hit2", "four_finger")]
    for env_id in ("dexgym/Translate-v0", "dexgym/Rotate-v0"):
        resets.append(reset_times("dlr_hit2", args.in_hand_resets, args.in_hand_cache, env_id))
    for env_id in ("dexgym/TactileRotate-v0", "dexgym/TactileRegrasp-v0"):  # the blind grasp, ~1 s simulated
        resets.append(reset_times("sdh2", args.resets, args.cache, env_id))
    cols = ["env", "hand", "cache_size", "uncached_ms", "cache_cold_ms", "cache_warm_ms", "speedup_warm"]
    print(format_table(resets, cols))
    vec = [vector_throughput(c, args.seconds) for c in (0, 512)]
    vec[1]["speedup"] = vec[1]["env_steps_per_s"] / vec[0]["env_steps_per_s"]
    print(format_table(vec, ["start_cache", "env_steps_per_s", "episodes_per_s", "speedup"]))
    print(f"wrote {write_json('reset_cost', {'resets': resets, 'vector': vec})}")


if __name__ == "__main__":
    main()
