"""How fast do dexgym's environments step, and how much does the Python layer cost?

For every id, the default ``gym.make(id)`` (the wrappers a user gets) is run under uniformly random actions
(reset-heavy: what an untrained policy does) and under the id's analytic expert; then variants of Grasp and
HoldForce (quality info on, tactile off, the four-finger hand; HoldForce's variants hold the settled grasp with a
little noise). At every step two things are timed on the same state and controls:

* ``env.step(action)`` -- everything a user pays for (the policy's own time and resets are not counted);
* a bare ``mujoco.mj_step(model, copy, nstep=frame_skip)`` on a copy of the state.

The *overhead ratio* is their ratio summed over the run (1.0 = the Python layer is free; issue 15's target
<= 1.10 for the five-finger ids). Tactile "on" is an ``obs_mode`` with tactile keys; quality "on" is
``quality_info=True`` (force closure, epsilon, friction margin in every info; off by default). Where
``gymnasium-robotics`` is installed, its Shadow-hand ``HandManipulateBlock-v1`` and the
touch-sensor variant are measured the same way, side by side. Its 1.4.x release asserts on
MuJoCo >= 3.12 (joint-type enums no longer compare equal to numpy ints); we apply an
``int()`` shim at run time and say so in the output.

Usage::

    python benchmarks/env_throughput.py            # every id, random and expert, plus variants (~15 min)
    python benchmarks/env_throughput.py --steps 200 --ids dexgym/Grasp-v0 --no-variants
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


def _paired_timing(env: gym.Env, policy, steps: int, seed: int, on_reset=None) -> dict[str, float]:
    """Time env.step over a run, and a bare mj_step from every state the run passed through.

    The bare steps of an episode are timed when it ends, before the reset that may change the model (a
    rescaled mass, a new two-finger object): each state is stepped on its own episode's model.
    ``on_reset(seed)`` is called after every reset (an expert's own reset); resets are not timed."""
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
    episode = 0
    if on_reset is not None:
        on_reset(seed)
    t_env = 0.0
    contacts = 0
    pc = time.perf_counter
    scratch = mujoco.MjData(model)
    t_bare = 0.0
    first = 0  # the first state of the current episode

    def bare_steps(start: int, stop: int) -> float:
        """Time the bare steps from states ``start..stop-1`` on the model as it is now."""
        total = 0.0
        for k in range(start, stop):
            mujoco.mj_setState(model, scratch, states[k], spec)
            t0 = pc()
            mujoco.mj_step(model, scratch, nstep=frame_skip)
            total += pc() - t0
        return total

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
            t_bare += bare_steps(first, n + 1)
            first = n + 1
            episode += 1
            obs, info = env.reset(seed=seed + episode)
            if on_reset is not None:
                on_reset(seed + episode)
    t_bare += bare_steps(first, steps)
    return {
        "env_step_us": 1e6 * t_env / steps,
        "bare_mj_step_us": 1e6 * t_bare / (steps * frame_skip),
        "frame_skip": frame_skip,
        "steps_per_s": steps / t_env,
        "overhead_ratio": t_env / t_bare,
        "mean_contacts": contacts / steps,
        "episodes": episode + 1,
    }


#: the expert row of each id (the default ``gym.make(id)`` driven by its analytic expert)
EXPERT_OF = {
    "dexgym/Grasp-v0": "grasp_qp",
    "dexgym/HoldForce-v0": "hold_qp",
    "dexgym/Translate-v0": "sensitivity_planner",
    "dexgym/Rotate-v0": "sensitivity_planner",
    "dexgym/TranslateRotate-v0": "sensitivity_planner",
    "dexgym/TactileRotate-v0": "tactile_two_finger",
    "dexgym/TactileRegrasp-v0": "tactile_two_finger",
    "dexgym/ReachGrasp-v0": "nf_reach_grasp",
}


def _hold_with_noise(env: gym.Env):
    """HoldForce's settled grasp held with a little noise (contact-rich; the variant rows of HoldForce)."""
    rng = np.random.default_rng(0)
    state: dict[str, np.ndarray] = {}

    def hold(obs, info):
        if "settle_action" in info:
            state["a"] = info["settle_action"]
        return np.clip(state["a"] + 0.02 * rng.standard_normal(state["a"].shape), -1, 1)

    return hold


def _row(env_id: str, kwargs: dict, policy_name: str, steps: int) -> dict:
    env = gym.make(env_id, **kwargs)
    on_reset = None
    if policy_name == "random":
        env.action_space.seed(0)
        policy = lambda obs, info: env.action_space.sample()  # noqa: E731
    elif policy_name == "hold+noise":
        policy = _hold_with_noise(env)
    else:
        from dexgym.experts import make_expert

        expert = make_expert(policy_name, env)
        policy, on_reset = expert.act, expert.reset
    r = _paired_timing(env, policy, steps, seed=0, on_reset=on_reset)
    u = env.unwrapped
    mode = getattr(u, "obs_mode", "state+tactile")
    env.close()
    return {
        "env": env_id,
        "hand": kwargs.get("hand", getattr(getattr(u, "hand", None), "name", "-")),
        "kwargs": ", ".join(f"{k}={v}" for k, v in kwargs.items()) or "default",
        "policy": policy_name,
        "tactile": "on" if "tactile" in mode else "off",
        "quality": "on" if getattr(u, "quality_info", False) else "off",
        **r,
    }


def _dexgym_rows(steps: int, ids: list[str], variants: bool) -> list[dict]:
    """Per id, the default ``gym.make(id)`` under uniformly random actions and under its expert; then variants
    of Grasp/HoldForce (quality info on, tactile off, the four-finger hand)."""
    rows = []
    for env_id in ids:
        for policy in ("random", EXPERT_OF[env_id]):
            rows.append(_row(env_id, {}, policy, steps))
            print(f"  {env_id} {policy}: {rows[-1]['overhead_ratio']:.2f}x", flush=True)
    if variants:
        for env_id, policy in (("dexgym/Grasp-v0", "random"), ("dexgym/HoldForce-v0", "hold+noise")):
            for kwargs in ({"quality_info": True}, {"obs_mode": "state"}, {"hand": "four_finger"}):
                rows.append(_row(env_id, kwargs, policy, steps))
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
            {
                "env": env_id,
                "hand": "shadow",
                "kwargs": "default",
                "policy": "random",
                "tactile": "touch" if "Touch" in env_id else "off",
                "quality": "-",
                **r,
            }
        )
        env.close()
    return rows, note


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=600, help="timed env steps per row")
    parser.add_argument("--ids", nargs="+", default=list(EXPERT_OF), help="dexgym ids (default: all eight)")
    parser.add_argument("--no-variants", action="store_true", help="only the default rows of each id")
    args = parser.parse_args()
    unknown = sorted(set(args.ids) - set(EXPERT_OF))
    if unknown:
        parser.error(f"--ids {unknown}: expected some of {sorted(EXPERT_OF)}")
    if args.steps < 1:
        parser.error(f"--steps {args.steps} must be at least 1")
    rows = _dexgym_rows(args.steps, args.ids, not args.no_variants)
    peer_rows, note = _robotics_rows(args.steps)
    rows += peer_rows
    cols = ["env", "hand", "kwargs", "policy", "tactile", "quality", "steps_per_s", "env_step_us", "bare_mj_step_us"]
    cols += ["frame_skip", "overhead_ratio", "mean_contacts", "episodes"]
    print(format_table(rows, cols))
    print(note)
    path = write_json("env_throughput", {"rows": rows, "note": note, "steps": args.steps})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
