"""Coulomb friction cones: linearised pyramids (seed 002, eqs. 2.21-2.23) and the exact cone.

Contact-frame force ordering is ``(f_n, f_t1, f_t2)`` (as :class:`dexgym.scene.ContactSet`).
The exact cone is ``sqrt(f_t1^2 + f_t2^2) <= mu f_n`` (eq. 2.21; seed 000 sec. III).

The pyramid of ``n_g`` edges has generators ``s_j = [1, mu cos(2 pi j / n_g), mu sin(2 pi j / n_g)]``,
``j = 1..n_g`` (eqs. 2.22-2.23): it is *inscribed* in the exact cone (an inner approximation), and
one edge (``j = n_g``) lies along ``+t1``. Its faces, between consecutive edges, are the
half-spaces ``cos(phi_j) f_t1 + sin(phi_j) f_t2 <= mu cos(pi / n_g) f_n`` with
``phi_j = 2 pi j / n_g + pi / n_g``; a tangential load along an edge needs ``f_n = |f_t| / mu``,
one midway between two edges ``f_n = |f_t| / (mu cos(pi / n_g))``.
"""

from __future__ import annotations

import numpy as np

from dexgym.grasp._checks import as_array, friction_coefficients, positive_int


def pyramid_edges(mu: float, n_edges: int = 8) -> np.ndarray:
    """Edge generators ``s_j`` (n_edges, 3) of the linearised cone (seed 002, eq. 2.23).

    Any force in the pyramid is ``f = sum_j alpha_j s_j`` with ``alpha_j >= 0`` (eq. 2.22).
    """
    mu = float(friction_coefficients(mu, 1)[0])
    n_edges = positive_int("n_edges", n_edges, minimum=3)
    theta = 2.0 * np.pi * np.arange(1, n_edges + 1) / n_edges
    return np.stack([np.ones(n_edges), mu * np.cos(theta), mu * np.sin(theta)], axis=1)


def pyramid_halfspaces(mu: float, n_edges: int = 8, normalize: bool = False) -> np.ndarray:
    """Face inequalities ``A f <= 0`` (n_edges, 3) of the pyramid with edges :func:`pyramid_edges`.

    Row j is ``[-mu cos(pi / n_g), cos(phi_j), sin(phi_j)]``, ``phi_j = 2 pi j / n_g + pi / n_g``:
    the face between edges j and j + 1. For ``mu > 0`` the faces imply ``f_n >= 0``; for
    ``mu = 0`` they only force ``f_t = 0`` and ``f_n >= 0`` must be imposed separately.

    Args:
        mu: friction coefficient (>= 0).
        n_edges: number of pyramid edges (>= 3).
        normalize: scale each row to unit norm, so ``-A f`` is the distance (N) of ``f`` to each face.
    """
    mu = float(friction_coefficients(mu, 1)[0])
    n_edges = positive_int("n_edges", n_edges, minimum=3)
    phi = 2.0 * np.pi * np.arange(1, n_edges + 1) / n_edges + np.pi / n_edges
    a = np.stack([np.full(n_edges, -mu * np.cos(np.pi / n_edges)), np.cos(phi), np.sin(phi)], axis=1)
    if normalize:
        a /= np.linalg.norm(a, axis=1, keepdims=True)
    return a


def stacked_pyramid_halfspaces(mu: np.ndarray, n_edges: int = 8, normalize: bool = False) -> np.ndarray:
    """:func:`pyramid_halfspaces` of every contact at once: (n, n_edges, 3) for (n,) ``mu`` (validated)."""
    mu = np.atleast_1d(np.asarray(mu, dtype=float))
    mu = friction_coefficients(mu, len(mu))
    n_edges = positive_int("n_edges", n_edges, minimum=3)
    phi = 2.0 * np.pi * np.arange(1, n_edges + 1) / n_edges + np.pi / n_edges
    out = np.empty((len(mu), n_edges, 3))
    out[:, :, 0] = (-np.cos(np.pi / n_edges) * mu)[:, None]
    out[:, :, 1] = np.cos(phi)
    out[:, :, 2] = np.sin(phi)
    if normalize:
        out /= np.sqrt(1.0 + out[:, :, :1] ** 2)
    return out


def block_pyramid_halfspaces(mu: np.ndarray, n_edges: int = 8, normalize: bool = False) -> np.ndarray:
    """Block-diagonal pyramid inequalities ``A f <= 0`` (n n_g x 3n) for stacked contact forces."""
    mu = np.atleast_1d(np.asarray(mu, dtype=float))
    mu = friction_coefficients(mu, len(mu))
    n = len(mu)
    out = np.zeros((n * n_edges, 3 * n))
    for i, m in enumerate(mu):
        out[i * n_edges : (i + 1) * n_edges, 3 * i : 3 * i + 3] = pyramid_halfspaces(m, n_edges, normalize)
    return out


def in_pyramid(forces: np.ndarray, mu: float | np.ndarray, n_edges: int = 8, tol: float = 0.0) -> np.ndarray:
    """Whether each contact force (n, 3) lies in its pyramid (faces and ``f_n >= 0``, within ``tol`` N)."""
    f = as_array("forces", forces, (None, 3))
    mu = friction_coefficients(mu, len(f))
    out = np.empty(len(f), dtype=bool)
    for i, (fi, m) in enumerate(zip(f, mu, strict=True)):
        out[i] = fi[0] >= -tol and bool(np.all(pyramid_halfspaces(m, n_edges, normalize=True) @ fi <= tol))
    return out


def cone_margins(forces: np.ndarray, mu: float | np.ndarray) -> np.ndarray:
    """Per-contact friction margin ``mu f_n - |f_t|`` (N), positive strictly inside the exact cone."""
    f = as_array("forces", forces, (None, 3))
    mu = friction_coefficients(mu, len(f))
    return mu * f[:, 0] - np.hypot(f[:, 1], f[:, 2])


def in_cone(forces: np.ndarray, mu: float | np.ndarray, tol: float = 0.0) -> np.ndarray:
    """Exact cone test ``sqrt(f_t1^2 + f_t2^2) <= mu f_n`` (and ``f_n >= 0``) per contact, within ``tol`` N."""
    f = as_array("forces", forces, (None, 3))
    return (cone_margins(f, mu) >= -tol) & (f[:, 0] >= -tol)


def friction_margin(forces: np.ndarray, mu: float | np.ndarray) -> float:
    """Grasp friction margin ``min_i (mu_i f_n,i - |f_t,i|)`` (N); ``inf`` without contacts.

    Negative means at least one contact force lies outside its cone (the contact slips or
    its solver force is infeasible for Coulomb friction).
    """
    m = cone_margins(forces, mu)
    return float(m.min()) if m.size else float("inf")
