"""Does dexgym survive a new user's fuzzing? Constructor calls, extreme and malformed actions, odd seeds and
options, copies, and every expert under every sensor imperfection (issue 16).

The cases and their oracle are :mod:`dexgym.fuzzing` (a model of the documented API, independent of the
envs' own validation). Two tables:

1. per kind of case: how many, how many ran (``ok``), were refused with an error naming the argument
   (``refused``), and the failures -- crashes, hangs, non-finite observations/rewards/info, silent
   accepts of invalid values, errors that do not name the argument (``bad_message``), valid values
   refused (``false_refusal``). Targets: zero of every failure.
2. every expert on every id it solves, per sensor imperfection (tactile noise 0.02-0.2 N, 20 % dead
   taxels, 2 steps of latency, and none): successes / episodes, and exceptions (target 0).

Usage::

    python benchmarks/fuzz.py                               # the issue's sizes: 1050 constructor cases,
                                                            # 315 extreme-action episodes, 5 expert episodes a cell
    python benchmarks/fuzz.py --constructor 100 --episodes 30 --expert-episodes 1   # a quick look
    python benchmarks/fuzz.py --workers 2
    python benchmarks/fuzz.py --constructor 250 --episodes 75 --expert-episodes 1 --json fuzz_reduced  # ~15 min
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering of the valid render_mode="rgb_array" cases
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

try:
    from benchmarks._common import format_table, write_json
except ImportError:  # pragma: no cover - run as a script
    from _common import format_table, write_json

from dexgym import fuzzing as fz

COLUMNS = ["kind", "cases", "ok", "refused", *fz.FAILURES]


def _constructor(case: fz.Case) -> fz.Outcome:
    return fz.run_constructor_case(case, steps=5, render=True)


def _episode(case: fz.Case) -> fz.Outcome:
    return fz.run_episode_case(case)


def _calls(env_id: str) -> list[fz.Outcome]:
    return fz.run_call_cases(fz.call_cases((env_id,)))


def _copy(case: fz.Case) -> fz.Outcome:
    return fz.run_copy_case(case)


def _expert(job: tuple[str, str, dict, str, dict, int]) -> dict[str, Any]:
    expert, env_id, kwargs, label, tactile, seed = job
    out = fz.run_expert_episode(expert, env_id, kwargs, tactile, seed)
    out["label"] = label
    return out


def _map(fn, items: list, workers: int) -> list:
    if workers <= 1:
        return [fn(x) for x in items]
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(fn, items, chunksize=1))


def _row(kind: str, outcomes: list[fz.Outcome]) -> dict[str, Any]:
    counts = Counter(o.outcome for o in outcomes)
    return {"kind": kind, "cases": len(outcomes), **{c: counts.get(c, 0) for c in COLUMNS[2:]}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--constructor", type=int, default=1050, help="constructor cases (over the 8 ids)")
    parser.add_argument("--episodes", type=int, default=315, help="episodes of extreme actions (over the 8 ids)")
    parser.add_argument("--expert-episodes", type=int, default=5, help="episodes per expert, id and imperfection")
    parser.add_argument("--seed", type=int, default=16)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--json", default="fuzz", help="results file name under benchmarks/results/ (keep a reduced run apart)"
    )
    args = parser.parse_args()
    for name in ("constructor", "episodes", "workers"):
        if getattr(args, name) < (1 if name == "workers" else 0):
            parser.error(f"--{name} {getattr(args, name)} is too small")
    rng = np.random.default_rng(args.seed)
    t_start = time.time()
    sections: dict[str, list[fz.Outcome]] = {}

    t0 = time.time()
    sections["constructor calls"] = _map(_constructor, fz.constructor_cases(rng, args.constructor), args.workers)
    print(f"constructor calls: {len(sections['constructor calls'])} in {time.time() - t0:.0f} s", flush=True)
    t0 = time.time()
    sections["extreme-action episodes"] = _map(_episode, fz.episode_cases(rng, args.episodes), args.workers)
    print(f"episodes: {len(sections['extreme-action episodes'])} in {time.time() - t0:.0f} s", flush=True)
    t0 = time.time()
    calls = [o for part in _map(_calls, list(fz.ENV_IDS), args.workers) for o in part]
    for kind, label in (("malformed_action", "malformed actions"), ("seed", "odd seeds"), ("options", "odd options")):
        sections[label] = [o for o in calls if o.case.kind == kind]
    copies = [fz.Case("copy", e, kw, seed=s) for e in fz.ENV_IDS for s, kw in ((0, {}), (1, {"control": "torque"}))]
    sections["pickle / deepcopy"] = _map(_copy, copies, args.workers)
    print(f"calls and copies in {time.time() - t0:.0f} s", flush=True)

    rows = [_row(kind, outs) for kind, outs in sections.items()]
    total = _row("all", [o for outs in sections.values() for o in outs])
    rows.append(total)

    t0 = time.time()
    jobs = [
        (expert, env_id, kwargs, label, tactile, 100 + k)
        for expert, env_id, kwargs in fz.EXPERT_ROWS
        for label, tactile in fz.IMPERFECTIONS
        for k in range(args.expert_episodes)
    ]
    expert_results = _map(_expert, jobs, args.workers) if jobs else []
    print(f"expert episodes: {len(expert_results)} in {time.time() - t0:.0f} s", flush=True)
    expert_rows = []
    labels = [label for label, _ in fz.IMPERFECTIONS]
    for expert, env_id, kwargs in fz.EXPERT_ROWS:
        mine = [r for r in expert_results if r["expert"] == expert and r["env"] == env_id]
        extra = ", ".join(f"{k}={v}" for k, v in kwargs.items())
        row: dict[str, Any] = {"expert": expert, "env": env_id.split("/")[1] + (f" ({extra})" if extra else "")}
        for label in labels:
            cell = [r for r in mine if r["label"] == label]
            row[label] = f"{sum(r['success'] for r in cell)}/{len(cell)}" if cell else ""
        row["exceptions"] = sum(r["outcome"] != "ok" for r in mine)
        expert_rows.append(row)

    print(f"\nfuzz campaign, seed {args.seed} ({time.time() - t_start:.0f} s)\n")
    print(format_table(rows, COLUMNS))
    print("\nexperts: successes / episodes per sensor imperfection (exceptions: raised or hung)\n")
    print(format_table(expert_rows, ["expert", "env", *labels, "exceptions"]))
    failures = [
        {"outcome": o.outcome, "case": o.case.describe(), "detail": o.detail}
        for outs in sections.values()
        for o in outs
        if o.failed
    ]
    expert_failures = [r for r in expert_results if r["outcome"] != "ok"]
    if failures or expert_failures:
        print("\nfailures:")
        for f in failures:
            print(f"  {f['outcome']}: {f['case']} -> {f['detail']}")
        for r in expert_failures:
            where = f"{r['expert']} on {r['env']} {r['tactile']} seed {r['seed']}"
            print(f"  expert {r['outcome']}: {where}: {r.get('detail')}")
    path = write_json(
        args.json,
        {
            "args": vars(args),
            "rows": rows,
            "expert_rows": expert_rows,
            "failures": failures,
            "expert_failures": expert_failures,
            "expert_episodes": [
                {k: v for k, v in r.items() if k != "statuses"} | {"statuses": r["statuses"]} for r in expert_results
            ],
            "seconds": time.time() - t_start,
            "cpus": os.cpu_count(),
        },
    )
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
