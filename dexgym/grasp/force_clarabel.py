"""The Clarabel path of :class:`~dexgym.grasp.force_optimizer.ForceOptimizer`: the exact-cone methods (``socp``,
``socp_qp``), the fallback when DAQP fails on a pyramid method, and the relaxed (least-infeasible) problem of an
infeasible one (see :mod:`dexgym.grasp.force_optimizer`'s docstring, "Certified results").
"""

from __future__ import annotations

import numpy as np

from dexgym.grasp._clarabel import ClarabelForm
from dexgym.grasp.force_solution import ForceSolution, _Problem


class ClarabelPath:
    """Mixin of :class:`~dexgym.grasp.force_optimizer.ForceOptimizer` (needs its sizes, ``cone``,
    ``objective_kind``, ``relax_weight``, ``feas_tol``, ``_forms``, ``_violation`` and ``_result``)."""

    def _infeasible_unrelaxed(self, p: _Problem, t_solve: float, raw: dict[str, str]) -> ForceSolution:
        """The result of ``solve(..., relax=False)`` for a problem DAQP reports infeasible: no forces."""
        nan = np.full(self.n_vars, np.nan)
        sol = self._result(
            p,
            nan,
            np.full(self.n_joints, np.nan),
            np.full(6, np.nan),
            "infeasible",
            False,
            False,
            "daqp",
            t_solve,
            None,
            np.inf,
            raw,
        )
        sol.torque_excess = np.full(self.n_joints, np.nan)
        return sol

    # ------------------------------------------------------------------ Clarabel (exact cones, fallback)
    def _run_clarabel(self, p: _Problem, relaxed: bool) -> tuple[np.ndarray, str, float, int]:
        form = self._forms.get(relaxed)
        if form is None:
            form = ClarabelForm(self.n_contacts, self.n_joints, self.n_edges, self.cone, self.objective_kind, relaxed)
            self._forms[relaxed] = form
        lever = self._lever_arm(p.g) if relaxed else 1.0
        return form.solve(p.g, p.j, p.w, p.mu, p.tau_lim, p.tau_offset, lever, self.relax_weight)

    def _solve_clarabel(self, p: _Problem) -> ForceSolution:
        x, status, elapsed, iters = self._run_clarabel(p, relaxed=False)
        raw = {"clarabel": status}
        f = x[: self.n_vars]
        viol = self._violation(p, f)
        if status in ("optimal", "almost_optimal") and viol <= self.feas_tol * (1.0 + np.max(np.abs(f))):
            tau = p.j.T @ f + p.tau_offset
            res = p.g @ f + p.w
            return self._result(p, f, tau, res, status, True, False, "clarabel", elapsed, iters, viol, raw)
        return self._solve_clarabel_relaxed(p, status, elapsed, iters, raw)

    def _solve_clarabel_relaxed(
        self, p: _Problem, status: str, elapsed: float, iters: int, raw: dict[str, str]
    ) -> ForceSolution:
        """The least-infeasible forces (Clarabel, relaxed problem) after a solver's verdict ``status``."""
        xr, status_r, elapsed_r, iters_r = self._run_clarabel(p, relaxed=True)
        raw = {**raw, "clarabel_relaxed": status_r}
        f = xr[: self.n_vars]
        tau = p.j.T @ f + p.tau_offset
        viol = self._violation(p, f)
        out_status = "infeasible" if status in ("infeasible", "almost_infeasible") else status
        feasible = viol <= self.feas_tol * (1.0 + np.max(np.abs(f)))
        if feasible and out_status == "infeasible":
            feasible = False  # the solver proved infeasibility; the residual is below tolerance only
        res = p.g @ f + p.w
        t_all, it_all = elapsed + elapsed_r, iters + iters_r
        return self._result(p, f, tau, res, out_status, bool(feasible), True, "clarabel", t_all, it_all, viol, raw)

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _lever_arm(g: np.ndarray) -> float:
        """Largest contact lever arm |c_i - p| (m) read off G (|S(r)|_F = sqrt(2) |r|), at least 1 mm."""
        n = g.shape[1] // 3
        blocks = g[3:].reshape(3, n, 3)
        return max(float(np.sqrt((blocks**2).sum(axis=(0, 2))).max()) / np.sqrt(2.0), 1e-3)
