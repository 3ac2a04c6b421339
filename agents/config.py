"""Typed, validated YAML configs for ``train.py``.

Every config is a tree of dataclasses. Loading checks every key, every value's type, that every
number is finite and in its range *before any work starts*; a problem raises :class:`ConfigError`
(one line) naming the key, what was expected and the file. ``--set a.b=value`` overrides are applied
first and checked the same way. What needs more than the file (the env accepts its kwargs, datasets
exist, SB3 hyperparameter types) is :func:`agents.checks.check_before_training`. Each field's comment
is its documentation (CleanRL/LeRobot style).
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml


class ConfigError(ValueError):
    """A config that is not valid: the message names the key, the expectation and the file."""


# ----------------------------------------------------------------------------- schema
@dataclass
class EnvConfig:
    id: str  # Gymnasium id, e.g. dexgym/Grasp-v0
    kwargs: dict[str, Any] = field(default_factory=dict)  # gym.make kwargs (hand, object, obs_mode, ...)
    n_envs: int = 1  # parallel environments for SB3
    vectorization: str = "auto"  # auto | native | dummy | subproc: how SB3 steps several envs
    eval_kwargs: dict[str, Any] = field(default_factory=dict)  # kwargs overrides for evaluation (e.g. start_cache: 0)

    def evaluation_kwargs(self) -> dict[str, Any]:
        """The kwargs of the evaluation env: ``kwargs`` updated by ``eval_kwargs`` (rl-zoo's eval_env_kwargs)."""
        return {**self.kwargs, **self.eval_kwargs}


@dataclass
class Sb3TrainingConfig:
    total_timesteps: int = 100_000  # environment steps to train for
    seed: int = 0  # seed of the algorithm and of the training envs
    output_dir: str = "runs/sb3"  # model, checkpoints, TensorBoard logs, config and metrics go here
    eval_every_steps: int = 20_000  # run the common evaluator every this many steps (0: never)
    eval_episodes: int = 10  # episodes per evaluation
    eval_seed: int = 1000  # first evaluation seed (away from the training seeds)
    checkpoint_every_steps: int = 0  # save a checkpoint every this many steps (0: never)
    progress_bar: bool = True  # show SB3's progress bar
    device: str = "cpu"  # torch device
    target_success_rate: float = -1.0  # stop once an evaluation reaches this success rate (<0: never)


@dataclass
class WarmStartConfig:
    dataset: str = ""  # a dexgym LeRobot dataset of demonstrations ("" for none)
    mode: str = "bc_actor"  # bc_actor: pretrain the actor by behaviour cloning; replay_buffer: seed SAC/TD3's buffer
    bc_epochs: int = 20  # epochs of actor pretraining (bc_actor)
    bc_lr: float = 1.0e-3  # learning rate of actor pretraining (bc_actor)


@dataclass
class Sb3Config:
    kind: str  # "sb3"
    algo: str  # ppo | sac | td3
    env: EnvConfig
    training: Sb3TrainingConfig = field(default_factory=Sb3TrainingConfig)
    hyperparams: dict[str, Any] = field(default_factory=dict)  # passed to the SB3 algorithm's constructor
    warm_start: WarmStartConfig = field(default_factory=WarmStartConfig)
    description: str = ""  # free text for humans


ACTION_HEADS = ("tanh", "mean_std")
ACTION_REFERENCES = ("absolute", "joint_pos")


@dataclass
class BcModelConfig:
    hidden: list[int] = field(default_factory=lambda: [256, 256])  # hidden layer widths of the MLP
    activation: str = "relu"  # relu | tanh | elu
    use_tactile: bool = True  # feed observation.tactile (flattened) as well as observation.state
    dropout: float = 0.0  # dropout probability between hidden layers
    use_prev_action: bool = False  # also feed the policy's previous action (zeros at an episode's start)
    # the action head: "tanh" (the normalised action in [-1, 1] directly) or "mean_std" (a linear head on the
    # labels standardised by their training mean/std, clipped to [-1, 1]; for experts whose actions span a sliver
    # of the range, e.g. in-hand set-points or velocity commands, where tanh's errors are the size of the signal)
    action_head: str = "tanh"
    # what the head predicts: "absolute" (the action) or "joint_pos" (the action minus the one whose servo targets
    # are the observed joint angles, env.posture_action_map(): the set-point's lead over the posture, which is
    # what moves and squeezes; position control only)
    action_reference: str = "absolute"


@dataclass
class BcTrainingConfig:
    epochs: int = 50  # passes over the training frames
    batch_size: int = 256  # frames per gradient step
    lr: float = 1.0e-3  # Adam learning rate
    weight_decay: float = 0.0  # AdamW weight decay
    val_fraction: float = 0.1  # share of episodes held out for validation
    seed: int = 0  # torch and split seed
    output_dir: str = "runs/bc"  # checkpoint, config and metrics go here
    device: str = "cpu"  # torch device
    only_success: bool = True  # train on successful episodes only


@dataclass
class BcEvalConfig:
    episodes: int = 20  # episodes of the common evaluator after training (0: skip)
    seed: int = 1000  # first evaluation seed


@dataclass
class BcConfig:
    kind: str  # "bc"
    dataset: str | list[str]  # a dexgym LeRobot dataset folder, or several of one env (concatenated)
    model: BcModelConfig = field(default_factory=BcModelConfig)
    training: BcTrainingConfig = field(default_factory=BcTrainingConfig)
    eval: BcEvalConfig = field(default_factory=BcEvalConfig)
    env: dict[str, Any] = field(default_factory=dict)  # env kwargs overriding the dataset's (rarely needed)
    description: str = ""  # free text for humans


@dataclass
class ForceNetConfig:
    kind: str  # "force_net"
    episodes: int = 40  # HoldForce episodes of the four-finger hand carrying the cylinder (patterns source)
    hidden: int = 50  # hidden units (seed 000: 50)
    max_iter: int = 2000  # L-BFGS iterations at most (early stopping on the validation split)
    seed: int = 0  # pattern and split seed
    output_dir: str = "runs/force_net"  # checkpoint, config and metrics go here
    description: str = ""  # free text for humans


KINDS: dict[str, type] = {"sb3": Sb3Config, "bc": BcConfig, "force_net": ForceNetConfig}


# ----------------------------------------------------------------------------- validation
def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp).replace("typing.", ""))


def _convert(value: Any, tp: Any, key: str, source: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{source}: key {key!r} must be a mapping, got {type(value).__name__} {value!r}")
        return _build(tp, value, key, source)
    if origin in (typing.Union, types.UnionType):
        errors = []
        for option in args:
            if option is type(None) and value is None:
                return None
            try:
                return _convert(value, option, key, source)
            except ConfigError as err:
                errors.append(str(err))
        raise ConfigError(f"{source}: key {key!r} = {value!r} matches none of {[_type_name(a) for a in args]}")
    if origin is list:
        if not isinstance(value, list):
            raise ConfigError(f"{source}: key {key!r} must be a list, got {type(value).__name__} {value!r}")
        return [_convert(v, args[0], f"{key}[{i}]", source) for i, v in enumerate(value)] if args else value
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{source}: key {key!r} must be a mapping, got {type(value).__name__} {value!r}")
        return dict(value)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{source}: key {key!r} must be a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{source}: key {key!r} = {value!r} must be a finite number")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{source}: key {key!r} must be an integer, got {type(value).__name__} {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{source}: key {key!r} must be true or false, got {type(value).__name__} {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{source}: key {key!r} must be a string, got {type(value).__name__} {value!r}")
        return value
    raise ConfigError(f"{source}: key {key!r} has an unsupported type {tp}")  # pragma: no cover


def _build(cls: type, raw: dict[str, Any], prefix: str, source: str) -> Any:
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(raw) - set(fields)
    if unknown:
        where = f" under {prefix!r}" if prefix else ""
        raise ConfigError(f"{source}: unknown key(s) {sorted(unknown)}{where}; expected some of {sorted(fields)}")
    kwargs = {}
    for name, f in fields.items():
        key = f"{prefix}.{name}" if prefix else name
        if name in raw:
            kwargs[name] = _convert(raw[name], hints[name], key, source)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{source}: required key {key!r} is missing")
    return cls(**kwargs)


def _yaml_problem(err: yaml.YAMLError) -> str:
    """A one-line description of a YAML error."""
    problem = getattr(err, "problem", None) or str(err).strip().splitlines()[0]
    mark = getattr(err, "problem_mark", None)
    return f"{problem} (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else str(problem)


def parse_override(item: str) -> tuple[list[str], Any]:
    """``a.b.c=value`` -> (["a", "b", "c"], value); values parsed as YAML (numbers, lists, bools)."""
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected key=value")
    key, value = item.split("=", 1)
    if not key or any(not part for part in key.split(".")):
        raise ConfigError(f"--set {item!r}: {key!r} is not a key (expected e.g. training.seed=1)")
    try:
        parsed = yaml.safe_load(value)
    except yaml.YAMLError as err:
        raise ConfigError(f"--set {item!r}: the value {value!r} is not valid YAML: {_yaml_problem(err)}") from None
    return key.split("."), parsed


def apply_overrides(raw: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    out = json.loads(json.dumps(raw))  # deep copy of plain data
    for item in overrides:
        path, value = parse_override(item)
        node = out
        for part in path[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"--set {item!r}: {part!r} is not a mapping")
        node[path[-1]] = value
    return out


def load_config(path: str | Path, overrides: list[str] | None = None) -> Sb3Config | BcConfig | ForceNetConfig:
    """Read, override and validate a config file; raise :class:`ConfigError` on any problem."""
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise ConfigError(f"config file {source} does not exist")
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise ConfigError(f"{source}: not valid YAML: {_yaml_problem(err)}") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: the top level must be a mapping")
    raw = apply_overrides(raw, overrides or [])
    kind = raw.get("kind")
    if kind not in KINDS:
        raise ConfigError(f"{source}: key 'kind' = {kind!r} must be one of {sorted(KINDS)}")
    cfg = _build(KINDS[kind], raw, "", source)
    validate_semantics(cfg, source)
    return cfg


def validate_semantics(cfg: Any, source: str) -> None:
    """Checks beyond types: choices, ranges, SB3 hyperparameter names."""
    if isinstance(cfg, Sb3Config):
        from agents.algorithms import ALGORITHMS, hyperparameter_names, unknown_hyperparameters

        if cfg.algo not in ALGORITHMS:
            raise ConfigError(f"{source}: key 'algo' = {cfg.algo!r} must be one of {sorted(ALGORITHMS)}")
        unknown = unknown_hyperparameters(cfg.algo, cfg.hyperparams)
        if unknown:
            raise ConfigError(
                f"{source}: unknown key(s) {sorted(unknown)} under 'hyperparams' for {ALGORITHMS[cfg.algo].__name__}; "
                f"expected some of {sorted(hyperparameter_names(cfg.algo))}"
            )
        if cfg.env.n_envs < 1:
            raise ConfigError(f"{source}: key 'env.n_envs' = {cfg.env.n_envs} must be at least 1")
        if cfg.env.vectorization not in ("auto", "native", "dummy", "subproc"):
            raise ConfigError(
                f"{source}: key 'env.vectorization' = {cfg.env.vectorization!r} "
                "must be one of ['auto', 'dummy', 'native', 'subproc']"
            )
        if cfg.warm_start.mode not in ("bc_actor", "replay_buffer"):
            raise ConfigError(
                f"{source}: key 'warm_start.mode' = {cfg.warm_start.mode!r} must be 'bc_actor' or 'replay_buffer'"
            )
        if cfg.warm_start.dataset and cfg.warm_start.mode == "replay_buffer" and cfg.algo == "ppo":
            raise ConfigError(f"{source}: warm_start.mode 'replay_buffer' needs an off-policy algo (sac, td3), not ppo")
        t = cfg.training
        _at_least(source, "training.total_timesteps", t.total_timesteps, 1)
        for key in ("eval_every_steps", "eval_episodes", "checkpoint_every_steps"):
            _at_least(source, f"training.{key}", getattr(t, key), 0)
        if t.target_success_rate > 1.0:
            raise ConfigError(
                f"{source}: key 'training.target_success_rate' = {t.target_success_rate} must be <= 1 (< 0: never stop)"
            )
        _at_least(source, "warm_start.bc_epochs", cfg.warm_start.bc_epochs, 1)
        _positive(source, "warm_start.bc_lr", cfg.warm_start.bc_lr)
    elif isinstance(cfg, ForceNetConfig):
        for key, least in (("episodes", 3), ("hidden", 1), ("max_iter", 1)):
            if getattr(cfg, key) < least:
                raise ConfigError(f"{source}: key {key!r} = {getattr(cfg, key)} must be at least {least}")
    elif isinstance(cfg, BcConfig):
        if cfg.model.activation not in ("relu", "tanh", "elu"):
            raise ConfigError(
                f"{source}: key 'model.activation' = {cfg.model.activation!r} must be one of ['elu', 'relu', 'tanh']"
            )
        if cfg.model.action_head not in ACTION_HEADS:
            raise ConfigError(
                f"{source}: key 'model.action_head' = {cfg.model.action_head!r} must be one of {list(ACTION_HEADS)}"
            )
        if cfg.model.action_reference not in ACTION_REFERENCES:
            raise ConfigError(
                f"{source}: key 'model.action_reference' = {cfg.model.action_reference!r} must be one of "
                f"{list(ACTION_REFERENCES)}"
            )
        if not 0.0 <= cfg.training.val_fraction < 1.0:
            raise ConfigError(f"{source}: key 'training.val_fraction' must be in [0, 1)")
        if cfg.training.epochs < 1 or cfg.training.batch_size < 1:
            raise ConfigError(f"{source}: keys 'training.epochs' and 'training.batch_size' must be positive")
        _positive(source, "training.lr", cfg.training.lr)
        _at_least(source, "training.weight_decay", cfg.training.weight_decay, 0.0)
        if not 0.0 <= cfg.model.dropout < 1.0:
            raise ConfigError(f"{source}: key 'model.dropout' = {cfg.model.dropout} must be in [0, 1)")
        for i, width in enumerate(cfg.model.hidden):
            _at_least(source, f"model.hidden[{i}]", width, 1)
        _at_least(source, "eval.episodes", cfg.eval.episodes, 0)
        folders = [cfg.dataset] if isinstance(cfg.dataset, str) else cfg.dataset
        if not folders:
            raise ConfigError(f"{source}: key 'dataset' is an empty list; expected one or more dataset folders")
        for folder in folders:
            if not Path(folder).exists():
                raise ConfigError(f"{source}: key 'dataset' = {folder!r}: no such dataset folder")


def _at_least(source: str, key: str, value: float, least: float) -> None:
    if value < least:
        raise ConfigError(f"{source}: key {key!r} = {value} must be at least {least}")


def _positive(source: str, key: str, value: float) -> None:
    if not value > 0:
        raise ConfigError(f"{source}: key {key!r} = {value} must be positive")


def config_to_dict(cfg: Any) -> dict[str, Any]:
    return dataclasses.asdict(cfg)
