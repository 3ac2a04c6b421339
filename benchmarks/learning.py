"""From demonstrations to agents: does cloning the experts work, and how far does RL get?

Runs the three user journeys end to end, each as its one command:

1. collect expert demonstrations (``python -m dexgym.collect``) for Grasp-v0, HoldForce-v0, Translate-v0 and
   Rotate-v0;
2. behaviour cloning from them (``python train.py configs/bc/<task>.yaml``), evaluated with the
   common evaluator; target: >= 90 % of the expert's success rate;
3. PPO (the native 16-env configs by default) and SAC from the shipped configs
   (``python train.py configs/sb3/...``) for a fixed budget,
   with and without demonstrations (PPO: a BC-pretrained actor; SAC: demonstrations in its
   replay buffer), with learning curves;

plus the seed-000 force network (``python train.py configs/force_net/seed000.yaml``).
Writes ``benchmarks/results/learning.json`` and PNG plots under ``benchmarks/results/learning/``.

``--part lerobot`` (Grasp-v0): LeRobot's own policies on a dataset from ``collect``, as written --
``lerobot-train`` with ACT and with diffusion on the DART demonstrations the DART-only clone learns
from (200 episodes, sigma 0.02, seed 5000), then ``lerobot-eval`` in the dexgym env
(``--env.type=dexgym``, 50 episodes from seed 1000, the seeds of every other row); beside them the
expert, the DART-only BC clone retrained on the same dataset, and the dataset's mean action played
open loop (how much of the task a constant posture solves). Target: ACT >= 0.8 x the expert.

Behaviour cloning is run twice: plain BC on the expert's 200 episodes (the issue's measure), and
the recipe that works for these closed-loop tasks -- DART (``collect --action-noise``: the env runs
the expert's action plus AR(1) noise, the dataset keeps the expert's own action as the label) with
the previous action as an input, then DAgger rounds (``collect --executor``: the last clone acts,
the expert labels what it would have done).

Expensive (not in CI): ~1 h per task on 2 cores with the defaults; each task's results are merged
into the JSON as soon as it finishes, so tasks can be run separately. ``--quick`` runs a
few-minute smoke version of the same pipeline (written to ``learning_quick.json``).

    python benchmarks/learning.py
    python benchmarks/learning.py --tasks hold_force
    python benchmarks/learning.py --dart-only --algos --dagger-rounds 0   # the DART clone on 200 episodes alone
    python benchmarks/learning.py --tasks hold_force --skip-bc --algos ppo --rl-warm-start without --rl-steps 983040
    python benchmarks/learning.py --quick
    python benchmarks/learning.py --part lerobot                      # ACT, diffusion, the clone, the baselines
    python benchmarks/learning.py --part lerobot --lerobot-steps 200 --eval-episodes 5   # a smoke run
    python benchmarks/learning.py --tasks translate rotate --algos --dagger-rounds 0 --no-force-net  # in-hand clones
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

try:
    from benchmarks._common import RESULTS_DIR, format_table, write_json
except ImportError:  # pragma: no cover
    from _common import RESULTS_DIR, format_table, write_json

ROOT = Path(__file__).resolve().parents[1]
TASKS = {
    "grasp": ("dexgym/Grasp-v0", "grasp_qp"),
    "hold_force": ("dexgym/HoldForce-v0", "hold_qp"),
    "translate": ("dexgym/Translate-v0", "sensitivity_planner"),
    "rotate": ("dexgym/Rotate-v0", "sensitivity_planner"),
}
POLICY_ORDER = (
    "grasp_qp",
    "hold_qp",
    "sensitivity_planner",
    "mean action",
    "bc",
    "bc, DART only",
    "bc, DART",
    "act",
    "diffusion",
    "ppo",
    "sac",
)
#: ``--part lerobot``'s tasks: the learning tasks, and the arm's reach-to-grasp (its DART dataset is the one
#: ``benchmarks/reach_grasp.py`` collects, ``datasets/nf_reach_grasp_dart``)
LEROBOT_TASKS = {**TASKS, "reach_grasp": ("dexgym/ReachGrasp-v0", "nf_reach_grasp")}
#: lerobot-train arguments of each LeRobot policy (sized for a 2-core CPU: ~2 s a step under load; the
#: rest is LeRobot's defaults). ACT: chunks of 20 steps (0.8 s), 10 executed before it re-plans.
#: Diffusion: 2 observations, 16-step horizon, 8 executed; DDIM with 10 denoising steps at inference.
LEROBOT_POLICIES: dict[str, list[str]] = {
    "act": ["--policy.chunk_size=20", "--policy.n_action_steps=10", "--policy.dim_model=128",
            "--policy.dim_feedforward=512", "--policy.n_heads=4", "--policy.n_encoder_layers=1",
            "--policy.n_decoder_layers=1", "--policy.n_vae_encoder_layers=1", "--policy.optimizer_lr=1e-4"],
    "diffusion": ["--policy.horizon=16", "--policy.n_action_steps=8", "--policy.down_dims=[64,128,256]",
                  "--policy.noise_scheduler_type=DDIM", "--policy.num_inference_steps=10"],
}  # fmt: skip


def sh(args: list[str], log: Path) -> float:
    """Run a command from the repository root, log its output, return its wall time (s)."""
    t0 = time.time()
    with log.open("w") as f:
        proc = subprocess.run([sys.executable, *args], cwd=ROOT, stdout=f, stderr=subprocess.STDOUT)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed; see {log}")
    return time.time() - t0


def evaluate_expert(env_id: str, expert: str, episodes: int) -> dict:
    from dexgym.evaluation import evaluate

    res = evaluate(expert, env_id, episodes, seed=1000)
    return {"success": res.success_rate, "ci95": list(res.success_ci95), "return": res.mean_return}


def plot_curves(runs: dict[str, dict], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = [t for t in TASKS if any(n.startswith(t + "_") for n in runs)] or list(TASKS)
    fig, axes = plt.subplots(1, len(tasks), figsize=(6 * len(tasks), 4), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for name, m in runs.items():
            if not name.startswith(task):
                continue
            ev = m.get("evaluations", [])
            if ev:
                ax.plot([e["timesteps"] for e in ev], [e["success_rate"] for e in ev], marker="o", label=name)
        ax.set_title(TASKS[task][0])
        ax.set_xlabel("environment steps")
        ax.set_ylabel("success rate (common evaluator)")
        ax.set_ylim(-0.02, 1.02)
        if ax.lines:
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "learning_curves.png", dpi=110)
    plt.close(fig)


def plot_bars(rows: list[dict], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4))
    labels = [f"{r['task']}\n{r['policy']}" for r in rows]
    vals = [r["success"] for r in rows]
    errs = [
        [max(0.0, r["success"] - r["ci95"][0]) for r in rows],
        [max(0.0, r["ci95"][1] - r["success"]) for r in rows],
    ]
    ax.bar(range(len(rows)), vals, yerr=errs, capsize=3)
    ax.set_xticks(range(len(rows)), labels, fontsize=7)
    ax.set_ylabel("success rate (95 % Wilson interval)")
    fig.tight_layout()
    fig.savefig(out / "comparison.png", dpi=110)
    plt.close(fig)


def lerobot_cli(name: str) -> str:
    """The path of one of LeRobot's console scripts beside this interpreter."""
    return str(Path(sys.executable).with_name(name))


def run_cli(args: list[str], log: Path) -> float:
    """Run a console script from the repository root (torch pinned to one thread), log it; wall time (s)."""
    import os

    t0 = time.time()
    # PYTHONPATH: a console script's sys.path starts at its own folder, so without it lerobot-eval's
    # --env.discover_packages_path would import the installed dexgym, not this checkout's
    path = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONPATH": path}
    with log.open("w") as f:
        proc = subprocess.run(args, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed; see {log}")
    return time.time() - t0


def mean_action_row(dataset: Path, env_id: str, episodes: int) -> dict:
    """The dataset's mean action, played open loop: what a constant posture achieves."""
    import numpy as np

    from dexgym.evaluation import evaluate

    mean = np.asarray(json.loads((dataset / "meta" / "stats.json").read_text())["action"]["mean"], dtype=np.float32)

    class MeanAction:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return mean, state

    res = evaluate(MeanAction(), env_id, episodes, seed=1000, policy_name="mean action")
    return {"success": res.success_rate, "ci95": list(res.success_ci95), "return": res.mean_return}


def run_lerobot_part(args, data_dir: Path, runs_dir: Path, out: Path, save, tag: str) -> None:
    """``--part lerobot``: ACT and diffusion trained by ``lerobot-train``, scored by ``lerobot-eval``
    (``--lerobot-task``, Grasp-v0 by default)."""
    from dexgym.evaluation import wilson_interval

    task = args.lerobot_task
    env_id, expert = LEROBOT_TASKS[task]
    n_eval, n_demo = (min(args.eval_episodes, 5), 6) if args.quick else (args.eval_episodes, args.episodes)
    table: list[dict] = []
    runs: dict[str, dict] = {}
    timings: dict[str, float] = {}

    def commit() -> None:
        save(tasks={task: {"table": table, "runs": runs, "timings_s": timings}})

    # an expert that serves several tasks gets one dataset per task (as in the journeys)
    stem = f"{expert}_{task}" if sum(e == expert for _, e in LEROBOT_TASKS.values()) > 1 else expert
    dart = data_dir / f"{stem}_dart{tag}"
    collect = [sys.executable, "-m", "dexgym.collect", "--env", env_id, "--expert", expert, "--no-progress",
               "--episodes", str(n_demo), "--seed", "5000", "--action-noise", str(args.dart_sigma),
               "--num-envs", "8", "--out", str(dart)]  # fmt: skip
    timings["collect_dart"] = run_cli(collect, out / f"collect_{task}_dart.log")
    if args.skip_baselines:  # another process scores them: read the expert's rate from the results file
        done = json.loads((RESULTS_DIR / f"learning{tag}.json").read_text())["tasks"][task]["table"]
        ex = next(r for r in done if r["policy"] == expert)
    else:
        ex = evaluate_expert(env_id, expert, n_eval)
        table.append({"task": task, "policy": expert, **ex})
        mean_row = mean_action_row(dart, env_id, n_eval)
        table.append({"task": task, "policy": "mean action", **mean_row, "episodes": n_demo})
        commit()
    if not args.skip_bc:
        bc_out = runs_dir / f"bc_{task}_dartonly{tag}"
        sets = ["--set", f"dataset=[{dart}]", "--set", "model.use_prev_action=true",
                "--set", "training.only_success=false", "--set", f"training.output_dir={bc_out}",
                "--set", f"eval.episodes={n_eval}"]  # fmt: skip
        sets += ["--set", "training.epochs=3", "--set", "training.val_fraction=0.2"] if args.quick else []
        timings["bc_dartonly"] = sh(["train.py", f"configs/bc/{task}.yaml", *sets], out / f"bc_{task}_dartonly.log")
        table.append(bc_row(task, "bc, DART only", bc_out / "metrics.json", ex["success"], episodes=n_demo))
        commit()
    for policy in args.lerobot_policies:
        train_out = runs_dir / f"lerobot_{policy}_{task}{tag}"
        if train_out.exists() and not args.lerobot_eval_only:  # lerobot-train refuses an existing output folder
            import shutil

            shutil.rmtree(train_out)
        train = [lerobot_cli("lerobot-train"), f"--policy.type={policy}", "--dataset.repo_id=dexgym/local",
                 f"--dataset.root={dart}", "--policy.device=cpu", "--policy.push_to_hub=false",
                 f"--steps={args.lerobot_steps}", f"--batch_size={args.lerobot_batch}", "--num_workers=0",
                 f"--save_freq={args.lerobot_steps}", "--log_freq=100", "--trackio.enable=false", "--seed=0",
                 f"--output_dir={train_out}", *LEROBOT_POLICIES[policy]]  # fmt: skip
        if not args.lerobot_eval_only:  # else: score the checkpoint an earlier run of the same command trained
            timings[f"train_{policy}"] = run_cli(train, out / f"lerobot_train_{policy}.log")
        eval_out = runs_dir / f"lerobot_{policy}_{task}{tag}_eval"
        evaluation = [lerobot_cli("lerobot-eval"), "--env.discover_packages_path=dexgym.data", "--env.type=dexgym",
                      f"--env.task={env_id.split('/')[-1]}", f"--env.dataset={dart}",
                      f"--env.view_height={args.lerobot_view_height}",
                      f"--policy.path={train_out / 'checkpoints' / 'last' / 'pretrained_model'}",
                      "--policy.device=cpu", f"--eval.n_episodes={n_eval}", "--eval.batch_size=5",
                      "--eval.use_async_envs=false", "--seed=1000", f"--output_dir={eval_out}"]  # fmt: skip
        timings[f"eval_{policy}"] = run_cli(evaluation, out / f"lerobot_eval_{policy}.log")
        overall = json.loads((eval_out / "eval_info.json").read_text())["overall"]
        k, n = int(overall["n_success"]), int(overall["n_episodes"])
        rate = k / n
        table.append({"task": task, "policy": policy, "episodes": n_demo, "success": rate,
                      "ci95": list(wilson_interval(k, n)), "return": overall["avg_sum_reward"],
                      "vs_expert": rate / max(ex["success"], 1e-9), "steps": args.lerobot_steps,
                      "train_min": timings[f"train_{policy}"] / 60 if f"train_{policy}" in timings else None,
                      "command": " ".join(Path(a).name if i == 0 else a for i, a in enumerate(train))})  # fmt: skip
        commit()
    print(format_table(table, ["task", "policy", "episodes", "success", "ci95", "return", "vs_expert", "steps"]))


def bc_row(task: str, policy: str, metrics_path: Path, expert_success: float, **extra) -> dict:
    bc = json.loads(metrics_path.read_text())["evaluation"]
    ratio = bc["success_rate"] / max(expert_success, 1e-9)
    row = {"task": task, "policy": policy, "success": bc["success_rate"], "ci95": bc["success_ci95"]}
    return {**row, "return": bc["mean_return"], "vs_expert": ratio, **extra}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a few-minute smoke run of the same pipeline")
    parser.add_argument(
        "--part", choices=["journeys", "lerobot"], default="journeys", help="the three journeys, or LeRobot's policies"
    )
    parser.add_argument("--lerobot-policies", nargs="+", choices=list(LEROBOT_POLICIES), default=list(LEROBOT_POLICIES))
    parser.add_argument(
        "--lerobot-task", choices=list(LEROBOT_TASKS), default="grasp", help="--part lerobot: the task (default grasp)"
    )
    parser.add_argument("--lerobot-steps", type=int, default=4000, help="lerobot-train --steps")
    parser.add_argument("--lerobot-batch", type=int, default=32, help="lerobot-train --batch_size")
    parser.add_argument(
        "--lerobot-view-height", type=int, default=120, help="lerobot-eval's filmed view height (px; 10 episodes)"
    )
    parser.add_argument(
        "--lerobot-eval-only", action="store_true", help="evaluate the checkpoints a previous run trained (no training)"
    )
    parser.add_argument("--eval-episodes", type=int, default=50, help="evaluation episodes (--part lerobot)")
    parser.add_argument(
        "--skip-baselines", action="store_true", help="--part lerobot: skip the expert and mean-action rows"
    )
    parser.add_argument("--episodes", type=int, default=200, help="expert episodes per task")
    parser.add_argument("--rl-steps", type=int, default=None, help="override every RL run's budget")
    parser.add_argument("--tasks", nargs="+", choices=list(TASKS), default=list(TASKS), help="tasks to run")
    parser.add_argument("--algos", nargs="*", choices=["ppo", "sac"], default=["ppo", "sac"], help="RL algorithms")
    parser.add_argument(
        "--ppo-config",
        choices=["native", "standard"],
        default="native",
        help="PPO config: configs/sb3/ppo_<task>_native.yaml (16 envs in one mujoco.batch) or ppo_<task>.yaml (2 envs)",
    )
    parser.add_argument("--dart-sigma", type=float, default=0.02, help="DART action-noise std (normalised units)")
    parser.add_argument("--dagger-rounds", type=int, default=3, help="DAgger rounds after the DART clone (0: none)")
    parser.add_argument("--dagger-episodes", type=int, default=100, help="episodes per DAgger round")
    parser.add_argument("--no-dart", action="store_true", help="plain BC only (no DART/DAgger recipe)")
    parser.add_argument(
        "--expert-eval-episodes", type=int, default=None, help="episodes of the expert's own row (default: 50)"
    )
    parser.add_argument("--no-force-net", action="store_true", help="skip the seed-000 force network")
    parser.add_argument("--skip-bc", action="store_true", help="no cloning (e.g. to run the RL part on its own)")
    parser.add_argument(
        "--dart-only",
        action="store_true",
        help="the DART clone learns from the DART episodes alone (--episodes of them, no clean ones); no plain BC",
    )
    parser.add_argument(
        "--rl-warm-start",
        choices=["both", "without", "with"],
        default="both",
        help="RL runs without demonstrations, with them (BC actor / replay buffer), or both",
    )
    args = parser.parse_args()
    args.no_dart = args.no_dart or args.skip_bc
    out = RESULTS_DIR / "learning"
    out.mkdir(parents=True, exist_ok=True)
    runs_dir = ROOT / "runs" / "learning"
    data_dir = ROOT / "datasets"
    tag = "_quick" if args.quick else ""
    n_demo = 6 if args.quick else args.episodes
    n_eval = 5 if args.quick else 50
    rl_steps = args.rl_steps or (2048 if args.quick else None)
    result_path = RESULTS_DIR / f"learning{tag}.json"

    def save(**fields) -> tuple[Path, dict]:
        """Merge into the results file as it is now (other tasks may be run by another process)."""
        current = json.loads(result_path.read_text()) if result_path.exists() else {}
        current.pop("machine", None)
        tasks = current.get("tasks", {})
        for task, new in fields.pop("tasks", {}).items():  # rows replace the rows of the same policy
            old = tasks.get(task, {"table": [], "runs": {}, "timings_s": {}})
            names = {r["policy"] for r in new["table"]}
            merged = [r for r in old["table"] if r["policy"] not in names] + new["table"]
            order = {name: i for i, name in enumerate(POLICY_ORDER)}
            merged.sort(key=lambda r: order.get(r["policy"].split(" + DAgger")[0].split(" + demos")[0], 99))
            tasks[task] = {
                "table": merged,
                "runs": {**old["runs"], **new["runs"]},
                "timings_s": {**old["timings_s"], **new["timings_s"]},
            }
        return write_json(f"learning{tag}", {**current, **fields, "tasks": tasks}), tasks

    if args.part == "lerobot":
        run_lerobot_part(args, data_dir, runs_dir, out, save, tag)
        return
    for task in args.tasks:
        env_id, expert = TASKS[task]
        table: list[dict] = []
        runs: dict[str, dict] = {}
        timings: dict[str, float] = {}

        def commit() -> None:  # after every row: a killed run keeps what it finished
            save(tasks={task: {"table": table, "runs": runs, "timings_s": timings}}, quick=args.quick)  # noqa: B023

        collect = ["-m", "dexgym.collect", "--env", env_id, "--expert", expert, "--no-progress"]
        # an expert that serves several tasks gets one dataset per task
        stem = f"{expert}_{task}" if sum(e == expert for _, e in TASKS.values()) > 1 else expert
        ds = data_dir / f"{stem}{tag}"
        timings["collect"] = sh([*collect, "--episodes", str(n_demo), "--out", str(ds)], out / f"collect_{task}.log")
        ex = evaluate_expert(env_id, expert, args.expert_eval_episodes or n_eval)
        table.append({"task": task, "policy": expert, "eval_episodes": args.expert_eval_episodes or n_eval, **ex})
        commit()
        epochs = ["--set", "training.epochs=3"] if args.quick else []
        # 1. plain BC on the expert's own episodes
        bc_out = runs_dir / f"bc_{task}"
        sets = ["--set", f"dataset={ds}", "--set", f"training.output_dir={bc_out}", "--set", f"eval.episodes={n_eval}"]
        if not (args.skip_bc or args.dart_only):
            timings["bc"] = sh(["train.py", f"configs/bc/{task}.yaml", *sets, *epochs], out / f"bc_{task}.log")
            table.append(bc_row(task, "bc", bc_out / "metrics.json", ex["success"], episodes=n_demo))
            commit()
        # 2. DART (the env executes expert + AR(1) noise, the label stays the expert's) + previous action
        #    as input, then DAgger rounds (the last clone acts, the expert labels)
        if not args.no_dart:
            dart = data_dir / f"{stem}_dart{tag}"
            timings["collect_dart"] = sh(
                [*collect, "--episodes", str(n_demo), "--seed", "5000", "--action-noise", str(args.dart_sigma),
                 "--out", str(dart)], out / f"collect_{task}_dart.log",
            )  # fmt: skip
            sets_ = [dart] if args.dart_only else [ds, dart]
            only = "only" if args.dart_only else ""
            prev = None
            for r in range(args.dagger_rounds + 1):
                if r > 0:
                    agg = data_dir / f"{stem}_dagger{r}{tag}"
                    timings[f"collect_dagger{r}"] = sh(
                        [*collect, "--episodes", str(6 if args.quick else args.dagger_episodes),
                         "--seed", str(9000 + 1000 * r), "--executor", str(prev / "policy.pt"), "--out", str(agg)],
                        out / f"collect_{task}_dagger{r}.log",
                    )  # fmt: skip
                    sets_.append(agg)
                name = f"bc_{task}_dart{only}" + (f"_dagger{r}" if r else "")
                bc_out = runs_dir / name
                sets = ["--set", f"dataset=[{', '.join(str(x) for x in sets_)}]", "--set", "model.use_prev_action=true",
                        "--set", "training.only_success=false", "--set", f"training.output_dir={bc_out}",
                        "--set", f"eval.episodes={n_eval}"]  # fmt: skip
                timings[name] = sh(["train.py", f"configs/bc/{task}.yaml", *sets, *epochs], out / f"{name}.log")
                label = ("bc, DART only" if only else "bc, DART") + (f" + DAgger x{r}" if r else "")
                n_eps = (1 if only else 2) * n_demo + r * (6 if args.quick else args.dagger_episodes)
                table.append(bc_row(task, label, bc_out / "metrics.json", ex["success"], episodes=n_eps))
                commit()
                prev = bc_out
        for algo in args.algos:
            for warm in {"both": (False, True), "without": (False,), "with": (True,)}[args.rl_warm_start]:
                name = f"{task}_{algo}{'_demos' if warm else ''}"
                run_out = runs_dir / name
                sets = ["--set", f"training.output_dir={run_out}", "--set", "training.progress_bar=false",
                        "--set", f"training.eval_episodes={n_eval if not args.quick else 2}"]  # fmt: skip
                if rl_steps:
                    sets += ["--set", f"training.total_timesteps={rl_steps}",
                             "--set", f"training.eval_every_steps={max(rl_steps // 4, 256)}"]  # fmt: skip
                if algo == "ppo" and args.quick:
                    sets += ["--set", "hyperparams.n_steps=256", "--set", "hyperparams.batch_size=64"]
                if warm:
                    mode = "bc_actor" if algo == "ppo" else "replay_buffer"
                    sets += ["--set", f"warm_start.dataset={ds}", "--set", f"warm_start.mode={mode}"]
                suffix = "_native" if algo == "ppo" and args.ppo_config == "native" else ""
                config = f"configs/sb3/{algo}_{task}{suffix}.yaml"
                timings[name] = sh(["train.py", config, *sets], out / f"{name}.log")
                m = json.loads((run_out / "metrics.json").read_text())
                runs[name] = {"evaluations": m.get("evaluations", []), "timesteps": m["timesteps"]}
                final = m["final"]
                table.append({"task": task, "policy": f"{algo}{' + demos' if warm else ''}", "config": config,
                              "success": final["success_rate"], "ci95": final["success_ci95"],
                              "return": final["mean_return"], "steps": m["timesteps"],
                              "train_min": m["train_wall_time_s"] / 60})  # fmt: skip
                commit()
    force_net = None
    if not args.no_force_net:
        fn_out = runs_dir / "force_net"
        fn_sets = ["--set", f"output_dir={fn_out}"] + (
            ["--set", "episodes=4", "--set", "max_iter=200"] if args.quick else []
        )
        t_fn = sh(["train.py", "configs/force_net/seed000.yaml", *fn_sets], out / "force_net.log")
        force_net = {**json.loads((fn_out / "metrics.json").read_text()), "wall_s": t_fn}
    _, per_task = save()
    table = [row for t in TASKS if t in per_task for row in per_task[t]["table"]]
    runs = {name: m for t in TASKS if t in per_task for name, m in per_task[t]["runs"].items()}
    plot_curves(runs, out)
    plot_bars(table, out)
    cols = ["task", "policy", "episodes", "success", "ci95", "return", "vs_expert", "steps", "train_min"]
    print(format_table(table, cols))
    if force_net is None:
        path, _ = save(table=table, quick=args.quick)
        print(f"wrote {path}")
        return
    print(
        f"seed-000 network: force error {100 * force_net['test_rel_force_error_mean']:.1f} % (mean), "
        f"{force_net['speedup_single_numpy']:.0f}x faster per pattern (numpy), "
        f"{force_net['speedup_batched']:.0f}x batched"
    )
    path, _ = save(table=table, force_net=force_net, quick=args.quick)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
