"""``sensitivity_planner``: seed 002's manipulation planner driving the in-hand tasks.

For ``dexgym/Translate-v0``, ``dexgym/Rotate-v0`` and ``dexgym/TranslateRotate-v0``:

1. **First grasp** (at the first step of an episode): the grasp NLP of seed 002 (eqs. 4.8-4.14,
   :class:`dexgym.planner.GraspNLP`) is solved with ipopt at the object's current pose, starting from
   the hand's current joint angles, with the contacts kept where the fingertips feel the object
   (tactile centroids on the fingertip spheres, seed 003 eq. 9.19) -- the optimum of the grasp the hand
   actually holds.
2. **Plan**: the object's reference pose moves on a straight line (in the pose parameter ``a``,
   :mod:`dexgym.planner.pose`) from the start to the commanded target at ``speed_m_s`` / ``speed_rad_s``;
   every control step the next grasp is predicted by the parametric sensitivity ``dx*/da`` of the NLP
   from the KKT system (eqs. 4.18-4.24) plus one corrector iteration
   (:class:`dexgym.planner.SensitivityPlanner`); ``method="resolve"`` re-solves with ipopt instead.
3. **Feedback**: where the observation has the object pose (``obs_mode`` with ``state``), an integral
   term on the pose error shifts the planned pose (``a_plan = a_ref + K_i sum (a_ref - a_measured)``), so
   the object converges to the target despite the grasp's compliance; with ``obs_mode="tactile"`` the
   plan runs open loop.
4. **Execution** -- joint control plus the force optimiser: each finger's servo set-point is the planned
   joint angle plus the torque that exerts the contact forces, ``theta_cmd = theta_plan + (J^T f + g(q)) / kp``
   (seed 003, eq. 9.27), with ``f`` from :class:`dexgym.grasp.ForceOptimizer` (the seed-000 QP: object
   weight, friction pyramids, torque limits) at the contacts the pads feel, every planned normal force
   kept as a floor (the min-normal-force shift of the force experts). In torque mode the same torques
   are applied with a PD on the planned joint angles. A synergy hand's set-points are the planner's
   ``qbar + P^T sigma`` (the NLP restricted to the synergy subspace already balances the forces through
   the servos' compliance).

What it reads that a real robot would not have: with ``state`` observations the object pose (a vision
system's job); otherwise nothing beyond its kinematics, joint angles, pads, and the object's nominal
shape, mass and friction coefficient.
"""

from __future__ import annotations

import math
import time
from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.experts.base import ExpertBase, register_expert
from dexgym.experts.perception import HandDynamics, tactile_contacts
from dexgym.grasp import ForceOptimizer, contact_frames, contact_hand_jacobian, grasp_matrix
from dexgym.kinematics import HandKinematics
from dexgym.transforms import quat_to_mat

IN_HAND_IDS = ("dexgym/Translate-v0", "dexgym/Rotate-v0", "dexgym/TranslateRotate-v0")
DEG = np.pi / 180.0


@register_expert(
    "sensitivity_planner",
    IN_HAND_IDS,
    "seed-002 grasp NLP + KKT-sensitivity predictor-corrector along the commanded motion; servo set-points + force QP",
)
class SensitivityPlannerExpert(ExpertBase):
    """The seed-002 sensitivity planner as an expert (see the module docstring).

    Args:
        env: an in-hand environment.
        method: ``sensitivity`` or ``resolve`` (warm ipopt every step).
        corrector_iterations: corrector iterations per sensitivity step.
        w_keep: contact-keeping weight of the manipulation NLP.
        speed_m_s / speed_rad_s: speed of the reference pose.
        integral_gain: per-step gain of the pose-error integral (0 disables the feedback).
        integral_limit_m / integral_limit_rad: bounds of the integral's correction.
        leash_m / leash_rad: the reference waits while the object lags it by more than this (per axis).
        mu_safety: friction coefficient factor of the force QP.
        load_safety: the object's nominal weight is multiplied by this in the force QP.
        torque_margin: fraction of the torque limits the force QP leaves in reserve.
        force_method: the contact forces commanded: ``qp`` (seed 000's torque QP) or ``lp`` (seed 003's normal-force
            LP) of :class:`dexgym.grasp.ForceOptimizer` at the felt contacts, or ``plan`` (the NLP's own forces).
        max_rejections: after this many consecutive steps without a feasible grasp (the planner's ipopt fallback
            fails too) the expert stops planning and holds its last grasp: the target is out of reach (a stop
            criterion as seed 004's).
        nlp_options: overrides of the planner's :class:`dexgym.planner.NLPOptions` (default friction cones at
            0.7 mu, at least 0.5 N per contact, joint bounds 0.5 deg inside the limits: the env's settle grasp).
        synergy_planning: for a synergy hand, ``subspace`` plans with the NLP restricted to the synergy
            subspace (servo references ``qbar + P^T sigma``); ``project`` plans for the fully actuated hand and
            commands the nearest realisable references (least squares through the action transform).
    """

    def __init__(
        self,
        env: gym.Env,
        method: str = "sensitivity",
        corrector_iterations: int = 1,
        w_keep: float = 100.0,
        speed_m_s: float = 0.004,
        speed_rad_s: float = 8.0 * DEG,
        integral_gain: float = 0.15,
        integral_limit_m: float = 0.002,
        integral_limit_rad: float = 3.0 * DEG,
        leash_m: float = 0.0015,
        leash_rad: float = 1.5 * DEG,
        mu_safety: float = 0.7,
        load_safety: float = 1.2,
        torque_margin: float = 0.1,
        synergy_planning: str = "subspace",
        force_method: str = "qp",
        max_rejections: int = 5,
        nlp_options: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(env)
        from dexgym.hands.synergy import synergy_actuation
        from dexgym.planner import GraspNLP, NLPOptions
        from dexgym.planner.manipulation import SensitivityPlanner

        u = self.unwrapped
        for name, value in (("speed_m_s", speed_m_s), ("speed_rad_s", speed_rad_s)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r} must be a positive speed")
        if not (np.isfinite(integral_gain) and integral_gain >= 0):
            raise ValueError(f"integral_gain={integral_gain!r} must be non-negative")
        self.hand, self.obj = u.hand, u.obj
        if synergy_planning not in ("subspace", "project"):
            raise ValueError(
                f"synergy_planning={synergy_planning!r} is not valid; expected one of ['project', 'subspace']"
            )
        self.synergy_planning = synergy_planning
        if force_method not in ("qp", "lp", "plan"):
            raise ValueError(f"force_method={force_method!r} is not valid; expected one of ['lp', 'plan', 'qp']")
        self.force_method = force_method
        self.max_rejections = int(max_rejections)
        self.synergy = synergy_actuation(self.hand) if synergy_planning == "subspace" else None
        options = NLPOptions(
            **{"mu_safety": 0.7, "min_normal_n": 0.5, "joint_margin_rad": 0.5 * DEG, **(nlp_options or {})}
        )
        self.nlp = GraspNLP(self.hand, self.obj, options=options, synergy=self.synergy)
        self.planner = SensitivityPlanner(
            self.nlp, method=method, corrector_iterations=corrector_iterations, w_keep=w_keep, fallback_violation=1e-3
        )
        self.kin = HandKinematics(self.hand)
        self.C = u.scene.coupling
        self._c_pinv = np.linalg.pinv(self.C)
        self.dyn = HandDynamics(self.hand, u.palm_pose.copy(), u.model.opt.gravity.copy())
        self.palm_rot = u.palm_pose[:3, :3].copy()
        self.kp = np.array([a.kp_nm_per_rad for a in self.hand.actuators])
        self.tau_max = u.scene.torque_limits.copy()
        self.speed_m_s, self.speed_rad_s = float(speed_m_s), float(speed_rad_s)
        self.integral_gain = float(integral_gain)
        self.integral_limit = np.array([integral_limit_m] * 3 + [integral_limit_rad] * 3)
        self.leash = np.array([leash_m] * 3 + [leash_rad] * 3)
        self.mu_safety, self.load_safety, self.torque_margin = mu_safety, load_safety, torque_margin
        self.control = u.control
        self.dt = u.dt
        self.gravity_palm = self.palm_rot.T @ u.model.opt.gravity
        self._optimizers: dict[int, ForceOptimizer] = {}
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.sol = None
        self.k = 0
        self.n_move = 1
        self.a0 = np.zeros(6)
        self.a_target = np.zeros(6)
        self.rot0 = np.eye(3)
        self.integral = np.zeros(6)
        self.rejections = 0
        self.step_times: list[float] = []
        self.first_grasp_time_s = 0.0

    # ------------------------------------------------------------------ perception
    def measured_pose(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
        """Object centre and orientation in the palm frame, when observed."""
        if not isinstance(obs, dict) or "object_pos" not in obs:
            return None
        return np.asarray(obs["object_pos"], dtype=float), quat_to_mat(np.asarray(obs["object_quat"], dtype=float))

    def pose_parameter(self, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
        from dexgym.planner.pose import angles_of

        return np.concatenate([pos, angles_of(rot @ self.rot0.T)])

    def felt_contacts(self, obs: dict[str, np.ndarray], q: np.ndarray):
        """Tactile contacts in the palm frame (seed 003: joint angles + pad centroids)."""
        return tactile_contacts(self.kin, q, np.eye(4), obs["tactile_centroid"], obs["tactile_total"], 0.05)

    # ------------------------------------------------------------------ planning
    def _start(self, obs: dict[str, np.ndarray]) -> None:
        nlp = self.nlp
        q = np.asarray(obs["joint_pos"], dtype=float)
        theta = self._c_pinv @ q
        goal = np.asarray(obs["goal"], dtype=float)
        measured = self.measured_pose(obs)
        if measured is not None:
            pos, rot = measured
        else:  # tactile only: the start pose follows from the command and the target
            from dexgym.planner.pose import rotation

            rot = rotation(goal[3:6]).T @ quat_to_mat(goal[9:13])
            pos = goal[6:9] - goal[0:3]
        self.rot0 = rot
        self.a0 = np.concatenate([pos, np.zeros(3)])
        # held contacts: where the pads feel them, else the fingertip projected on the surface
        tips = self.kin.fingertip_positions(q)
        surf = nlp.surface
        contacts = np.array([surf.point(surf.project(rot.T @ (t - pos), i), i) for i, t in enumerate(tips)])
        tc = self.felt_contacts(obs, q)
        for f, c in zip(tc.fingers, tc.points, strict=True):
            contacts[f] = nlp.surface.point(nlp.surface.project(rot.T @ (c - pos), f), f)
        t0 = time.perf_counter()
        self.sol = self.planner.first_grasp(self.a0, rot, theta, contacts_obj=contacts, mass_kg=self.obj.total_mass_kg)
        self.first_grasp_time_s = time.perf_counter() - t0
        target_rot = quat_to_mat(goal[9:13])
        self.a_target = self.pose_parameter(goal[6:9], target_rot)
        delta = self.a_target - self.a0
        duration = max(np.linalg.norm(delta[:3]) / self.speed_m_s, np.linalg.norm(delta[3:]) / self.speed_rad_s)
        self.n_move = max(1, int(math.ceil(duration / self.dt)))

    def reference(self) -> np.ndarray:
        s = min(1.0, self.k / self.n_move)
        return self.a0 + s * (self.a_target - self.a0)

    # ------------------------------------------------------------------ acting
    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        if not isinstance(obs, dict):
            raise ValueError("sensitivity_planner needs dict observations (flat_obs=False)")
        t0 = time.perf_counter()
        if self.sol is None:
            self._start(obs)
        measured = self.measured_pose(obs)
        lag = 0.0
        if measured is not None:
            err = self.reference() - self.pose_parameter(*measured)
            lag = float(np.max(np.abs(err) / self.leash))
        if lag < 1.0:  # the reference advances while the object keeps up with it (a leash)
            self.k += 1
        a_ref = self.reference()
        if measured is not None and self.integral_gain > 0:
            err = a_ref - self.pose_parameter(*measured)
            self.integral = np.clip(self.integral + self.integral_gain * err, -self.integral_limit, self.integral_limit)
        a_plan = a_ref + self.integral
        if self.rejections >= self.max_rejections:
            status = "stopped"  # the target lies outside the hand's workspace from this grasp: hold the last grasp
        else:
            new = self.planner.step(self.sol, a_plan)
            status = new.status
            if new.success and np.all(np.isfinite(new.x)) and new.violation < 1e-2:
                self.sol = new
                self.rejections = 0
            else:  # no feasible grasp there: keep the last one and hold the reference
                status = f"rejected:{new.status}"
                self.k = max(0, self.k - 1)
                self.rejections += 1
        action, force_status = self._command(obs)
        dt = time.perf_counter() - t0
        self.step_times.append(dt)
        self.diagnostics = {
            "solve_time_s": dt,
            "status": status,
            "force_status": force_status,
            "plan_violation": float(self.sol.violation),
            "plan_objective": float(self.sol.objective),
            "plan_progress": min(1.0, self.k / self.n_move),
        }
        self.unwrapped.set_policy_diagnostics(self.diagnostics)
        return action

    def _optimizer(self, n: int) -> ForceOptimizer:
        if n not in self._optimizers:
            self._optimizers[n] = ForceOptimizer(n, len(self.tau_max), 8, self.force_method)
        return self._optimizers[n]

    def _command(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, str]:
        """The action realising the current planned grasp (see the module docstring, step 4)."""
        nlp, u = self.nlp, self.unwrapped
        parts = nlp.split(self.sol.x)
        det = nlp.details(self.sol.x, self.sol.p)
        theta_plan = parts["theta"]
        q = np.asarray(obs["joint_pos"], dtype=float)
        g_act = self.C.T @ self.dyn.gravity_torques(q)
        status = "plan"
        if self.synergy is not None:
            tau = det["tau"] + g_act
            ctrl = det["theta_cmd"] + g_act / self.kp
        elif self.force_method == "plan":
            tau = det["tau"] + g_act
            ctrl = theta_plan + tau / self.kp
        else:
            tau, status = self._force_torques(obs, q, parts["f"], det)
            tau = tau + g_act
            ctrl = theta_plan + tau / self.kp  # seed 003, eq. 9.27
        if self.control == "torque":
            theta = self._c_pinv @ q
            theta_dot = self._c_pinv @ np.asarray(obs["joint_vel"], dtype=float)
            ctrl = tau + self.kp * (theta_plan - theta) - 2.0 * np.sqrt(self.kp * 2e-3) * theta_dot
        return u.ctrl_to_action(ctrl).clip(-1.0, 1.0), status

    def _force_torques(
        self, obs: dict[str, np.ndarray], q: np.ndarray, f_plan: np.ndarray, det: dict[str, np.ndarray]
    ) -> tuple[np.ndarray, str]:
        """Joint torques of the contact forces the force optimiser finds at the felt contacts.

        ``qp``: seed 000's torque QP with the offset ``tau_u = -J^T f_plan``: the forces whose torques are
        nearest the plan's (``min 1/2 |J^T (f - f_plan)|^2``) that carry the object's weight at the contacts
        the pads feel, inside the friction pyramids (``mu_safety * mu``); ``lp``: seed 003's LP (least total
        normal force, every planned normal force kept as a floor). Infeasible: the plan's own forces.
        """
        tc = self.felt_contacts(obs, q)
        if tc.n >= 2 and 0 in tc.fingers.tolist():
            fingers, points, normals = tc.fingers, tc.points, tc.normals
        else:  # too few felt contacts: the planned ones
            fingers = np.arange(self.nlp.n_f)
            points, normals = det["contacts"], det["normals"]
        frames = contact_frames(normals)
        measured = self.measured_pose(obs)
        centre = measured[0] if measured is not None else nlp_centre(self.nlp, self.sol)
        G = grasp_matrix(points, frames, centre)
        pts = np.zeros((self.nlp.n_f, 3))
        pts[fingers] = points
        jacp, _ = self.kin.fingertip_jacobians(q, None, pts)
        J = contact_hand_jacobian(jacp[fingers], frames, coupling=self.C)
        w = np.zeros(6)
        w[:3] = self.load_safety * self.obj.total_mass_kg * self.gravity_palm
        lim = self.tau_max * (1.0 - self.torque_margin)
        mu = self.mu_safety * self.obj.friction
        # the planned forces (palm frame) expressed in the felt contacts' frames
        plan_frames = np.stack(
            [np.stack(self.nlp.surface.frame(u, i)) for i, u in enumerate(self.nlp.split(self.sol.x)["u"])]
        )
        rot = self.nlp.object_rotation(self.sol.p)
        world = np.einsum("nk,nkj->nj", f_plan, np.einsum("ij,nkj->nki", rot, plan_frames))
        f_ref = np.einsum("nij,nj->ni", frames, world[fingers]).reshape(-1)
        opt = self._optimizer(len(fingers))
        if self.force_method == "qp":
            sol = opt.solve(G, J, w, mu, 2.0 * lim, tau_offset=-J.T @ f_ref)
        else:
            f0 = np.zeros(3 * len(fingers))
            f0[0::3] = np.maximum(f_ref[0::3], 0.0)
            sol = opt.solve(G, J, w + G @ f0, mu, lim, tau_offset=J.T @ f0)
        if not sol.feasible:
            return det["tau"], "plan_forces"
        f = sol.forces.reshape(-1) + (0.0 if self.force_method == "qp" else f0)
        return np.clip(J.T @ f, -lim, lim), self.force_method


def nlp_centre(nlp, sol) -> np.ndarray:
    """Object centre of a planned grasp (palm frame)."""
    return nlp.pose_of(sol.p)[:3]
