"""Contact forces with the most friction margin at a given grip, or the least grip for a given margin.

The hold problem of HoldForce-v0 fixes the grip (half the summed normal forces, the task's target)
and asks for the forces that carry the load *farthest from slipping*. The seed-000 QP (least joint
torques) and the seed-003 LP (least normal forces) both end on the cone boundary of some contacts
(their optimum is a vertex), so a squeeze added afterwards is the only margin; here the margin is
the objective. With the normalised pyramid faces ``a_ij`` (``-a_ij . f_i`` is the distance, in N,
of contact force ``f_i`` from face j; :func:`dexgym.grasp.friction.pyramid_halfspaces`):

``margin`` (grip ``s`` given)::

    max_{f, t}  t - rho/2 |f|^2
    s.t.  G f = -w                                  (balance, seed 002 eq. 2.6)
          sum_i f_n,i = 2 s                         (the grip)
          a_ij . f_i + t <= 0   for all i, j        (every face at least t away: seed 003 eq. 9.22's
                                                     pyramids, shrunk by t)
          -tau_lim <= J^T f + tau_u <= tau_lim      (torque limits with margin, seed 003 eqs. 9.23-9.24)
          f_n,i >= f_min                            (seed 003 eq. 9.25, with a floor)

``least_grip`` (margin ``t_req`` given)::

    min_{f}  sum_i f_n,i + rho/2 |f|^2   s.t. the same, with t >= t_req and the grip free

— the seed-003 LP (eq. 9.21) with pyramids shrunk by ``t_req``. ``rho`` (1e-3 N^-1) makes the
optimum unique so that the forces do not jump between equally good vertices from one control step
to the next. Both are solved by DAQP through one buffered CasADi conic per contact count (as
:class:`~dexgym.grasp.ForceOptimizer`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dexgym.grasp._conic import BufferedConic
from dexgym.grasp.friction import stacked_pyramid_halfspaces

#: upper bound on the margin variable (N): keeps the LP bounded when nothing limits t
MARGIN_CAP_N = 100.0


@dataclass
class MarginSolution:
    """Result of :meth:`GripMarginOptimizer.solve`.

    Attributes:
        forces: (n, 3) contact-frame forces (normal first), N.
        margin_n: the smallest distance of any contact force from its pyramid's faces (N; < 0: outside).
        grip_n: half the summed normal forces (N).
        feasible: whether DAQP found an optimum that satisfies every constraint.
        status: solver status in words.
        solve_time_s: wall time of the solver call.
    """

    forces: np.ndarray
    margin_n: float
    grip_n: float
    feasible: bool
    status: str
    solve_time_s: float


class GripMarginOptimizer:
    """The two problems of the module docstring for ``n_contacts`` contacts and ``n_joints`` torques.

    Args:
        n_contacts: number of contacts (hard-finger, 3 force components each).
        n_joints: number of actuated joints (columns of ``J^T``'s result).
        n_edges: pyramid faces per contact (seed 003 used 8).
        rho: regulariser weight (N^-1) on |f|^2.
        feas_tol: constraint violation accepted in a DAQP result (in the rows' units).
    """

    def __init__(
        self, n_contacts: int, n_joints: int, n_edges: int = 8, rho: float = 1e-3, feas_tol: float = 1e-6
    ) -> None:
        if n_contacts < 1 or n_joints < 1 or n_edges < 3:
            raise ValueError(
                f"n_contacts={n_contacts}, n_joints={n_joints}, n_edges={n_edges}: expected >= 1, >= 1, >= 3"
            )
        if not rho > 0:
            raise ValueError(f"rho={rho!r} must be positive (it makes the optimum unique)")
        self.n_contacts, self.n_joints, self.n_edges = n_contacts, n_joints, n_edges
        self.rho, self.feas_tol = float(rho), float(feas_tol)
        n, ng, nj = n_contacts, n_edges, n_joints
        nf = 3 * n
        self._t = nf  # index of the margin variable
        self._row_grip = 6
        self._row_pyr = slice(7, 7 + n * ng)
        self._row_tau = slice(7 + n * ng, 7 + n * ng + nj)
        m = 7 + n * ng + nj
        pattern = np.zeros((m, nf + 1), dtype=bool)
        pattern[:6, :nf] = True
        pattern[6, 0:nf:3] = True
        pattern[self._row_tau, :nf] = True
        for i in range(n):
            pattern[7 + i * ng : 7 + (i + 1) * ng, 3 * i : 3 * i + 3] = True
        pattern[self._row_pyr, self._t] = True
        self._qp = BufferedConic(nf + 1, m, "daqp", {"daqp": {"eps_prox": 1e-6}}, a_pattern=pattern)
        qp = self._qp
        qp.h[:nf, :nf] = self.rho * np.eye(nf)
        qp.h[self._t, self._t] = 1e-9  # DAQP wants H positive definite on every variable
        qp.a[0:nf:3, self._row_grip] = 1.0
        qp.a[self._t, self._row_pyr] = 1.0
        qp.lba[self._row_pyr] = -np.inf
        qp.uba[self._row_pyr] = 0.0
        qp.ubx[self._t] = MARGIN_CAP_N
        i_, j_, k_ = np.meshgrid(np.arange(n), np.arange(ng), np.arange(3), indexing="ij")
        self._pyr_var, self._pyr_row = 3 * i_ + k_, 7 + i_ * ng + j_
        self._normal = np.arange(0, nf, 3)

    def solve(
        self,
        G: np.ndarray,
        J: np.ndarray,
        w: np.ndarray,
        mu: float | np.ndarray,
        tau_lim: np.ndarray,
        tau_offset: np.ndarray | None = None,
        *,
        grip_n: float | None = None,
        margin_n: float | None = None,
        f_min: float = 0.0,
    ) -> MarginSolution:
        """Solve ``margin`` (give ``grip_n``) or ``least_grip`` (give ``margin_n``).

        Args:
            G: (6, 3n) grasp matrix in the contact frames.
            J: (3n, n_joints) hand Jacobian at the contacts (contact frames, actuated coordinates).
            w: (6,) wrench on the object the contacts must balance (N, N m).
            mu: friction coefficient(s) of the pyramids.
            tau_lim: (n_joints,) torque bounds (N m), margin already subtracted.
            tau_offset: (n_joints,) torque added to ``J^T f`` (gravity compensation), N m.
            grip_n: the grip to hold (N); ``margin_n``: the margin to keep (N). Exactly one of them.
            f_min: floor on every normal force (N).
        """
        if (grip_n is None) == (margin_n is None):
            raise ValueError("give exactly one of grip_n (maximise the margin) or margin_n (minimise the grip)")
        n, nj = self.n_contacts, self.n_joints
        G, J = np.asarray(G, dtype=float), np.asarray(J, dtype=float)
        if G.shape != (6, 3 * n) or J.shape != (3 * n, nj):
            raise ValueError(f"G {G.shape} and J {J.shape}: expected (6, {3 * n}) and ({3 * n}, {nj})")
        tau_u = np.zeros(nj) if tau_offset is None else np.asarray(tau_offset, dtype=float)
        mu_arr = np.broadcast_to(np.asarray(mu, dtype=float), (n,))
        qp = self._qp
        nf = 3 * n
        faces = stacked_pyramid_halfspaces(mu_arr, self.n_edges, normalize=True)
        qp.a[self._pyr_var, self._pyr_row] = faces
        qp.a[:nf, :6] = G.T
        qp.a[:nf, self._row_tau] = J
        qp.lba[:6] = -np.asarray(w, dtype=float)
        qp.uba[:6] = qp.lba[:6]
        qp.lba[self._row_tau] = -tau_lim - tau_u
        qp.uba[self._row_tau] = tau_lim - tau_u
        qp.lbx[self._normal] = f_min
        qp.g[:] = 0.0
        if grip_n is not None:  # margin: max t at the grip
            qp.lba[self._row_grip] = qp.uba[self._row_grip] = 2.0 * float(grip_n)
            qp.g[self._t] = -1.0
            qp.lbx[self._t] = -MARGIN_CAP_N
        else:  # least_grip: min sum f_n with t >= margin
            qp.lba[self._row_grip], qp.uba[self._row_grip] = -np.inf, np.inf
            qp.g[self._normal] = 1.0
            qp.lbx[self._t] = float(margin_n)
        qp.x.fill(np.nan)
        ok, status, _, elapsed = qp.solve_certified(self.feas_tol)
        f = qp.x[:nf].reshape(n, 3).copy() if ok else np.full((n, 3), np.nan)
        margin = float(np.min(-(faces * f[:, None, :]).sum(axis=2))) if ok else -np.inf
        grip = 0.5 * float(f[:, 0].sum()) if ok else np.nan
        return MarginSolution(f, margin, grip, ok, status, elapsed)
