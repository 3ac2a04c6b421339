"""The force-distribution problems in Clarabel's form ``min 1/2 x'Px + q'x  s.t.  A x + s = b, s in K``.

One :class:`ClarabelForm` per problem structure keeps dense templates of ``A`` and ``P`` with their
constant entries and a fixed sparsity pattern, so a solve only writes ``G``, ``J`` and the bounds
and gathers the non-zeros (no per-solve ``vstack`` / sparse conversion). Clarabel is an interior
point method: each solve builds a new solver (it takes no initial guess).

Variables: ``x = [f (3n)]``, or for the relaxed problem ``x = [f (3n), s_w (6), s_tau (n_j)]``.
Rows, in order: ``G f (- s_w) = -w`` (zero cone, 6); ``J^T f (- s_tau) <= lim - tau_u``,
``-J^T f (- s_tau) <= lim + tau_u``, ``-f_n <= 0``, (relaxed) ``-s_tau <= 0``, (pyramids) the
normalised faces ``A_i f_i <= 0`` (non-negative cone); (exact cones) ``(mu f_n, f_t1, f_t2)`` in the
second-order cone, one per contact.
"""

from __future__ import annotations

import time

import clarabel
import numpy as np
import scipy.sparse as sp

from dexgym.grasp.friction import pyramid_halfspaces

#: bounds at or above this are infinite for Clarabel (its presolve drops those rows)
CLARABEL_INF = 1e20

#: Clarabel tolerances: its default absolute gap (1e-8) is large against a torque objective of ~1e-3 N^2 m^2
CLARABEL_TOLERANCES = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-10, "tol_feas": 1e-10}

CLARABEL_STATUS = {
    "Solved": "optimal",
    "AlmostSolved": "almost_optimal",
    "PrimalInfeasible": "infeasible",
    "AlmostPrimalInfeasible": "almost_infeasible",
    "DualInfeasible": "unbounded",
    "AlmostDualInfeasible": "almost_unbounded",
    "MaxIterations": "iteration_limit",
    "MaxTime": "time_limit",
    "NumericalError": "numerical_error",
    "InsufficientProgress": "insufficient_progress",
}


class ClarabelForm:
    """Templates of one problem structure.

    Args:
        n_contacts, n_joints, n_edges: the structure.
        cone: ``pyramid`` or ``cone`` (exact second-order cones).
        objective: ``torque`` (1/2 |J^T f + tau_u|^2) or ``normal_force`` (sum f_n); ignored when relaxed.
        relaxed: the least-infeasible problem (slack on the equilibrium and the torque limits).
    """

    def __init__(self, n_contacts: int, n_joints: int, n_edges: int, cone: str, objective: str, relaxed: bool) -> None:
        n, nj, ng = n_contacts, n_joints, n_edges
        self.n, self.nj, self.ng, self.cone, self.objective, self.relaxed = n, nj, ng, cone, objective, relaxed
        nf = 3 * n
        self.nf = nf
        self.nx = nf + (6 + nj if relaxed else 0)
        self.normal = np.arange(0, nf, 3)
        r = 0
        self.rows_eq = slice(r, r + 6)
        r += 6
        self.rows_up = slice(r, r + nj)
        r += nj
        self.rows_lo = slice(r, r + nj)
        r += nj
        self.rows_fn = slice(r, r + n)
        r += n
        self.rows_slack = slice(r, r + (nj if relaxed else 0))
        r += nj if relaxed else 0
        self.rows_pyr = slice(r, r + (n * ng if cone == "pyramid" else 0))
        r += n * ng if cone == "pyramid" else 0
        n_nonneg = r - 6
        self.rows_soc = slice(r, r + (nf if cone == "cone" else 0))
        r += nf if cone == "cone" else 0
        self.n_rows = r
        self.cones = [clarabel.ZeroConeT(6), clarabel.NonnegativeConeT(n_nonneg)]
        if cone == "cone":
            self.cones += [clarabel.SecondOrderConeT(3) for _ in range(n)]

        a = np.zeros((r, self.nx))
        mask = np.zeros((r, self.nx), dtype=bool)
        mask[self.rows_eq, :nf] = mask[self.rows_up, :nf] = mask[self.rows_lo, :nf] = True
        a[self.rows_fn.start + np.arange(n), self.normal] = -1.0
        mask[self.rows_fn.start + np.arange(n), self.normal] = True
        if relaxed:
            ii = np.arange(6)
            a[ii, nf + ii] = -1.0
            jj = np.arange(nj)
            for rows in (self.rows_up, self.rows_lo, self.rows_slack):
                a[rows.start + jj, nf + 6 + jj] = -1.0
            mask[a != 0] = True
        for i in range(n):
            if cone == "pyramid":
                mask[self.rows_pyr.start + i * ng : self.rows_pyr.start + (i + 1) * ng, 3 * i : 3 * i + 3] = True
            else:
                for k in range(3):
                    mask[self.rows_soc.start + 3 * i + k, 3 * i + k] = True
                    a[self.rows_soc.start + 3 * i + k, 3 * i + k] = -1.0  # the mu entry is written per solve
        self.a = a
        self._mask_t = mask.T.copy()  # C-order traversal of A^T = CSC order of A
        csc = sp.csc_matrix(mask.astype(float))
        csc.sort_indices()
        self._a_indices, self._a_indptr = csc.indices.copy(), csc.indptr.copy()
        self._mu_key: bytes | None = None

        p_mask = np.zeros((self.nx, self.nx), dtype=bool)
        if relaxed:
            p_mask[np.arange(self.nx), np.arange(self.nx)] = True
        elif objective == "torque":
            p_mask[:nf, :nf] = np.triu(np.ones((nf, nf), dtype=bool))
        self.p = np.zeros((self.nx, self.nx))
        self._p_mask_t = p_mask.T.copy()
        p_csc = sp.csc_matrix(p_mask.astype(float))
        p_csc.sort_indices()
        self._p_indices, self._p_indptr = p_csc.indices.copy(), p_csc.indptr.copy()
        self.q = np.zeros(self.nx)
        if objective == "normal_force" and not relaxed:
            self.q[self.normal] = 1.0
        self.b = np.zeros(r)

    def _write_mu(self, mu: np.ndarray) -> None:
        key = mu.tobytes()
        if key == self._mu_key:
            return
        for i, m in enumerate(mu):
            if self.cone == "pyramid":
                blk = slice(self.rows_pyr.start + i * self.ng, self.rows_pyr.start + (i + 1) * self.ng)
                self.a[blk, 3 * i : 3 * i + 3] = pyramid_halfspaces(float(m), self.ng, normalize=True)
            else:
                self.a[self.rows_soc.start + 3 * i, 3 * i] = -m
        self._mu_key = key

    def fill(
        self,
        g: np.ndarray,
        j: np.ndarray,
        w: np.ndarray,
        mu: np.ndarray,
        tau_lim: np.ndarray,
        tau_offset: np.ndarray,
        lever_m: float = 1.0,
        relax_weight: float = 1e-6,
    ) -> tuple[sp.csc_matrix, np.ndarray, sp.csc_matrix, np.ndarray]:
        """Write one problem's data; returns ``(P, q, A, b)`` ready for ``clarabel.DefaultSolver``."""
        nf = self.nf
        self._write_mu(mu)
        a = self.a
        a[self.rows_eq, :nf] = g
        a[self.rows_up, :nf] = j.T
        a[self.rows_lo, :nf] = -j.T
        lim = np.minimum(tau_lim, CLARABEL_INF)
        self.b[self.rows_eq] = -w
        self.b[self.rows_up] = lim - tau_offset
        self.b[self.rows_lo] = lim + tau_offset
        if self.relaxed:
            wscale = np.r_[np.ones(3), np.full(3, 1.0 / lever_m)]
            tscale = 1.0 / np.maximum(np.where(np.isfinite(tau_lim), tau_lim, 1.0), 1e-3)
            diag = np.concatenate([np.full(nf, relax_weight), wscale**2, tscale**2])
            self.p[np.arange(self.nx), np.arange(self.nx)] = diag
        elif self.objective == "torque":
            self.p[:nf, :nf] = j @ j.T
            self.q[:nf] = j @ tau_offset
        a_csc = sp.csc_matrix((a.T[self._mask_t], self._a_indices, self._a_indptr), shape=a.shape)
        p_csc = sp.csc_matrix((self.p.T[self._p_mask_t], self._p_indices, self._p_indptr), shape=self.p.shape)
        return p_csc, self.q, a_csc, self.b

    def solve(self, *args, **kwargs) -> tuple[np.ndarray, str, float, int]:
        """Fill (see :meth:`fill`) and solve; returns ``(x, status, wall time s, iterations)``."""
        p_csc, q, a_csc, b = self.fill(*args, **kwargs)
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.input_sparse_dropzeros = True  # the templates' patterns hold explicit zeros (sparse J)
        for key, value in CLARABEL_TOLERANCES.items():
            setattr(settings, key, value)
        t0 = time.perf_counter()
        res = clarabel.DefaultSolver(p_csc, q, a_csc, b, self.cones, settings).solve()
        elapsed = time.perf_counter() - t0
        status = CLARABEL_STATUS.get(str(res.status), str(res.status))
        return np.asarray(res.x, dtype=float), status, elapsed, int(res.iterations)
