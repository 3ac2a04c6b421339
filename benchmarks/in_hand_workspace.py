"""Where each hand holds each object with the most room to move: the data of ``HandModel.in_hand_starts``.

For every (hand, object, finger set) the object pose (position within 4 cm of the hand's grasp centre, any
orientation) whose seed-002 grasp keeps the smallest joint margin largest
(:func:`dexgym.planner.workspace.most_dexterous_placement`), with the kinematic inequalities tightened as the
in-hand reference grasp has them (pad cone 30 deg, fingertip gaps and link clearances 3 mm wider, contacts 6 mm
farther from the surface's edges: :data:`dexgym.starts.in_hand.REFERENCE_MARGINS`). Five fingers, and the thumb
with the index, middle and ring fingers (the little finger parked). Five fingers are shipped where they reach
5 deg.

Then (``--refine``) the placement can be refined for what the in-hand tasks ask of it: the start grasp is
the reference grasp rolled back along the command (:mod:`dexgym.starts.in_hand`), so a command is planned when
the hand's forward and backward reach along it from the reference grasp cover it. A cross-entropy search
over the placement (object offset and angles, from the max-min placement) maximises the share of commands
(drawn as the three in-hand tasks draw them) planned so, the least joint margin breaking ties.

Writes ``benchmarks/results/in_hand_workspace.json``; prints a table and the ``InHandStart`` lines.
The shipped placements are the max-min ones: measured on the seed-002 cylinder (36 commands, 12 per task), the
refinement raised the share without finger releases from 0.79 to 0.83 of 24 commands, and with releases
(:class:`dexgym.planner.holding.HoldingPlanner`, what the tasks use) both placements plan 1.0 / 1.0 / 0.83 of
the translations / rotations / combinations (diagnostic runs, 2026-12-17).

Usage: ``python benchmarks/in_hand_workspace.py [--objects cylinder slim_cylinder ...] [--starts N] [--refine]``.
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


def draw_commands(n_per_task: int, seed: int) -> list[np.ndarray]:
    """Commands drawn as the in-hand tasks draw them (default ranges), ``n_per_task`` of each task."""
    from dexgym.envs.in_hand import DEG, TASK_FAMILIES, family_axes

    rng = np.random.default_rng(seed)
    out = []
    for fams in TASK_FAMILIES.values():
        for _ in range(n_per_task):
            trans, rot = family_axes(fams[int(rng.integers(len(fams)))])
            cmd = np.zeros(6)
            for k in trans:
                cmd[k] = rng.choice((-1.0, 1.0)) * rng.uniform(0.003, 0.005)
            for k in rot:
                cmd[3 + k] = rng.choice((-1.0, 1.0)) * rng.uniform(4.0 * DEG, 8.0 * DEG)
            out.append(cmd)
    return out


def planned_share(hand, obj, placement, commands) -> float:
    """Share of ``commands`` that the reach forwards and backwards from the reference grasp covers."""
    from dexgym.planner.in_hand import command_delta
    from dexgym.starts.in_hand import InHandStarts

    starts = InHandStarts(hand, obj, placement)
    palm_rot0 = np.asarray(hand.mount_rot, dtype=float).T
    ref = starts.reference(*starts.reference_pose(palm_rot0), palm_rot0)
    if not (ref.success and ref.violation < 1e-5):
        return 0.0
    ok = 0
    for cmd in commands:
        forward, backward = starts.command_reach(ref, cmd)
        ok += forward + (len(backward) - 1) / starts.roll_steps(command_delta(cmd, -1.0)) >= 1.0
    return ok / len(commands)


def refine(hand, obj, placement, commands, iterations: int, population: int, seed: int):
    """Cross-entropy search of the placement maximising :func:`planned_share` (see the module docstring)."""
    from dataclasses import replace

    rng = np.random.default_rng(seed)
    mean = np.concatenate([placement.object_offset_m, placement.object_angles_rad])
    std = np.array([0.003] * 3 + [np.radians(8.0)] * 3)
    best = (planned_share(hand, obj, placement, commands), placement)
    for _ in range(iterations):
        scored = []
        for cand in mean + rng.normal(size=(population, 6)) * std:
            trial = replace(placement, object_offset_m=tuple(cand[:3]), object_angles_rad=tuple(cand[3:]))
            scored.append((planned_share(hand, obj, trial, commands), cand, trial))
        scored.sort(key=lambda t: -t[0])
        if scored[0][0] > best[0]:
            best = (scored[0][0], scored[0][2])
        elites = np.array([c for _, c, _ in scored[: max(2, population // 4)]])
        mean, std = elites.mean(axis=0), np.maximum(elites.std(axis=0), 0.2 * std)
        print(f"    refine: best share {best[0]:.2f} (this round {scored[0][0]:.2f})", flush=True)
    return best


def main() -> None:
    from dexgym.envs.in_hand import SLIM_CYLINDER
    from dexgym.hands import InHandStart, make_hand
    from dexgym.objects import make_object
    from dexgym.planner import GraspNLP
    from dexgym.planner.surfaces import make_surface
    from dexgym.planner.workspace import most_dexterous_placement
    from dexgym.starts.in_hand import (
        REFERENCE_EDGE_MARGIN_M,
        REFERENCE_MARGINS,
        REFERENCE_MIN_NORMAL_N,
        in_hand_nlp_options,
    )

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hand", default="dlr_hit2")
    parser.add_argument("--objects", nargs="+", default=["cylinder", "slim_cylinder", "bottle", "sphere"])
    parser.add_argument("--starts", type=int, default=10)
    parser.add_argument("--refine", action="store_true", help="refine the max-min placement (see the docstring)")
    parser.add_argument("--commands", type=int, default=12, help="commands per task for the refinement")
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--population", type=int, default=8)
    parser.add_argument("--fingers", nargs="+", default=list(FINGER_SETS), choices=list(FINGER_SETS))
    args = parser.parse_args()
    commands = draw_commands(args.commands, seed=7)
    hand = make_hand(args.hand)
    # the object's nominal orientation in the palm frame: upright in the world (the in-hand envs' reset)
    rot0 = np.asarray(hand.mount_rot, dtype=float).T
    rows, out = [], {}
    for name in args.objects:
        obj = SLIM_CYLINDER if name == "slim_cylinder" else make_object(name)
        for label in args.fingers:
            fingers = FINGER_SETS[label]
            t0 = time.perf_counter()
            nlp = GraspNLP(
                hand.sub_hand(fingers),
                obj,
                options=in_hand_nlp_options(min_normal_n=REFERENCE_MIN_NORMAL_N).with_margins(0.0, *REFERENCE_MARGINS),
                surface=make_surface(obj).with_margin(REFERENCE_EDGE_MARGIN_M),
            )
            best = most_dexterous_placement(nlp, np.asarray(hand.grasp_centre_m), rot0, starts=args.starts)
            wall = time.perf_counter() - t0
            key = f"{name}/{label}"
            if best is None:
                rows.append({"object": name, "fingers": label, "margin_deg": "none", "time_s": f"{wall:.0f}"})
                out[key] = None
                continue
            placement = InHandStart(
                fingers=() if label == "five" else fingers,
                object_offset_m=tuple(best.offset_m),
                object_angles_rad=tuple(best.angles_rad),
                joint_margin_rad=best.joint_margin_rad,
            )
            share0 = share = planned_share(hand, obj, placement, commands) if args.refine else float("nan")
            if args.refine:
                share, placement = refine(hand, obj, placement, commands, args.iterations, args.population, seed=1)
            out[key] = {
                "fingers": list(fingers),
                "max_min": {
                    "offset_m": best.offset_m.tolist(),
                    "angles_rad": best.angles_rad.tolist(),
                    "joint_margin_rad": best.joint_margin_rad,
                    "theta_rad": best.theta.tolist(),
                    "status": best.status,
                    "planned_share": share0,
                },
                "refined": {
                    "offset_m": list(placement.object_offset_m),
                    "angles_rad": list(placement.object_angles_rad),
                    "planned_share": share,
                },
            }
            wall = time.perf_counter() - t0
            rows.append(
                {
                    "object": name,
                    "fingers": label,
                    "margin_deg": f"{np.degrees(best.joint_margin_rad):.1f}",
                    "planned_max_min": f"{share0:.2f}",
                    "planned_refined": f"{share:.2f}",
                    "offset_mm": np.round(1e3 * np.asarray(placement.object_offset_m), 1).tolist(),
                    "angles_deg": np.round(np.degrees(placement.object_angles_rad), 1).tolist(),
                    "time_s": f"{wall:.0f}",
                }
            )
            offset = ", ".join(f"{v:.4f}" for v in placement.object_offset_m)
            angles = ", ".join(f"{v:.4f}" for v in placement.object_angles_rad)
            print(
                f'"{name}": InHandStart(fingers={fingers!r}, object_offset_m=({offset}), '
                f"object_angles_rad=({angles}), joint_margin_rad={best.joint_margin_rad:.4f}),",
                flush=True,
            )
    cols = [
        "object",
        "fingers",
        "margin_deg",
        "planned_max_min",
        "planned_refined",
        "offset_mm",
        "angles_deg",
        "time_s",
    ]
    print(format_table(rows, cols))
    print(f"wrote {write_json('in_hand_workspace', {'hand': args.hand, 'placements': out})}")


if __name__ == "__main__":
    main()
