"""``dexgym train``: train a policy from a config file (the console-script form of ``python train.py``).

    dexgym train configs/bc/grasp.yaml
    dexgym train configs/sb3/ppo_grasp.yaml --set training.total_timesteps=50000

The config is validated before any work starts and before anything is written: keys, types,
finite numbers and ranges from the file (:mod:`agents.config`), then the env id and kwargs (the env
is built once), SB3 hyperparameter types, dataset folders and BC's validation split
(:mod:`agents.checks`). An error is one line naming the key and the file. The resolved config, the
command and a metrics JSON are saved beside the model.
"""

from __future__ import annotations

import argparse
import sys


def train_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Train a dexgym policy from a YAML config.")
    parser.add_argument("config", help="a YAML file under configs/ (kind: bc | sb3 | force_net)")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key, e.g. training.seed=1"
    )
    args = parser.parse_args(argv)
    from agents.config import ConfigError, load_config

    try:
        cfg = load_config(args.config, args.set)
        from agents.checks import check_before_training

        check_before_training(cfg, args.config)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if cfg.kind == "bc":
        from agents.bc import run_bc

        metrics = run_bc(cfg, args.config)
        val = metrics["final_val_mse"]
        shown = f"val mse {val:.5f}" if val == val else "no validation set (val_fraction: 0)"
        print(f"BC: {metrics['episodes']} episodes, {shown}")
    elif cfg.kind == "force_net":
        from agents.force_net import run_force_net

        m = run_force_net(cfg, args.config)
        print(
            f"force net: test force error {100 * m['test_rel_force_error_mean']:.1f} % (mean), "
            f"{m['speedup_single_numpy']:.0f}x faster than the optimiser per pattern, "
            f"{m['speedup_batched']:.0f}x batched"
        )
    else:
        from agents.sb3 import train_sb3

        metrics = train_sb3(cfg, args.config)
        final = metrics.get("final") or {}
        print(
            f"{metrics['algo']}: {metrics['timesteps']} steps in {metrics['train_wall_time_s']:.0f} s, "
            f"final success {final.get('success_rate', float('nan')):.2f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(train_main())
