"""The symbolic problems of seed 003's grasp synthesis (eqs. 9.10-9.18) in CasADi.

:class:`SynthesisProblems` is the mixin of :class:`~dexgym.grasp.synthesis.GraspSynthesis` that writes them: the
contact geometry of a posture and placement, the primitive wrenches, the robot-hand constraints (eqs. 9.11-9.14),
the bounds, and the two NLPs with their ipopt solvers -- the task-specific posture (eqs. 9.10-9.14) and the robust
force transmission (eqs. 9.15-9.18); the problems themselves are described in :mod:`dexgym.grasp.synthesis`'s
docstring. It reads the hand, object, task and settings :class:`~dexgym.grasp.synthesis.GraspSynthesis` set
(``options``, ``kin``, ``C``, ``geometry``, ``rot_po``, ``mu``, ``torque_scale_m``, ``q_vertices``, ...).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from dexgym.grasp.hand_clearance import link_points, neighbour_ordering, palm_points
from dexgym.kinematics import CasadiOps, point_jacobian

#: square millimetre (m^2): the unit the disc constraints of (9.18) are written in
MM2 = 1e-6


def _rz(yaw: Any, lib: Any) -> Any:
    """Rotation about z by ``yaw`` (numpy or CasADi)."""
    c, s = lib.cos(yaw), lib.sin(yaw)
    if lib is np:
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


class SynthesisProblems:
    """Mixin of :class:`~dexgym.grasp.synthesis.GraspSynthesis`: the symbolic constraints and its two NLPs."""

    # ------------------------------------------------------------------ shared expressions
    def _contacts(self, theta: Any, pose: Any) -> dict[str, Any]:
        """Symbolic contact geometry for actuated angles ``theta`` and object placement ``pose`` (palm-frame
        position (3), yaw about the world vertical (rad))."""
        ops = CasadiOps()
        q = ca.mtimes(ca.DM(self.C), theta)
        frames = self.kin.symbolic_finger_frames(q)
        pos = pose[:3]
        rz = _rz(pose[3], ca)
        rot = ca.mtimes(ca.DM(self.rot_po), rz)  # palm <- object
        out: dict[str, Any] = {k: [] for k in ("tip", "c_obj", "n_in", "t1", "c_palm", "frames", "local")}
        out["rot"], out["rz"], out["pos"] = rot, rz, pos
        for i in range(self.n_f):
            fr = frames[i]
            tip = fr[-1][:3, 3]
            local = ca.mtimes(rot.T, tip - pos)
            n_out = self.geometry.normal(local, i, ops)
            r_tip = float(self.hand.fingers[i].tip_radius_m)
            c_obj = local - r_tip * n_out
            out["tip"].append(tip)
            out["local"].append(local)
            out["c_obj"].append(c_obj)
            out["n_in"].append(-n_out)
            out["t1"].append(self.geometry.tangent1(n_out, i, ops))
            out["c_palm"].append(pos + ca.mtimes(rot, c_obj))
            out["frames"].append(fr)
        return out

    def _wrench(self, c_obj: Any, n_in: Any, t1: Any, j: int, mu: Any = None) -> Any:
        """Primitive wrench of pyramid edge j (seed 002, eq. 2.23) at a contact, scaled ``(f, m / L)``."""
        th = 2 * np.pi * (j + 1) / self.options.n_edges
        t2 = ca.cross(n_in, t1)
        s = n_in + (self.mu if mu is None else mu) * (np.cos(th) * t1 + np.sin(th) * t2)
        return ca.vertcat(s, ca.cross(c_obj, s) / self.torque_scale_m)

    def _rhc(self, theta: Any, geo: dict[str, Any]) -> list[tuple[Any, float, float, str]]:
        """The robot-hand constraints (eqs. 9.11-9.14, 9.16) but the joint bounds: rows ``(expr, lo, hi, group)``."""
        opt, ops = self.options, CasadiOps()
        rot, pos = geo["rot"], geo["pos"]
        rows: list[tuple[Any, float, float, str]] = []
        for i, finger in enumerate(self.hand.fingers):
            # seed 003, eq. 9.12: the fingertip sphere touches the object's surface
            r_tip = finger.tip_radius_m
            rows.append((self.geometry.face_distance(geo["local"][i], i, ops), r_tip, r_tip, f"surface[{i}]"))
            rows += [(*row, f"face[{i}]") for row in self.geometry.in_face(geo["c_obj"][i], i)]
            # the contact is on the tactile pad (so the pad feels it)
            fr = geo["frames"][i]
            pad_n = np.asarray(finger.pad.normal_tip if finger.pad is not None else (1.0, 0.0, 0.0), dtype=float)
            pad_palm = ca.mtimes(fr[-1][:3, :3], ca.DM(pad_n))
            n_palm = ca.mtimes(rot, geo["n_in"][i])
            rows.append((ca.dot(n_palm, pad_palm), float(np.cos(opt.pad_cone_rad)), ca.inf, f"pad[{i}]"))
            # seed 003, eq. 9.14: sampled link points outside the object
            clearance = finger.link_radius_m + opt.link_clearance_m
            for pt in link_points(fr, finger):
                local = ca.mtimes(rot.T, pt - pos)
                rows.append((self.geometry.signed_distance(local, ops), clearance, ca.inf, f"links[{i}]"))
        for pt in palm_points(self.hand):
            local = ca.mtimes(rot.T, ca.DM(pt) - pos)
            rows.append((self.geometry.signed_distance(local, ops), opt.palm_clearance_m, ca.inf, "palm"))
        # seed 003, eq. 9.13: abduction ordering of neighbouring fingers opposed to the thumb; tips apart
        for (i, j), order, gap in neighbour_ordering(
            self.kin, self.C, self.theta_mid, self.act_finger, theta, geo["tip"], opt.tip_gap_m
        ):
            rows.append((order, -ca.inf, 0.0, f"ordering[{i},{j}]"))
            rows.append((gap, 0.0, ca.inf, f"tip_gap[{i},{j}]"))
        return rows

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        m, r = self.options.joint_margin_rad, self.options.object_range_m
        lo = np.concatenate([self.ranges[:, 0] + m, self.p0 - r, [-self.yaw_range]])
        hi = np.concatenate([self.ranges[:, 1] - m, self.p0 + r, [self.yaw_range]])
        return lo, hi

    def _joint_range_index(self, theta: Any) -> Any:
        lo, hi = self.ranges[:, 0], self.ranges[:, 1]
        return ca.sumsqr((theta - ca.DM(self.theta_mid)) / ca.DM(hi - lo))  # seed 002, eq. 4.7

    def _solver(self, nlp: dict[str, Any], name: str, max_iter: int) -> Any:
        ipopt = {
            "print_level": 0,
            "tol": 1e-7,
            "acceptable_tol": 1e-5,
            "max_iter": int(max_iter),
            "mu_strategy": "adaptive",
            "linear_solver": "mumps",
            "sb": "yes",
        } | self.options.ipopt
        return ca.nlpsol(name, "ipopt", nlp, {"ipopt": ipopt, "print_time": False, "error_on_fail": False})

    @staticmethod
    def _pack(rows: list[tuple[Any, float, float, str]]) -> tuple[Any, np.ndarray, np.ndarray, list[str]]:
        return (
            ca.vertcat(*[r[0] for r in rows]),
            np.array([float(r[1]) for r in rows]),
            np.array([float(r[2]) for r in rows]),
            [r[3] for r in rows],
        )

    # ------------------------------------------------------------------ problem 1 (9.10-9.14)
    def _build_task_problem(self) -> None:
        n_a, n_c, n_e = self.n_a, self.n_f, self.options.n_edges
        n_v = len(self.q_vertices)
        n_w = n_c * n_e
        x = ca.SX.sym("x", n_a + 4 + 1 + n_v + n_v * n_w)
        mu = ca.SX.sym("mu")  # a parameter: the friction homotopy of task_grasp
        theta, pose, s = x[:n_a], x[n_a : n_a + 4], x[n_a + 4]
        s_v = x[n_a + 5 : n_a + 5 + n_v]
        alpha = ca.reshape(x[n_a + 5 + n_v :], n_w, n_v)
        geo = self._contacts(theta, pose)
        rz = geo["rz"]  # the wrenches in world axes at the object's centre, where the task's Q is given
        w = ca.horzcat(
            *[
                self._wrench(
                    ca.mtimes(rz, geo["c_obj"][i]), ca.mtimes(rz, geo["n_in"][i]), ca.mtimes(rz, geo["t1"][i]), j, mu
                )
                for i in range(n_c)
                for j in range(n_e)
            ]
        )  # 6 x n_w
        rows = self._rhc(theta, geo)
        for v in range(n_v):
            # seed 003, eq. 9.10: s_v q_v in co(W) (unit total normal force per task wrench), s <= s_v
            res = ca.mtimes(w, alpha[:, v]) - s_v[v] * ca.DM(self.q_vertices[v])
            rows += [(res[k], 0.0, 0.0, "q_distance") for k in range(6)]
            rows.append((ca.sum1(alpha[:, v]), -ca.inf, 1.0, "q_distance"))
            rows.append((s_v[v] - s, 0.0, ca.inf, "q_distance"))
        g, lbg, ubg, labels = self._pack(rows)
        # -d_Q = s = min_v s_v first; the mean of the s_v second: where one direction caps every grasp alike (an
        # upright object's weight, carried by friction alone: s <= mu), the others still choose among them
        z = -s - self.options.mean_depth_weight * ca.sum1(s_v) / n_v
        z += self.options.joint_range_weight * self._joint_range_index(theta) + 1e-4 * ca.sumsqr(alpha)
        lo, hi = self._bounds()
        self._task = {
            "solver": self._solver({"x": x, "p": mu, "f": z, "g": g}, "task_grasp", self.options.max_iter),
            "p": self.mu,
            "s_index": n_a + 4,
            "lbx": np.concatenate([lo, [0.0], np.zeros(n_v), np.zeros(n_v * n_w)]),
            "ubx": np.concatenate([hi, [np.inf], np.full(n_v, np.inf), np.full(n_v * n_w, np.inf)]),
            "lbg": lbg,
            "ubg": ubg,
            "labels": labels,
            "g": ca.Function("g", [x, mu], [g]),
        }

    # ------------------------------------------------------------------ problem 2 (9.15-9.18)
    def _build_robust_problem(self, discs: list[tuple[np.ndarray, float]], c_ref: float) -> dict[str, Any]:
        """Eqs. 9.15-9.18: ``min c_ref / c`` s.t. the RHC and every contact's deviation disc inside its ICR.

        ``discs``: per contact, a disc inside its region of the task grasp (centre (3,) object frame, radius m,
        already less the deviation): the contact must stay within it, so each deviated point -- every point
        ``deviation_m`` from it, the seed's four included -- lies in the region.
        """
        n_a, opt = self.n_a, self.options
        x = ca.SX.sym("x", n_a + 4)
        theta, pose = x[:n_a], x[n_a:]
        geo = self._contacts(theta, pose)
        rows = self._rhc(theta, geo)
        comp = ca.SX(0)
        slices = self.hand.finger_joint_slices()
        rot = geo["rot"]
        for i in range(self.n_f):
            # compatibility index c_i = sum_k [u_k^T J_i J_i^T u_k]^-1 (seed 003, section 9.4.2)
            cols = np.nonzero(self.act_finger == i)[0]
            jp, _ = point_jacobian(geo["frames"][i], geo["c_palm"][i], CasadiOps())
            j_act = ca.mtimes(jp, ca.DM(self.C[slices[i]][:, cols]))
            jj = ca.mtimes(j_act, j_act.T)
            n_in = ca.mtimes(rot, geo["n_in"][i])
            t1 = ca.mtimes(rot, geo["t1"][i])
            t2 = ca.cross(n_in, t1)
            for j in range(opt.n_edges):
                th = 2 * np.pi * (j + 1) / opt.n_edges
                u = (n_in + self.mu * (np.cos(th) * t1 + np.sin(th) * t2)) / np.sqrt(1.0 + self.mu**2)
                comp += 1.0 / (ca.mtimes(u.T, ca.mtimes(jj, u)) + opt.compatibility_weight_floor)
            # seed 003, eq. 9.18: the deviated contacts inside ICR_i
            centre, radius = discs[i]
            gap = (ca.sumsqr(geo["c_obj"][i] - ca.DM(centre)) - float(radius) ** 2) / MM2  # (mm^2, for scaling)
            rows.append((gap, -ca.inf, 0.0, f"icr[{i}]"))
        g, lbg, ubg, labels = self._pack(rows)
        z = c_ref / comp + opt.joint_range_weight * self._joint_range_index(theta)
        lo, hi = self._bounds()
        return {
            "solver": self._solver({"x": x, "f": z, "g": g}, "robust_grasp", self.options.robust_max_iter),
            "lbx": lo,
            "ubx": hi,
            "lbg": lbg,
            "ubg": ubg,
            "labels": labels,
            "g": ca.Function("g", [x], [g]),
        }
