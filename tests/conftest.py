"""Shared test helpers."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")


def run_episode(env, expert, seed: int, options: dict | None = None) -> dict:
    """Reset ``env`` and ``expert`` with ``seed``, run the expert to the episode's end, return the last info."""
    obs, info = env.reset(seed=seed, options=options)
    expert.reset(seed)
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(expert.act(obs, info))
        done = term or trunc
    return info
