"""Grasp-force distribution: the QP of seed 000, the LP of seed 003, and both with exact friction cones.

Given ``n_c`` hard-finger contacts, the grasp matrix ``G`` (6 x 3n_c), the hand Jacobian in the
contact frames ``J`` (3n_c x n_j), the wrench ``w`` the object suffers (gravity, inertia, external),
friction coefficients and joint torque limits, find contact forces ``f`` (on the object, contact
frames, ``(f_n, f_t1, f_t2)`` per contact) that hold the object:

* ``qp`` -- seed 000, eqs. 8-9: ``min 1/2 |tau|^2``, ``tau = J^T f + tau_u``, s.t. ``G f = -w``,
  linearised friction pyramids, ``|tau| <= tau_max``.
* ``lp`` -- seed 003, eqs. 9.21-9.25: ``min sum_i f_n,i`` over ``f = -G^+ w + E lambda`` (E a basis of
  N(G)), s.t. L-sided pyramids, ``|tau| <= tau_max - delta_tau``, ``f_n >= 0``.
* ``socp`` -- the LP with exact cones ``|f_t| <= mu f_n``; ``socp_qp`` -- the QP with exact cones.

Every method accepts the torque offset ``tau_u`` and the margin ``delta_tau``: the torque bounds are
``-(tau_max - delta_tau) <= J^T f + tau_u <= tau_max - delta_tau``.

**The LP in force coordinates.** When ``G`` has full row rank, ``{f : G f = -w}`` is exactly
``{-G^+ w + E lambda}`` (``G G^+ = I``, ``N(G) = R(E)``), so the seed-003 LP over ``lambda`` and the LP
over ``f`` with the equality ``G f = -w`` have the same feasible set and optimum; the f-form is what
is solved (``f`` is what the solvers return; ``lambda = E^T (f + G^+ w)``, see
:func:`internal_force_coordinates`). When ``G`` is rank-deficient the lambda-form silently drops the part
of ``w`` outside ``R(G)``; the f-form reports the problem infeasible instead.

**Solvers (chosen by measurement on this 2-core machine).** Pyramid methods use DAQP through
``casadi.conic`` on a dense structure built once per ``(n_contacts, n_joints, n_edges, method)`` and
evaluated through ``Function.buffer()``: ~17-20 us per solve for 4-5 contacts (benchmarks/force_qp.py).
On the same 5-contact QPs through ordinary CasADi calls: DAQP 180 us, proxqp 335 us, qpOASES 425 us,
PIQP 450 us, OSQP at 1e-9 tolerances 870 us (and design/MEASURED.md: HiGHS hung on some, proxsuite
false infeasibility, OSQP at default tolerances ~1e-3 off). Exact cones use Clarabel (interior point,
~260 us; CasADi's only free SOCP plugin, SuperSCS, is inaccurate per MEASURED.md). Neither CasADi's
DAQP interface (it rebuilds DAQP's workspace on every call, casadi/interfaces/daqp/daqp_runtime.hpp)
nor Clarabel uses an initial guess, so there is no warm start to pass: what is reused is the built
Function, its buffers and the constant rows of the constraint matrix (the pyramid rows are rewritten
only when mu changes).

**Certified results.** A DAQP result counts only if DAQP exits optimal (the conic raises otherwise)
and a CasADi SX function on the same buffers confirms it: every constraint within ``feas_tol`` and
no NaN/inf anywhere (a non-finite input is then reported as a ``ValueError`` naming it). An
infeasibility exit of DAQP is trusted (it agreed with Clarabel on every instance of
``benchmarks/force_qp.py``): with ``solve(..., relax=False)`` it is reported at once, at the cost of one
solve; by default a relaxed problem (Clarabel) then gives the least-infeasible forces. On any other
DAQP failure the problem is re-solved with Clarabel (``solver_status`` says why) and, if it is
infeasible, the relaxed problem gives the least-infeasible forces: cones and ``f_n >= 0`` kept, and
``min 1/2 |S_w (G f + w)|^2 + 1/2 |s_tau / tau_lim|^2 + 1/2 rho |f|^2`` with torque slack
``s_tau >= 0`` (``S_w = diag(1, 1, 1, 1/L, 1/L, 1/L)``, ``L`` the largest contact lever arm); those
forces come back with ``feasible=False``, ``relaxed=True``, ``wrench_residual`` and ``torque_excess``.
"""

from __future__ import annotations

import math

import numpy as np

from dexgym.grasp._checks import as_array, friction_coefficients, positive_float, positive_int
from dexgym.grasp._clarabel import ClarabelForm
from dexgym.grasp._conic import BufferedConic
from dexgym.grasp.force_clarabel import ClarabelPath
from dexgym.grasp.force_solution import ForceSolution, _Problem
from dexgym.grasp.friction import pyramid_halfspaces, stacked_pyramid_halfspaces

#: method -> (objective, cone model)
METHODS: dict[str, tuple[str, str]] = {
    "qp": ("torque", "pyramid"),
    "lp": ("normal_force", "pyramid"),
    "socp": ("normal_force", "cone"),
    "socp_qp": ("torque", "cone"),
}

#: DAQP settings per objective, picked on benchmarks/force_qp.py's 1000 dlr_hit2 grasps (relative
#: objective gap to Clarabel at 1e-10 / DAQP failures caught by the certificate check):
#: torque: eps_prox 0 -> gap 2.5e-8, 1 "optimal" exit violating a constraint by 1.8e-3;
#:         1e-6 -> 6.1e-9, none; 1e-4 -> 2.0e-7, none.
#: normal_force (an LP: eps_prox must be > 0): 1e-2 -> 3.2e-11, none; 0.1 -> 1 iteration limit;
#:         1.0 -> 5 iteration limits (p95 77 us). (1e-6 stopped ~5e-4 short on a smaller sample.)
DAQP_SETTINGS: dict[str, dict[str, float]] = {
    "torque": {"eps_prox": 1e-6},
    "normal_force": {"eps_prox": 1e-2},
}


class ForceOptimizer(ClarabelPath):
    """Contact-force distribution for a fixed problem structure, solved many times.

    Args:
        n_contacts: number of hard-finger contacts ``n_c``.
        n_joints: number of joint (or actuated) coordinates ``n_j`` (columns of ``J``).
        n_edges: edges of the linearised friction pyramids (>= 3; seed 003 used 8).
        method: ``qp`` | ``lp`` | ``socp`` | ``socp_qp`` (see the module docstring).
        feas_tol: tolerance on the constraint violation of an accepted solution, in the constraints'
            units (N, N m) and relative to ``1 + max|f|``.
        relax_weight: ``rho`` of the relaxed problem's force regulariser (relative to its other terms).
        daqp_options: overrides of :data:`DAQP_SETTINGS` for this method's objective.

    The pyramid orientation is that of :func:`dexgym.grasp.friction.pyramid_edges` (an edge along
    ``+t1``). ``solve`` validates its arguments and raises ``ValueError`` on bad shapes, negative
    friction, non-finite values or negative torque limits.
    """

    def __init__(
        self,
        n_contacts: int,
        n_joints: int,
        n_edges: int = 8,
        method: str = "qp",
        feas_tol: float = 1e-6,
        relax_weight: float = 1e-6,
        daqp_options: dict[str, float] | None = None,
    ) -> None:
        self.n_contacts = positive_int("n_contacts", n_contacts)
        self.n_joints = positive_int("n_joints", n_joints)
        self.n_edges = positive_int("n_edges", n_edges, minimum=3)
        if method not in METHODS:
            raise ValueError(f"method={method!r} is not a force-optimisation method; expected one of {sorted(METHODS)}")
        self.method = method
        self.objective_kind, self.cone = METHODS[method]
        self.feas_tol = positive_float("feas_tol", feas_tol)
        self.relax_weight = positive_float("relax_weight", relax_weight)
        n, ng, nj = self.n_contacts, self.n_edges, self.n_joints
        self.n_vars = 3 * n
        self._normal_idx = np.arange(0, 3 * n, 3)
        self._row_pyr = slice(6, 6 + n * ng)
        self._row_tau = slice(6 + n * ng, 6 + n * ng + nj)
        self._qp: BufferedConic | None = None
        self._mu_cached: bytes | None = None
        self._cache: dict = {}
        self._forms: dict[bool, ClarabelForm] = {}
        self._zero_tau = np.zeros(nj)
        if self.cone == "pyramid":
            opts = {**DAQP_SETTINGS[self.objective_kind], **(daqp_options or {})}
            m = 6 + n * ng + nj
            a_pattern = np.zeros((m, 3 * n), dtype=bool)
            a_pattern[:6] = a_pattern[self._row_tau] = True
            for i in range(n):
                a_pattern[6 + i * ng : 6 + (i + 1) * ng, 3 * i : 3 * i + 3] = True
            self._qp = BufferedConic(3 * n, m, "daqp", {"daqp": opts}, a_pattern=a_pattern)
            # a[3i + k, 6 + i n_g + j] = component k of face j of contact i
            i_, j_, k_ = np.meshgrid(np.arange(n), np.arange(ng), np.arange(3), indexing="ij")
            self._pyr_var, self._pyr_row = 3 * i_ + k_, 6 + i_ * ng + j_
            self._pyr_template = stacked_pyramid_halfspaces(np.zeros(n), ng)
            self._pyr_cos = -np.cos(np.pi / ng)
            qp = self._qp
            qp.lba[self._row_pyr] = -np.inf
            qp.uba[self._row_pyr] = 0.0
            qp.lbx[self._normal_idx] = 0.0  # f_n >= 0 (implied by the faces unless mu = 0)
            if self.objective_kind == "normal_force":
                qp.g[self._normal_idx] = 1.0

    # ------------------------------------------------------------------ public API
    def solve(
        self,
        G: np.ndarray,
        J: np.ndarray,
        w: np.ndarray,
        mu: float | np.ndarray,
        tau_max: float | np.ndarray,
        tau_offset: np.ndarray | None = None,
        tau_margin: float | np.ndarray | None = None,
        relax: bool = True,
    ) -> ForceSolution:
        """Solve one problem.

        Args:
            G: (6, 3n_c) grasp matrix (:func:`dexgym.grasp.matrices.grasp_matrix`).
            J: (3n_c, n_j) hand Jacobian in the contact frames (:func:`dexgym.grasp.matrices.contact_hand_jacobian`).
            w: (6,) wrench on the object other than the contact forces ``[force (N); moment (N m)]``
                about the reference point of ``G``; the contacts must supply ``G f = -w``.
            mu: friction coefficient(s), scalar or (n_c,), >= 0.
            tau_max: joint torque limits (N m), scalar or (n_j,), >= 0 (``inf`` allowed).
            tau_offset: (n_j,) torque ``tau_u`` added to ``J^T f`` (e.g. gravity compensation), default 0.
            tau_margin: uncertainty margin ``delta_tau`` (N m) subtracted from ``tau_max`` (seed 003, eq. 9.24).
            relax: for an infeasible problem, compute the least-infeasible forces (the default). ``False``
                (pyramids): report infeasibility as soon as DAQP does, with ``forces`` all NaN -- for a
                caller that only asks *whether* a problem is feasible (e.g. a cascade of safety margins).

        Returns:
            A :class:`ForceSolution`.
        """
        if self.cone == "pyramid":
            # Finiteness of G, J, w and tau_offset is checked after the solve, by the NaN probes of
            # the primal check on the solver's buffers (free there); a failing probe re-validates.
            prob = self._validate(G, J, w, mu, tau_max, tau_offset, tau_margin, check_finite=False)
            return self._solve_daqp(prob, (G, J, w, mu, tau_max, tau_offset, tau_margin), relax)
        return self._solve_clarabel(self._validate(G, J, w, mu, tau_max, tau_offset, tau_margin))

    def solve_batch(
        self,
        G: np.ndarray,
        J: np.ndarray,
        w: np.ndarray,
        mu: float | np.ndarray,
        tau_max: float | np.ndarray,
        tau_offset: np.ndarray | None = None,
        tau_margin: float | np.ndarray | None = None,
    ) -> list[ForceSolution]:
        """Solve N problems of this structure (a loop over the buffered solver).

        ``G`` (N, 6, 3n_c), ``J`` (N, 3n_c, n_j), ``w`` (N, 6); ``mu``, ``tau_max``, ``tau_offset`` and
        ``tau_margin`` either per problem (leading axis N) or shared (the shapes :meth:`solve` takes).
        """
        gs = np.asarray(G, dtype=float)
        if gs.ndim != 3:
            raise ValueError(f"G must have shape (N, 6, {self.n_vars}) for solve_batch, got {gs.shape}")
        n_prob = gs.shape[0]
        js = np.asarray(J, dtype=float)
        ws = np.asarray(w, dtype=float)
        if js.shape[:1] != (n_prob,) or ws.shape[:1] != (n_prob,):
            raise ValueError(f"J and w must have a leading axis of N={n_prob}, got shapes {js.shape}, {ws.shape}")

        def pick(value, k: int, per_problem_ndim: int):
            if value is None:
                return None
            arr = np.asarray(value, dtype=float)
            return arr[k] if arr.ndim == per_problem_ndim + 1 and arr.shape[0] == n_prob else arr

        return [
            self.solve(
                gs[k], js[k], ws[k], pick(mu, k, 1), pick(tau_max, k, 1), pick(tau_offset, k, 1), pick(tau_margin, k, 1)
            )
            for k in range(n_prob)
        ]

    # ------------------------------------------------------------------ validation
    def _validate(self, G, J, w, mu, tau_max, tau_offset, tau_margin, check_finite: bool = True) -> _Problem:
        n, nj = self.n_contacts, self.n_joints
        g = np.asarray(G, dtype=float)
        j = np.asarray(J, dtype=float)
        wv = np.asarray(w, dtype=float)
        off = self._zero_tau if tau_offset is None else np.asarray(tau_offset, dtype=float)
        if g.shape != (6, 3 * n) or j.shape != (3 * n, nj) or wv.shape != (6,) or off.shape != (nj,):
            as_array("G", g, (6, 3 * n))
            as_array("J", j, (3 * n, nj))
            as_array("w", wv, (6,))
            as_array("tau_offset", off, (nj,))
        if check_finite and not math.isfinite(g.sum() + j.sum() + wv.sum() + off.sum()):
            # A sum is finite iff every entry is (barring overflow near 1e308, where the detailed
            # check then names the array anyway).
            as_array("G", g, (6, 3 * n))
            as_array("J", j, (3 * n, nj))
            as_array("w", wv, (6,))
            as_array("tau_offset", off, (nj,))
        mu_arr = self._cached("mu", mu, lambda v: friction_coefficients(v, n))
        lim = self._cached(("tau", tau_margin is None), (tau_max, tau_margin), self._torque_limits)
        return _Problem(g, j, wv, mu_arr, lim, off)

    def _cached(self, slot, value, build):
        """``build(value)`` memoised on the bytes of ``value`` (the same limits/friction every step)."""
        key = _key(value)
        hit = self._cache.get(slot)
        if hit is not None and key is not None and hit[0] == key:
            return hit[1]
        out = build(value)
        self._cache[slot] = (key, out)
        return out

    def _torque_limits(self, value) -> np.ndarray:
        tau_max, tau_margin = value
        nj = self.n_joints
        tmax = np.asarray(tau_max, dtype=float)
        tmax = np.full(nj, float(tmax)) if tmax.ndim == 0 else tmax.copy()
        if tmax.shape != (nj,) or np.any(np.isnan(tmax)) or np.any(tmax < 0):
            raise ValueError(
                f"tau_max must be a scalar or ({nj},) array of limits >= 0 (N m), got {np.asarray(tau_max)!r}"
            )
        if tau_margin is not None:
            marg = np.asarray(tau_margin, dtype=float)
            marg = np.full(nj, float(marg)) if marg.ndim == 0 else marg
            if marg.shape != (nj,) or not np.all(np.isfinite(marg)) or np.any(marg < 0):
                raise ValueError(
                    f"tau_margin must be a scalar or ({nj},) array of margins >= 0 (N m), got {tau_margin!r}"
                )
            tmax = tmax - marg
            if np.any(tmax < 0):
                bad = np.nonzero(tmax < 0)[0].tolist()
                raise ValueError(f"tau_margin exceeds tau_max for joints {bad}: tau_max - tau_margin must be >= 0")
        return tmax

    # ------------------------------------------------------------------ DAQP (pyramids)
    def _pyramid_faces(self, mu: np.ndarray) -> np.ndarray:
        """(n_c, n_edges, 3) normalised pyramid faces: ``stacked_pyramid_halfspaces(mu, n_edges, normalize=True)``."""
        faces = self._pyr_template.copy()  # inlined on precomputed angles
        faces[:, :, 0] = self._pyr_cos * mu[:, None]
        faces /= np.sqrt(1.0 + faces[:, :, :1] ** 2)
        return faces

    def _write_pyramids(self, mu: np.ndarray) -> None:
        """Pyramid rows of A (normalised faces) -- rewritten only when mu changes."""
        key = mu.tobytes()
        if key == self._mu_cached:
            return
        self._qp.a[self._pyr_var, self._pyr_row] = self._pyramid_faces(mu)
        self._mu_cached = key

    def _solve_daqp(self, p: _Problem, args: tuple, relax: bool = True) -> ForceSolution:
        qp = self._qp
        self._write_pyramids(p.mu)
        a = qp.a
        a[:, :6] = p.g.T
        a[:, self._row_tau] = p.j
        np.negative(p.w, out=qp.lba[:6])
        qp.uba[:6] = qp.lba[:6]
        np.subtract(-p.tau_lim, p.tau_offset, out=qp.lba[self._row_tau])
        np.subtract(p.tau_lim, p.tau_offset, out=qp.uba[self._row_tau])
        if self.objective_kind == "torque":
            np.matmul(p.j, p.j.T, out=qp.h)
            np.matmul(p.j, p.tau_offset, out=qp.g)
        qp.x.fill(np.nan)
        certified, status, viol, t_solve = qp.solve_certified(self.feas_tol)
        if certified:
            tau = qp.z[self._row_tau] + p.tau_offset
            return self._result(p, qp.x, tau, qp.z[:6] + p.w, "optimal", True, False, "daqp", t_solve, None, viol)
        raw = {"daqp": status}
        self._validate(*args)  # raises ValueError on non-finite inputs
        if status == "infeasible":
            # DAQP's own infeasibility exit (a dual active-set method: no step restores the violated
            # constraint) is trusted -- it agreed with Clarabel on every instance of benchmarks/force_qp.py --
            # so infeasibility costs about one solve. The least-infeasible forces (relax) are Clarabel's.
            if not relax:
                return self._infeasible_unrelaxed(p, t_solve, raw)
            sol = self._solve_clarabel_relaxed(p, "infeasible", t_solve, 0, raw)
            if sol.max_violation > self.feas_tol * (1.0 + float(np.max(np.abs(sol.forces)))):
                return sol
            # the relaxed forces hold everything: DAQP's verdict was wrong after all; Clarabel decides
        # Fall back on the interior-point solver for the same problem (and its relaxation if infeasible).
        sol = self._solve_clarabel(p)
        sol.solve_time_s += t_solve
        sol.solver_status = {**raw, **sol.solver_status}
        return sol

    def _violation(self, p: _Problem, f: np.ndarray) -> float:
        """Largest constraint violation (N, N m) of stacked forces ``f``."""
        fc = f.reshape(-1, 3)
        tau = p.j.T @ f + p.tau_offset
        parts = [
            np.abs(p.g @ f + p.w).max(),
            (np.abs(tau) - p.tau_lim).max() if len(tau) else 0.0,
            (-fc[:, 0]).max(),
        ]
        if self.cone == "pyramid":
            for i, m in enumerate(p.mu):
                parts.append((pyramid_halfspaces(m, self.n_edges, normalize=True) @ fc[i]).max())
        else:
            parts.append((np.hypot(fc[:, 1], fc[:, 2]) - p.mu * fc[:, 0]).max())
        return max(0.0, float(max(parts)))

    def _result(
        self, p, x, tau, residual, status, feasible, relaxed, solver, t, iters, viol, raw=None
    ) -> ForceSolution:
        f = np.array(x, dtype=float).reshape(-1, 3)
        if self.objective_kind == "torque":
            objective = 0.5 * float(tau @ tau)
        else:
            objective = float(f[:, 0].sum())
        return ForceSolution(
            forces=f,
            tau=np.array(tau, dtype=float),
            objective=objective,
            status=status,
            feasible=feasible,
            relaxed=relaxed,
            method=self.method,
            solver=solver,
            solve_time_s=t,
            iterations=iters,
            wrench_residual=residual,
            torque_excess=np.maximum(np.abs(tau) - p.tau_lim, 0.0),
            max_violation=float(viol),
            solver_status=raw if raw is not None else {},
        )


def _key(value) -> object:
    """A hashable fingerprint of a scalar/array argument (or a tuple of them); None if it has none."""
    if isinstance(value, tuple):
        parts = [_key(v) for v in value]
        return None if any(p is None for p in parts) else tuple(parts)
    if value is None:
        return b"none"
    if isinstance(value, float | int) and not isinstance(value, bool):
        return repr(float(value)).encode()
    if isinstance(value, np.ndarray):
        return (value.shape, value.dtype.char, value.tobytes())
    return None


def internal_force_coordinates(G: np.ndarray, w: np.ndarray, forces: np.ndarray, rcond: float = 1e-10) -> tuple:
    """Seed-003 decomposition ``f = -G^+ w + E lambda`` (eq. 9.21) of given stacked contact forces.

    Returns:
        ``(f_particular, E, lam, residual)``: ``-G^+ w`` (3n,), an orthonormal basis ``E`` of N(G)
        (3n x (3n - rank G)), ``lam = E^T (f + G^+ w)`` and ``|f - f_particular - E lam|_inf`` (zero when
        ``f`` balances ``w``).
    """
    g = as_array("G", G, (6, None))
    w = as_array("w", w, (6,))
    f = as_array("forces", forces, (None, 3)).reshape(-1)
    if f.shape[0] != g.shape[1]:
        raise ValueError(f"forces must have {g.shape[1] // 3} contacts to match G, got {f.shape[0] // 3}")
    u, s, vt = np.linalg.svd(g)
    rank = int(np.sum(s > rcond * max(s.max(initial=0.0), 1e-300)))
    e = vt[rank:].T
    f_p = -np.linalg.pinv(g, rcond=rcond) @ w
    lam = e.T @ (f - f_p)
    return f_p, e, lam, float(np.abs(f - f_p - e @ lam).max(initial=0.0))
