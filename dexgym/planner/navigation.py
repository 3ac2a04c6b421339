"""Navigation-function controllers in a synergy space, learned from demonstrations (seed 003, section 9.3.3).

Seed 003 drives the arm-hand system by the velocity law

    u(t) = -K_p (grad_x phi)(x_t)                                                          (9.8)
    phi = gamma_d / (gamma_d^k + beta)^(1/k),  gamma_d = |x - x_d|^2,  beta = prod_i beta_i     (9.9)

(Rimon & Koditschek's navigation function, k in N \\ {0, 1}), in the space of the first three principal
components of the demonstrations, with "fictitious obstacles" ``beta_i`` whose structure is learned
with B-splines so that the flow moves like the demonstrations and still converges to the goal.

What is here:

* :class:`NavigationFunction` -- eq. 9.9 and its analytic gradient for any product of obstacle
  functions, ``grad phi = (gamma^k + beta)^(-1/k - 1) (beta grad gamma - (gamma / k) grad beta)``;
* obstacle functions: :class:`SphereObstacle` (the classic sphere world: ``|z - c|^2 - r^2``, or
  ``r^2 - |z - c|^2`` for the world's boundary) and :class:`BSplineObstacle`, ``beta = exp(s(z))`` with
  ``s`` a tensor-product cubic B-spline (:class:`~dexgym.planner.bspline.TensorBSpline`: the B-splines
  are in :mod:`dexgym.planner.bspline`, importable from here too) -- equivalently a product of
  localised obstacle functions ``exp(c_j B_j(z))``, one per basis function: a negative coefficient is
  a fictitious obstacle (it repels), a positive one a valley;
* :func:`fit_nf_model` -- the learning: PCA of the demonstrations' actuated coordinates (3 components
  by default), then the B-spline coefficients. With ``beta = exp(s)`` the flow direction is
  ``-grad phi ~ -(grad gamma - (gamma / k) grad s)`` (the positive factor drops out), *linear* in the
  coefficients; asking it to point along each demonstration sample's direction of motion ``u``, with
  the attraction's magnitude (``(gamma / k) grad s = 2 e + 2 |e| u``, e = z - z_d, so that the flow is
  exactly ``2 |e| u``), is a linear least-squares problem, solved with a smoothness penalty (second
  differences of the coefficients) and a ridge. Away from the data the coefficients fall to zero
  (``beta = 1``) and the flow goes straight to the goal;
* :class:`NFReachModel` -- one object's model: the projection into the synergy space and back, and
  the velocity law. The synergy coordinates follow eq. 9.8; the remaining coordinates (the part of
  x outside the 3 components, ``r``) are driven to the goal's at the same relative rate as
  ``|z - z_d|`` shrinks (never slower than ``K_p`` per second), so the configuration arrives whole.
  The law is scaled by one positive factor to respect a speed profile (a smooth start, a cruise
  speed from the demonstrations) and the joint-speed limits: a positive scalar factor leaves the
  flow's paths, and its convergence, unchanged (phi still decreases along them).

Convergence: with ``beta`` bounded in [exp(s_min), exp(s_max)], ``phi < 1`` inside and tends to 1 far
away, so the flow stays in a bounded sublevel set and ends at a critical point; a critical point
other than the goal needs ``|grad s| = 2k / |e|``, so none lies within ``2k / L`` of the goal
(``L`` = max |grad s|, :meth:`NFReachModel.critical_radius`). Training integrates the flow from every
training demonstration's start and checks that it reaches its goal; the benchmark
(``benchmarks/reach_grasp.py``) counts convergence over every episode.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from dexgym.planner.bspline import TensorBSpline, basis_at, bspline_basis, clamped_knots

__all__ = [
    "BSplineObstacle",
    "NFReachModel",
    "NavigationFunction",
    "ObstacleFunction",
    "SphereObstacle",
    "TensorBSpline",
    "basis_at",
    "bspline_basis",
    "clamped_knots",
    "fit_nf_model",
    "integrate_reach",
]

# ----------------------------------------------------------------------------- obstacle functions


class ObstacleFunction(Protocol):
    """A factor ``beta_i`` of eq. 9.9's aggregated obstacle function: > 0 in free space, 0 on its boundary."""

    def value(self, z: np.ndarray) -> float: ...

    def gradient(self, z: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class SphereObstacle:
    """A sphere-world obstacle: ``beta = |z - c|^2 - r^2`` (outside it), or the world's spherical boundary
    ``beta = r^2 - |z - c|^2`` (inside it) with ``bound=True`` (Rimon & Koditschek)."""

    centre: tuple[float, ...]
    radius: float
    bound: bool = False

    def value(self, z: np.ndarray) -> float:
        d = np.asarray(z, dtype=float) - np.asarray(self.centre)
        v = float(d @ d) - self.radius**2
        return -v if self.bound else v

    def gradient(self, z: np.ndarray) -> np.ndarray:
        g = 2.0 * (np.asarray(z, dtype=float) - np.asarray(self.centre))
        return -g if self.bound else g


@dataclass
class BSplineObstacle:
    """``beta = exp(s(z))``, s a :class:`TensorBSpline`: the product of the localised obstacle functions
    ``exp(c_j B_j(z))`` (module docstring)."""

    spline: TensorBSpline

    def value(self, z: np.ndarray) -> float:
        return float(np.exp(self.spline.value_and_gradient(z)[0]))

    def gradient(self, z: np.ndarray) -> np.ndarray:
        s, g = self.spline.value_and_gradient(z)
        return np.exp(s) * g

    def log_gradient(self, z: np.ndarray) -> tuple[float, np.ndarray]:
        """``(s, grad s)``: the exponent and its gradient (beta's gradient is beta grad s)."""
        return self.spline.value_and_gradient(z)


# ----------------------------------------------------------------------------- the navigation function


class NavigationFunction:
    """Seed 003's eq. 9.9 for a goal and a product of obstacle functions.

    Args:
        goal: the goal configuration z_d.
        obstacles: the factors beta_i (an empty product is 1).
        k: the tuning exponent, an integer >= 2.
    """

    def __init__(self, goal: np.ndarray, obstacles: Sequence[ObstacleFunction] = (), k: int = 2) -> None:
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 2:
            raise ValueError(f"k={k!r} must be an integer >= 2 (eq. 9.9: k in N \\ {{0, 1}})")
        self.goal = np.asarray(goal, dtype=float)
        self.obstacles = list(obstacles)
        self.k = int(k)

    def beta(self, z: np.ndarray) -> tuple[float, np.ndarray]:
        """The aggregated obstacle function and its gradient (product rule)."""
        values = [b.value(z) for b in self.obstacles]
        grads = [b.gradient(z) for b in self.obstacles]
        beta = float(np.prod(values)) if values else 1.0
        g = np.zeros_like(self.goal)
        for i, gi in enumerate(grads):
            others = float(np.prod([v for j, v in enumerate(values) if j != i])) if len(values) > 1 else 1.0
            g = g + others * gi
        return beta, g

    def value(self, z: np.ndarray) -> float:
        """phi(z), eq. 9.9 (0 at the goal, 1 on every obstacle's boundary)."""
        e = np.asarray(z, dtype=float) - self.goal
        gamma = float(e @ e)
        beta, _ = self.beta(z)
        return gamma / (gamma**self.k + beta) ** (1.0 / self.k)

    def gradient(self, z: np.ndarray) -> np.ndarray:
        """grad phi = (gamma^k + beta)^(-1/k - 1) (beta grad gamma - (gamma / k) grad beta)."""
        e = np.asarray(z, dtype=float) - self.goal
        gamma = float(e @ e)
        beta, gbeta = self.beta(z)
        k = self.k
        return (gamma**k + beta) ** (-1.0 / k - 1.0) * (beta * 2.0 * e - (gamma / k) * gbeta)

    def velocity(self, z: np.ndarray, gain: float = 1.0) -> np.ndarray:
        """Eq. 9.8: ``u = -K_p grad phi``."""
        return -gain * self.gradient(z)


# ----------------------------------------------------------------------------- one object's model


@dataclass
class NFReachModel:
    """A learned reach model of one object (module docstring).

    Attributes:
        object_name: the object it was trained for.
        mean: (n_x,) mean of the demonstrations' actuated coordinates.
        components: (n_z, n_x) principal directions (rows, orthonormal).
        explained_variance_ratio: (n_z,) their share of the variance.
        spline: the learned exponent s of the B-spline obstacle function.
        k: eq. 9.9's exponent.
        gain: the rate (1/s) of the exponential approach near the goal (eq. 9.8's gain there).
        cruise_speed: the speed cap (synergy units per second) the demonstrations' mean speed sets.
        ramp_s: the smooth start of the speed cap (s).
        trained_box: (2, n_z) the synergy-space box of the training data (the "trained region").
        info: training facts (demonstrations, fit residual, convergence checks).
    """

    object_name: str
    mean: np.ndarray
    components: np.ndarray
    explained_variance_ratio: np.ndarray
    spline: TensorBSpline
    k: int = 2
    gain: float = 2.0
    cruise_speed: float = 1.0
    ramp_s: float = 0.4
    trained_box: np.ndarray | None = None
    info: dict | None = None
    #: the obstacle function moves with the goal: beta = exp(s(z - z_d)) (False: exp(s(z)))
    relative: bool = True

    @property
    def n_z(self) -> int:
        return len(self.components)

    def project(self, x: np.ndarray) -> np.ndarray:
        """Synergy coordinates z = P (x - mean) of configurations x (..., n_x)."""
        return (np.asarray(x, dtype=float) - self.mean) @ self.components.T

    def residual(self, x: np.ndarray) -> np.ndarray:
        """The part of x - mean outside the synergy space."""
        d = np.asarray(x, dtype=float) - self.mean
        return d - (d @ self.components.T) @ self.components

    def navigation_function(self, z_goal: np.ndarray) -> NavigationFunction:
        """Eq. 9.9 for a goal, as a :class:`NavigationFunction` (its obstacle moved with the goal if ``relative``)."""
        spline = self.spline
        if self.relative:
            spline = TensorBSpline(spline.lo + z_goal, spline.hi + z_goal, spline.n_basis, spline.coefficients)
        return NavigationFunction(z_goal, [BSplineObstacle(spline)], self.k)

    def flow(self, z: np.ndarray, z_goal: np.ndarray) -> np.ndarray:
        """Eq. 9.8 in the synergy space: ``-K_p grad phi`` with beta = exp(s) (closed form)."""
        e = np.asarray(z, dtype=float) - z_goal
        gamma = float(e @ e)
        s, gs = BSplineObstacle(self.spline).log_gradient(e if self.relative else z)
        beta, k = float(np.exp(s)), self.k
        grad = (gamma**k + beta) ** (-1.0 / k - 1.0) * beta * (2.0 * e - (gamma / k) * gs)
        return -self.gain * grad

    def velocity(
        self,
        x: np.ndarray,
        x_goal: np.ndarray,
        elapsed_s: float,
        joint_speed_limits: np.ndarray | None = None,
    ) -> np.ndarray:
        """The commanded rate of the actuated coordinates at x (rad/s): eq. 9.8 mapped back.

        Eq. 9.8's direction with a state-dependent positive gain: the synergy coordinates move along
        ``-grad phi`` at the speed ``min(cap(t), gain |z - z_d|)`` -- the cruise speed after a smooth
        start far from the goal (where phi's gradient flattens, phi -> 1), an exponential approach at
        rate ``gain`` (1/s) near it; the residual coordinates shrink at the same relative rate as
        ``|z - z_d|``. A positive scalar gain changes how fast the flow's paths are followed, not the
        paths (phi decreases along them), so eq. 9.9's convergence holds.
        """
        z, z_goal = self.project(x), self.project(x_goal)
        zdot = self.flow(z, z_goal)
        norm = float(np.linalg.norm(zdot))
        dist = float(np.linalg.norm(z - z_goal))
        cap = self.cruise_speed * float(np.sin(0.5 * np.pi * min(1.0, max(elapsed_s, 0.0) / self.ramp_s)) ** 2)
        cap = max(cap, 1e-3 * self.cruise_speed)
        speed = min(cap, self.gain * dist)
        zdot = zdot * (speed / norm) if norm > 1e-300 else np.zeros_like(z)
        rate = speed / dist if dist > 1e-9 else self.gain
        xdot = zdot @ self.components - rate * (self.residual(x) - self.residual(x_goal))
        if joint_speed_limits is not None:
            over = float(np.max(np.abs(xdot) / joint_speed_limits))
            if over > 1.0:
                xdot = xdot / over
        return xdot

    def phi(self, x: np.ndarray, x_goal: np.ndarray) -> float:
        """Eq. 9.9 at configuration x for the goal x_goal (synergy space)."""
        z, z_goal = self.project(x), self.project(x_goal)
        e = z - z_goal
        gamma = float(e @ e)
        s, _ = BSplineObstacle(self.spline).log_gradient(e if self.relative else z)
        return gamma / (gamma**self.k + float(np.exp(s))) ** (1.0 / self.k)

    def critical_radius(self) -> float:
        """No critical point of phi other than the goal lies closer to it than this (synergy units)."""
        return 2.0 * self.k / max(self.spline.gradient_bound(), 1e-12)

    def in_trained_region(self, x: np.ndarray, margin: float = 0.1) -> bool:
        """Whether configuration x projects into the training data's box (widened by ``margin`` of its size)."""
        if self.trained_box is None:
            return True
        z = self.project(x)
        lo, hi = self.trained_box
        pad = margin * (hi - lo)
        return bool(np.all(z >= lo - pad) and np.all(z <= hi + pad))

    # ------------------------------------------------------------------ storage
    def save(self, path: str | Path) -> None:
        np.savez_compressed(
            path,
            object_name=np.array(self.object_name),
            mean=self.mean,
            components=self.components,
            explained_variance_ratio=self.explained_variance_ratio,
            spline_lo=self.spline.lo,
            spline_hi=self.spline.hi,
            spline_n_basis=np.array(self.spline.n_basis),
            spline_coefficients=self.spline.coefficients,
            k=np.array(self.k),
            gain=np.array(self.gain),
            cruise_speed=np.array(self.cruise_speed),
            ramp_s=np.array(self.ramp_s),
            trained_box=self.trained_box if self.trained_box is not None else np.zeros((0,)),
            relative=np.array(self.relative),
            info=np.array(json.dumps(self.info or {})),
        )

    @classmethod
    def load(cls, path: str | Path) -> NFReachModel:
        with np.load(path, allow_pickle=False) as d:
            box = d["trained_box"]
            spline = TensorBSpline(d["spline_lo"], d["spline_hi"], int(d["spline_n_basis"]), d["spline_coefficients"])
            return cls(
                object_name=str(d["object_name"]),
                mean=d["mean"].copy(),
                components=d["components"].copy(),
                explained_variance_ratio=d["explained_variance_ratio"].copy(),
                spline=spline,
                k=int(d["k"]),
                gain=float(d["gain"]),
                cruise_speed=float(d["cruise_speed"]),
                ramp_s=float(d["ramp_s"]),
                trained_box=box.copy() if box.size else None,
                info=json.loads(str(d["info"])),
                relative=bool(d["relative"]),
            )


# ----------------------------------------------------------------------------- learning


def _second_differences(n: int, dim: int) -> np.ndarray:
    """Rows of second differences of an n^dim coefficient tensor along every axis (smoothness penalty)."""
    d2 = np.zeros((n - 2, n))
    for i in range(n - 2):
        d2[i, i : i + 3] = [1.0, -2.0, 1.0]
    blocks = []
    eye = np.eye(n)
    for axis in range(dim):
        mats = [d2 if a == axis else eye for a in range(dim)]
        m = mats[0]
        for nxt in mats[1:]:
            m = np.kron(m, nxt)
        blocks.append(m)
    return np.vstack(blocks)


def _clip_to_cone(u: np.ndarray, axis: np.ndarray, half_angle: float) -> np.ndarray:
    """Unit vectors u (n, d) turned, where needed, onto the cone of ``half_angle`` about unit ``axis`` (n, d)."""
    cos = np.sum(u * axis, axis=1)
    out = u.copy()
    bad = cos < np.cos(half_angle)
    if bad.any():
        perp = u[bad] - cos[bad, None] * axis[bad]
        norm = np.linalg.norm(perp, axis=1, keepdims=True)
        perp = np.where(norm > 1e-12, perp / np.maximum(norm, 1e-12), 0.0)
        out[bad] = np.cos(half_angle) * axis[bad] + np.sin(half_angle) * perp
    return out


def fit_nf_model(
    trajectories: Sequence[np.ndarray],
    object_name: str,
    n_components: int = 3,
    n_basis: int = 6,
    k: int = 2,
    smoothness: float = 1e-2,
    ridge: float = 1e-4,
    gain: float = 3.0,
    ramp_s: float = 0.4,
    durations_s: Sequence[float] | None = None,
    relative: bool = True,
    cone_rad: float = np.pi / 3,
) -> NFReachModel:
    """Learn one object's model from demonstrations (each an (n_t, n_x) trajectory ending at its goal).

    Args:
        trajectories: the demonstrations' actuated coordinates over time.
        object_name: the object.
        n_components: synergy dimensions (seed 003: 3).
        n_basis: B-spline basis functions per dimension.
        k: eq. 9.9's exponent.
        smoothness, ridge: the penalties of the least-squares fit (relative to its data term's scale).
        gain: the approach rate near the goal (1/s).
        ramp_s: the speed cap's smooth start.
        durations_s: the demonstrations' durations (for the cruise speed); default one sample per 0.04 s.
        relative: the obstacle function's argument is z - z_d (it moves with the goal) rather than z.
        cone_rad: demonstrated directions are clipped into this cone about the direction to the goal
            before fitting, so the learned flow always makes progress where it was fitted (at the cone's
            edge the learned repulsion equals the attraction).
    """
    if not trajectories:
        raise ValueError("no demonstrations to learn from")
    from dexgym.hands.synergy import fit_synergies

    data = np.concatenate([np.asarray(t, dtype=float) for t in trajectories])
    pca = fit_synergies(data)
    comps = pca.components[:n_components]
    mean = pca.mean
    zs = [(np.asarray(t, dtype=float) - mean) @ comps.T for t in trajectories]
    allz = np.concatenate(zs)
    arg = np.concatenate([z - z[-1] for z in zs]) if relative else allz
    lo, hi = arg.min(axis=0), arg.max(axis=0)
    pad = 0.15 * (hi - lo) + 1e-6
    spline = TensorBSpline(lo - pad, hi + pad, n_basis, np.zeros(n_basis**n_components))
    rows_a, rows_b = [], []
    lengths = []
    for z in zs:
        goal = z[-1]
        lengths.append(float(np.sum(np.linalg.norm(np.diff(z, axis=0), axis=1))))
        vel = np.gradient(z, axis=0)
        speed = np.linalg.norm(vel, axis=1)
        e = z - goal
        dist = np.linalg.norm(e, axis=1)
        keep = (speed > 0.05 * speed.max()) & (dist > 0.05 * dist.max())
        if not keep.any():
            continue
        u = vel[keep] / speed[keep, None]
        e, dist = e[keep], dist[keep]
        u = _clip_to_cone(u, -e / dist[:, None], cone_rad)
        _, grads = spline.design(e if relative else z[keep])  # (n, dim, n_c)
        gamma = dist**2
        rows_a.append((gamma / k)[:, None, None] * grads)
        rows_b.append(2.0 * e + 2.0 * dist[:, None] * u)
    a = np.concatenate(rows_a).reshape(-1, spline.coefficients.size)
    b = np.concatenate(rows_b).reshape(-1)
    scale = float(np.mean(np.sum(a * a, axis=1))) or 1.0
    d2 = _second_differences(n_basis, n_components)
    lhs = a.T @ a + scale * (smoothness * len(a) / len(d2)) * (d2.T @ d2) + scale * ridge * len(a) * np.eye(a.shape[1])
    coef = np.linalg.solve(lhs, a.T @ b)
    spline = TensorBSpline(spline.lo, spline.hi, n_basis, coef)
    residual = float(np.sqrt(np.mean((a @ coef - b) ** 2)) / max(np.sqrt(np.mean(b**2)), 1e-12))
    if durations_s is None:
        durations_s = [0.04 * (len(t) - 1) for t in trajectories]
    cruise = 1.3 * float(np.mean(np.asarray(lengths) / np.asarray(durations_s)))
    return NFReachModel(
        object_name=object_name,
        mean=mean,
        components=comps,
        explained_variance_ratio=pca.explained_variance_ratio[:n_components],
        spline=spline,
        k=int(k),
        gain=float(gain),
        cruise_speed=cruise,
        ramp_s=float(ramp_s),
        trained_box=np.stack([allz.min(axis=0), allz.max(axis=0)]),
        relative=bool(relative),
        info={
            "demonstrations": len(trajectories),
            "samples": int(len(data)),
            "fit_relative_residual": residual,
            "explained_variance_3": float(np.sum(pca.explained_variance_ratio[:n_components])),
        },
    )


def integrate_reach(
    model: NFReachModel,
    x0: np.ndarray,
    x_goal: np.ndarray,
    dt_s: float = 0.04,
    max_s: float = 8.0,
    tol: float = 0.01,
    joint_speed_limits: np.ndarray | None = None,
) -> tuple[np.ndarray, bool]:
    """The model's path from x0 (explicit Euler at the control period): (n, n_x) and whether it converged
    (every coordinate within ``tol`` of the goal)."""
    x = np.asarray(x0, dtype=float).copy()
    path = [x.copy()]
    for step in range(int(round(max_s / dt_s))):
        x = x + dt_s * model.velocity(x, x_goal, step * dt_s, joint_speed_limits)
        path.append(x.copy())
        if np.max(np.abs(x - x_goal)) < tol:
            return np.array(path), True
    return np.array(path), False
