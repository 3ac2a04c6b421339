"""Train a policy from a config file (``dexgym-train`` once installed; see :mod:`agents.cli`).

    python train.py configs/bc/grasp.yaml
    python train.py configs/sb3/ppo_grasp.yaml --set training.total_timesteps=50000

The config is validated before any work starts and before anything is written (keys, types,
finite numbers, ranges, the env and its kwargs, SB3 hyperparameter types, datasets, BC's
validation split); an error is one line naming the key and the file. The resolved config, the
command and a metrics JSON are saved beside the model.
"""

from __future__ import annotations

import sys

from agents.cli import train_main


def main(argv: list[str] | None = None) -> int:
    return train_main(argv)


if __name__ == "__main__":
    sys.exit(main())
