"""Seed 004's reactive tactile manipulation on unknown objects: the paper's examples, friction from touch, 100 objects.

    python benchmarks/tactile_two_finger.py [--objects 100] [--first-seed 0] [--seeds-per-mu 3] [--experts expert ...]
        [--no-plots]

What it measures (the expert ``tactile_two_finger`` on ``TactileRotate-v0`` / ``TactileRegrasp-v0``; the
default expert measures the friction by its grip-release probe, ``paper`` is the same expert with the
paper's assumed mu = 0.4 and eq. 25 as printed):

1. **Example 5** (fig. 15): set-points 5, -5, 10, -10, 15 deg in sequence on one object, each given when
   the last run stopped; the object is the first ``rounded_box`` (seeds 0, 1, ...) whose blind grasp starts
   with max |beta| <= 12 deg (the paper's example also started from a usable grasp). Both experts.
2. **Example 6** (fig. 16): I_cq = 0.5 I_hc + 0.5 I_gq (eqs. 24-25) on the first ``lobed`` object whose blind
   grasp has max |beta| >= 8 deg (something to improve, as the paper's); iterations, stop, beta and the
   indices before and after, both experts.
3. **Friction from touch**: objects of known mu (0.3, 0.5, 0.8), every family, ``--seeds-per-mu`` seeds:
   the probe's estimate, its error, whether it is a bound, steps, the slip it caused.
4. **100 random unknown objects** (env seeds 0..N-1, default ``gym.make``: random family, its 10 s episode; from
   ``--first-seed`` on for objects the expert was not tuned on, written to their own JSON):
   Rotate to +10 and -10 deg from the same blind grasp (success = true |gamma - gamma_d| <= 0.5 deg when the
   episode ends, grasped, not dropped; 95 % Wilson intervals); the true error of runs that report success;
   friction stops and slip (> 5 mm/s) during manipulation before the stop; the probe's own slip; drops.
   Regrasp with w = (0.5, 0.5) (example 6's), (1, 0) and (0, 1): success = the env's (true I_cq >= 20 %
   below its start), runs that end worse than they began, iterations. Per family and per strategy, each
   for the expert and ``paper``; Rotate also with the paper's expert told the true mu (``mu_assumed=0.8``)
   and with the expert's friction stop out of the way (``no friction stop``: ``mu_assumed=1000``, no probe; what
   rolling the object reaches on these objects when friction never stops a run -- the method's ceiling);
   the combined Regrasp also with the expert's earlier combination (``rate-weighted sum``).
5. **Ten seeded default episodes** per id (seeds 0-9, ``dexgym.evaluation.evaluate``).
6. **Figures** like figs. 11-16: examples 1-4 (I_gq, then I_hc, then I_oe to 5 deg clockwise, on four
   families), 5 and 6: indices, joints, force, orientation, beta; with the population, its success per family
   (``<json name>_families.png``).

Writes ``benchmarks/results/tactile_two_finger.json`` (``tactile_two_finger_seeds<first>-<last>.json`` from another
``--first-seed``) and PNGs in ``benchmarks/results/tactile_two_finger/``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import RESULTS_DIR, format_table, write_json  # noqa: E402

import dexgym  # noqa: E402, F401 - registers the environments
from dexgym.evaluation import evaluate, wilson_interval  # noqa: E402
from dexgym.experts import make_expert  # noqa: E402
from dexgym.sdh2.objects import FAMILIES, generate_object  # noqa: E402

DEG = math.pi / 180
#: episodes of the long examples (s): 10 000 steps at 20 Hz, longer than any run (the env truncates itself)
LONG_S = 500.0
F_D = 5.0
SLIP_M_S = 0.005  # the environments' slip threshold
PLOTS = RESULTS_DIR / "tactile_two_finger"
#: the experts compared: the default, and seed 004 as printed (assumed mu, eq. 25's plain sum, its stops only)
_PAPER = {"combination": "paper", "friction_blends": (), "return_to_best": False, "tangent_steps": False}
_PAPER |= {"edge_margin_m": 0.0, "max_travel_m": 1.0, "reach_shift_m": 0.0, "rolling_contacts": False}
EXPERTS: dict[str, dict[str, Any]] = {
    "expert": {},
    "paper": {"mu_assumed": 0.4, **_PAPER},
    "paper, true mu": {"mu_assumed": 0.8, **_PAPER},
    "rate-weighted sum": {"combination": "sensitivity"},
    # the default expert with a cone of atan(1000) = 89.9 deg: no run stops on friction (and none probes): the
    # ceiling of seed 004's rolling manipulation on these objects, whatever the friction estimate and its stop
    "no friction stop": {"mu_assumed": 1000.0},
}
#: the experts that run Rotate on the random objects (a combination acts only where two strategies combine)
ROTATE_EXPERTS = ("expert", "paper", "paper, true mu", "no friction stop")


def record(env: gym.Env, expert: Any, obs: Any, info: dict, max_steps: int, log: list) -> tuple[Any, dict, bool]:
    """Step until the expert's run is over (stopped and settled), the object drops or the episode ends.

    Appends one row per step to ``log``; returns the last observation, info and whether it dropped.
    """
    u = env.unwrapped
    term = False
    for _ in range(max_steps):
        action = expert.act(obs, info)
        dg = expert.diagnostics
        obs, _, term, trunc, info = env.step(action)
        log.append(
            {
                "phase": dg["phase"],
                "strategy": "+".join(sorted(dg["strategy"])),
                "stop": dg["stop_reason"],
                "iteration": dg["iteration"],
                "I_hc": dg.get("I_hc", np.nan),
                "I_gq": dg.get("I_gq", np.nan),
                "I_oe": dg.get("I_oe", np.nan),
                "index": dg.get("index", np.nan),
                "I_hc_true": info["I_hc"],
                "I_gq_true": info["I_gq"],
                "q_deg": np.degrees(obs["joint_pos"] if isinstance(obs, dict) else u.joint_pos).tolist(),
                "F_k": info["F_k"],
                "F_solver": info["grip_force"],
                "gamma_est_deg": math.degrees(dg["gamma_est"]),
                "gamma_true_deg": math.degrees(info["gamma"]),
                "beta_est_deg": np.degrees(dg.get("beta_est", [np.nan, np.nan])).tolist(),
                "beta_true_deg": np.degrees(info["beta"]).tolist(),
                "slip_speed": float(np.max(info["slip_speed"])),
                "mu_limit": dg["mu_limit"],
            }
        )
        if dg["run_over"] or term or trunc:
            break
    return obs, info, term


def run_summary(log: list, start: int) -> dict[str, Any]:
    """Figures of one run (the rows ``log[start:]``): the probe's rows apart from the manipulation's."""
    rows = log[start:]
    probe = [r for r in rows if r["phase"] in ("probe", "regrip")]
    manip = [r for r in rows if r["phase"] == "manipulate"]
    moving = [r for r in manip if r["stop"] is None]
    stop_at = next((i for i, r in enumerate(manip) if r["stop"] is not None), len(manip))
    stop = next((r["stop"] for r in manip if r["stop"] is not None), None)
    return {
        "stop_reason": stop,
        "iterations": rows[-1]["iteration"] if rows else 0,
        "probe_steps": len(probe),
        "probe_max_slip_m_s": max((r["slip_speed"] for r in probe), default=0.0),
        "gamma_est_deg": rows[-1]["gamma_est_deg"] if rows else 0.0,
        "gamma_true_deg": rows[-1]["gamma_true_deg"] if rows else 0.0,
        "beta_true_deg": rows[-1]["beta_true_deg"] if rows else [0.0, 0.0],
        "max_grip_error_n": max((abs(r["F_k"] - F_D) for r in moving), default=0.0),
        "mean_grip_error_n": float(np.mean([abs(r["F_k"] - F_D) for r in moving])) if moving else 0.0,
        "slip_before_stop": any(r["slip_speed"] > SLIP_M_S for r in manip[: stop_at + 1]),
        "mu_limit": rows[-1]["mu_limit"] if rows else math.nan,
    }


def _first_seed(family: str, test: Callable[[np.ndarray], bool]) -> int:
    """The first seed of ``family`` whose blind grasp passes ``test(beta)`` (true contact angles, rad)."""
    for s in range(60):
        info = gym.make("dexgym/TactileRotate-v0", object=generate_object(s, family)).reset(seed=s)[1]
        if test(np.abs(info["beta"])):
            return s
    raise RuntimeError(f"no {family} object in 60 seeds passes the example's test")


def example5(kwargs: dict, max_steps: int) -> tuple[dict[str, Any], list]:
    seed = _first_seed("rounded_box", lambda b: b.max() <= 12 * DEG)
    env = gym.make("dexgym/TactileRotate-v0", object=generate_object(seed, "rounded_box"), episode_seconds=LONG_S)
    obs, info = env.reset(seed=seed, options={"gamma_d_deg": 5.0})
    expert = make_expert("tactile_two_finger", env, **kwargs)
    expert.reset(seed)
    log: list = []
    stops = []
    for gd in (5.0, -5.0, 10.0, -10.0, 15.0):
        if gd != 5.0:
            obs = env.unwrapped.set_gamma_d(gd * DEG)
        start = len(log)
        obs, info, term = record(env, expert, obs, info, max_steps, log)
        stops.append({"setpoint_deg": gd, **run_summary(log, start), "start_step": start})
        if term:
            break
    return {"object_seed": seed, "family": "rounded_box", "stops": stops}, log


def example6(kwargs: dict, max_steps: int) -> tuple[dict[str, Any], list]:
    seed = _first_seed("lobed", lambda b: b.max() >= 8 * DEG)
    env = gym.make("dexgym/TactileRegrasp-v0", object=generate_object(seed, "lobed"), episode_seconds=LONG_S)
    obs, info = env.reset(seed=seed, options={"weights": (0.5, 0.5)})
    first = {k: info[k] for k in ("I_hc", "I_gq", "I_cq")} | {"beta_deg": np.degrees(info["beta"]).tolist()}
    expert = make_expert("tactile_two_finger", env, **kwargs)
    expert.reset(seed)
    log: list = []
    obs, info, term = record(env, expert, obs, info, max_steps, log)
    last = {k: info[k] for k in ("I_hc", "I_gq", "I_cq")} | {"beta_deg": np.degrees(info["beta"]).tolist()}
    # the expert's own estimate from the pads (what the paper's fig. 16 plots), beside the simulator's beta
    last["beta_est_deg"] = log[-1]["beta_est_deg"] if log else [math.nan, math.nan]
    s = run_summary(log, 0)
    return {"object_seed": seed, "family": "lobed", "initial": first, "final": last, **s, "dropped": term}, log


def friction_estimates(seeds_per_mu: int) -> list[dict[str, Any]]:
    """The probe on objects of known mu: every family, mu 0.3 / 0.5 / 0.8, ``seeds_per_mu`` seeds each."""
    rows = []
    for mu in (0.3, 0.5, 0.8):
        for family in FAMILIES:
            for seed in range(seeds_per_mu):
                obj = generate_object(seed, family, friction=mu)
                env = gym.make("dexgym/TactileRotate-v0", object=obj)
                obs, info = env.reset(seed=seed, options={"gamma_d_deg": 0.0})
                gamma0 = info["gamma"]
                expert = make_expert("tactile_two_finger", env)
                expert.reset(seed)
                slip, term = 0.0, False
                for _ in range(120):
                    obs, _, term, _, info = env.step(expert.act(obs, info))
                    dg = expert.diagnostics
                    slip = max(slip, float(np.max(info["slip_speed"])))
                    if dg["phase"] == "manipulate" or term:
                        break
                est = dg["mu_estimate"]
                rows.append(
                    {
                        "mu": mu,
                        "family": family,
                        "seed": seed,
                        "mass_kg": obj.mass_kg,
                        "estimate": est,
                        "error": None if est is None else est - mu,
                        "bounded": dg["friction_source"] != "probe",
                        "probe_steps": dg["probe_steps"],
                        "max_slip_m_s": slip,
                        "gamma_change_deg": math.degrees(info["gamma"] - gamma0),
                        "dropped": bool(term),
                    }
                )
    return rows


def _rotate_run(seed: int, gd: float, kwargs: dict) -> dict[str, Any]:
    env = gym.make("dexgym/TactileRotate-v0")
    obs, info = env.reset(seed=seed, options={"gamma_d_deg": gd})
    expert = make_expert("tactile_two_finger", env, **kwargs)
    expert.reset(seed)
    log: list = []
    obs, info, term = record(env, expert, obs, info, 10_000, log)
    s = run_summary(log, 0)
    err = abs(math.degrees(info["gamma"]) - gd)
    return {
        "seed": seed,
        "setpoint_deg": gd,
        "family": info["object_family"],
        **s,
        "true_error_deg": err,
        "estimate_error_deg": abs(s["gamma_est_deg"] - s["gamma_true_deg"]),
        "success": bool(err <= 0.5 and info["grasped"] and not term),
        "dropped": bool(term),
    }


def _regrasp_run(seed: int, weights: tuple[float, float], kwargs: dict) -> dict[str, Any]:
    env = gym.make("dexgym/TactileRegrasp-v0")
    obs, info = env.reset(seed=seed, options={"weights": weights})
    i0 = {k: info[k] for k in ("I_hc", "I_gq", "I_cq")}
    expert = make_expert("tactile_two_finger", env, **kwargs)
    expert.reset(seed)
    log: list = []
    obs, info, term = record(env, expert, obs, info, 10_000, log)
    s = run_summary(log, 0)
    final = {k: info[k] for k in ("I_hc", "I_gq", "I_cq")}
    return {
        "seed": seed,
        "weights": list(weights),
        "family": info["object_family"],
        **s,
        "initial": i0,
        "final": final,
        "change": final["I_cq"] / max(i0["I_cq"], 1e-9) - 1.0,
        "worse": bool(final["I_cq"] > i0["I_cq"]),
        "success": bool(info["is_success"]),
        "dropped": bool(term),
    }


REGRASP_GOALS = {"hc+gq (0.5, 0.5)": (0.5, 0.5), "hc (1, 0)": (1.0, 0.0), "gq (0, 1)": (0.0, 1.0)}
#: the Regrasp goals each expert runs: the earlier rate-weighted sum of eq. 25's steps only where it differs
#: from the default expert's descent of I_cq (the combined goal)
REGRASP_EXPERT_GOALS = {
    "expert": tuple(REGRASP_GOALS),
    "paper": tuple(REGRASP_GOALS),
    "rate-weighted sum": ("hc+gq (0.5, 0.5)",),
}


def random_objects(
    n: int, experts: list[str], after_object: Callable[[dict], None] | None = None, first_seed: int = 0
) -> dict[str, Any]:
    """Rotate (every name in ``experts``) and Regrasp (``expert`` / ``paper`` among them) on env seeds
    ``first_seed .. first_seed + n - 1``.

    Object by object; ``after_object(out)`` is called after each (``out["objects_done"]`` of them), so a run
    stopped early keeps every finished object.
    """
    rotate_experts = [e for e in experts if e in ROTATE_EXPERTS]
    regrasp_goals = {e: REGRASP_EXPERT_GOALS[e] for e in experts if e in REGRASP_EXPERT_GOALS}
    out: dict[str, Any] = {
        "rotate": {name: [] for name in rotate_experts},
        "regrasp": {name: {goal: [] for goal in goals} for name, goals in regrasp_goals.items()},
        "objects_done": 0,
    }
    t0 = time.perf_counter()
    for k, seed in enumerate(range(first_seed, first_seed + n)):
        for name in rotate_experts:
            out["rotate"][name] += [_rotate_run(seed, gd, EXPERTS[name]) for gd in (10.0, -10.0)]
        for name, goals in regrasp_goals.items():
            for goal in goals:
                out["regrasp"][name][goal].append(_regrasp_run(seed, REGRASP_GOALS[goal], EXPERTS[name]))
        out["objects_done"] = k + 1
        out["wall_s"] = time.perf_counter() - t0
        print(f"  object {k + 1}/{n} (env seed {seed}): {out['wall_s']:.0f} s", flush=True)
        if after_object is not None:
            after_object(out)
    return out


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


def plot_run(log: list, marks: list[int], title: str, path: Path, setpoints: list | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = np.arange(len(log))
    fig, ax = plt.subplots(5, 1, figsize=(7, 11), sharex=True)
    ax[0].plot(k, [r["I_hc"] for r in log], "b", label="I_hc")
    ax[0].plot(k, [r["I_gq"] for r in log], "r", label="I_gq (rad)")
    if any("+" in r["strategy"] for r in log):
        ax[0].plot(k, [r["index"] if "+" in r["strategy"] else np.nan for r in log], "k", label="I_cq")
        ax[0].plot(k, [0.5 * (r["I_hc_true"] + r["I_gq_true"]) for r in log], "k:", lw=0.8, label="I_cq true")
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
    limit = np.degrees(np.arctan([r["mu_limit"] for r in log]))
    ax[4].plot(k, limit, "k--", lw=0.8, label="friction limit")
    ax[4].plot(k, -limit, "k--", lw=0.8)
    ax[4].set_ylabel("beta (deg)")
    ax[4].set_xlabel("control step (probe, then one iteration per step)")
    ax[4].legend(fontsize=7, ncol=3)
    for a in ax:
        for m in marks[1:]:
            a.axvline(m, ls=":", c="k", lw=0.8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_families(tables: dict[str, Any], title: str, path: Path) -> None:
    """Success per object family with 95 % Wilson intervals: Rotate for each expert run, Regrasp for each goal."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("Rotate +-10 deg", {name: s["by_family"] for name, s in tables["rotate_summary"].items()})]
    regrasp = {
        f"{g} ({name})": s["by_family"] for name, goals in tables["regrasp_summary"].items() for g, s in goals.items()
    }
    if regrasp:
        panels.append(("Regrasp: I_cq >= 20 % lower", regrasp))
    fig, axes = plt.subplots(len(panels), 1, figsize=(11, 3.6 * len(panels)), squeeze=False)
    x = np.arange(len(FAMILIES))
    for ax, (label, series) in zip(axes[:, 0], panels, strict=True):
        width = 0.8 / max(len(series), 1)
        for j, (name, by_family) in enumerate(series.items()):
            rates = np.array([by_family[f]["rate"] for f in FAMILIES])
            ci = np.array([by_family[f]["ci95"] for f in FAMILIES], dtype=float)
            err = np.nan_to_num(np.stack([rates - ci[:, 0], ci[:, 1] - rates]))
            counts = [f"{by_family[f]['successes']}/{by_family[f]['n']}" for f in FAMILIES]
            bars = ax.bar(x + (j - (len(series) - 1) / 2) * width, rates, width, yerr=err, capsize=2, label=name)
            ax.bar_label(bars, counts, fontsize=6, padding=8, rotation=90 if len(series) > 2 else 0)
        ax.set_xticks(x, FAMILIES)
        ax.set_ylim(0, 1.3)
        ax.set_ylabel("success")
        ax.set_title(label, fontsize=9)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _rate(rows: list, key: str = "success") -> dict[str, Any]:
    k = sum(bool(r[key]) for r in rows)
    lo, hi = wilson_interval(k, len(rows)) if rows else (math.nan, math.nan)
    return {"successes": k, "n": len(rows), "rate": k / max(len(rows), 1), "ci95": [lo, hi]}


def _fmt(rate: dict[str, Any]) -> str:
    lo, hi = rate["ci95"]
    return f"{rate['successes']}/{rate['n']} ({100 * rate['rate']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}])"


def _count(rows: list, key: str) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in rows:
        out[str(r[key])] = out.get(str(r[key]), 0) + 1
    return dict(sorted(out.items()))


def rotate_summary(rows: list) -> dict[str, Any]:
    reported = [r for r in rows if r["stop_reason"] == "optimal"]
    friction = [r for r in rows if r["stop_reason"] == "friction"]
    moving = [r for r in rows if r["iterations"] > 0]
    return {
        "reached": _rate(rows),
        "by_family": {f: _rate([r for r in rows if r["family"] == f]) for f in FAMILIES},
        "stop_reasons": _count(rows, "stop_reason"),
        "reported_success_within_0.5": _rate([{"ok": r["true_error_deg"] <= 0.5} for r in reported], "ok"),
        "reported_success_true_error_deg": {
            "median": float(np.median([r["true_error_deg"] for r in reported])) if reported else None,
            "max": float(np.max([r["true_error_deg"] for r in reported])) if reported else None,
        },
        "friction_stop_before_any_slip": _rate([{"ok": not r["slip_before_stop"]} for r in friction], "ok"),
        "manipulation_slip_before_stop": _rate([{"s": r["slip_before_stop"]} for r in rows], "s"),
        "probe_slip_over_5mm_s": _rate([{"s": r["probe_max_slip_m_s"] > SLIP_M_S} for r in rows], "s"),
        "probe_max_slip_mm_s": 1e3 * max((r["probe_max_slip_m_s"] for r in rows), default=0.0),
        "dropped": sum(r["dropped"] for r in rows),
        "grip_mean_abs_error_n": float(np.mean([r["mean_grip_error_n"] for r in moving])) if moving else None,
        "probe_steps_median": float(np.median([r["probe_steps"] for r in rows])),
        "iterations_median": float(np.median([r["iterations"] for r in rows])),
    }


def regrasp_summary(rows: list) -> dict[str, Any]:
    return {
        "improved_20pct": _rate(rows),
        "by_family": {f: _rate([r for r in rows if r["family"] == f]) for f in FAMILIES},
        "worse": sum(r["worse"] for r in rows),
        "median_change": float(np.median([r["change"] for r in rows])),
        "iterations": {
            "min": int(min(r["iterations"] for r in rows)),
            "median": float(np.median([r["iterations"] for r in rows])),
            "max": int(max(r["iterations"] for r in rows)),
        },
        "stop_reasons": _count(rows, "stop_reason"),
        "dropped": sum(r["dropped"] for r in rows),
        "probe_steps_median": float(np.median([r["probe_steps"] for r in rows])),
    }


def print_examples(ex5: dict[str, dict], ex6: dict[str, dict]) -> list[dict]:
    rows = []
    for name, ex in ex5.items():
        for s in ex["stops"]:
            rows.append(
                {
                    "example": f"5 ({name})",
                    "set-point / goal": f"{s['setpoint_deg']:+.0f} deg",
                    "stop": s["stop_reason"],
                    "iterations": s["iterations"],
                    "result": f"gamma {s['gamma_est_deg']:+.2f} est, {s['gamma_true_deg']:+.2f} true",
                    "final beta (deg)": f"{s['beta_true_deg'][0]:+.1f}, {s['beta_true_deg'][1]:+.1f}",
                    "slip before stop": s["slip_before_stop"],
                }
            )
    for name, ex in ex6.items():
        b0, b1 = ex["initial"]["beta_deg"], ex["final"]["beta_deg"]
        rows.append(
            {
                "example": f"6 ({name})",
                "set-point / goal": "0.5 I_hc + 0.5 I_gq",
                "stop": ex["stop_reason"],
                "iterations": ex["iterations"],
                "result": f"I_cq {ex['initial']['I_cq']:.3f} -> {ex['final']['I_cq']:.3f}, I_hc "
                f"{ex['initial']['I_hc']:.3f} -> {ex['final']['I_hc']:.3f}",
                "final beta (deg)": f"{b0[0]:+.1f}, {b0[1]:+.1f} -> {b1[0]:+.1f}, {b1[1]:+.1f} (pads' estimate "
                f"{ex['final']['beta_est_deg'][0]:+.1f}, {ex['final']['beta_est_deg'][1]:+.1f})",
                "slip before stop": ex["slip_before_stop"],
            }
        )
    print(f"\nExamples 5 (fig. 15, rounded_box seed {ex5['expert']['object_seed']}) and 6 (fig. 16, lobed seed "
          f"{ex6['expert']['object_seed']}); paper: +-5, +-10 reached, 15 stopped by friction; "
          "example 6 beta -> 0 in 38 iterations, stopped after 10 without improvement")  # fmt: skip
    print(format_table(rows, list(rows[0])))
    return rows


PARTS = ("seeded", "examples", "friction", "population", "plots")


def friction_rows(fr: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for mu in (0.3, 0.5, 0.8):
        sel = [r for r in fr if r["mu"] == mu]
        err = np.array([abs(r["error"]) for r in sel])
        rows.append(
            {
                "true mu": mu,
                "objects": len(sel),
                "estimate (median, min-max)": f"{np.median([r['estimate'] for r in sel]):.3f} "
                f"({min(r['estimate'] for r in sel):.3f}-{max(r['estimate'] for r in sel):.3f})",
                "|error| <= 0.1": f"{int((err <= 0.1).sum())}/{len(sel)}",
                "lower bounds (cap)": sum(r["bounded"] for r in sel),
                "probe steps (median)": float(np.median([r["probe_steps"] for r in sel])),
                "slip > 5 mm/s": sum(r["max_slip_m_s"] > SLIP_M_S for r in sel),
                "max |gamma change| (deg)": max(abs(r["gamma_change_deg"]) for r in sel),
                "dropped": sum(r["dropped"] for r in sel),
            }
        )
    return rows


def population_tables(res: dict[str, Any]) -> dict[str, Any]:
    """Summaries and the two printed tables (per strategy, per family) of :func:`random_objects`' runs."""
    rot = {name: rotate_summary(rows) for name, rows in res["rotate"].items()}
    reg = {name: {g: regrasp_summary(rows) for g, rows in goals.items()} for name, goals in res["regrasp"].items()}
    table = []
    for name, s in rot.items():
        table.append(
            {
                "strategy": f"Rotate +-10 deg ({name})",
                "success": _fmt(s["reached"]),
                "stops": str(s["stop_reasons"]),
                "notes": f"reported successes within 0.5 deg {s['reported_success_within_0.5']['successes']}/"
                f"{s['reported_success_within_0.5']['n']}; friction stops before any slip "
                f"{s['friction_stop_before_any_slip']['successes']}/{s['friction_stop_before_any_slip']['n']}; "
                f"slip while manipulating {s['manipulation_slip_before_stop']['successes']}; "
                f"probe slip > 5 mm/s {s['probe_slip_over_5mm_s']['successes']}; dropped {s['dropped']}",
            }
        )
    for name, goals in reg.items():
        for g, s in goals.items():
            it = s["iterations"]
            table.append(
                {
                    "strategy": f"Regrasp {g} ({name})",
                    "success": _fmt(s["improved_20pct"]),
                    "stops": str(s["stop_reasons"]),
                    "notes": f"iterations {it['min']}/{it['median']:.0f}/{it['max']}; median change "
                    f"{100 * s['median_change']:+.0f} %; ended worse {s['worse']}; dropped {s['dropped']}",
                }
            )
    fam_rows = []
    for f in FAMILIES:
        row: dict[str, Any] = {"family": f}
        for name, s in rot.items():
            r = s["by_family"][f]
            row[f"rotate ({name})"] = f"{r['successes']}/{r['n']}"
        for name, goals in reg.items():
            for g, s in goals.items():
                r = s["by_family"][f]
                row[f"{g.split(' ')[0]} ({name})"] = f"{r['successes']}/{r['n']}"
        fam_rows.append(row)
    return {"rotate_summary": rot, "regrasp_summary": reg, "summary_table": table, "family_table": fam_rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=100, help="number of random unknown objects")
    parser.add_argument("--first-seed", type=int, default=0, help="env seed of the first random object")
    parser.add_argument("--seeds-per-mu", type=int, default=3, help="objects per family and mu for the probe table")
    parser.add_argument("--max-steps", type=int, default=300, help="steps per run of the examples")
    parser.add_argument("--no-plots", action="store_true", help="the same as leaving 'plots' out of --parts")
    parser.add_argument(
        "--experts",
        nargs="+",
        default=list(EXPERTS),
        help=f"experts run on the random objects (default all: {', '.join(map(repr, EXPERTS))}); "
        "Rotate runs 'expert' and both 'paper' among them, Regrasp 'expert', 'paper' and (the combined goal "
        "only) 'rate-weighted sum'",
    )
    parser.add_argument(
        "--parts",
        nargs="+",
        default=list(PARTS),
        help=f"what to run, always in this order (default all): {' '.join(PARTS)}; the JSON is rewritten after "
        "each part and after each random object, so a run stopped early keeps what it finished",
    )
    args = parser.parse_args()
    if args.objects < 1 or args.seeds_per_mu < 1:
        raise SystemExit(f"--objects={args.objects} and --seeds-per-mu={args.seeds_per_mu} must be positive counts")
    if args.first_seed < 0:
        raise SystemExit(f"--first-seed={args.first_seed} must be an env seed >= 0")
    for flag, given, known in (("--experts", args.experts, EXPERTS), ("--parts", args.parts, PARTS)):
        unknown = [e for e in given if e not in known]
        if unknown:
            raise SystemExit(f"{flag} {unknown} unknown; expected some of {list(known)}")
    parts = [p for p in PARTS if p in args.parts and not (p == "plots" and args.no_plots)]
    t_start = time.perf_counter()
    out: dict[str, Any] = {"parts": parts, "objects": args.objects, "first_seed": args.first_seed,
                           "population_experts": args.experts}  # fmt: skip
    last = args.first_seed + args.objects - 1
    # the JSON's name, not ``name``: the loops below name experts with that
    json_name = "tactile_two_finger" if args.first_seed == 0 else f"tactile_two_finger_seeds{args.first_seed}-{last}"

    def save() -> Path:
        return write_json(json_name, out | {"wall_s": time.perf_counter() - t_start})

    if "seeded" in parts:
        seeded = {}
        for env_id in ("dexgym/TactileRotate-v0", "dexgym/TactileRegrasp-v0"):
            r = evaluate("tactile_two_finger", env_id, 10, seed=0)
            seeded[env_id] = {"successes": round(r.success_rate * 10), "n": 10, "ci95": list(r.success_ci95)}
        counts = ", ".join(f"{k}: {v['successes']}/10" for k, v in seeded.items())
        print(f"\nTen seeded default episodes (seeds 0-9): {counts}", flush=True)
        out["ten_seeded_episodes"] = seeded
        save()

    ex5, ex5_logs, ex6, ex6_logs = {}, {}, {}, {}
    if "examples" in parts:
        for name in ("expert", "paper"):
            ex5[name], ex5_logs[name] = example5(EXPERTS[name], args.max_steps)
            ex6[name], ex6_logs[name] = example6(EXPERTS[name], args.max_steps)
        out |= {"examples": print_examples(ex5, ex6), "example5": ex5, "example6": ex6}
        save()

    if "friction" in parts:
        fr = friction_estimates(args.seeds_per_mu)
        fr_rows = friction_rows(fr)
        print("\nFriction from touch: the grip-release probe on objects of known mu (every family)")
        print(format_table(fr_rows, list(fr_rows[0])), flush=True)
        out |= {"friction_estimates": fr, "friction_table": fr_rows}
        save()

    if "population" in parts:

        def after_object(res: dict[str, Any]) -> None:
            out.update(population_tables(res))
            out.update(objects_done=res["objects_done"], rotate_runs=res["rotate"], regrasp_runs=res["regrasp"])
            save()

        res = random_objects(args.objects, args.experts, after_object, args.first_seed)
        tables = population_tables(res)
        print(f"\n{args.objects} random unknown objects (env seeds {args.first_seed}-{last}, {res['wall_s']:.0f} s): "
              "success with 95 % Wilson interval")  # fmt: skip
        print(format_table(tables["summary_table"], ["strategy", "success", "stops", "notes"]))
        print("\nPer family (runs reaching the goal / runs)")
        print(format_table(tables["family_table"], list(tables["family_table"][0])), flush=True)
        if "plots" in parts:
            figure = PLOTS / f"{json_name}_families.png"
            plot_families(tables, f"{args.objects} random unknown objects (env seeds {args.first_seed}-{last})", figure)
            out["families_plot"] = str(figure)
            print(f"plot: {figure}")

    if "plots" in parts:
        plots = []
        for name, log in ex5_logs.items():
            tag = "" if name == "expert" else "_paper"
            plot_run(log, [s["start_step"] for s in ex5[name]["stops"]],
                     f"Example 5 (fig. 15, {name}): set-points 5, -5, 10, -10, 15 deg",
                     PLOTS / f"example5{tag}.png", [5, -5, 10, -10, 15])  # fmt: skip
            plots.append(f"example5{tag}.png")
        for name, log in ex6_logs.items():
            tag = "" if name == "expert" else "_paper"
            plot_run(log, [0], f"Example 6 (fig. 16, {name}): I_cq = 0.5 I_hc + 0.5 I_gq", PLOTS / f"example6{tag}.png")
            plots.append(f"example6{tag}.png")
        for i, family in enumerate(("toothed", "lobed", "stadium", "polygon"), start=1):
            seed = _first_seed(family, lambda b: b.max() <= 15 * DEG)
            log, marks = sequential_example(seed, family, args.max_steps)
            plot_run(log, marks, f"Example {i} (fig. {10 + i}): {family} seed {seed}: I_gq, I_hc, I_oe",
                     PLOTS / f"example{i}.png")  # fmt: skip
            plots.append(f"example{i}.png")
        print(f"\nplots: {', '.join(str(PLOTS / p) for p in plots)}")
        out["plots"] = [str(PLOTS / p) for p in plots]

    print(f"wrote {save()}")


if __name__ == "__main__":
    main()
