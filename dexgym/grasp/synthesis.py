"""Task-specific, robust grasp synthesis (seed 003, section 9.4, eqs. 9.10-9.18) in CasADi/ipopt.

Two optimisations over the hand's own kinematics (:class:`~dexgym.kinematics.HandKinematics`, the rows the
simulator is built from) and the object's placement in the hand:

1. **Task-specific posture** (eqs. 9.10-9.14): ``min d_Q(0, co(W))`` -- the Q distance of the primitive
   contact wrenches' hull to the origin (:func:`~dexgym.grasp.quality.q_distance`) -- over the actuated joints
   ``theta`` and the object's position in the palm frame, subject to the robot-hand constraints (RHC): joint
   limits (9.11), every fingertip sphere touching the object (9.12), abduction ordering of neighbouring fingers
   (9.13), sampled link and palm points outside the object (9.14), plus, for the simulated hand, each contact on
   its tactile pad and neighbouring fingertips apart. The Q distance is written smoothly: with the task polytope
   ``Q = co{q_v}``, ``-d_Q = max s`` such that ``s q_v = sum_ij alpha_vij w_ij``, ``sum_ij alpha_vij <= 1``,
   ``alpha >= 0`` for every vertex v -- the grasp resists each scaled task wrench with unit total normal force
   (the convex weights are decision variables; exact whenever the grasp has force closure, which ``s > 0``
   with Q's interior implies).
2. **Force transmission with robustness** (eqs. 9.15-9.18): ``min 1/c`` -- c the compatibility index
   (:func:`~dexgym.grasp.quality.compatibility_index`, directions the pyramid edges) -- subject to the RHC and
   the seed's deviated contacts (four points ``deviation_m`` from each contact, 4 mm in the seed's experiment)
   inside the independent contact regions of the first grasp (:mod:`dexgym.grasp.icr`, condition (*), smooth
   inequalities in the contact position). (9.17), ``d_Q^- < 0``, follows from (9.18): the nominal contacts are
   constrained into the regions too, which certify ``rho Q`` inside the hull (checked after the solve).

What differs from the seed, and why: the object stays upright at its nominal yaw (only its position is free;
the seed's 6-DoF wrist): Grasp-v0 and HoldForce-v0 put it on a support that it must stand on. The object is
placed relative to the fixed palm (the wrist pose, seen from the object).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from dexgym.grasp.hand_clearance import link_points, neighbour_ordering, palm_points
from dexgym.grasp.icr import ICRResult, edge_wrenches, independent_contact_regions, largest_inscribed_disc
from dexgym.grasp.matrices import grasp_matrix
from dexgym.grasp.quality import primitive_wrenches, q_distance
from dexgym.grasp.surface import ContactGeometry, sample_surface
from dexgym.hands.model import HandModel
from dexgym.kinematics import CasadiOps, HandKinematics, point_jacobian
from dexgym.objects import ObjectSpec

DEG = np.pi / 180.0
#: square millimetre (m^2): the unit the disc constraints of (9.18) are written in
MM2 = 1e-6


def _rz(yaw: Any, lib: Any) -> Any:
    """Rotation about z by ``yaw`` (numpy or CasADi)."""
    c, s = lib.cos(yaw), lib.sin(yaw)
    if lib is np:
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


@dataclass(frozen=True)
class TaskWrenches:
    """The task: the wrenches the grasp must apply to the object, in the object frame.

    Attributes:
        wrenches: (k, 6) ``[force (N); moment about the object's centre (N m)]`` the contacts must apply
            (minus the disturbances: for a weight ``m g``, ``-m g``).
        robustness: half-width of the cross-polytope's force directions added to Q (relative to the unit task
            directions), so that Q holds the origin inside and the grasp also resists every other force a little;
        moment_robustness: the same for the moments (scaled by ``1 / L``). Kept small: a grasp on a cylinder's
            lateral surface resists at most ``mu R / L`` of axial moment per newton of normal force whatever its
            contacts, so a large moment share would cap every grasp's Q depth at the same value.
        name: a label.
    """

    wrenches: np.ndarray
    robustness: float = 0.3
    moment_robustness: float = 0.05
    name: str = "task"

    def vertices(self, torque_scale_m: float) -> np.ndarray:
        """(v, 6) vertices of Q in the scaled wrench space ``(f, m / L)``: the unit task directions, then the
        cross-polytope of half-widths ``robustness`` (forces) and ``moment_robustness`` (moments)."""
        w = np.atleast_2d(np.asarray(self.wrenches, dtype=float)).copy()
        w[:, 3:] /= torque_scale_m
        norms = np.linalg.norm(w, axis=1)
        w = w[norms > 1e-12] / norms[norms > 1e-12, None]
        scale = np.r_[np.full(3, self.robustness), np.full(3, self.moment_robustness)]
        cross = scale * np.vstack([np.eye(6), -np.eye(6)])
        return np.vstack([w, cross])


def gravity_task(
    obj: ObjectSpec, gravity_obj: np.ndarray, load_factor: float = 1.0, robustness: float = 0.3, name: str = "hold"
) -> TaskWrenches:
    """Hold the object's weight under each gravity vector ``gravity_obj`` (k, 3) of the object frame (m/s^2).

    A liquid's centre of mass hangs along gravity (``dexgym.objects``), so the weight's moment about the centre
    is zero; only forces enter.
    """
    g = np.atleast_2d(np.asarray(gravity_obj, dtype=float))
    w = np.zeros((len(g), 6))
    w[:, :3] = -load_factor * obj.total_mass_kg * g
    return TaskWrenches(w, robustness=robustness, name=name)


@dataclass(frozen=True)
class SynthesisOptions:
    """Settings of the two synthesis problems.

    Attributes:
        n_edges: friction-pyramid edges (seed 003: 8).
        mu: friction coefficient (None: the object's).
        torque_scale_m: ``L`` dividing the moments (None: the object's smallest half extent).
        joint_margin_rad: joint bounds are the limits shrunk by this (9.11).
        link_clearance_m: clearance of sampled link points beyond the link radius (9.14).
        palm_clearance_m: clearance of the palm's surface points from the object.
        tip_gap_m: least gap between neighbouring fingertip spheres.
        pad_cone_rad: largest angle between a contact and its pad's centre (the pad must feel it).
        object_range_m: the object's centre may move this far (each axis) from its nominal placement.
        yaw_range_rad: the box may turn this far about the vertical (the round objects are symmetric about it).
        deviation_m: the deviated contacts' distance (seed 003: 4 mm); where a region of the task grasp is
            narrower, the largest deviation every region holds (the regions of a slim object can be narrower than
            4 mm: the cone turns with the surface normal).
        surface_spacing_m: spacing of the surface samples the regions are grown over.
        disc_search_m: (9.18) holds each contact in the largest disc of its region within this of the task
            grasp's contact (a local move: the posture must reach it).
        disc_room_m: the narrowest region keeps a disc this wide for its contact to move in (the deviation is
            reduced by it).
        n_deviated: deviated points per contact (seed 003: 4).
        search_fraction: ``rho / s*`` of the ICR (the share of the task grasp's Q depth every grasp drawn from the
            regions keeps).
        joint_range_weight: weight of the joint-range index (seed 002, eq. 4.7) regularising both problems.
        compatibility_weight_floor: directions whose ``u^T J J^T u`` falls below this (m^2) are capped, so the
            compatibility index stays finite at singular postures.
        mean_depth_weight: weight of the mean per-direction depth next to the Q depth in (9.10) (module docstring).
        homotopy_mu: where the start has no force closure, the task problem is solved first at this friction
            coefficient, then at the object's.
        max_iter: ipopt iterations of the task problem; robust_max_iter: of each robust solve (an infeasible
            one is stopped there).
        ipopt: extra ipopt options.
    """

    n_edges: int = 8
    mu: float | None = None
    torque_scale_m: float | None = None
    joint_margin_rad: float = 2.0 * DEG
    link_clearance_m: float = 0.001
    palm_clearance_m: float = 0.005
    tip_gap_m: float = 0.002
    pad_cone_rad: float = 45.0 * DEG
    object_range_m: float = 0.02
    yaw_range_rad: float = 30.0 * DEG
    deviation_m: float = 0.004
    surface_spacing_m: float = 0.001
    disc_search_m: float = 0.003
    disc_room_m: float = 0.0005
    n_deviated: int = 4
    search_fraction: float = 0.2
    joint_range_weight: float = 0.02
    compatibility_weight_floor: float = 1e-6
    mean_depth_weight: float = 0.1
    homotopy_mu: float = 1.0
    max_iter: int = 600
    robust_max_iter: int = 300
    ipopt: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.n_edges < 3:
            raise ValueError(f"SynthesisOptions.n_edges={self.n_edges!r} must be at least 3")
        if not (self.deviation_m > 0 and self.surface_spacing_m > 0 and self.n_deviated >= 1):
            raise ValueError(
                f"SynthesisOptions.deviation_m={self.deviation_m!r} and surface_spacing_m={self.surface_spacing_m!r} "
                f"must be positive lengths (m) and n_deviated={self.n_deviated!r} at least 1"
            )
        if not 0 < self.search_fraction <= 1:
            raise ValueError(f"SynthesisOptions.search_fraction={self.search_fraction!r} must lie in (0, 1]")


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


class GraspSynthesis:
    """The two grasp-synthesis problems of seed 003 for one hand, object and task (module docstring).

    Args:
        hand: the hand (its DH rows, limits, pads).
        obj: the object.
        task: the wrenches to resist (:func:`gravity_task`).
        palm_rot: world <- palm rotation (default ``hand.mount_rot``); the object stays world-upright.
        object_pos_palm: nominal object centre in the palm frame (default ``hand.grasp_centre_m`` plus
            ``hand.object_offset_m(obj.name)``).
        options: :class:`SynthesisOptions`.
    """

    def __init__(
        self,
        hand: HandModel,
        obj: ObjectSpec,
        task: TaskWrenches,
        palm_rot: np.ndarray | None = None,
        object_pos_palm: np.ndarray | None = None,
        options: SynthesisOptions | None = None,
    ) -> None:
        if hand.tendon_actuators.size or np.any(np.abs(hand.coupling_matrix()).sum(axis=0) == 0):
            raise ValueError(f"grasp synthesis needs a motor on every actuated joint; hand {hand.name!r} has tendons")
        self.hand, self.obj, self.task = hand, obj, task
        self.options = opt = options or SynthesisOptions()
        self.mu = float(obj.friction if opt.mu is None else opt.mu)
        half = [obj.size_m[0]] if obj.shape != "box" else list(obj.size_m)
        self.torque_scale_m = float(opt.torque_scale_m or min(half))
        self.palm_rot = np.asarray(hand.mount_rot if palm_rot is None else palm_rot, dtype=float)
        self.rot_po = self.palm_rot.T  # palm <- object at zero yaw (the object is world-aligned)
        self.yaw_range = opt.yaw_range_rad if obj.shape == "box" else 0.0  # the round objects are symmetric
        if object_pos_palm is None:
            object_pos_palm = np.asarray(hand.grasp_centre_m) + np.asarray(hand.object_offset_m(obj.name))
        self.p0 = np.asarray(object_pos_palm, dtype=float)
        self.kin = HandKinematics(hand)
        self.C = hand.coupling_matrix()
        self.n_f, self.n_a = len(hand.fingers), hand.n_actuators
        self.act_finger = hand.actuator_fingers
        self.ranges = hand.actuated_ranges
        self.theta_mid = self.ranges.mean(axis=1)
        self.q_vertices = task.vertices(self.torque_scale_m)
        self.theta0 = self.initial_posture()
        tips = self.kin.fingertip_positions(self.C @ self.theta0)
        self.geometry = ContactGeometry.for_points(obj, (tips - self.p0) @ self.rot_po)
        t0 = time.perf_counter()
        self._build_task_problem()
        self.build_time_s = time.perf_counter() - t0
        self._surfaces: dict[float, Any] = {}

    # ------------------------------------------------------------------ guesses
    def initial_posture(self, samples: int = 200) -> np.ndarray:
        """Actuated angles where each finger first touches the object along its closing path (forward
        kinematics only: the fingertip sphere reaches the surface)."""
        pinv = np.linalg.pinv(self.C)
        t_open, t_close = pinv @ self.hand.open_pose, pinv @ self.hand.close_pose
        theta = t_close.copy()
        for i in range(self.n_f):
            cols = self.act_finger == i
            r = self.hand.fingers[i].tip_radius_m
            for s in np.linspace(0.0, 1.0, samples):
                th = t_open.copy()
                th[cols] = t_open[cols] + s * (t_close[cols] - t_open[cols])
                tip = self.kin.fingertip_positions(self.C @ th)[i]
                if self.obj.surface_distance((tip - self.p0) @ self.rot_po)[0] <= r:
                    theta[cols] = th[cols]
                    break
        lo, hi = self.ranges[:, 0] + self.options.joint_margin_rad, self.ranges[:, 1] - self.options.joint_margin_rad
        return np.clip(theta, lo, hi)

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

    # ------------------------------------------------------------------ numeric evaluation
    def rot_palm_object(self, yaw: float) -> np.ndarray:
        """palm <- object rotation at ``yaw`` (rad, about the world vertical)."""
        return self.rot_po @ _rz(yaw, np)

    def contacts_numeric(self, theta: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(contacts, inward normals, first tangents)`` (n_f, 3), object frame, of a posture and placement
        ``pose`` (palm-frame position, yaw)."""
        tips = self.kin.fingertip_positions(self.C @ np.asarray(theta, dtype=float))
        local = (tips - np.asarray(pose[:3])) @ self.rot_palm_object(float(pose[3]))
        c, n, t = [], [], []
        for i in range(self.n_f):
            n_out = self.geometry.normal(local[i], i)
            c.append(local[i] - self.hand.fingers[i].tip_radius_m * n_out)
            n.append(-n_out)
            t.append(self.geometry.tangent1(n_out, i))
        return np.array(c), np.array(n), np.array(t)

    def q_vertices_object(self, yaw: float) -> np.ndarray:
        """Q's vertices in the object frame of an object at ``yaw`` (Q is given in world axes)."""
        rz = _rz(yaw, np)
        q = self.q_vertices.copy()
        q[:, :3], q[:, 3:] = q[:, :3] @ rz, q[:, 3:] @ rz
        return q

    def q_depth(self, contacts: np.ndarray, normals_in: np.ndarray, tangents: np.ndarray, yaw: float = 0.0) -> float:
        """``-d_Q(0, co(W))`` of contacts (object frame, object at ``yaw``) for the task's Q (exact, from the hull)."""
        frames = np.stack([normals_in, tangents, np.cross(normals_in, tangents)], axis=1)
        g = grasp_matrix(contacts, frames, np.zeros(3))
        w = primitive_wrenches(g, self.mu, self.options.n_edges, self.torque_scale_m)
        return -q_distance(w, self.q_vertices_object(yaw))

    def compatibility(self, theta: np.ndarray, pose: np.ndarray) -> float:
        """The compatibility index c of a posture (directions: unit pyramid edges)."""
        c, n, t = self.contacts_numeric(theta, pose)
        rot = self.rot_palm_object(float(pose[3]))
        palm = c @ rot.T + pose[:3]
        jacp, _ = self.kin.fingertip_jacobians(self.C @ theta, points=palm)
        total = 0.0
        for i in range(self.n_f):
            cols = self.act_finger == i
            j = (jacp[i] @ self.C)[:, cols]
            edges = edge_wrenches(c[i : i + 1], n[i : i + 1], t[i], self.mu, self.options.n_edges, np.zeros(3), 1.0)
            u = edges[0, :, :3] @ rot.T
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            total += float(
                np.sum(1.0 / (np.einsum("ki,ij,kj->k", u, j @ j.T, u) + self.options.compatibility_weight_floor))
            )
        return total

    def _stage(self, problem: dict[str, Any], x0: np.ndarray) -> tuple[np.ndarray, StageResult]:
        solver = problem["solver"]
        t0 = time.perf_counter()
        args = {"x0": x0, "lbx": problem["lbx"], "ubx": problem["ubx"], "lbg": problem["lbg"], "ubg": problem["ubg"]}
        if "p" in problem:
            args["p"] = problem["p"]
        sol = solver(**args)
        dt = time.perf_counter() - t0
        x = np.asarray(sol["x"]).ravel()
        g = np.asarray(problem["g"](x, problem["p"]) if "p" in problem else problem["g"](x)).ravel()
        viol = max(
            float(np.max(problem["lbg"] - g, initial=0.0)),
            float(np.max(g - problem["ubg"], initial=0.0)),
            float(np.max(problem["lbx"] - x, initial=0.0)),
            float(np.max(x - problem["ubx"], initial=0.0)),
        )
        per_row = np.maximum(problem["lbg"] - g, 0.0) + np.maximum(g - problem["ubg"], 0.0)
        groups: dict[str, float] = {}
        for label, v in zip(problem["labels"], per_row, strict=True):
            groups[label] = max(groups.get(label, 0.0), float(v))
        theta, pose = x[: self.n_a], x[self.n_a : self.n_a + 4]
        c, n, t = self.contacts_numeric(theta, pose)
        stats = solver.stats()
        stage = StageResult(
            theta=theta.copy(),
            object_pos_palm=pose[:3].copy(),
            object_yaw_rad=float(pose[3]),
            contacts_obj=c,
            normals_in_obj=n,
            tangents_obj=t,
            q_depth=self.q_depth(c, n, t, float(pose[3])),
            compatibility=self.compatibility(theta, pose),
            status=str(stats.get("return_status", "unknown")),
            iterations=int(stats.get("iter_count", 0)),
            solve_time_s=dt,
            violation=viol,
            violations=groups,
            nlp_depth=float(x[problem["s_index"]]) if "s_index" in problem else None,
        )
        return x, stage

    # ------------------------------------------------------------------ solving
    def task_grasp(self, theta0: np.ndarray | None = None, pose0: np.ndarray | None = None) -> StageResult:
        """Eqs. 9.10-9.14 from a posture (default :meth:`initial_posture`) and placement (palm-frame position and
        yaw, default the nominal one)."""
        th = self.theta0 if theta0 is None else np.asarray(theta0, dtype=float)
        p = np.r_[self.p0, 0.0] if pose0 is None else np.asarray(pose0, dtype=float)
        lo, hi = self._bounds()
        start = np.clip(np.concatenate([th, p]), lo, hi)
        n_v = len(self.q_vertices)
        n_alpha = len(self._task["lbx"]) - len(start) - 1 - n_v
        # alpha starts uniform (each task wrench's weights summing to 1), not at 0: the equilibrium rows then pull
        # the contacts towards opposing each other even where the start has no force closure
        x0 = np.concatenate([start, [0.0], np.zeros(n_v), np.full(n_alpha, n_v / n_alpha)])
        homotopy = self.q_depth(*self.contacts_numeric(start[: self.n_a], start[self.n_a :]), float(start[-1])) <= 0
        time_s, iterations = 0.0, 0
        if homotopy:
            # No force closure at the start: s = 0 with alpha = 0 is then a stationary point (no gradient moves the
            # contacts). Solve first with a friction coefficient at which the start closes, then with the true one.
            self._task["p"] = self.options.homotopy_mu
            x0, first = self._stage(self._task, x0)
            time_s, iterations = first.solve_time_s, first.iterations
        self._task["p"] = self.mu
        _, stage = self._stage(self._task, x0)
        stage.solve_time_s += time_s
        stage.iterations += iterations
        return stage

    def regions(self, stage: StageResult, search_fraction: float) -> ICRResult:
        """The ICR (task polytope Q, ``rho = search_fraction s*``) of a stage's grasp over the sampled surface."""
        surf = self._surface(self.options.surface_spacing_m)
        return independent_contact_regions(
            surf,
            stage.contacts_obj,
            stage.normals_in_obj,
            stage.tangents_obj,
            self.mu,
            np.zeros(3),
            self.options.n_edges,
            self.torque_scale_m,
            task_vertices=self.q_vertices_object(stage.object_yaw_rad),
            search_fraction=search_fraction,
        )

    def _surface(self, spacing: float) -> Any:
        if spacing not in self._surfaces:
            self._surfaces[spacing] = sample_surface(self.obj, spacing)
        return self._surfaces[spacing]

    def region_discs(self, icr: ICRResult) -> list[tuple[np.ndarray, float]]:
        """Per contact, the largest disc its region holds within ``disc_search_m`` of the contact: (centre, radius)."""
        surf = self._surface(self.options.surface_spacing_m)
        return [
            largest_inscribed_disc(surf, r, b, icr.points[i], self.options.disc_search_m)
            for i, (r, b) in enumerate(zip(icr.regions, icr.boundaries, strict=True))
        ]

    def robust_grasp(self, task_stage: StageResult, icr: ICRResult, deviation_m: float) -> StageResult | None:
        """Eqs. 9.15-9.18 from the task grasp and its grown regions ``icr``, deviations ``deviation_m``; None when
        some region holds no disc of that radius near its contact."""
        spare = 0.5 * self.options.surface_spacing_m  # the sampling's own uncertainty
        discs = []
        for centre, radius in self.region_discs(icr):
            if radius - spare - deviation_m <= 0:
                return None
            discs.append((centre, radius - spare - deviation_m))
        # 1/c in units of the task grasp's 1/c, so that the objective is O(1)
        c_ref = self.compatibility(task_stage.theta, task_stage.pose)
        problem = self._build_robust_problem(discs, c_ref)
        return self._stage(problem, np.concatenate([task_stage.theta, task_stage.pose]))[1]

    def guaranteed_deviation(self, icr: ICRResult) -> float:
        """The largest deviation (m) every region of ``icr`` holds a disc of near its contact, 0 without regions."""
        if not icr.force_closure or not icr.regions:
            return 0.0
        radii = [r for _, r in self.region_discs(icr)]
        return max(0.0, float(min(radii)) - 0.5 * self.options.surface_spacing_m)

    def _deviated(
        self, icr: ICRResult, stage: StageResult, i: int, deviation_m: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Contact i of a stage and its deviated points (object frame), with their inward normals."""
        opt = self.options
        c, n = stage.contacts_obj[i], stage.normals_in_obj[i]
        t_a = icr.tangents[i] - (icr.tangents[i] @ n) * n
        t_a /= np.linalg.norm(t_a)
        t_b = np.cross(n, t_a)
        angles = 2 * np.pi * np.arange(opt.n_deviated) / max(opt.n_deviated, 1)
        pts = np.array(
            [c] + [self.geometry.project(c + deviation_m * (np.cos(a) * t_a + np.sin(a) * t_b), i) for a in angles]
        )
        return pts, np.array([-self.geometry.normal(p, i) for p in pts])

    def _deviated_slacks(self, icr: ICRResult, stage: StageResult, deviation_m: float) -> list[np.ndarray]:
        return [icr.row_slacks(i, *self._deviated(icr, stage, i, deviation_m)) for i in range(self.n_f)]

    def deviated_margin(self, icr: ICRResult, stage: StageResult, deviation_m: float) -> float:
        """Smallest slack of condition (*) over the stage's contacts and their deviated points (>= 0: inside)."""
        return float(min(s_.min(initial=np.inf) for s_ in self._deviated_slacks(icr, stage, deviation_m)))

    def solve(self, theta0: np.ndarray | None = None, pose0: np.ndarray | None = None) -> SynthesizedGrasp:
        """Both problems: the task grasp, its regions, then the robust grasp for the seed's deviation -- or, where
        a region is narrower, for the largest deviation every region holds (``deviation_m`` of the result)."""
        t0 = time.perf_counter()
        task = self.task_grasp(theta0, pose0)
        fraction = self.options.search_fraction
        robust, icr, deviation = None, None, 0.0
        if task.success and task.q_depth > 0:
            icr = self.regions(task, fraction)
            # the narrowest region keeps room for its contact to move in
            deviation = min(self.options.deviation_m, self.guaranteed_deviation(icr) - self.options.disc_room_m)
            for _ in range(3):  # where ipopt finds no grasp with these discs, half the deviation gives more room
                if deviation <= 0:
                    break
                robust = self.robust_grasp(task, icr, deviation)
                if robust is not None and robust.success:
                    break
                deviation *= 0.5
        solve_time = time.perf_counter() - t0
        ok = robust is not None and robust.success
        chosen = robust if ok else task
        final_icr = self.regions(chosen, fraction) if chosen.q_depth > 0 else None
        inside = ok and icr is not None and self.deviated_margin(icr, chosen, deviation) >= -1e-6
        return SynthesizedGrasp(
            task, robust, icr, final_icr, fraction, deviation if ok else 0.0, inside, self.build_time_s, solve_time
        )
