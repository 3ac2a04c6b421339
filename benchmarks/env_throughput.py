"""How fast do dexgym's environments step, and how much does the Python layer cost?

For each environment and observation mode we run episodes through ``gym.make`` (the
wrappers a user gets) and, at every step, time two things on the same state and controls:

* ``env.step(action)`` -- everything a user pays for;
* a bare ``mujoco.mj_step(model, copy, nstep=frame_skip)`` on a copy of the state.

The *overhead ratio* is their ratio summed over the run (1.0 = the Python layer is free).
Tactile "on" is ``obs_mode="state+tactile"``, "off" is ``obs_mode="state"``; quality "on" is the
default ``quality_info=True`` (force closure, epsilon, friction margin in every info), "off" is
``quality_info=False`` (what the shipped SB3 configs use). Where
``gymnasium-robotics`` is installed, its Shadow-hand ``HandManipulateBlock-v1`` and the
touch-sensor variant are measured the same way, side by side. Its 1.4.x release asserts on
MuJoCo >= 3.12 (joint-type enums no longer compare equal to numpy ints); we apply an
``int()`` shim at run time and say so in the output.

Usage::

    python benchmarks/env_throughput.py            # ~2 minutes on 2 cores
    python benchmarks/env_throughput.py --steps 200
"""

from __future__ import annotations

import argparse
import time
import types

import gymnasium as gym
import mujoco
import numpy as np

import dexgym  # noqa: F401 - registers the environments

try:  # allow `python benchmarks/env_throughput.py` and `python -m benchmarks.env_throughput`
    from benchmarks._common import format_table, write_json
except ImportError:  # pragma: no cover
    from _common import format_table, write_json


def _paired_timing(env: gym.Env, policy, steps: int, seed: int) -> dict[str, float]:
    """Time env.step over a run, then a bare mj_step from every state the run passed through."""
    u = env.unwrapped
    model, data = u.model, u.data
    frame_skip = int(getattr(u, "frame_skip", getattr(u, "n_substeps", 1)))
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    size = mujoco.mj_stateSize(model, spec)
    states = np.empty((steps, size))
    # state elements are stored in the order of their bits: ctrl follows time..warmstart
    below_ctrl = int(mujoco.mjtState.mjSTATE_CTRL) - 1
    ctrl_adr = mujoco.mj_stateSize(model, below_ctrl)
    obs, info = env.reset(seed=seed)
    t_env = 0.0
    contacts = 0
    pc = time.perf_counter
    for n in range(steps):
        action = policy(obs, info)
        mujoco.mj_getState(model, data, states[n], spec)
        t0 = pc()
        obs, _, term, trunc, info = env.step(action)
        t_env += pc() - t0
        # the controls the env applied belong to the state the bare step starts from
        states[n, ctrl_adr : ctrl_adr + model.nu] = data.ctrl
        contacts += data.ncon
        if term or trunc:
            obs, info = env.reset()
    scratch = mujoco.MjData(model)
    t_bare = 0.0
    for n in range(steps):
        mujoco.mj_setState(model, scratch, states[n], spec)
        t0 = pc()
        mujoco.mj_step(model, scratch, nstep=frame_skip)
        t_bare += pc() - t0
    return {
        "env_step_us": 1e6 * t_env / steps,
        "bare_mj_step_us": 1e6 * t_bare / (steps * frame_skip),
        "frame_skip": frame_skip,
        "steps_per_s": steps / t_env,
        "overhead_ratio": t_env / t_bare,
        "mean_contacts": contacts / steps,
    }


def _benchmark_policy(env_id: str, env: gym.Env):
    """Random actions for Grasp; for HoldForce, the settled grasp held with a little noise (contact-rich)."""
    if env_id.endswith("HoldForce-v0"):
        rng = np.random.default_rng(0)
        state: dict[str, np.ndarray] = {}

        def hold(obs, info):
            if "settle_action" in info:
                state["a"] = info["settle_action"]
            return np.clip(state["a"] + 0.02 * rng.standard_normal(state["a"].shape), -1, 1)

        return hold
    env.action_space.seed(0)
    return lambda obs, info: env.action_space.sample()


def _dexgym_rows(steps: int) -> list[dict]:
    rows = []
    envs = ("dexgym/Grasp-v0", "dexgym/HoldForce-v0")
    # (env, hand, obs_mode, quality_info): the default env (tactile + quality), then without quality
    # (what the shipped SB3 configs train with), then without tactile either.
    cases = [(e, "dlr_hit2", "state+tactile", True) for e in envs]
    cases += [(e, "dlr_hit2", m, False) for e in envs for m in ("state+tactile", "state")]
    cases += [(e, "four_finger", "state+tactile", False) for e in envs]
    for env_id, hand, mode, quality in cases:
        env = gym.make(env_id, hand=hand, obs_mode=mode, quality_info=quality)
        r = _paired_timing(env, _benchmark_policy(env_id, env), steps, seed=0)
        rows.append(
            {"env": env_id, "hand": hand, "tactile": "on" if "tactile" in mode else "off",
             "quality": "on" if quality else "off", **r}
        )  # fmt: skip
        env.close()
    return rows


def _shim_gymnasium_robotics() -> bool:
    """Make gymnasium-robotics 1.4.x work on MuJoCo >= 3.12 (joint-type enums as ints)."""
    from gymnasium_robotics.utils import mujoco_utils

    ints = types.SimpleNamespace(**{k: int(v) for k, v in mujoco.mjtJoint.__members__.items()})

    class _Proxy(types.ModuleType):
        def __getattr__(self, name):
            return getattr(mujoco, name)

    proxy = _Proxy("mujoco")
    proxy.mjtJoint = ints
    mujoco_utils.mujoco = proxy
    return True


def _robotics_rows(steps: int) -> tuple[list[dict], str]:
    try:
        import gymnasium_robotics
    except ImportError:
        return [], "gymnasium-robotics not installed: peer rows skipped (pip install gymnasium-robotics)"
    gym.register_envs(gymnasium_robotics)
    note = f"gymnasium-robotics {gymnasium_robotics.__version__}"
    try:
        env = gym.make("HandManipulateBlock-v1")
        env.reset(seed=0)
        env.close()
    except AssertionError:
        _shim_gymnasium_robotics()
        note += " (int() shim on joint-type enums applied at run time: that release asserts on mujoco>=3.12)"
    rows = []
    for env_id in ("HandManipulateBlock-v1", "HandManipulateBlock_BooleanTouchSensors-v1"):
        env = gym.make(env_id)
        env.action_space.seed(0)

        def policy(obs, info, env=env):
            return env.action_space.sample()

        r = _paired_timing(env, policy, steps, seed=0)
        rows.append(
            {"env": env_id, "hand": "shadow", "tactile": "touch" if "Touch" in env_id else "off", "quality": "-", **r}
        )
        env.close()
    return rows, note


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=600, help="timed env steps per row")
    args = parser.parse_args()
    rows = _dexgym_rows(args.steps)
    peer_rows, note = _robotics_rows(args.steps)
    rows += peer_rows
    cols = [
        "env",
        "hand",
        "tactile",
        "quality",
        "steps_per_s",
        "env_step_us",
        "bare_mj_step_us",
        "frame_skip",
        "overhead_ratio",
    ]
    cols.append("mean_contacts")
    print(format_table(rows, cols))
    print(note)
    path = write_json("env_throughput", {"rows": rows, "note": note, "steps": args.steps})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
