"""Shared test helpers."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.fixture
def load_benchmark(monkeypatch):
    """``load_benchmark(name)``: the script ``benchmarks/<name>.py`` imported as a module (``benchmarks/`` on
    ``sys.path`` for the test, so its ``_common`` imports resolve)."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))

    def load(name: str):
        spec = importlib.util.spec_from_file_location(f"benchmark_{name}", BENCHMARKS / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load


def run_episode(env, expert, seed: int, options: dict | None = None) -> dict:
    """Reset ``env`` and ``expert`` with ``seed``, run the expert to the episode's end, return the last info."""
    obs, info = env.reset(seed=seed, options=options)
    expert.reset(seed)
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(expert.act(obs, info))
        done = term or trunc
    return info
