"""The shipped navigation-function reach models of ReachGrasp-v0, one per object, and how they are trained.

    python -m dexgym.planner.nf_models --demos 40 --seed 0     # retrain all four (~2 s a demonstration)

Training (:func:`train_object`): ``n_demos`` human-like demonstrations (:mod:`dexgym.planner.demonstrations`)
towards the object at uniform positions in the demonstrations' region
(:data:`~dexgym.arms.workspace.DEMO_REGION`) and uniform yaws, from the episodes' start distribution
(the arm's home posture with its uniform joint noise, the relaxed hand), each with its own drawn style;
then :func:`~dexgym.planner.navigation.fit_nf_model` on their reach to the pre-grasp
(:attr:`~dexgym.planner.demonstrations.Demonstration.x_reach`: PCA, 3 components; the B-spline obstacle
function); then a check that the learned flow brings every training start to its goal
(:func:`~dexgym.planner.navigation.integrate_reach`). The models ship as
``dexgym/planner/data/nf_reach_grasp_<object>.npz`` (a few kB each): nothing is trained at run time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np

from dexgym.arms.workspace import DEFAULT_LAYOUT, DEMO_REGION, ReachGraspLayout
from dexgym.hands.library import make_hand
from dexgym.objects import OBJECTS, make_object
from dexgym.planner.demonstrations import DemoGenerator, Demonstration, draw_style
from dexgym.planner.navigation import NFReachModel, fit_nf_model, integrate_reach

DATA_DIR = "data"
OBJECT_NAMES = ("cylinder", "bottle", "sphere", "box")


def model_file(object_name: str) -> str:
    return f"nf_reach_grasp_{object_name}.npz"


@cache
def load_nf_model(object_name: str) -> NFReachModel:
    """The shipped model of ``object_name`` (cylinder, bottle, sphere, box)."""
    if object_name not in OBJECT_NAMES:
        raise ValueError(f"no navigation-function model for object={object_name!r}; expected one of {OBJECT_NAMES}")
    ref = resources.files("dexgym.planner").joinpath(DATA_DIR, model_file(object_name))
    with resources.as_file(ref) as path:
        if not Path(path).exists():
            raise FileNotFoundError(f"{path} is missing: run `python -m dexgym.planner.nf_models` to train it")
        return NFReachModel.load(path)


def sample_start(
    layout: ReachGraspLayout, obj_name: str, rng: np.random.Generator, region=DEMO_REGION
) -> tuple[np.ndarray, float, np.ndarray]:
    """An object pose (centre, yaw) in ``region`` and an arm start, drawn as the environment draws them."""
    obj = make_object(obj_name)
    x0, x1, y0, y1 = region
    pos = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1), layout.object_centre_height(obj)])
    yaw = float(rng.uniform(-np.pi, np.pi))
    arm = layout.make_arm()
    lo, hi = arm.joint_ranges.T
    q0 = np.clip(arm.home_pose + rng.uniform(-1.0, 1.0, arm.n_joints) * layout.start_noise_rad, lo, hi)
    return pos, yaw, q0


def generate_demonstrations(
    object_name: str,
    n_demos: int,
    seed: int,
    layout: ReachGraspLayout = DEFAULT_LAYOUT,
    hand_name: str = "dlr_hit2",
    region=DEMO_REGION,
    dt_s: float = 0.04,
) -> list[Demonstration]:
    """``n_demos`` demonstrations towards ``object_name`` (module docstring), reproducible from ``seed``."""
    obj = make_object(object_name)
    hand = make_hand(hand_name).for_object(obj.name)
    gen = DemoGenerator(layout, layout.make_arm(), hand, dt_s)
    rng = np.random.default_rng([seed, OBJECT_NAMES.index(object_name) if object_name in OBJECT_NAMES else 9])
    out = []
    for _ in range(n_demos):
        pos, yaw, q0 = sample_start(layout, object_name, rng, region)
        out.append(gen.generate(obj, hand, pos, yaw, q0, layout.hand_rest_theta(hand), draw_style(rng)))
    return out


def train_object(object_name: str, n_demos: int = 40, seed: int = 0, log=print) -> NFReachModel:
    """Generate the demonstrations, fit the model, check its flow from every training start."""
    t0 = time.time()
    demos = generate_demonstrations(object_name, n_demos, seed)
    t_gen = time.time() - t0
    model = fit_nf_model(
        [d.x_reach for d in demos], object_name, durations_s=[float(d.time_s[d.pregrasp_index]) for d in demos]
    )
    from dexgym.arms.builder import HAND_VELOCITY_LIMIT_RAD_S

    arm = DEFAULT_LAYOUT.make_arm()
    n_hand = demos[0].theta_hand.shape[1]
    limits = np.concatenate([arm.velocity_limits, np.full(n_hand, HAND_VELOCITY_LIMIT_RAD_S)])
    converged = [integrate_reach(model, d.x[0], d.x_reach[-1], joint_speed_limits=limits)[1] for d in demos]
    model.info.update(
        {
            "seed": int(seed),
            "training_starts_converged": int(sum(converged)),
            "generation_s": round(t_gen, 1),
            "critical_radius": model.critical_radius(),
        }
    )
    log(f"{object_name}: {json.dumps(model.info)}")
    if not all(converged):
        raise RuntimeError(f"{object_name}: the learned flow misses {len(demos) - sum(converged)} training goals")
    return model


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Train the ReachGrasp-v0 navigation-function models.")
    parser.add_argument("--objects", nargs="+", default=list(OBJECT_NAMES), choices=sorted(OBJECTS))
    parser.add_argument("--demos", type=int, default=40, help="demonstrations per object")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="folder (default: the package's data folder)")
    args = parser.parse_args(argv)
    out = Path(args.out) if args.out else Path(__file__).resolve().parent / DATA_DIR
    out.mkdir(parents=True, exist_ok=True)
    for name in args.objects:
        model = train_object(name, args.demos, args.seed)
        model.save(out / model_file(name))
        load_nf_model.cache_clear()
    return 0


if __name__ == "__main__":
    sys.exit(main())
