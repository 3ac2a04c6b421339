"""Do the tactile pads read the force the solver applies? Taxel sums against ``mj_contactForce``.

For each object, settled HoldForce-v0 grasps (no disturbances, 5 steps of the settle action) of
``--seeds`` seeds: per fingertip pad with more than 0.3 N of solver normal force on the object, the
relative error of the pad's summed taxel force (``obs["tactile_total"]``) against the sum of
``mj_contactForce`` normal components of that fingertip's contacts with the object, and how many
taxels light (> 1 % of the pad's force). A contact near or beyond the pad's edge reads only the part
of its spread load that falls on the pad (by design: the pad covers a cap of the fingertip).

    python benchmarks/tactile_consistency.py            # ~20 s
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import dexgym  # noqa: F401 - registers the environments

try:
    from benchmarks._common import format_table, write_json
except ImportError:  # pragma: no cover
    from _common import format_table, write_json

OBJECTS = ("cylinder", "bottle", "sphere", "box")


def pad_errors(obj: str, seeds: int) -> tuple[list[float], list[int]]:
    """Relative taxel-sum errors and lit-taxel counts of the loaded pads over ``seeds`` settled grasps."""
    env = gym.make("dexgym/HoldForce-v0", object=obj, disturbances=())
    u = env.unwrapped
    errors, lit = [], []
    for seed in range(seeds):
        obs, info = env.reset(seed=seed)
        hold = info["settle_action"]
        for _ in range(5):
            obs, *_ = env.step(hold)
        cs = u.contacts  # the solver's forces (mj_contactForce), not the pads' path
        tips = cs.is_tip
        per_finger = np.bincount(cs.finger[tips], weights=cs.force[tips, 0], minlength=u.scene.n_fingers)
        loaded = per_finger > 0.3
        rel = np.abs(obs["tactile_total"][loaded] - per_finger[loaded]) / per_finger[loaded]
        errors += rel.tolist()
        lit += (obs["tactile"][loaded] > 0.01 * per_finger[loaded, None, None]).sum(axis=(1, 2)).tolist()
    return errors, lit


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    rows = []
    for obj in OBJECTS:
        errors, lit = pad_errors(obj, args.seeds)
        e = np.array(errors)
        rows.append(
            {
                "object": obj,
                "pads": len(e),
                "median_rel_error": float(np.median(e)),
                "max_rel_error": float(e.max()),
                "share_within_5pct": float(np.mean(e < 0.05)),
                "min_lit_taxels": int(min(lit)),
            }
        )
    print(format_table(rows, list(rows[0])))
    print(f"wrote {write_json('tactile_consistency', {'rows': rows, 'seeds': args.seeds})}")


if __name__ == "__main__":
    main()
