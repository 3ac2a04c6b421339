"""What one grasp-force solve returns (:class:`ForceSolution`) and the validated data it is solved on."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ForceSolution:
    """The result of one force-distribution problem.

    Attributes:
        forces: (n_c, 3) contact forces on the object in the contact frames, ``(f_n, f_t1, f_t2)`` (N).
        tau: (n_j,) joint torques ``J^T f + tau_u`` (N m).
        objective: ``1/2 |tau|^2`` (N^2 m^2) for ``qp``/``socp_qp``, ``sum f_n`` (N) for ``lp``/``socp``,
            evaluated at ``forces``.
        status: ``optimal``; or the solver's word for why not (``infeasible``, ``iteration_limit``, ...).
        feasible: whether ``forces`` satisfy every constraint (within ``feas_tol``). False for an
            infeasible problem, whose ``forces`` are then the relaxed (least-infeasible) ones.
        relaxed: ``forces`` come from the relaxed problem (see the module docstring).
        method: the method solved; ``solver``: which solver produced ``forces``.
        solve_time_s: wall time spent in solver calls (s), checks and assembly excluded.
        iterations: solver iterations (Clarabel); ``None`` for DAQP, whose CasADi interface does not report them.
        wrench_residual: (6,) ``G f + w`` (N, N m): zero when the object is held.
        torque_excess: (n_j,) ``max(|tau| - tau_lim, 0)`` (N m).
        max_violation: the largest constraint violation of ``forces`` (N or N m).
        solver_status: the raw status of the solver(s) consulted, for diagnosis.
    """

    forces: np.ndarray
    tau: np.ndarray
    objective: float
    status: str
    feasible: bool
    relaxed: bool
    method: str
    solver: str
    solve_time_s: float
    iterations: int | None
    wrench_residual: np.ndarray
    torque_excess: np.ndarray
    max_violation: float
    solver_status: dict[str, str] = field(default_factory=dict)


@dataclass
class _Problem:
    """Validated data of one solve (stacked force ordering)."""

    g: np.ndarray
    j: np.ndarray
    w: np.ndarray
    mu: np.ndarray
    tau_lim: np.ndarray
    tau_offset: np.ndarray
