"""Seed 002's manipulation results reproduced: Table 5-20, the objective ratio of figs. 5-9/5-17/5-18, step timing.

1. **Objective ratio along a trajectory** (figs. 5-9, 5-17, 5-18): the thesis's scenarios on the seed-002 cylinder
   -- 1 cm down in z from (-0.06, 0, 0.20) and 5 mm along x from (-0.065, 0, 0.20), 100 grasp poses each --
   planned by the sensitivity of the grasp NLP (the thesis's NLP, free contacts), once as the pure predictor
   (the thesis's method) and once with the corrector, each compared pose by pose with the warm-started ipopt
   re-solve (the "optimal" curve); fully actuated and synergy-restricted (n_s = 4). Also the kept-contact
   manipulation NLP that the expert executes, and its thesis objective against the free optimum.
2. **Time per planning step**: the sensitivity step (predictor + corrector) against the warm-started re-solve,
   on the same poses.
3. **Table 5-20**: success rates of transfers, rotations and combinations (``dexgym/Translate-v0``,
   ``Rotate-v0``, ``TranslateRotate-v0``) with randomised commands, fully actuated (``dlr_hit2``) vs
   synergy-actuated (``dlr_hit2_synergy``, n_s = 4), 95 % Wilson intervals. Two measures:

   * *execution*: the ``sensitivity_planner`` expert in MuJoCo, success as the environment defines it
     (within 2 mm / 2 deg of the target, grasp kept);
   * *planning* (the thesis's sense): the sensitivity planner (thesis NLP, free contacts) finds feasible grasps
     from the start all the way to the target.

   Two set-ups: the seed-002 cylinder at the seed-002 centre (the thesis's), and the slim cylinder
   (``dexgym.envs.in_hand.SLIM_CYLINDER``, r = 1.5 cm, 1 cm lower) where the DLR/HIT II has room to move.

Writes ``benchmarks/results/manipulation_table.json`` and PNG plots under ``benchmarks/results/manipulation_table/``.
Usage: ``python benchmarks/manipulation_table.py [--quick] [--trials N] [--workers W]`` (default 50 trials per
category, 2 workers: about 15 minutes on 2 cores; ``--quick``: 6 trials, a smoke run).
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import RESULTS_DIR, format_table, write_json  # noqa: E402

CATEGORIES = {
    "transfers": "dexgym/Translate-v0",
    "rotations": "dexgym/Rotate-v0",
    "combinations": "dexgym/TranslateRotate-v0",
}
HANDS = ("dlr_hit2", "dlr_hit2_synergy")
SETUPS = ("slim_cylinder", "seed002_cylinder")
THESIS_TABLE = {  # seed 002, Table 5-20: (fully actuated, underactuated)
    "transfers": ("~78 %", "50-55 %"),
    "rotations": ("~84 %", "60-65 %"),
    "combinations": ("~84 %", "65-70 %"),
    "average": ("~82 %", "60-65 %"),
}
ROT0 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # the cylinder's axis along the wrist y axis
SEED_BASE = 20_000


# ---------------------------------------------------------------------- helpers
def env_kwargs(setup: str) -> dict[str, Any]:
    from dexgym.envs.in_hand import SLIM_CYLINDER, SLIM_START_OFFSET_M

    return {"object": SLIM_CYLINDER, "start_offset_m": SLIM_START_OFFSET_M} if setup == "slim_cylinder" else {}


def make_nlp(hand_name: str, obj):
    from dexgym.hands import make_hand
    from dexgym.hands.synergy import synergy_actuation
    from dexgym.planner import GraspNLP, NLPOptions

    hand = make_hand(hand_name)
    options = NLPOptions(mu_safety=0.7, min_normal_n=0.5, joint_margin_rad=np.deg2rad(0.5))
    return GraspNLP(hand, obj, options=options, synergy=synergy_actuation(hand))


def wilson(successes: int, n: int) -> tuple[float, float]:
    from dexgym.evaluation import wilson_interval

    return wilson_interval(successes, n)


# ---------------------------------------------------------------------- 1 + 2: ratio and timing
def ratio_scenario(hand_name: str, a0: np.ndarray, delta: np.ndarray, n_poses: int, w_keep: float) -> dict[str, Any]:
    """Sensitivity paths (predictor only, predictor + corrector) against the re-solved optimum at every pose."""
    from dexgym.objects import make_object
    from dexgym.planner.manipulation import SensitivityPlanner
    from dexgym.planner.sensitivity import KKTSensitivity

    nlp = make_nlp(hand_name, make_object("cylinder"))
    p = nlp.parameters(a0, ROT0)
    first = nlp.solve(p, nlp.initial_guess(nlp.nominal_posture(), p))
    if not first.success:
        return {"status": f"no first grasp: {first.status}"}
    planner = SensitivityPlanner(nlp, w_keep=w_keep)
    start = planner.anchored(first) if w_keep > 0 else first
    out: dict[str, Any] = {"hand": hand_name, "a0": a0.tolist(), "delta": delta.tolist(), "poses": n_poses}
    free = None
    if w_keep > 0:  # the thesis objective of the kept-contact plan against the free (w_keep = 0) optimum
        pf = nlp.parameters(a0, ROT0)
        free, f = [], nlp.solve(pf, first.x, first.lam_g, first.lam_x)
        for k in range(1, n_poses + 1):
            f = nlp.solve(nlp.with_pose(pf, a0 + delta * k / n_poses), f.x, f.lam_g, f.lam_x)
            free.append(f)
    variants = {"predictor": (0, 1), "corrected": (1, 1), "corrected_refresh5": (1, 5)}
    sens = {name: KKTSensitivity(nlp, corrector_iterations=c, hessian_refresh=h) for name, (c, h) in variants.items()}
    state = dict.fromkeys(variants, start)
    log: dict[str, dict[str, list]] = {name: {"ratio": [], "viol": [], "time": [], "contacts": []} for name in variants}
    resolved, r, t_resolve = [], start, []
    for k in range(1, n_poses + 1):
        a = a0 + delta * k / n_poses
        # interleaved, so that the machine's load weighs on both alike
        t0 = time.perf_counter()
        r = nlp.solve(nlp.with_pose(start.p, a), r.x, r.lam_g, r.lam_x)
        t_resolve.append(time.perf_counter() - t0)
        resolved.append(r)
        for name in variants:
            s = sens[name].step(state[name], a)
            state[name] = s
            entry = log[name]
            entry["time"].append(sens[name].last_report.time_s)
            entry["ratio"].append(s.objective / r.objective)
            entry["viol"].append(s.violation)
            entry["contacts"].append(nlp.details(s.x, s.p)["contacts"].tolist())
    for name, entry in log.items():
        out[name] = {
            "ratio": entry["ratio"],
            "ratio_mean": float(np.mean(entry["ratio"])),
            "ratio_max": float(np.max(entry["ratio"])),
            "max_violation": float(np.max(entry["viol"])),
            "step_time_median_s": float(np.median(entry["time"])),
            "step_time_mean_s": float(np.mean(entry["time"])),
            "contacts": entry["contacts"],
        }
    if free is not None:  # the price of keeping the contacts: kept optimum's thesis objective / free optimum's
        kept_free = zip(resolved, free, strict=True)
        out["kept_vs_free_thesis_ratio"] = [r.terms["thesis"] / f.terms["thesis"] for r, f in kept_free]
        out["kept_vs_free_thesis_ratio_mean"] = float(np.mean(out["kept_vs_free_thesis_ratio"]))
    out["resolve"] = {
        "objective": [r.objective for r in resolved],
        "status_ok": int(sum(r.success for r in resolved)),
        "step_time_median_s": float(np.median(t_resolve)),
        "step_time_mean_s": float(np.mean(t_resolve)),
        "contacts": [nlp.details(r.x, r.p)["contacts"].tolist() for r in resolved],
        "iterations_mean": float(np.mean([r.iterations for r in resolved])),
    }
    out["speedup_median"] = out["resolve"]["step_time_median_s"] / out["corrected"]["step_time_median_s"]
    out["speedup_median_refresh5"] = (
        out["resolve"]["step_time_median_s"] / out["corrected_refresh5"]["step_time_median_s"]
    )
    return out


# ---------------------------------------------------------------------- 3: Table 5-20
def run_trials(job: tuple[str, str, str, list[int]]) -> list[dict[str, Any]]:
    """Execution and planning success of one (set-up, hand, category) for a list of seeds (in a worker)."""
    import gymnasium as gym

    import dexgym  # noqa: F401
    from dexgym.experts import make_expert
    from dexgym.planner.manipulation import SensitivityPlanner
    from dexgym.planner.pose import angles_of
    from dexgym.transforms import quat_to_mat

    setup, hand_name, category, seeds = job
    env = gym.make(CATEGORIES[category], hand=hand_name, **env_kwargs(setup))
    u = env.unwrapped
    expert = make_expert("sensitivity_planner", env)
    thesis_planner = SensitivityPlanner(make_nlp(hand_name, u.obj), w_keep=0.0, fallback_violation=1e-5)
    out = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        t0 = time.perf_counter()
        # planning success (thesis): a feasible grasp sequence from the settled pose to the target
        pos, rot = obs["object_pos"], quat_to_mat(obs["object_quat"])
        theta = np.linalg.pinv(u.scene.coupling) @ obs["joint_pos"]
        goal = obs["goal"]
        a0 = np.concatenate([pos, np.zeros(3)])
        target = np.concatenate([goal[6:9], angles_of(quat_to_mat(goal[9:13]) @ rot.T)])
        sol = thesis_planner.first_grasp(a0, rot, theta, mass_kg=u.obj.total_mass_kg)
        planned = bool(sol.success and sol.violation < 1e-5)
        if planned:
            for k in range(1, 21):
                sol = thesis_planner.step(sol, a0 + (target - a0) * k / 20)
                if not (sol.success and sol.violation < 1e-5):
                    planned = False
                    break
        t_plan = time.perf_counter() - t0
        # execution success: the expert in MuJoCo
        expert.reset(seed)
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(expert.act(obs, info))
            done = term or trunc
        out.append(
            {
                "seed": seed,
                "family": info["family"],
                "command": info["command"].tolist(),
                "success": bool(info["is_success"]),
                "dropped": bool(info["dropped"]),
                "position_error_m": float(info["position_error_m"]),
                "rotation_error_rad": float(info["rotation_error_rad"]),
                "slip_distance_m": float(info["slip_distance_m"]),
                "planned": planned,
                "plan_time_s": t_plan,
                "expert_step_time_median_s": float(np.median(expert.step_times)),
            }
        )
    env.close()
    return out


def table(trials: dict[str, list[dict[str, Any]]], key: str) -> list[dict[str, Any]]:
    rows = []
    for cat in [*CATEGORIES, "average"]:
        row: dict[str, Any] = {"category": cat}
        for hand in HANDS:
            if cat == "average":
                res = [t for c in CATEGORIES for t in trials[f"{hand}/{c}"]]
            else:
                res = trials[f"{hand}/{cat}"]
            k, n = sum(t[key] for t in res), len(res)
            lo, hi = wilson(k, n)
            row[hand] = f"{100 * k / n:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}] (n={n})"
            row[f"{hand}_rate"] = k / n
            row[f"{hand}_ci95"] = (lo, hi)
        row["thesis_full"], row["thesis_synergy"] = THESIS_TABLE[cat]
        rows.append(row)
    return rows


# ---------------------------------------------------------------------- plots
def plots(ratio: dict[str, Any], outdir: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir.mkdir(parents=True, exist_ok=True)
    files = []
    for name, sc in ratio.items():
        if "corrected" not in sc:
            continue
        fig, ax = plt.subplots(figsize=(6.5, 3.6))
        poses = np.arange(1, sc["poses"] + 1)
        ax.plot(poses, np.ones_like(poses, dtype=float), "r-", label="re-solved optimum")
        ax.plot(poses, sc["predictor"]["ratio"], "b-", label="sensitivity, predictor only (thesis)")
        ax.plot(poses, sc["corrected"]["ratio"], "g--", label="sensitivity + corrector")
        ax.set_xlabel("grasp pose")
        ax.set_ylabel("z / z_opt")
        ax.set_title(name.replace("_", " "))
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = outdir / f"ratio_{name.replace('/', '__')}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        files.append(str(path))
        fig = plt.figure(figsize=(6.5, 5.5))
        ax = fig.add_subplot(projection="3d")
        for label, style in (("corrected", "-"), ("resolve", ":")):
            c = np.array(sc[label]["contacts"])  # (poses, fingers, 3)
            for f in range(c.shape[1]):
                lab = f"{'sensitivity + corrector' if label == 'corrected' else 're-solved'}" if f == 0 else None
                ax.plot(c[:, f, 0], c[:, f, 1], c[:, f, 2], style, color=f"C{f}", label=lab)
            ax.scatter(c[0, :, 0], c[0, :, 1], c[0, :, 2], color="k", s=12)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.set_title(f"contact points along the task: {name.replace('_', ' ')}")
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = outdir / f"contacts_{name.replace('/', '__')}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        files.append(str(path))
    return files


# ---------------------------------------------------------------------- main
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="6 trials per category, 30 grasp poses (a smoke run)")
    parser.add_argument("--trials", type=int, default=None, help="trials per category and hand (default 50)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes for the MuJoCo trials")
    args = parser.parse_args()
    n_trials = args.trials or (6 if args.quick else 50)
    n_poses = 30 if args.quick else 100
    t_start = time.time()

    # 1 + 2: objective ratio and step timing
    scenarios = {
        "z_down_1cm": (np.array([-0.06, 0.0, 0.20, 0, 0, 0]), np.array([0, 0, -0.01, 0, 0, 0]), 0.0),
        "x_5mm": (np.array([-0.065, 0.0, 0.20, 0, 0, 0]), np.array([0.005, 0, 0, 0, 0, 0]), 0.0),
        "kept_contacts_y_down_4mm": (np.array([-0.06, 0.0, 0.20, 0, 0, 0]), np.array([0, -0.004, 0, 0, 0, 0]), 100.0),
    }
    ratio: dict[str, Any] = {}
    for name, (a0, delta, w_keep) in scenarios.items():
        for hand in HANDS:
            key = f"{name}/{hand}"
            ratio[key] = ratio_scenario(hand, a0, delta, n_poses, w_keep)
            sc = ratio[key]
            if "corrected" in sc:
                pr, co, rs = sc["predictor"], sc["corrected"], sc["resolve"]
                print(
                    f"{key}: ratio predictor {pr['ratio_mean']:.3f} (max {pr['ratio_max']:.3f}, viol "
                    f"{pr['max_violation']:.1e}), corrected {co['ratio_mean']:.4f} (max {co['ratio_max']:.4f}, viol "
                    f"{co['max_violation']:.1e}); step {1e3 * co['step_time_median_s']:.2f} ms vs re-solve "
                    f"{1e3 * rs['step_time_median_s']:.2f} ms ({sc['speedup_median']:.1f}x; Hessian every 5 steps: "
                    f"{sc['speedup_median_refresh5']:.1f}x, ratio {sc['corrected_refresh5']['ratio_mean']:.4f})"
                )
            else:
                print(f"{key}: {sc['status']}")

    # 3: Table 5-20
    jobs = []
    for setup in SETUPS:
        for hand in HANDS:
            for c_index, cat in enumerate(CATEGORIES):
                seeds = [SEED_BASE + 1000 * c_index + k for k in range(n_trials)]
                half = (len(seeds) + 1) // 2
                for part in (seeds[:half], seeds[half:]):
                    if part:
                        jobs.append((setup, hand, cat, part))
    results: dict[str, dict[str, list]] = {s: {f"{h}/{c}": [] for h in HANDS for c in CATEGORIES} for s in SETUPS}
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        for job, res in zip(jobs, pool.map(run_trials, jobs), strict=True):
            results[job[0]][f"{job[1]}/{job[2]}"].extend(res)
    tables = {}
    for setup in SETUPS:
        for key, label in (("success", "execution in MuJoCo"), ("planned", "planning (thesis sense)")):
            rows = table(results[setup], key)
            tables[f"{setup}/{key}"] = rows
            print(f"\nTable 5-20, {setup}, {label} -- success rate [95 % Wilson interval]:")
            print(format_table(rows, ["category", *HANDS, "thesis_full", "thesis_synergy"]))

    files = plots(ratio, RESULTS_DIR / "manipulation_table")
    slim = results["slim_cylinder"]
    expert_ms = {}
    for h in HANDS:
        expert_ms[h] = float(np.median([t["expert_step_time_median_s"] for c in CATEGORIES for t in slim[f"{h}/{c}"]]))
    path = write_json(
        "manipulation_table",
        {
            "trials_per_category": n_trials,
            "grasp_poses": n_poses,
            "ratio": ratio,
            "tables": tables,
            "trials": results,
            "expert_step_time_median_s": expert_ms,
            "thesis_table_5_20": THESIS_TABLE,
            "plots": files,
            "quick": args.quick,
            "wall_s": time.time() - t_start,
        },
    )
    print(f"\nwrote {path} and {len(files)} plots in {time.time() - t_start:.0f} s")


if __name__ == "__main__":
    main()
