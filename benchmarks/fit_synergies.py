"""Fit the DLR/HIT II synergies (seed 002, chapter 3) and write ``dexgym/hands/data/dlr_hit2_synergies.npz``.

Data: the servo references (actuated coordinates, rad) of the fully actuated ``dlr_hit2`` at every control
step of expert episodes --

* grasps: ``grasp_qp`` on ``dexgym/Grasp-v0`` (cylinder, sphere, box, bottle) and ``hold_qp`` on
  ``dexgym/HoldForce-v0`` (cylinder, sphere, box): closing from the open hand and holding;
* manipulations: ``sensitivity_planner`` (rolling contacts) on ``dexgym/Translate-v0``, ``Rotate-v0`` and
  ``TranslateRotate-v0`` with the seed-002 cylinder and the slim cylinder (``dexgym.envs.in_hand.SLIM_CYLINDER``):
  every family of every task (6 + 6 + 18), so that the synergies span every commanded direction.

As seed 002 (section 3.4, figure 3-6) the two sets are composed into one *mixed* set; PCA of it is the shipped
fit. The explained-variance tables (grasp only, manipulation only, mixed: the analogues of tables 3-7 and 3-9)
are printed and written to ``benchmarks/results/synergies.json``.

Usage: ``python benchmarks/fit_synergies.py [--quick] [--manip-episodes N] [--out PATH]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import format_table, write_json  # noqa: E402

import dexgym  # noqa: E402, F401
from dexgym.envs.in_hand import SLIM_CYLINDER, TASK_FAMILIES  # noqa: E402
from dexgym.experts import make_expert  # noqa: E402
from dexgym.hands.synergy import fit_synergies  # noqa: E402

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "dexgym" / "hands" / "data" / "dlr_hit2_synergies.npz"


def references(env_id: str, expert: str, episodes: int, seed: int, **env_kwargs) -> np.ndarray:
    """Servo references of every step of ``episodes`` expert episodes (n_steps, n_a)."""
    env = gym.make(env_id, hand="dlr_hit2", control="position", **env_kwargs)
    exp = make_expert(expert, env)
    u = env.unwrapped
    out = []
    for k in range(episodes):
        obs, info = env.reset(seed=seed + k)
        exp.reset(seed + k)
        done = False
        while not done:
            action = exp.act(obs, info)
            out.append(u.action_to_ctrl(np.clip(action, -1.0, 1.0)))
            obs, _, term, trunc, info = env.step(action)
            done = term or trunc
    env.close()
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a few episodes per source (a smoke run)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="where to write the fit (.npz)")
    parser.add_argument("--manip-episodes", type=int, default=1, help="episodes per in-hand family and object")
    args = parser.parse_args()
    n_grasp, n_hold = (2, 1) if args.quick else (8, 4)
    n_manip = args.manip_episodes
    t0 = time.time()
    grasp, manip = {}, {}
    for obj in ("cylinder", "sphere", "box", "bottle"):
        grasp[f"grasp_qp/Grasp-v0/{obj}"] = references("dexgym/Grasp-v0", "grasp_qp", n_grasp, 100, object=obj)
    for obj in ("cylinder", "sphere", "box"):
        grasp[f"hold_qp/HoldForce-v0/{obj}"] = references("dexgym/HoldForce-v0", "hold_qp", n_hold, 200, object=obj)
    tasks = {"translate": "dexgym/Translate-v0", "rotate": "dexgym/Rotate-v0", "combined": "dexgym/TranslateRotate-v0"}
    for task, env_id in tasks.items():
        for k, family in enumerate(TASK_FAMILIES[task]):
            for obj_name, obj in (("cylinder", "cylinder"), ("slim_cylinder", SLIM_CYLINDER)):
                manip[f"sensitivity_planner/{task}/{family}/{obj_name}"] = references(
                    env_id, "sensitivity_planner", n_manip, 300 + 10 * k, object=obj, families=(family,)
                )
            print(f"  {task} {family}: {sum(len(v) for v in manip.values())} manipulation samples", flush=True)
    sources = {k: len(v) for k, v in {**grasp, **manip}.items()}
    sets = {
        "grasp": np.concatenate(list(grasp.values())),
        "manipulation": np.concatenate(list(manip.values())),
    }
    sets["mixed"] = np.concatenate([sets["grasp"], sets["manipulation"]])
    fits = {name: fit_synergies(x, sources) for name, x in sets.items()}
    rows = []
    for k in range(len(fits["mixed"].mean)):
        rows.append({"component": k + 1, **{name: float(f.cumulative_ratio[k]) for name, f in fits.items()}})
    print("Cumulative explained variance of the servo references (seed 002 tables 3-7 human, 3-9 DLR):")
    print(format_table(rows, ["component", "grasp", "manipulation", "mixed"], "{:.4f}"))
    thesis_39 = [0.2598, 0.6666, 0.7894, 0.8545, 0.9214, 0.9491, 0.9544, 0.9643, 0.9752, 0.9805]
    here = np.round(fits["mixed"].cumulative_ratio[:4], 4)
    print(f"thesis table 3-9 (DLR, first 4): {thesis_39[:4]}; here (mixed): {here}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fits["mixed"].save(args.out)
    path = write_json(
        "synergies",
        {
            "samples": {name: len(x) for name, x in sets.items()},
            "sources": sources,
            "cumulative_explained_variance": rows,
            "thesis_table_3_7_human": [0.4177, 0.6049, 0.7649, 0.8545, 0.9114, 0.9391, 0.9544, 0.9643, 0.9752, 0.9805],
            "thesis_table_3_9_dlr": thesis_39,
            "quick": args.quick,
            "wall_s": time.time() - t0,
            "fit_file": str(args.out),
        },
    )
    print(f"fit: {args.out} ({len(sets['mixed'])} samples, {time.time() - t0:.0f} s); table: {path}")


if __name__ == "__main__":
    main()
