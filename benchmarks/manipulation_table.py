"""Seed 002's manipulation results reproduced: Table 5-20, the objective ratio of figs. 5-9/5-17/5-18, step timing.

1. **Objective ratio along a trajectory** (figs. 5-9, 5-17, 5-18): the thesis's scenarios on the seed-002 cylinder
   -- 1 cm down in z from (-0.06, 0, 0.20) and 5 mm along x from (-0.065, 0, 0.20), 100 grasp poses each --
   planned by the sensitivity of the grasp NLP (the thesis's NLP, free contacts), once as the pure predictor
   (the thesis's method) and once with the corrector, each compared pose by pose with the warm-started ipopt
   re-solve (the "optimal" curve); fully actuated and synergy-restricted (n_s = 4). Also the rolling-contact
   manipulation NLP that the expert executes (from the in-hand reference grasp of the cylinder, the re-solve at
   each pose from the same held contacts).
2. **Time per planning step**: the sensitivity step (predictor + corrector) against the warm-started re-solve,
   on the same poses.
3. **Table 5-20**: success rates of transfers, rotations and combinations (``dexgym/Translate-v0``,
   ``Rotate-v0``, ``TranslateRotate-v0``, default kwargs) with randomised commands, fully actuated (``dlr_hit2``)
   vs synergy-actuated (``dlr_hit2_synergy``, n_s = 4), 95 % Wilson intervals. Three measures:

   * *executed*: the ``sensitivity_planner`` expert in MuJoCo, success as the environment defines it
     (within 2 mm / 2 deg of the target, grasp kept) -- what a user gets;
   * *planned*: the expert's planner (rolling contacts, the contact model the simulation has) reaches the target
     from the settled start (``SensitivityPlannerExpert.plan``);
   * *planned, free contacts* (the thesis's sense): the thesis's NLP (contacts free to slide) finds feasible
     grasps from the start to the target -- plans the simulated hand cannot execute.

   Every miss is classified (``infeasible``: the plan does not reach the target; ``dropped``; ``slipped``: contact
   slip over the limit or the thumb + 2 fingers no longer touching; ``stalled``: the reference did not reach the
   target; ``inaccurate``: it did, the object is off by more than the tolerance).

   Two set-ups: the seed-002 cylinder (r = 3 cm; held where ``HandModel.in_hand_start`` puts it) and the slim
   cylinder (``dexgym.envs.in_hand.SLIM_CYLINDER``, r = 1.5 cm).

Writes ``benchmarks/results/manipulation_table.json`` and PNG plots under ``benchmarks/results/manipulation_table/``.
Usage: ``python benchmarks/manipulation_table.py [--quick] [--trials N] [--workers W] [--hands ...] [--setups ...]
[--no-ratio]`` (default 50 trials per category, both hands and set-ups, 2 workers; ``--quick``: 6 trials).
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

from dexgym.collect import parse_assignments  # noqa: E402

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
    from dexgym.envs.in_hand import SLIM_CYLINDER

    return {"object": SLIM_CYLINDER} if setup == "slim_cylinder" else {}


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
def ratio_scenario(hand_name: str, a0: np.ndarray | None, delta: np.ndarray, n_poses: int, rolling: bool) -> dict:
    """Sensitivity paths (predictor only, predictor + corrector, Hessian every 5 steps) against the re-solved optimum
    at every pose. Free contacts (the thesis's NLP) from ``a0``; rolling contacts from the in-hand reference grasp
    of the cylinder (``a0`` None), each pose re-solved from the same held contacts as the step that reached it."""
    from dexgym.hands import make_hand
    from dexgym.objects import make_object
    from dexgym.planner.manipulation import SensitivityPlanner
    from dexgym.planner.sensitivity import KKTSensitivity
    from dexgym.starts.in_hand import InHandStarts

    if rolling:
        hand = make_hand(hand_name)
        starts = InHandStarts(hand, make_object("cylinder"))
        palm_rot0 = np.asarray(hand.mount_rot, dtype=float).T
        start = starts.reference(*starts.reference_pose(palm_rot0), palm_rot0)
        nlp = starts.rolling_nlp
        a0 = nlp.pose_of(start.p)
    else:
        nlp = make_nlp(hand_name, make_object("cylinder"))
        p = nlp.parameters(a0, ROT0)
        start = nlp.solve(p, nlp.initial_guess(nlp.nominal_posture(), p))
    if not start.success:
        return {"status": f"no first grasp: {start.status}"}
    out: dict[str, Any] = {"hand": hand_name, "a0": a0.tolist(), "delta": delta.tolist(), "poses": n_poses}
    out["contact_model"] = nlp.contact_model
    variants = {"predictor": (0, 1), "corrected": (1, 1), "corrected_refresh5": (1, 5)}
    planners = {}
    for name, (c, h) in variants.items():
        planners[name] = SensitivityPlanner(nlp)
        planners[name].sensitivity = KKTSensitivity(nlp, corrector_iterations=c, hessian_refresh=h)
    state = dict.fromkeys(variants, start)
    log: dict[str, dict[str, list]] = {n: {"ratio": [], "viol": [], "time": [], "contacts": []} for n in variants}
    resolved, t_resolve, iterations = [], [], []
    for k in range(1, n_poses + 1):
        a = a0 + delta * k / n_poses
        for name in variants:  # interleaved, so that the machine's load weighs on both alike
            prev = state[name]
            t0 = time.perf_counter()
            r = nlp.solve(nlp.with_pose(prev.p, a), prev.x, prev.lam_g, prev.lam_x)
            t_r = time.perf_counter() - t0
            s_ = planners[name].step(prev, a)
            state[name] = s_
            entry = log[name]
            entry["time"].append(planners[name].sensitivity.last_report.time_s)
            entry["ratio"].append(s_.objective / r.objective)
            entry["viol"].append(s_.violation)
            entry["contacts"].append(nlp.details(s_.x, s_.p)["contacts"].tolist())
            if name == "corrected":
                resolved.append(r)
                t_resolve.append(t_r)
                iterations.append(r.iterations)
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
    out["resolve"] = {
        "objective": [r.objective for r in resolved],
        "status_ok": int(sum(r.success for r in resolved)),
        "step_time_median_s": float(np.median(t_resolve)),
        "step_time_mean_s": float(np.mean(t_resolve)),
        "contacts": [nlp.details(r.x, r.p)["contacts"].tolist() for r in resolved],
        "iterations_mean": float(np.mean(iterations)),
    }
    out["speedup_median"] = out["resolve"]["step_time_median_s"] / out["corrected"]["step_time_median_s"]
    out["speedup_median_refresh5"] = (
        out["resolve"]["step_time_median_s"] / out["corrected_refresh5"]["step_time_median_s"]
    )
    return out


# ---------------------------------------------------------------------- 3: Table 5-20
def classify(trial: dict[str, Any]) -> str:
    """Why an episode missed (see the module docstring), or ``success``."""
    if trial["success"]:
        return "success"
    if not trial["planned"]:
        return "infeasible"
    if trial["dropped"]:
        return "dropped"
    if trial["slip_distance_m"] > 0.01 or not trial["grasp_kept"]:
        return "slipped"
    if trial["plan_progress"] < 1.0:
        return "stalled"
    return "inaccurate"


def execute_episode(env: Any, expert: Any, seed: int, obs: Any, info: dict[str, Any]) -> dict[str, Any]:
    """Run ``expert`` from the reset ``(obs, info)`` of ``seed`` to the episode's end; the episode's record
    (what :func:`classify` reads, without ``planned``) and the count of each expert status."""
    expert.reset(seed)
    done = False
    statuses: dict[str, int] = {}
    while not done:
        obs, _, term, trunc, info = env.step(expert.act(obs, info))
        done = term or trunc
        statuses[info["expert_status"]] = statuses.get(info["expert_status"], 0) + 1
    return {
        "family": info["family"],
        "command": np.asarray(info["command"]).tolist(),
        "start_status": info.get("start_status", "ok"),
        "success": bool(info["is_success"]),
        "dropped": bool(info["dropped"]),
        "grasp_kept": bool(info["thumb_contact"] and info["n_tip_contacts"] >= 3),
        "position_error_m": float(info["position_error_m"]),
        "rotation_error_rad": float(info["rotation_error_rad"]),
        "slip_distance_m": float(info["slip_distance_m"]),
        "plan_progress": float(expert.diagnostics["plan_progress"]),
        "expert_statuses": statuses,
    }


def run_trials(job: tuple[str, str, str, list[int], dict[str, Any]]) -> list[dict[str, Any]]:
    """Execution and planning success of one (set-up, hand, category) for a list of seeds (in a worker), the
    expert built with the job's config."""
    import gymnasium as gym

    import dexgym  # noqa: F401
    from dexgym.experts import make_expert
    from dexgym.planner.manipulation import SensitivityPlanner
    from dexgym.planner.pose import angles_of
    from dexgym.transforms import quat_to_mat

    setup, hand_name, category, seeds, expert_config = job
    env = gym.make(CATEGORIES[category], hand=hand_name, **env_kwargs(setup))
    u = env.unwrapped
    expert = make_expert("sensitivity_planner", env, **expert_config)
    thesis_planner = SensitivityPlanner(make_nlp(hand_name, u.obj), fallback_violation=1e-5)
    out = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        t0 = time.perf_counter()
        # planned: the expert's rolling-contact planner from the settled start to the target
        planned, _ = expert.plan(obs)
        t_plan = time.perf_counter() - t0
        # planned with free contacts (the thesis's sense): feasible grasps from the settled pose to the target
        pos, rot = obs["object_pos"], quat_to_mat(obs["object_quat"])
        theta = np.linalg.pinv(u.scene.coupling) @ obs["joint_pos"]
        goal = obs["goal"]
        a0 = np.concatenate([pos, np.zeros(3)])
        target = np.concatenate([goal[6:9], angles_of(quat_to_mat(goal[9:13]) @ rot.T)])
        sol = thesis_planner.first_grasp(a0, rot, theta, mass_kg=u.obj.total_mass_kg)
        planned_free = bool(sol.success and sol.violation < 1e-5)
        if planned_free:
            for k in range(1, 21):
                sol = thesis_planner.step(sol, a0 + (target - a0) * k / 20)
                if not (sol.success and sol.violation < 1e-5):
                    planned_free = False
                    break
        # executed: the expert in MuJoCo
        trial = {"seed": seed, **execute_episode(env, expert, seed, obs, info)}
        trial.update(
            {
                "planned": planned,
                "planned_free": planned_free,
                "plan_time_s": t_plan,
                "expert_step_time_median_s": float(np.median(expert.step_times)),
            }
        )
        trial["outcome"] = classify(trial)
        print(f"  {setup} {hand_name} {category} seed {seed}: {trial['outcome']}", flush=True)
        out.append(trial)
    env.close()
    return out


def table(trials: dict[str, list[dict[str, Any]]], key: str, hands: tuple[str, ...] = HANDS) -> list[dict[str, Any]]:
    rows = []
    for cat in [*CATEGORIES, "average"]:
        row: dict[str, Any] = {"category": cat}
        for hand in hands:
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


OUTCOMES = ("success", "infeasible", "dropped", "slipped", "stalled", "inaccurate")


def outcome_rows(trials: dict[str, list[dict[str, Any]]], hands: tuple[str, ...] = HANDS) -> list[dict[str, Any]]:
    """Counts of each episode outcome per hand and category."""
    rows = []
    for hand in hands:
        for cat in CATEGORIES:
            res = trials[f"{hand}/{cat}"]
            rows.append({"hand": hand, "category": cat, **{o: sum(t["outcome"] == o for t in res) for o in OUTCOMES}})
    return rows


def executed_over_planned(trials: dict[str, list[dict[str, Any]]], hands: tuple[str, ...] = HANDS) -> str:
    """Per hand: the share of planned episodes that the simulated hand executed."""
    parts = []
    for hand in hands:
        res = [t for c in CATEGORIES for t in trials[f"{hand}/{c}"] if t["planned"]]
        rate = sum(t["success"] for t in res) / len(res) if res else float("nan")
        parts.append(f"{hand} {rate:.2f} of {len(res)}")
    return ", ".join(parts)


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
    parser.add_argument("--hands", nargs="+", default=list(HANDS), choices=list(HANDS))
    parser.add_argument("--setups", nargs="+", default=list(SETUPS), choices=list(SETUPS))
    parser.add_argument("--no-ratio", dest="ratio", action="store_false", help="skip the objective-ratio part")
    parser.add_argument("--tag", default="", help="suffix of the JSON's name (a partial run beside the full one)")
    parser.add_argument(
        "--expert-set", action="append", default=[], metavar="KEY=VALUE",
        help="sensitivity_planner config for the executed trials, e.g. hessian_refresh=5",
    )  # fmt: skip
    args = parser.parse_args()
    expert_config = parse_assignments(args.expert_set, "--expert-set")
    hands, setups = tuple(args.hands), tuple(args.setups)
    n_trials = args.trials or (6 if args.quick else 50)
    n_poses = 30 if args.quick else 100
    t_start = time.time()

    # 1 + 2: objective ratio and step timing
    scenarios = {  # name: (start pose or None for the in-hand reference grasp, motion, hands)
        "z_down_1cm": (np.array([-0.06, 0.0, 0.20, 0, 0, 0]), np.array([0, 0, -0.01, 0, 0, 0]), HANDS),
        "x_5mm": (np.array([-0.065, 0.0, 0.20, 0, 0, 0]), np.array([0.005, 0, 0, 0, 0, 0]), HANDS),
        "rolling_y_down_3mm_rx_4deg": (None, np.array([0, -0.003, 0, np.radians(4.0), 0, 0]), ("dlr_hit2",)),
    }
    ratio: dict[str, Any] = {}
    for name, (a0, delta, scenario_hands) in scenarios.items() if args.ratio else ():
        for hand in scenario_hands:
            key = f"{name}/{hand}"
            ratio[key] = ratio_scenario(hand, a0, delta, n_poses, rolling=a0 is None)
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
    for setup in setups:
        for hand in hands:
            for c_index, cat in enumerate(CATEGORIES):
                seeds = [SEED_BASE + 1000 * c_index + k for k in range(n_trials)]
                half = (len(seeds) + 1) // 2
                for part in (seeds[:half], seeds[half:]):
                    if part:
                        jobs.append((setup, hand, cat, part, expert_config))
    results: dict[str, dict[str, list]] = {s: {f"{h}/{c}": [] for h in hands for c in CATEGORIES} for s in setups}
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        for job, res in zip(jobs, pool.map(run_trials, jobs), strict=True):
            results[job[0]][f"{job[1]}/{job[2]}"].extend(res)
    tables, outcomes = {}, {}
    measures = (
        ("success", "executed in MuJoCo"),
        ("planned", "planned, rolling contacts"),
        ("planned_free", "planned, free contacts (thesis sense)"),
    )
    for setup in setups:
        for key, label in measures:
            rows = table(results[setup], key, hands)
            tables[f"{setup}/{key}"] = rows
            print(f"\nTable 5-20, {setup}, {label} -- success rate [95 % Wilson interval]:")
            print(format_table(rows, ["category", *hands, "thesis_full", "thesis_synergy"]))
        rows = outcome_rows(results[setup], hands)
        outcomes[setup] = rows
        ratio_text = executed_over_planned(results[setup], hands)
        print(f"\n{setup}: outcomes of every episode (executed / planned = {ratio_text})")
        print(format_table(rows, ["hand", "category", *OUTCOMES]))

    files = plots(ratio, RESULTS_DIR / "manipulation_table")
    expert_ms = {}
    for h in hands:
        times = [t["expert_step_time_median_s"] for s_ in setups for c in CATEGORIES for t in results[s_][f"{h}/{c}"]]
        expert_ms[h] = float(np.median(times))
    path = write_json(
        "manipulation_table" + (f"_{args.tag}" if args.tag else ""),
        {
            "trials_per_category": n_trials,
            "expert_config": expert_config,
            "grasp_poses": n_poses,
            "ratio": ratio,
            "tables": tables,
            "outcomes": outcomes,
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
