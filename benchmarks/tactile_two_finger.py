"""Seed 004's reactive tactile manipulation on unknown objects: the paper's examples and 100 random objects.

    python benchmarks/tactile_two_finger.py [--objects 100] [--no-plots]

What it measures (the expert ``tactile_two_finger`` on ``TactileRotate-v0`` / ``TactileRegrasp-v0``):

1. **Example 5** (fig. 15): set-points 5, -5, 10, -10, 15 deg in sequence on one object, each set-point
   given when the last run stopped. The object is the first ``rounded_box`` (seeds 0, 1, ...) whose
   blind grasp starts inside the computed friction cone with margin (max |beta| <= 12 deg) -- the
   paper's example also started from a usable grasp. Per stop: internal estimate and true
   orientation, iterations, stop reason, final beta, grip-force error.
2. **100 random unknown objects** (env seeds 0..N-1, random family): gamma_d = +10 and -10 deg from the
   same blind grasp; success = true |gamma - gamma_d| <= 0.5 deg after the stop (95 % Wilson
   interval); stop reasons; estimate error; grip force |F_k - F_d| while manipulating; whether the
   object slipped before the run stopped (in particular before a friction stop).
3. **Combined I_hc + I_gq** (eq. 24-25, w = 0.5/0.5, example 6) on the same objects: final indices,
   iterations, stop reasons.
4. **Figures** like figs. 11-16: examples 1-4 (I_gq, then I_hc, then I_oe to 5 deg clockwise, on four
   families), example 5 and example 6: indices, joints, force, orientation, beta.

Writes ``benchmarks/results/tactile_two_finger.json`` and PNGs in ``benchmarks/results/tactile_two_finger/``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import RESULTS_DIR, format_table, write_json  # noqa: E402

import dexgym  # noqa: E402, F401 - registers the environments
from dexgym.evaluation import wilson_interval  # noqa: E402
from dexgym.experts import make_expert  # noqa: E402
from dexgym.sdh2.objects import generate_object  # noqa: E402

DEG = math.pi / 180
#: episodes of the long examples (s): 10 000 steps at 20 Hz, longer than any run (the env truncates itself)
LONG_S = 500.0
F_D = 5.0
PLOTS = RESULTS_DIR / "tactile_two_finger"


def record(env: gym.Env, expert: Any, obs: Any, info: dict, max_steps: int, log: list) -> tuple[Any, dict, bool]:
    """Step until the expert's run stops (or the object is dropped); append one row per step to ``log``."""
    u = env.unwrapped
    term = False
    for _ in range(max_steps):
        action = expert.act(obs, info)
        dg = expert.diagnostics
        obs, _, term, _, info = env.step(action)
        log.append(
            {
                "phase": dg["phase"],
                "strategy": "+".join(sorted(dg["strategy"])),
                "stop": dg["stop_reason"],
                "iteration": dg["iteration"],
                "I_hc": dg.get("I_hc", np.nan),
                "I_gq": dg.get("I_gq", np.nan),
                "I_oe": dg.get("I_oe", np.nan),
                "I_hc_true": info["I_hc"],
                "I_gq_true": info["I_gq"],
                "q_deg": np.degrees(obs["joint_pos"] if isinstance(obs, dict) else u.joint_pos).tolist(),
                "F_k": info["F_k"],
                "F_solver": info["grip_force"],
                "gamma_est_deg": math.degrees(dg["gamma_est"]),
                "gamma_true_deg": math.degrees(info["gamma"]),
                "beta_est_deg": np.degrees(dg.get("beta_est", [np.nan, np.nan])).tolist(),
                "beta_true_deg": np.degrees(info["beta"]).tolist(),
                "slip": bool(info["slip"].any()),
            }
        )
        if dg["stop_reason"] is not None or term:
            break
    return obs, info, term


def run_summary(log: list, start: int) -> dict[str, Any]:
    """Figures of one run (the rows ``log[start:]``)."""
    rows = log[start:]
    moving = [r for r in rows if r["phase"] == "manipulate" and r["stop"] is None]
    stop_at = next((i for i, r in enumerate(rows) if r["stop"] is not None), len(rows))
    slip_at = next((i for i, r in enumerate(rows) if r["slip"]), None)
    return {
        "stop_reason": rows[-1]["stop"] if rows else None,
        "iterations": rows[-1]["iteration"] if rows else 0,
        "gamma_est_deg": rows[-1]["gamma_est_deg"] if rows else 0.0,
        "gamma_true_deg": rows[-1]["gamma_true_deg"] if rows else 0.0,
        "beta_true_deg": rows[-1]["beta_true_deg"] if rows else [0.0, 0.0],
        "max_grip_error_n": max((abs(r["F_k"] - F_D) for r in moving), default=0.0),
        "max_solver_grip_error_n": max((abs(r["F_solver"] - F_D) for r in moving), default=0.0),
        "mean_grip_error_n": float(np.mean([abs(r["F_k"] - F_D) for r in moving])) if moving else 0.0,
        "slip_before_stop": slip_at is not None and slip_at <= stop_at,
    }


def example5(max_steps: int) -> tuple[dict[str, Any], list]:
    seed = next(
        s
        for s in range(50)
        if np.abs(
            gym.make("dexgym/TactileRotate-v0", object=generate_object(s, "rounded_box")).reset(seed=s)[1]["beta"]
        ).max()
        <= 12 * DEG
    )
    env = gym.make("dexgym/TactileRotate-v0", object=generate_object(seed, "rounded_box"), episode_seconds=LONG_S)
    obs, info = env.reset(seed=seed, options={"gamma_d_deg": 5.0})
    expert = make_expert("tactile_two_finger", env)
    expert.reset(seed)
    log: list = []
    stops = []
    for gd in (5.0, -5.0, 10.0, -10.0, 15.0):
        if gd != 5.0:
            obs = env.unwrapped.set_gamma_d(gd * DEG)
        start = len(log)
        obs, info, term = record(env, expert, obs, info, max_steps, log)
        s = run_summary(log, start)
        stops.append({"setpoint_deg": gd, **s, "start_step": start})
        if term:
            break
    return {"object_seed": seed, "family": "rounded_box", "stops": stops}, log


def random_objects(n: int, max_steps: int) -> dict[str, Any]:
    rotate, combined = [], []
    t0 = time.perf_counter()
    for seed in range(n):
        for gd in (10.0, -10.0):
            env = gym.make("dexgym/TactileRotate-v0")
            obs, info = env.reset(seed=seed, options={"gamma_d_deg": gd})
            expert = make_expert("tactile_two_finger", env)
            expert.reset(seed)
            log: list = []
            obs, info, term = record(env, expert, obs, info, max_steps, log)
            s = run_summary(log, 0)
            err = abs(s["gamma_true_deg"] - gd)
            rotate.append(
                {
                    "seed": seed,
                    "setpoint_deg": gd,
                    "family": info["object_family"],
                    **s,
                    "true_error_deg": err,
                    "estimate_error_deg": abs(s["gamma_est_deg"] - s["gamma_true_deg"]),
                    "success": bool(err <= 0.5 and info["grasped"] and not term),
                    "dropped": bool(term),
                }
            )
        env = gym.make("dexgym/TactileRegrasp-v0")
        obs, info = env.reset(seed=seed, options={"weights": (0.5, 0.5)})
        i0 = {"I_hc": info["I_hc"], "I_gq": info["I_gq"], "I_cq": info["I_cq"]}
        expert = make_expert("tactile_two_finger", env)
        expert.reset(seed)
        log = []
        obs, info, term = record(env, expert, obs, info, max_steps, log)
        s = run_summary(log, 0)
        combined.append(
            {
                "seed": seed,
                "family": info["object_family"],
                **s,
                "initial": i0,
                "final": {"I_hc": info["I_hc"], "I_gq": info["I_gq"], "I_cq": info["I_cq"]},
                "success": bool(info["is_success"]),
                "dropped": bool(term),
            }
        )
    return {"rotate": rotate, "combined": combined, "wall_s": time.perf_counter() - t0}


def sequential_example(seed: int, family: str, max_steps: int) -> tuple[list, list[int]]:
    """Examples 1-4: I_gq, then I_hc, then I_oe to 5 deg clockwise (gamma_d = -5 deg), one object."""
    env = gym.make("dexgym/TactileRotate-v0", object=generate_object(seed, family), episode_seconds=LONG_S)
    obs, info = env.reset(seed=seed, options={"gamma_d_deg": 0.0})
    expert = make_expert("tactile_two_finger", env, strategy="gq")
    expert.reset(seed)
    log: list = []
    marks = []
    for strategy in ("gq", "hc", "oe"):
        marks.append(len(log))
        if strategy == "oe":
            obs = env.unwrapped.set_gamma_d(env.unwrapped.gamma - 5 * DEG)
        expert.begin(strategy)
        obs, info, term = record(env, expert, obs, info, max_steps, log)
        if term:
            break
    return log, marks


def combined_example(seed: int, max_steps: int) -> list:
    env = gym.make("dexgym/TactileRegrasp-v0", object=generate_object(seed, "lobed"))
    obs, info = env.reset(seed=seed, options={"weights": (0.5, 0.5)})
    expert = make_expert("tactile_two_finger", env)
    expert.reset(seed)
    log: list = []
    record(env, expert, obs, info, max_steps, log)
    return log


def plot_run(log: list, marks: list[int], title: str, path: Path, setpoints: list | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = np.arange(len(log))
    fig, ax = plt.subplots(5, 1, figsize=(7, 11), sharex=True)
    ax[0].plot(k, [r["I_hc"] for r in log], "b", label="I_hc")
    ax[0].plot(k, [r["I_gq"] for r in log], "r", label="I_gq (rad)")
    ax[0].plot(k, [r["I_oe"] if "oe" in r["strategy"] else np.nan for r in log], "g", label="I_oe (oe runs)")
    ax[0].set_ylabel("indices (estimates)")
    ax[0].legend(fontsize=7)
    q = np.array([r["q_deg"] for r in log])
    for j, (c, n) in enumerate(zip("brgm", ("q11", "q12", "q21", "q22"), strict=True)):
        ax[1].plot(k, q[:, j], c, label=n)
    ax[1].set_ylabel("joints (deg)")
    ax[1].legend(fontsize=7, ncol=4)
    ax[2].plot(k, [r["F_k"] for r in log], "k", label="F_k (tactile)")
    ax[2].plot(k, [r["F_solver"] for r in log], "0.6", label="solver")
    ax[2].axhline(F_D, ls="--", c="k", lw=0.8)
    ax[2].set_ylabel("force (N)")
    ax[2].legend(fontsize=7)
    ax[3].plot(k, [r["gamma_est_deg"] for r in log], "k", label="gamma estimate")
    ax[3].plot(k, [r["gamma_true_deg"] for r in log], "c--", label="gamma true")
    for sp in setpoints or []:
        ax[3].axhline(sp, ls=":", c="0.5", lw=0.8)
    ax[3].set_ylabel("orientation (deg)")
    ax[3].legend(fontsize=7)
    b = np.array([r["beta_est_deg"] for r in log])
    bt = np.array([r["beta_true_deg"] for r in log])
    ax[4].plot(k, b[:, 0], "b", label="beta1")
    ax[4].plot(k, b[:, 1], "r", label="beta2")
    ax[4].plot(k, bt[:, 0], "b:", lw=0.8, label="beta1 true")
    ax[4].plot(k, bt[:, 1], "r:", lw=0.8, label="beta2 true")
    for sign in (1, -1):
        ax[4].axhline(sign * math.degrees(math.atan(0.4)), ls="--", c="k", lw=0.8)
    ax[4].set_ylabel("beta (deg)")
    ax[4].set_xlabel("iteration (control step)")
    ax[4].legend(fontsize=7, ncol=2)
    for a in ax:
        for m in marks[1:]:
            a.axvline(m, ls=":", c="k", lw=0.8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _rate(rows: list, key: str = "success") -> dict[str, Any]:
    k = sum(bool(r[key]) for r in rows)
    lo, hi = wilson_interval(k, len(rows))
    return {"successes": k, "n": len(rows), "rate": k / max(len(rows), 1), "ci95": [lo, hi]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=100, help="number of random unknown objects")
    parser.add_argument("--max-steps", type=int, default=300, help="steps per manipulation run")
    parser.add_argument("--no-plots", action="store_true")
    args = parser.parse_args()
    if args.objects < 1:
        raise SystemExit(f"--objects={args.objects} must be a positive count")

    ex5, ex5_log = example5(args.max_steps)
    rows5 = []
    for s in ex5["stops"]:
        rows5.append(
            {
                "set-point (deg)": s["setpoint_deg"],
                "stop": s["stop_reason"],
                "iterations": s["iterations"],
                "gamma est (deg)": round(s["gamma_est_deg"], 2),
                "gamma true (deg)": round(s["gamma_true_deg"], 2),
                "true error (deg)": round(abs(s["gamma_true_deg"] - s["setpoint_deg"]), 2),
                "beta1, beta2 (deg)": f"{s['beta_true_deg'][0]:.1f}, {s['beta_true_deg'][1]:.1f}",
                "max |F_k - F_d| (N)": round(s["max_grip_error_n"], 2),
                "slip before stop": s["slip_before_stop"],
            }
        )
    print(f"\nExample 5 (fig. 15): rounded_box seed {ex5['object_seed']}")
    print("paper: +-5 and +-10 reached (I_oe optimal), 15 stopped by the friction limit (beta_1)")
    print(format_table(rows5, list(rows5[0])))

    res = random_objects(args.objects, args.max_steps)
    rot, comb = res["rotate"], res["combined"]
    pos = [r for r in rot if r["setpoint_deg"] > 0]
    neg = [r for r in rot if r["setpoint_deg"] < 0]
    friction = [r for r in rot + comb if r["stop_reason"] == "friction"]
    moving = [r for r in rot if r["iterations"] > 0]
    stops: dict[str, int] = {}
    for r in rot:
        stops[str(r["stop_reason"])] = stops.get(str(r["stop_reason"]), 0) + 1
    reached = [r for r in rot if r["stop_reason"] == "optimal"]
    summary = {
        "rotate_+-10": _rate(rot),
        "rotate_+10": _rate(pos),
        "rotate_-10": _rate(neg),
        "rotate_stop_reasons": stops,
        "rotate_true_error_deg_when_optimal": {
            "median": float(np.median([r["true_error_deg"] for r in reached])) if reached else None,
            "p95": float(np.percentile([r["true_error_deg"] for r in reached], 95)) if reached else None,
            "within_0.5": _rate(reached, "success") if reached else None,
        },
        "estimate_error_deg": {
            "median": float(np.median([r["estimate_error_deg"] for r in rot])),
            "p95": float(np.percentile([r["estimate_error_deg"] for r in rot], 95)),
        },
        "grip_within_1n_while_manipulating": _rate([{"ok": r["max_grip_error_n"] <= 1.0} for r in moving], "ok"),
        "grip_mean_abs_error_n": float(np.mean([r["mean_grip_error_n"] for r in moving])) if moving else None,
        "friction_stop_before_any_slip": _rate([{"ok": not r["slip_before_stop"]} for r in friction], "ok"),
        "any_slip_before_stop_all_runs": _rate([{"s": r["slip_before_stop"]} for r in rot + comb], "s"),
        "dropped": sum(r["dropped"] for r in rot + comb),
        "combined_success": _rate(comb),
        "combined_iterations": {
            "min": int(min(r["iterations"] for r in comb)),
            "median": float(np.median([r["iterations"] for r in comb])),
            "max": int(max(r["iterations"] for r in comb)),
        },
        "combined_final_indices_median": {
            k: float(np.median([r["final"][k] for r in comb])) for k in ("I_hc", "I_gq", "I_cq")
        },
        "combined_initial_indices_median": {
            k: float(np.median([r["initial"][k] for r in comb])) for k in ("I_hc", "I_gq", "I_cq")
        },
        "combined_stop_reasons": {
            s: sum(1 for r in comb if str(r["stop_reason"]) == s) for s in {str(r["stop_reason"]) for r in comb}
        },
        "wall_s": res["wall_s"],
    }
    lo, hi = summary["rotate_+-10"]["ci95"]
    table = [
        {
            "measure": "rotate to +-10 deg: success (true error <= 0.5 deg)",
            "ours": f"{summary['rotate_+-10']['rate']:.2f} [{lo:.2f}, {hi:.2f}] (n={len(rot)})",
            "paper": "+-10 reached on its example-5 object",
        },
        {
            "measure": "  +10 / -10",
            "ours": f"{summary['rotate_+10']['rate']:.2f} / {summary['rotate_-10']['rate']:.2f}",
            "paper": "",
        },
        {"measure": "  stop reasons", "ours": str(stops), "paper": "optimal at +-5, +-10; friction at 15"},
        {
            "measure": "  true error when the run stopped 'optimal' (median, p95)",
            "ours": f"{summary['rotate_true_error_deg_when_optimal']['median']:.2f}, "
            f"{summary['rotate_true_error_deg_when_optimal']['p95']:.2f} deg",
            "paper": "target 0.5 deg",
        },
        {
            "measure": "  |internal estimate - true| (median, p95)",
            "ours": f"{summary['estimate_error_deg']['median']:.2f}, {summary['estimate_error_deg']['p95']:.2f} deg",
            "paper": "fig. 15c: close (numbers in the figure)",
        },
        {
            "measure": "grip force within +-1 N of F_d while manipulating (runs)",
            "ours": f"{summary['grip_within_1n_while_manipulating']['rate']:.2f}, "
            f"mean |F_k - F_d| {summary['grip_mean_abs_error_n']:.2f} N",
            "paper": "figs. 11-16h: F_k around F_d = 5 N",
        },
        {
            "measure": "friction stop fired before any slip",
            "ours": f"{summary['friction_stop_before_any_slip']['successes']}/"
            f"{summary['friction_stop_before_any_slip']['n']}",
            "paper": "example 5: stopped before slipping",
        },
        {
            "measure": "runs with slip before their stop (all runs)",
            "ours": f"{summary['any_slip_before_stop_all_runs']['successes']}/"
            f"{summary['any_slip_before_stop_all_runs']['n']}, dropped {summary['dropped']}",
            "paper": "no object fell",
        },
        {
            "measure": "combined 0.5 I_hc + 0.5 I_gq: iterations (min/median/max)",
            "ours": f"{summary['combined_iterations']['min']}/{summary['combined_iterations']['median']:.0f}/"
            f"{summary['combined_iterations']['max']}",
            "paper": "38 (example 6); runs 16-95",
        },
        {
            "measure": "  I_hc, I_gq (rad), I_cq: median initial -> final",
            "ours": ", ".join(
                f"{summary['combined_initial_indices_median'][k]:.3f} -> "
                f"{summary['combined_final_indices_median'][k]:.3f}"
                for k in ("I_hc", "I_gq", "I_cq")
            ),
            "paper": "beta -> 0, joints -> Q0 (fig. 16)",
        },
        {
            "measure": "  stop reasons; success (I_cq down >= 20 %)",
            "ours": f"{summary['combined_stop_reasons']}; {summary['combined_success']['rate']:.2f}",
            "paper": "no improvement in 10 iterations",
        },
    ]
    print(f"\n{args.objects} random unknown objects ({res['wall_s']:.0f} s):")
    print(format_table(table, ["measure", "ours", "paper"]))

    plots = []
    if not args.no_plots:
        plot_run(
            ex5_log,
            [s["start_step"] for s in ex5["stops"]],
            "Example 5 (fig. 15): set-points 5, -5, 10, -10, 15 deg",
            PLOTS / "example5.png",
            [5, -5, 10, -10, 15],
        )
        plots.append("example5.png")
        for i, family in enumerate(("toothed", "lobed", "stadium", "polygon"), start=1):
            seed = next(
                s
                for s in range(50)
                if np.abs(
                    gym.make("dexgym/TactileRotate-v0", object=generate_object(s, family)).reset(seed=s)[1]["beta"]
                ).max()
                <= 15 * DEG
            )
            log, marks = sequential_example(seed, family, args.max_steps)
            plot_run(
                log,
                marks,
                f"Example {i} (fig. {10 + i}): {family} seed {seed}: I_gq, I_hc, I_oe",
                PLOTS / f"example{i}.png",
            )
            plots.append(f"example{i}.png")
        log = combined_example(0, args.max_steps)
        plot_run(log, [0], "Example 6 (fig. 16): I_cq = 0.5 I_hc + 0.5 I_gq", PLOTS / "example6.png")
        plots.append("example6.png")
        print(f"\nplots: {', '.join(str(PLOTS / p) for p in plots)}")

    path = write_json(
        "tactile_two_finger",
        {
            "example5": ex5,
            "summary": summary,
            "rotate_runs": rot,
            "combined_runs": comb,
            "plots": [str(PLOTS / p) for p in plots],
            "objects": args.objects,
        },
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
