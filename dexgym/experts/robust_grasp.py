"""``robust_grasp``: seed 003's grasping scheme (section 9.4-9.5) on Grasp-v0 and HoldForce-v0.

1. **Close onto the grasp.** The fingers close along the hand's closing path -- through the synthesised robust
   grasp's contacts when the env starts from it (``grasp="robust"``, :mod:`dexgym.envs.grasp_start`) -- until the
   tactile pads feel the object (thumb first).
2. **Forces by the LP with the uncertainty margins** (eqs. 9.21-9.25): least summed normal force over the contacts
   located by touch (seed 003, steps 4-8) and the fingers hovering within 3 mm of the object (where the observation
   has its pose: planned at the nearest surface point, so the LP may load them again), 8-sided pyramids, torque
   limits reduced by ``delta tau`` derived from the contact-position and centre-of-mass uncertainties
   (:func:`dexgym.grasp.uncertainty.torque_margin`, seed 003's 1 cm and 3 cm by default), cones narrowed by the
   contact-normal uncertainty of touch (1 deg: ``mu' = tan(atan mu - 1 deg)``) -- in place of a flat friction
   margin. The load: the object's nominal weight under the hand's gravity, plus an object impedance (seed 002,
   eq. 4.2's ``K_p dp``) pulling it back to where the hold began. On HoldForce-v0 an in-cone squeeze (in N(G): the
   object's balance unchanged) brings the grip to the task's target; elsewhere a squeeze of ``squeeze_fraction``
   of the LP's grip, raised for a moment after the hand's gravity turns (a pose change), and the grip is let go by
   at most ``release_rate`` a step (a new LP vertex may hold the object with other contacts). Optionally
   (``mass_estimate_s``) the object is weighed in the hand: for the first seconds of the hold the impedance's
   steady push along gravity -- the share of the weight the nominal mass leaves out, or puts in too much -- is
   integrated into the load's mass, which is then kept (later pushes are manipulation, not weight).
3. **Forces the hand applies** (:mod:`dexgym.experts.force_tracking`): the servo set-points of eq. 9.27 with the
   flexible-joint stiffness identified from the simulated servos, about the angles where the hold began (the
   servos' stiffness holds the fingers), and an inner loop integrating each fingertip's planned-minus-sensed
   normal force into its command -- sensed by the pad where the contact is well on it, else by the flexible-joint
   model (``J_i^T f_i = K (theta - q) - g``) -- so the normal forces the object feels are the plan's.

What it reads that a real robot would not have: as ``grasp_qp`` / ``hold_qp`` (:mod:`dexgym.experts.grasp_force`):
the hand's own model, joint angles, tactile pads, its commands, gravity in the hand's frame, the object's nominal
mass, friction and shape, and the object's pose where the observation has it (``obs_mode="tactile"``: no hovering
contacts, the impedance sees the contacts' centroid). It needs the pads: an observation without them is refused.

The expert's own module holds its options and the plan (step 2's LP, the squeeze, the inner loop's start);
the contacts it plans at are :mod:`dexgym.experts.robust_contacts`, the load and the grip
:mod:`dexgym.experts.robust_load`.
"""

from __future__ import annotations

import time
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from dexgym.experts.base import register_expert
from dexgym.experts.force_tracking import NormalForceTracker, identify_flexible_joints
from dexgym.experts.grasp_force import TactileForceController
from dexgym.experts.perception import TactileContacts, tactile_contacts
from dexgym.experts.robust_contacts import PlanContactsMixin
from dexgym.experts.robust_load import LoadAndGripMixin
from dexgym.grasp.closure import squeeze_force
from dexgym.grasp.uncertainty import Uncertainty, contact_joint_map, torque_margin


class PlanInputs(NamedTuple):
    """What the last plan was made from (for diagnostics: ``benchmarks/hold_scenarios.py budget``)."""

    contacts: TactileContacts  #: the contacts as touch located them (world frame)
    joint_pos: np.ndarray  #: joint angles (rad)
    centre: np.ndarray  #: the object centre the grasp matrix was taken about (world, m)
    restoring_force_n: np.ndarray  #: the impedance's force added to the load (world, N)


@register_expert(
    "robust_grasp",
    ("dexgym/Grasp-v0", "dexgym/HoldForce-v0"),
    "seed 003: closes onto the (robust) pre-grasp; the LP with the uncertainty torque margin; an inner loop on "
    "the tactile normal forces",
)
class RobustGraspExpert(PlanContactsMixin, LoadAndGripMixin, TactileForceController):
    """See :mod:`dexgym.experts.robust_grasp`.

    Args:
        env: Grasp-v0 or HoldForce-v0 (best with ``grasp="robust"``).
        contact_uncertainty_m: contact-position uncertainty of the torque margin (seed 003: 1 cm).
        com_uncertainty_m: centre-of-mass uncertainty of the torque margin (seed 003: 3 cm).
        normal_uncertainty_rad: how far a contact normal located by touch may be off (rad): the LP's friction
            cones are narrowed by it, ``mu' = tan(atan(mu) - d)`` (the tactile contacts' normals measured within
            1-2 deg of the simulator's on the seed-003 bottle).
        regulate_grip: squeeze up to the task's grip target where the observation has one (HoldForce-v0).
        squeeze_fraction: without a grip target, the squeeze added to the LP's forces, as a share of their grip.
        track_forces: run the tactile inner loop on the normal forces.
        tracking_gain: the inner loop's integral gain (share of the error per step).
        stiffness_share: share of the servo stiffness kept about the hold's reference angles (position control).
        hold_close_speed: closing speed of a finger without touch once the hold has begun (share of its path a step).
        min_normal_n: every touching fingertip keeps at least this normal force in the plan (N).
        track_load: scale the load by the weight the grasp is measured to carry.
        object_stiffness_n_per_m / object_damping_ns_per_m: the object impedance (seed 002, eq. 4.2's ``K_p dp``):
            the contacts push the object back to where the hold began (from its observed position).
        object_reference_s: None (default): the impedance's reference stays where the hold began. A time constant
            (s): the reference follows the object with it, so the impedance resists a slip (fast) but stops
            pushing against a settled offset (a liquid that has moved, a grasp that has rolled).
        transient_squeeze: the squeeze share added after the hand's gravity turns by more than 2 deg in a step (a
            pose change), decaying with a 0.15 s time constant (0: none).
        mass_estimate_s: None (default): the load is the nominal mass. A duration (s): for that long after the
            hold begins the load's mass follows the impedance's push along gravity (time constant
            ``mass_estimate_tau_s``), within 0.7-1.3 of the nominal; then it is kept.
        mass_estimate_tau_s: the mass estimate's time constant (s).
        **kwargs: :class:`~dexgym.experts.grasp_force.TactileForceController` options (``n_edges``, ``close_speed``,
            ``contact_threshold_n``, ...).
    """

    hold_last_feasible = True

    def __init__(
        self,
        env: gym.Env,
        contact_uncertainty_m: float = 0.01,
        com_uncertainty_m: float = 0.03,
        normal_uncertainty_rad: float = np.deg2rad(1.0),
        regulate_grip: bool = True,
        squeeze_fraction: float = 0.03,
        track_forces: bool = True,
        tracking_gain: float = 0.3,
        stiffness_share: float = 1.0,
        hold_close_speed: float = 0.01,
        min_normal_n: float = 0.0,
        track_load: bool = False,
        object_stiffness_n_per_m: float = 60.0,
        object_damping_ns_per_m: float = 3.0,
        object_reference_s: float | None = None,
        transient_squeeze: float = 0.5,
        mass_estimate_s: float | None = None,
        mass_estimate_tau_s: float = 0.3,
        **kwargs: Any,
    ) -> None:
        self.uncertainty = Uncertainty(contact_uncertainty_m, com_uncertainty_m)
        if not 0 <= normal_uncertainty_rad < np.pi / 4:
            raise ValueError(f"normal_uncertainty_rad={normal_uncertainty_rad!r} must be in [0, pi/4)")
        self.normal_uncertainty_rad = float(normal_uncertainty_rad)
        if not 0 <= squeeze_fraction <= 1:
            raise ValueError(f"squeeze_fraction={squeeze_fraction!r} must be in [0, 1]")
        if not 0 <= stiffness_share <= 1:
            raise ValueError(f"stiffness_share={stiffness_share!r} must be in [0, 1]")
        kwargs.setdefault("mu_safety", 1.0)
        kwargs.setdefault("torque_margin", 0.0)
        if "tactile" not in getattr(env.unwrapped, "obs_mode", "tactile"):
            raise ValueError(
                f"expert 'robust_grasp' locates contacts by touch: it needs obs_mode 'tactile' or 'state+tactile', "
                f"got {env.unwrapped.obs_mode!r}"
            )
        super().__init__(env, method="lp", load_safety=1.0, min_normal_n=min_normal_n, extra_grip_n=0.0, **kwargs)
        self.regulate_grip = bool(regulate_grip)
        self.squeeze_fraction = float(squeeze_fraction)
        self.track_forces = bool(track_forces)
        self.stiffness_share = float(stiffness_share)
        self.hold_close_speed = float(hold_close_speed)
        self.track_load = bool(track_load)
        if not (object_stiffness_n_per_m >= 0 and object_damping_ns_per_m >= 0):
            raise ValueError(
                f"object_stiffness_n_per_m={object_stiffness_n_per_m!r} and object_damping_ns_per_m="
                f"{object_damping_ns_per_m!r} must be >= 0"
            )
        self.hold_stiffness_n_per_m = float(object_stiffness_n_per_m)
        self.hold_damping_ns_per_m = float(object_damping_ns_per_m)
        if object_reference_s is not None and not (np.isfinite(object_reference_s) and object_reference_s > 0):
            raise ValueError(f"object_reference_s={object_reference_s!r} must be None or a time constant > 0 (s)")
        self.object_reference_s = None if object_reference_s is None else float(object_reference_s)
        if not (np.isfinite(transient_squeeze) and 0 <= transient_squeeze <= 1):
            raise ValueError(f"transient_squeeze={transient_squeeze!r} must be in [0, 1]")
        self.transient_squeeze = float(transient_squeeze)
        if mass_estimate_s is not None and not (np.isfinite(mass_estimate_s) and mass_estimate_s > 0):
            raise ValueError(f"mass_estimate_s={mass_estimate_s!r} must be None or a duration > 0 (s)")
        if not (np.isfinite(mass_estimate_tau_s) and mass_estimate_tau_s > 0):
            raise ValueError(f"mass_estimate_tau_s={mass_estimate_tau_s!r} must be a time constant > 0 (s)")
        self.mass_estimate_s = None if mass_estimate_s is None else float(mass_estimate_s)
        self.mass_estimate_tau_s = float(mass_estimate_tau_s)
        self._closing_speed = self.close_speed
        self.mu_plan = float(np.tan(max(0.0, np.arctan(self.mu_nominal) - self.normal_uncertainty_rad)))
        u = self.unwrapped
        if self.control == "position":
            model = identify_flexible_joints(u.hand, palm_rot=u.palm_pose[:3, :3])
            self.kp = model.stiffness_nm_per_rad.copy()  # eq. 9.27 with the identified K
            self.flexible_joints = model
        self.tracker = NormalForceTracker(self.n_fingers, tracking_gain)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.close_speed = getattr(self, "_closing_speed", self.close_speed)
        self.load_scale = 1.0
        #: the object's mass as estimated in the hand, a share of the nominal (1 without ``mass_estimate_s``)
        self.mass_scale = 1.0
        self._hold_start_s: float | None = None
        self._planned_grip_n = 0.0
        self._hold_centre: np.ndarray | None = None
        self._last_centre: np.ndarray | None = None
        self.planned_fingers = np.zeros(0, dtype=int)
        self.last_plan_inputs: PlanInputs | None = None
        self._last_gravity: np.ndarray | None = None
        self._turned_at = -np.inf
        self.last_forces: dict[tuple[int, ...], np.ndarray] = {}
        if hasattr(self, "tracker"):
            self.tracker.reset()

    # ------------------------------------------------------------------ the step
    def _plan(self, obs: dict[str, np.ndarray], target: float | None) -> tuple[np.ndarray | None, dict[str, Any]]:
        q, _, _ = self.actuated_state(obs)
        gravity = self.gravity_now()
        self.dyn.set_gravity(gravity)
        tc = tactile_contacts(
            self.kin, q, self.palm_pose, obs["tactile_centroid"], obs["tactile_total"], self.threshold
        )
        tc = self._pad_normals_where_degenerate(q, tc)
        tc = self._with_hovering(obs, q, self._geometric_where_off_pad(obs, q, tc))
        self.planned_fingers = tc.fingers
        diag: dict[str, Any] = {"n_contacts": tc.n, "solve_time_s": 0.0, "status": "none"}
        if tc.n < self.min_contacts or 0 not in tc.fingers.tolist():
            if self.last_feasible is not None:
                diag["status"] = "held"
                return self.last_feasible[1], diag
            return None, diag
        centre, G, J, g_act = self._contact_mechanics(obs, q, tc)
        w = np.zeros(6)
        w[:3] = self.mass_nominal * gravity
        if self.track_load:
            self._weight_scale(G, J, g_act, w, obs)
        w[:3] *= self.load_scale
        # the object's drift from where the hold began, pushed back (seed 002, eq. 4.2's K_p dp): the inner loop
        # holds the normal forces to the plan, so the servos' stiffness alone no longer holds the object's position
        restoring = self._restoring_force(obs, tc)
        self._estimate_mass(restoring, gravity)
        w[:3] *= self.mass_scale
        w[:3] += restoring
        self.last_plan_inputs = PlanInputs(tc, q.copy(), centre, restoring)
        key = tuple(tc.fingers.tolist())
        opt = self.optimizer(tc.n)
        cmap = contact_joint_map(self.C, self.act_finger, tc.fingers)
        t0 = time.perf_counter()
        f_prev = self.last_forces.get(key)
        if f_prev is None:  # a first plan for these contacts gives the forces the margin is derived from
            first = opt.solve(G, J, w, self.mu_plan, self.tau_max, tau_offset=g_act)
            f_prev = first.forces.reshape(-1) if first.feasible else np.tile([1.0, 0.0, 0.0], tc.n)
        # seed 003, eq. 9.24: |tau| <= tau_max - delta tau, delta tau from the uncertainties
        delta = torque_margin(G, J, f_prev, cmap, w[:3], self.tau_max, self.uncertainty)
        f0 = np.zeros(3 * tc.n)
        f0[0::3] = self.min_normal_n
        sol, used, mu_used = None, 0.0, self.mu_plan
        # smaller margins where the full ones leave no feasible forces: the torque margin, then the cones'
        for share, mu in ((1.0, self.mu_plan), (0.5, self.mu_plan), (0.0, self.mu_plan), (0.0, self.mu_nominal)):
            sol = opt.solve(G, J, w + G @ f0, mu, self.tau_max - share * delta, tau_offset=g_act + J.T @ f0)
            if sol.feasible:
                used, mu_used = share, mu
                break
        diag.update(
            solve_time_s=time.perf_counter() - t0,
            status="ok" if sol.feasible else "infeasible",
            method="lp",
            delta_tau_max_nm=float((used * delta).max()),
            margin_share=used,
            mu_plan=mu_used,
        )
        if not sol.feasible and not sol.relaxed:
            if self.last_feasible is not None:
                return self.last_feasible[1], diag
            return None, diag
        # an infeasible problem: its least-infeasible forces (cones kept, the residual wrench left to the
        # stiffness) rather than the last plan, made for another load
        f = sol.forces.reshape(-1) + f0
        self.last_forces[key] = f.copy()
        grip = 0.5 * float(f[0::3].sum())
        diag["lp_sum_normal_n"] = 2.0 * grip
        extra = max(0.0, target - grip) if target is not None else self._squeeze_share() * grip
        unit = squeeze_force(G, self.mu_nominal, self.n_edges)
        if unit is None:
            unit = self.grip_internal_force(G, tc.n)
            unit = unit / max(0.5 * float(unit[0::3].sum()), 1e-9)
        # The grip falls by at most ``release_rate`` a step (a squeeze fills in what the plan dropped): a new vertex
        # of the LP can hold the object with other contacts than the last, and a sudden release lets it slip.
        floor = (1.0 - self.release_rate) * self._planned_grip_n
        extra = max(extra, floor - grip)
        if extra > 0:
            f = f + extra * unit
        self._planned_grip_n = 0.5 * float(f[0::3].sum())
        diag["planned_sum_normal_n"] = float(f[0::3].sum())
        diag["mass_estimate_kg"] = self.mass_scale * self.mass_nominal
        diag["mean_normal_force_n"] = float(f[0::3].mean())
        if self.track_forces:
            # the inner loop: the integral of planned - sensed normal force, added to the command; it starts
            # at the sensed forces (sensed - planned), so the hand passes from the closing grip to the plan smoothly
            f = f.copy()
            sensed = self._sensed_normal_forces(obs, tc, J, g_act)
            if self.last_feasible is None:
                self.tracker.start(tc.fingers, sensed - f[0::3])
            f[0::3] += self.tracker.update(tc.fingers, f[0::3], sensed)
        tau = J.T @ f + g_act
        self.last_feasible = (key, tau)
        return tau, diag

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        if self.last_feasible is not None:
            self.close_speed = self.hold_close_speed  # a finger that lost touch closes on slowly
        self.closing_step(obs)
        target = None
        if self.regulate_grip and "goal" in obs:
            target = float(np.asarray(obs["goal"]).ravel()[0])
        tau, diag = self._plan(obs, target)
        self.diagnostics = diag
        if tau is not None and diag.get("status") == "ok":
            self.touched[self.planned_fingers] = True  # hovering fingers are commanded by the plan, not closed on
        action = self.blended_action(obs, tau)
        self.unwrapped.set_policy_diagnostics(diag)
        return action
