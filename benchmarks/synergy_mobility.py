"""How many object motions can the synergy hand make while its contacts roll? (issue 14's synergy row)

For seeded default starts of each in-hand id, the *mobility* of the first grasp ``sensitivity_planner`` plans
(:mod:`dexgym.planner.mobility`): the dimension of the object motions its equality constraints admit to first
order (fingertips on the surface, equilibrium, rolling without slipping, and for the synergy hand the servo
set-points in the 4-synergy subspace), for the fully actuated ``dlr_hit2`` and ``dlr_hit2_synergy``. Then the
episode's command against those motions: the share of the command (scaled: 1 mm, 1 deg) outside them, and the
*first-order miss* -- the part of the command the admitted directions cannot make, in mm and deg -- against the
table's success tolerance (2 mm, 2 deg).
A command whose first-order miss exceeds the tolerance cannot be made by following the admitted motions in a
straight line; curvature and active limits decide the rest (it is a count, not a plan).

    python benchmarks/synergy_mobility.py                 # 20 seeds per id and hand (~4 min)
    python benchmarks/synergy_mobility.py --seeds 3

Writes ``benchmarks/results/synergy_mobility.json``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import numpy as np

import dexgym  # noqa: F401 - registers the environments
from dexgym.experts import make_expert
from dexgym.planner.mobility import MobilityAnalysis
from dexgym.planner.nlp import POSE_UNITS

try:
    from benchmarks._common import format_table, write_json
except ImportError:  # pragma: no cover - run as a script
    from _common import format_table, write_json

IDS = {"dexgym/Translate-v0": "transfers", "dexgym/Rotate-v0": "rotations", "dexgym/TranslateRotate-v0": "combinations"}
HANDS = ("dlr_hit2", "dlr_hit2_synergy")
#: the table's success tolerance (manipulation_table.py): 2 mm, 2 deg
TOLERANCE_MM, TOLERANCE_DEG = 2.0, 2.0


def measure(env_id: str, hand: str, seeds: range) -> list[dict[str, Any]]:
    """The first grasp's mobility and the command's first-order miss for each seed of one id and hand: the grasp
    ``sensitivity_planner`` plans from the settled start on its first action, and its planned pose change."""
    env = gym.make(env_id, hand=hand)
    expert = make_expert("sensitivity_planner", env)
    rows, analyses = [], {}
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        expert.reset()
        expert.act(obs, info)  # plans the first grasp from the measured start
        nlp, sol = expert.nlp, expert.sol
        if id(nlp) not in analyses:  # the Jacobians are built once per NLP (the expert's holding sets)
            analyses[id(nlp)] = MobilityAnalysis(nlp)
        m = analyses[id(nlp)](sol.x, sol.p)
        delta = np.asarray(expert.a_target - expert.a0, dtype=float)
        d = delta / np.asarray(POSE_UNITS)
        miss = m.outside(delta)
        miss_mm, miss_deg = float(np.linalg.norm(miss[:3])), float(np.linalg.norm(miss[3:]))
        rows.append(
            {
                "seed": seed,
                "rank": m.rank,
                "singular_values": m.singular_values.round(6).tolist(),
                "command_mm_deg": d.round(4).tolist(),
                "outside_share": m.residual(delta),
                "miss_mm": miss_mm,
                "miss_deg": miss_deg,
                "within_tolerance": miss_mm <= TOLERANCE_MM and miss_deg <= TOLERANCE_DEG,
            }
        )
    env.close()
    return rows


def summary(env_id: str, hand: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    ranks = [r["rank"] for r in rows]
    return {
        "id": env_id,
        "family": IDS[env_id],
        "hand": hand,
        "starts": len(rows),
        "mobility (min-max)": f"{min(ranks)}-{max(ranks)}" if min(ranks) != max(ranks) else str(ranks[0]),
        "median share outside": float(np.median([r["outside_share"] for r in rows])),
        "median miss (mm / deg)": "{:.1f} / {:.1f}".format(
            np.median([r["miss_mm"] for r in rows]), np.median([r["miss_deg"] for r in rows])
        ),
        "first-order miss within 2 mm / 2 deg": f"{sum(r['within_tolerance'] for r in rows)}/{len(rows)}",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="seeded default starts per id and hand")
    parser.add_argument("--hands", nargs="+", default=list(HANDS), choices=list(HANDS))
    args = parser.parse_args()
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    t0 = time.perf_counter()
    table, details = [], {}
    for hand in args.hands:
        for env_id in IDS:
            rows = measure(env_id, hand, range(args.seeds))
            details[f"{hand}/{env_id}"] = rows
            table.append(summary(env_id, hand, rows))
            print(f"  {hand} {env_id}: done ({time.perf_counter() - t0:.0f} s)", flush=True)
    columns = list(table[0])
    print(format_table(table, columns))
    path = write_json(
        "synergy_mobility", {"seeds": args.seeds, "table": table, "starts": details, "wall_s": time.perf_counter() - t0}
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
