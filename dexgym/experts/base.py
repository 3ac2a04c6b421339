"""The ``Expert`` protocol and the registry behind :func:`make_expert`.

An expert solves a task from the mechanics. It acts on the observation and ``info`` of the
previous step (``act``), and offers SB3's ``predict`` signature so evaluators written for
learned policies run it unchanged. Each expert's docstring lists the simulator quantities
it reads that a real robot would not have.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np


@runtime_checkable
class Expert(Protocol):
    """What every expert offers.

    Attributes:
        name: registry name.
        diagnostics: per-step diagnostics of the last ``act`` (e.g. ``solve_time_s``,
            ``status``), recorded in datasets and ``info`` by the wrappers.
    """

    name: str
    diagnostics: dict[str, Any]

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (call after ``env.reset``)."""

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        """The action for the current observation and the last step's ``info``."""

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3-style ``predict``: ``(action, state)``."""


class ExpertBase:
    """Shared plumbing: ``predict`` on top of ``act``, the last ``info``, diagnostics."""

    name = "expert"

    def __init__(self, env: gym.Env) -> None:
        self.env = env
        self.unwrapped = env.unwrapped
        self.diagnostics: dict[str, Any] = {}
        self._last_info: dict[str, Any] = {}
        self._rng = np.random.default_rng()

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)
        self._last_info = {}
        self.diagnostics = {}

    def observation_dict(self, obs: Any) -> dict[str, np.ndarray]:
        """The observation as a dict: a flat one (``flat_obs=True``) unflattened through the env's Dict space."""
        if isinstance(obs, dict):
            return obs
        space = getattr(self.unwrapped, "dict_observation_space", None)
        if space is None:
            raise ValueError(f"expert {self.name!r} needs a Dict observation; the env has no dict_observation_space")
        return gym.spaces.unflatten(space, np.asarray(obs))

    def observe_info(self, info: dict[str, Any]) -> None:
        """Hand the expert the ``info`` of the last reset/step (``predict`` callers do not pass it)."""
        self._last_info = info

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        if episode_start is not None and np.any(episode_start):
            self.reset()
        return self.act(observation, self._last_info), state


_REGISTRY: dict[str, tuple[Callable[..., Expert], tuple[str, ...], str]] = {}


def register_expert(name: str, env_ids: tuple[str, ...], description: str) -> Callable:
    """Class decorator: register an expert under ``name`` for the given env ids."""

    def wrap(cls: Callable[..., Expert]) -> Callable[..., Expert]:
        _REGISTRY[name] = (cls, env_ids, description)
        cls.name = name
        return cls

    return wrap


def expert_names() -> list[str]:
    _load_all()
    return sorted(_REGISTRY)


def expert_table() -> list[tuple[str, tuple[str, ...], str]]:
    """(name, env ids, description) of every registered expert."""
    _load_all()
    return [(n, ids, d) for n, (_, ids, d) in sorted(_REGISTRY.items())]


def make_expert(name: str, env: gym.Env, **config: Any) -> Expert:
    """Build the expert ``name`` for ``env`` (any wrapper around a dexgym env).

    Raises:
        ValueError: unknown name, or an env the expert does not solve.
    """
    _load_all()
    if name not in _REGISTRY:
        raise ValueError(f"expert={name!r} is not a known expert; expected one of {sorted(_REGISTRY)}")
    cls, env_ids, _ = _REGISTRY[name]
    spec_id = env.spec.id if env.spec is not None else None
    if spec_id is not None and env_ids and spec_id not in env_ids:
        raise ValueError(f"expert {name!r} solves {list(env_ids)}, not env {spec_id!r}")
    return cls(env, **config)


def _load_all() -> None:
    """Import the modules that register experts (kept lazy: no solver is built at import)."""
    import importlib

    for module in _EXPERT_MODULES:
        importlib.import_module(module)


#: modules that define registered experts (one line per module)
_EXPERT_MODULES: list[str] = [
    "dexgym.experts.scripted",
    "dexgym.experts.tactile_two_finger",
    "dexgym.experts.grasp_force",
    "dexgym.experts.tendon",
    "dexgym.experts.sensitivity_planner",
    "dexgym.experts.robust_grasp",
    "dexgym.experts.reach_grasp",
    "dexgym.experts.nf_reach_grasp",
]
