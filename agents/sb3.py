"""Stable-Baselines3 agents from configs: PPO, SAC, TD3 on dexgym environments.

What a run leaves in its ``output_dir`` (rl-baselines3-zoo style): ``model.zip`` (final),
``best_model.zip`` (best evaluation), ``checkpoints/``, ``tb/`` (TensorBoard logs),
``config.yaml`` (the resolved config), ``command.txt`` and ``metrics.json`` (every
evaluation of the common evaluator, wall-clock times, the final result).

Warm starts from demonstrations (``warm_start.dataset``):

* ``bc_actor`` -- before RL, the actor is trained by behaviour cloning on the dataset
  (mean squared error between the deterministic action and the expert's);
* ``replay_buffer`` (SAC, TD3) -- the dataset's transitions are put in the replay buffer.

HER needs a goal-conditioned (``GoalEnv``) variant of a task; no dexgym task has one yet, so
it is not offered (a config naming it is refused).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

import dexgym  # noqa: F401 - registers the environments
from agents.algorithms import ALGORITHMS
from agents.config import ConfigError, Sb3Config, config_to_dict, load_config
from dexgym.evaluation import evaluate
from dexgym.vector.sb3 import make_sb3_vec_env  # noqa: F401 - re-exported: the native vector env for SB3


def make_env(env_id: str, kwargs: dict[str, Any], seed: int):
    def thunk() -> gym.Env:
        from stable_baselines3.common.monitor import Monitor

        env = Monitor(gym.make(env_id, **kwargs), info_keywords=("is_success",))
        env.reset(seed=seed)
        return env

    return thunk


def make_vec_env(cfg: Sb3Config, seed: int) -> VecEnv:
    """The training envs: native batched vector env where available, else SB3's Dummy/Subproc."""
    e = cfg.env
    mode = e.vectorization
    if mode == "native" or (mode == "auto" and e.n_envs > 1):
        return make_sb3_vec_env(e.id, e.n_envs, seed=seed, **e.kwargs)  # Subproc for ids without a native one
    thunks = [make_env(e.id, e.kwargs, seed + i) for i in range(e.n_envs)]
    return SubprocVecEnv(thunks) if mode == "subproc" else DummyVecEnv(thunks)


class CommonEvalCallback(BaseCallback):
    """Evaluate with :func:`dexgym.evaluation.evaluate` every ``every`` steps; log, keep the best."""

    def __init__(self, cfg: Sb3Config, out: Path, t_start: float) -> None:
        super().__init__()
        self.cfg, self.out, self.t_start = cfg, out, t_start
        self.every = cfg.training.eval_every_steps
        self.history: list[dict[str, Any]] = []
        self.best = -1.0
        self._next = self.every

    def _evaluate(self) -> dict[str, Any]:
        t = self.cfg.training
        kwargs = self.cfg.env.evaluation_kwargs()
        res = evaluate(self.model, self.cfg.env.id, t.eval_episodes, seed=t.eval_seed, **kwargs)
        row = {
            "timesteps": int(self.num_timesteps),
            "wall_time_s": time.time() - self.t_start,
            "success_rate": res.success_rate,
            "success_ci95": list(res.success_ci95),
            "mean_return": res.mean_return,
            "mean_abs_grip_error_n": res.mean_abs_grip_error_n,
        }
        self.history.append(row)
        self.logger.record("eval/success_rate", res.success_rate)
        self.logger.record("eval/mean_return", res.mean_return)
        if res.success_rate > self.best:
            self.best = res.success_rate
            self.model.save(self.out / "best_model.zip")
        return row

    def _on_step(self) -> bool:
        if self.every <= 0 or self.num_timesteps < self._next:
            return True
        self._next += self.every
        row = self._evaluate()
        target = self.cfg.training.target_success_rate
        return not (target >= 0 and row["success_rate"] >= target)


def demonstration_arrays(dataset: str, env: gym.Env) -> dict[str, np.ndarray]:
    """Flat observations, actions, rewards and next observations of a dataset, in ``env``'s layout."""
    from agents.bc import load_frames

    data = load_frames(dataset, only_success=False)
    space = env.unwrapped.dict_observation_space
    obs = data["obs"]
    missing = set(space.keys()) - set(obs)
    if missing:
        raise ValueError(f"dataset {dataset} lacks observation keys {sorted(missing)} that the env observes")
    n = len(data["action"])
    flat = np.concatenate([obs[k].reshape(n, -1) for k in space.keys()], axis=1).astype(np.float32)
    ep = data["episode_index"].ravel()
    same_next = np.append(ep[1:] == ep[:-1], False)
    return {
        "obs": flat,
        "action": data["action"],  # executed: the transitions' action
        "label": data["label"],  # the expert's own action: the actor's BC target
        "reward": data["next.reward"].astype(np.float32).ravel(),
        "terminated": data["next.terminated"].astype(bool).ravel(),
        "episode": ep,
        "has_next": same_next,
    }


def pretrain_actor(model: Any, demos: dict[str, np.ndarray], epochs: int, lr: float, log=print) -> float:
    """Behaviour-clone the actor of an SB3 model on demonstrations; returns the final MSE."""
    import torch

    policy = model.policy
    obs = torch.as_tensor(demos["obs"], device=model.device)
    act = torch.as_tensor(demos["label"], device=model.device)
    if isinstance(model, PPO):
        params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
        params += list(policy.features_extractor.parameters())

        def forward(o):
            return policy.get_distribution(o).distribution.mean
    else:
        params = list(model.actor.parameters())

        def forward(o):
            return model.actor(o, deterministic=True) if isinstance(model, SAC) else model.actor(o)

    opt = torch.optim.Adam(params, lr=lr)
    n = len(obs)
    loss = torch.tensor(float("nan"))
    for epoch in range(epochs):
        perm = torch.randperm(n)
        for i in range(0, n, 256):
            b = perm[i : i + 256]
            loss = torch.nn.functional.mse_loss(forward(obs[b]), act[b])
            opt.zero_grad()
            loss.backward()
            opt.step()
        if (epoch + 1) % max(1, epochs // 5) == 0:
            log(f"bc warm start epoch {epoch + 1}/{epochs}  mse {float(loss):.5f}")
    if isinstance(model, TD3):  # keep the target actor consistent with the cloned actor
        model.actor_target.load_state_dict(model.actor.state_dict())
    return float(loss)


def fill_replay_buffer(model: Any, demos: dict[str, np.ndarray]) -> int:
    """Put the dataset's transitions into an off-policy model's replay buffer; returns how many.

    The last frame of each episode has no recorded next observation and is left out.
    """
    idx = np.nonzero(demos["has_next"])[0]
    for i in idx:
        model.replay_buffer.add(
            demos["obs"][i][None],
            demos["obs"][i + 1][None],
            demos["action"][i][None],
            demos["reward"][i : i + 1],
            demos["terminated"][i : i + 1],
            [{}],
        )
    return int(idx.size)


def train_sb3(cfg: Sb3Config, config_path: str = "", log=print) -> dict[str, Any]:
    """Train an SB3 agent from a validated config; returns the metrics."""
    t = cfg.training
    out = Path(t.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(config_to_dict(cfg), sort_keys=False))
    (out / "command.txt").write_text(" ".join([sys.executable, *sys.argv]) + "\n")
    t_start = time.time()
    env = make_vec_env(cfg, t.seed)
    cls = ALGORITHMS[cfg.algo]
    hp = dict(cfg.hyperparams)
    policy = hp.pop("policy", "MultiInputPolicy" if isinstance(env.observation_space, gym.spaces.Dict) else "MlpPolicy")
    model = cls(policy, env, seed=t.seed, device=t.device, tensorboard_log=str(out / "tb"), verbose=0, **hp)
    warm: dict[str, Any] = {}
    if cfg.warm_start.dataset:
        probe = gym.make(cfg.env.id, **cfg.env.kwargs)
        demos = demonstration_arrays(cfg.warm_start.dataset, probe)
        probe.close()
        if cfg.warm_start.mode == "bc_actor":
            warm["bc_mse"] = pretrain_actor(model, demos, cfg.warm_start.bc_epochs, cfg.warm_start.bc_lr, log)
        else:
            warm["replay_transitions"] = fill_replay_buffer(model, demos)
        warm["demo_frames"] = len(demos["obs"])
    callbacks: list[BaseCallback] = []
    evaluator = CommonEvalCallback(cfg, out, t_start)
    callbacks.append(evaluator)
    if t.checkpoint_every_steps > 0:
        per_env = max(1, t.checkpoint_every_steps // cfg.env.n_envs)
        callbacks.append(CheckpointCallback(per_env, str(out / "checkpoints"), name_prefix=cfg.algo))
    model.learn(t.total_timesteps, callback=CallbackList(callbacks), progress_bar=t.progress_bar)
    train_time = time.time() - t_start
    model.save(out / "model.zip")
    final = evaluator._evaluate() if t.eval_episodes > 0 else {}
    env.close()
    reached = next(
        (r for r in evaluator.history if t.target_success_rate >= 0 and r["success_rate"] >= t.target_success_rate),
        None,
    )
    metrics = {
        "algo": cfg.algo,
        "env_id": cfg.env.id,
        "config": config_path,
        "timesteps": int(model.num_timesteps),
        "train_wall_time_s": train_time,
        "warm_start": warm,
        "evaluations": evaluator.history,
        "final": final,
        "time_to_target_s": reached["wall_time_s"] if reached else None,
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float))
    return metrics


def sb3_algorithms() -> dict[str, type]:
    """Every SB3 algorithm by its rl_zoo3 name (``ppo``, ``sac``, ..., and sb3_contrib's when installed)."""
    import stable_baselines3 as sb3

    algos = {name.lower(): getattr(sb3, name) for name in ("A2C", "DDPG", "DQN", "PPO", "SAC", "TD3")}
    try:
        import sb3_contrib as contrib
    except ImportError:
        return algos
    for name, attr in (("ars", "ARS"), ("crossq", "CrossQ"), ("qrdqn", "QRDQN"), ("tqc", "TQC"), ("trpo", "TRPO")):
        if hasattr(contrib, attr):
            algos[name] = getattr(contrib, attr)
    if hasattr(contrib, "RecurrentPPO"):
        algos["ppo_lstm"] = contrib.RecurrentPPO
    return algos


def load_sb3_policy(path: str | Path, algo: str | None = None) -> tuple[Any, dict[str, Any]]:
    """An SB3 model and the env kwargs to evaluate it with.

    A model trained by ``train.py`` has its run's ``config.yaml`` beside it (the algorithm, the env's
    kwargs and eval_kwargs). Any other SB3 ``.zip`` (rl_zoo3's, your own) needs ``algo``; its env kwargs
    are then the defaults (give others to the evaluator, e.g. ``--set flat_obs=true``).
    """
    path = Path(path)
    algos = sb3_algorithms()
    if algo is not None and algo not in algos:
        raise ValueError(f"--algo {algo!r} is not an SB3 algorithm; expected one of {sorted(algos)}")
    cfg_path = path.parent / "config.yaml"
    if cfg_path.exists():
        try:
            cfg = load_config(cfg_path)
        except ConfigError:
            cfg = None  # another tool's config.yaml: not a train.py run
        if isinstance(cfg, Sb3Config):
            if algo is not None and algo != cfg.algo:
                raise ValueError(f"--algo {algo!r}, but {cfg_path} says the model is {cfg.algo}")
            return ALGORITHMS[cfg.algo].load(path, device="cpu"), cfg.env.evaluation_kwargs()
    if algo is None:
        raise ValueError(
            f"{path}: no train.py config.yaml beside the model, so the algorithm is unknown; "
            f"pass --algo (one of {sorted(algos)})"
        )
    try:
        return algos[algo].load(path, device="cpu"), {}
    except (ValueError, KeyError, RuntimeError) as err:
        raise ValueError(f"{path} does not load as an SB3 {algo} model ({err})") from None
