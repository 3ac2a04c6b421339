"""How well does the two-finger expert's hand model predict the contact angles it steers by? (issue 20)

    python benchmarks/two_finger_model.py [--objects 30]

The expert ``tactile_two_finger`` weighs its moves (the descent of I_cq, the ``gq`` step, the friction stop) by how
each changes the contact angles beta_i on its own model of the hand. Seed 004's model keeps each contact fixed on
its pad (the virtual links of its fig. 1); the objects roll along the pads instead
(:mod:`dexgym.experts.two_finger_rolling`). This script runs the default expert on TactileRotate-v0 (+10 and
-10 deg) and TactileRegrasp-v0 (w = 0.5, 0.5) on env seeds 0..N-1 and, at every manipulation iteration, compares
the change of beta each model predicts for the joint move the expert commanded with the true change (the
simulator's ``info["beta"]`` one iteration later):

* ``virtual links`` -- the contacts fixed on the pads (seed 004);
* ``rolling 20 mm`` -- the contacts rolled along the pads with a relative radius of curvature of 20 mm/rad;
* ``rolling, estimated`` -- rolled by the radii the expert had estimated by then (its ``rolling_radius_m``).

Per object family: the correlation of predicted and true changes per iteration, and of their sums over a run
with the least-squares slope of the true sum on the predicted one (1 = the model's size is right; below 1 it
predicts too much change); and the same sums for the pads' own estimate of beta against the truth.
Writes ``benchmarks/results/two_finger_model.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import format_table, write_json  # noqa: E402

import dexgym  # noqa: E402, F401 - registers the environments
from dexgym.experts import make_expert  # noqa: E402
from dexgym.experts.two_finger_rolling import RollingContacts  # noqa: E402
from dexgym.sdh2.indices import contact_angles  # noqa: E402

MODELS = ("virtual links", "rolling 20 mm", "rolling, estimated")
RUNS = (("dexgym/TactileRotate-v0", {"gamma_d_deg": 10.0}), ("dexgym/TactileRotate-v0", {"gamma_d_deg": -10.0}),
        ("dexgym/TactileRegrasp-v0", {"weights": (0.5, 0.5)}))  # fmt: skip


def _iterations(env_id: str, options: dict, seed: int) -> tuple[str, list[dict[str, Any]], Any]:
    """One run of the default expert: per manipulation iteration, the measured state, the commanded joints, the
    expert's radii and the true beta (deg)."""
    env = gym.make(env_id)
    obs, info = env.reset(seed=seed, options=options)
    expert = make_expert("tactile_two_finger", env)
    expert.reset(seed)
    measured: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    track = expert._track

    def recording_track(q: np.ndarray, s: np.ndarray, comp: np.ndarray) -> None:
        measured.append((q.copy(), s.copy(), comp.copy()))
        track(q, s, comp)

    expert._track = recording_track  # the expert's own measured state of each step
    rows: list[dict[str, Any]] = []
    for _ in range(400):
        n_before, beta_true = len(measured), np.asarray(info["beta"], dtype=float).copy()
        action = expert.act(obs, info)
        dg = expert.diagnostics
        moving = dg["phase"] == "manipulate" and dg["stop_reason"] is None and "beta_est" in dg
        if len(measured) > n_before and moving:
            q, s, comp = measured[-1]
            rows.append({"q": q, "s": s, "comp": comp, "q_cmd": expert._q_cmd.copy(), "beta_true": beta_true,
                         "beta_est": dg["beta_est"].copy(), "radius": dg["rolling_radius_m"].copy()})  # fmt: skip
        else:
            rows.append({})
        obs, _, term, trunc, info = env.step(action)
        if dg["run_over"] or term or trunc:
            break
    return str(info["object_family"]), rows, expert.planar


def _predictions(planar: Any, row: dict[str, Any]) -> dict[str, np.ndarray]:
    q, s, comp, q1 = row["q"], row["s"], row["comp"], row["q_cmd"]
    now = contact_angles(*planar.contacts(q, s, comp))
    fixed20, estimated = RollingContacts(prior_m=0.02), RollingContacts(prior_m=0.0)
    estimated.radius_m = row["radius"]
    after = {
        "virtual links": planar.contacts(q1, s, comp),
        "rolling 20 mm": fixed20.contacts(planar, q, s, comp, q1),
        "rolling, estimated": estimated.contacts(planar, q, s, comp, q1),
    }
    return {name: np.degrees(contact_angles(*cn) - now) for name, cn in after.items()}


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.corrcoef(a, b)[0, 1]) if len(a) > 2 and np.std(a) > 0 and np.std(b) > 0 else float("nan")


def measure(n_objects: int) -> list[dict[str, Any]]:
    steps: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    sums: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for seed in range(n_objects):
        for env_id, options in RUNS:
            family, rows, planar = _iterations(env_id, options, seed)
            total = {name: np.zeros(2) for name in (*MODELS, "true", "pads")}
            counted = 0
            for k in range(len(rows) - 1):
                row, nxt = rows[k], rows[k + 1]
                if not row or not nxt:
                    continue
                true = np.degrees(nxt["beta_true"] - row["beta_true"])
                pads = np.degrees(nxt["beta_est"] - row["beta_est"])
                for name, pred in _predictions(planar, row).items():
                    steps[family][name].append(pred)
                    total[name] += pred
                steps[family]["true"].append(true)
                total["true"] += true
                total["pads"] += pads
                counted += 1
            if counted >= 5:
                for name, value in total.items():
                    sums[family][name].append(value)
        print(f"  object {seed + 1}/{n_objects}", flush=True)
    out = []
    for family in sorted(steps):
        true_steps = np.concatenate(steps[family]["true"])
        true_sums = np.concatenate(sums[family]["true"]) if sums[family]["true"] else np.zeros(0)
        for name in (*MODELS, "pads"):
            row: dict[str, Any] = {"family": family, "model": name, "iterations": len(steps[family]["true"]),
                                   "runs": len(sums[family]["true"])}  # fmt: skip
            if name != "pads":
                row["per_iteration_corr"] = _corr(np.concatenate(steps[family][name]), true_steps)
            pred_sums = np.concatenate(sums[family][name]) if sums[family][name] else np.zeros(0)
            row["per_run_corr"] = _corr(pred_sums, true_sums)
            den = float(pred_sums @ pred_sums)
            row["per_run_slope"] = float(true_sums @ pred_sums) / den if den > 0 else float("nan")
            row["rms_predicted_per_run_deg"] = float(np.sqrt(np.mean(pred_sums**2))) if len(pred_sums) else float("nan")
            row["rms_true_per_run_deg"] = float(np.sqrt(np.mean(true_sums**2))) if len(true_sums) else float("nan")
            out.append(row)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=30, help="env seeds 0..N-1 (default 30)")
    args = parser.parse_args()
    if args.objects < 1:
        parser.error(f"--objects {args.objects} must be at least 1")
    t0 = time.perf_counter()
    rows = measure(args.objects)
    cols = ["family", "model", "iterations", "runs", "per_iteration_corr", "per_run_corr", "per_run_slope",
            "rms_predicted_per_run_deg", "rms_true_per_run_deg"]  # fmt: skip
    print(format_table(rows, cols, floatfmt="{:.2f}"))
    path = write_json("two_finger_model", {"objects": args.objects, "runs": [list(r) for r in RUNS], "rows": rows,
                                           "wall_s": time.perf_counter() - t0})  # fmt: skip
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
