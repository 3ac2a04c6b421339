"""The symbolic construction of the grasp NLP of seed 002 (eqs. 4.1-4.14, :class:`dexgym.planner.nlp.GraspNLP`).

:class:`GraspNLPConstruction` is the mixin of :class:`~dexgym.planner.nlp.GraspNLP` that writes its CasADi
problem: the decision variables, the constraint groups in their fixed order (``surface``, ``rolling``,
``equilibrium``, ``friction``, ``ordering``, ``tip_gap``, ``links``, ``pad``, ``torque``, ``servo`` [,
``synergy_range``]), the objective and its terms, the bounds of ``x``, and the numeric Functions evaluating them.
The variables, parameters and constraints are described in :mod:`dexgym.planner.nlp`'s docstring. It reads the
hand, object and settings :meth:`GraspNLP.__init__ <dexgym.planner.nlp.GraspNLP>` set (``layout``, ``options``,
``weights``, ``kin``, ``C``, ``surface``, ...).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from dexgym.grasp.hand_clearance import link_points, neighbour_ordering
from dexgym.kinematics import CasadiOps, point_jacobian
from dexgym.planner._buffered import BufferedFunction
from dexgym.planner.contacts import rolling_residual
from dexgym.planner.nlp_config import MOMENT_SCALE_M, POSE_UNITS
from dexgym.planner.pose import rotation_casadi
from dexgym.planner.surfaces import CA


class GraspNLPConstruction:
    """Mixin of :class:`~dexgym.planner.nlp.GraspNLP`: the manipulability unit, the CasADi problem and the bounds."""

    def _manipulability_reference(self) -> float:
        """``M`` (eq. 4.6) at the mid-range posture: the unit of the manipulability term."""
        q = self.C @ self.theta_mid
        jacp, _ = self.kin.fingertip_jacobians(q)
        m = 1.0
        for i in range(self.n_f):
            cols = self.act_finger == i
            j = jacp[i] @ self.C[:, cols]
            m *= np.sqrt(max(np.linalg.det(j @ j.T), 1e-30))
        return float(m)

    def _build(self) -> None:
        lay, opt, w = self.layout, self.options, self.weights
        n_f, n_a = self.n_f, self.n_a
        x = ca.SX.sym("x", lay.nx)
        p = ca.SX.sym("p", lay.np_)
        theta = x[lay.x["theta"]]
        f = ca.reshape(x[lay.x["f"]], 3, n_f)  # column i: (f_n, f_t1, f_t2) of contact i
        u = ca.reshape(x[lay.x["u"]], 2, n_f)
        a_ref = p[lay.p["a"]]
        a = x[lay.x["pose"]] if self.pose_weight is not None else a_ref
        rot0 = ca.reshape(p[lay.p["rot0"]], 3, 3).T  # row-major in p
        c_ref = ca.reshape(p[lay.p["c_ref"]], 3, n_f)
        d_ref = ca.reshape(p[lay.p["d_ref"]], 3, n_f)
        mass, mu = p[lay.p["mass"]], p[lay.p["mu"]]
        rot = ca.mtimes(rotation_casadi(a[3:6]), rot0)  # seed 002: R(a)
        pos = a[0:3]
        q = ca.mtimes(ca.DM(self.C), theta)
        frames = self.kin.symbolic_finger_frames(q)
        ops = CasadiOps()
        slices = self.hand.finger_joint_slices()
        g_grav = ca.DM(np.asarray(opt.gravity_palm, dtype=float))

        groups: dict[str, list[tuple[Any, float, float]]] = {
            k: []
            for k in (
                "surface",
                "rolling",
                "equilibrium",
                "friction",
                "ordering",
                "tip_gap",
                "links",
                "pad",
                "torque",
                "servo",
            )
        }
        force_sum = ca.SX(0)
        log_m = ca.SX(0)
        tau = ca.SX.zeros(n_a)
        f_total = ca.SX.zeros(3)
        moment = ca.SX.zeros(3)
        tips, contacts_palm, normals_palm, tip_contacts = [], [], [], []
        for i, finger in enumerate(self.hand.fingers):
            fr = frames[i]
            ui = u[:, i]
            c_obj = self.surface.point(ui, i, CA)
            n_in_obj, t1_obj, t2_obj = self.surface.frame(ui, i, CA)
            c = pos + ca.mtimes(rot, c_obj)
            n_in, t1, t2 = (ca.mtimes(rot, v) for v in (n_in_obj, t1_obj, t2_obj))
            tip = fr[-1][:3, 3]
            r_tip = float(self.tip_radius[i])
            # seed 002, eq. 4.12: the fingertip sphere touches the object surface at c_i
            for k in range(3):
                groups["surface"].append((tip[k] - (c[k] - r_tip * n_in[k]), 0.0, 0.0))
            tip_rot = fr[-1][:3, :3]
            if self.contact_model == "rolling":  # the held material points move alike (no slip)
                for row in rolling_residual(tip, tip_rot, d_ref[:, i], pos, rot, c_ref[:, i], (t1, t2), ca.dot):
                    groups["rolling"].append((row, 0.0, 0.0))
            tip_contacts.append(r_tip * ca.mtimes(tip_rot.T, n_in))  # the contact on the fingertip, its frame
            fi = f[:, i]
            force_i = fi[0] * n_in + fi[1] * t1 + fi[2] * t2  # on the object, palm frame
            f_total += force_i
            moment += ca.cross(c - pos, force_i)
            # seed 002, eq. 4.10 (smooth form; f_n >= f_min > 0 by its bound)
            mu_s = opt.mu_safety * mu
            groups["friction"].append((fi[1] ** 2 + fi[2] ** 2 - (mu_s * fi[0]) ** 2, -ca.inf, 0.0))
            force_sum += fi[0]  # seed 002, eq. 4.5
            # joint torques that exert force_i at the contact point (a point of the distal link)
            contact_pt = tip + r_tip * n_in
            jp, _ = point_jacobian(fr, contact_pt, ops)
            c_rows = ca.DM(self.C[slices[i], :])
            tau += ca.mtimes(c_rows.T, ca.mtimes(jp.T, force_i))
            # seed 002, eq. 4.6: M = prod_i sqrt(det(J_i J_i^T)), J_i the tip Jacobian in theta_i
            cols = np.nonzero(self.act_finger == i)[0]
            jtip, _ = point_jacobian(fr, tip, ops)
            j_act = ca.mtimes(jtip, ca.DM(self.C[slices[i]][:, cols]))
            # (det(J_i J_i^T) = det(J_i)^2 for a square J_i: the cheaper form)
            det_i = ca.det(j_act) ** 2 if j_act.shape[0] == j_act.shape[1] else ca.det(ca.mtimes(j_act, j_act.T))
            log_m += 0.5 * ca.log(det_i + 1e-40)
            # seed 002, eq. 4.14: sampled link points stay outside the object
            for pt in link_points(fr, finger):
                local = ca.mtimes(rot.T, pt - pos)
                clearance = float(self.link_radius[i]) + opt.link_clearance_m
                groups["links"].append((self.surface.signed_distance(local, CA), clearance, ca.inf))
            # the contact lies on the tactile pad
            pad = finger.pad
            pad_n = np.asarray(pad.normal_tip if pad is not None else (1.0, 0.0, 0.0), dtype=float)
            pad_palm = ca.mtimes(fr[-1][:3, :3], ca.DM(pad_n))
            groups["pad"].append((ca.dot(n_in, pad_palm), float(np.cos(opt.pad_cone_rad)), ca.inf))
            tips.append(tip)
            contacts_palm.append(c)
            normals_palm.append(n_in)
        # seed 002, eq. 4.1: G f = -w_ext (the object's weight), moments about its centre
        weight = mass * g_grav
        for k in range(3):
            groups["equilibrium"].append((f_total[k] + weight[k], 0.0, 0.0))
        for k in range(3):
            groups["equilibrium"].append((moment[k] / MOMENT_SCALE_M, 0.0, 0.0))
        # seed 002, eq. 4.13: abduction ordering of neighbouring fingers opposed to the thumb, tips apart
        for _, order, gap in neighbour_ordering(
            self.kin, self.C, self.theta_mid, self.act_finger, theta, tips, opt.tip_gap_m
        ):
            groups["ordering"].append((order, -ca.inf, -opt.ordering_margin_rad))
            groups["tip_gap"].append((gap, 0.0, ca.inf))
        lim = opt.torque_fraction * self.tau_max
        for k in range(n_a):
            groups["torque"].append((tau[k], -float(lim[k]), float(lim[k])))
        theta_cmd = theta + tau / ca.DM(self.kp)  # seed 003, eq. 9.27
        lo, hi = self.ranges[:, 0], self.ranges[:, 1]
        if self.synergy is None:
            for k in range(n_a):
                groups["servo"].append((theta_cmd[k], float(lo[k]), float(hi[k])))
        else:
            sig = x[lay.x["sigma"]]
            syn = self.synergy
            ref = ca.DM(syn.mean) + ca.mtimes(ca.DM(syn.matrix.T), sig)  # seed 002, eq. 3.1
            for k in range(n_a):
                groups["servo"].append((ref[k] - theta_cmd[k], 0.0, 0.0))
            groups["synergy_range"] = [(ref[k], float(lo[k]), float(hi[k])) for k in range(n_a)]

        q_index = ca.sumsqr((theta - ca.DM(self.theta_mid)) / ca.DM(hi - lo))  # seed 002, eq. 4.7
        inv_m = ca.exp(np.log(self.m_ref) - log_m)  # M_ref / M(q), eq. 4.6 (a product: summed as logs)
        reg = ca.sumsqr(x[lay.x["f"]])
        thesis = w.force * force_sum + w.manipulability * inv_m + w.joint_range * q_index  # eq. 4.8
        z = thesis + w.force_reg * reg
        if self.pose_weight is not None:  # the grasp nearest the reference pose (1 mm, 1 deg units)
            z += self.pose_weight * ca.sumsqr((a - a_ref) / ca.DM(POSE_UNITS))

        names, rows, lbg, ubg = [], [], [], []
        start = 0
        for name, items in groups.items():
            lay.g[name] = slice(start, start + len(items))
            start += len(items)
            for expr, lo_, hi_ in items:
                rows.append(expr)
                lbg.append(lo_)
                ubg.append(hi_)
                names.append(name)
        g = ca.vertcat(*rows)
        self.g_names = names
        self.lbg = np.array([float(v) for v in lbg])
        self.ubg = np.array([float(v) for v in ubg])
        self.lbx, self.ubx = self._bounds()
        self._x, self._p, self._z, self._g = x, p, z, g
        self.nlp = {"x": x, "p": p, "f": z, "g": g}
        self.f_terms = ca.Function(
            "terms",
            [x, p],
            [z, thesis, force_sum, inv_m, q_index, reg],
            ["x", "p"],
            ["z", "thesis", "force", "inv_manipulability", "joint_range", "reg"],
        )
        self.f_g = ca.Function("g", [x, p], [g])
        # numeric evaluation on buffers (the symbolic Functions above stay for composition)
        self._terms_eval = BufferedFunction(
            "terms_eval", [x, p], [z, thesis, force_sum, inv_m, q_index, reg], tuple(self.f_terms.name_out())
        )
        self._g_eval = BufferedFunction("g_eval", [x, p], [g], ("g",))
        self.f_details = ca.Function(
            "details",
            [x, p],
            [
                ca.horzcat(*tips),
                ca.horzcat(*contacts_palm),
                ca.horzcat(*normals_palm),
                ca.horzcat(*tip_contacts),
                tau,
                theta_cmd,
                rot,
            ],
            ["x", "p"],
            ["tips", "contacts", "normals", "tip_contacts", "tau", "theta_cmd", "rot"],
        )
        self._details_eval = BufferedFunction(
            "details_eval", [x, p], list(self.f_details(x, p)), tuple(self.f_details.name_out())
        )

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lay, opt = self.layout, self.options
        lbx, ubx = np.full(lay.nx, -np.inf), np.full(lay.nx, np.inf)
        m = opt.joint_margin_rad
        lbx[lay.x["theta"]] = self.ranges[:, 0] + m
        ubx[lay.x["theta"]] = self.ranges[:, 1] - m
        f_lo = np.tile([opt.min_normal_n, -opt.max_force_n, -opt.max_force_n], self.n_f)
        f_hi = np.full(3 * self.n_f, opt.max_force_n)
        lbx[lay.x["f"]], ubx[lay.x["f"]] = f_lo, f_hi
        u_lo, u_hi = zip(*(self.surface.bounds(i) for i in range(self.n_f)), strict=True)
        lbx[lay.x["u"]] = np.concatenate(u_lo)
        ubx[lay.x["u"]] = np.concatenate(u_hi)
        if self.synergy is not None:
            lbx[lay.x["sigma"]] = self.synergy.sigma_low
            ubx[lay.x["sigma"]] = self.synergy.sigma_high
        return lbx, ubx
