"""Mapping human to robot motion with functional anthropomorphism (seed 003, section 9.3.2).

Seed 003 maps recorded human arm-hand motion onto the robot by solving, per sample, the NLP

    min_q  w_x sum_i |x_i(q) - x_goal,i|^2 + w_o sum_i d_o(h_i(q), h_goal,i) + w_D D(q)      (9.5, 9.6)
    s.t.   q^- <= q <= q^+                                                                   (9.7)

with ``d_o`` the distance of two orientations on S^3 taking the antipodal quaternion into account
(eqs. 9.1-9.2) and ``D = sum_j |s_elbow - s_j|^2`` the squared distances of the human elbow from the
robot's joint positions (eq. 9.4): *functional anthropomorphism* -- the task (the end effector's
pose) first, then the posture as human-like as the robot allows.

Here the end effector is the palm frame (m = 1: the hand's own joints are set by the hand's
trajectory, not by fingertip goals), the robot points of eq. 9.4 are the origins of the arm's
elbow joint frames (the PA10's E1 axis: "excluding the shoulder and the end effector"), and the
orientation distance enters as ``sin^2(d_o)``: with ``d_o = arccos|<h, h_goal>|`` (9.1-9.2),
``sin^2(d_o) = 1 - <h, h_goal>^2 = (3 - tr(R_goal^T R(q))) / 4`` -- the same minimisers as d_o,
antipodal-invariant, and differentiable at d_o = 0 (arccos is not). The NLP is built once in
CasADi over the arm's own DH rows (:class:`~dexgym.arms.kinematics.ArmHandKinematics`, the same
rows the simulator steps) and solved with IPOPT, warm-started along a trajectory.

Where there is no human: :func:`human_elbow` places the elbow as a person's would be for the same
shoulder and wrist -- on the circle of elbow positions the two segment lengths allow, turned
``swivel_rad`` out from its lowest point (people keep the elbow low and away from the body); the
demonstrations of :mod:`dexgym.planner.demonstrations` are generated with it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dexgym.arms.kinematics import ArmHandKinematics


@dataclass(frozen=True)
class MappingWeights:
    """The weights of eq. 9.5.

    Attributes:
        position: w_RAHx (1/m^2) on the palm position error.
        orientation: w_RAHo on sin^2 of the orientation distance (9.2).
        elbow: w_D (1/m^2) on the anthropomorphism criterion D (9.4).
    """

    position: float = 1000.0
    orientation: float = 50.0
    elbow: float = 5.0


@dataclass
class MappingResult:
    """A solution of eq. 9.6: arm joints (rad) and the residual errors."""

    q: np.ndarray
    position_error_m: float
    orientation_error_rad: float
    elbow_distance_m: float
    success: bool


def orientation_distance(r1: np.ndarray, r2: np.ndarray) -> float:
    """Seed 003's eq. 9.2: the angle (rad) on S^3 between two orientations, antipodes identified.

    ``arccos(|<h1, h2>|)`` for the quaternions of two rotation matrices: half the rotation angle between them.
    """
    c = np.clip((np.trace(np.asarray(r1).T @ np.asarray(r2)) + 1.0) / 4.0, 0.0, 1.0)  # <h1, h2>^2
    return float(np.arccos(np.sqrt(c)))


def human_elbow(
    shoulder_m: np.ndarray,
    wrist_m: np.ndarray,
    upper_arm_m: float,
    forearm_m: float,
    swivel_rad: float,
    lateral: np.ndarray = (0.0, -1.0, 0.0),
) -> np.ndarray:
    """Where a person's elbow is for this shoulder and wrist (m, world).

    The elbow lies on the circle of points ``upper_arm_m`` from the shoulder and ``forearm_m`` from
    the wrist; ``swivel_rad`` = 0 is the circle's lowest point, positive angles turn it towards
    ``lateral`` (away from the body: -y for a right arm whose body is at +y). A wrist out of reach
    gives the stretched arm's elbow.
    """
    s, w = np.asarray(shoulder_m, dtype=float), np.asarray(wrist_m, dtype=float)
    d = w - s
    length = float(np.linalg.norm(d))
    n = d / length
    along = (upper_arm_m**2 - forearm_m**2 + length**2) / (2.0 * length)
    along = float(np.clip(along, -upper_arm_m, upper_arm_m))
    radius = float(np.sqrt(max(upper_arm_m**2 - along**2, 0.0)))
    down = np.array([0.0, 0.0, -1.0]) - (np.array([0.0, 0.0, -1.0]) @ n) * n
    if np.linalg.norm(down) < 1e-9:  # a vertical shoulder-wrist line: any horizontal direction
        down = np.asarray(lateral, dtype=float) - (np.asarray(lateral, dtype=float) @ n) * n
    down /= np.linalg.norm(down)
    side = np.cross(n, down)
    if side @ np.asarray(lateral, dtype=float) < 0:
        side = -side
    return s + along * n + radius * (np.cos(swivel_rad) * down + np.sin(swivel_rad) * side)


class AnthropomorphicIK:
    """Seed 003's eqs. 9.5-9.7 for a palm pose and a human elbow, in CasADi/IPOPT.

    Args:
        kinematics: the arm-hand kinematics (the arm's DH rows).
        weights: the weights of eq. 9.5.
        elbow_frames: indices of the arm joint frames whose origins the elbow criterion attracts.
        max_iter: IPOPT iteration limit per solve.
    """

    def __init__(
        self,
        kinematics: ArmHandKinematics,
        weights: MappingWeights | None = None,
        elbow_frames: tuple[int, ...] = (3,),
        max_iter: int = 200,
    ) -> None:
        import casadi as ca

        self.kin = kinematics
        self.weights = weights or MappingWeights()
        self.elbow_frames = tuple(elbow_frames)
        n = kinematics.n_arm
        q = ca.SX.sym("q", n)
        p_goal = ca.SX.sym("p", 3)
        r_goal = ca.SX.sym("R", 3, 3)
        elbow = ca.SX.sym("e", 3)
        w = ca.SX.sym("w", 3)
        frames = kinematics.symbolic_arm_frames(q)
        palm = ca.mtimes(frames[-1], ca.DM(kinematics.arm.hand_mount_matrix))
        pos_err = palm[:3, 3] - p_goal
        # sin^2 of eq. 9.2's distance: (3 - tr(R_goal^T R)) / 4
        ori = (3.0 - ca.trace(ca.mtimes(r_goal.T, palm[:3, :3]))) / 4.0
        d_elbow = sum(ca.sumsqr(frames[k][:3, 3] - elbow) for k in self.elbow_frames)  # eq. 9.4
        cost = w[0] * ca.sumsqr(pos_err) + w[1] * ori + w[2] * d_elbow  # eq. 9.5
        params = ca.vertcat(p_goal, ca.reshape(r_goal, 9, 1), elbow, w)
        opts: dict[str, Any] = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": int(max_iter),
            "ipopt.tol": 1e-10,
            "ipopt.acceptable_tol": 1e-8,
        }
        self._solver = ca.nlpsol("anthropomorphic_ik", "ipopt", {"x": q, "p": params, "f": cost}, opts)
        self._lo, self._hi = kinematics.arm.joint_ranges.T

    def solve(self, palm_goal: np.ndarray, elbow_goal_m: np.ndarray, q0: np.ndarray) -> MappingResult:
        """Arm joints for a world palm pose (4x4) and a human elbow position, from the guess ``q0`` (eq. 9.6)."""
        goal = np.asarray(palm_goal, dtype=float)
        w = self.weights
        params = np.concatenate(
            [
                goal[:3, 3],
                goal[:3, :3].reshape(-1, order="F"),
                np.asarray(elbow_goal_m, float),
                [w.position, w.orientation, w.elbow],
            ]
        )
        x0 = np.clip(np.asarray(q0, dtype=float), self._lo, self._hi)
        sol = self._solver(x0=x0, p=params, lbx=self._lo, ubx=self._hi)
        q = np.asarray(sol["x"]).ravel()
        palm = self.kin.palm_pose(q)
        origins = self.kin.joint_origins(q)
        elbow_d = float(np.linalg.norm(origins[self.elbow_frames[0]] - elbow_goal_m))
        pos = float(np.linalg.norm(palm[:3, 3] - goal[:3, 3]))
        ori = 2.0 * orientation_distance(palm[:3, :3], goal[:3, :3])
        ok = bool(self._solver.stats()["success"]) or pos < 1e-4
        return MappingResult(q, pos, ori, elbow_d, ok)
