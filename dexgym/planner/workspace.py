"""Where a hand holds an object with the most room to move: the in-hand tasks' reference grasp placement.

A grasp of the seed-002 NLP (:class:`~dexgym.planner.GraspNLP`) whose joints sit at their limits cannot move the
object in every direction: with contacts that roll without slipping (:mod:`dexgym.planner.contacts`) the joints
follow from the object's pose, so a joint at a limit blocks every motion that needs it to go further. This
module finds the object pose (position and orientation in the palm frame) whose grasp keeps the *smallest joint
margin* largest::

    max_{x, a, t}  t - w z(x, a)    s.t.  the grasp NLP's constraints at pose a (tightened kinematic margins),
                                          theta_min + t <= theta <= theta_max - t

with ``z`` the thesis objective (eq. 4.8, its manipulability and joint-range indices, eqs. 4.5-4.7) as a small
tie-breaker (``w``). Multi-started ipopt; the result is data for :class:`dexgym.hands.InHandStart`
(``benchmarks/in_hand_workspace.py`` prints it for each shipped hand and object).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dexgym.planner.nlp import GraspNLP


@dataclass
class Placement:
    """The result of :func:`most_dexterous_placement`.

    Attributes:
        offset_m: object centre relative to the search centre (palm frame, m).
        angles_rad: object rotation from the reference orientation (the planner's pose angles, rad).
        joint_margin_rad: the grasp's least joint margin.
        theta: the grasp's actuated joint angles (rad).
        x: the grasp (the NLP's decision vector at the pose).
        status: ipopt's status of the best start.
    """

    offset_m: np.ndarray
    angles_rad: np.ndarray
    joint_margin_rad: float
    theta: np.ndarray
    x: np.ndarray
    status: str


def most_dexterous_placement(
    nlp: GraspNLP,
    centre_m: np.ndarray,
    rot0: np.ndarray,
    max_offset_m: float = 0.04,
    max_angle_rad: float = np.pi / 2,
    starts: int = 10,
    tie_break: float = 0.01,
    seed: int = 0,
) -> Placement | None:
    """The object pose near ``centre_m`` whose grasp (of ``nlp``) has the largest least joint margin.

    Args:
        nlp: a free-contact grasp NLP; its options' kinematic margins (pad cone, gaps, ordering) apply, its
            joint margin is replaced by the maximised one.
        centre_m: the search centre (palm frame, m) and ``rot0`` the reference orientation.
        max_offset_m / max_angle_rad: bounds of the pose search (per axis).
        starts: random starts (object pose and a posture between the open and closed poses).
        tie_break: weight of the thesis objective.
        seed: seed of the starts.

    Returns:
        The best :class:`Placement`, or None when no start converged.
    """
    lay = nlp.layout
    pose = ca.SX.sym("a", 6)
    margin = ca.SX.sym("t")
    p_fixed = ca.DM(nlp.parameters(np.concatenate([centre_m, np.zeros(3)]), rot0))
    p_sym = ca.vertcat(pose, p_fixed[6:])
    z = ca.substitute(nlp._z, nlp._p, p_sym)
    g = ca.substitute(nlp._g, nlp._p, p_sym)
    theta = nlp._x[lay.x["theta"]]
    lo, hi = nlp.ranges.T
    g_margin = ca.vertcat(theta - ca.DM(lo) - margin, ca.DM(hi) - theta - margin)
    solver = ca.nlpsol(
        "placement",
        "ipopt",
        {"x": ca.vertcat(nlp._x, pose, margin), "f": -margin + tie_break * z, "g": ca.vertcat(g, g_margin)},
        {"ipopt": {"print_level": 0, "max_iter": 3000, "tol": 1e-7}, "print_time": False},
    )
    lbx_x, ubx_x = nlp.lbx.copy(), nlp.ubx.copy()
    lbx_x[lay.x["theta"]], ubx_x[lay.x["theta"]] = lo, hi
    bound = np.array([max_offset_m] * 3 + [max_angle_rad] * 3)
    lbx = np.concatenate([lbx_x, np.concatenate([centre_m, np.zeros(3)]) - bound, [0.0]])
    ubx = np.concatenate([ubx_x, np.concatenate([centre_m, np.zeros(3)]) + bound, [0.5 * (hi - lo).min()]])
    lbg = np.concatenate([nlp.lbg, np.zeros(g_margin.shape[0])])
    ubg = np.concatenate([nlp.ubg, np.full(g_margin.shape[0], np.inf)])
    pinv = np.linalg.pinv(nlp.C)
    theta_open, theta_close = pinv @ nlp.hand.open_pose, pinv @ nlp.hand.close_pose
    rng = np.random.default_rng(seed)
    best: Placement | None = None
    for _ in range(starts):
        a = np.concatenate([centre_m + rng.uniform(-0.5, 0.5, 3) * max_offset_m, rng.uniform(-1, 1, 3) * bound[3:]])
        p = nlp.parameters(a, rot0)
        x0 = nlp.initial_guess(theta_open + rng.uniform(0.05, 0.4) * (theta_close - theta_open), p)
        out = solver(x0=np.concatenate([x0, a, [0.0]]), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        status = str(solver.stats()["return_status"])
        if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            continue
        sol = np.asarray(out["x"]).ravel()
        x, a_best, t = sol[: lay.nx], sol[lay.nx : lay.nx + 6], float(sol[-1])
        if best is None or t > best.joint_margin_rad:
            best = Placement(a_best[:3] - centre_m, a_best[3:], t, x[lay.x["theta"]].copy(), x, status)
    return best
