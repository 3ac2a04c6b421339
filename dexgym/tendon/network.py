"""Seed 001's force-prediction network: 1-15-3, tansig hidden layer, trained by Levenberg-Marquardt.

A reproduction of the paper's MATLAB Neural Fitting Tool set-up (sections 5.1-5.2, figures 4-8):

* architecture: one input (the actuator torque T), one hidden layer of 15 ``tanh`` ("tansig") units,
  three linear outputs (the fingertip normal forces);
* pre/post-processing as ``mapminmax``: inputs and targets scaled to [-1, 1] per channel;
* initialisation: Nguyen-Widrow for the hidden layer (MATLAB's ``initnw``), uniform [-0.5, 0.5] for the
  output layer;
* data division ``dividerand``: random 70 / 15 / 15 % training / validation / test;
* training ``trainlm``: Levenberg-Marquardt on the training part's mean squared error -- per epoch
  ``dw = -(J^T J + mu I)^-1 J^T e`` with ``mu`` divided by 10 after a successful step and multiplied by
  10 until one succeeds (``mu`` starts at 1e-3, gives up above 1e10) -- stopped early when the
  validation error has not improved for ``max_fail`` = 6 consecutive epochs (or after ``epochs``), and
  the weights of the best validation epoch are kept.

Errors are reported in the targets' units (N, MSE in N^2), like MATLAB's ``mse`` performance.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np


@dataclass
class MinMax:
    """``mapminmax``: an affine map of each channel's [min, max] onto [-1, 1]."""

    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def fit(cls, x: np.ndarray) -> MinMax:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        lo, hi = x.min(axis=0), x.max(axis=0)
        hi = np.where(hi - lo < 1e-12, lo + 1.0, hi)  # a constant channel maps to -1
        return cls(lo, hi)

    def forward(self, x: np.ndarray) -> np.ndarray:
        return 2.0 * (np.asarray(x, dtype=float) - self.lo) / (self.hi - self.lo) - 1.0

    def inverse(self, y: np.ndarray) -> np.ndarray:
        return (np.asarray(y, dtype=float) + 1.0) * 0.5 * (self.hi - self.lo) + self.lo

    @property
    def scale(self) -> np.ndarray:
        """d(original) / d(normalised) per channel."""
        return 0.5 * (self.hi - self.lo)


class ForceNet:
    """A one-hidden-layer tansig network ``y = W2 tanh(W1 x + b1) + b2`` with ``mapminmax`` scaling.

    Args:
        n_in, n_hidden, n_out: layer sizes (seed 001: 1, 15, 3).
    """

    def __init__(self, n_in: int = 1, n_hidden: int = 15, n_out: int = 3) -> None:
        for name, v in (("n_in", n_in), ("n_hidden", n_hidden), ("n_out", n_out)):
            if not (isinstance(v, int | np.integer) and v >= 1):
                raise ValueError(f"{name}={v!r} must be a positive integer")
        self.n_in, self.n_hidden, self.n_out = int(n_in), int(n_hidden), int(n_out)
        self.w = np.zeros(self.n_params)
        self.x_map: MinMax | None = None
        self.y_map: MinMax | None = None

    @property
    def n_params(self) -> int:
        return self.n_hidden * (self.n_in + 1) + self.n_out * (self.n_hidden + 1)

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        h, i, o = self.n_hidden, self.n_in, self.n_out
        w1 = w[: h * i].reshape(h, i)
        b1 = w[h * i : h * i + h]
        off = h * i + h
        w2 = w[off : off + o * h].reshape(o, h)
        b2 = w[off + o * h :]
        return w1, b1, w2, b2

    def init_nguyen_widrow(self, rng: np.random.Generator) -> None:
        """MATLAB's ``initnw`` for the tansig layer (inputs in [-1, 1]); small uniform output weights."""
        h, i, o = self.n_hidden, self.n_in, self.n_out
        beta = 0.7 * h ** (1.0 / i)
        w1 = rng.uniform(-1.0, 1.0, (h, i))
        w1 *= beta / np.linalg.norm(w1, axis=1, keepdims=True)
        b1 = beta * np.linspace(-1.0, 1.0, h) * np.sign(w1[:, 0]) if h > 1 else np.zeros(1)
        w2 = rng.uniform(-0.5, 0.5, (o, h))
        b2 = rng.uniform(-0.5, 0.5, o)
        self.w = np.concatenate([w1.ravel(), b1, w2.ravel(), b2])

    # -------------------------------------------------------------- evaluation (normalised units)
    def _forward(self, w: np.ndarray, xn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w1, b1, w2, b2 = self.unpack(w)
        a = np.tanh(xn @ w1.T + b1)
        return a @ w2.T + b2, a

    def residuals(self, w: np.ndarray, xn: np.ndarray, yn: np.ndarray) -> np.ndarray:
        """Output errors (normalised), flattened sample-major: ``(y_hat - y).ravel()``."""
        return (self._forward(w, xn)[0] - yn).ravel()

    def jacobian(self, w: np.ndarray, xn: np.ndarray) -> np.ndarray:
        """d residuals / d w: (n_samples * n_out, n_params), analytic (backpropagation)."""
        w1, _, w2, _ = self.unpack(w)
        n = len(xn)
        h, i, o = self.n_hidden, self.n_in, self.n_out
        _, a = self._forward(w, xn)
        da = 1.0 - a * a  # tanh'
        jac = np.zeros((n, o, self.n_params))
        # d y_k / d W1[j, m] = W2[k, j] da_j x_m ; d y_k / d b1[j] = W2[k, j] da_j
        g = w2[None, :, :] * da[:, None, :]  # (n, o, h)
        jac[:, :, : h * i] = (g[:, :, :, None] * xn[:, None, None, :]).reshape(n, o, h * i)
        jac[:, :, h * i : h * i + h] = g
        off = h * i + h
        for k in range(o):  # d y_k / d W2[k, :] = a ; d y_k / d b2[k] = 1
            jac[:, k, off + k * h : off + (k + 1) * h] = a
            jac[:, k, off + o * h + k] = 1.0
        return jac.reshape(n * o, self.n_params)

    # -------------------------------------------------------------- public API (original units)
    def predict(self, x: np.ndarray) -> np.ndarray:
        """Outputs (original units) for inputs ``x`` ((n,) or (n, n_in))."""
        if self.x_map is None or self.y_map is None:
            raise ValueError("the network is not trained (call train_levenberg_marquardt)")
        x = np.asarray(x, dtype=float).reshape(-1, self.n_in)
        return self.y_map.inverse(self._forward(self.w, self.x_map.forward(x))[0])


@dataclass
class TrainingResult:
    """What :func:`train_levenberg_marquardt` did.

    Attributes:
        net: the trained network (weights of the best validation epoch).
        split: index arrays ``train``, ``val``, ``test`` into the data.
        history: per epoch the MSE (original units, mean over outputs) on train / val / test and ``mu``.
        best_epoch: the epoch whose weights were kept.
        stop_reason: ``validation`` (max_fail reached), ``epochs``, ``mu`` (mu above its maximum),
            ``gradient`` (below ``min_grad``) or ``goal``.
        train_time_s: wall time of the training loop (s).
    """

    net: ForceNet
    split: dict[str, np.ndarray]
    history: dict[str, list[float]] = field(default_factory=dict)
    best_epoch: int = 0
    stop_reason: str = ""
    train_time_s: float = 0.0


def divide_random(n: int, rng: np.random.Generator, ratios: tuple[float, float, float] = (0.7, 0.15, 0.15)) -> dict:
    """``dividerand``: a random division of n samples into train / val / test index arrays."""
    r = np.asarray(ratios, dtype=float)
    if r.shape != (3,) or np.any(r < 0) or abs(r.sum() - 1.0) > 1e-9:
        raise ValueError(f"ratios={ratios!r} must be three non-negative fractions summing to 1")
    perm = rng.permutation(n)
    n_train = int(round(r[0] * n))
    n_val = int(round(r[1] * n))
    return {
        "train": np.sort(perm[:n_train]),
        "val": np.sort(perm[n_train : n_train + n_val]),
        "test": np.sort(perm[n_train + n_val :]),
    }


def mse(net: ForceNet, x: np.ndarray, y: np.ndarray) -> float:
    """Mean squared error over samples and outputs, original units."""
    e = net.predict(x) - np.asarray(y, dtype=float).reshape(len(x), -1)
    return float(np.mean(e * e))


def train_levenberg_marquardt(
    x: np.ndarray,
    y: np.ndarray,
    n_hidden: int = 15,
    seed: int = 0,
    split: dict[str, np.ndarray] | None = None,
    epochs: int = 1000,
    max_fail: int = 6,
    mu: float = 1e-3,
    mu_dec: float = 0.1,
    mu_inc: float = 10.0,
    mu_max: float = 1e10,
    min_grad: float = 1e-7,
    goal: float = 0.0,
) -> TrainingResult:
    """Seed 001's training: ``trainlm`` with ``dividerand`` and validation stopping (module docstring).

    Args:
        x: (n,) or (n, n_in) inputs (the actuator torque).
        y: (n, n_out) targets (the fingertip forces).
        n_hidden: hidden tansig units (15).
        seed: seeds the division and the initial weights.
        split: an explicit ``{"train", "val", "test"}`` division (default: random 70/15/15).
        epochs, max_fail, mu, mu_dec, mu_inc, mu_max, min_grad, goal: ``trainlm``'s parameters
            (``goal``: stop when the training MSE in normalised units falls to it).
    """
    x = np.asarray(x, dtype=float)
    x = x.reshape(len(x), -1)
    y = np.asarray(y, dtype=float)
    y = y.reshape(len(y), -1)
    if len(x) != len(y):
        raise ValueError(f"x has {len(x)} samples but y has {len(y)}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y must be finite")
    rng = np.random.default_rng(seed)
    split = divide_random(len(x), rng) if split is None else {k: np.asarray(v, dtype=int) for k, v in split.items()}
    if set(split) != {"train", "val", "test"} or len(split["train"]) < 2:
        raise ValueError("split must hold 'train' (at least 2 samples), 'val' and 'test' index arrays")
    net = ForceNet(x.shape[1], n_hidden, y.shape[1])
    tr, va, te = split["train"], split["val"], split["test"]
    net.x_map, net.y_map = MinMax.fit(x[tr]), MinMax.fit(y[tr])
    xn, yn = net.x_map.forward(x), net.y_map.forward(y)
    net.init_nguyen_widrow(rng)
    w = net.w.copy()
    scale2 = net.y_map.scale**2  # normalised -> original squared error, per output

    def perf(w_: np.ndarray, idx: np.ndarray) -> float:
        if len(idx) == 0:
            return float("nan")
        e = (net._forward(w_, xn[idx])[0] - yn[idx]) ** 2
        return float(np.mean(e * scale2))

    history: dict[str, list[float]] = {"train": [], "val": [], "test": [], "mu": []}
    best_w, best_val, best_epoch, fails = w.copy(), perf(w, va), 0, 0
    stop = "epochs"
    t0 = time.perf_counter()
    e = net.residuals(w, xn[tr], yn[tr])
    sse = float(e @ e)
    eye = np.eye(net.n_params)
    for epoch in range(1, epochs + 1):
        jac = net.jacobian(w, xn[tr])
        grad = jac.T @ e
        if np.linalg.norm(grad) < min_grad:
            stop = "gradient"
            break
        hess = jac.T @ jac
        while True:
            step = np.linalg.solve(hess + mu * eye, -grad)
            w_new = w + step
            e_new = net.residuals(w_new, xn[tr], yn[tr])
            sse_new = float(e_new @ e_new)
            if sse_new < sse:
                w, e, sse = w_new, e_new, sse_new
                mu = max(mu * mu_dec, 1e-20)
                break
            mu *= mu_inc
            if mu > mu_max:
                break
        if mu > mu_max:
            stop = "mu"
            break
        history["train"].append(perf(w, tr))
        history["val"].append(perf(w, va))
        history["test"].append(perf(w, te))
        history["mu"].append(mu)
        if len(va) and history["val"][-1] < best_val:
            best_w, best_val, best_epoch, fails = w.copy(), history["val"][-1], epoch, 0
        elif len(va):
            fails += 1
            if fails >= max_fail:
                stop = "validation"
                break
        if sse / e.size <= goal:
            stop = "goal"
            break
    if not len(va):
        best_w, best_epoch = w.copy(), len(history["train"])
    net.w = best_w
    return TrainingResult(net, split, history, best_epoch, stop, time.perf_counter() - t0)


def regression_r(prediction: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The regression R of MATLAB's ``plotregression``: Pearson correlation of outputs and targets, per output."""
    p = np.asarray(prediction, dtype=float).reshape(len(prediction), -1)
    t = np.asarray(target, dtype=float).reshape(len(target), -1)
    pc, tc = p - p.mean(axis=0), t - t.mean(axis=0)
    return (pc * tc).sum(axis=0) / np.maximum(np.sqrt((pc * pc).sum(axis=0) * (tc * tc).sum(axis=0)), 1e-300)
