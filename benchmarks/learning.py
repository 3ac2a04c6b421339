"""From demonstrations to agents: does cloning the experts work, and how far does RL get?

Runs the three user journeys end to end, each as its one command:

1. collect expert demonstrations (``python -m dexgym.collect``) for Grasp-v0 and HoldForce-v0;
2. behaviour cloning from them (``python train.py configs/bc/<task>.yaml``), evaluated with the
   common evaluator; target: >= 90 % of the expert's success rate;
3. PPO and SAC from the shipped configs (``python train.py configs/sb3/...``) for a fixed budget,
   with and without demonstrations (PPO: a BC-pretrained actor; SAC: demonstrations in its
   replay buffer), with learning curves;

plus the seed-000 force network (``python train.py configs/force_net/seed000.yaml``).
Writes ``benchmarks/results/learning.json`` and PNG plots under ``benchmarks/results/learning/``.

Expensive (not in CI): about 1.5 h on 2 cores with the defaults; ``--quick`` runs a
few-minute smoke version of the same pipeline.

    python benchmarks/learning.py
    python benchmarks/learning.py --quick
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
TASKS = {"grasp": ("dexgym/Grasp-v0", "grasp_qp"), "hold_force": ("dexgym/HoldForce-v0", "hold_qp")}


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
    errs = [[r["success"] - r["ci95"][0] for r in rows], [r["ci95"][1] - r["success"] for r in rows]]
    ax.bar(range(len(rows)), vals, yerr=errs, capsize=3)
    ax.set_xticks(range(len(rows)), labels, fontsize=7)
    ax.set_ylabel("success rate (95 % Wilson interval)")
    fig.tight_layout()
    fig.savefig(out / "comparison.png", dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a few-minute smoke run of the same pipeline")
    parser.add_argument("--episodes", type=int, default=200, help="expert episodes per task")
    parser.add_argument("--rl-steps", type=int, default=None, help="override every RL run's budget")
    parser.add_argument("--tasks", nargs="+", choices=list(TASKS), default=list(TASKS), help="tasks to run")
    parser.add_argument("--algos", nargs="+", choices=["ppo", "sac"], default=["ppo", "sac"], help="RL algorithms")
    parser.add_argument(
        "--ppo-config",
        choices=["native", "standard"],
        default="native",
        help="PPO config: configs/sb3/ppo_<task>_native.yaml (16 envs in one mujoco.batch) or ppo_<task>.yaml (2 envs)",
    )
    args = parser.parse_args()
    out = RESULTS_DIR / "learning"
    out.mkdir(parents=True, exist_ok=True)
    runs_dir = ROOT / "runs" / "learning"
    data_dir = ROOT / "datasets"
    n_demo = 6 if args.quick else args.episodes
    n_eval = 5 if args.quick else 50
    rl_steps = args.rl_steps or (2048 if args.quick else None)
    table: list[dict] = []
    runs: dict[str, dict] = {}
    timings: dict[str, float] = {}

    for task in args.tasks:
        env_id, expert = TASKS[task]
        ds = data_dir / f"{expert}{'_quick' if args.quick else ''}"
        timings[f"collect_{task}"] = sh(
            ["-m", "dexgym.collect", "--env", env_id, "--expert", expert, "--episodes", str(n_demo), "--out", str(ds),
             "--no-progress"], out / f"collect_{task}.log",
        )  # fmt: skip
        ex = evaluate_expert(env_id, expert, n_eval)
        table.append({"task": task, "policy": expert, **ex})
        bc_out = runs_dir / f"bc_{task}"
        sets = ["--set", f"dataset={ds}", "--set", f"training.output_dir={bc_out}", "--set", f"eval.episodes={n_eval}"]
        if args.quick:
            sets += ["--set", "training.epochs=3"]
        timings[f"bc_{task}"] = sh(["train.py", f"configs/bc/{task}.yaml", *sets], out / f"bc_{task}.log")
        bc = json.loads((bc_out / "metrics.json").read_text())["evaluation"]
        ratio = bc["success_rate"] / max(ex["success"], 1e-9)
        table.append(
            {"task": task, "policy": "bc", "success": bc["success_rate"], "ci95": bc["success_ci95"],
             "return": bc["mean_return"], "vs_expert": ratio}
        )  # fmt: skip
        for algo in args.algos:
            for warm in (False, True):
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
                runs[name] = m
                final = m["final"]
                table.append({"task": task, "policy": f"{algo}{' + demos' if warm else ''}", "config": config,
                              "success": final["success_rate"], "ci95": final["success_ci95"],
                              "return": final["mean_return"], "steps": m["timesteps"],
                              "train_min": m["train_wall_time_s"] / 60})  # fmt: skip
    fn_out = runs_dir / "force_net"
    fn_sets = ["--set", f"output_dir={fn_out}"] + (
        ["--set", "episodes=4", "--set", "max_iter=200"] if args.quick else []
    )
    timings["force_net"] = sh(["train.py", "configs/force_net/seed000.yaml", *fn_sets], out / "force_net.log")
    force_net = json.loads((fn_out / "metrics.json").read_text())
    plot_curves(runs, out)
    plot_bars(table, out)
    print(format_table(table, ["task", "policy", "success", "ci95", "return", "vs_expert", "steps", "train_min"]))
    print(
        f"seed-000 network: force error {100 * force_net['test_rel_force_error_mean']:.1f} % (mean), "
        f"{force_net['speedup_single_numpy']:.0f}x faster per pattern (numpy), "
        f"{force_net['speedup_batched']:.0f}x batched"
    )
    payload = {"table": table, "force_net": force_net, "timings_s": timings, "quick": args.quick}
    print(f"wrote {write_json('learning', payload)}")


if __name__ == "__main__":
    main()
