"""The SB3 algorithms a config's ``algo`` names: one registry, read by config validation and by training.

Kept apart from :mod:`agents.sb3` (training) and :mod:`agents.config` (loading) so that neither imports the
other for it: ``config -> algorithms`` and ``sb3 -> config, algorithms``, no cycle.
"""

from __future__ import annotations

import inspect
from typing import Any

from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm

#: ``algo`` of an SB3 config -> the Stable-Baselines3 class trained
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3}


def hyperparameter_names(algo: str) -> set[str]:
    """The keyword arguments the algorithm's constructor takes (its hyperparameters), ``env`` excluded."""
    return set(inspect.signature(ALGORITHMS[algo].__init__).parameters) - {"self", "env"}


def unknown_hyperparameters(algo: str, hyperparams: dict[str, Any]) -> set[str]:
    """The keys of ``hyperparams`` that the algorithm does not take."""
    return set(hyperparams) - hyperparameter_names(algo)
