"""Where each hand holds each object with the most room to move: the data of ``HandModel.in_hand_starts``.

For every (hand, object, finger set) the object pose (position within 4 cm of the hand's grasp centre, any
orientation) whose seed-002 grasp keeps the smallest joint margin largest
(:func:`dexgym.planner.workspace.most_dexterous_placement`), with the kinematic inequalities tightened as the
in-hand reference grasp has them (pad cone 30 deg, fingertip gaps and link clearances 3 mm wider, contacts 6 mm
farther from the surface's edges: :data:`dexgym.starts.in_hand.REFERENCE_MARGINS`). Five fingers, and the thumb
with the index, middle and ring fingers (the little finger parked). Five fingers are shipped where they reach
5 deg.

Writes ``benchmarks/results/in_hand_workspace.json``; prints a table and the ``InHandStart`` lines.
Usage: ``python benchmarks/in_hand_workspace.py [--objects cylinder slim_cylinder ...] [--starts N]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import format_table, write_json  # noqa: E402

FINGER_SETS = {"five": ("thumb", "index", "middle", "ring", "pinky"), "thumb+3": ("thumb", "index", "middle", "ring")}


def main() -> None:
    from dexgym.envs.in_hand import SLIM_CYLINDER
    from dexgym.hands import make_hand
    from dexgym.objects import make_object
    from dexgym.planner import GraspNLP
    from dexgym.planner.workspace import most_dexterous_placement
    from dexgym.planner.surfaces import make_surface
    from dexgym.starts.in_hand import REFERENCE_EDGE_MARGIN_M, REFERENCE_MARGINS, in_hand_nlp_options

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hand", default="dlr_hit2")
    parser.add_argument("--objects", nargs="+", default=["cylinder", "slim_cylinder", "bottle", "sphere"])
    parser.add_argument("--starts", type=int, default=10)
    args = parser.parse_args()
    hand = make_hand(args.hand)
    # the object's nominal orientation in the palm frame: upright in the world (the in-hand envs' reset)
    rot0 = np.asarray(hand.mount_rot, dtype=float).T
    rows, out = [], {}
    for name in args.objects:
        obj = SLIM_CYLINDER if name == "slim_cylinder" else make_object(name)
        for label, fingers in FINGER_SETS.items():
            t0 = time.perf_counter()
            nlp = GraspNLP(
                hand.sub_hand(fingers),
                obj,
                options=in_hand_nlp_options().with_margins(0.0, *REFERENCE_MARGINS),
                surface=make_surface(obj).with_margin(REFERENCE_EDGE_MARGIN_M),
            )
            best = most_dexterous_placement(nlp, np.asarray(hand.grasp_centre_m), rot0, starts=args.starts)
            wall = time.perf_counter() - t0
            key = f"{name}/{label}"
            if best is None:
                rows.append({"object": name, "fingers": label, "margin_deg": "none", "time_s": f"{wall:.0f}"})
                out[key] = None
                continue
            out[key] = {
                "fingers": list(fingers),
                "offset_m": best.offset_m.tolist(),
                "angles_rad": best.angles_rad.tolist(),
                "joint_margin_rad": best.joint_margin_rad,
                "theta_rad": best.theta.tolist(),
                "status": best.status,
            }
            rows.append(
                {
                    "object": name,
                    "fingers": label,
                    "margin_deg": f"{np.degrees(best.joint_margin_rad):.1f}",
                    "offset_mm": np.round(1e3 * best.offset_m, 1).tolist(),
                    "angles_deg": np.round(np.degrees(best.angles_rad), 1).tolist(),
                    "time_s": f"{wall:.0f}",
                }
            )
            offset = ", ".join(f"{v:.4f}" for v in best.offset_m)
            angles = ", ".join(f"{v:.4f}" for v in best.angles_rad)
            print(
                f'"{name}": InHandStart(fingers={fingers!r}, object_offset_m=({offset}), '
                f"object_angles_rad=({angles}), joint_margin_rad={best.joint_margin_rad:.4f}),",
                flush=True,
            )
    print(format_table(rows, ["object", "fingers", "margin_deg", "offset_mm", "angles_deg", "time_s"]))
    print(f"wrote {write_json('in_hand_workspace', {'hand': args.hand, 'placements': out})}")


if __name__ == "__main__":
    main()
