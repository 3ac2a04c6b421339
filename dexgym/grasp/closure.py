"""Force closure (seed 002, section 2.9): rank G = 6, N(G) ∩ N(J^T) = 0, and an internal force in int(F).

A grasp has force closure iff (seed 002, eq. 2.30 and after)

1. ``rank(G) = 6``;
2. ``N(G) ∩ N(J^T) = 0`` -- every internal force can be produced by the joints (checked only
   when a hand Jacobian is given; without it the test is *frictional form closure*);
3. some ``lambda`` with ``G lambda = 0`` lies in the interior of the composite friction cone.

Condition 3 is decided by a small QP (pyramids: DAQP) or SOCP (exact cones: Clarabel), not by
sampling. The cone-interior distances ``d_ij`` are homogeneous in ``lambda``, so an internal force
strictly inside the cones exists iff this problem is feasible::

    min 1/2 |lambda|^2  s.t.  G lambda = 0,  d_ij(lambda_i) >= 1  for every face j of every cone i

where ``d_ij`` is the Euclidean distance of ``lambda_i`` to face j (normalised pyramid faces) or,
for the exact cone, ``(mu lambda_n - |lambda_t|) / sqrt(1 + mu^2)``, the distance to the cone's
surface (N). Its solution ``lambda*`` gives the reported ``margin = 1 / |lambda*|``
``= max {min_ij d_ij(lambda) : G lambda = 0, |lambda| = 1}``: how deep inside the cones a unit-norm
internal force can be (0 when infeasible). A contact with ``mu = 0`` is a frictionless point
contact: only its normal column enters ``G`` (its rank included), ``lambda_t = 0`` and its distance
is ``lambda_n``. The equality is imposed through an
orthonormal basis of the row space of ``G`` (its SVD, needed for the rank anyway), which drops
dependent rows (rank G < 6) and balances force and moment units. The linearised pyramid is
inscribed in the cone, so pyramid force closure implies exact-cone force closure.

A DAQP answer is certified: a solution by its primal feasibility (checked on the solver's
buffers); infeasibility by DAQP's exit flag. Any other exit (iteration limit, setup failure) is
re-solved with Clarabel.
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from dexgym.grasp._checks import as_array, friction_coefficients, positive_int
from dexgym.grasp._conic import BufferedConic
from dexgym.grasp.friction import pyramid_halfspaces

#: relative singular-value threshold for ranks (of G and of J^T E)
RANK_RTOL = 1e-9
#: margins at or below this count as "not strictly inside" (unitless, see the module docstring)
MARGIN_TOL = 1e-9


@dataclass
class ForceClosureResult:
    """Outcome of :func:`force_closure`.

    Attributes:
        force_closure: all three conditions hold (condition 2 only if ``J`` was given).
        rank_g: rank of the grasp matrix.
        internal_controllable: ``N(G) ∩ N(J^T) = 0``; None when no ``J`` was given.
        margin: ``1 / |lambda*|`` (> 0: an internal force strictly inside the cones; 0: none).
        internal_force: (n, 3) ``lambda*`` (contact frames, N, every cone distance >= 1 N), or None.
        status: ``optimal`` (condition 3 holds), ``infeasible`` (it does not) or the solver's word.
        solver: ``daqp`` or ``clarabel``.
    """

    force_closure: bool
    rank_g: int
    internal_controllable: bool | None
    margin: float
    internal_force: np.ndarray | None
    status: str
    solver: str


def matrix_rank(a: np.ndarray, rtol: float = RANK_RTOL) -> int:
    """Rank by singular values above ``rtol * sigma_max``."""
    if a.size == 0:
        return 0
    s = np.linalg.svd(a, compute_uv=False)
    return int(np.sum(s > rtol * max(float(s[0]), 1e-300)))


def _row_space(a: np.ndarray, rtol: float = RANK_RTOL, full: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """``(orthonormal basis of the row space (r, n), of the null space (n, n - r) or None)`` from one SVD."""
    if not full:
        _, s, vt = np.linalg.svd(a, full_matrices=False)
        rank = int(np.sum(s > rtol * max(float(s[0]) if s.size else 0.0, 1e-300)))
        return vt[:rank], None
    _, s, vt = np.linalg.svd(a)
    rank = int(np.sum(s > rtol * max(float(s[0]) if s.size else 0.0, 1e-300)))
    return vt[:rank], vt[rank:].T


def null_space(a: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """Orthonormal basis (columns) of N(a)."""
    return _row_space(a, rtol)[1]


def internal_forces_controllable(G: np.ndarray, J: np.ndarray) -> bool:
    """``N(G) ∩ N(J^T) = 0`` (seed 002, section 2.7): ``J^T E`` has full column rank, E a basis of N(G)."""
    g = as_array("G", G, (6, None))
    j = as_array("J", J, (g.shape[1], None))
    e = null_space(g)
    if e.shape[1] == 0:
        return True
    return matrix_rank(j.T @ e) == e.shape[1]


class ForceClosureQP:
    """The pyramid QP of condition 3 for a fixed ``(n_contacts, n_edges)``, on DAQP via a buffered CasADi conic.

    Rows: 6 equality rows (an orthonormal basis of the row space of G, zero-padded when rank < 6),
    then ``n_edges`` face rows per contact (normalised faces ``a . lambda_i <= -1``; a frictionless
    contact has one row ``-lambda_n <= -1`` and ``n_edges - 1`` empty rows ``0 <= 0``, and its
    tangential columns of G must be zero).
    """

    def __init__(self, n_contacts: int, n_edges: int = 8) -> None:
        self.n = positive_int("n_contacts", n_contacts)
        self.ng = positive_int("n_edges", n_edges, minimum=3)
        n, ng = self.n, self.ng
        nx, m = 3 * n, 6 + n * ng
        pattern = np.zeros((m, nx), dtype=bool)
        pattern[:6] = True
        for i in range(n):
            pattern[6 + i * ng : 6 + (i + 1) * ng, 3 * i : 3 * i + 3] = True
        self._qp = BufferedConic(nx, m, "daqp", {}, a_pattern=pattern)
        qp = self._qp
        qp.h[:] = np.eye(nx)
        qp.lba[6:] = -np.inf
        qp.lbx[0::3] = 0.0
        self._mu_key: bytes | None = None

    def _write_cones(self, mu: np.ndarray) -> None:
        key = mu.tobytes()
        if key == self._mu_key:
            return
        ng, qp = self.ng, self._qp
        for i, m in enumerate(mu):
            cols = slice(6 + i * ng, 6 + (i + 1) * ng)
            qp.a[3 * i : 3 * i + 3, cols] = 0.0
            if m > 0:
                qp.a[3 * i : 3 * i + 3, cols] = pyramid_halfspaces(float(m), ng, normalize=True).T
                qp.uba[cols] = -1.0
            else:  # frictionless: -lambda_n <= -1 and the other rows 0 <= 0; lambda_t appears in no row
                # (its columns of G are zeroed), so the minimum norm sets it to 0 -- fixing it by
                # bounds would over-determine DAQP's equality set.
                qp.a[3 * i, 6 + i * ng] = -1.0
                qp.uba[cols] = 0.0
                qp.uba[6 + i * ng] = -1.0
        self._mu_key = key

    def solve(self, row_space: np.ndarray, mu: np.ndarray) -> tuple[float, np.ndarray | None, str, str]:
        """``(margin, lambda* (n, 3), status, solver)`` for an orthonormal row basis (r, 3n) of G and (n,) ``mu``."""
        n, qp = self.n, self._qp
        self._write_cones(mu)
        r = row_space.shape[0]
        qp.a[:, :r] = row_space.T
        qp.a[:, r:6] = 0.0
        qp.lba[:6] = qp.uba[:6] = 0.0
        qp.x.fill(np.nan)
        success, _ = qp.solve()
        if success:
            viol, x_max, probe = qp.verify()
            if probe == 0.0 and viol <= 1e-7 * (1.0 + x_max):
                lam = qp.x.reshape(n, 3).copy()
                depth = float(-(qp.z[6:][qp.uba[6:] < 0]).max()) - viol  # every distance >= depth
                return depth / float(np.linalg.norm(qp.x)), lam, "optimal", "daqp"
        elif qp.status() == "infeasible":
            return 0.0, None, "infeasible", "daqp"
        return (*_socp_margin(row_space, mu, self.ng, pyramid=True), "clarabel")


_QP_CACHE: dict[tuple[int, int], ForceClosureQP] = {}


def force_closure(
    G: np.ndarray,
    mu: float | np.ndarray,
    n_edges: int = 8,
    J: np.ndarray | None = None,
    cone: str = "pyramid",
    margin_tol: float = MARGIN_TOL,
) -> ForceClosureResult:
    """Force-closure test of seed 002 (rank, controllability, internal force strictly inside the cones).

    Args:
        G: (6, 3n) hard-finger grasp matrix (:func:`dexgym.grasp.matrices.grasp_matrix`).
        mu: friction coefficient(s), scalar or (n,), >= 0 (0: frictionless point contact).
        n_edges: pyramid edges (``cone="pyramid"``).
        J: optional (3n, n_q) hand Jacobian in the contact frames; enables condition 2.
        cone: ``pyramid`` (QP, DAQP) or ``exact`` (SOCP, Clarabel).
        margin_tol: the margin must exceed this.

    Returns:
        A :class:`ForceClosureResult`.
    """
    g = as_array("G", G, (6, None))
    if g.shape[1] % 3:
        raise ValueError(f"G must have 3 columns per contact, got shape {g.shape}")
    n = g.shape[1] // 3
    mu_arr = friction_coefficients(mu, n)
    if cone not in ("pyramid", "exact"):
        raise ValueError(f"cone={cone!r} is not a cone model; expected 'pyramid' or 'exact'")
    n_edges = positive_int("n_edges", n_edges, minimum=3)
    j = None if J is None else as_array("J", J, (3 * n, None))
    return _force_closure(g, mu_arr, n_edges, j, cone, margin_tol)


def _force_closure(
    g: np.ndarray, mu_arr: np.ndarray, n_edges: int, j: np.ndarray | None, cone: str, margin_tol: float
) -> ForceClosureResult:
    """:func:`force_closure` on validated arguments."""
    n = g.shape[1] // 3
    if n == 0:
        return ForceClosureResult(False, 0, None if j is None else True, 0.0, None, "no_contacts", "none")
    if np.any(mu_arr == 0):  # a frictionless contact transmits its normal force only
        g = g.copy()
        idx = 3 * np.nonzero(mu_arr == 0)[0]
        g[:, idx + 1] = g[:, idx + 2] = 0.0
    rows, null = _row_space(g, full=j is not None)
    rank = rows.shape[0]
    controllable = None
    if j is not None:
        controllable = True if null.shape[1] == 0 else matrix_rank(j.T @ null) == null.shape[1]
    if cone == "pyramid":
        qp = _QP_CACHE.get((n, n_edges))
        if qp is None:
            qp = _QP_CACHE[(n, n_edges)] = ForceClosureQP(n, n_edges)
        margin, lam, status, solver = qp.solve(rows, mu_arr)
    else:
        margin, lam, status = _socp_margin(rows, mu_arr, n_edges, pyramid=False)
        solver = "clarabel"
    closed = rank == 6 and margin > margin_tol and controllable is not False
    return ForceClosureResult(bool(closed), rank, controllable, float(margin), lam, status, solver)


def _socp_margin(rows: np.ndarray, mu: np.ndarray, n_edges: int, pyramid: bool) -> tuple[float, np.ndarray | None, str]:
    """Condition 3 with Clarabel: ``min 1/2 |lambda|^2`` s.t. ``rows lambda = 0`` and cone distances >= 1."""
    n = len(mu)
    nx = 3 * n
    blocks = [rows]
    b = [np.zeros(len(rows))]
    frictionless = [i for i, m in enumerate(mu) if m == 0]
    for i in frictionless:  # lambda_t = 0
        r = np.zeros((2, nx))
        r[0, 3 * i + 1] = r[1, 3 * i + 2] = 1.0
        blocks.append(r)
        b.append(np.zeros(2))
    n_zero = len(rows) + 2 * len(frictionless)
    nonneg, soc = [], []
    for i, m in enumerate(mu):
        if m == 0:  # -lambda_n <= -1
            r = np.zeros((1, nx))
            r[0, 3 * i] = -1.0
            nonneg.append((r, [-1.0]))
        elif pyramid:  # a . lambda_i <= -1
            r = np.zeros((n_edges, nx))
            r[:, 3 * i : 3 * i + 3] = pyramid_halfspaces(float(m), n_edges, normalize=True)
            nonneg.append((r, np.full(n_edges, -1.0)))
        else:  # (mu lambda_n - sqrt(1 + mu^2), lambda_t) in SOC: s = b - A x
            r = np.zeros((3, nx))
            r[0, 3 * i] = -m
            r[1, 3 * i + 1] = r[2, 3 * i + 2] = -1.0
            soc.append((r, [-np.sqrt(1.0 + m * m), 0.0, 0.0]))
    blocks += [r for r, _ in nonneg] + [r for r, _ in soc]
    b += [np.asarray(v, dtype=float) for _, v in nonneg] + [np.asarray(v, dtype=float) for _, v in soc]
    cones = [clarabel.ZeroConeT(n_zero), clarabel.NonnegativeConeT(sum(len(r) for r, _ in nonneg))]
    cones += [clarabel.SecondOrderConeT(3) for _ in soc]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    a = sp.csc_matrix(np.vstack(blocks))
    res = clarabel.DefaultSolver(sp.identity(nx, format="csc"), np.zeros(nx), a, np.concatenate(b), cones, settings)
    out = res.solve()
    status = str(out.status)
    if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
        return 0.0, None, "infeasible"
    if status not in ("Solved", "AlmostSolved"):
        return 0.0, None, status
    lam = np.asarray(out.x, dtype=float).reshape(n, 3)
    depth = _depth(lam, mu, n_edges, pyramid)
    return max(0.0, depth) / float(np.linalg.norm(lam)), lam, "optimal"


def _depth(lam: np.ndarray, mu: np.ndarray, n_edges: int, pyramid: bool) -> float:
    """Smallest cone distance of ``lambda`` (N), recomputed from the forces."""
    d = np.empty(len(lam))
    for i, (li, m) in enumerate(zip(lam, mu, strict=True)):
        if m == 0:
            d[i] = li[0] if np.hypot(li[1], li[2]) <= 1e-9 else -np.inf
        elif pyramid:
            d[i] = float((-(pyramid_halfspaces(float(m), n_edges, normalize=True) @ li)).min())
        else:
            d[i] = (m * li[0] - np.hypot(li[1], li[2])) / np.sqrt(1.0 + m * m)
    return float(d.min())


def squeeze_force(G: np.ndarray, mu: float | np.ndarray, n_edges: int = 8) -> np.ndarray | None:
    """A squeeze: an internal force (G f = 0) deepest inside the friction pyramids, per unit grip.

    It is the internal force of the force-closure test (the least-norm lambda in N(G) whose every
    cone-face distance is at least 1), scaled so that half its summed normal forces is 1 N: add
    ``s * squeeze_force(...)`` to any balanced forces to raise the grip (half the summed normal
    forces) by ``s`` newtons without pushing the object anywhere and without leaving the cones.

    Returns:
        (3n,) stacked contact-frame forces, or None when no internal force lies strictly inside
        the cones (no force closure).
    """
    res = force_closure(G, mu, n_edges)
    if not res.force_closure or res.internal_force is None:
        return None
    f = np.asarray(res.internal_force, dtype=float).reshape(-1)
    grip = 0.5 * float(f[0::3].sum())
    return f / grip if grip > 1e-12 else None
