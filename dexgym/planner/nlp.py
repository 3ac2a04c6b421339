"""The grasp NLP of seed 002 (eqs. 4.8-4.14) in CasADi, over the hand's own DH rows.

Decision variables ``x`` (per finger i = 1..n_f, in this order):

* ``theta`` (n_a): the actuated joint coordinates (DLR/HIT II: 15; the coupled distal joints follow,
  ``q = C theta``);
* ``f`` (3 n_f): contact forces on the object in the contact frames ``(f_n, f_t1, f_t2)`` -- the normal
  forces of the thesis plus the tangential components its friction constraint (4.10) speaks of;
* ``u`` (2 n_f): the contact points, as surface coordinates (:mod:`dexgym.planner.surfaces`);
* ``sigma`` (n_s, synergy hands only): the synergy coordinates of the servo set-points.

Parameters ``p``: the object pose ``a`` (6, :mod:`dexgym.planner.pose`), the reference orientation
``R0`` (9), the *held contacts* -- ``c_ref`` (3 n_f, the contact points on the object, object frame) and
``d_ref`` (3 n_f, the same points on the fingertips, fingertip frames) of the grasp a manipulation steps
from -- and the object's mass and friction coefficient. The sensitivities are taken with respect to ``a``.

Objective (eq. 4.8)::

    z = w1 F(f) + w2 / M(q) + w3 Q(q) + w_reg |f|^2

with ``F = sum f_n`` (eq. 4.5), ``M = sqrt(det(J J^T))`` (eq. 4.6, J the fingertip Jacobian in the
actuated coordinates; block diagonal over fingers, so ``M = prod_i sqrt(det(J_i J_i^T))``, divided by its
value ``M_ref`` at the mid-range posture so that the term is O(1)) and ``Q`` the joint-range index
(eq. 4.7). ``w_reg`` (default 0.02 / N^2) makes the optimum unique in the internal forces, which ``F``
alone (linear) leaves on a face of the cone constraints.

**Contact model** (``contact_model``). ``"free"`` is the thesis's NLP: the contact points are free on the
surface, the grasp of a pose is the optimum over every grasp of it. ``"rolling"`` is what the simulated
contacts do (MuJoCo's condim-3 point contacts with the no-slip pass: static friction, no rolling or
torsional resistance): a fingertip rolls on the object without slipping. Between the held grasp (``p``'s
``c_ref``, ``d_ref``) and the grasp at the new pose, the two material points that touched move alike in the
contact's tangent plane::

    rolling_i:  t_k . [ T_tip,i(q) d_ref,i - (p_obj(a) + R(a) c_ref,i) ] = 0,   k = 1, 2

(``t_k`` the new contact's tangents; :func:`dexgym.planner.contacts.rolling_residual`): the first-order
no-slip condition of a rolling contact, so the contact point travels on both surfaces by the rolling
kinematics and never slides. With it the fingers' joints follow from the object's pose (3 equations per
3-DoF finger); a pose the hand cannot reach by rolling is infeasible, not a plan that slides. A manipulation
advances ``c_ref``, ``d_ref`` to each new grasp's own contacts (:meth:`GraspNLP.with_held_contacts`), which keeps
every step feasible by construction.

Constraints (``g``; equalities have lbg = ubg):

* ``surface`` (eq. 4.12): the fingertip sphere touches the surface at ``c_i``:
  ``p_tip,i(q) = p_obj + R (c_i(u_i) + r_tip n_i(u_i))`` (3 per finger);
* ``equilibrium`` (eq. 4.1): ``G f + w_ext = 0``: forces and moments about the object centre
  (moments divided by 5 cm for conditioning), ``w_ext`` the object's weight;
* ``friction`` (eq. 4.10): ``f_t1^2 + f_t2^2 <= (mu_s mu f_n)^2``, ``f_n >= f_min`` (bounds);
* joint limits (eq. 4.11): bounds on ``theta``, with a margin;
* ``ordering`` (eq. 4.13): abduction ordering of neighbouring fingers opposed to the thumb:
  ``psi_i <= psi_{i+1}`` with ``psi`` the finger's splay (its base splay plus its a/a angle);
* ``links`` (eq. 4.14): sampled points on the phalanges stay a link radius plus a clearance outside
  the object (smooth conservative signed distance);
* additions for the simulated hand: ``tip_gap`` (neighbouring fingertip spheres do not touch),
  ``pad`` (each contact within ``pad_cone_rad`` of its tactile pad's centre, so it is felt),
  ``torque`` (``|J^T f| <= torque_fraction tau_max``), ``servo`` (the servo set-points
  ``theta + tau / kp`` -- seed 003 eq. 9.27 -- inside the actuated ranges; for a synergy hand
  the set-points must equal ``qbar + P^T sigma``: the fingers reach ``theta`` by the servos' compliance,
  the *soft synergy* model).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from dexgym.grasp.hand_clearance import link_points, neighbour_ordering
from dexgym.hands.model import HandModel
from dexgym.hands.synergy import SynergyActuation
from dexgym.kinematics import CasadiOps, HandKinematics, point_jacobian
from dexgym.objects import ObjectSpec
from dexgym.planner._buffered import BufferedFunction
from dexgym.planner.contacts import CONTACT_MODELS, rolling_residual
from dexgym.planner.pose import rotation, rotation_casadi
from dexgym.planner.surfaces import CA, NP, Surface, make_surface

DEG = np.pi / 180.0
GRAVITY_PALM_DEFAULT = (0.0, -9.81, 0.0)
#: moment scale of the equilibrium rows (m)
MOMENT_SCALE_M = 0.05
#: units of the pose-tracking term of a pose-free NLP (m, rad)
POSE_UNITS = (1e-3, 1e-3, 1e-3, np.pi / 180.0, np.pi / 180.0, np.pi / 180.0)


@dataclass(frozen=True)
class PlannerWeights:
    """Weights of the objective (eq. 4.8).

    Attributes:
        force: w1 (1/N) on ``F = sum f_n``.
        manipulability: w2 on ``M_ref / M(q)``.
        joint_range: w3 on ``Q(q)``.
        force_reg: w_reg (1/N^2) on ``|f|^2``.
    """

    force: float = 1.0
    manipulability: float = 1.0
    joint_range: float = 2.0
    force_reg: float = 0.02

    def __post_init__(self) -> None:
        for key in ("force", "manipulability", "joint_range", "force_reg"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"PlannerWeights.{key}={value!r} must be a non-negative weight")


@dataclass(frozen=True)
class NLPOptions:
    """Constraint settings of the grasp NLP (see the module docstring).

    Attributes:
        mu_safety: the cones use ``mu_safety * mu``.
        min_normal_n / max_force_n: bounds of the normal force and of every force component (N).
        joint_margin_rad: joint bounds are the limits shrunk by this.
        link_clearance_m: clearance of the sampled link points beyond the link radius.
        tip_gap_m: least gap between neighbouring fingertip spheres.
        pad_cone_rad: largest angle between a contact and its pad centre.
        ordering_margin_rad: least splay difference of neighbouring fingers (eq. 4.13 with a margin).
        torque_fraction: fraction of the motor torque limits the planned forces may use.
        gravity_palm: gravity in the palm frame (m/s^2).
        ipopt: extra ipopt options.
    """

    mu_safety: float = 0.8
    min_normal_n: float = 0.3
    max_force_n: float = 15.0
    joint_margin_rad: float = 2.0 * DEG
    link_clearance_m: float = 0.001
    tip_gap_m: float = 0.002
    pad_cone_rad: float = 45.0 * DEG
    ordering_margin_rad: float = 0.0
    torque_fraction: float = 0.8
    gravity_palm: tuple[float, float, float] = GRAVITY_PALM_DEFAULT
    ipopt: dict[str, Any] = field(default_factory=dict)

    def with_margins(self, joint_rad: float, ordering_rad: float, pad_cone_rad: float, gap_m: float) -> NLPOptions:
        """These options with every kinematic inequality tightened: joint bounds ``joint_rad`` inside the limits,
        the ordering by ``ordering_rad``, the pad cone to ``pad_cone_rad``, fingertip gaps and link clearances
        ``gap_m`` wider. A grasp of them can move in every direction before any of the loose ones binds."""
        return dataclasses.replace(
            self,
            joint_margin_rad=joint_rad,
            ordering_margin_rad=ordering_rad,
            pad_cone_rad=pad_cone_rad,
            tip_gap_m=self.tip_gap_m + gap_m,
            link_clearance_m=self.link_clearance_m + gap_m,
        )

    def __post_init__(self) -> None:
        if not 0 < self.mu_safety <= 1:
            raise ValueError(f"NLPOptions.mu_safety={self.mu_safety!r} must be in (0, 1]")
        if not 0 < self.min_normal_n < self.max_force_n:
            raise ValueError(
                f"NLPOptions needs 0 < min_normal_n < max_force_n, got {self.min_normal_n!r}, {self.max_force_n!r}"
            )
        if not 0 < self.torque_fraction <= 1:
            raise ValueError(f"NLPOptions.torque_fraction={self.torque_fraction!r} must be in (0, 1]")


@dataclass
class Layout:
    """Index ranges of the blocks of ``x``, ``p`` and ``g``."""

    n_f: int
    n_a: int
    n_s: int
    x: dict[str, slice] = field(default_factory=dict)
    p: dict[str, slice] = field(default_factory=dict)
    g: dict[str, slice] = field(default_factory=dict)

    @property
    def nx(self) -> int:
        return max(s.stop for s in self.x.values())

    @property
    def np_(self) -> int:
        return max(s.stop for s in self.p.values())


def _blocks(sizes: list[tuple[str, int]]) -> dict[str, slice]:
    out, start = {}, 0
    for name, n in sizes:
        out[name] = slice(start, start + n)
        start += n
    return out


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


class GraspNLP:
    """The parametric grasp NLP of seed 002 for one hand and object (see the module docstring).

    Args:
        hand: the hand (its DH rows are evaluated symbolically: planner and simulator share one hand).
        obj: the object.
        weights: objective weights.
        options: constraint settings.
        synergy: restrict the servo set-points to a synergy subspace (the soft-synergy planner variant).
        surface: the object's analytic surface (default :func:`make_surface`; a box needs one built
            with fingertip guesses, which pick the faces).
        contact_model: ``free`` (the thesis's NLP) or ``rolling`` (see the module docstring).
        pose_weight: None (default): the object pose is the parameter ``a``. A weight: the pose is a decision
            variable (block ``pose`` of ``x``) and ``a`` its reference, the objective gaining
            ``pose_weight * |(pose - a) / (1 mm, 1 deg)|^2`` -- for a hand that cannot put the object anywhere
            (a synergy hand's servo set-points span fewer dimensions than the pose has), the grasp nearest the
            reference it can reach; the sensitivities are taken with respect to the reference.
    """

    def __init__(
        self,
        hand: HandModel,
        obj: ObjectSpec,
        weights: PlannerWeights | None = None,
        options: NLPOptions | None = None,
        synergy: SynergyActuation | None = None,
        surface: Surface | None = None,
        contact_model: str = "free",
        pose_weight: float | None = None,
    ) -> None:
        if pose_weight is not None and not (np.isfinite(pose_weight) and pose_weight > 0):
            raise ValueError(f"pose_weight={pose_weight!r} must be None or a positive weight")
        self.pose_weight = pose_weight
        if contact_model not in CONTACT_MODELS:
            raise ValueError(f"contact_model={contact_model!r} is not valid; expected one of {list(CONTACT_MODELS)}")
        self.contact_model = contact_model
        self.hand, self.obj = hand, obj
        self.weights = weights or PlannerWeights()
        self.options = options or NLPOptions()
        self.synergy = synergy
        self.surface = surface or make_surface(obj)
        self.kin = HandKinematics(hand)
        self.C = hand.coupling_matrix()
        self.n_f, self.n_a = len(hand.fingers), hand.n_actuators
        self.n_s = synergy.n_synergies if synergy is not None else 0
        if synergy is not None and synergy.matrix.shape != (self.n_s, self.n_a):
            raise ValueError(f"synergy.matrix must have shape (n_s, {self.n_a}), got {synergy.matrix.shape}")
        self.ranges = hand.actuated_ranges
        self.theta_mid = self.ranges.mean(axis=1)
        self.kp = np.array([a.kp_nm_per_rad for a in hand.actuators])
        self.tau_max = hand.torque_limits
        self.act_finger = hand.actuator_fingers
        self.tip_radius = np.array([f.tip_radius_m for f in hand.fingers])
        self.link_radius = np.array([f.link_radius_m for f in hand.fingers])
        sizes_x = [("theta", self.n_a), ("f", 3 * self.n_f), ("u", 2 * self.n_f)]
        if self.n_s:
            sizes_x.append(("sigma", self.n_s))
        if pose_weight is not None:
            sizes_x.append(("pose", 6))
        self.layout = Layout(self.n_f, self.n_a, self.n_s)
        self.layout.x = _blocks(sizes_x)
        self.layout.p = _blocks(
            [("a", 6), ("rot0", 9), ("c_ref", 3 * self.n_f), ("d_ref", 3 * self.n_f), ("mass", 1), ("mu", 1)]
        )
        self.m_ref = self._manipulability_reference()
        t0 = time.perf_counter()
        self._build()
        self.build_time_s = time.perf_counter() - t0
        self._solvers: dict[bool, Any] = {}

    # ------------------------------------------------------------------ construction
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

    # ------------------------------------------------------------------ parameters and guesses
    def parameters(
        self,
        a: np.ndarray,
        rot0: np.ndarray,
        c_ref: np.ndarray | None = None,
        d_ref: np.ndarray | None = None,
        mass_kg: float | None = None,
        mu: float | None = None,
    ) -> np.ndarray:
        """The parameter vector ``p`` (see the module docstring); ``c_ref`` / ``d_ref`` (n_f, 3): the held contacts."""
        lay = self.layout
        p = np.zeros(lay.np_)
        a = np.asarray(a, dtype=float)
        if a.shape != (6,):
            raise ValueError(f"a must be the 6-vector object pose (x, y, z, alpha, beta, gamma), got shape {a.shape}")
        p[lay.p["a"]] = a
        p[lay.p["rot0"]] = np.asarray(rot0, dtype=float).reshape(9)
        for key, ref in (("c_ref", c_ref), ("d_ref", d_ref)):
            if ref is not None:
                ref = np.asarray(ref, dtype=float)
                if ref.shape != (self.n_f, 3) or not np.all(np.isfinite(ref)):
                    raise ValueError(f"{key} must be {self.n_f} finite contact points (n_f, 3) in m, got {ref.shape}")
                p[lay.p[key]] = ref.reshape(self.n_f * 3)
        if self.contact_model == "rolling" and (c_ref is None or d_ref is None):
            raise ValueError("a rolling-contact NLP needs the held contacts c_ref and d_ref")
        p[lay.p["mass"]] = self.obj.total_mass_kg if mass_kg is None else mass_kg
        p[lay.p["mu"]] = self.obj.friction if mu is None else mu
        return p

    def with_pose(self, p: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``p`` with the pose ``a`` replaced."""
        out = np.array(p, dtype=float)
        out[self.layout.p["a"]] = a
        return out

    def held_contacts(self, x: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The contacts of the grasp ``x`` as held contacts: ``(c_ref`` object frame, ``d_ref`` fingertip frames)."""
        return self.contact_points_object(x), self.details(x, p)["tip_contacts"]

    def constraint_multipliers(self, lam_g: np.ndarray, source: GraspNLP) -> np.ndarray:
        """``lam_g`` of a solution of ``source`` (the same hand and object, maybe another contact model) laid out
        for this NLP's constraints: group by group, zero for the groups ``source`` lacks (e.g. ``rolling``)."""
        out = np.zeros(len(self.lbg))
        for name, rows in self.layout.g.items():
            src = source.layout.g.get(name)
            if src is not None and src.stop - src.start == rows.stop - rows.start:
                out[rows] = np.asarray(lam_g)[src]
        return out

    def decision_from(self, x: np.ndarray, p: np.ndarray, source: GraspNLP) -> tuple[np.ndarray, np.ndarray]:
        """``(x, lam_x)`` layouts for this NLP of a point ``x`` of ``source`` (the same hand and object): block by
        block, the pose of ``p`` where ``source`` has no pose block; ``lam_x`` zero."""
        out = np.zeros(self.layout.nx)
        for name, sl in self.layout.x.items():
            if name in source.layout.x:
                out[sl] = np.asarray(x)[source.layout.x[name]]
            elif name == "pose":
                out[sl] = source.planned_pose(x, p)
        return out, np.zeros(self.layout.nx)

    def with_held_contacts(self, p: np.ndarray, c_ref: np.ndarray, d_ref: np.ndarray) -> np.ndarray:
        """``p`` with the held contacts replaced."""
        out = np.array(p, dtype=float)
        out[self.layout.p["c_ref"]] = np.asarray(c_ref, dtype=float).reshape(-1)
        out[self.layout.p["d_ref"]] = np.asarray(d_ref, dtype=float).reshape(-1)
        return out

    def pose_of(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(p)[self.layout.p["a"]].copy()

    def initial_guess(self, theta: np.ndarray, p: np.ndarray, normal_force_n: float = 1.5) -> np.ndarray:
        """A starting point from a hand posture: contacts projected from the fingertips onto the surface."""
        lay = self.layout
        theta = np.clip(np.asarray(theta, dtype=float), self.lbx[lay.x["theta"]], self.ubx[lay.x["theta"]])
        a = self.pose_of(p)
        rot = rotation(a[3:]) @ np.asarray(p[lay.p["rot0"]]).reshape(3, 3)
        tips = self.kin.fingertip_positions(self.C @ theta)
        x = np.zeros(lay.nx)
        x[lay.x["theta"]] = theta
        x[lay.x["f"]] = np.tile([normal_force_n, 0.0, 0.0], self.n_f)
        x[lay.x["u"]] = np.concatenate([self.surface.project(rot.T @ (t - a[:3]), i) for i, t in enumerate(tips)])
        if self.synergy is not None:
            syn = self.synergy
            x[lay.x["sigma"]] = np.clip(syn.matrix @ (theta - syn.mean), syn.sigma_low, syn.sigma_high)
        if self.pose_weight is not None:
            x[lay.x["pose"]] = a
        return x

    def nominal_posture(self) -> np.ndarray:
        """A fixed starting posture (actuated coordinates): a tenth of the way from the open to the closed pose."""
        pinv = np.linalg.pinv(self.C)
        theta_open, theta_close = pinv @ self.hand.open_pose, pinv @ self.hand.close_pose
        return theta_open + 0.1 * (theta_close - theta_open)

    def contact_points_object(self, x: np.ndarray) -> np.ndarray:
        """(n_f, 3) contact points in the object frame (the material points)."""
        u = np.asarray(x)[self.layout.x["u"]].reshape(self.n_f, 2)
        return np.array([self.surface.point(u[i], i, NP) for i in range(self.n_f)])

    # ------------------------------------------------------------------ evaluation
    def terms(self, x: np.ndarray, p: np.ndarray) -> dict[str, float]:
        return {k: float(v[0]) for k, v in self._terms_eval(x, p).items()}

    def constraints(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The constraint values ``g(x, p)``."""
        return self._g_eval(x, p)["g"]

    def violation(self, x: np.ndarray, p: np.ndarray, g: np.ndarray | None = None) -> float:
        """Largest violation (constraint units) of the constraints and bounds at ``x`` (``g``: its constraints)."""
        g = self.constraints(x, p) if g is None else g
        v = max(np.max(self.lbg - g, initial=0.0), np.max(g - self.ubg, initial=0.0))
        vx = max(np.max(self.lbx - x, initial=0.0), np.max(x - self.ubx, initial=0.0))
        return float(max(v, vx))

    def violations_by_group(self, x: np.ndarray, p: np.ndarray) -> dict[str, float]:
        g = self.constraints(x, p)
        viol = np.maximum(self.lbg - g, 0.0) + np.maximum(g - self.ubg, 0.0)
        return {k: float(viol[s].max(initial=0.0)) for k, s in self.layout.g.items()}

    def details(self, x: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
        """Palm-frame fingertip centres, contact points and normals (n_f, 3), the contact points on the fingertips
        (``tip_contacts``, fingertip frames), joint torques and servo set-points."""
        d = self._details_eval(x, p)
        for k in ("tips", "contacts", "normals", "tip_contacts"):
            d[k] = d[k].T.copy()
        return d

    def split(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """The blocks of ``x``: ``theta`` (n_a), ``f`` (n_f, 3), ``u`` (n_f, 2) [, ``sigma``, ``pose``]."""
        lay = self.layout
        out = {"theta": x[lay.x["theta"]].copy(), "f": x[lay.x["f"]].reshape(self.n_f, 3).copy()}
        out["u"] = x[lay.x["u"]].reshape(self.n_f, 2).copy()
        if self.n_s:
            out["sigma"] = x[lay.x["sigma"]].copy()
        if self.pose_weight is not None:
            out["pose"] = x[lay.x["pose"]].copy()
        return out

    # ------------------------------------------------------------------ solving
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

    def object_rotation(self, p: np.ndarray, x: np.ndarray | None = None) -> np.ndarray:
        """The object's orientation (palm frame) at the reference pose of ``p``, or planned by ``x``."""
        a = self.pose_of(p) if x is None else self.planned_pose(x, p)
        return rotation(a[3:]) @ np.asarray(p[self.layout.p["rot0"]]).reshape(3, 3)

    def planned_pose(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The object pose (6) of the grasp ``x``: its own for a pose-free NLP, else the parameter's."""
        if self.pose_weight is not None:
            return np.asarray(x)[self.layout.x["pose"]].copy()
        return self.pose_of(p)
