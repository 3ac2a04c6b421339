"""A manipulation as a sequence of grasps (seed 002, section 4.2 and figure 4-1).

Given the first grasp (solved with ipopt) and the desired object motion, each next grasp is predicted
from the last by the parametric sensitivity, ``x_{k+1} = x_k + (dx*/da) da`` (eq. 4.24), plus the
optional corrector (:class:`~dexgym.planner.sensitivity.KKTSensitivity`). ``method="resolve"`` re-solves
every grasp with a warm-started ipopt instead: the reference the sensitivity path is compared with.

**Kept contacts.** The NLP's contact points are free decision variables; along a manipulation they are
anchored to the material points of the first grasp by the ``w_keep`` term (see :mod:`dexgym.planner.nlp`):
with forces inside the friction cones the contacts stick, so a plan whose contacts slid over the object
would not move it -- for the seed-002 cylinder, a translation along or a rotation about its axis would leave
the hand still and the object with it. ``w_keep = 0`` gives the thesis's NLP exactly.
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
        nlp: the grasp NLP.
        method: ``sensitivity`` (predictor-corrector steps) or ``resolve`` (warm-started ipopt every step).
        corrector_iterations: corrector iterations per sensitivity step (0: the thesis's pure predictor).
        w_keep: weight of the contact-keeping term during the manipulation (0: the thesis's NLP).
        fallback_violation: a sensitivity step whose constraint violation exceeds this is replaced by a
            warm ipopt solve (counted in ``stats.fallbacks``); ``inf`` never falls back.
        fallback_max_iter: the iteration cap of those fallback solves (an infeasible pose fails fast).
    """

    def __init__(
        self,
        nlp: GraspNLP,
        method: str = "sensitivity",
        corrector_iterations: int = 1,
        w_keep: float = 100.0,
        fallback_violation: float = np.inf,
        fallback_max_iter: int = 60,
    ) -> None:
        if method not in METHODS:
            raise ValueError(f"method={method!r} is not a planning method; expected one of {list(METHODS)}")
        if not (np.isfinite(w_keep) and w_keep >= 0):
            raise ValueError(f"w_keep={w_keep!r} must be a non-negative weight")
        self.nlp = nlp
        self.method = method
        self.w_keep = float(w_keep)
        self.fallback_violation = float(fallback_violation)
        self.fallback_max_iter = int(fallback_max_iter)
        self.sensitivity = KKTSensitivity(nlp, corrector_iterations=corrector_iterations)
        self.stats = PlanStats()

    def first_grasp(
        self,
        a0: np.ndarray,
        rot0: np.ndarray,
        theta_guess: np.ndarray,
        contacts_obj: np.ndarray | None = None,
        mass_kg: float | None = None,
        mu: float | None = None,
    ) -> GraspSolution:
        """The first grasp at pose ``a0`` (ipopt from the posture ``theta_guess``).

        With ``contacts_obj`` ((n_f, 3) object-frame points: the contacts the hand holds the object by),
        the grasp is the optimum with its contacts kept there (``w_keep``), the start of a manipulation;
        without, the thesis's free grasp.
        """
        nlp = self.nlp
        keep = contacts_obj is not None
        p = nlp.parameters(a0, rot0, c_ref=contacts_obj, w_keep=self.w_keep if keep else 0.0, mass_kg=mass_kg, mu=mu)
        x0 = nlp.initial_guess(theta_guess, p)
        if keep:  # start on the held contacts
            x0[nlp.layout.x["u"]] = np.concatenate(
                [nlp.surface.project(c, i) for i, c in enumerate(np.asarray(contacts_obj, dtype=float))]
            )
        return nlp.solve(p, x0)

    def anchored(self, sol: GraspSolution) -> GraspSolution:
        """``sol`` re-solved with its own contacts kept (the start of a manipulation from a free grasp)."""
        nlp = self.nlp
        p = nlp.parameters(
            nlp.pose_of(sol.p),
            np.asarray(sol.p[nlp.layout.p["rot0"]]).reshape(3, 3),
            c_ref=nlp.contact_points_object(sol.x),
            w_keep=self.w_keep,
            mass_kg=float(sol.p[nlp.layout.p["mass"]][0]),
            mu=float(sol.p[nlp.layout.p["mu"]][0]),
        )
        return nlp.solve(p, sol.x, sol.lam_g, sol.lam_x)

    def step(self, sol: GraspSolution, a_new: np.ndarray) -> GraspSolution:
        """The next grasp, at pose ``a_new``."""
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
