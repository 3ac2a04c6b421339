"""Evaluate a policy on a dexgym environment (experts, BC checkpoints, SB3 models).

python -m dexgym.evaluate --env dexgym/HoldForce-v0 --expert hold_qp --episodes 50
python -m dexgym.evaluate --env dexgym/Grasp-v0 --model runs/bc_grasp/policy.pt --episodes 50
python -m dexgym.evaluate --env dexgym/Grasp-v0 --model runs/ppo_grasp/model.zip --set flat_obs=true
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import dexgym  # noqa: F401 - registers the environments
from dexgym.collect import parse_assignments
from dexgym.evaluation import evaluate


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", required=True)
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--expert", help="expert name")
    source.add_argument("--model", help="a BC checkpoint (.pt) or an SB3 model (.zip)")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000, help="first episode seed (default away from training seeds)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="env kwarg")
    parser.add_argument("--json", help="write the result here")
    args = parser.parse_args(argv)
    try:
        env_kwargs = parse_assignments(args.set)
        if args.expert:
            policy, name = args.expert, args.expert
        else:
            from agents.loading import load_policy

            policy, model_kwargs = load_policy(args.model, args.env)
            env_kwargs = {**model_kwargs, **env_kwargs}
            name = Path(args.model).stem
        result = evaluate(
            policy, args.env, args.episodes, seed=args.seed, progress=True, policy_name=name, **env_kwargs
        )
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(result.summary())
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result.as_dict(), indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
