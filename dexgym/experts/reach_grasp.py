"""Experts for ReachGrasp-v0: reach (three ways), then the tactile grasp with the force LP, lift, hold.

Every expert here runs seed 003's closed-loop scheme (section 9.5, steps 1-8):

1. **vision** -- the object's pose from the observation (``object_pos``/``object_quat``, the noisy
   estimate of the env's vision system), averaged over the reach (the object stands still);
2. **reach** -- to the goal configuration x_d: the arm at the *pre-grasp* pose (the grasp pose 10 cm
   back along the fingers, :mod:`dexgym.arms.workspace`) by the anthropomorphic mapping (eqs. 9.5-9.7,
   the human elbow's swivel), the hand at the pre-contact preshape. *How* it gets there is what the
   experts differ in: ``nf_reach_grasp`` follows the navigation-function model of the object
   (:mod:`dexgym.experts.nf_reach_grasp`), ``reach_grasp_linear`` interpolates the joints on a straight
   line (minimum-jerk timing): the baseline of the humanlikeness measure; ``reach_grasp_demo`` plays a
   generated human-like demonstration (:mod:`dexgym.planner.demonstrations`, approach included: the
   expert that records the demonstration datasets). The goal is re-solved when the averaged pose moves
   by more than 2 mm. The reach has converged when the commanded configuration is within 0.01 (rad,
   in every coordinate) of x_d, and the palm (forward kinematics of the measured joints) within 5 mm of
   the goal's;
2b. **approach** -- the palm along its fingers from the pre-grasp to the grasp pose, a straight line with
   a minimum-jerk time law in ``approach_s`` (0.8 s), by resolved-rate inverse kinematics of the arm's
   own DH rows (the straight last stretch of the demonstrations);
3. **grasp** -- the fingers close until the pads feel the object (steps 4-7: tactile centroids mapped
   onto the fingertips, forward kinematics to contact points) and the contact forces are optimised
   (step 8): the grasp-force LP of seed 003 (eqs. 9.21-9.25: least summed normal force, 8-sided
   cones, torque limits less the uncertainty margin) through :class:`~dexgym.experts.grasp_force.
   TactileForceController` -- the ``grasp_qp`` machinery, run in the palm frame with gravity (less the
   arm's commanded acceleration) turned into it, as the arm knows its own pose -- and the set-points
   theta = q + K^-1 tau (eq. 9.27);
4. **lift** -- once the LP has held the object for ``settle_steps`` steps (thumb + two fingers), the arm
   lifts the palm ``lift_m`` (12 cm, for the task's 10) along a minimum-jerk path in ``lift_s`` (1.2 s),
   by resolved-rate inverse kinematics of the arm's own DH rows, keeping the palm's orientation;
5. **hold**.

Commands per env ``control``: ``position`` -- the reference configuration as servo targets;
``velocity`` -- the reference's rate (the expert integrates the same reference the env's servos do,
clamped to the joint ranges); ``torque`` -- computed torque on the arm about the reference (the env
compensates the arm's weight): M(q) (the arm's full joint-space inertia block from the robot's own
model, so the joints' coupling is fed forward) times the reference's acceleration plus a critically
damped PD at 10 rad/s with integral action, the reference's rate and the weight of the fingers and of
the lifted object fed forward (the servos' own stiffness would be unstable sampled at the 25 Hz
control rate); the hand controller's torques. *Measured* (diagnostic runs, cylinder, seeds 0-2): with
the diagonal inertia at home the palm lagged the reference by up to 27 mm and the palm knocked the
object off its stand during the approach; with M(q) the palm stays within ~9 mm of the reference in
the reach and approach and within 1.5 mm while grasping, but the grasps still fail: the fingers'
tactile closing in torque mode makes and loses contact and pushes the object off the stand. Position
and velocity control are the modes these experts solve the task in.

What they read that a real robot would not have: nothing beyond the observation (joints, tactile
pads, the vision estimate of the object's pose), the robot's own model (DH rows, link masses for
g(q), servo gains) and the object's *nominal* mass, friction and shape. Without ``object_pos`` in the
observation (``obs_mode="tactile"``) there is no vision: the expert holds its posture and reports
``expert_status = "no_vision"``; without tactile readings (``obs_mode="state"``) it reaches, closes
the hand to its closed pose blind and lifts (``"blind"``).

Module map: the experts' scheme and phases here; the arm-hand commands per control mode and the palm's inverse
kinematics in :mod:`dexgym.experts.arm_commands`; the hand's tactile grasp controller in
:mod:`dexgym.experts.arm_hand_grasp`.
"""

from __future__ import annotations

import math
import time
from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.arms.kinematics import ArmHandKinematics
from dexgym.experts.arm_commands import ArmCommandMixin
from dexgym.experts.arm_hand_grasp import ArmHandGraspController, _HandScene, _HandView  # noqa: F401 - re-exported
from dexgym.experts.base import ExpertBase, register_expert
from dexgym.planner.demonstrations import DemoGenerator, DemoStyle, draw_style, minimum_jerk

ENV_ID = "dexgym/ReachGrasp-v0"


class ReachGraspExpert(ArmCommandMixin, ExpertBase):
    """The shared scheme of the ReachGrasp-v0 experts (module docstring); subclasses plan the reach.

    Args:
        env: a ReachGrasp-v0 environment.
        lift_m: how far the palm is lifted (m).
        lift_s: in how long (s).
        approach_s: the approach's duration (s).
        settle_steps: control steps the force solution must hold before the lift.
        converge_tol: the reach's convergence tolerance on the commanded configuration (rad).
        palm_tol_m: ... and on the palm's position (m). ``None``: the reach ends when the commanded reference
            has converged, wherever the palm is -- every phase then follows the expert's own plan and touch, not
            where another policy put the arm, which is what labelling that policy's states needs (DAgger:
            ``dexgym collect --executor ... --expert-set palm_tol_m=null``); its own execution still succeeds
            (40/40 seeded episodes on the cylinder, 2026-12-24).
        **grasp: options of :class:`ArmHandGraspController` (``method``, ``torque_margin``, ``mu_safety``, ...).
    """

    def __init__(
        self,
        env: gym.Env,
        lift_m: float = 0.12,
        lift_s: float = 1.2,
        approach_s: float = 0.8,
        settle_steps: int = 5,
        converge_tol: float = 0.01,
        palm_tol_m: float | None = 0.005,
        **grasp: Any,
    ) -> None:
        super().__init__(env)
        u = self.unwrapped
        if not hasattr(u, "arm"):
            raise ValueError(f"expert {self.name!r} needs an arm-hand environment ({ENV_ID})")
        self.arm, self.hand, self.obj, self.layout = u.arm, u.hand, u.obj, u.layout
        self.dt = u.dt
        self.control = u.control
        sc = u.scene
        self.n_arm = sc.n_arm
        self.kin = ArmHandKinematics(self.arm, self.hand)
        self.generator = DemoGenerator(self.layout, self.arm, self.hand, self.dt)
        self.view = _HandView(env)
        self.grasp_ctrl = ArmHandGraspController(self.view, **grasp)
        self.c_hand = sc.hand_coupling
        self.c_hand_pinv = np.linalg.pinv(self.c_hand)
        self.lo, self.hi = sc.actuated_ranges.T
        self.vmax = sc.velocity_limits.copy()
        self.kp = np.array([a.kp_nm_per_rad for a in (*self.arm.actuators, *self.hand.actuators)])
        self.tau_max = sc.torque_limits.copy()
        inertia = self._inertia()
        w = self.torque_bandwidth_rad_s
        self.kp_torque, self.kd_torque = w * w * inertia, 2.0 * w * inertia
        self.lift_m, self.lift_s, self.approach_s = float(lift_m), float(lift_s), float(approach_s)
        self.settle_steps = int(settle_steps)
        if palm_tol_m is not None and not (np.isfinite(palm_tol_m) and palm_tol_m > 0):
            raise ValueError(f"palm_tol_m={palm_tol_m!r} must be None or a distance > 0 (m)")
        self.converge_tol = float(converge_tol)
        self.palm_tol_m = None if palm_tol_m is None else float(palm_tol_m)
        self.g_world = np.array(u.model.opt.gravity, dtype=float)
        self.reset()

    # ------------------------------------------------------------------ episode state
    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.phase = "start"
        self.x_ref: np.ndarray | None = None  # the commanded reference (actuated coordinates)
        self.goal: np.ndarray | None = None
        self.goal_pose: np.ndarray | None = None  # the object pose (x, y, z, yaw) the goal was solved for
        self.grasp_palm: np.ndarray | None = None  # the palm's grasp pose (world) for that estimate
        self.pose_sum = np.zeros(3)
        self.yaw_sum = np.zeros(2)
        self.n_pose = 0
        self.step_count = 0
        self.err_integral = np.zeros(self.n_arm)
        self.ref_rate: np.ndarray | None = None  # torque mode: the reference's last rate (rad/s)
        self.blind_steps = 0
        self.reach_steps = 0
        self.settled = 0
        self.lift_t = 0.0
        self.lift_start: np.ndarray | None = None
        self.approach_t = 0.0
        self.approach_start: np.ndarray | None = None
        self.trajectory: list[np.ndarray] = []  # the measured actuated coordinates during the reach
        self.grasp_ctrl.reset(seed)
        self.status = "start"

    # ------------------------------------------------------------------ perception
    def actuated(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        q = np.asarray(obs["joint_pos"], dtype=float)
        return np.concatenate([q[: self.n_arm], self.c_hand_pinv @ q[self.n_arm :]])

    def object_estimate(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, float]:
        """The averaged vision estimate: centre (m) and yaw (rad; a box's modulo 90 deg, others' any)."""
        p = np.asarray(obs["object_pos"], dtype=float)
        w, x, y, z = np.asarray(obs["object_quat"], dtype=float)
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        self.pose_sum += p
        fold = 4.0 if self.obj.shape == "box" else 1.0
        self.yaw_sum += [math.cos(fold * yaw), math.sin(fold * yaw)]
        self.n_pose += 1
        return self.pose_sum / self.n_pose, math.atan2(self.yaw_sum[1], self.yaw_sum[0]) / fold

    def update_goal(self, centre: np.ndarray, yaw: float, x_now: np.ndarray) -> bool:
        """(Re-)solve the goal configuration when the estimate moved by > 2 mm (or 2 deg); True if it changed."""
        pose = np.array([*centre, yaw])
        if self.goal_pose is not None:
            moved = np.linalg.norm(pose[:3] - self.goal_pose[:3])
            turned = abs(math.remainder(yaw - self.goal_pose[3], 2 * math.pi))
            if moved < 0.002 and turned < math.radians(2.0):
                return False
        guess = x_now[: self.n_arm] if self.goal is None else self.goal[: self.n_arm]
        self.goal, _ = self.generator.grasp_configuration(
            self.obj, self.hand, centre, yaw, guess, self.goal_style(), pregrasp=self.reach_to_pregrasp
        )
        self.goal_pose = pose
        self.grasp_palm = self.layout.palm_grasp_pose(self.hand, self.obj, centre, yaw)
        return True

    #: the reach ends at the pre-grasp and the approach follows (False: the reach ends at the grasp)
    reach_to_pregrasp = True

    def goal_style(self) -> DemoStyle:
        """The style whose elbow swivel and preshape the goal configuration takes (nominal)."""
        return DemoStyle()

    def palm_obs(self, obs: dict[str, np.ndarray], palm: np.ndarray) -> dict[str, np.ndarray]:
        """The observation the hand controller sees: hand joints, pads, the object in the palm frame."""
        n_arm_joints = self.n_arm
        out = {
            "joint_pos": np.asarray(obs["joint_pos"])[n_arm_joints:],
            "joint_vel": np.asarray(obs["joint_vel"])[n_arm_joints:],
            "tactile_total": obs["tactile_total"],
            "tactile_centroid": obs["tactile_centroid"],
        }
        if "object_pos" in obs:
            out["object_pos"] = palm[:3, :3].T @ (np.asarray(obs["object_pos"]) - palm[:3, 3])
        return out

    # ------------------------------------------------------------------ the reach (subclasses)
    def plan_reach(self, x_now: np.ndarray) -> None:
        """Called when the goal is (re)solved: prepare the reach from ``x_now`` (the reference)."""

    def reach_step(self, x_ref: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """The next reference configuration of the reach."""
        raise NotImplementedError

    def reach_converged(self, obs: dict[str, np.ndarray]) -> bool:
        if np.max(np.abs(self.x_ref - self.goal)) > self.converge_tol:
            return False
        if self.palm_tol_m is None:  # the plan alone (a labeller of another policy's states)
            return True
        palm = self.kin.palm_pose(np.asarray(obs["joint_pos"])[: self.n_arm])
        goal_palm = self.kin.palm_pose(self.goal[: self.n_arm])
        return float(np.linalg.norm(palm[:3, 3] - goal_palm[:3, 3])) < self.palm_tol_m

    # ------------------------------------------------------------------ the step
    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        t0 = time.perf_counter()
        obs = obs if isinstance(obs, dict) else gym.spaces.unflatten(self.unwrapped.dict_observation_space, obs)
        x_now = self.actuated(obs)
        if self.x_ref is None:
            self.x_ref = x_now.copy()
        self.step_count += 1
        diag: dict[str, Any] = {}
        if "object_pos" not in obs:
            self.status = "no_vision"
            action = self.command(self.x_ref, obs)
        else:
            action = self._act(obs, x_now, diag)
        self.diagnostics = {
            "status": self.status,
            "phase": self.phase,
            "solve_time_s": time.perf_counter() - t0,
            **diag,
        }
        self.unwrapped.set_policy_diagnostics(self.diagnostics)
        return action

    def _act(self, obs: dict[str, np.ndarray], x_now: np.ndarray, diag: dict[str, Any]) -> np.ndarray:
        n = self.n_arm
        if self.phase in ("start", "reach"):
            centre, yaw = self.object_estimate(obs)
            if self.update_goal(centre, yaw, x_now):
                self.plan_reach(self.x_ref)
            if self.phase == "start":
                self.phase = "reach"
            self.trajectory.append(x_now)
            self.reach_steps += 1
            target = self.reach_step(self.x_ref)
            self.status = "reaching"
            action = self.command(target, obs)
            if self.reach_converged(obs):
                if self.reach_to_pregrasp:
                    self.phase, self.approach_t = "approach", 0.0
                    self.approach_start = self.kin.palm_pose(self.x_ref[:n])
                else:
                    self.phase = "grasp"
            return action
        if self.phase == "approach":
            self.approach_t += self.dt
            s = float(minimum_jerk(self.approach_t / self.approach_s))
            goal = self.grasp_palm.copy()
            goal[:3, 3] = (1 - s) * self.approach_start[:3, 3] + s * self.grasp_palm[:3, 3]
            arm = self.palm_ik(self.x_ref[:n], goal)
            self.status = "approaching"
            action = self.command(np.concatenate([arm, self.goal[n:]]), obs)
            if self.approach_t >= self.approach_s:
                self.phase = "grasp"
            return action
        palm = self.kin.palm_pose(np.asarray(obs["joint_pos"])[:n])
        accel = np.zeros(3)
        arm_target = self.x_ref[:n]
        if self.phase == "lift":
            self.lift_t += self.dt
            tau = min(1.0, self.lift_t / self.lift_s)
            goal = self.lift_start.copy()
            goal[2, 3] += float(minimum_jerk(tau)) * self.lift_m
            accel[2] = self.lift_m * (60 * tau - 180 * tau**2 + 120 * tau**3) / self.lift_s**2 if tau < 1 else 0.0
            arm_target = self.palm_ik(self.x_ref[:n], goal)
            if tau >= 1.0:
                self.phase = "hold"
        self.view.gravity_palm = palm[:3, :3].T @ (self.g_world - accel)
        target = np.concatenate([arm_target, self.goal[n:]])
        if "tactile_total" not in obs:  # no pads: close blind, lift after a second
            self.status = "blind"
            target[n:] = self.grasp_ctrl.theta_close
            self.blind_steps += 1
            if self.phase == "grasp" and self.blind_steps > round(1.0 / self.dt):
                self._start_lift()
            return self.command(target, obs)
        hand_ctrl, hdiag = self.grasp_ctrl.step(self.palm_obs(obs, palm))
        diag.update({f"grasp_{k}": v for k, v in hdiag.items() if k in ("n_contacts", "objective", "status")})
        solved = hdiag.get("status") == "ok"
        self.status = hdiag.get("status", "none") if self.phase == "grasp" else ("ok" if solved else "holding")
        if self.phase == "grasp":
            self.settled = self.settled + 1 if solved else 0
            if self.settled >= self.settle_steps:
                self._start_lift()
        return self.command(target, obs, hand_ctrl)

    def _start_lift(self) -> None:
        self.phase = "lift"
        self.lift_t = 0.0
        self.lift_start = self.kin.palm_pose(self.x_ref[: self.n_arm])


@register_expert(
    "reach_grasp_demo",
    (ENV_ID,),
    "plays a generated human-like demonstration (minimum-jerk wrist, human elbow, synergy preshape), "
    "then the tactile grasp with the force LP and the lift",
)
class DemoReachExpert(ReachGraspExpert):
    """The human-like demonstration, executed: the expert that records the demonstration datasets.

    At the first step it generates a demonstration (:meth:`DemoGenerator.generate`, the style drawn from
    the expert's generator, seeded by ``reset(seed)``) from the start configuration to the grasp of the
    object where vision sees it, and plays it back as the reference (one sample per control step); the
    goal is the demonstration's own last configuration. It does not re-plan when the estimate moves
    (the hand then corrects on the last samples' way to the updated goal).
    """

    reach_to_pregrasp = False

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.demo = None
        self.style = draw_style(self._rng)

    def goal_style(self) -> DemoStyle:
        return self.style

    def plan_reach(self, x_now: np.ndarray) -> None:
        if self.demo is not None:
            return
        centre, yaw = self.goal_pose[:3], float(self.goal_pose[3])
        self.demo = self.generator.generate(
            self.obj, self.hand, centre, yaw, x_now[: self.n_arm], x_now[self.n_arm :], self.style
        )
        self.goal = self.demo.x[-1].copy()

    def reach_step(self, x_ref: np.ndarray) -> np.ndarray:
        k = min(self.reach_steps, len(self.demo.x) - 1)
        target = self.demo.x[k]
        if k == len(self.demo.x) - 1:  # the last sample reached: on to the (possibly updated) goal
            step = np.clip(self.goal - x_ref, -0.02, 0.02)
            return x_ref + step
        return target


@register_expert(
    "reach_grasp_linear",
    (ENV_ID,),
    "straight-line joint interpolation to the goal configuration (minimum-jerk timing), then the tactile "
    "grasp with the force LP and the lift: the humanlikeness baseline",
)
class LinearReachExpert(ReachGraspExpert):
    """The baseline: x(t) = x_0 + s(t/T) (x_d - x_0), s the minimum-jerk law, T ``duration_s``.

    Re-planned from the current reference whenever the goal is re-solved.
    """

    def __init__(self, env: gym.Env, duration_s: float = 2.0, **kwargs: Any) -> None:
        self.duration_s = float(duration_s)
        super().__init__(env, **kwargs)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.x_start: np.ndarray | None = None
        self.t_plan = 0

    def plan_reach(self, x_now: np.ndarray) -> None:
        if self.x_start is None:
            self.x_start = x_now.copy()
            self.t_plan = self.reach_steps

    def reach_step(self, x_ref: np.ndarray) -> np.ndarray:
        tau = (self.reach_steps - self.t_plan) * self.dt / self.duration_s
        return self.x_start + float(minimum_jerk(tau)) * (self.goal - self.x_start)
