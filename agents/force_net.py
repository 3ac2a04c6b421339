"""The seed-000 network: an MLP that learns the force optimiser's answer from the grasp state.

Seed 000 trains a 4-layer network (18 inputs, 50 hidden units, 12 outputs) on ~500 patterns
generated while a four-finger hand carries an object along a 3-D sinusoid, and claims it is
much faster than the optimisation at similar accuracy. We test that claim:

* **patterns** -- the four-finger hand holds the cylinder while HoldForce-v0 carries it along a
  3-D sinusoid (the ``carry`` disturbance); at every control step the simulator's fingertip
  contacts define a force-distribution problem, solved by :class:`dexgym.grasp.ForceOptimizer`
  (the seed-000 QP: min 1/2 |tau|^2, G f = -w, friction pyramids, torque limits);
* **inputs (18)** -- the wrench the contacts must supply (6: force, and moment about the centre of
  mass, from the object's weight and the carrying acceleration) and the four contact points
  relative to the centre of mass (12), all in the palm frame;
* **outputs (12)** -- the optimal contact forces, four 3-vectors in the palm frame;
* **network** -- 18-50-12 with tanh hidden units (seed 000's size), inputs and outputs
  standardised, trained with L-BFGS on mean squared error, early stopping on a validation split.

Reported: the force error relative to the optimiser (|f_net - f_opt| / |f_opt| per pattern), and
the inference time (single pattern and a batch of 1000) against the optimiser's solve time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

import dexgym  # noqa: F401
from dexgym.grasp import ForceOptimizer, grasp_state_from_contacts, hand_jacobian


@dataclass
class ForcePatterns:
    inputs: np.ndarray  # (n, 18)
    outputs: np.ndarray  # (n, 12)
    solve_time_s: np.ndarray  # (n,) the optimiser's solve() time per pattern
    episodes: np.ndarray  # (n,) episode index of each pattern


def generate_patterns(episodes: int = 8, seed: int = 0, expert: str = "hold_qp") -> ForcePatterns:
    """Patterns from the four-finger hand carrying the cylinder along a 3-D sinusoid (seed 000)."""
    from dexgym.experts import make_expert

    carry = {"carry": {"amplitude_m": (0.02, 0.04), "frequency_hz": (0.3, 0.7)}}
    env = gym.make("dexgym/HoldForce-v0", hand="four_finger", object="cylinder", disturbances=carry, quality_info=False)
    u = env.unwrapped
    sc = u.scene
    rot_t = u.palm_pose[:3, :3].T
    opt: ForceOptimizer | None = None
    xs, ys, ts, eps = [], [], [], []
    policy = make_expert(expert, env)
    for ep in range(episodes):
        obs, info = env.reset(seed=seed + ep)
        policy.reset(seed + ep)
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(policy.act(obs, info))
            done = term or trunc
            d = u.data
            st = grasp_state_from_contacts(
                u.contacts, d.subtree_com[sc.object_body].copy(), u.obj.friction, tips_only=True
            )
            fingers = st.fingers.tolist()
            if sorted(fingers) != list(range(sc.n_fingers)):  # one contact per finger, all four
                continue
            order = np.argsort(st.fingers)
            w = np.zeros(6)
            w[:3] = u.object_mass_kg() * u.model.opt.gravity  # weight in the carrying (hand) frame
            jac = hand_jacobian(sc, d, st)
            opt = opt or ForceOptimizer(sc.n_fingers, u.hand.n_actuators, 8, "qp")
            t0 = time.perf_counter()
            sol = opt.solve(st.G, jac, w, u.obj.friction, sc.torque_limits)
            ts.append(time.perf_counter() - t0)
            if not sol.feasible:
                ts.pop()
                continue
            world_forces = np.einsum("nji,nj->ni", st.frames, sol.forces)  # contact frame -> world
            rel = st.points - st.reference
            wrench = -(st.G @ sol.forces.reshape(-1))  # = w (the load the contacts balance)
            xs.append(np.concatenate([rot_t @ wrench[:3], rot_t @ wrench[3:], (rel[order] @ rot_t.T).ravel()]))
            ys.append((world_forces[order] @ rot_t.T).ravel())
            eps.append(ep)
    env.close()
    return ForcePatterns(np.array(xs), np.array(ys), np.array(ts), np.array(eps))


class ForceNet(nn.Module):
    """18 -> 50 (tanh) -> 12 with standardisation inside (seed 000's architecture)."""

    def __init__(self, x_mean, x_std, y_mean, y_std, hidden: int = 50) -> None:
        super().__init__()
        for name, v in (("x_mean", x_mean), ("x_std", x_std), ("y_mean", y_mean), ("y_std", y_std)):
            self.register_buffer(name, torch.as_tensor(np.asarray(v), dtype=torch.float32))
        self.net = nn.Sequential(nn.Linear(18, hidden), nn.Tanh(), nn.Linear(hidden, 12))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net((x - self.x_mean) / self.x_std) * self.y_std + self.y_mean


def train_force_net(
    patterns: ForcePatterns, hidden: int = 50, seed: int = 0, max_iter: int = 400, log=print
) -> tuple[ForceNet, dict[str, Any]]:
    """Fit the network on 70 % of the episodes, stop early on 15 %, report on the last 15 %."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    eps = rng.permutation(np.unique(patterns.episodes))
    n = len(eps)
    if n < 3:
        raise ValueError(f"train_force_net needs patterns from at least 3 episodes (train/val/test), got {n}")
    n_val = max(1, round(0.15 * n))
    n_test = max(1, round(0.15 * n))
    split = {"test": eps[:n_test], "val": eps[n_test : n_test + n_val], "train": eps[n_test + n_val :]}
    masks = {k: np.isin(patterns.episodes, v) for k, v in split.items()}
    x, y = patterns.inputs.astype(np.float32), patterns.outputs.astype(np.float32)
    xt, yt = x[masks["train"]], y[masks["train"]]
    net = ForceNet(xt.mean(0), xt.std(0) + 1e-6, yt.mean(0), yt.std(0) + 1e-6, hidden)
    tx, ty = torch.as_tensor(xt), torch.as_tensor(yt)
    vx, vy = torch.as_tensor(x[masks["val"]]), torch.as_tensor(y[masks["val"]])
    opt = torch.optim.LBFGS(net.parameters(), lr=0.5, max_iter=20, history_size=20, line_search_fn="strong_wolfe")
    best, best_state, stale = np.inf, None, 0
    t0 = time.time()
    for it in range(max_iter // 20):

        def closure():
            opt.zero_grad()
            loss = nn.functional.mse_loss(net(tx) / net.y_std, ty / net.y_std)
            loss.backward()
            return loss

        opt.step(closure)
        with torch.no_grad():
            val = float(nn.functional.mse_loss(net(vx) / net.y_std, vy / net.y_std))
        if val < best - 1e-7:
            best, best_state, stale = val, {k: v.clone() for k, v in net.state_dict().items()}, 0
        else:
            stale += 1
            if stale >= 5:  # early stopping on the validation split
                break
        if it % 5 == 0:
            log(f"iteration {20 * (it + 1)}: validation mse (standardised) {val:.5f}")
    net.load_state_dict(best_state)
    train_time = time.time() - t0
    with torch.no_grad():
        px = torch.as_tensor(x[masks["test"]])
        pred = net(px).numpy()
    true = y[masks["test"]]
    rel = np.linalg.norm(pred - true, axis=1) / np.maximum(np.linalg.norm(true, axis=1), 1e-9)
    return net, {
        "patterns": {k: int(m.sum()) for k, m in masks.items()},
        "train_time_s": train_time,
        "test_rel_force_error_mean": float(rel.mean()),
        "test_rel_force_error_median": float(np.median(rel)),
        "test_rel_force_error_p95": float(np.quantile(rel, 0.95)),
        "val_mse_standardised": best,
    }


def time_inference(net: ForceNet, inputs: np.ndarray, repeats: int = 2000) -> dict[str, float]:
    """Median wall time of one forward pass (torch and a numpy port) and of a 1000-pattern batch."""
    net.eval()
    x1 = torch.as_tensor(inputs[:1].astype(np.float32))
    xb = torch.as_tensor(np.resize(inputs, (1000, inputs.shape[1])).astype(np.float32))
    # the same network as numpy matrices (what a controller would embed)
    w1, b1 = net.net[0].weight.detach().numpy(), net.net[0].bias.detach().numpy()
    w2, b2 = net.net[2].weight.detach().numpy(), net.net[2].bias.detach().numpy()
    xm, xs = net.x_mean.numpy(), net.x_std.numpy()
    ym, ys = net.y_mean.numpy(), net.y_std.numpy()
    x1n = inputs[0].astype(np.float32)

    def numpy_forward(x: np.ndarray) -> np.ndarray:
        return (w2 @ np.tanh(w1 @ ((x - xm) / xs) + b1) + b2) * ys + ym

    def median_time(fn, n=repeats) -> float:
        times = []
        for _ in range(n):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return float(np.median(times))

    with torch.no_grad():
        single_torch = median_time(lambda: net(x1))
        batch_torch = median_time(lambda: net(xb), 200)
    single_numpy = median_time(lambda: numpy_forward(x1n))
    return {
        "single_torch_s": single_torch,
        "single_numpy_s": single_numpy,
        "batch1000_torch_s": batch_torch,
        "batch1000_per_pattern_s": batch_torch / 1000,
    }


def run_force_net(cfg: Any, config_path: str = "", log=print) -> dict[str, Any]:
    """Generate patterns, train, time; save ``force_net.pt``, ``metrics.json``, config and command."""
    import json
    import sys
    from pathlib import Path

    import yaml

    from agents.config import config_to_dict

    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(config_to_dict(cfg), sort_keys=False))
    (out / "command.txt").write_text(" ".join([sys.executable, *sys.argv]) + "\n")
    t0 = time.time()
    patterns = generate_patterns(cfg.episodes, cfg.seed)
    gen_s = time.time() - t0
    net, metrics = train_force_net(patterns, cfg.hidden, cfg.seed, cfg.max_iter, log)
    timing = time_inference(net, patterns.inputs)
    solve = float(np.median(patterns.solve_time_s))
    metrics.update(
        config=config_path,
        pattern_generation_s=gen_s,
        optimizer_solve_median_s=solve,
        **timing,
        speedup_single_numpy=solve / timing["single_numpy_s"],
        speedup_single_torch=solve / timing["single_torch_s"],
        speedup_batched=solve / timing["batch1000_per_pattern_s"],
    )
    torch.save(
        {"format": "dexgym-force-net-v1", "state_dict": net.state_dict(), "hidden": cfg.hidden}, out / "force_net.pt"
    )
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float))
    return metrics
