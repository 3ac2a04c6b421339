"""Evaluate a policy on a dexgym environment (experts, BC checkpoints, SB3 models).

python -m dexgym.evaluate --env dexgym/HoldForce-v0 --expert hold_qp --episodes 50
python -m dexgym.evaluate --env dexgym/Grasp-v0 --model runs/bc_grasp/policy.pt --episodes 50
python -m dexgym.evaluate --env dexgym/Grasp-v0 --model runs/ppo_grasp/model.zip
python -m dexgym.evaluate --env dexgym/Grasp-v0 --model logs/ppo/dexgym-Grasp-v0_1/dexgym-Grasp-v0.zip --algo ppo
python -m dexgym.evaluate --env dexgym/Grasp-v0 --expert grasp_qp --episodes 5 --video outputs/videos

A model trained by ``train.py`` brings its env kwargs (its run's ``config.yaml``); any other SB3 ``.zip``
(rl_zoo3's, your own) needs ``--algo`` and the env kwargs it was trained with (``--set``). ``--video DIR``
films the first ``--video-episodes`` episodes: the scene with the tactile heat maps beside it (MP4).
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
    parser.add_argument("--algo", help="the SB3 algorithm of a .zip not trained by train.py (ppo, sac, td3, ...)")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000, help="first episode seed (default away from training seeds)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="env kwarg")
    parser.add_argument("--json", help="write the result here")
    parser.add_argument("--video", metavar="DIR", help="write MP4s of the first episodes here")
    parser.add_argument("--video-episodes", type=int, default=3, help="episodes filmed with --video")
    args = parser.parse_args(argv)
    try:
        env_kwargs = parse_assignments(args.set)
        if args.expert:
            policy, name = args.expert, args.expert
        else:
            from agents.loading import load_policy

            policy, model_kwargs = load_policy(args.model, args.env, algo=args.algo)
            env_kwargs = {**model_kwargs, **env_kwargs}
            name = Path(args.model).stem
        if args.algo and not args.model:
            raise ValueError("--algo goes with --model (an SB3 .zip)")
        result = evaluate(
            policy,
            args.env,
            args.episodes,
            seed=args.seed,
            progress=True,
            policy_name=name,
            video_dir=args.video,
            video_episodes=args.video_episodes,
            **env_kwargs,
        )
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(result.summary())
    videos = [e["video"] for e in result.episodes if e.get("video")]
    if videos:
        print(f"videos: {', '.join(videos)}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result.as_dict(), indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
