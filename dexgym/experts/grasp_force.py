"""Force-optimisation experts: ``grasp_qp`` (Grasp-v0) and ``hold_qp`` (HoldForce-v0).

Both close on the object until the fingertip pads feel it, then, every control step:

1. locate the contacts from touch: joint angles -> fingertip poses (forward kinematics of
   the hand's own DH rows), tactile centroids (seed 003, eq. 9.19) mapped onto the fingertip
   spheres give the contact points, their radial directions the normals (seed 003, steps 4-8);
2. build the grasp matrix G and the hand Jacobian J at the contacts in the contact frames,
   through the coupling to actuated coordinates (seed 002, eqs. 2.6, 2.10, 2.16);
3. estimate the load: the object's nominal weight, and for ``hold_qp`` the wrench the grasp
   is actually carrying, from the motor torques (J^T f = tau - g(q), least squares per finger);
4. solve the force-distribution problem (default the QP of seed 000, eqs. 8-9: min 1/2|tau|^2,
   tau = J^T f + g(q), G f = -w, friction pyramids with a safety factor on mu, torque limits
   with a margin); ``hold_qp`` then adds the internal force (in N(G), so the object's balance is
   unchanged) that brings the mean fingertip normal force to the target grip;
5. command it: torques tau in torque mode, or motor set-points theta = q + K^-1 tau in position
   mode (seed 003, eq. 9.27 with f_ext = -f: the servo's steady torque K (theta - q) is tau).
   ``grasp_qp`` takes q as the current angles every step; ``hold_qp`` takes it about the angles
   where its hold began, keeping half the servos' stiffness (see
   :meth:`TactileForceController.servo_reference`): pure force control lets the object creep.

What they read that a real robot would not have: nothing beyond the hand's own model (link
masses for g(q)), its joint angles and velocities, the tactile pads, its own commands, gravity in
the hand's frame with the carrying acceleration (what the arm knows of its own pose and motion;
HoldForce-v0's ``carry`` and ``turn`` change it), and the object's *nominal* mass, friction
coefficient and shape (for the centre-of-mass estimate). Where the observation includes the
object pose (``obs_mode`` with ``state``) the centre of mass is taken from it; with
``obs_mode="tactile"`` it is estimated from the contacts and the nominal shape.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.experts.base import ExpertBase, register_expert
from dexgym.experts.perception import PadDenoiser, tactile_contacts
from dexgym.grasp import ForceOptimizer, GripMarginOptimizer, contact_frames, contact_hand_jacobian, grasp_matrix
from dexgym.grasp.closure import squeeze_force
from dexgym.hands.dynamics import HandDynamics
from dexgym.kinematics import HandKinematics


class TactileForceController(ExpertBase):
    """Shared machinery of the force experts (see the module docstring).

    Args:
        env: a dexgym environment (Grasp-v0, HoldForce-v0, any hand with fingertip pads).
        method: force-optimisation method: ``qp`` (seed 000), ``lp`` (seed 003), ``socp``, ``socp_qp``.
        n_edges: friction-pyramid edges (seed 003 used 8).
        mu_safety: the optimiser's friction coefficient is ``mu_safety * mu`` (margin against slip).
        load_safety: the nominal load is multiplied by this.
        torque_margin: fraction of the torque limits kept in reserve (seed 003's delta tau).
        close_speed: closing-path progress per control step before contact (fraction of the path).
        contact_threshold_n: a fingertip is in contact when its pad total exceeds this (N).
        preload_rad: extra closing of a finger's servo target once it touches, before the first solve.
        min_normal_n: every touching fingertip is kept at least this normal force (N).
        extra_grip_n: grip (N) added by an in-cone squeeze on top of the load-bearing forces (no grip target).
    """

    def __init__(
        self,
        env: gym.Env,
        method: str = "qp",
        n_edges: int = 8,
        mu_safety: float = 0.6,
        load_safety: float = 1.5,
        torque_margin: float = 0.1,
        close_speed: float = 0.02,
        contact_threshold_n: float = 0.1,
        preload_rad: float = 0.05,
        min_normal_n: float = 0.3,
        extra_grip_n: float = 2.0,
    ) -> None:
        super().__init__(env)
        u = self.unwrapped
        for name, value in (("mu_safety", mu_safety), ("load_safety", load_safety)):
            if not value > 0:
                raise ValueError(f"{name}={value!r} must be positive")
        if not 0 <= torque_margin < 1:
            raise ValueError(f"torque_margin={torque_margin!r} must be in [0, 1)")
        self.method, self.n_edges = method, int(n_edges)
        self.mu_safety, self.load_safety, self.torque_margin = mu_safety, load_safety, torque_margin
        self.close_speed, self.threshold, self.preload = close_speed, contact_threshold_n, preload_rad
        self.min_normal_n = float(min_normal_n)
        self.extra_grip_n = float(extra_grip_n)
        self.hand = u.hand
        if np.any(np.abs(u.scene.coupling).sum(axis=0) == 0):
            raise ValueError(
                f"expert {self.name!r} needs a motor on every actuated joint; hand {u.hand.name!r} drives "
                "its joints through tendons (use the tendon_grip expert)"
            )
        self.kin = HandKinematics(u.hand)
        self.palm_pose = u.palm_pose.copy()
        self.dyn = HandDynamics(u.hand, self.palm_pose, u.model.opt.gravity.copy())
        self.C = u.scene.coupling
        self.tau_max = u.scene.torque_limits.copy()
        self.control = u.control
        self.kp = np.array([a.kp_nm_per_rad for a in u.hand.actuators])
        m = u.model
        self.kv = -m.actuator_biasprm[u.scene.actuator_id, 2] if self.control == "position" else np.zeros_like(self.kp)
        self.act_finger = u.hand.actuator_fingers
        self.n_fingers = len(u.hand.fingers)
        c_pinv = np.linalg.pinv(self.C)
        self._c_pinv = c_pinv
        self.theta_open = c_pinv @ u.hand.open_pose
        self.theta_close = c_pinv @ u.hand.close_pose
        self.mu_nominal = float(u.obj.friction)
        self.mass_nominal = float(u.obj.total_mass_kg)
        self.obj = u.obj
        self._optimizers: dict[int, ForceOptimizer] = {}
        self._margin_optimizers: dict[int, GripMarginOptimizer] = {}
        #: pad totals and centroids read above the sensor's noise (pass-through for a noise-free sensor)
        self.pads = PadDenoiser(u.tactile, contact_threshold_n)
        self.threshold = self.pads.threshold_n
        self.reset()

    # ------------------------------------------------------------------ helpers
    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.progress = np.zeros(self.n_fingers)  # closing-path parameter of each finger
        self.touched = np.zeros(self.n_fingers, dtype=bool)
        self.last_ctrl: np.ndarray | None = None
        self.load_estimate: np.ndarray | None = None
        self.last_feasible: tuple[tuple[int, ...], np.ndarray] | None = None
        #: touching fingers -> (the safety-cascade stage feasible at their last solve, len(cascade) when none was;
        #: steps the cascade has been started at that stage since it last tried the full margin)
        self.cascade_memory: dict[tuple[int, ...], tuple[int, int]] = {}
        self.theta_ref: np.ndarray | None = None  # the hold's reference angles (servo_reference)
        self.free_setpoints: np.ndarray | None = None  # set-points of fingers without touch (hold)
        self.squeeze_torques: np.ndarray | None = None  # actuated torques per newton of grip

    def optimizer(self, n_contacts: int) -> ForceOptimizer:
        if n_contacts not in self._optimizers:
            self._optimizers[n_contacts] = ForceOptimizer(n_contacts, len(self.tau_max), self.n_edges, self.method)
        return self._optimizers[n_contacts]

    def closing_targets(self) -> np.ndarray:
        """Servo targets on each finger's closing path at its current progress."""
        s = self.progress[self.act_finger]
        return self.theta_open + s * (self.theta_close - self.theta_open)

    def object_centre(self, obs: dict[str, np.ndarray], points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """World centre of mass: observed when the observation has it, else from the contacts and the nominal shape."""
        if isinstance(obs, dict) and "object_pos" in obs:
            return self.palm_pose[:3, :3] @ obs["object_pos"] + self.palm_pose[:3, 3]
        o = self.obj
        depth = {"sphere": o.size_m[0], "cylinder": o.size_m[0], "bottle": o.size_m[0]}.get(
            o.shape, float(np.mean(o.size_m[:2]))
        )
        return np.mean(points + depth * normals, axis=0)

    def gravity_now(self) -> np.ndarray:
        """Gravity in the hand's frame now (m/s^2), less the carrying acceleration where the hand moves.

        In HoldForce-v0's ``carry`` and ``turn`` the hand moves and the env realises it by setting
        ``model.opt.gravity`` (g - a in the hand's frame); a real hand's arm knows its orientation and
        its commanded acceleration, so the expert reads it each step.
        """
        return np.array(self.unwrapped.model.opt.gravity, dtype=float)

    def actuated_state(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.asarray(obs["joint_pos"], dtype=float)
        qd = np.asarray(obs["joint_vel"], dtype=float)
        return q, self._c_pinv @ q, self._c_pinv @ qd

    def command(self, tau: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """The action applying actuated torques ``tau`` (torque mode) or holding them with the servos."""
        u = self.unwrapped
        if self.control == "torque":
            ctrl = np.clip(tau, -self.tau_max, self.tau_max)
        else:
            ctrl = theta + tau / self.kp  # seed 003, eq. 9.27
        self.last_ctrl = ctrl
        return u.ctrl_to_action(ctrl).clip(-1.0, 1.0)

    def motor_torques(self, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray | None:
        """The actuated torques the motors applied last step (from the last command)."""
        if self.last_ctrl is None:
            return None
        if self.control == "torque":
            return np.clip(self.last_ctrl, -self.tau_max, self.tau_max)
        return np.clip(self.kp * (self.last_ctrl - theta) - self.kv * theta_dot, -self.tau_max, self.tau_max)

    def grip_internal_force(self, G: np.ndarray, n_c: int) -> np.ndarray:
        """The internal force (in N(G)) closest to a pure unit squeeze along every contact normal."""
        squeeze = np.zeros(3 * n_c)
        squeeze[0::3] = 1.0
        return squeeze - np.linalg.pinv(G) @ (G @ squeeze)

    # ------------------------------------------------------------------ the step
    def solve_forces(
        self,
        obs: dict[str, np.ndarray],
        wrench: np.ndarray,
        grip_target_n: float | None,
    ) -> tuple[np.ndarray | None, dict[str, Any]]:
        """Actuated torques holding the object (None if the contacts cannot), with diagnostics."""
        q, theta, theta_dot = self.actuated_state(obs)
        self.dyn.set_gravity(self.gravity_now())  # g(q) of this step, here and in blended_action
        total, centroid = self.pads.read(obs)
        tc = tactile_contacts(self.kin, q, self.palm_pose, centroid, total, self.threshold)
        diag: dict[str, Any] = {"n_contacts": tc.n, "solve_time_s": 0.0, "status": "none"}
        thumb_in = 0 in tc.fingers.tolist()
        if tc.n < self.min_contacts or not thumb_in:
            if self.hold_last_feasible and self.last_feasible is not None:
                # A contact flickering off must not make a hold fall back to closing (which
                # changes every finger's command at once); the last feasible torques stay.
                diag["status"] = "held"
                return self.last_feasible[1], diag
            return None, diag
        frames = contact_frames(tc.normals)
        centre = self.object_centre(obs, tc.points, tc.normals)
        G = grasp_matrix(tc.points, frames, centre)
        jacp, _ = self.kin.fingertip_jacobians(q, self.palm_pose, self._points_per_finger(tc))
        J = contact_hand_jacobian(jacp[tc.fingers], frames, coupling=self.C)
        g_act = self.C.T @ self.dyn.gravity_torques(q)
        w = wrench.copy()
        # The load the grasp actually carries, from the motor torques (joint torque sensing).
        tau_m = self.motor_torques(theta, theta_dot)
        if tau_m is not None and self.track_load:
            f_est = np.linalg.lstsq(J.T, tau_m - g_act, rcond=None)[0]
            self.grip_estimate = 0.5 * float(np.maximum(f_est[0::3], 0.0).sum())
            carried = -(G @ f_est)  # the external wrench the contacts balance
            est = carried if self.load_estimate is None else 0.7 * self.load_estimate + 0.3 * carried
            self.load_estimate = est
            # Only the weight is tracked: the carried load's component along the nominal load. The
            # estimate's other components are mostly its own error (contact location, servo
            # friction); resisting them would push the object with a net force and make it creep.
            norm = float(np.linalg.norm(w[:3]))
            if norm > 0:
                along = float(est[:3] @ w[:3]) / norm
                w[:3] *= max(1.0, along / norm)
        opt = self.optimizer(tc.n)
        lim = self.tau_max * (1.0 - self.torque_margin)
        if grip_target_n is not None and self.distribution == "margin":
            f = self._margin_forces(G, J, w, lim, g_act, grip_target_n, tc.n, diag)
            if f is not None:
                tau = J.T @ f + g_act
                diag["mean_normal_force_n"] = float(f[0::3].mean())
                self.last_feasible = (tuple(tc.fingers.tolist()), tau)
                return tau, diag
        # A minimum normal force on every touching fingertip (so none goes slack and drifts), by
        # the shift f = f' + f0 with f0 = f_min along each normal: f' >= 0 in its cone puts f in the
        # cone too (the cone is convex and contains f0), G f' = -(w + G f0), tau_u += J^T f0.
        # Safety cascade: the full friction margin first, then a smaller one; then without the
        # minimum force; last the bare friction. Each stage asks only *whether* it is feasible
        # (relax=False: an infeasible stage costs about one solve; no least-infeasible forces are made).
        # A sticky cascade: with the same touching fingers it starts at the stage that was feasible last step
        # (a stricter one that failed there would most likely fail again), and from the full margin again every
        # ``cascade_retry_steps`` steps or when the contacts change -- so a step costs about one solve.
        t0 = time.perf_counter()
        cascade = [(self.min_normal_n, self.mu_safety), (self.min_normal_n, 0.5 * (1.0 + self.mu_safety))]
        cascade += [(0.0, self.mu_safety), (0.0, 0.5 * (1.0 + self.mu_safety)), (0.0, 1.0)]
        fingers = tuple(tc.fingers.tolist())
        # per set of touching fingers: a contact flickering between two sets (a box's edge) keeps both sets' stages
        memory = self.cascade_memory.get(fingers)
        first, age = 0, 0
        same_fingers = memory is not None
        if same_fingers and memory[0] < len(cascade) and memory[1] < self.cascade_retry_steps:
            first, age = memory[0], memory[1] + 1
        n_solves = 0

        def solve_stage(stage: int):
            f_min, factor = cascade[stage]
            f0 = np.zeros(3 * tc.n)
            f0[0::3] = f_min
            sol = opt.solve(
                G, J, w + G @ f0, factor * self.mu_nominal, lim, tau_offset=g_act + J.T @ f0, relax=self.relax
            )
            return sol, f0, f_min, factor

        loosest = None
        if same_fingers and memory[0] == len(cascade):
            # No stage was feasible last step with these fingers. The stages are nested (each one's feasible
            # set holds the stricter ones': f = f' + f0 with f' in a cone lies in the cone), so the loosest
            # alone decides whether any is: one solve for a grasp that stays infeasible (an exact shortcut).
            loosest = solve_stage(len(cascade) - 1)
            n_solves += 1
        if loosest is not None and not loosest[0].feasible:
            sol, f0, f_min, factor = loosest
            stage = len(cascade) - 1
        else:
            for stage in range(first, len(cascade)):
                if loosest is not None and stage == len(cascade) - 1:
                    sol, f0, f_min, factor = loosest  # solved above
                    break
                sol, f0, f_min, factor = solve_stage(stage)
                n_solves += 1
                if sol.feasible:
                    break
        # the next step's start: the stage that was feasible, or len(cascade) when none was
        if len(self.cascade_memory) >= 32:  # a bound (5 fingers: 26 sets of >= 3 contacts with the thumb)
            self.cascade_memory.clear()
        self.cascade_memory[fingers] = (stage if sol.feasible else len(cascade), age if stage == first else 0)
        diag.update(
            solve_time_s=time.perf_counter() - t0,
            status="ok" if sol.feasible else "infeasible",
            method=self.method,
            mu_factor=factor,
            min_normal_n=f_min,
            n_solves=n_solves,  # force problems solved this step (a machine-independent cost)
        )
        if not sol.feasible and not sol.relaxed:
            # no forces to command (and none to report): the last feasible torques, or hold where touching
            keep = self.last_feasible is not None and (
                self.hold_last_feasible or self.last_feasible[0] == tuple(tc.fingers.tolist())
            )
            return (self.last_feasible[1] if keep else None), diag
        diag["objective"] = float(sol.objective)
        f = sol.forces.reshape(-1) + f0
        # A squeeze on top: the internal force (in N(G), so the object's balance is unchanged)
        # deepest inside the friction cones (squeeze_force), per newton of grip (half the summed
        # normal forces). Grasp: a fixed extra grip as a margin against slip; hold: up to the target.
        grip = 0.5 * float(f[0::3].sum())
        extra = self.extra_grip_n if grip_target_n is None else max(0.0, grip_target_n - grip)
        if extra > 0 or (grip_target_n is not None and self.holds_reference):
            unit = squeeze_force(G, self.mu_nominal, self.n_edges)
            if unit is None:  # no internal force inside the cones: the normal squeeze projected on N(G)
                unit = self.grip_internal_force(G, tc.n)
                unit = unit / max(0.5 * float(unit[0::3].sum()), 1e-9)
            tau_e = J.T @ unit
            self.squeeze_torques = tau_e  # actuated torques (N m) per newton of grip
        if extra > 0:
            tau0 = J.T @ f + g_act
            with np.errstate(divide="ignore", invalid="ignore"):
                room = np.where(tau_e > 0, (lim - tau0) / tau_e, np.where(tau_e < 0, (-lim - tau0) / tau_e, np.inf))
            f = f + min(extra, max(0.0, float(np.min(room)))) * unit
        tau = J.T @ f + g_act
        diag["mean_normal_force_n"] = float(f[0::3].mean())
        if not sol.feasible:
            # Least-infeasible forces are no command: keep the last feasible torques if there are
            # any for these fingers, else hold the fingers where they touch (tau None). With
            # ``hold_last_feasible`` the last feasible torques are kept whatever fingers they were
            # for: a finger flickering in and out of contact must not make the grasp let go.
            if self.last_feasible is not None and (
                self.hold_last_feasible or self.last_feasible[0] == tuple(tc.fingers.tolist())
            ):
                return self.last_feasible[1], diag
            return None, diag
        self.last_feasible = (tuple(tc.fingers.tolist()), tau)
        # fingers without contact keep closing (their rows of tau are only gravity compensation)
        return tau, diag

    #: how the grip target is met: ``margin`` (the forces farthest inside the cones at the grip,
    #: :mod:`dexgym.grasp.grip_margin`; set by ``hold_qp``'s constructor with its margin and
    #: overshoot) or ``squeeze`` (the optimiser's forces plus an in-cone squeeze)
    distribution = "squeeze"

    def _margin_forces(
        self,
        G: np.ndarray,
        J: np.ndarray,
        w: np.ndarray,
        lim: np.ndarray,
        g_act: np.ndarray,
        grip_n: float,
        n_c: int,
        diag: dict[str, Any],
    ) -> np.ndarray | None:
        """Stacked contact forces (3 n_c,) for the grip target by :class:`GripMarginOptimizer`, or None.

        The most margin at the target grip; if that is under ``margin_required_n``, the least grip
        that keeps it, if it is at most ``grip_overshoot_n`` above the target; else the most margin
        at that ceiling, or at the target, as long as it is inside the cones; else None (the
        caller's cascade takes over).
        """
        opt = self._margin_optimizers.get(n_c)
        if opt is None:
            opt = self._margin_optimizers[n_c] = GripMarginOptimizer(n_c, len(self.tau_max), self.n_edges)
        mu, f_min = self.mu_nominal, self.min_normal_n
        t0 = time.perf_counter()
        at_grip = opt.solve(G, J, w, mu, lim, g_act, grip_n=grip_n, f_min=f_min)
        chosen, stage = at_grip, "margin_at_grip"
        if not (at_grip.feasible and at_grip.margin_n >= self.margin_required_n):
            least = opt.solve(G, J, w, mu, lim, g_act, margin_n=self.margin_required_n, f_min=f_min)
            ceiling = grip_n + self.grip_overshoot_n
            if least.feasible and least.grip_n <= ceiling:
                chosen, stage = least, "least_grip_for_margin"
            else:
                capped = opt.solve(G, J, w, mu, lim, g_act, grip_n=ceiling, f_min=f_min)
                if capped.feasible and capped.margin_n >= 0.0:
                    chosen, stage = capped, "margin_at_grip_ceiling"
                elif not (at_grip.feasible and at_grip.margin_n >= 0.0):
                    diag["margin_status"] = at_grip.status
                    return None
        diag.update(
            solve_time_s=time.perf_counter() - t0,
            status="ok",
            method="margin",
            stage=stage,
            friction_margin_plan_n=chosen.margin_n,
            grip_plan_n=chosen.grip_n,
        )
        return chosen.forces.reshape(-1)

    def _points_per_finger(self, tc) -> np.ndarray:
        pts = np.zeros((self.n_fingers, 3))
        pts[tc.fingers] = tc.points
        return pts

    track_load = False
    #: compute the least-infeasible forces of an infeasible cascade (they are never commanded; off: ~one
    #: solve per infeasible stage, see ForceOptimizer.solve's ``relax``)
    relax = False
    #: steps a cascade may start below its full margin (at the stage feasible last step) before it retries it
    cascade_retry_steps = 10
    #: on an infeasible solve, keep the last feasible torques even if they were for other contacts
    hold_last_feasible = False
    #: close the thumb (finger 0) before the others
    thumb_first = True
    #: contacts (thumb included) before forces are optimised
    min_contacts = 3

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:  # pragma: no cover - subclasses
        raise NotImplementedError

    def sense(self, obs: Any) -> dict[str, np.ndarray]:
        """The observation as a dict with the pads in it: an ``obs_mode`` without tactile keys (``state``)
        gets them from the env's own pads (the robot's sensor, read as the env reads it)."""
        obs = self.observation_dict(obs)
        if "tactile_total" in obs and "tactile_centroid" in obs:
            return obs
        u = self.unwrapped
        frame = u.tactile.summarise(u.tactile_frame.taxels)
        return {**obs, "tactile": frame.taxels, "tactile_total": frame.total_n, "tactile_centroid": frame.centroid_tip}

    def closing_step(self, obs: dict[str, np.ndarray]) -> None:
        _, theta, _ = self.actuated_state(obs)
        where = self.path_position(theta)
        if self.last_ctrl is None:  # first step: start each finger's path where the finger is
            self.progress = where.copy()
        touching = self.pads.read(obs)[0] > self.threshold
        new = touching & ~self.touched
        self.progress[new] += self.preload / max(1e-9, float(np.linalg.norm(self.theta_close - self.theta_open)))
        # A finger without contact closes on from where it actually is (the object may have moved
        # away from it); a stale, further-closed target would make it strike the object.
        self.touched = touching
        # The thumb closes first and waits for the object; the fingers follow once it touches
        # (or once it has run its path), so they push the object into the thumb, not past it.
        speed = np.full(self.n_fingers, self.close_speed)
        if self.thumb_first and not touching[0] and where[0] < 0.999:
            speed[1:] = 0.0
        free = ~touching
        self.progress[free] = where[free] + speed[free]
        self.progress = np.clip(self.progress, 0.0, 1.0)

    def path_position(self, theta: np.ndarray) -> np.ndarray:
        """Each finger's position on its closing path (least-squares projection of its joints)."""
        d = self.theta_close - self.theta_open
        out = np.zeros(self.n_fingers)
        for k in range(self.n_fingers):
            sel = self.act_finger == k
            dk = d[sel]
            out[k] = np.clip((theta[sel] - self.theta_open[sel]) @ dk / max(dk @ dk, 1e-12), 0.0, 1.0)
        return out

    #: share s of the servos' stiffness kept about the hold's reference angles (position control)
    stiffness_share = 0.0
    #: fingers that do not touch keep closing (False: they keep the set-points they had when the
    #: solved hold began); with a held reference, a free finger's reference follows it, so the
    #: stiffness holds it where it touches again
    close_free_fingers = True

    @property
    def holds_reference(self) -> bool:
        """Whether set-points are taken about a held reference (position control, stiffness kept)."""
        return self.control == "position" and self.stiffness_share > 0

    def servo_reference(self, theta: np.ndarray) -> np.ndarray:
        """The angles the set-points theta_ref + tau / K are taken about (seed 003, eq. 9.27).

        Eq. 9.27 computes the motor set-points for the link angles q at contact detection; the
        servo stiffness K then holds the fingers about q while they exert tau. Taken about the
        current angles every step (``stiffness_share = 0``) the servos exert tau wherever the
        fingers are -- pure force control, under which the plan's errors (contact locations,
        phalanx contacts the pads do not see) make the object creep and turn until the grasp is
        lost. With ``stiffness_share = s`` they are taken about theta + s (theta_ref - theta), the
        reference theta_ref latched at the first solved step (and moved by the grip regulation).
        """
        if not self.holds_reference:
            return theta
        if self.theta_ref is None:
            self.theta_ref = theta.copy()
        return theta + self.stiffness_share * (self.theta_ref - theta)

    def blended_action(self, obs: dict[str, np.ndarray], tau: np.ndarray | None) -> np.ndarray:
        """Solved torques on touching fingers; closing motion on the others."""
        _, theta, theta_dot = self.actuated_state(obs)
        target = self.closing_targets()
        if self.control == "position":
            if tau is None:
                ctrl = target
            else:
                free = ~self.touched[self.act_finger]
                if self.close_free_fingers and self.theta_ref is not None:
                    self.theta_ref[free] = theta[free]  # re-latched where the finger touches again
                ctrl = self.servo_reference(theta) + tau / self.kp
                if self.close_free_fingers:
                    ctrl[free] = target[free]
                else:
                    if self.free_setpoints is None:
                        self.free_setpoints = (self.last_ctrl if self.last_ctrl is not None else target).copy()
                    ctrl[free] = self.free_setpoints[free]
            self.last_ctrl = ctrl
            return self.unwrapped.ctrl_to_action(ctrl).clip(-1.0, 1.0)
        # torque mode: a PD towards the closing target for free fingers, the solved torques otherwise
        g_act = self.C.T @ self.dyn.gravity_torques(np.asarray(obs["joint_pos"]))
        pd = self.kp * (target - theta) - 2.0 * np.sqrt(self.kp * 2e-3) * theta_dot + g_act
        ctrl = pd if tau is None else np.where(self.touched[self.act_finger], tau, pd)
        ctrl = np.clip(ctrl, -self.tau_max, self.tau_max)
        self.last_ctrl = ctrl
        return self.unwrapped.ctrl_to_action(ctrl).clip(-1.0, 1.0)


@register_expert(
    "grasp_qp",
    ("dexgym/Grasp-v0",),
    "closes until touch, then the seed-000 torque QP (or the seed-003 LP) from tactile contacts",
)
class GraspQPExpert(TactileForceController):
    """``grasp_qp`` for Grasp-v0: preshape, close until tactile contact, optimal forces, hold.

    See :mod:`dexgym.experts.grasp_force` for the method and what it reads. The load is the
    object's nominal weight times ``load_safety``, resisted from the first solve on (before the
    support drops), so nothing changes when the support goes.
    """

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        obs = self.sense(obs)
        self.closing_step(obs)
        w = np.zeros(6)
        w[:3] = self.load_safety * self.mass_nominal * self.gravity_now()
        tau, diag = self.solve_forces(obs, w, grip_target_n=None)
        self.diagnostics = diag
        action = self.blended_action(obs, tau)
        self.unwrapped.set_policy_diagnostics(diag)
        return action


@register_expert(
    "hold_qp",
    ("dexgym/HoldForce-v0",),
    "re-solves the force QP every step from tactile contacts and the torque-sensed load; regulates the grip",
)
class HoldQPExpert(TactileForceController):
    """``hold_qp`` for HoldForce-v0: re-solve every step, regulate the grip to the target.

    The load is the larger (per axis) of the nominal weight times ``load_safety`` and the wrench
    the grasp is measured to carry (from the motor torques); the internal force along N(G) then
    sets the grip (half the summed fingertip normal forces) to the task's target (``obs["goal"]``),
    with an integral correction on the grip sensed through the joint torques.

    In position control the set-points are taken about a held reference (``stiffness_share`` = 0.5
    of the servo stiffness kept about the angles of the first solved step; seed 003's eq. 9.27 is
    evaluated at contact detection), the grip integral moves that reference along the squeeze, a
    finger without touch closes on slowly (``close_speed`` 0.002 of its path a step, a tenth of
    ``grasp_qp``'s; its reference follows it and is held where it touches again) and a step with
    too few touching fingers keeps the last feasible torques. Measured on HoldForce-v0 under MuJoCo's
    soft friction (``noslip=False``; benchmarks/README.md): together they took most drops away -- the pure-force
    version (``stiffness_share`` 0, free fingers closing at the grasp's speed) let an undisturbed
    bottle creep 10-13 mm from low-contact starts, and dropped it under the pulses; free fingers
    closing at the grasp's speed against a held reference struck the object (dlr_hit2 bottle 66/80).
    HoldForce-v0 now runs the no-slip pass, which removes most of that creep; the held reference
    still halves the displacement of those starts there (0.4 vs 0.8-0.9 mm).

    Args (beyond :class:`TactileForceController`'s):
        regulate_grip: squeeze up to the grip target (False: the optimiser's forces only).
        distribution: ``squeeze`` (default) or ``margin`` (:mod:`dexgym.grasp.grip_margin`).
        margin_required_n: friction margin (N, distance of every contact force from its pyramid's
            faces) the ``margin`` distribution keeps: below it at the target grip, the grip rises to
            the least that keeps it ...
        grip_overshoot_n: ... but by at most this much (N) above the target (then: the most margin
            at that grip).
        close_speed: closing-path progress per step of a finger without touch (in a hold: one
            that lost it).
    """

    track_load = True
    hold_last_feasible = True
    grip_integral_gain = 0.3
    stiffness_share = 0.5

    def __init__(
        self,
        env: gym.Env,
        mu_safety: float = 1.0,
        load_safety: float = 1.0,
        min_normal_n: float = 0.1,
        regulate_grip: bool = True,
        distribution: str = "squeeze",
        margin_required_n: float = 0.05,
        grip_overshoot_n: float = 0.8,
        close_speed: float = 0.002,
        **kwargs: Any,
    ) -> None:
        # The squeeze up to the target grip is the margin here: the load-bearing solution itself
        # takes no more than the load needs, or it alone would push the grip past the target.
        # regulate_grip=False: only the optimiser's forces (e.g. the seed-003 LP's least normal forces).
        # distribution="margin": the grip-margin problems instead (dexgym.grasp.grip_margin); measured
        # no better than the squeeze on the failing HoldForce rows (see benchmarks/README.md), so not the default.
        if distribution not in ("squeeze", "margin"):
            raise ValueError(f"distribution={distribution!r} is not valid; expected 'squeeze' or 'margin'")
        if not (margin_required_n >= 0 and grip_overshoot_n >= 0):
            raise ValueError(
                f"margin_required_n={margin_required_n!r} and grip_overshoot_n={grip_overshoot_n!r} must be >= 0 (N)"
            )
        self.distribution = distribution
        self.margin_required_n, self.grip_overshoot_n = float(margin_required_n), float(grip_overshoot_n)
        super().__init__(
            env,
            mu_safety=mu_safety,
            load_safety=load_safety,
            min_normal_n=min_normal_n,
            close_speed=close_speed,
            **kwargs,
        )
        self.regulate_grip = bool(regulate_grip)

    #: object-position impedance (seed 002, eq. 4.2's K_p dp): N per m of drift, N s per m of velocity
    hold_stiffness_n_per_m = 60.0
    hold_damping_ns_per_m = 3.0

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.grip_correction = 0.0
        self.grip_estimate: float | None = None
        self.hold_reference: np.ndarray | None = None
        self.last_centre: np.ndarray | None = None

    def _restoring_force(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """A force pulling the object back to where the episode found it (an object impedance).

        The object's position is read from the observation when observed, else from the centroid
        of the tactile contact points (then only its drift relative to the fingers is seen).
        """
        if "object_pos" in obs:
            centre = self.palm_pose[:3, :3] @ obs["object_pos"] + self.palm_pose[:3, 3]
        else:
            q = np.asarray(obs["joint_pos"], dtype=float)
            total, centroid = self.pads.read(obs)
            tc = tactile_contacts(self.kin, q, self.palm_pose, centroid, total, self.threshold)
            if tc.n == 0:
                return np.zeros(3)
            centre = tc.points.mean(axis=0)
        if self.hold_reference is None:
            self.hold_reference = centre.copy()
        velocity = np.zeros(3) if self.last_centre is None else (centre - self.last_centre) / self.unwrapped.dt
        self.last_centre = centre
        return self.hold_stiffness_n_per_m * (centre - self.hold_reference) + self.hold_damping_ns_per_m * velocity

    def _regulates_by_reference(self) -> bool:
        return self.holds_reference and self.theta_ref is not None and self.squeeze_torques is not None

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        obs = self.sense(obs)
        self.closing_step(obs)
        w = np.zeros(6)
        w[:3] = self.load_safety * self.mass_nominal * self.gravity_now()
        # w is the wrench the object suffers; adding the drift makes the contacts push it back.
        w[:3] += self._restoring_force(obs)
        target = float(np.asarray(obs["goal"]).ravel()[0]) if ("goal" in obs and self.regulate_grip) else None
        if target is not None:
            # Integral correction on the grip sensed through the joint torques (f = J^-T (tau - g),
            # half its summed normal forces): servo friction and damping make the realised grip differ
            # from the plan, and the pads miss the share of a contact that falls off them.
            if self.grip_estimate is not None:
                error = target - self.grip_estimate
                if self._regulates_by_reference():
                    # The reference moves along the squeeze: the servo stiffness's own share of
                    # the grip is then regulated too (a correction of the target could not
                    # lower it below the load-bearing forces' grip).
                    self.theta_ref += self.grip_integral_gain * error * self.squeeze_torques / self.kp
                else:
                    step = self.grip_integral_gain * error
                    self.grip_correction = float(np.clip(self.grip_correction + step, -2.0, 4.0))
            target += self.grip_correction
        tau, diag = self.solve_forces(obs, w, grip_target_n=target)
        self.diagnostics = diag
        action = self.blended_action(obs, tau)
        self.unwrapped.set_policy_diagnostics(diag)
        return action
