"""Whole episodes: extreme actions on a default env (:func:`run_episode_case`), and every expert under the
sensors' imperfections (:func:`run_expert_episode`: an expert must return a valid action and report, never raise).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from dexgym.fuzzing.model import ENV_IDS
from dexgym.fuzzing.runner import Case, Outcome, Timeout, run_steps, time_limit

# ---------------------------------------------------------------------- episodes of extreme actions
POLICIES = ("random", "bang_bang", "saturate_high", "saturate_low", "far_out_of_range", "alternate", "zeros")


def extreme_policy(name: str, seed: int) -> Callable[[int, Any], np.ndarray]:
    """An action sequence that stresses the physics (all within or beyond [-1, 1]; the envs clip)."""
    rng = np.random.default_rng(seed)

    def act(k: int, space: Any) -> np.ndarray:
        shape = space.shape
        if name == "random":
            return rng.uniform(-1.0, 1.0, shape).astype(np.float32)
        if name == "bang_bang":
            return rng.choice([-1.0, 1.0], shape).astype(np.float32)
        if name == "saturate_high":
            return np.ones(shape, np.float32)
        if name == "saturate_low":
            return -np.ones(shape, np.float32)
        if name == "far_out_of_range":
            return rng.choice([-1e6, 1e6, 3.0, -7.5], shape).astype(np.float32)
        if name == "alternate":
            return np.full(shape, 1.0 if k % 2 else -1.0, np.float32)
        return np.zeros(shape, np.float32)

    return act


def episode_cases(rng: np.random.Generator, n: int, env_ids: tuple[str, ...] = ENV_IDS) -> list[Case]:
    """``n`` whole episodes of extreme actions over ``env_ids`` (each with a policy and a seed)."""
    cases = []
    for k in range(n):
        env_id = env_ids[k % len(env_ids)]
        policy = POLICIES[int(rng.integers(len(POLICIES)))]
        kwargs = {"control": "torque"} if rng.random() < 0.3 else {}
        cases.append(Case("episode", env_id, kwargs, seed=int(rng.integers(2**31)), extra={"policy": policy}))
    return cases


def run_episode_case(case: Case, timeout_s: float = 600.0) -> Outcome:
    """A whole episode (to its end) under an extreme policy: no exception, everything finite."""
    import gymnasium as gym

    import dexgym  # noqa: F401

    t0 = time.perf_counter()
    env = None
    try:
        with time_limit(timeout_s):
            env = gym.make(case.env_id, **case.kwargs)
            out = run_steps(env, case, 10**6, t0, extreme_policy(case.extra["policy"], case.seed))
            out.detail += f" ({case.extra['policy']})"
            return out
    except Timeout as e:
        return Outcome(case, "hang", str(e), time.perf_counter() - t0)
    except Exception as e:  # noqa: BLE001
        return Outcome(case, "crash", f"{type(e).__name__}: {e}"[:300], time.perf_counter() - t0)
    finally:
        if env is not None:
            env.close()


# ---------------------------------------------------------------------- experts under sensor imperfections
#: (expert, env id, env kwargs): every registered expert on every id it solves (the tendon hand's expert on tendon3)
EXPERT_ROWS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("grasp_qp", "dexgym/Grasp-v0", {}),
    ("hold_qp", "dexgym/HoldForce-v0", {}),
    ("hold_settle", "dexgym/HoldForce-v0", {}),
    ("tendon_grip", "dexgym/Grasp-v0", {"hand": "tendon3"}),
    ("tendon_grip", "dexgym/HoldForce-v0", {"hand": "tendon3"}),
    ("sensitivity_planner", "dexgym/Translate-v0", {}),
    ("sensitivity_planner", "dexgym/Rotate-v0", {}),
    ("sensitivity_planner", "dexgym/TranslateRotate-v0", {}),
    ("tactile_two_finger", "dexgym/TactileRotate-v0", {}),
    ("tactile_two_finger", "dexgym/TactileRegrasp-v0", {}),
    # seed 003's scheme, from the start it is made for (README: best with grasp="robust")
    ("robust_grasp", "dexgym/Grasp-v0", {"grasp": "robust"}),
    ("robust_grasp", "dexgym/HoldForce-v0", {"grasp": "robust"}),
    ("nf_reach_grasp", "dexgym/ReachGrasp-v0", {}),
    ("reach_grasp_linear", "dexgym/ReachGrasp-v0", {}),
    ("reach_grasp_demo", "dexgym/ReachGrasp-v0", {}),
)

#: the sensor imperfections of the issue's target (noise 0.02-0.2 N, dead fraction 0.2, latency 2), and none
IMPERFECTIONS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("clean", {}),
    ("noise 0.02 N", {"noise_std_n": 0.02}),
    ("noise 0.05 N", {"noise_std_n": 0.05}),
    ("noise 0.1 N", {"noise_std_n": 0.1}),
    ("noise 0.2 N", {"noise_std_n": 0.2}),
    ("dead 0.2", {"dead_fraction": 0.2}),
    ("latency 2", {"latency_steps": 2}),
)


def run_expert_episode(
    expert: str, env_id: str, kwargs: dict[str, Any], tactile: dict[str, Any], seed: int, timeout_s: float = 900.0
) -> dict[str, Any]:
    """One expert episode under a sensor imperfection: success, the statuses it reported, any exception."""
    import gymnasium as gym

    import dexgym  # noqa: F401
    from dexgym.experts import make_expert

    t0 = time.perf_counter()
    out: dict[str, Any] = {"expert": expert, "env": env_id, "tactile": tactile, "seed": seed, "statuses": {}}
    try:
        with time_limit(timeout_s):
            env = gym.make(env_id, **kwargs, tactile=dict(tactile))
            policy = make_expert(expert, env)
            obs, info = env.reset(seed=seed)
            policy.reset(seed)
            done, steps = False, 0
            while not done:
                action = policy.act(obs, info)
                a = np.asarray(action)
                if a.shape != env.action_space.shape or not np.all(np.isfinite(a)):
                    raise ValueError(f"expert returned an invalid action {a!r}")
                obs, reward, terminated, truncated, info = env.step(action)
                status = str(policy.diagnostics.get("status", "none"))
                out["statuses"][status] = out["statuses"].get(status, 0) + 1
                done = terminated or truncated
                steps += 1
            out.update(outcome="ok", success=bool(info["is_success"]), steps=steps)
            env.close()
    except Timeout as e:
        out.update(outcome="hang", success=False, detail=str(e))
    except Exception as e:  # noqa: BLE001 - an expert must not raise: reported
        out.update(outcome="crash", success=False, detail=f"{type(e).__name__}: {e}"[:300])
    out["seconds"] = time.perf_counter() - t0
    return out
