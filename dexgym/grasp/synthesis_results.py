"""The results of seed 003's grasp synthesis (:class:`dexgym.grasp.synthesis.GraspSynthesis`).

* :class:`StageResult` -- one solved problem (the task-specific or the robust grasp), checked numerically;
* :class:`SynthesizedGrasp` -- both stages, the regions and the timings of :meth:`GraspSynthesis.solve
  <dexgym.grasp.synthesis.GraspSynthesis.solve>`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dexgym.grasp.icr import ICRResult


@dataclass
class StageResult:
    """One solved synthesis problem.

    Attributes:
        theta: (n_a,) actuated joint angles (rad).
        object_pos_palm: (3,) object centre in the palm frame (m); object_yaw_rad: its yaw about the world vertical.
        contacts_obj / normals_in_obj / tangents_obj: (n_f, 3) contacts, inward normals, first tangents
            (object frame).
        q_depth: ``-d_Q`` of the grasp (exact, from the hull; > 0: force closure).
        compatibility: the compatibility index c (N^2 / (N m)^2).
        status: ipopt's return status; iterations; solve_time_s (ipopt's wall time, s).
        violation: largest constraint violation at the solution; violations: per constraint group.
        nlp_depth: the task problem's own ``s`` (its Q depth; None for the robust problem).
    """

    theta: np.ndarray
    object_pos_palm: np.ndarray
    object_yaw_rad: float
    contacts_obj: np.ndarray
    normals_in_obj: np.ndarray
    tangents_obj: np.ndarray
    q_depth: float
    compatibility: float
    status: str
    iterations: int
    solve_time_s: float
    violation: float
    violations: dict[str, float] = field(default_factory=dict)
    nlp_depth: float | None = None

    @property
    def pose(self) -> np.ndarray:
        """(4,) the placement: palm-frame position and yaw."""
        return np.r_[self.object_pos_palm, self.object_yaw_rad]

    @property
    def success(self) -> bool:
        return self.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and self.violation < 1e-5


@dataclass
class SynthesizedGrasp:
    """The result of :meth:`GraspSynthesis.solve`: both stages, the regions and timings.

    Attributes:
        task_stage: eqs. 9.10-9.14; robust_stage: eqs. 9.15-9.18 (None if infeasible at every search fraction).
        icr: the regions of the task grasp that the robust grasp's deviated contacts were held in.
        final_icr: the regions of the chosen grasp (sizes reported per contact).
        search_fraction: the ``rho / s*`` used.
        deviation_m: the deviation (9.18) holds for (0: no robust grasp was found).
        deviated_inside: whether every deviated contact of the chosen grasp passes condition (*).
        build_time_s: building both NLPs; solve_time_s: both ipopt solves.
    """

    task_stage: StageResult
    robust_stage: StageResult | None
    icr: ICRResult | None
    final_icr: ICRResult | None
    search_fraction: float
    deviation_m: float
    deviated_inside: bool
    build_time_s: float
    solve_time_s: float

    @property
    def grasp(self) -> StageResult:
        """The chosen grasp: the robust one when it was found, else the task-specific one."""
        return self.robust_stage if self.robust_stage is not None and self.robust_stage.success else self.task_stage
