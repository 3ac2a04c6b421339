"""The quick-start demo: roll out the tactile hand and show what its fingertips feel.

    python -m dexgym.demo                  # Grasp-v0 with the default hand and object
    python -m dexgym.demo --object bottle --episodes 3 --out outputs/demo

Runs episodes of ``dexgym/Grasp-v0`` with a simple tactile closing policy (each finger
closes until its pad reads a contact, then squeezes a little), prints per-step tactile
totals and a summary, and saves a picture of the final state with the tactile heat maps
(``<out>/grasp.png``; needs an OpenGL context, e.g. ``MUJOCO_GL=egl`` headless).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import dexgym  # noqa: F401 - registers the environments


class TactileClosingPolicy:
    """Close every finger along its closing path until its pad feels the object, then squeeze.

    Position control only. Not an expert (see ``dexgym.experts`` for those): a few lines
    that show the tactile observations at work.
    """

    def __init__(self, env: gym.Env, speed_per_step: float = 0.06, squeeze: float = 0.12) -> None:
        u = env.unwrapped
        self.env = u
        c = u.scene.coupling
        self.open = np.linalg.lstsq(c, u.hand.open_pose, rcond=None)[0]
        self.close = np.linalg.lstsq(c, u.hand.close_pose, rcond=None)[0]
        self.speed, self.squeeze = speed_per_step, squeeze
        self.finger_of_actuator = u.hand.actuator_fingers
        self.reset()

    def reset(self) -> None:
        self.s = np.zeros(len(self.env.hand.fingers))
        self.touched = np.zeros(len(self.env.hand.fingers), dtype=bool)

    def __call__(self, obs: dict) -> np.ndarray:
        touching = obs["tactile_total"] > 0.2
        newly = touching & ~self.touched
        self.s[newly] += self.squeeze
        self.touched |= touching
        self.s[~self.touched] += self.speed
        self.s = np.clip(self.s, 0.0, 1.0)
        s = self.s[self.finger_of_actuator]
        target = self.open + s * (self.close - self.open)
        return self.env.joint_targets_to_action(target)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Roll out dexgym/Grasp-v0 and show the tactile readings.")
    parser.add_argument("--hand", default="dlr_hit2")
    parser.add_argument("--object", default="cylinder")
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="outputs/demo", help="folder for the picture")
    parser.add_argument("--no-render", action="store_true", help="skip the picture")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")

    os.environ.setdefault("MUJOCO_GL", "egl")
    render = None if args.no_render else "rgb_array"
    env = gym.make("dexgym/Grasp-v0", hand=args.hand, object=args.object, render_mode=render)
    policy = TactileClosingPolicy(env)
    names = env.unwrapped.hand.finger_names
    successes = []
    for ep in range(args.episodes):
        obs, info = env.reset(seed=args.seed + ep)
        policy.reset()
        done, step, ret = False, 0, 0.0
        print(f"episode {ep}: hand={args.hand} object={args.object}")
        print("  step  t[s]  " + "  ".join(f"{n[:6]:>6}" for n in names) + "   (pad totals, N)")
        while not done:
            obs, reward, term, trunc, info = env.step(policy(obs))
            ret += reward
            done = term or trunc
            if step % 10 == 0 or done:
                totals = "  ".join(f"{x:6.2f}" for x in obs["tactile_total"])
                print(f"  {step:4d}  {info['time_s']:4.2f}  {totals}")
            step += 1
        lit = int((obs["tactile"] > 0.01).sum())
        successes.append(info["is_success"])
        print(
            f"  -> success={info['is_success']} return={ret:.2f} grip={info['grip_force']:.2f} N "
            f"lit taxels={lit}/{obs['tactile'].size} displacement={info['object_displacement'] * 1000:.1f} mm"
        )
    print(f"success rate {np.mean(successes):.2f} over {args.episodes} episodes (scripted policy, not an expert)")
    if render:
        try:
            frame = env.render()
            out = Path(args.out)
            out.mkdir(parents=True, exist_ok=True)
            from PIL import Image

            Image.fromarray(frame).save(out / "grasp.png")
            print(f"saved {out / 'grasp.png'} (scene above, tactile heat map per fingertip below)")
        except Exception as err:  # rendering needs an OpenGL context; the demo must not fail without one
            print(f"rendering skipped ({type(err).__name__}: {err}); set MUJOCO_GL=egl for headless rendering")
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
