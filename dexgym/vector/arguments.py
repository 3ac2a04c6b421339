"""The arguments of the dexgym vector envs, checked: construction, autoreset mode, reset seeds and mask, actions.

Shared by :class:`~dexgym.vector.env.DexHandVectorEnv` and
:class:`~dexgym.vector.batched_physics.BatchedPhysicsVectorEnv`; each check raises the ``ValueError`` (or
``RuntimeError``) naming the bad argument that the env's method documents.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from dexgym.arguments import fail

_AUTORESET_NAMES = {
    **{m.value.lower(): m for m in AutoresetMode},
    **{m.name.lower(): m for m in AutoresetMode},
}


def parse_autoreset_mode(value: AutoresetMode | str) -> AutoresetMode:
    """An :class:`AutoresetMode` from itself or a name (``"next_step"``, ``"NextStep"``, ...)."""
    if isinstance(value, AutoresetMode):
        return value
    if isinstance(value, str) and value.lower() in _AUTORESET_NAMES:
        return _AUTORESET_NAMES[value.lower()]
    raise ValueError(
        f"autoreset_mode={value!r} is not valid; expected an AutoresetMode or one of "
        f"{sorted({m.value for m in AutoresetMode} | {m.name.lower() for m in AutoresetMode})}"
    )


def available_cpus() -> int:
    """The CPU cores this process may run on (its affinity mask; all cores where there is none)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def check_vector_arguments(num_envs: Any, nthread: Any, max_episode_steps: Any) -> None:
    """The arguments every dexgym vector env takes: ``ValueError`` naming the bad one."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
        raise ValueError(f"num_envs={num_envs!r} is invalid; expected an integer >= 1")
    if nthread is not None and (isinstance(nthread, bool) or not isinstance(nthread, int | np.integer) or nthread < 0):
        raise ValueError(f"nthread={nthread!r} is invalid; expected None, 0 (all CPUs) or a positive integer")
    if max_episode_steps is not None and (
        isinstance(max_episode_steps, bool)
        or not isinstance(max_episode_steps, int | np.integer)
        or max_episode_steps < 1
    ):
        raise ValueError(f"max_episode_steps={max_episode_steps!r} is invalid; expected None or an integer >= 1")


def check_steppable(has_reset: np.ndarray, finished: np.ndarray, mode: AutoresetMode) -> None:
    """Refuse a ``step`` before every sub-env was reset, or of a finished one under ``DISABLED`` autoresets."""
    if not has_reset.all():
        raise RuntimeError(
            f"call reset() before step(): environment(s) {np.flatnonzero(~has_reset).tolist()} were never reset"
        )
    if mode == AutoresetMode.DISABLED and finished.any():
        raise RuntimeError(
            f"environment(s) {np.flatnonzero(finished).tolist()} finished their episodes and "
            "autoreset_mode is DISABLED: reset them with reset(options={'reset_mask': mask}) before stepping"
        )


def reset_seeds(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """Per simulation, the seed of a vector ``reset(seed=...)``: ``None`` for all, ``seed + i`` or the list's."""
    if seed is None:
        seeds: list[int | None] = [None] * n
    elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
        seeds = [int(seed) + i for i in range(n)]
    else:
        seeds = [None if s is None else int(s) for s in seed]
        if len(seeds) != n:
            raise ValueError(f"seed has {len(seeds)} entries; a list of seeds must have num_envs={n} entries")
    return seeds


def reset_options(options: dict[str, Any] | None, n: int) -> tuple[dict[str, Any] | None, np.ndarray]:
    """A vector ``reset``'s options without ``"reset_mask"`` (a copy), and that mask ((N,) bool; all by default)."""
    options = dict(options) if options is not None else None
    mask = np.ones(n, dtype=bool)
    if options is not None and "reset_mask" in options:
        mask = options.pop("reset_mask")
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,):
            raise ValueError(
                f"options['reset_mask'] must be a numpy bool array of shape ({n},), got {type(mask).__name__} "
                f"{getattr(mask, 'dtype', '')} {getattr(mask, 'shape', '')}"
            )
        if not mask.any():
            raise ValueError("options['reset_mask'] must select at least one environment")
    return options, mask


def step_actions(actions: Any, n: int, n_act: int) -> np.ndarray:
    """A vector ``step``'s actions as a new (N, n_actuators) float64 array (``TypeError`` / ``ValueError`` if not)."""
    try:
        a = np.array(actions, dtype=np.float64)
    except (TypeError, ValueError):
        fail("actions", actions, f"numbers of shape (num_envs, n_actuators) = {(n, n_act)}", type_error=True)
    if a.shape != (n, n_act):
        raise ValueError(f"actions has shape {a.shape}; expected (num_envs, n_actuators) = {(n, n_act)}")
    return a
