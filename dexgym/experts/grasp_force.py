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

The shared controller is composed of two mixins along the steps above: the force step (1-4) is
:mod:`dexgym.experts.force_distribution`, the fingers' closing and their commands (5)
:mod:`dexgym.experts.finger_commands`; this module holds the controller's set-up and the two experts.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.experts.base import ExpertBase, register_expert
from dexgym.experts.finger_commands import FingerCommandMixin
from dexgym.experts.force_distribution import ForceDistributionMixin
from dexgym.experts.perception import PadDenoiser, tactile_contacts
from dexgym.grasp import ForceOptimizer, GripMarginOptimizer
from dexgym.hands.dynamics import HandDynamics
from dexgym.kinematics import HandKinematics


class TactileForceController(ForceDistributionMixin, FingerCommandMixin, ExpertBase):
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
