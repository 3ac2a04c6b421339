"""Cubic B-splines for the learned obstacle functions of :mod:`dexgym.planner.navigation` (seed 003, section 9.3.3).

* :func:`clamped_knots` -- a clamped uniform knot vector;
* :func:`bspline_basis` -- every basis function and its derivative at many points (Cox-de Boor, vectorised:
  the fit's design matrix);
* :func:`basis_at` -- the ``degree + 1`` non-zero basis functions at one point (The NURBS Book, A2.2-A2.3:
  the control loop's path);
* :class:`TensorBSpline` -- ``s(z) = sum_j c_j prod_d B_{j_d}(z_d)`` on a box, its gradient and a bound of it.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def clamped_knots(lo: float, hi: float, n_basis: int, degree: int = 3) -> np.ndarray:
    """A clamped uniform knot vector on [lo, hi] for ``n_basis`` B-splines of ``degree``."""
    if n_basis < degree + 1:
        raise ValueError(f"n_basis={n_basis} must be at least degree + 1 = {degree + 1}")
    inner = np.linspace(lo, hi, n_basis - degree + 1)
    return np.concatenate([np.full(degree, lo), inner, np.full(degree, hi)])


def bspline_basis(x: np.ndarray, knots: np.ndarray, degree: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Values and first derivatives of every B-spline basis function at the points ``x`` (Cox-de Boor).

    Args:
        x: (n,) points inside [knots[0], knots[-1]] (clipped there).
        knots: the knot vector (non-decreasing), ``len = n_basis + degree + 1``.

    Returns:
        ``(B, dB)``, each (n, n_basis).
    """
    t = np.asarray(knots, dtype=float)
    x = np.clip(np.asarray(x, dtype=float), t[0], t[-1])
    n_basis = len(t) - degree - 1
    # degree 0: indicator of [t_i, t_{i+1}), the last non-empty span closed on the right
    b = ((x[:, None] >= t[None, :-1]) & (x[:, None] < t[None, 1:])).astype(float)
    last = np.nonzero(t[1:] > t[:-1])[0][-1]
    b[x >= t[-1], :] = 0.0
    b[x >= t[-1], last] = 1.0
    db = np.zeros_like(b)
    for p in range(1, degree + 1):
        n = len(t) - p - 1
        left_den = t[p : p + n] - t[:n]
        right_den = t[p + 1 : p + 1 + n] - t[1 : 1 + n]
        with np.errstate(divide="ignore", invalid="ignore"):
            left = np.where(left_den > 0, (x[:, None] - t[None, :n]) / left_den, 0.0)
            right = np.where(right_den > 0, (t[None, p + 1 : p + 1 + n] - x[:, None]) / right_den, 0.0)
            dl = np.where(left_den > 0, p / left_den, 0.0)
            dr = np.where(right_den > 0, p / right_den, 0.0)
        if p == degree:  # derivative of the degree-p functions from the degree p-1 ones
            db = dl * b[:, :n] - dr * b[:, 1 : n + 1]
        b = left * b[:, :n] + right * b[:, 1 : n + 1]
    assert b.shape[1] == n_basis
    return b, db


def _outer(factors: list[np.ndarray]) -> np.ndarray:
    out = factors[0]
    for f in factors[1:]:
        out = np.multiply.outer(out, f)
    return out


def basis_at(x: float, knots: Sequence[float], degree: int = 3) -> tuple[int, list[float], list[float]]:
    """The ``degree + 1`` non-zero B-splines at one point and their derivatives (The NURBS Book, A2.2-A2.3).

    Returns ``(first, values, derivatives)``: basis functions ``first .. first + degree`` are the non-zero ones.
    """
    t = knots
    n = len(t) - degree - 1
    x = min(max(float(x), t[degree]), t[n])
    span = bisect.bisect_right(t, x) - 1
    span = min(max(span, degree), n - 1)
    p = degree
    ndu = [[0.0] * (p + 1) for _ in range(p + 1)]
    ndu[0][0] = 1.0
    left, right = [0.0] * (p + 1), [0.0] * (p + 1)
    for j in range(1, p + 1):
        left[j] = x - t[span + 1 - j]
        right[j] = t[span + j] - x
        saved = 0.0
        for r in range(j):
            ndu[j][r] = right[r + 1] + left[j - r]  # lower triangle: knot differences
            temp = ndu[r][j - 1] / ndu[j][r]
            ndu[r][j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j][j] = saved
    values = [ndu[r][p] for r in range(p + 1)]
    # first derivative: p (N_{r,p-1} / (t_{r+p} - t_r) - N_{r+1,p-1} / (t_{r+p+1} - t_{r+1}))
    ders = []
    for r in range(p + 1):
        d = 0.0
        if r >= 1:
            d += ndu[r - 1][p - 1] / ndu[p][r - 1]
        if r <= p - 1:
            d -= ndu[r][p - 1] / ndu[p][r]
        ders.append(p * d)
    return span - p, values, ders


@dataclass
class TensorBSpline:
    """``s(z) = sum_j c_j prod_d B_{j_d}(z_d)``: a tensor-product B-spline on the box [lo, hi] (clamped outside).

    Attributes:
        lo, hi: (dim,) the box.
        n_basis: basis functions per dimension.
        coefficients: (n_basis ** dim,) in C order over (j_1, ..., j_dim).
        degree: spline degree (3: cubic).
    """

    lo: np.ndarray
    hi: np.ndarray
    n_basis: int
    coefficients: np.ndarray
    degree: int = 3

    def __post_init__(self) -> None:
        self.lo, self.hi = np.asarray(self.lo, dtype=float), np.asarray(self.hi, dtype=float)
        self.coefficients = np.asarray(self.coefficients, dtype=float)
        if self.coefficients.size != self.n_basis**self.dim:
            raise ValueError(f"coefficients must have n_basis ** dim = {self.n_basis**self.dim} entries")
        self.knots = [clamped_knots(a, b, self.n_basis, self.degree) for a, b in zip(self.lo, self.hi, strict=True)]
        self._coef_tensor = self.coefficients.reshape((self.n_basis,) * self.dim)
        self._knot_lists = [k.tolist() for k in self.knots]

    @property
    def dim(self) -> int:
        return len(self.lo)

    def design(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Basis rows at points ``z`` (n, dim): values (n, n_c) and gradients (n, dim, n_c)."""
        z = np.atleast_2d(np.asarray(z, dtype=float))
        inside = (z >= self.lo) & (z <= self.hi)  # clamped coordinates have no gradient
        vals, ders = zip(*(bspline_basis(z[:, d], self.knots[d], self.degree) for d in range(self.dim)), strict=True)
        n = len(z)
        value = np.ones((n, 1))
        for d in range(self.dim):
            value = (value[:, :, None] * vals[d][:, None, :]).reshape(n, -1)
        grads = []
        for g in range(self.dim):
            row = np.ones((n, 1))
            for d in range(self.dim):
                f = ders[d] * inside[:, d : d + 1] if d == g else vals[d]
                row = (row[:, :, None] * f[:, None, :]).reshape(n, -1)
            grads.append(row)
        return value, np.stack(grads, axis=1)

    def value_and_gradient(self, z: np.ndarray) -> tuple[float, np.ndarray]:
        """``(s, grad s)`` at one point: only the (degree + 1)^dim non-zero basis products (the control loop's path)."""
        z = np.asarray(z, dtype=float)
        first, vals, ders = [], [], []
        for d in range(self.dim):
            f, v, dv = basis_at(z[d], self._knot_lists[d], self.degree)
            first.append(f)
            vals.append(np.array(v))
            ders.append(np.array(dv) if self.lo[d] <= z[d] <= self.hi[d] else np.zeros(self.degree + 1))
        block = self._coef_tensor[tuple(slice(f, f + self.degree + 1) for f in first)].ravel()
        value = float(_outer(vals).ravel() @ block)
        grad = np.array(
            [
                float(_outer([ders[d] if d == g else vals[d] for d in range(self.dim)]).ravel() @ block)
                for g in range(self.dim)
            ]
        )
        return value, grad

    def __call__(self, z: np.ndarray) -> np.ndarray:
        return self.design(z)[0] @ self.coefficients

    def gradient(self, z: np.ndarray) -> np.ndarray:
        """(n, dim) gradients at the points ``z``."""
        return self.design(z)[1] @ self.coefficients

    def gradient_bound(self) -> float:
        """An upper bound of |grad s| over the box: from the derivative splines' coefficients.

        The derivative of a degree-p spline along one axis is a degree p-1 spline with coefficients
        ``p (c_{j+1} - c_j) / (t_{j+p+1} - t_{j+1})``; a spline never exceeds its largest coefficient.
        """
        c = self.coefficients.reshape((self.n_basis,) * self.dim)
        bound = 0.0
        for d in range(self.dim):
            t = self.knots[d]
            p = self.degree
            span = t[p + 1 : p + self.n_basis] - t[1 : self.n_basis]
            diff = np.diff(c, axis=d)
            shape = [1] * self.dim
            shape[d] = -1
            bound += float(np.max(np.abs(p * diff / span.reshape(shape)))) ** 2
        return float(np.sqrt(bound))
