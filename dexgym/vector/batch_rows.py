"""Rows of batched observations and infos: one simulation's entries read from, or written into, the N-row arrays.

A vector observation is an (N, D) array (flat observations) or a dict of (N, ...) arrays; a vector ``info`` is
Gymnasium's dict of (N,) arrays with a ``_<key>`` bool mask per key (``SyncVectorEnv``'s layout). These functions
convert between them and a single env's observation / info, as the vector envs' resets and autoresets need.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


def empty_obs(
    n: int, flat: bool, single_space: gym.spaces.Space, dict_space: gym.spaces.Dict
) -> dict[str, np.ndarray] | np.ndarray:
    """Zeros for N observations: (N, D) if ``flat`` (D: ``single_space``'s shape), else one per ``dict_space`` key."""
    if flat:
        return np.zeros((n, *single_space.shape))
    return {k: np.zeros((n, *sp.shape), dtype=sp.dtype) for k, sp in dict_space.items()}


def copy_obs(obs: Any) -> Any:
    """A copy of a vector observation (array or dict of arrays)."""
    return {k: v.copy() for k, v in obs.items()} if isinstance(obs, dict) else obs.copy()


def write_obs_row(obs: Any, i: int, row: Any) -> None:
    """Write a single env's observation ``row`` into row ``i`` of the vector observation ``obs``."""
    if isinstance(obs, dict):
        for k, v in obs.items():
            v[i] = row[k]
    else:
        obs[i] = row


def obs_row(obs: Any, i: int) -> Any:
    """Row ``i`` of a vector observation, as a single env's observation (a copy)."""
    if isinstance(obs, dict):
        return {k: v[i].copy() for k, v in obs.items()}
    return obs[i].copy()


def info_row(info: dict[str, Any], i: int) -> dict[str, Any]:
    """Simulation ``i``'s entries of a vector info, as a single env's info (Python scalars)."""
    out: dict[str, Any] = {}
    for k, v in info.items():
        if k.startswith("_") or not info.get(f"_{k}", np.zeros(i + 1, bool))[i]:
            continue
        if isinstance(v, dict):
            continue
        x = v[i]
        out[k] = x.item() if isinstance(x, np.generic) else (x.copy() if isinstance(x, np.ndarray) else x)
    return out


def clear_rows(info: dict[str, Any], rows: Any, keep: tuple[str, ...] = ()) -> None:
    """Unset ``rows`` of every top-level info key (mask False, value zero), as an env that did not report it."""
    for key in [k for k in info if not k.startswith("_") and k not in keep]:
        value = info[key]
        if isinstance(value, np.ndarray):
            value[rows] = None if value.dtype == object else 0
        info[f"_{key}"][rows] = False
        if not info[f"_{key}"].any():  # no environment reports it (as SyncVectorEnv: the key is absent)
            del info[key], info[f"_{key}"]
