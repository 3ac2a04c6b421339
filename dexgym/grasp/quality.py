"""Grasp quality measures: Ferrari-Canny epsilon, Q distance (seed 003), manipulability and joint range (seed 002),
force transmission ratio and compatibility index (seed 003).

**Primitive wrenches and the torque scale.** The wrench of contact i's pyramid edge j (unit normal
component, :func:`dexgym.grasp.friction.pyramid_edges`) is ``w_ij = [G_i s_j]`` with its moment
divided by a characteristic length ``L`` (m): ``w_ij = (f, m / L)``, so every component is in
newtons and the measures do not change with the length unit. ``L`` is explicit everywhere
(``torque_scale_m``); a common choice is the object's radius or the largest contact lever arm.
A frictionless contact (``mu = 0``) contributes its single normal wrench.

**Ferrari-Canny epsilon** (L1 metric): the radius of the largest origin-centred ball inside the
convex hull of the primitive wrenches, i.e. the weakest wrench the grasp resists with unit total
normal force ``sum f_n <= 1``. Computed from the qhull facets (``scipy.spatial.ConvexHull``, option
``QJ``):
``eps = min_k -offset_k`` over facets ``normal_k . x + offset_k <= 0`` when the origin is inside, else 0.
A hull of dimension < 6 (rank-deficient wrenches, e.g. two hard-finger contacts) gives 0.
"""

from __future__ import annotations

import numpy as np
import scipy.optimize
from scipy.spatial import ConvexHull, QhullError

from dexgym.grasp._checks import as_array, friction_coefficients, positive_float, positive_int
from dexgym.grasp.friction import pyramid_edges

#: relative tolerance of the rank test on the primitive wrenches
_RANK_RTOL = 1e-9


def primitive_wrenches(
    G: np.ndarray, mu: float | np.ndarray, n_edges: int = 8, torque_scale_m: float = 1.0
) -> np.ndarray:
    """Primitive contact wrenches ``(f, m / L)`` (k, 6) of the pyramid edges of every contact.

    Args:
        G: (6, 3n) hard-finger grasp matrix.
        mu: friction coefficient(s), scalar or (n,), >= 0.
        n_edges: pyramid edges per contact (a frictionless contact gives one wrench).
        torque_scale_m: characteristic length ``L`` (m) dividing the moments.

    Returns:
        (k, 6), contact by contact, edge ``j = 1..n_edges`` within a contact.
    """
    g = as_array("G", G, (6, None))
    n = g.shape[1] // 3
    if g.shape[1] != 3 * n:
        raise ValueError(f"G must have 3 columns per contact, got shape {g.shape}")
    mu = friction_coefficients(mu, n)
    length = positive_float("torque_scale_m", torque_scale_m)
    n_edges = positive_int("n_edges", n_edges, minimum=3)
    return _primitive_wrenches(g, mu, n_edges, length)


def _primitive_wrenches(g: np.ndarray, mu: np.ndarray, n_edges: int, length: float) -> np.ndarray:
    """:func:`primitive_wrenches` on validated arguments (``mu`` an (n,) array)."""
    n = len(mu)
    theta = 2.0 * np.pi * np.arange(1, n_edges + 1) / n_edges
    edges_t = np.empty((n, 3, n_edges))  # pyramid_edges of every contact, transposed
    edges_t[:, 0] = 1.0
    edges_t[:, 1] = mu[:, None] * np.cos(theta)
    edges_t[:, 2] = mu[:, None] * np.sin(theta)
    blocks = g.reshape(6, n, 3).transpose(1, 0, 2)  # (n, 6, 3): G_i
    w = np.transpose(blocks @ edges_t, (0, 2, 1))  # (n, n_edges, 6)
    w[:, :, 3:] /= length
    if np.all(mu > 0):
        return w.reshape(-1, 6)
    keep = np.ones((n, n_edges), dtype=bool)
    keep[mu == 0, 1:] = False  # a frictionless contact: one (normal) wrench
    return w[keep]


def _hull(wrenches: np.ndarray) -> ConvexHull | None:
    """qhull of full-dimensional wrench sets, None if degenerate (rank < dimension)."""
    w = np.asarray(wrenches, dtype=float)
    dim = w.shape[1]
    if len(w) <= dim:
        return None
    centred = w - w.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    if s[0] == 0 or np.sum(s > _RANK_RTOL * s[0]) < dim:
        return None
    try:
        # QJ (joggled input) instead of the default exact merging: about twice as fast on these
        # sets (2.8 vs 6.1 ms for 40 wrenches here); the joggle moves points by ~1e-11 relative,
        # so epsilon moves by no more (epsilon is 1-Lipschitz in the points).
        return ConvexHull(w, qhull_options="QJ")
    except QhullError:
        return None


def ferrari_canny_epsilon(wrenches: np.ndarray) -> float:
    """Radius of the largest origin-centred ball in the convex hull of ``wrenches`` (k, d); 0 if none fits.

    Degenerate (rank-deficient) wrench sets and hulls that do not contain the origin strictly
    inside give 0.
    """
    w = as_array("wrenches", wrenches, (None, None))
    hull = _hull(w)
    if hull is None:
        return 0.0
    return max(0.0, float((-hull.equations[:, -1]).min()))


def grasp_epsilon(G: np.ndarray, mu: float | np.ndarray, n_edges: int = 8, torque_scale_m: float = 1.0) -> float:
    """Ferrari-Canny epsilon of a grasp: :func:`ferrari_canny_epsilon` of its :func:`primitive_wrenches`."""
    return ferrari_canny_epsilon(primitive_wrenches(G, mu, n_edges, torque_scale_m))


def q_distance(wrenches: np.ndarray, task_vertices: np.ndarray | None = None) -> float:
    """Signed Q distance ``d_Q(0, co(W))`` of seed 003 (eq. 9.10; Zhu and Wang's Q distance).

    ``Q`` is a convex polytope containing the origin in its interior, given by its vertices (a task
    wrench set; default the cross-polytope ``conv{+-e_k}``, the wrench-space L1 unit ball). With
    ``W = co(wrenches)``:

    * origin strictly inside ``W``: ``d_Q = -max{s >= 0 : s Q ⊆ W}`` (< 0, the penetration depth,
      seed 003's ``d_Q^-``; force closure iff negative). From the hull facets ``a_k . x <= b_k``:
      ``s* = min_k b_k / h_Q(a_k)``, ``h_Q`` the support function of ``Q`` (max over its vertices).
    * otherwise: ``d_Q = min{s >= 0 : s Q ∩ W != ∅}`` (>= 0), an LP in the convex weights of both
      polytopes. For ``Q`` the Euclidean unit ball these are (minus) the Ferrari-Canny epsilon and
      the Euclidean distance; with a polytope ``Q`` they are its gauge.

    Args:
        wrenches: (k, d) points spanning ``W`` (e.g. :func:`primitive_wrenches`).
        task_vertices: (v, d) vertices of ``Q``; it must contain the origin in its interior.
    """
    w = as_array("wrenches", wrenches, (None, None))
    d = w.shape[1]
    q = (
        np.vstack([np.eye(d), -np.eye(d)])
        if task_vertices is None
        else as_array("task_vertices", task_vertices, (None, d))
    )
    if _hull(q) is None or ferrari_canny_epsilon(q) <= 0:
        raise ValueError("task_vertices must span a polytope with the origin strictly inside")
    hull = _hull(w)
    if hull is not None:
        b = -hull.equations[:, -1]
        if np.all(b > 0):
            support = (hull.equations[:, :-1] @ q.T).max(axis=1)
            return -float((b / support).min())
    # Outside (or degenerate): min s  s.t.  sum_j alpha_j w_j = sum_v beta_v q_v, sum alpha = 1, sum beta = s.
    k, v = len(w), len(q)
    c = np.r_[np.zeros(k), np.ones(v)]
    a_eq = np.zeros((d + 1, k + v))
    a_eq[:d, :k], a_eq[:d, k:] = w.T, -q.T
    a_eq[d, :k] = 1.0
    res = scipy.optimize.linprog(c, A_eq=a_eq, b_eq=np.r_[np.zeros(d), 1.0], bounds=(0, None))
    if res.status != 0:
        raise RuntimeError(f"Q-distance LP failed: {res.message}")
    return float(res.fun)


def manipulability(J: np.ndarray) -> float:
    """``M(q) = sqrt(det(J J^T))`` (seed 002, eq. 4.6); 0 when ``J J^T`` is singular (more rows than rank)."""
    j = as_array("J", J, (None, None))
    det = np.linalg.det(j @ j.T)
    return float(np.sqrt(det)) if det > 0 else 0.0


def joint_range_index(q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray) -> float:
    """``Q(q) = sum_i ((q_i - qbar_i) / (q_max,i - q_min,i))^2`` (seed 002, eq. 4.7), ``qbar`` the mid-range."""
    qv = as_array("q", q, (None,))
    lo = as_array("q_min", q_min, qv.shape)
    hi = as_array("q_max", q_max, qv.shape)
    if np.any(hi <= lo):
        raise ValueError(f"q_max must exceed q_min for every joint, got ranges {np.stack([lo, hi], 1).tolist()}")
    return float(np.sum(((qv - 0.5 * (lo + hi)) / (hi - lo)) ** 2))


def transmission_ratios(J_finger: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Force transmission ratios ``r_k = [u_k^T (J_i J_i^T) u_k]^(-1/2)`` (seed 003, section 9.4.2).

    Args:
        J_finger: (3, n_q) Jacobian of one finger's contact point (in the frame of ``directions``).
        directions: (l, 3) desired force directions ``u_k`` (normalised here).

    Returns:
        (l,) ratios (force per unit joint torque, N / (N m)); ``inf`` along a direction the finger
        resists without torque (``u_k`` in ``N(J_i^T)``, a singular posture).
    """
    j = as_array("J_finger", J_finger, (3, None))
    u = as_array("directions", directions, (None, 3))
    norms = np.linalg.norm(u, axis=1)
    if np.any(norms == 0):
        raise ValueError("directions must be non-zero vectors")
    u = u / norms[:, None]
    quad = np.einsum("ki,ij,kj->k", u, j @ j.T, u)
    with np.errstate(divide="ignore"):
        return np.where(quad > 0, 1.0 / np.sqrt(np.maximum(quad, 1e-300)), np.inf)


def compatibility_index(
    J_fingers: list[np.ndarray] | np.ndarray,
    mu: float | np.ndarray,
    n_edges: int = 8,
    weights: np.ndarray | None = None,
    directions: list[np.ndarray] | None = None,
) -> float:
    """Compatibility index ``c = sum_i w_i sum_k [u_k^T J_i J_i^T u_k]^(-1)`` (seed 003, section 9.4.2).

    The directions ``u_k`` default, as in seed 003, to the unit vectors of the contact's pyramid
    edges, so ``J_i`` must be the contact's Jacobian in its contact frame (rows (n, t1, t2)).

    Args:
        J_fingers: per contact a (3, n_q) contact-frame Jacobian (or an (n, 3, n_q) array).
        mu: friction coefficient(s), scalar or (n,).
        n_edges: pyramid edges (the number of directions per contact).
        weights: (n,) finger weights ``w_fi`` (default 1).
        directions: optional per-contact (l, 3) direction arrays overriding the pyramid edges.
    """
    js = [as_array(f"J_fingers[{i}]", j, (3, None)) for i, j in enumerate(J_fingers)]
    n = len(js)
    mu = friction_coefficients(mu, n)
    w = np.ones(n) if weights is None else as_array("weights", weights, (n,))
    total = 0.0
    for i, j in enumerate(js):
        u = directions[i] if directions is not None else pyramid_edges(float(mu[i]), n_edges)
        total += w[i] * float(np.sum(transmission_ratios(j, u) ** 2))
    return total
