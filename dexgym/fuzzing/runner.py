"""Fuzz cases and their outcomes, and the constructor calls: :class:`Case`, :class:`Outcome`, the time limit
(a hang), :func:`constructor_cases` drawn from :data:`~dexgym.fuzzing.model.ARGUMENTS` and their oracle
:func:`run_constructor_case`.
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dexgym.fuzzing.model import ARGUMENTS, COMBINATIONS, ENV_IDS

#: outcomes that are failures of the envs (the targets: zero of each)
FAILURES = ("crash", "hang", "non_finite", "silent_accept", "bad_message", "false_refusal")


class Timeout(Exception):
    """A case ran past its time limit (a hang)."""


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`Timeout` in the main thread after ``seconds`` (SIGALRM; no limit where unavailable)."""
    if seconds <= 0 or not hasattr(signal, "SIGALRM"):
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Timeout(f"no result after {seconds:g} s")

    old = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


# ---------------------------------------------------------------------- cases and outcomes
@dataclass
class Case:
    """One fuzz case: what to try and what the oracle expects."""

    kind: str
    env_id: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    invalid: str | None = None  # the argument whose value is invalid (None: every argument is valid)
    nested: str | None = None  # the nested key (a combination: the other argument) the error must name too
    why: str = ""  # the kind of invalidity (nan, inf, range, type, ...)
    seed: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def describe(self) -> str:
        kw = ", ".join(f"{k}={v!r}" for k, v in self.kwargs.items())
        return f"{self.kind} {self.env_id}({kw})" + (f" [{self.why}: {self.invalid}]" if self.invalid else "")


@dataclass
class Outcome:
    case: Case
    outcome: str
    detail: str = ""
    seconds: float = 0.0

    @property
    def failed(self) -> bool:
        return self.outcome in FAILURES


def constructor_cases(rng: np.random.Generator, n: int, env_ids: tuple[str, ...] = ENV_IDS) -> list[Case]:
    """``n`` constructor cases spread over ``env_ids``: 1-3 arguments, about 60 % with one invalid value."""
    cases = []
    for k in range(n):
        env_id = env_ids[k % len(env_ids)]
        table = ARGUMENTS[env_id]
        names = list(table)
        chosen = [names[i] for i in rng.choice(len(names), size=int(rng.integers(1, 4)), replace=False)]
        refused = [name for name in chosen if table[name].valid is None]
        if refused:  # an argument the id refuses whatever its value: the case's invalid one (at most one)
            chosen = [refused[0]] + [name for name in chosen if table[name].valid is not None]
        kwargs = {name: table[name].valid(rng) for name in chosen if table[name].valid is not None}
        case = Case("constructor", env_id, kwargs, seed=int(rng.integers(2**31)))
        if refused or rng.random() < 0.6:
            name = chosen[0]
            value, why, nested = table[name].draw_invalid(rng)
            kwargs[name] = value
            case.invalid, case.nested, case.why = name, nested, why
            if name == "render_mode" and not isinstance(value, str):
                # gym.make itself fails on a non-string render_mode (an AttributeError in Gymnasium's
                # registration.make, before any env code runs): such a call goes to the env class directly
                case.extra["direct"] = True
        if case.invalid is None:
            _mark_combination(case)
        cases.append(case)
    return cases


def _mark_combination(case: Case) -> None:
    """A case of valid values with a documented refused combination (:data:`COMBINATIONS`) is invalid."""
    for arg, value, other, values in COMBINATIONS.get(case.env_id, ()):
        mine, theirs = case.kwargs.get(arg), case.kwargs.get(other)
        if isinstance(mine, str) and mine == value and isinstance(theirs, str) and theirs in values:
            case.invalid, case.nested, case.why = arg, other, "combination"
            return


def all_finite(x: Any) -> bool:
    """Whether every number in an observation / info value is finite (strings and None pass)."""
    if isinstance(x, dict):
        return all(all_finite(v) for v in x.values())
    if isinstance(x, list | tuple):
        return all(all_finite(v) for v in x)
    if isinstance(x, bool | np.bool_ | str | type(None)):
        return True
    if isinstance(x, int | float | np.number):
        return math.isfinite(float(x))
    if isinstance(x, np.ndarray):
        return x.dtype.kind not in "fc" or bool(np.all(np.isfinite(x)))
    return True


def names_argument(message: str, case: Case) -> bool:
    name = case.invalid or ""
    return name in message and (case.nested is None or case.nested in message)


def run_constructor_case(case: Case, steps: int = 3, timeout_s: float = 300.0, render: bool = False) -> Outcome:
    """Build the env; an invalid case must be refused naming the argument, a valid one must run finitely.

    ``render``: render one frame of valid cases with ``render_mode="rgb_array"`` (EGL; keep it off in a
    process that imports torch afterwards, see design/MEASURED.md).
    """
    import gymnasium as gym

    import dexgym  # noqa: F401 - registers the ids

    t0 = time.perf_counter()
    env = None
    try:
        with time_limit(timeout_s):
            try:
                if case.extra.get("direct"):
                    from gymnasium.envs.registration import load_env_creator

                    env = load_env_creator(gym.spec(case.env_id).entry_point)(**case.kwargs)
                else:
                    env = gym.make(case.env_id, **case.kwargs)
            except (ValueError, TypeError) as e:
                if case.invalid is None:
                    return Outcome(case, "false_refusal", f"{type(e).__name__}: {e}", time.perf_counter() - t0)
                ok = names_argument(str(e), case)
                return Outcome(case, "refused" if ok else "bad_message", f"{type(e).__name__}: {e}"[:300])
            if case.invalid is not None:
                # accepted: does it fail later (a late error is still a silent accept of the value)?
                detail = "accepted"
                try:
                    env.reset(seed=case.seed)
                    env.step(env.action_space.sample())
                except Exception as e:  # noqa: BLE001 - classified below
                    detail = f"accepted, then {type(e).__name__}: {e}"
                return Outcome(case, "silent_accept", detail[:300], time.perf_counter() - t0)
            out = run_steps(env, case, steps, t0)
            if render and out.outcome == "ok" and case.kwargs.get("render_mode") == "rgb_array":
                frame = env.render()
                w, h = case.kwargs.get("width"), case.kwargs.get("height")
                if frame is None or (w is not None and frame.shape[1] != w) or (h is not None and frame.shape[0] < h):
                    return Outcome(case, "crash", f"render gave {None if frame is None else frame.shape}")
            return out
    except Timeout as e:
        return Outcome(case, "hang", str(e), time.perf_counter() - t0)
    except Exception as e:  # noqa: BLE001 - any other exception is a crash
        return Outcome(case, "crash", f"{type(e).__name__}: {e}"[:300], time.perf_counter() - t0)
    finally:
        if env is not None:
            env.close()


def run_steps(env: Any, case: Case, steps: int, t0: float, policy: Callable | None = None) -> Outcome:
    obs, info = env.reset(seed=case.seed)
    if not (all_finite(obs) and all_finite(info)):
        return Outcome(case, "non_finite", "reset", time.perf_counter() - t0)
    space = env.action_space
    space.seed(case.seed)
    n = 0
    for n in range(1, steps + 1):  # noqa: B007 - reported
        action = space.sample() if policy is None else policy(n, space)
        obs, reward, terminated, truncated, info = env.step(action)
        if not (all_finite(obs) and all_finite(reward) and all_finite(info)):
            bad = [k for k, v in info.items() if not all_finite(v)]
            return Outcome(case, "non_finite", f"step {n}: info keys {bad}", time.perf_counter() - t0)
        if not env.observation_space.contains(obs):
            return Outcome(case, "non_finite", f"step {n}: observation outside the observation space")
        if terminated or truncated:
            break
    return Outcome(case, "ok", f"{n} steps", time.perf_counter() - t0)
