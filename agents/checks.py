"""Checks a run's config against the world before ``train.py`` writes anything.

:func:`agents.config.load_config` checks a config's keys, types, finite numbers and ranges from the
file alone. :func:`check_before_training` checks what needs more than the file, all before
``runs/<dir>`` is created, so a bad config fails in seconds with one line naming the key, never
after training started:

* the env id is registered and the env accepts the kwargs (it is constructed once, with the
  training and the evaluation kwargs);
* SB3 hyperparameters have the types the algorithm's constructor declares (``n_steps: "many"`` is
  refused) and sensible ranges;
* dataset paths exist, are dexgym datasets of this layout and of the run's env, and datasets
  trained on together share their observation layout;
* BC's validation split holds at least one episode (else it would report ``val mse nan``) and
  leaves at least one to train on;
* the torch device exists.
"""

from __future__ import annotations

import inspect
import math
import sys
import types
import typing
from pathlib import Path
from typing import Any

from agents.config import BcConfig, ConfigError, ForceNetConfig, Sb3Config

#: (low, high, low inclusive) ranges of SB3 hyperparameters that are numbers.
HYPERPARAM_RANGES: dict[str, tuple[float, float, bool]] = {
    "learning_rate": (0.0, math.inf, False),
    "n_steps": (1, math.inf, True),
    "batch_size": (1, math.inf, True),
    "n_epochs": (1, math.inf, True),
    "gamma": (0.0, 1.0, False),
    "gae_lambda": (0.0, 1.0, True),
    "clip_range": (0.0, math.inf, False),
    "ent_coef": (0.0, math.inf, True),
    "vf_coef": (0.0, math.inf, True),
    "max_grad_norm": (0.0, math.inf, False),
    "buffer_size": (1, math.inf, True),
    "learning_starts": (0, math.inf, True),
    "tau": (0.0, 1.0, False),
    "gradient_steps": (-1, math.inf, True),
    "policy_delay": (1, math.inf, True),
    "target_policy_noise": (0.0, math.inf, True),
    "target_noise_clip": (0.0, math.inf, True),
}


def _matches(value: Any, hint: Any) -> bool:
    """Whether a YAML value can be passed for a parameter annotated ``hint`` (lenient where unsure)."""
    if hint is inspect.Parameter.empty or hint is Any:
        return True
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return any(_matches(value, a) for a in args)
    if hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    if origin is dict or hint is dict:
        return isinstance(value, dict)
    if origin in (list, tuple) or hint in (list, tuple):
        return isinstance(value, list | tuple)
    if origin is type or origin is typing.Type:  # noqa: UP006 - both spellings appear in SB3's hints
        return isinstance(value, type)
    if origin is not None and "Callable" in str(origin):
        return callable(value)
    if isinstance(hint, type):
        return isinstance(value, hint)
    return True  # an annotation this checker does not understand: let SB3 judge


def _annotations(fn: Any) -> dict[str, Any]:
    """Each parameter's annotation, resolved where possible (SB3 hides some names behind TYPE_CHECKING)."""
    module = sys.modules.get(fn.__module__)
    namespace = dict(vars(module)) if module is not None else {}
    out: dict[str, Any] = {}
    for name, param in inspect.signature(fn).parameters.items():
        ann = param.annotation
        if isinstance(ann, str):
            try:
                ann = eval(ann, namespace)  # noqa: S307 - an annotation string of the installed SB3, not input
            except Exception:
                ann = inspect.Parameter.empty  # unresolvable: the range check still applies
        out[name] = ann
    return out


def check_hyperparam_types(algo_cls: type, hyperparams: dict[str, Any], source: str) -> None:
    """Refuse hyperparameters whose value does not fit the SB3 constructor's annotation or range."""
    hints = _annotations(algo_cls.__init__)
    for name, value in hyperparams.items():
        hint = hints.get(name, inspect.Parameter.empty)
        if not _matches(value, hint):
            shown = str(hint).replace("typing.", "")
            raise ConfigError(
                f"{source}: key 'hyperparams.{name}' = {value!r} ({type(value).__name__}) does not fit "
                f"{algo_cls.__name__}'s {name}: {shown}"
            )
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{source}: key 'hyperparams.{name}' = {value!r} must be a finite number")
        rng = HYPERPARAM_RANGES.get(name)
        if rng is not None and isinstance(value, int | float) and not isinstance(value, bool):
            lo, hi, inclusive = rng
            ok = (value >= lo if inclusive else value > lo) and value <= hi
            if not ok:
                bound = f"{'>=' if inclusive else '>'} {lo:g}" + (f" and <= {hi:g}" if math.isfinite(hi) else "")
                raise ConfigError(f"{source}: key 'hyperparams.{name}' = {value!r} must be {bound}")


def check_env(env_id: str, kwargs: dict[str, Any], key: str, source: str) -> None:
    """The id is registered and ``gym.make(env_id, **kwargs)`` succeeds (the env is built once and closed)."""
    import gymnasium as gym

    import dexgym

    if env_id not in gym.registry:
        raise ConfigError(
            f"{source}: key 'env.id' = {env_id!r} is not registered; expected one of {sorted(dexgym.ENV_SPECS)}"
        )
    try:
        env = gym.make(env_id, **kwargs)
    except Exception as err:  # the env's own message names the argument
        msg = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ConfigError(f"{source}: key {key!r} = {kwargs!r} is refused by {env_id}: {msg}") from None
    env.close()


def _dataset_meta(folder: str, key: str, source: str) -> dict[str, Any]:
    from dexgym.data.features import DatasetLayout
    from dexgym.data.recorder import read_metadata

    if not Path(folder).exists():
        raise ConfigError(f"{source}: key {key!r} = {folder!r}: no such dataset folder")
    try:
        meta = read_metadata(folder)
        DatasetLayout.from_metadata(meta)
    except ValueError as err:
        raise ConfigError(f"{source}: key {key!r} = {folder!r}: {err}") from None
    return meta


def check_device(device: str, key: str, source: str) -> None:
    import torch

    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError) as err:
        raise ConfigError(f"{source}: key {key!r} = {device!r} is not a torch device ({err})") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"{source}: key {key!r} = {device!r}, but torch sees no CUDA device here; use 'cpu'")


def validation_split(n_episodes: int, val_fraction: float) -> int:
    """Episodes BC holds out for validation (``agents.bc.train_bc``'s rule)."""
    return int(round(val_fraction * n_episodes)) if n_episodes > 1 else 0


def check_before_training(cfg: Sb3Config | BcConfig | ForceNetConfig, source: str) -> None:
    """Everything :mod:`agents.checks` lists, for a config that :func:`~agents.config.load_config` accepted."""
    if isinstance(cfg, Sb3Config):
        from agents.algorithms import ALGORITHMS

        check_hyperparam_types(ALGORITHMS[cfg.algo], cfg.hyperparams, source)
        check_device(cfg.training.device, "training.device", source)
        check_env(cfg.env.id, cfg.env.kwargs, "env.kwargs", source)
        if cfg.env.eval_kwargs:
            check_env(cfg.env.id, cfg.env.evaluation_kwargs(), "env.eval_kwargs", source)
        if cfg.warm_start.dataset:
            meta = _dataset_meta(cfg.warm_start.dataset, "warm_start.dataset", source)
            if meta["env_id"] != cfg.env.id:
                raise ConfigError(
                    f"{source}: key 'warm_start.dataset' = {cfg.warm_start.dataset!r} holds {meta['env_id']} "
                    f"episodes, not {cfg.env.id}"
                )
    elif isinstance(cfg, BcConfig):
        check_device(cfg.training.device, "training.device", source)
        folders = [cfg.dataset] if isinstance(cfg.dataset, str) else list(cfg.dataset)
        metas = [_dataset_meta(f, "dataset", source) for f in folders]
        for folder, meta in zip(folders[1:], metas[1:], strict=True):
            for key in ("env_id", "observation_layout"):
                if meta.get(key) != metas[0].get(key):
                    raise ConfigError(
                        f"{source}: key 'dataset': {folder} has another {key} than {folders[0]}; datasets trained "
                        "on together must share the env and its observation layout"
                    )
        check_env(metas[0]["env_id"], {**metas[0]["env_kwargs"], **cfg.env}, "env", source)
        control = {**metas[0]["env_kwargs"], **cfg.env}.get("control", "position")
        if cfg.model.action_reference == "joint_pos" and control != "position":
            raise ConfigError(
                f"{source}: key 'model.action_reference' = 'joint_pos' needs position control; the dataset's env "
                f"runs control={control!r} (use action_reference: absolute)"
            )
        n_eps = sum(1 for m in metas for e in m["episodes"] if e["success"] or not cfg.training.only_success)
        which = "successful episodes" if cfg.training.only_success else "episodes"
        if n_eps < 1:
            raise ConfigError(f"{source}: key 'dataset' = {cfg.dataset!r} has no {which} to train on")
        frac = cfg.training.val_fraction
        n_val = validation_split(n_eps, frac)
        if frac > 0 and n_val < 1:
            least = 1.0 / n_eps if n_eps > 1 else None
            fix = f"val_fraction >= {least:.3g} (one episode) or " if least is not None and least < 1 else ""
            raise ConfigError(
                f"{source}: key 'training.val_fraction' = {frac} holds out 0 of the {n_eps} {which}: no validation "
                f"score (val mse would be nan); set {fix}val_fraction: 0 to train without one"
            )
        if n_val >= n_eps:
            raise ConfigError(
                f"{source}: key 'training.val_fraction' = {frac} holds out all {n_eps} {which}; none left to train on"
            )
    elif isinstance(cfg, ForceNetConfig):
        pass  # everything it needs is checked from the file
