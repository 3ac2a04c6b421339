"""Solving the grasp NLP of seed 002 with ipopt, and its points (:class:`dexgym.planner.nlp.GraspNLP`).

* :class:`GraspSolution` -- a grasp: a solution (or a sensitivity step's point) with its multipliers and
  diagnostics;
* :class:`GraspNLPSolving` -- the mixin of :class:`~dexgym.planner.nlp.GraspNLP` that builds the ipopt solvers
  (cold and warm-start variants, cached per iteration cap), solves and unpacks their results.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np


@dataclass
class GraspSolution:
    """A grasp of the NLP: a solution (or a predicted point) with its multipliers and diagnostics.

    Attributes:
        x, p: decision variables and parameters.
        lam_g, lam_x: multipliers (CasADi's sign convention: ``grad f + J_g^T lam_g + lam_x = 0``).
        objective: ``z``; terms: the objective's terms (``force``, ``inv_manipulability``,
            ``joint_range``, ``reg``, and ``thesis`` = w1 F + w2/M + w3 Q, eq. 4.8 proper).
        violation: the largest constraint/bound violation (constraint units).
        status: ipopt's return status, or ``predicted``/``corrected`` for sensitivity steps.
        iterations: ipopt iterations (0 for sensitivity steps); solve_time_s: wall time (s).
        g: the constraint values at ``x`` when known.
        active: the active set a sensitivity step carried to this point
            (:class:`~dexgym.planner.sensitivity.ActiveSet`); None for ipopt's points.
    """

    x: np.ndarray
    p: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    objective: float
    terms: dict[str, float]
    violation: float
    status: str
    iterations: int = 0
    solve_time_s: float = 0.0
    g: np.ndarray | None = None
    active: Any = None

    @property
    def success(self) -> bool:
        return self.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level", "predicted", "corrected")


class GraspNLPSolving:
    """Mixin of :class:`~dexgym.planner.nlp.GraspNLP`: its ipopt solvers, solves and points (it reads ``nlp``,
    ``lbx``/``ubx``/``lbg``/``ubg``, ``options``, ``layout`` and the evaluation methods)."""

    def solver(self, warm: bool, max_iter: int = 400) -> Any:
        """The ipopt ``nlpsol`` (cold or warm-start options, an iteration cap), built once per variant."""
        key = (warm, int(max_iter))
        if key not in self._solvers:
            ipopt = {
                "print_level": 0,
                "tol": 1e-8,
                "acceptable_tol": 1e-6,
                "max_iter": int(max_iter),
                "mu_strategy": "adaptive",
                "linear_solver": "mumps",
            }
            if warm:
                ipopt |= {
                    "warm_start_init_point": "yes",
                    "warm_start_bound_push": 1e-9,
                    "warm_start_bound_frac": 1e-9,
                    "warm_start_slack_bound_push": 1e-9,
                    "warm_start_slack_bound_frac": 1e-9,
                    "warm_start_mult_bound_push": 1e-9,
                    "mu_init": 1e-5,
                }
            ipopt |= self.options.ipopt
            opts = {"ipopt": ipopt, "print_time": False, "error_on_fail": False}
            name = f"grasp_{'warm' if warm else 'cold'}_{int(max_iter)}"
            self._solvers[key] = ca.nlpsol(name, "ipopt", self.nlp, opts)
        return self._solvers[key]

    def solve(
        self,
        p: np.ndarray,
        x0: np.ndarray,
        lam_g0: np.ndarray | None = None,
        lam_x0: np.ndarray | None = None,
        max_iter: int = 400,
    ) -> GraspSolution:
        """Solve the NLP at parameters ``p`` from ``x0`` with ipopt (warm-started when multipliers are given)."""
        warm = lam_g0 is not None
        solver = self.solver(warm, max_iter)
        args = {"x0": x0, "p": p, "lbx": self.lbx, "ubx": self.ubx, "lbg": self.lbg, "ubg": self.ubg}
        if warm:
            args["lam_g0"] = lam_g0
            args["lam_x0"] = lam_x0 if lam_x0 is not None else np.zeros(self.layout.nx)
        t0 = time.perf_counter()
        sol = solver(**args)
        dt = time.perf_counter() - t0
        stats = solver.stats()
        x = np.asarray(sol["x"]).ravel()
        return GraspSolution(
            x=x,
            p=np.asarray(p, dtype=float).copy(),
            lam_g=np.asarray(sol["lam_g"]).ravel(),
            lam_x=np.asarray(sol["lam_x"]).ravel(),
            objective=float(sol["f"]),
            terms=self.terms(x, p),
            violation=self.violation(x, p),
            status=str(stats.get("return_status", "unknown")),
            iterations=int(stats.get("iter_count", 0)),
            solve_time_s=dt,
            g=np.asarray(sol["g"]).ravel(),
        )

    def point(
        self,
        x: np.ndarray,
        p: np.ndarray,
        lam_g: np.ndarray,
        lam_x: np.ndarray,
        status: str,
        g: np.ndarray | None = None,
    ) -> GraspSolution:
        """A :class:`GraspSolution` for a point not produced by ipopt (a sensitivity step)."""
        terms = self.terms(x, p)
        return GraspSolution(
            x=np.asarray(x, dtype=float).copy(),
            p=np.asarray(p, dtype=float).copy(),
            lam_g=np.asarray(lam_g, dtype=float).copy(),
            lam_x=np.asarray(lam_x, dtype=float).copy(),
            objective=terms["z"],
            terms=terms,
            violation=self.violation(x, p),
            status=status,
            g=None if g is None else np.asarray(g, dtype=float).copy(),
        )
