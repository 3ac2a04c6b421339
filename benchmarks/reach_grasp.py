"""Reach-to-grasp with an arm: does seed 003's navigation-function controller reach, grasp, lift -- humanly?

One script, five parts (``--parts``), each merged into ``benchmarks/results/reach_grasp.json`` as it
finishes (a killed run keeps what it finished):

* ``expert`` -- ``nf_reach_grasp`` on default ``gym.make("dexgym/ReachGrasp-v0", object=...)``, ``--episodes``
  seeded episodes per object (seeds 0..N-1; the objects in the demonstrations' region): success (lifted
  10 cm, held 1 s, no drop) with 95 % Wilson intervals, drops, *convergence* (the reach ended at its
  goal configuration: every commanded coordinate within 0.01 rad of x_d, the palm within 5 mm), the
  share of starts in the trained region (the start's synergy coordinates inside the training data's
  box, the object in the demonstrations' region) and the convergence among those; the baselines
  ``reach_grasp_linear`` (straight-line joint interpolation, minimum-jerk timing; ``--baselines`` adds
  ``reach_grasp_demo``, playing a generated human-like demonstration) on the first ``--baseline-episodes``
  of the same seeds.
* ``humanlike`` -- the mean distance in the object's synergy space (its NF model's 3 principal
  components) between the executed reach (measured joints, start to pre-grasp) and a *held-out*
  human-like demonstration generated for the same start and object pose (a style drawn from a seed
  never trained on), both resampled to 50 points by arc length; for ``nf_reach_grasp``, for the
  straight-line baseline, and for a second held-out demonstration (the demonstrations' own spread).
  ``--humanlike-episodes`` per object.
* ``generalisation`` -- ``nf_reach_grasp`` with the object placed (``reset(options={"object_pose": ...})``)
  uniformly in the ring between the demonstrations' region (x 0.50-0.70, y -0.15-0.15 m) and the outer
  reachable region (x 0.42-0.78, y -0.24-0.24 m): success and convergence, reported separately.
* ``throughput`` -- env step cost against the bare ``mj_step`` of the same states (the measurement of
  ``benchmarks/env_throughput.py``, its ``_paired_timing``) on default ``gym.make``, under random actions and
  under the expert (target: overhead <= 1.10); and the same ratio with each bare step timed right after
  its env step (``interleaved``: on a shared machine the load changes between the two halves of the
  paired measurement).
* ``learning`` -- BC clones of ``nf_reach_grasp`` (``dexgym.collect`` then ``train.py configs/bc/reach_grasp.yaml``,
  evaluated with the common evaluator on seeds 1000+; target >= 0.8 x the expert): plain BC on ``--bc-demos``
  episodes, and DART (for each ``--dart-sigma`` as many episodes more in which the env executes the expert's
  action plus AR(1) noise of that std while the label stays the expert's; the noise is sized to the clone's own
  errors, 0.1-0.2 % of the arm's ranges: the expert's grasp fails on a few millimetres of palm error, so larger
  noise records failures); then ``--dagger-rounds`` DAgger rounds (default 1 of ``--dagger-episodes`` 100: the
  last clone acts, ``nf_reach_grasp`` with ``palm_tol_m=None`` labels -- its reach ends on its own plan, not on
  where the clone put the palm); and PPO from ``configs/sb3/ppo_reach_grasp_native.yaml`` (reported as
  measured); on the cylinder (the default object).

Usage (the issue's sizes are the defaults; ~1.5 h on 2 cores, 2026-12-24)::

    python benchmarks/reach_grasp.py
    python benchmarks/reach_grasp.py --parts expert humanlike --episodes 20   # a smaller run
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import dexgym  # noqa: F401 - registers the environments

try:
    from benchmarks._common import RESULTS_DIR, format_table, write_json
    from benchmarks.env_throughput import _paired_timing
except ImportError:  # pragma: no cover
    from _common import RESULTS_DIR, format_table, write_json
    from env_throughput import _paired_timing

ROOT = Path(__file__).resolve().parents[1]
ENV = "dexgym/ReachGrasp-v0"
OBJECTS = ("cylinder", "bottle", "sphere", "box")
RESULT = "reach_grasp"


def wilson(k: int, n: int) -> list[float]:
    from dexgym.evaluation import wilson_interval

    return list(wilson_interval(k, n))


def run_expert_episode(env: gym.Env, expert, seed: int, options: dict | None = None) -> dict:
    """One episode; the expert's record of it (success, convergence, the executed reach)."""
    from dexgym.planner.nf_models import load_nf_model

    u = env.unwrapped
    obs, info = env.reset(seed=seed, options=options)
    expert.reset(seed)
    x0 = expert.actuated(obs)
    model = load_nf_model(u.obj.name)
    from dexgym.arms.workspace import DEMO_REGION, region_contains

    trained = bool(model.in_trained_region(x0, margin=0.0) and region_contains(DEMO_REGION, u.object_pos))
    pose = (*u.object_pos.tolist(), float(2 * np.arctan2(u.object_quat[3], u.object_quat[0])))
    done, steps, reach_steps = False, 0, None
    t_expert = 0.0
    while not done:
        t0 = time.perf_counter()
        a = expert.act(obs, info)
        t_expert += time.perf_counter() - t0
        obs, _, term, trunc, info = env.step(a)
        steps += 1
        if reach_steps is None and expert.phase not in ("start", "reach"):
            reach_steps = steps
        done = term or trunc
    return {
        "seed": seed,
        "success": bool(info["is_success"]),
        "dropped": bool(info["dropped"]),
        "converged": reach_steps is not None,
        "trained_region": trained,
        "reach_s": (reach_steps or steps) * u.dt,
        "steps": steps,
        "expert_ms_per_step": 1e3 * t_expert / steps,
        "object_pose": pose,
        "x0": x0.tolist(),
        "reach": np.array(expert.trajectory).tolist(),
    }


def summarise(policy: str, obj: str, eps: list[dict], region: str) -> dict:
    n = len(eps)
    k = sum(e["success"] for e in eps)
    conv = sum(e["converged"] for e in eps)
    tr = [e for e in eps if e["trained_region"]]
    return {
        "policy": policy,
        "object": obj,
        "region": region,
        "episodes": n,
        "success": k / n,
        "ci95": wilson(k, n),
        "drops": sum(e["dropped"] for e in eps),
        "converged": conv / n,
        "in_trained_region": len(tr),
        "converged_in_trained": (sum(e["converged"] for e in tr) / len(tr)) if tr else float("nan"),
        "mean_reach_s": float(np.mean([e["reach_s"] for e in eps])),
        "mean_steps": float(np.mean([e["steps"] for e in eps])),
        "expert_ms_per_step": float(np.mean([e["expert_ms_per_step"] for e in eps])),
    }


TRAJ_DIR = ROOT / "runs" / "reach_grasp" / "trajectories"


def save_reaches(name: str, obj: str, eps: list[dict], keep: int) -> None:
    """The first ``keep`` episodes' executed reaches (for the humanlikeness part, maybe in another process)."""
    TRAJ_DIR.mkdir(parents=True, exist_ok=True)
    rows = eps[:keep]
    np.savez_compressed(
        TRAJ_DIR / f"{name}_{obj}.npz",
        seeds=np.array([e["seed"] for e in rows]),
        poses=np.array([e["object_pose"] for e in rows]),
        x0=np.array([e["x0"] for e in rows]),
        lengths=np.array([len(e["reach"]) for e in rows]),
        reach=np.concatenate([np.asarray(e["reach"]) for e in rows]),
    )


def load_reaches(name: str, obj: str) -> list[dict]:
    path = TRAJ_DIR / f"{name}_{obj}.npz"
    if not path.exists():
        return []
    with np.load(path) as d:
        splits = np.cumsum(d["lengths"])[:-1]
        reaches = np.split(d["reach"], splits)
        return [
            {"seed": int(s), "object_pose": p.tolist(), "x0": x.tolist(), "reach": r}
            for s, p, x, r in zip(d["seeds"], d["poses"], d["x0"], reaches, strict=True)
        ]


def part_expert(plan: list[tuple[str, int]], keep: int, commit_row, log) -> None:
    """``plan``: (policy, episodes) pairs; each (policy, object) row is committed as soon as it is done."""
    from dexgym.experts import make_expert

    for name, n in plan:
        for obj in OBJECTS:
            env = gym.make(ENV, object=obj)
            ex = make_expert(name, env)
            t0 = time.time()
            eps = [run_expert_episode(env, ex, s) for s in range(n)]
            row = summarise(name, obj, eps, "demonstrations'")
            row["wall_s"] = time.time() - t0
            save_reaches(name, obj, eps, keep)
            commit_row("expert", row)
            log(f"{name} {obj}: success {row['success']:.3f} {row['ci95']}, converged {row['converged']:.3f}")
            env.close()


def _resample(path: np.ndarray, k: int = 50) -> np.ndarray:
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    s = s / max(s[-1], 1e-12)
    return np.stack([np.interp(np.linspace(0.0, 1.0, k), s, path[:, j]) for j in range(path.shape[1])], axis=1)


def path_distance(model, a: np.ndarray, b: np.ndarray) -> float:
    """Mean distance (synergy units) between two configuration paths, projected and resampled by arc length."""
    return float(np.mean(np.linalg.norm(_resample(model.project(a)) - _resample(model.project(b)), axis=1)))


def part_humanlike(n: int, log) -> list[dict]:
    from dexgym.experts import make_expert
    from dexgym.planner.demonstrations import DemoGenerator, draw_style
    from dexgym.planner.nf_models import load_nf_model

    rows = []
    for obj in OBJECTS:
        env = gym.make(ENV, object=obj)
        u = env.unwrapped
        model = load_nf_model(obj)
        gen = DemoGenerator(u.layout, u.arm, u.hand, u.dt)
        runs = {}
        for name in ("nf_reach_grasp", "reach_grasp_linear"):
            eps = load_reaches(name, obj)[:n]
            if len(eps) < n:
                ex = make_expert(name, env)
                eps = [run_expert_episode(env, ex, s) for s in range(n)]
            runs[name] = eps
        d_nf, d_lin, d_demo = [], [], []
        for e_nf, e_lin in zip(runs["nf_reach_grasp"], runs["reach_grasp_linear"], strict=True):
            x, y, z, yaw = e_nf["object_pose"]
            x0 = np.asarray(e_nf["x0"])
            styles = [draw_style(np.random.default_rng([777, e_nf["seed"], k])) for k in (0, 1)]
            held = [gen.generate(u.obj, u.hand, np.array([x, y, z]), yaw, x0[:7], x0[7:], st).x_reach for st in styles]
            d_nf.append(path_distance(model, np.asarray(e_nf["reach"]), held[0]))
            d_lin.append(path_distance(model, np.asarray(e_lin["reach"]), held[0]))
            d_demo.append(path_distance(model, held[1], held[0]))
        row = {
            "object": obj,
            "episodes": n,
            "nf_reach_grasp": float(np.mean(d_nf)),
            "reach_grasp_linear": float(np.mean(d_lin)),
            "demo_vs_demo": float(np.mean(d_demo)),
            "nf_lower_in": float(np.mean(np.array(d_nf) < np.array(d_lin))),
        }
        rows.append(row)
        log(f"humanlike {obj}: NF {row['nf_reach_grasp']:.3f}, linear {row['reach_grasp_linear']:.3f}")
        env.close()
    return rows


def part_generalisation(n: int, log) -> list[dict]:
    from dexgym.arms.workspace import DEMO_REGION, OUTER_REGION, region_contains
    from dexgym.experts import make_expert

    rows = []
    for obj in OBJECTS:
        env = gym.make(ENV, object=obj)
        ex = make_expert("nf_reach_grasp", env)
        rng = np.random.default_rng(2024)
        eps = []
        for s in range(n):
            while True:
                xy = rng.uniform([OUTER_REGION[0], OUTER_REGION[2]], [OUTER_REGION[1], OUTER_REGION[3]])
                if not region_contains(DEMO_REGION, xy):
                    break
            yaw = float(rng.uniform(-np.pi, np.pi))
            eps.append(run_expert_episode(env, ex, 10_000 + s, options={"object_pose": (*xy, yaw)}))
        row = summarise("nf_reach_grasp", obj, eps, "outside")
        rows.append(row)
        log(f"generalisation {obj}: success {row['success']:.3f} {row['ci95']}, converged {row['converged']:.3f}")
        env.close()
    return rows


def interleaved_timing(env: gym.Env, policy, steps: int, seed: int) -> dict[str, float]:
    """``_paired_timing``'s ratio with each bare ``mj_step`` timed right after its env step (same load)."""
    import mujoco

    u = env.unwrapped
    model, data = u.model, u.data
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(model, spec))
    ctrl_adr = mujoco.mj_stateSize(model, int(mujoco.mjtState.mjSTATE_CTRL) - 1)
    scratch = mujoco.MjData(model)
    obs, info = env.reset(seed=seed)
    t_env = t_bare = 0.0
    pc = time.perf_counter
    for _ in range(steps):
        action = policy(obs, info)
        mujoco.mj_getState(model, data, state, spec)
        t0 = pc()
        obs, _, term, trunc, info = env.step(action)
        t_env += pc() - t0
        state[ctrl_adr : ctrl_adr + model.nu] = data.ctrl
        mujoco.mj_setState(model, scratch, state, spec)
        t0 = pc()
        mujoco.mj_step(model, scratch, nstep=u.frame_skip)
        t_bare += pc() - t0
        if term or trunc:
            obs, info = env.reset()
    return {"interleaved_overhead_ratio": t_env / t_bare}


def part_throughput(steps: int, log) -> list[dict]:
    from dexgym.experts import make_expert

    rows = []
    for policy in ("random", "nf_reach_grasp"):
        env = gym.make(ENV)
        if policy == "random":
            env.action_space.seed(0)

            def act(obs, info, env=env):
                return env.action_space.sample()
        else:
            ex = make_expert("nf_reach_grasp", env)
            ex.reset(0)

            def act(obs, info, ex=ex):
                return ex.act(obs, info)

        r = _paired_timing(env, act, steps, seed=0)
        if policy != "random":
            ex.reset(0)
        r.update(interleaved_timing(env, act, steps, seed=0))
        rows.append({"env": ENV, "policy": policy, **r})
        ratio, inter = r["overhead_ratio"], r["interleaved_overhead_ratio"]
        log(f"throughput {policy}: overhead {ratio:.3f} (interleaved {inter:.3f})")
        env.close()
    return rows


def sh(args: list[str], log_path: Path) -> float:
    """Run a command from the repository root (torch pinned to one thread: it runs beside simulations)."""
    import os

    t0 = time.time()
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    with log_path.open("w") as f:
        proc = subprocess.run([sys.executable, *args], cwd=ROOT, stdout=f, stderr=subprocess.STDOUT, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed; see {log_path}")
    return time.time() - t0


def part_learning(
    n_demos: int,
    n_eval: int,
    ppo_steps: int,
    expert_success: float | None,
    dart_sigmas: list[float],
    commit_row,
    log,
    dagger_rounds: int = 1,
    dagger_episodes: int = 100,
    reuse_clones: bool = False,
) -> None:
    """BC clones of nf_reach_grasp (plain, the DART recipe of ``benchmarks/learning.py``, then ``dagger_rounds``
    DAgger rounds: the last clone acts, the expert labels, retrain on everything) and PPO (``ppo_steps`` > 0); each
    row is merged into the results as it finishes (replacing the row of the same policy). ``reuse_clones``: a clone
    whose run folder already holds its evaluated metrics is not retrained (its row is kept as measured)."""
    out = RESULTS_DIR / "reach_grasp"
    out.mkdir(parents=True, exist_ok=True)
    data = ROOT / "datasets"
    runs = ROOT / "runs" / "reach_grasp"
    collect = ["-m", "dexgym.collect", "--env", ENV, "--expert", "nf_reach_grasp", "--no-progress"]
    ds = data / "nf_reach_grasp"
    t_collect = sh([*collect, "--episodes", str(n_demos), "--out", str(ds)], out / "collect.log")
    darts, t_dart = [], 0.0
    for k, sigma in enumerate(dart_sigmas):  # episode seeds 5000+, 6000+, ...: none shared with the plain demos
        darts.append(data / f"nf_reach_grasp_dart_{sigma:g}")
        t_dart += sh(
            [*collect, "--episodes", str(n_demos), "--seed", str(5000 + 1000 * k), "--action-noise", str(sigma),
             "--out", str(darts[-1])],
            out / f"collect_dart_{sigma:g}.log",
        )  # fmt: skip

    def clone(label: str, sets_: list[str], n_eps: int, t_data: float) -> Path:
        """Train and evaluate one clone (or keep it, with ``reuse_clones``), merge its row; its run folder."""
        bc_out = runs / label.replace(", ", "_").replace(" + ", "_").replace(" ", "_").replace("/", "-")
        metrics = bc_out / "metrics.json"
        if reuse_clones and metrics.exists() and "evaluation" in json.loads(metrics.read_text()):
            log(f"{label}: reusing the clone in {bc_out}")
            return bc_out
        sets = [f"training.output_dir={bc_out}", f"eval.episodes={n_eval}", *sets_]
        t_bc = sh(
            ["train.py", "configs/bc/reach_grasp.yaml", *[x for kv in sets for x in ("--set", kv)]],
            out / f"{bc_out.name}.log",
        )
        bc = json.loads(metrics.read_text())["evaluation"]
        ratio = bc["success_rate"] / expert_success if expert_success else float("nan")
        commit_row(
            "learning",
            {"policy": label, "object": "cylinder", "episodes": n_eval, "success": bc["success_rate"],
             "ci95": bc["success_ci95"], "vs_expert": ratio, "demos": n_eps, "collect_min": t_data / 60,
             "train_min": t_bc / 60},
        )  # fmt: skip
        log(f"{label}: success {bc['success_rate']:.3f} ({ratio:.2f} x expert)")
        return bc_out

    clone("bc", [f"dataset={ds}"], n_demos, t_collect)
    dart_recipe = ["training.only_success=false"]  # a DART episode the noise made fail still labels its states
    datasets = [ds, *darts]
    label = f"bc, DART {'/'.join(f'{s:g}' for s in dart_sigmas)}"
    last = clone(
        label, [f"dataset=[{', '.join(str(d) for d in datasets)}]", *dart_recipe], len(datasets) * n_demos,
        t_collect + t_dart,
    )  # fmt: skip
    for r in range(1, dagger_rounds + 1):  # the last clone acts, the expert labels; retrain on everything
        agg = data / f"nf_reach_grasp_dagger{r}"
        t_agg = sh(
            [*collect, "--episodes", str(dagger_episodes), "--seed", str(9000 + 1000 * (r - 1)),
             "--executor", str(last / "policy.pt"), "--expert-set", "palm_tol_m=null", "--out", str(agg)],
            out / f"collect_{agg.name}.log",
        )  # fmt: skip
        datasets.append(agg)
        last = clone(
            f"{label} + DAgger x{r}",
            [f"dataset=[{', '.join(str(d) for d in datasets)}]", *dart_recipe],
            (1 + len(darts)) * n_demos + r * dagger_episodes,
            t_collect + t_dart + t_agg,
        )
    if ppo_steps <= 0:
        return
    ppo_out = runs / "ppo"
    sets = ["--set", f"training.output_dir={ppo_out}", "--set", "training.progress_bar=false"]
    sets += ["--set", f"training.total_timesteps={ppo_steps}", "--set", f"training.eval_episodes={n_eval}"]
    t_ppo = sh(["train.py", "configs/sb3/ppo_reach_grasp_native.yaml", *sets], out / "ppo.log")
    m = json.loads((ppo_out / "metrics.json").read_text())
    final = m["final"]
    commit_row(
        "learning",
        {"policy": "ppo", "object": "cylinder", "episodes": n_eval, "success": final["success_rate"],
         "ci95": final["success_ci95"], "steps": m["timesteps"], "train_min": t_ppo / 60,
         "curve": [(e["timesteps"], e["success_rate"]) for e in m.get("evaluations", [])]},
    )  # fmt: skip
    log(f"ppo: success {final['success_rate']:.3f} after {m['timesteps']} steps")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parts = ("expert", "humanlike", "generalisation", "throughput", "learning")
    parser.add_argument("--parts", nargs="*", choices=parts, default=list(parts), help="none: print the tables")
    parser.add_argument("--episodes", type=int, default=200, help="seeded episodes per object and policy")
    parser.add_argument("--baselines", nargs="*", default=["reach_grasp_linear"])
    parser.add_argument("--baseline-episodes", type=int, default=50, help="seeded episodes per object and baseline")
    parser.add_argument("--humanlike-episodes", type=int, default=50)
    parser.add_argument("--generalisation-episodes", type=int, default=200)
    parser.add_argument("--throughput-steps", type=int, default=600)
    parser.add_argument("--bc-demos", type=int, default=200)
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument("--dagger-rounds", type=int, default=1, help="learning: DAgger rounds after the DART clone")
    parser.add_argument("--dagger-episodes", type=int, default=100, help="learning: episodes per DAgger round")
    parser.add_argument(
        "--reuse-clones", action="store_true", help="learning: keep a clone whose run folder holds its evaluation"
    )
    parser.add_argument("--ppo-steps", type=int, default=65_536, help="PPO's budget (0: no PPO row, the old one kept)")
    parser.add_argument(
        "--dart-sigma",
        type=float,
        nargs="+",
        default=[0.001, 0.002],
        help="DART action-noise stds (normalised units): one DART dataset of --bc-demos episodes each",
    )
    args = parser.parse_args()
    path = RESULTS_DIR / f"{RESULT}.json"
    current = json.loads(path.read_text()) if path.exists() else {}
    current.pop("machine", None)

    def log(msg: str) -> None:
        print(msg, flush=True)

    def commit(key: str, value) -> None:
        """Merge into the results file as it is now (another part may be running in another process)."""
        latest = json.loads(path.read_text()) if path.exists() else {}
        latest.pop("machine", None)
        latest[key] = value
        latest.setdefault("commands", {})[key] = " ".join(sys.argv)
        current.clear()
        current.update(latest)
        write_json(RESULT, latest)

    def commit_row(key: str, row: dict) -> None:
        """Add ``row`` to the list ``key``, replacing a row of the same policy, object and region."""
        latest = json.loads(path.read_text()) if path.exists() else {}
        same = ("policy", "object", "region")
        rows = [r for r in latest.get(key, []) if tuple(r.get(k) for k in same) != tuple(row.get(k) for k in same)]
        commit(key, [*rows, row])

    if "expert" in args.parts:
        plan = [("nf_reach_grasp", args.episodes), *((b, args.baseline_episodes) for b in args.baselines)]
        part_expert(plan, args.humanlike_episodes, commit_row, log)
    if "humanlike" in args.parts:
        commit("humanlike", part_humanlike(args.humanlike_episodes, log))
    if "generalisation" in args.parts:
        commit("generalisation", part_generalisation(args.generalisation_episodes, log))
    if "throughput" in args.parts:
        commit("throughput", part_throughput(args.throughput_steps, log))
    if "learning" in args.parts:
        expert = [r for r in current.get("expert", []) if r["policy"] == "nf_reach_grasp" and r["object"] == "cylinder"]
        ok = expert[0]["success"] if expert else None
        part_learning(
            args.bc_demos, args.eval_episodes, args.ppo_steps, ok, args.dart_sigma, commit_row, log,
            args.dagger_rounds, args.dagger_episodes, args.reuse_clones,
        )  # fmt: skip
    cols = ["policy", "object", "region", "episodes", "success", "ci95", "drops", "converged"]
    cols += ["in_trained_region", "converged_in_trained", "mean_reach_s"]
    print(format_table(current.get("expert", []) + current.get("generalisation", []), cols))
    if current.get("humanlike"):
        print(format_table(current["humanlike"], ["object", "episodes", "nf_reach_grasp", "reach_grasp_linear",
                                                   "demo_vs_demo", "nf_lower_in"]))  # fmt: skip
    if current.get("throughput"):
        cols = ["policy", "env_step_us", "bare_mj_step_us", "overhead_ratio", "interleaved_overhead_ratio"]
        print(format_table(current["throughput"], cols))
    if current.get("learning"):
        print(format_table(current["learning"], ["policy", "object", "episodes", "success", "ci95", "vs_expert"]))
    print(f"results: {path}")


if __name__ == "__main__":
    main()
