"""The object motions a grasp admits to first order: the grasp's *mobility* under its contact model.

A grasp of the NLP (:class:`dexgym.planner.GraspNLP`) is a point ``x`` of its equality constraints ``h(x, a) =
0`` (fingertips on the surface, equilibrium, rolling, and for a synergy hand the servo set-points in the synergy
subspace) at the object pose ``a``. The pose changes ``da`` the hand can make to first order are those for which
some ``dx`` keeps the constraints::

    J_x dx + J_a da = 0,      the admitted motions  M = { da : J_a da in range(J_x) }

(for an NLP whose pose is a decision variable, block ``pose`` of ``x``, the pose rows of ``null(J_x)``). Its
dimension is the number of independent object motions the hand can command at that grasp: 6 for a hand that can
put the object anywhere near, fewer for one that cannot. Active inequalities (a joint at its limit, a force on its
cone) can only lower it, so the equalities give an upper bound.

The count behind the synergy hand (issue 14): under rolling contacts each of the k contacts adds 3 surface and
2 rolling equations and 2 contact coordinates, the equilibrium 6 equations and 3k forces; the n_a joints are
matched by n_a servo equations ``theta + tau / kp = qbar + P^T sigma`` once the set-points are restricted to n_s
synergies. Counting, ``n_a + 5k + n_s + 6`` unknowns (with the pose) against ``n_a + 5k + 6`` equations leave
``n_s`` free: the object's motions span at most ``n_s`` dimensions -- 4 of the pose's 6 for the 4-synergy hand --
whatever the solver. With free (sliding) contacts the 2k rolling equations drop out and every pose direction is
admitted again, which is how the thesis planned its synergy rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dexgym.planner.nlp import POSE_UNITS, GraspNLP


@dataclass(frozen=True)
class Mobility:
    """The admitted object motions of one grasp.

    Attributes:
        rank: their dimension (0-6).
        singular_values: the singular values of the admitted directions' projection onto the pose (scaled units:
            1 mm, 1 deg), largest first; the ``rank`` first are above the tolerance.
        directions: (6, rank) orthonormal basis of the admitted pose directions, scaled units.
        equalities: the equality constraints counted; variables: the decision variables.
    """

    rank: int
    singular_values: np.ndarray
    directions: np.ndarray
    equalities: int
    variables: int

    def outside(self, delta: np.ndarray) -> np.ndarray:
        """The part (6, scaled units: mm, deg) of a pose change ``delta`` (6: m, rad) no admitted motion makes."""
        d = np.asarray(delta, dtype=float) / np.asarray(POSE_UNITS)
        return d - self.directions @ (self.directions.T @ d)

    def residual(self, delta: np.ndarray) -> float:
        """The share (0-1) of a pose change ``delta`` (6: m, rad) outside the admitted motions, in scaled units."""
        norm = float(np.linalg.norm(np.asarray(delta, dtype=float) / np.asarray(POSE_UNITS)))
        return 0.0 if norm == 0.0 else float(np.linalg.norm(self.outside(delta)) / norm)


class MobilityAnalysis:
    """:class:`Mobility` of the grasps of one NLP (its constraint Jacobians built once).

    Args:
        nlp: the grasp NLP.
        rtol: the rank tolerance: a direction of the constraints' null space counts above ``rtol`` times the
            largest singular value of the Jacobian, and an admitted pose direction above ``rtol`` (the projection
            of an orthonormal null basis onto the pose has singular values of at most 1).
    """

    def __init__(self, nlp: GraspNLP, rtol: float = 1e-6) -> None:
        if not (np.isfinite(rtol) and 0.0 < rtol < 1.0):
            raise ValueError(f"rtol={rtol!r} must be in (0, 1)")
        self.nlp, self.rtol = nlp, float(rtol)
        self.equality = np.asarray(nlp.lbg == nlp.ubg)
        x, p, g = nlp._x, nlp._p, nlp._g
        self._jac = ca.Function("mobility_jac", [x, p], [ca.densify(ca.jacobian(g, x)), ca.densify(ca.jacobian(g, p))])

    def __call__(self, x: np.ndarray, p: np.ndarray) -> Mobility:
        """The mobility of the grasp ``x`` at the parameters ``p``."""
        nlp = self.nlp
        jx, jp = (m.full()[self.equality] for m in self._jac(x, p))
        units = np.asarray(POSE_UNITS)
        if "pose" in nlp.layout.x:  # the pose is a decision variable: the pose rows of null(J_x)
            scale = np.ones(jx.shape[1])
            scale[nlp.layout.x["pose"]] = units
            full, pose_rows = jx * scale, np.arange(jx.shape[1])[nlp.layout.x["pose"]]
        else:  # the pose is the parameter a: null([J_x, J_a])'s da rows
            full = np.hstack([jx, jp[:, nlp.layout.p["a"]] * units])
            pose_rows = np.arange(jx.shape[1], full.shape[1])
        _, s, vt = np.linalg.svd(full)
        rank_j = int((s > self.rtol * s[0]).sum()) if s.size else 0
        null = vt[rank_j:].T
        u, sv, _ = np.linalg.svd(null[pose_rows], full_matrices=False)
        rank = int((sv > self.rtol * max(1.0, sv[0])).sum()) if sv.size else 0
        return Mobility(rank, sv, u[:, :rank], int(jx.shape[0]), int(jx.shape[1]))
