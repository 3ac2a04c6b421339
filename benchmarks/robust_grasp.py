"""Seed 003's robust grasping (section 9.4): synthesis time, ICR sizes, robustness to placement errors, HoldForce-v0.

Four questions, each a table (and ``results/robust_grasp.json``):

``synthesis`` -- the two grasp-synthesis problems (:mod:`dexgym.grasp.synthesis`, eqs. 9.10-9.14 and 9.15-9.18) for
each object on the dlr_hit2 (the bottle for the seed-003 turn's gravity set, the others for their weight), solved
``--repeats`` times from placements drawn +-3 mm around the nominal one: solve time (median, p95) of the whole
synthesis and of each stage, next to ipopt cold solves of the seed-002 grasp NLP (:class:`dexgym.planner.GraspNLP`)
of the same object from the same placements; the Q depths, compatibility indices, the deviation (9.18) was held
for, and the ICR of the chosen grasp per contact (area, inscribed radius). Plus the bottle's grasp next to the
seed's Table 9.1 (joint angles; torques of the LP at pose I).

``robustness`` -- ``--trials`` random placement errors of 4 mm: every contact of a grasp moved 4 mm along the surface
in a random direction; the share of trials that keep force closure (8-sided pyramids,
:func:`dexgym.grasp.force_closure`) and the median force-closure margin and Q depth, for the robust grasp and for
today's closing grasp (the first touch of the hand's closing path at the nominal placement).

``hold`` -- HoldForce-v0 (default disturbances, 200 seeded episodes a row, seeds 1000+): today's closing start with
``hold_qp`` (the benchmarks/experts.py row), the robust start with ``robust_grasp`` (the LP with the uncertainty
margin and the inner loop), and the closing start with ``robust_grasp``: success [95 % Wilson interval], drops, the
mean |grip - target| over each episode's last second.

Usage::

    python benchmarks/robust_grasp.py                          # all, the issue's sizes (long: hold is 2400 episodes)
    python benchmarks/robust_grasp.py synthesis robustness --repeats 5
    python benchmarks/robust_grasp.py hold --episodes 20 --objects bottle --workers 1
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

try:
    from benchmarks._common import RESULTS_DIR, format_table, write_json
except ImportError:  # pragma: no cover - run as a script
    from _common import RESULTS_DIR, format_table, write_json

OBJECTS = ("cylinder", "bottle", "sphere", "box")
HOLD_CONFIGS = (("closing", "hold_qp"), ("robust", "robust_grasp"), ("closing", "robust_grasp"))
#: seed 003, Table 9.1: (q deg, tau N m) of (a/a, f/e 1, f/e 2) for thumb, index, middle, ring, pinky
TABLE_9_1 = {
    "thumb": ((-12.4, 8.9, 10.9), (0.12, 0.34, 0.17)),
    "index": ((-9.1, 22.8, 13.0), (-0.07, 0.13, 0.07)),
    "middle": ((-4.3, 12.0, 35.2), (-0.01, 0.07, 0.04)),
    "ring": ((0.3, 10.8, 33.2), (0.0, 0.09, 0.07)),
    "pinky": ((5.2, 12.5, 21.0), (0.0, 0.03, 0.01)),
}


def task_gravity(obj_name: str) -> np.ndarray:
    """The gravity set a grasp of ``obj_name`` is synthesised for (the bottle: seed 003's turn, as HoldForce-v0)."""
    g0 = np.array([[0.0, 0.0, -9.81]])
    if obj_name != "bottle":
        return g0
    import gymnasium as gym

    try:
        from benchmarks.hold_scenarios import SEED003
    except ImportError:  # pragma: no cover
        from hold_scenarios import SEED003
    import dexgym  # noqa: F401

    env = gym.make("dexgym/HoldForce-v0", object="bottle", disturbances=SEED003, quality_info=False)
    u = env.unwrapped
    return u.task_gravity(u._palm_rot)


def _percentiles(x: list[float]) -> tuple[float, float]:
    return float(np.median(x)), float(np.percentile(x, 95))


def synthesis(objects: list[str], repeats: int, seed: int) -> tuple[list[dict], list[dict], dict]:
    from dexgym.grasp.synthesis import GraspSynthesis, gravity_task
    from dexgym.hands import make_hand
    from dexgym.objects import make_object
    from dexgym.planner import GraspNLP

    rng = np.random.default_rng(seed)
    rows, icr_rows, grasps = [], [], {}
    for name in objects:
        hand = make_hand("dlr_hit2").for_object(name)
        obj = make_object(name)
        g = task_gravity(name)
        t0 = time.perf_counter()
        syn = GraspSynthesis(hand, obj, gravity_task(obj, g))
        build = time.perf_counter() - t0
        total, task_t, robust_t, results = [], [], [], []
        offsets = rng.uniform(-0.003, 0.003, (repeats, 3))
        for off in offsets:
            t1 = time.perf_counter()
            res = syn.solve(pose0=np.r_[syn.p0 + off, 0.0])
            total.append(time.perf_counter() - t1)
            task_t.append(res.task_stage.solve_time_s)
            robust_t.append(res.robust_stage.solve_time_s if res.robust_stage is not None else np.nan)
            results.append(res)
        res = results[0]
        grasps[name] = (syn, res, g)
        # the seed-002 grasp NLP, cold, from the same placements (the box needs fingertip guesses: not solved)
        cold = []
        if obj.shape != "box":
            nlp = GraspNLP(hand, obj)
            rot0 = syn.rot_palm_object(0.0)
            for off in offsets:
                p = nlp.parameters(np.r_[syn.p0 + off, 0.0, 0.0, 0.0], rot0)
                sol = nlp.solve(p, nlp.initial_guess(nlp.nominal_posture(), p))
                cold.append(sol.solve_time_s)
        med, p95 = _percentiles(total)
        rows.append(
            {
                "object": name,
                "repeats": repeats,
                "build_s": build,
                "synthesis_median_s": med,
                "synthesis_p95_s": p95,
                "task_stage_median_s": float(np.median(task_t)),
                "robust_stage_median_s": float(np.nanmedian(robust_t)) if np.isfinite(robust_t).any() else np.nan,
                "seed002_cold_median_ms": 1e3 * float(np.median(cold)) if cold else np.nan,
                "seed002_cold_p95_ms": 1e3 * float(np.percentile(cold, 95)) if cold else np.nan,
                "q_depth_task": res.task_stage.q_depth,
                "q_depth_robust": res.grasp.q_depth,
                "compatibility_task": res.task_stage.compatibility,
                "compatibility_robust": res.grasp.compatibility,
                "deviation_mm": 1e3 * res.deviation_m,
                "deviated_inside": bool(res.deviated_inside),
                "robust_found": f"{sum(r.robust_stage is not None and r.robust_stage.success for r in results)}"
                f"/{repeats}",
            }
        )
        if res.final_icr is not None:
            for i, finger in enumerate(hand.finger_names):
                icr_rows.append(
                    {
                        "object": name,
                        "finger": finger,
                        "icr_area_cm2": 1e4 * float(res.final_icr.area_m2[i]),
                        "inscribed_radius_mm": 1e3 * float(res.final_icr.inscribed_radius_m[i]),
                    }
                )
    return rows, icr_rows, grasps


def table_9_1(grasps: dict) -> list[dict]:
    """The bottle's robust grasp next to seed 003's Table 9.1: joint angles, and the LP's torques at pose I."""
    from dexgym.grasp import ForceOptimizer, contact_frames, contact_hand_jacobian, grasp_matrix
    from dexgym.grasp.uncertainty import contact_joint_map, torque_margin
    from dexgym.hands.dynamics import HandDynamics

    if "bottle" not in grasps:
        return []
    syn, res, g = grasps["bottle"]
    gr = res.grasp
    hand = syn.hand
    rot = syn.rot_palm_object(gr.object_yaw_rad)
    pts = gr.contacts_obj @ rot.T + gr.object_pos_palm  # palm frame
    frames = contact_frames(gr.normals_in_obj @ rot.T)
    q = syn.C @ gr.theta
    g_palm = syn.palm_rot.T @ g[1]  # pose I of the turn (after the tilt), palm frame
    dyn = HandDynamics(hand, np.eye(4), g_palm)
    g_act = syn.C.T @ dyn.gravity_torques(q)
    jacp, _ = syn.kin.fingertip_jacobians(q, points=pts)
    J = contact_hand_jacobian(jacp, frames, coupling=syn.C)
    G = grasp_matrix(pts, frames, gr.object_pos_palm)
    w = np.r_[syn.obj.total_mass_kg * g_palm, np.zeros(3)]
    opt = ForceOptimizer(len(pts), syn.n_a, 8, "lp")
    first = opt.solve(G, J, w, syn.mu, hand.torque_limits, tau_offset=g_act)
    delta = torque_margin(
        G, J, first.forces, contact_joint_map(syn.C, syn.act_finger, np.arange(5)), w[:3], hand.torque_limits
    )
    sol = opt.solve(G, J, w, syn.mu, hand.torque_limits - delta, tau_offset=g_act)
    tau = sol.tau if sol.feasible else first.tau
    rows = []
    for i, finger in enumerate(hand.finger_names):
        cols = np.nonzero(syn.act_finger == i)[0]
        seed_q, seed_tau = TABLE_9_1[finger]
        rows.append(
            {
                "finger": finger,
                "q_deg (a/a, f/e1, f/e2)": [float(np.degrees(gr.theta[c])) for c in cols],
                "seed_q_deg": [float(v) for v in seed_q],
                "tau_nm": [float(tau[c]) for c in cols],
                "seed_tau_nm": [float(v) for v in seed_tau],
            }
        )
    return rows


def robustness(grasps: dict, trials: int, seed: int, deviation_m: float = 0.004) -> list[dict]:
    from dexgym.grasp import force_closure, grasp_matrix
    from dexgym.grasp.icr import tangent_frames

    rng = np.random.default_rng(seed)
    rows = []
    for name, (syn, res, _) in grasps.items():
        pose0 = np.r_[syn.p0, 0.0]
        closing = syn.contacts_numeric(syn.theta0, pose0)
        chosen = (res.grasp.contacts_obj, res.grasp.normals_in_obj, res.grasp.tangents_obj)
        yaws = {"closing grasp": 0.0, "robust grasp": res.grasp.object_yaw_rad}
        for label, (c, n, t) in (("closing grasp", closing), ("robust grasp", chosen)):
            t1, t2 = tangent_frames(n, t)
            closed, margins, depths = 0, [], []
            for _ in range(trials):
                a = rng.uniform(0, 2 * np.pi, len(c))
                moved = c + deviation_m * (np.cos(a)[:, None] * t1 + np.sin(a)[:, None] * t2)
                pts = np.array([syn.geometry.project(p, i) for i, p in enumerate(moved)])
                nin = np.array([-np.asarray(syn.geometry.normal(p, i)) for i, p in enumerate(pts)])
                tan = np.array([np.asarray(syn.geometry.tangent1(-nn, i)) for i, nn in enumerate(nin)])
                frames = np.stack([nin, tan, np.cross(nin, tan)], axis=1)
                fc = force_closure(grasp_matrix(pts, frames, np.zeros(3)), syn.mu)
                closed += fc.force_closure
                margins.append(fc.margin)
                depths.append(syn.q_depth(pts, nin, tan, yaws[label]))
            frames0 = np.stack([n, t, np.cross(n, t)], axis=1)
            base = force_closure(grasp_matrix(c, frames0, np.zeros(3)), syn.mu)
            rows.append(
                {
                    "object": name,
                    "grasp": label,
                    "trials": trials,
                    "force_closure": closed / trials,
                    "margin_unperturbed": base.margin,
                    "margin_median": float(np.median(margins)),
                    "margin_p5": float(np.percentile(margins, 5)),
                    "q_depth_unperturbed": syn.q_depth(c, n, t, yaws[label]),
                    "q_depth_median": float(np.median(depths)),
                }
            )
    return rows


def hold_row(obj: str, grasp: str, expert: str, episodes: int, seed: int) -> dict:
    import gymnasium as gym

    import dexgym  # noqa: F401
    from dexgym.evaluation import wilson_interval
    from dexgym.experts import make_expert

    t0 = time.time()
    env = gym.make("dexgym/HoldForce-v0", object=obj, grasp=grasp)
    ex = make_expert(expert, env)
    succ, dropped, errors, grips = 0, 0, [], []
    for k in range(episodes):
        obs, info = env.reset(seed=seed + k)
        ex.reset(seed + k)
        done, ep = False, []
        while not done:
            obs, _, term, trunc, info = env.step(ex.act(obs, info))
            done = term or trunc
            ep.append(info["grip_force"])
        succ += bool(info["is_success"])
        dropped += bool(info["dropped"])
        last = np.asarray(ep[-25:])
        errors.append(float(np.mean(np.abs(last - env.unwrapped.grip_target_n))))
        grips.append(float(last.mean()))
    lo, hi = wilson_interval(succ, episodes)
    return {
        "object": obj,
        "start": grasp,
        "expert": expert,
        "episodes": episodes,
        "success": succ / episodes,
        "ci95_lo": lo,
        "ci95_hi": hi,
        "dropped": dropped,
        "grip_error_n": float(np.mean(errors)),
        "grip_n": float(np.mean(grips)),
        "wall_s": time.time() - t0,
        "measured": time.strftime("%Y-%m-%d %H:%M"),
    }


def _hold_key(row: dict) -> tuple[str, str, str]:
    return row["object"], row["start"], row["expert"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("which", nargs="*", help="synthesis, robustness and/or hold (default all)")
    parser.add_argument("--objects", nargs="+", default=list(OBJECTS))
    parser.add_argument("--repeats", type=int, default=10, help="syntheses per object")
    parser.add_argument("--trials", type=int, default=200, help="placement-error trials per grasp")
    parser.add_argument("--episodes", type=int, default=200, help="HoldForce-v0 episodes per row")
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    configs = [f"{g}+{e}" for g, e in HOLD_CONFIGS]
    parser.add_argument(
        "--configs",
        nargs="+",
        default=configs,
        help=f"the hold part's rows, start+expert (default all: {' '.join(configs)}); rows not redone are kept",
    )
    args = parser.parse_args()
    bad_configs = sorted(set(args.configs) - set(configs))
    if bad_configs:
        parser.error(f"unknown --configs {bad_configs}; expected some of {configs}")
    which = args.which or ["synthesis", "robustness", "hold"]
    bad = set(which) - {"synthesis", "robustness", "hold"}
    if bad:
        parser.error(f"unknown part(s) {sorted(bad)}; expected synthesis, robustness and/or hold")
    for key in ("repeats", "trials", "episodes", "workers"):
        if getattr(args, key) < 1:
            parser.error(f"--{key} {getattr(args, key)} must be at least 1")
    unknown = set(args.objects) - set(OBJECTS)
    if unknown:
        parser.error(f"unknown object(s) {sorted(unknown)}; expected some of {list(OBJECTS)}")
    payload: dict = {"args": {part: vars(args) for part in which}}  # the sizes each part was last run at
    grasps = None
    if "synthesis" in which or "robustness" in which:
        rows, icr_rows, grasps = synthesis(args.objects, args.repeats if "synthesis" in which else 1, args.seed)
        if "synthesis" in which:
            print(format_table(rows, list(rows[0])))
            print(format_table(icr_rows, list(icr_rows[0])))
            t91 = table_9_1(grasps)
            if t91:
                print(format_table(t91, list(t91[0]), floatfmt="{:.2f}"))
            payload["synthesis"] = {"rows": rows, "icr": icr_rows, "table_9_1": t91}
    if "robustness" in which:
        rob = robustness(grasps, args.trials, args.seed)
        print(format_table(rob, list(rob[0])))
        payload["robustness"] = rob
    if "hold" in which:
        chosen = [(g, e) for g, e in HOLD_CONFIGS if f"{g}+{e}" in args.configs]
        jobs = [(o, g, e, args.episodes, args.seed) for o in args.objects for g, e in chosen]
        with ProcessPoolExecutor(args.workers) as pool:
            hold = list(pool.map(hold_row, *zip(*jobs, strict=True)))
        print(format_table(hold, list(hold[0])))
        payload["hold"] = hold
    path = RESULTS_DIR / "robust_grasp.json"
    if path.exists():  # keep the parts this run does not redo
        previous = json.loads(path.read_text())
        args_by_part = {p: previous["args"] for p in ("synthesis", "robustness", "hold") if p in previous}
        if isinstance(previous.get("args"), dict) and "which" not in previous["args"]:
            args_by_part = previous["args"]
        payload["args"] = args_by_part | payload["args"]
        if "hold" in payload and previous.get("hold"):  # keep the hold rows (object, start, expert) not redone
            redone = {_hold_key(r) for r in payload["hold"]}
            payload["hold"] = [r for r in previous["hold"] if _hold_key(r) not in redone] + payload["hold"]
        payload = {k: v for k, v in previous.items() if k not in ("machine", "args")} | payload
    print(f"wrote {write_json('robust_grasp', payload)}")


if __name__ == "__main__":
    main()
