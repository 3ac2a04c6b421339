"""Malformed calls (NaN, inf, wrongly shaped or typed actions; odd seeds and reset options) and copies (a pickled
and a deep-copied env step bit-identically to the original).
"""

from __future__ import annotations

import copy
import pickle
import time
from typing import Any

import numpy as np

from dexgym.fuzzing.model import ENV_IDS, IN_HAND, INF, NAN, REACH, TWO_FINGER
from dexgym.fuzzing.runner import Case, Outcome, Timeout, all_finite, time_limit


# ---------------------------------------------------------------------- malformed calls
def _malformed_actions(n_act: int) -> list[tuple[Any, str]]:
    nan = np.zeros(n_act)
    nan[0] = NAN
    inf = np.zeros(n_act)
    inf[-1] = INF
    return [
        (nan, "nan"),
        (inf, "inf"),
        (np.zeros(n_act + 1), "shape"),
        (np.zeros((1, n_act)), "shape"),
        ([0.0] * max(1, n_act - 1), "shape"),
        (None, "type"),
        ("up", "type"),
        (np.array(["a"] * n_act), "type"),
        (np.zeros(0), "shape"),
    ]


ODD_SEEDS: tuple[tuple[Any, bool], ...] = (
    (0, True),
    (2**32 - 1, True),
    (2**63 - 1, True),
    (np.int64(7), True),
    (None, True),
    (-1, False),
    (1.5, False),
    ("7", False),
)


def _odd_options(env_id: str) -> list[tuple[Any, bool]]:
    out: list[tuple[Any, bool]] = [(None, True), ({}, True), ("string", False), (5, False), ({"bogus": 1}, False)]
    if env_id in IN_HAND:
        out += [({"command": np.zeros(6)}, True), ({"command": [0.0, 1.0]}, False), ({"command": "x"}, False)]
        out += [({"command": [NAN] * 6}, False)]
    if env_id == "dexgym/TactileRotate-v0":
        out += [({"gamma_d_deg": 10.0}, True), ({"gamma_d_deg": "x"}, False), ({"gamma_d_deg": NAN}, False)]
    if env_id == "dexgym/TactileRegrasp-v0":
        out += [({"weights": (1.0, 0.0)}, True), ({"weights": (0.0, 0.0)}, False), ({"weights": "x"}, False)]
    if env_id in TWO_FINGER:
        out += [({"object": "disc"}, True), ({"object": "blob"}, False)]
    if env_id in REACH:  # reset(options={"object_pose": (x, y, yaw)}): anywhere on the outer region
        out += [({"object_pose": (0.6, 0.05, 0.5)}, True), ({"object_pose": (0.45, -0.2, -3.0)}, True)]
        out += [({"object_pose": (0.0, 0.0, 0.0)}, False), ({"object_pose": (0.6, NAN, 0.0)}, False)]
        out += [({"object_pose": (0.6, 0.0)}, False), ({"object_pose": "x"}, False)]
    return out


def call_cases(env_ids: tuple[str, ...] = ENV_IDS) -> list[Case]:
    """Per id: every malformed action, odd seed and reset option (one case each)."""
    cases = []
    for env_id in env_ids:
        n_act = 4 if env_id in TWO_FINGER else 15
        for k, (_, why) in enumerate(_malformed_actions(n_act)):
            cases.append(Case("malformed_action", env_id, why=why, invalid="action", extra={"index": k}))
        for k, (_, ok) in enumerate(ODD_SEEDS):
            cases.append(Case("seed", env_id, invalid=None if ok else "seed", extra={"index": k}))
        for k, (_, ok) in enumerate(_odd_options(env_id)):
            cases.append(Case("options", env_id, invalid=None if ok else "options", extra={"index": k}))
    return cases


def run_call_cases(cases: list[Case], timeout_s: float = 300.0) -> list[Outcome]:
    """Run :func:`call_cases` (one env per id, reused across its cases)."""
    import gymnasium as gym

    import dexgym  # noqa: F401

    envs: dict[str, Any] = {}
    out = []
    for case in cases:
        t0 = time.perf_counter()
        try:
            with time_limit(timeout_s):
                env = envs.get(case.env_id)
                if env is None:
                    env = envs[case.env_id] = gym.make(case.env_id)
                out.append(_run_call(env, case, t0))
        except Timeout as e:
            out.append(Outcome(case, "hang", str(e), time.perf_counter() - t0))
        except Exception as e:  # noqa: BLE001
            out.append(Outcome(case, "crash", f"{type(e).__name__}: {e}"[:300], time.perf_counter() - t0))
    for env in envs.values():
        env.close()
    return out


def _run_call(env: Any, case: Case, t0: float) -> Outcome:
    k = case.extra["index"]
    if case.kind == "malformed_action":
        env.reset(seed=0)
        action = _malformed_actions(env.action_space.shape[0])[k][0]
        try:
            env.step(action)
        except (ValueError, TypeError) as e:
            ok = "action" in str(e)
            return Outcome(case, "refused" if ok else "bad_message", f"{type(e).__name__}: {e}"[:300])
        return Outcome(case, "silent_accept", f"action {action!r} stepped", time.perf_counter() - t0)
    if case.kind == "seed":
        value = ODD_SEEDS[k][0]
        return _try_reset(env, case, {"seed": value}, "seed", t0)
    value = _odd_options(case.env_id)[k][0]
    return _try_reset(env, case, {"seed": 0, "options": value}, "options", t0)


def _try_reset(env: Any, case: Case, kwargs: dict[str, Any], name: str, t0: float) -> Outcome:
    try:
        obs, info = env.reset(**kwargs)
    except (ValueError, TypeError) as e:
        if case.invalid is None:
            return Outcome(case, "false_refusal", f"{type(e).__name__}: {e}"[:300])
        # Gymnasium's own seeding refuses bad seeds ("Seed must be a non-negative integer")
        ok = name in str(e).lower() or "options" in str(e)
        return Outcome(case, "refused" if ok else "bad_message", f"{type(e).__name__}: {e}"[:300])
    if case.invalid is not None:
        return Outcome(case, "silent_accept", f"reset({kwargs!r}) accepted", time.perf_counter() - t0)
    if not (all_finite(obs) and all_finite(info)):
        return Outcome(case, "non_finite", "reset", time.perf_counter() - t0)
    obs, reward, *_ = env.step(env.action_space.sample())
    if not (all_finite(obs) and all_finite(reward)):
        return Outcome(case, "non_finite", "step after reset", time.perf_counter() - t0)
    return Outcome(case, "ok", "", time.perf_counter() - t0)


# ---------------------------------------------------------------------- copies
def run_copy_case(case: Case, steps: int = 5, timeout_s: float = 300.0) -> Outcome:
    """A pickled and a deep-copied env, from the same state, step bit-identically to the original."""
    import gymnasium as gym

    import dexgym  # noqa: F401

    t0 = time.perf_counter()
    try:
        with time_limit(timeout_s):
            env = gym.make(case.env_id, **case.kwargs)
            env.reset(seed=case.seed)
            copies = {"pickle": pickle.loads(pickle.dumps(env)), "deepcopy": copy.deepcopy(env)}
            rng = np.random.default_rng(case.seed)
            for k in range(steps):
                action = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
                ref = env.step(action)
                for name, other in copies.items():
                    got = other.step(action)
                    if not _same(ref[0], got[0]) or ref[1] != got[1]:
                        return Outcome(case, "crash", f"{name} copy differs at step {k}", time.perf_counter() - t0)
            return Outcome(case, "ok", "", time.perf_counter() - t0)
    except Timeout as e:
        return Outcome(case, "hang", str(e), time.perf_counter() - t0)
    except Exception as e:  # noqa: BLE001
        return Outcome(case, "crash", f"{type(e).__name__}: {e}"[:300], time.perf_counter() - t0)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, dict):
        return set(a) == set(b) and all(_same(a[k], b[k]) for k in a)
    return bool(np.array_equal(np.asarray(a), np.asarray(b)))
