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

:class:`GraspSynthesis` lives here with its numeric checks and solves; the task and settings are in
:mod:`~dexgym.grasp.synthesis_config`, the symbolic problems in :mod:`~dexgym.grasp.synthesis_problems`, the
regions and deviated contacts in :mod:`~dexgym.grasp.synthesis_regions` and the results in
:mod:`~dexgym.grasp.synthesis_results` (all importable from here).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from dexgym.grasp.icr import ICRResult, edge_wrenches
from dexgym.grasp.matrices import grasp_matrix
from dexgym.grasp.quality import primitive_wrenches, q_distance
from dexgym.grasp.surface import ContactGeometry
from dexgym.grasp.synthesis_config import DEG, SynthesisOptions, TaskWrenches, gravity_task
from dexgym.grasp.synthesis_problems import MM2, SynthesisProblems, _rz
from dexgym.grasp.synthesis_regions import SynthesisRegions
from dexgym.grasp.synthesis_results import StageResult, SynthesizedGrasp
from dexgym.hands.model import HandModel
from dexgym.kinematics import HandKinematics
from dexgym.objects import ObjectSpec

__all__ = [
    "DEG",
    "MM2",
    "GraspSynthesis",
    "StageResult",
    "SynthesisOptions",
    "SynthesizedGrasp",
    "TaskWrenches",
    "gravity_task",
]


class GraspSynthesis(SynthesisProblems, SynthesisRegions):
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
