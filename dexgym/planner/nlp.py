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

:class:`GraspNLP` lives here with its parameters, guesses and evaluation; its settings and layout are in
:mod:`~dexgym.planner.nlp_config`, the symbolic construction in :mod:`~dexgym.planner.nlp_construction` and the
ipopt solves with :class:`GraspSolution` in :mod:`~dexgym.planner.nlp_solving` (all importable from here).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from dexgym.hands.model import HandModel
from dexgym.hands.synergy import SynergyActuation
from dexgym.kinematics import HandKinematics
from dexgym.objects import ObjectSpec
from dexgym.planner.contacts import CONTACT_MODELS
from dexgym.planner.nlp_config import (
    DEG,
    GRAVITY_PALM_DEFAULT,
    MOMENT_SCALE_M,
    POSE_UNITS,
    Layout,
    NLPOptions,
    PlannerWeights,
    _blocks,
)
from dexgym.planner.nlp_construction import GraspNLPConstruction
from dexgym.planner.nlp_solving import GraspNLPSolving, GraspSolution
from dexgym.planner.pose import rotation
from dexgym.planner.surfaces import NP, Surface, make_surface

__all__ = [
    "DEG",
    "GRAVITY_PALM_DEFAULT",
    "MOMENT_SCALE_M",
    "POSE_UNITS",
    "GraspNLP",
    "GraspSolution",
    "Layout",
    "NLPOptions",
    "PlannerWeights",
    "SynergyActuation",
]


class GraspNLP(GraspNLPConstruction, GraspNLPSolving):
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

    def object_rotation(self, p: np.ndarray, x: np.ndarray | None = None) -> np.ndarray:
        """The object's orientation (palm frame) at the reference pose of ``p``, or planned by ``x``."""
        a = self.pose_of(p) if x is None else self.planned_pose(x, p)
        return rotation(a[3:]) @ np.asarray(p[self.layout.p["rot0"]]).reshape(3, 3)

    def planned_pose(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The object pose (6) of the grasp ``x``: its own for a pose-free NLP, else the parameter's."""
        if self.pose_weight is not None:
            return np.asarray(x)[self.layout.x["pose"]].copy()
        return self.pose_of(p)
