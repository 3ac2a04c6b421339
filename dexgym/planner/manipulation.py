"""A manipulation as a sequence of grasps (seed 002, section 4.2 and figure 4-1).

Given the first grasp (solved with ipopt) and the desired object motion, each next grasp is predicted
from the last by the parametric sensitivity, ``x_{k+1} = x_k + (dx*/da) da`` (eq. 4.24), plus the
optional corrector (:class:`~dexgym.planner.sensitivity.KKTSensitivity`). ``method="resolve"`` re-solves
every grasp with a warm-started ipopt instead: the reference the sensitivity path is compared with.

**Contacts.** With the thesis's NLP (``contact_model="free"``) the contact points are free on the surface at
every pose: the plan is a sequence of optimal grasps, and its contacts slide over the object -- which
contacts inside their friction cones do not do, so the simulated hand cannot execute such a plan (a
translation along or a rotation about the cylinder's axis leaves the object where it is). With
``contact_model="rolling"`` (:mod:`dexgym.planner.contacts`) every step keeps the held contacts rolling
without slipping: after each step the held contacts advance to the new grasp's own contacts
(:meth:`~dexgym.planner.GraspNLP.with_held_contacts`), so the plan integrates the rolling kinematics and
every grasp of it is one the hand reaches from the last without sliding. A pose it cannot reach that way is
*infeasible* (:attr:`SensitivityPlanner.step`'s result fails), never a sliding plan.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from dexgym.planner.nlp import GraspNLP, GraspSolution
from dexgym.planner.sensitivity import KKTSensitivity

METHODS = ("sensitivity", "resolve")


@dataclass
class PlanStats:
    """Counters of a planner's steps."""

    steps: int = 0
    fallbacks: int = 0
    step_time_s: list[float] = field(default_factory=list)


class SensitivityPlanner:
    """Plan grasps along an object motion with the sensitivity of the grasp NLP.

    Args:
        nlp: the grasp NLP (its ``contact_model`` decides whether the contacts roll or are free).
        method: ``sensitivity`` (predictor-corrector steps) or ``resolve`` (warm-started ipopt every step).
        corrector_iterations: corrector iterations per sensitivity step (0: the thesis's pure predictor).
        fallback_violation: a sensitivity step whose constraint violation exceeds this is replaced by a
            warm ipopt solve (counted in ``stats.fallbacks``); ``inf`` never falls back.
        fallback_max_iter: the iteration cap of those fallback solves (an infeasible pose fails fast).
        hessian_refresh: the KKT matrix re-evaluated every this many steps (1: every step, the exact sensitivity;
            :class:`~dexgym.planner.sensitivity.KKTSensitivity`).
    """

    def __init__(
        self,
        nlp: GraspNLP,
        method: str = "sensitivity",
        corrector_iterations: int = 1,
        fallback_violation: float = np.inf,
        fallback_max_iter: int = 60,
        hessian_refresh: int = 1,
    ) -> None:
        if method not in METHODS:
            raise ValueError(f"method={method!r} is not a planning method; expected one of {list(METHODS)}")
        self.nlp = nlp
        self.method = method
        self.rolling = nlp.contact_model == "rolling"
        self.fallback_violation = float(fallback_violation)
        self.fallback_max_iter = int(fallback_max_iter)
        self.sensitivity = KKTSensitivity(
            nlp, corrector_iterations=corrector_iterations, hessian_refresh=hessian_refresh
        )
        self.stats = PlanStats()

    def first_grasp(
        self,
        a0: np.ndarray,
        rot0: np.ndarray,
        theta_guess: np.ndarray,
        held: tuple[np.ndarray, np.ndarray] | None = None,
        mass_kg: float | None = None,
        mu: float | None = None,
    ) -> GraspSolution:
        """The first grasp at pose ``a0`` (ipopt from the posture ``theta_guess``).

        ``held``: ``(c_ref, d_ref)``, the contacts the hand holds the object by ((n_f, 3) object-frame points and
        the same points in the fingertip frames); a rolling NLP needs them (its grasp is then the optimum reached
        from them without slipping), the free NLP ignores them.
        """
        nlp = self.nlp
        c_ref, d_ref = held if held is not None else (None, None)
        p = nlp.parameters(a0, rot0, c_ref=c_ref, d_ref=d_ref, mass_kg=mass_kg, mu=mu)
        x0 = nlp.initial_guess(theta_guess, p)
        if c_ref is not None:  # start on the held contacts
            x0[nlp.layout.x["u"]] = np.concatenate(
                [nlp.surface.project(c, i) for i, c in enumerate(np.asarray(c_ref, dtype=float))]
            )
        return self.hold_own_contacts(nlp.solve(p, x0))

    def anchored(self, sol: GraspSolution, source: GraspNLP | None = None) -> GraspSolution:
        """``sol`` as the start of a manipulation: re-solved from its own contacts (for a rolling NLP), its held
        contacts set to them. ``source``: the NLP ``sol`` solves, if not this one (e.g. the free NLP of the same
        hand and object, whose optimum is the thesis's grasp)."""
        nlp = self.nlp
        source = source or nlp
        x, lam_x = (sol.x, sol.lam_x) if source is nlp else nlp.decision_from(sol.x, sol.p, source)
        p = nlp.with_held_contacts(sol.p, *nlp.held_contacts(x, sol.p))
        lam_g = nlp.constraint_multipliers(sol.lam_g, source)
        return self.hold_own_contacts(nlp.solve(p, x, lam_g, lam_x))

    def hold_own_contacts(self, sol: GraspSolution) -> GraspSolution:
        """A rolling plan's grasp with its held contacts advanced to its own contacts (the next step's start).

        The rolling rows are exactly zero there, every other constraint unchanged: the point stays feasible and
        keeps its multipliers (the next corrector absorbs the O(step) change of the rows' Jacobian).
        """
        if not self.rolling or not np.all(np.isfinite(sol.x)):
            return sol
        nlp = self.nlp
        sol.p = nlp.with_held_contacts(sol.p, *nlp.held_contacts(sol.x, sol.p))
        sol.g = nlp.constraints(sol.x, sol.p)
        sol.violation = nlp.violation(sol.x, sol.p, sol.g)
        return sol

    def step(self, sol: GraspSolution, a_new: np.ndarray) -> GraspSolution:
        """The next grasp, at pose ``a_new`` (its ``success`` and ``violation`` say whether it is feasible)."""
        t0 = time.perf_counter()
        if self.method == "resolve":
            out = self.nlp.solve(self.nlp.with_pose(sol.p, a_new), sol.x, sol.lam_g, sol.lam_x)
        else:
            out = self.sensitivity.step(sol, a_new)
            if out.violation > self.fallback_violation or not np.all(np.isfinite(out.x)):
                self.stats.fallbacks += 1
                out = self.nlp.solve(
                    self.nlp.with_pose(sol.p, a_new), sol.x, sol.lam_g, sol.lam_x, max_iter=self.fallback_max_iter
                )
        out = self.hold_own_contacts(out)
        self.stats.steps += 1
        self.stats.step_time_s.append(time.perf_counter() - t0)
        return out

    def plan(self, sol0: GraspSolution, a_target: np.ndarray, n_steps: int) -> list[GraspSolution]:
        """Grasps at ``n_steps`` poses evenly spaced from ``sol0``'s pose to ``a_target`` (``sol0`` first)."""
        if n_steps < 1:
            raise ValueError(f"n_steps={n_steps!r} must be at least 1")
        a0 = self.nlp.pose_of(sol0.p)
        out = [sol0]
        for k in range(1, n_steps + 1):
            out.append(self.step(out[-1], a0 + (np.asarray(a_target) - a0) * k / n_steps))
        return out
