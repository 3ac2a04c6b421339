"""Behaviour cloning from a dexgym LeRobot dataset: an MLP policy with observation normalisation.

Inputs: ``observation.state`` and ``observation.environment_state`` (one vector) normalised per
dimension with the training frames' mean/std, and optionally the taxels of every
``observation.tactile.<finger>`` (the (fingers, rows, cols) grid, flattened) divided by one scale
(a single robust scale -- the 99th percentile of the training readings -- keeps the taxels
comparable and silent taxels at zero). Output: the normalised action in [-1, 1], from a tanh head
(``model.action_head: tanh``) or from a linear head on the labels standardised by their training
mean/std and clipped (``mean_std``, LeRobot's MEAN_STD action normalisation: an expert whose actions
move in a sliver of the range -- in-hand set-points, velocity commands -- is learnt to a fraction of
its own spread, not of the range), trained with mean squared error against the dataset's ``action``
-- the expert's own action (with
DART-collected data, ``--action-noise``, the states follow the noisy executed actions, ``sim.action``,
while the label stays the expert's). With ``model.action_reference: joint_pos`` the label is the action's lead
over the posture action (the action whose servo targets are the observed joint angles,
``env.posture_action_map()``, stored in the checkpoint), and the policy adds its prediction to it.

The checkpoint (``policy.pt``) holds the weights, the model config, the normalisation and the
env id/kwargs together -- tensors and plain data only, so :func:`load_bc_policy` rebuilds a ready
policy from the file alone with ``torch.load(weights_only=True)`` (an untrusted file cannot run code).
"""

from __future__ import annotations

import json
import pickle
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from agents.config import BcConfig, BcModelConfig
from dexgym.data.features import OBS_ENV_STATE, OBS_STATE, TACTILE_KEY, DatasetLayout
from dexgym.data.recorder import VIDEO_BACKEND, read_metadata

CHECKPOINT_FORMATS = ("dexgym-bc-v1", "dexgym-bc-v2", "dexgym-bc-v3")

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}


class MlpPolicyNet(nn.Module):
    """state (+ tactile) -> normalised action, with the normalisation inside the module."""

    def __init__(
        self,
        n_state: int,
        n_tactile: int,
        n_action: int,
        cfg: BcModelConfig,
        state_mean: np.ndarray,
        state_std: np.ndarray,
        tactile_scale: float,
        action_mean: np.ndarray | None = None,
        action_std: np.ndarray | None = None,
    ) -> None:
        super().__init__()
        self.action_head, self.action_reference = cfg.action_head, cfg.action_reference
        # "mean_std": the net's last layer is linear on the standardised action, z = (a - mean) / std
        mean = np.zeros(n_action) if action_mean is None else action_mean
        std = np.ones(n_action) if action_std is None else np.maximum(action_std, 1e-6)
        self.register_buffer("action_mean", torch.as_tensor(mean, dtype=torch.float32))
        self.register_buffer("action_std", torch.as_tensor(std, dtype=torch.float32))
        # With use_prev_action the last n_action entries of ``state`` are the previous action
        # (already in [-1, 1]; its normalisation is the identity).
        if cfg.use_prev_action:
            state_mean = np.concatenate([state_mean, np.zeros(n_action)])
            state_std = np.concatenate([state_std, np.ones(n_action)])
            n_state += n_action
        self.n_state, self.n_tactile = n_state, n_tactile
        self.register_buffer("state_mean", torch.as_tensor(state_mean, dtype=torch.float32))
        self.register_buffer("state_std", torch.as_tensor(np.maximum(state_std, 1e-6), dtype=torch.float32))
        self.register_buffer("tactile_scale", torch.tensor(max(float(tactile_scale), 1e-6)))
        layers: list[nn.Module] = []
        width = n_state + n_tactile
        for h in cfg.hidden:
            layers += [nn.Linear(width, h), ACTIVATIONS[cfg.activation]()]
            if cfg.dropout > 0:
                layers.append(nn.Dropout(cfg.dropout))
            width = h
        layers.append(nn.Linear(width, n_action))
        if self.action_head == "tanh":
            layers.append(nn.Tanh())
        self.net = nn.Sequential(*layers)

    def head(self, state: torch.Tensor, tactile: torch.Tensor | None = None) -> torch.Tensor:
        """The net's output: the normalised action (``tanh``) or the standardised one (``mean_std``)."""
        x = (state - self.state_mean) / self.state_std
        if self.n_tactile:
            x = torch.cat([x, tactile.reshape(tactile.shape[0], -1) / self.tactile_scale], dim=-1)
        return self.net(x)

    def standardise(self, action: torch.Tensor) -> torch.Tensor:
        """The training target of :meth:`head` for normalised actions ``action``."""
        if self.action_head == "tanh":
            return action
        return (action - self.action_mean) / self.action_std

    def forward(self, state: torch.Tensor, tactile: torch.Tensor | None = None) -> torch.Tensor:
        """The label's prediction: the normalised action in [-1, 1] (or its lead over the posture action)."""
        z = self.head(state, tactile)
        if self.action_head == "tanh":
            return z
        # a posture-relative label is the difference of two actions in [-1, 1]
        bound = 1.0 if self.action_reference == "absolute" else 2.0
        return torch.clamp(self.action_mean + self.action_std * z, -bound, bound)


def load_frames(root: str | Path | list[str | Path], only_success: bool) -> dict[str, Any]:
    """All frames of a dexgym dataset as numpy arrays (optionally successful episodes only).

    Returns ``policy_input`` (N, n): ``observation.state`` then ``observation.environment_state``;
    ``obs``: every observation key of the env, (N, *shape); ``observation.tactile`` (N, fingers, rows,
    cols) if the dataset has taxels; ``label`` (the dataset's ``action``: the expert's), ``action``
    (executed, ``sim.action``), ``episode_index``, ``next.reward``, ``next.terminated``; ``stats``
    (mean/std of ``policy_input`` over the kept frames), ``meta`` and ``episodes`` (kept indices).

    ``root`` may list several datasets of the same env and observation layout (e.g. clean and
    DART-collected demonstrations): their frames are concatenated, episode indices offset so they stay
    distinct, and the statistics pooled over all of them.
    """
    if isinstance(root, list | tuple):
        if not root:
            raise ValueError("dataset list is empty; expected at least one dataset folder")
        return _merge([load_frames(r, only_success) for r in root], [str(r) for r in root])
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    meta = read_metadata(root)
    layout = DatasetLayout.from_metadata(meta)
    ds = LeRobotDataset(meta.get("repo_id", "dexgym/local"), root=root, video_backend=VIDEO_BACKEND)
    hf = ds.hf_dataset.with_format("numpy")
    names = [OBS_STATE, OBS_ENV_STATE, *layout.tactile_features, "action", "sim.action"]
    names += ["episode_index", "next.reward", "next.terminated"]
    raw = {c: np.asarray(hf[c]) for c in names}
    keep_eps = np.array([e["index"] for e in meta["episodes"] if (e["success"] or not only_success)], dtype=np.int64)
    mask = np.isin(raw["episode_index"].ravel(), keep_eps)
    raw = {k: v[mask] for k, v in raw.items()}
    obs = layout.observation_dict(raw)
    out: dict[str, Any] = {
        "policy_input": np.concatenate([raw[OBS_STATE], raw[OBS_ENV_STATE]], axis=1).astype(np.float32),
        "label": raw["action"].astype(np.float32),
        "action": raw["sim.action"].astype(np.float32),
        "episode_index": raw["episode_index"],
        "next.reward": raw["next.reward"],
        "next.terminated": raw["next.terminated"],
    }
    if TACTILE_KEY in obs:
        out["observation.tactile"] = obs[TACTILE_KEY].astype(np.float32)
    out["obs"] = obs
    out["stats"] = _input_stats(out["policy_input"])
    out["meta"] = meta
    out["input_keys"] = [*layout.state_keys, *layout.env_state_keys]
    out["episodes"] = keep_eps
    return out


def _input_stats(x: np.ndarray) -> dict[str, np.ndarray]:
    x = x.astype(np.float64)
    if not len(x):
        return {"mean": np.zeros(x.shape[1]), "std": np.ones(x.shape[1])}
    return {"mean": x.mean(axis=0), "std": x.std(axis=0)}


def _merge(parts: list[dict[str, Any]], roots: list[str]) -> dict[str, Any]:
    """Concatenate :func:`load_frames` results of several datasets of one env and observation layout."""
    first = parts[0]["meta"]
    for part, root in zip(parts[1:], roots[1:], strict=True):
        m = part["meta"]
        for key in ("env_id", "observation_layout"):
            if m.get(key) != first.get(key):
                raise ValueError(
                    f"dataset {root}: {key} = {m.get(key)!r} differs from {roots[0]}'s {first.get(key)!r}; "
                    "datasets trained on together must share the env and its observation layout"
                )
    arrays = [k for k, v in parts[0].items() if isinstance(v, np.ndarray) and k != "episodes"]
    out: dict[str, Any] = {}
    offset = 0
    episodes, chunks = [], {k: [] for k in arrays}
    obs_chunks: dict[str, list[np.ndarray]] = {k: [] for k in parts[0]["obs"]}
    for part in parts:
        for k in arrays:
            chunks[k].append(part[k] + offset if k == "episode_index" else part[k])
        for k in obs_chunks:
            obs_chunks[k].append(part["obs"][k])
        episodes.append(part["episodes"] + offset)
        offset += int(max(part["episode_index"].max(initial=-1), part["episodes"].max(initial=-1))) + 1
    out = {k: np.concatenate(v) for k, v in chunks.items()}
    out["obs"] = {k: np.concatenate(v) for k, v in obs_chunks.items()}
    out["stats"] = _input_stats(out["policy_input"])
    out["meta"] = first
    out["input_keys"] = parts[0]["input_keys"]
    out["episodes"] = np.concatenate(episodes)
    return out


def previous_actions(action: np.ndarray, episode_index: np.ndarray) -> np.ndarray:
    """Each frame's previous action within its episode (zeros on an episode's first frame).

    Frames must be in recording order (episode by episode, time-ordered), as LeRobot stores them.
    """
    prev = np.zeros_like(action)
    prev[1:] = action[:-1]
    first = np.ones(len(action), dtype=bool)
    first[1:] = episode_index[1:] != episode_index[:-1]
    prev[first] = 0.0
    return prev


def posture_reference(cfg: BcConfig, data: dict[str, Any]) -> dict[str, list] | None:
    """With ``model.action_reference: joint_pos``: the dataset env's :meth:`posture_action_map` as plain lists
    (``matrix``, ``offset``: the action commanding the observed joint angles); None otherwise."""
    if cfg.model.action_reference == "absolute":
        return None
    import gymnasium as gym

    import dexgym  # noqa: F401  (registers the ids)

    meta = data["meta"]
    env = gym.make(meta["env_id"], **{**meta["env_kwargs"], **cfg.env})
    try:
        matrix, offset = env.unwrapped.posture_action_map()
    finally:
        env.close()
    return {"matrix": matrix.tolist(), "offset": offset.tolist()}


def posture_actions(matrix: np.ndarray, offset: np.ndarray, joint_pos: np.ndarray) -> np.ndarray:
    """The posture actions ``matrix @ q + offset`` (float64) of joint angles ``joint_pos`` ((n_joints,) or
    (N, n_joints)): one action, or a batch of them."""
    return np.asarray(joint_pos, dtype=np.float64) @ matrix.T + offset


def train_bc(cfg: BcConfig, output_dir: str | Path | None = None, log=print) -> dict[str, Any]:
    """Train a BC policy from ``cfg``; returns the metrics (also written beside the checkpoint)."""
    out = Path(output_dir or cfg.training.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg.training.seed)
    data = load_frames(cfg.dataset, cfg.training.only_success)
    if len(data["episodes"]) < 1:
        raise ValueError(
            f"dataset {cfg.dataset} has no episodes to train on (only_success={cfg.training.only_success})"
        )
    rng = np.random.default_rng(cfg.training.seed)
    eps = rng.permutation(data["episodes"])
    n_val = int(round(cfg.training.val_fraction * len(eps))) if len(eps) > 1 else 0
    val_eps = set(eps[:n_val].tolist())
    ep_idx = data["episode_index"].ravel()
    val_mask = np.isin(ep_idx, list(val_eps))
    state = data["policy_input"]
    reference = posture_reference(cfg, data)
    action = data["label"]
    if reference is not None:  # the label is the lead over the posture action
        matrix, offset = np.asarray(reference["matrix"]), np.asarray(reference["offset"])
        posture = posture_actions(matrix, offset, data["obs"]["joint_pos"].reshape(len(action), -1))
        action = action - posture.astype(np.float32)
    n_state = state.shape[1]
    if cfg.model.use_prev_action:
        state = np.concatenate([state, previous_actions(data["label"], ep_idx)], axis=1)
    use_tactile = cfg.model.use_tactile and "observation.tactile" in data
    tactile = data["observation.tactile"] if use_tactile else np.zeros((len(state), 0), np.float32)
    n_tactile = int(np.prod(tactile.shape[1:])) if use_tactile else 0
    stats = data["stats"]
    train_tac = tactile[~val_mask]
    tactile_scale = float(np.quantile(train_tac, 0.99)) if use_tactile and train_tac.size else 1.0
    net = MlpPolicyNet(
        n_state,
        n_tactile,
        action.shape[1],
        cfg.model,
        np.asarray(stats["mean"]),
        np.asarray(stats["std"]),
        tactile_scale,
        action[~val_mask].mean(axis=0) if (~val_mask).any() else None,
        action[~val_mask].std(axis=0) if (~val_mask).any() else None,
    ).to(cfg.training.device)
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.training.lr, weight_decay=cfg.training.weight_decay)
    dev = cfg.training.device

    def tensors(mask: np.ndarray) -> tuple[torch.Tensor, ...]:
        t = torch.as_tensor(tactile[mask]) if use_tactile else torch.zeros((int(mask.sum()), 0))
        return torch.as_tensor(state[mask]).to(dev), t.to(dev), torch.as_tensor(action[mask]).to(dev)

    s_tr, t_tr, a_tr = tensors(~val_mask)
    s_va, t_va, a_va = tensors(val_mask)
    z_tr = net.standardise(a_tr)  # the head's target (the label itself with the tanh head)
    n = len(s_tr)
    history = []
    t0 = time.time()
    for epoch in range(cfg.training.epochs):
        net.train()
        perm = torch.randperm(n)
        total = 0.0
        for i in range(0, n, cfg.training.batch_size):
            b = perm[i : i + cfg.training.batch_size]
            loss = nn.functional.mse_loss(net.head(s_tr[b], t_tr[b]), z_tr[b])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(b)
        net.eval()
        with torch.no_grad():
            val = float(nn.functional.mse_loss(net(s_va, t_va), a_va)) if len(s_va) else float("nan")
        # train_mse in the head's units (standardised with ``mean_std``), val_mse in normalised action units
        history.append({"epoch": epoch + 1, "train_mse": total / n, "val_mse": val})
        if (epoch + 1) % max(1, cfg.training.epochs // 10) == 0 or epoch == 0:
            log(f"epoch {epoch + 1:4d}/{cfg.training.epochs}  train mse {total / n:.5f}  val mse {val:.5f}")
    meta = data["meta"]
    checkpoint = {
        "format": "dexgym-bc-v3",
        "state_dict": net.state_dict(),
        "model": asdict(cfg.model),
        "n_state": int(n_state),
        "n_tactile": n_tactile,
        "n_action": int(action.shape[1]),
        "tactile_scale": tactile_scale,
        "state_keys": list(data["input_keys"]),
        "env_id": meta["env_id"],
        "env_kwargs": {**meta["env_kwargs"], **cfg.env},
        "dataset": cfg.dataset if isinstance(cfg.dataset, str) else [str(d) for d in cfg.dataset],
        "expert": meta["policy"],
        "action_reference": reference,
    }
    torch.save(checkpoint, out / "policy.pt")
    metrics = {
        "train_frames": int(n),
        "val_frames": int(len(s_va)),
        "episodes": len(data["episodes"]),
        "final_train_mse": history[-1]["train_mse"],
        "final_val_mse": history[-1]["val_mse"],
        "train_time_s": time.time() - t0,
        "history": history,
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    return metrics


class BCPolicy:
    """A trained BC policy with SB3's ``predict`` signature (for the common evaluator)."""

    def __init__(self, checkpoint: dict[str, Any]) -> None:
        cfg = BcModelConfig(**checkpoint["model"])
        self.net = MlpPolicyNet(
            checkpoint["n_state"],
            checkpoint["n_tactile"],
            checkpoint["n_action"],
            cfg,
            np.zeros(checkpoint["n_state"]),
            np.ones(checkpoint["n_state"]),
            checkpoint["tactile_scale"],
        )
        state_dict = dict(checkpoint["state_dict"])
        # dexgym-bc-v2 checkpoints predate the action head's statistics (a tanh head ignores them)
        state_dict.setdefault("action_mean", torch.zeros(checkpoint["n_action"]))
        state_dict.setdefault("action_std", torch.ones(checkpoint["n_action"]))
        self.net.load_state_dict(state_dict)
        self.net.eval()
        self.use_prev_action = cfg.use_prev_action
        self.n_action = int(checkpoint["n_action"])
        self.state_keys = checkpoint["state_keys"]
        self.env_id = checkpoint["env_id"]
        self.env_kwargs = checkpoint["env_kwargs"]
        self.name = f"bc({checkpoint.get('expert', '?')})"
        reference = checkpoint.get("action_reference")
        self._ref_matrix = None if reference is None else np.asarray(reference["matrix"], dtype=np.float64)
        self._ref_offset = None if reference is None else np.asarray(reference["offset"], dtype=np.float64)

    def _features(
        self, obs: dict[str, np.ndarray], prev_action: np.ndarray | None = None
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        parts = [np.ravel(obs[k]) for k in self.state_keys]
        if self.use_prev_action:
            parts.append(np.zeros(self.n_action) if prev_action is None else np.ravel(prev_action))
        state = np.concatenate(parts).astype(np.float32)[None]
        tac = None
        if self.net.n_tactile:
            tac = torch.as_tensor(np.asarray(obs["tactile"], dtype=np.float32)[None])
        return torch.as_tensor(state), tac

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """SB3's signature; with ``use_prev_action`` the returned ``state`` is the action (pass it back)."""
        new_episode = state is None or (episode_start is not None and bool(np.ravel(episode_start)[0]))
        prev = None if new_episode else state
        with torch.no_grad():
            s, t = self._features(observation, prev)
            action = self.net(s, t)[0].numpy()
        if self._ref_matrix is not None:  # the net predicts the lead over the observed posture
            posture = posture_actions(self._ref_matrix, self._ref_offset, np.ravel(observation["joint_pos"]))
            action = np.clip(posture + action, -1.0, 1.0).astype(np.float32)
        return action, (action if self.use_prev_action else state)


def load_bc_policy(path: str | Path) -> BCPolicy:
    """A :class:`BCPolicy` from a checkpoint, loaded with ``weights_only=True`` (tensors and plain data only).

    Raises:
        ValueError: the file is not a dexgym BC checkpoint, or it holds objects beyond tensors and plain
            data (refused unread: unpickling them could run code).
    """

    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ValueError(
            f"{path}: refused -- it holds objects beyond tensors and plain data, which torch.load(weights_only=True) "
            f"will not unpickle ({first}); a dexgym BC checkpoint never does"
        ) from None
    except (RuntimeError, EOFError, OSError) as err:
        raise ValueError(f"{path} is not a torch checkpoint ({err})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") not in CHECKPOINT_FORMATS:
        raise ValueError(f"{path} is not a dexgym BC checkpoint (expected format {CHECKPOINT_FORMATS})")
    return BCPolicy(ckpt)


def run_bc(cfg: BcConfig, config_path: str = "", log=print) -> dict[str, Any]:
    """Train, evaluate with the common evaluator, and save config, command and metrics beside the checkpoint."""
    import sys

    import yaml

    from agents.config import config_to_dict
    from dexgym.evaluation import evaluate

    out = Path(cfg.training.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(config_to_dict(cfg), sort_keys=False))
    (out / "command.txt").write_text(" ".join([sys.executable, *sys.argv]) + "\n")
    metrics = train_bc(cfg, out, log)
    metrics["config"] = config_path
    if cfg.eval.episodes > 0:
        policy = load_bc_policy(out / "policy.pt")
        res = evaluate(policy, policy.env_id, cfg.eval.episodes, seed=cfg.eval.seed, **policy.env_kwargs)
        log(res.summary())
        metrics["evaluation"] = {k: v for k, v in res.as_dict().items() if k != "episodes"}
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float))
    return metrics
