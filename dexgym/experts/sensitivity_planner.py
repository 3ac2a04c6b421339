"""``sensitivity_planner``: seed 002's manipulation planner driving the in-hand tasks, with rolling contacts.

For ``dexgym/Translate-v0``, ``dexgym/Rotate-v0`` and ``dexgym/TranslateRotate-v0``:

1. **First grasp** (at the first step of an episode): the grasp NLP of seed 002 (eqs. 4.8-4.14,
   :class:`dexgym.planner.GraspNLP`) over the fingers that hold the object (``HandModel.in_hand_start``), with the
   contact model the simulation has: fingertips that roll on the object without slipping
   (:mod:`dexgym.planner.contacts`). It is solved with ipopt at the object's current pose from the hand's current
   joint angles, the held contacts being where the fingertips feel the object (the tactile centroids on the
   fingertip spheres, seed 003 eq. 9.19; a fingertip that feels nothing: its nearest surface point).
2. **Plan**: the object's reference pose moves on a straight line (in the pose parameter ``a``,
   :mod:`dexgym.planner.pose`) from the start to the commanded target at ``speed_m_s`` / ``speed_rad_s``;
   every control step the next grasp is predicted by the parametric sensitivity ``dx*/da`` of the NLP from the
   KKT system (eqs. 4.18-4.24) plus one corrector iteration (:class:`dexgym.planner.SensitivityPlanner`), the held
   contacts advancing with the rolling; ``method="resolve"`` re-solves with ipopt instead. A pose the hand cannot
   reach by rolling is **infeasible**: the step is retried shorter (``retries`` halvings); if no shorter step is
   feasible either the reference waits, ``info["expert_status"]`` says ``infeasible``, and after
   ``max_rejections`` such steps in a row the expert holds its last grasp (``stopped``). The reference waits while
   the object lags the pose it is to follow by more than the leash (:meth:`SensitivityPlannerExpert.tracked_pose`:
   the reference, or for a synergy hand the pose its plan reaches -- 4 synergies admit 4 of the object's 6
   motions under rolling contacts, :mod:`dexgym.planner.mobility`).
3. **Feedback**: where the observation has the object pose (``obs_mode`` with ``state``), an integral term on
   the pose error shifts the planned pose (``a_plan = a_ref + K_i sum (a_ref - a_measured)``), so the object
   converges to the target despite the servos' compliance. The integral is bounded (``integral_limit_*``); when
   a bound holds it, ``expert.diagnostics["integral_saturated"]`` says so. With ``obs_mode="tactile"`` the plan runs
   open loop.
4. **Execution** -- the planned joint angles plus the torques of the contact forces, through the servo set-points
   ``theta_cmd = theta_plan + (J^T f + g(q)) / kp`` (seed 003, eq. 9.27). ``f``: the plan's own forces
   (``force_method="plan"``, default: they balance the object's weight at the planned contacts inside the
   friction cones), or seed 000's torque QP / seed 003's LP (:class:`dexgym.grasp.ForceOptimizer`) at the
   contacts the pads feel. In torque mode the same torques are applied with a PD on the planned joint angles.
   A synergy hand's set-points are the planner's ``qbar + P^T sigma`` (the NLP restricted to the synergy
   subspace balances the forces through the servos' compliance). Fingers that do not hold the object are kept
   at their parked pose.

Diagnostics (``expert.diagnostics``; ``status`` and ``solve_time_s`` also in ``info`` as ``expert_<key>``):
``status`` (``planned``/``corrected``/``resolved``, ``infeasible``, ``stopped``), ``solve_time_s``,
``plan_violation``, ``plan_objective``, ``plan_progress`` (0..1),
``integral_saturated``, ``force_status``.

What it reads that a real robot would not have: with ``state`` observations the object pose (a vision
system's job); otherwise nothing beyond its kinematics, joint angles, pads, and the object's nominal
shape, mass and friction coefficient.

Module map: the planner's set-up, perception of the pose, planning and the step here; the held contacts
located by touch in :mod:`dexgym.experts.in_hand_touch`; the execution (step 4) in
:mod:`dexgym.experts.in_hand_commands`.
"""

from __future__ import annotations

import math
import time
from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.experts.base import ExpertBase, register_expert
from dexgym.experts.in_hand_commands import PlanExecutionMixin
from dexgym.experts.in_hand_touch import HeldContactsMixin
from dexgym.grasp import ForceOptimizer
from dexgym.hands.dynamics import HandDynamics
from dexgym.kinematics import HandKinematics
from dexgym.transforms import quat_to_mat

IN_HAND_IDS = ("dexgym/Translate-v0", "dexgym/Rotate-v0", "dexgym/TranslateRotate-v0")
DEG = np.pi / 180.0
#: a planned grasp counts as feasible below this constraint violation (constraint units: m, N, N^2)
FEASIBLE_VIOLATION = 1e-4


@register_expert(
    "sensitivity_planner",
    IN_HAND_IDS,
    "seed-002 grasp NLP, rolling contacts, KKT-sensitivity predictor-corrector along the command; servo set-points",
)
class SensitivityPlannerExpert(HeldContactsMixin, PlanExecutionMixin, ExpertBase):
    """The seed-002 sensitivity planner as an expert (see the module docstring).

    Args:
        env: an in-hand environment.
        method: ``sensitivity`` or ``resolve`` (warm ipopt every step).
        corrector_iterations: corrector iterations per sensitivity step.
        hessian_refresh: the KKT matrix and its parameter derivatives re-evaluated every this many steps (1, the
            default: every step, the exact sensitivity; 5: the simplified-Newton predictor that
            ``benchmarks/manipulation_table.py`` times at 5.7-6.7x a warm ipopt re-solve, the exact step at ~3x).
        speed_m_s / speed_rad_s: speed of the reference pose.
        integral_gain: per-step gain of the pose-error integral (0 disables the feedback).
        integral_limit_m / integral_limit_rad: bounds of the integral's correction.
        leash_m / leash_rad: the reference waits while the object lags it by more than this (per axis).
        retries: halvings of an infeasible step before the reference waits.
        max_rejections: consecutive steps without a feasible grasp after which the expert stops planning.
        release: let a finger go when it runs out of room (:class:`dexgym.planner.holding.HoldingPlanner`; down to
            the thumb and two fingers).
        force_method: ``plan`` (the NLP's forces), ``qp`` (seed 000) or ``lp`` (seed 003) at the felt contacts.
        mu_safety / load_safety / torque_margin: the force optimiser's friction factor, weight factor and torque
            reserve (``qp`` / ``lp`` only).
        synergy_planning: for a synergy hand, ``subspace`` plans with the NLP restricted to the synergy subspace;
            ``project`` plans for the fully actuated hand and commands the nearest realisable references.
        nlp_options: overrides of the planner's :class:`dexgym.planner.NLPOptions`
            (default :func:`dexgym.planner.in_hand.in_hand_nlp_options`).
    """

    def __init__(
        self,
        env: gym.Env,
        method: str = "sensitivity",
        corrector_iterations: int = 1,
        hessian_refresh: int = 1,
        speed_m_s: float = 0.004,
        speed_rad_s: float = 8.0 * DEG,
        integral_gain: float = 0.15,
        integral_limit_m: float = 0.003,
        integral_limit_rad: float = 4.0 * DEG,
        leash_m: float = 0.0015,
        leash_rad: float = 1.5 * DEG,
        retries: int = 2,
        max_rejections: int = 4,
        release: bool = True,
        force_method: str = "plan",
        mu_safety: float = 0.7,
        load_safety: float = 1.2,
        torque_margin: float = 0.1,
        synergy_planning: str = "subspace",
        nlp_options: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(env)
        from dexgym.planner.holding import HoldingPlanner
        from dexgym.planner.in_hand import (
            SYNERGY_POSE_WEIGHT,
            holding_fingers,
            holding_synergy,
            in_hand_nlp_options,
            parked_actuated_angles,
        )

        u = self.unwrapped
        for name, value in (("speed_m_s", speed_m_s), ("speed_rad_s", speed_rad_s)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r} must be a positive speed")
        if not (np.isfinite(integral_gain) and integral_gain >= 0):
            raise ValueError(f"integral_gain={integral_gain!r} must be non-negative")
        if synergy_planning not in ("subspace", "project"):
            raise ValueError(
                f"synergy_planning={synergy_planning!r} is not valid; expected one of ['project', 'subspace']"
            )
        if force_method not in ("qp", "lp", "plan"):
            raise ValueError(f"force_method={force_method!r} is not valid; expected one of ['lp', 'plan', 'qp']")
        for name, value in (("retries", retries), ("max_rejections", max_rejections)):
            if not (isinstance(value, int | np.integer) and value >= 0):
                raise ValueError(f"{name}={value!r} must be a non-negative integer")
        self.hand, self.obj = u.hand, u.obj
        self.synergy_planning = synergy_planning
        self.force_method = force_method
        self.retries, self.max_rejections = int(retries), int(max_rejections)
        self.placement_fingers = holding_fingers(self.hand, self.obj)
        synergy = holding_synergy(self.hand, self.obj) if synergy_planning == "subspace" else None
        self.parked_theta = parked_actuated_angles(self.hand, self.obj)
        self.holding = HoldingPlanner(
            self.hand,
            self.obj,
            self.placement_fingers,
            in_hand_nlp_options(**(nlp_options or {})),
            self.parked_theta,
            release=release,
            retries=self.retries,
            synergy=synergy,
            pose_weight=SYNERGY_POSE_WEIGHT if synergy is not None else None,
            method=method,
            corrector_iterations=corrector_iterations,
            hessian_refresh=hessian_refresh,
        )
        self.synergy = synergy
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
        self.holding.reset()
        self.k = 0
        self.n_move = 1
        self.a0 = np.zeros(6)
        self.a_target = np.zeros(6)
        self.rot0 = np.eye(3)
        self.integral = np.zeros(6)
        self.rejections = 0
        self.infeasible_steps = 0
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

    @property
    def sol(self):
        """The current planned grasp (of the holding fingers' NLP), or None before the first step."""
        return self.holding.sol

    @property
    def nlp(self):
        """The holding fingers' rolling grasp NLP."""
        return self.holding.nlp

    # ------------------------------------------------------------------ planning
    def _start(self, obs: dict[str, np.ndarray]) -> None:
        from dexgym.planner.pose import rotation

        q = np.asarray(obs["joint_pos"], dtype=float)
        goal = np.asarray(obs["goal"], dtype=float)
        measured = self.measured_pose(obs)
        if measured is not None:
            pos, rot = measured
        else:  # tactile only: the start pose follows from the command and the target
            rot = rotation(goal[3:6]).T @ quat_to_mat(goal[9:13])
            pos = goal[6:9] - goal[0:3]
        self.rot0 = rot
        self.a0 = np.concatenate([pos, np.zeros(3)])
        theta = self._c_pinv @ q
        t0 = time.perf_counter()
        # the fingers that touch hold the object; the placement's others stay where they are
        touching = self.touching_fingers(obs, q, pos, rot)
        acts = self.hand.actuator_fingers
        lifted = {int(f): theta[acts == f] for f in map(self.hand.finger_names.index, self.placement_fingers)}
        lifted = {f: v for f, v in lifted.items() if f not in touching}
        self.holding.start_from(None, tuple(int(f) for f in touching), lifted)
        held = self.held_contacts(obs, q, pos, rot, self.holding.current.fingers)
        self.holding.first_grasp(self.a0, rot, theta, held=held, mass_kg=self.obj.total_mass_kg)
        self.first_grasp_time_s = time.perf_counter() - t0
        self.a_target = self.pose_parameter(goal[6:9], quat_to_mat(goal[9:13]))
        delta = self.a_target - self.a0
        duration = max(np.linalg.norm(delta[:3]) / self.speed_m_s, np.linalg.norm(delta[3:]) / self.speed_rad_s)
        self.n_move = max(1, int(math.ceil(duration / self.dt)))

    def plan(self, obs: dict[str, np.ndarray], n_steps: int = 30) -> tuple[bool, int]:
        """The kinematic plan alone (nothing is acted): from the grasp the hand holds in ``obs`` (an episode's first
        observation), roll the object to the commanded target through ``n_steps`` poses, each step shortened and
        fingers released as :meth:`act` does. ``(reached, poses reached)``; the expert is left reset."""
        self.reset()
        self._start(obs)
        reached = self.holding.feasible(self.sol)
        k, calls = 0, 0
        while reached and k < n_steps and calls < 4 * n_steps:
            calls += 1
            pose = self.a0 + (self.a_target - self.a0) * (k + 1) / n_steps
            reached = self.holding.step(pose) != "infeasible"
            k += bool(reached and np.allclose(self.nlp.pose_of(self.sol.p), pose, atol=1e-9))
        self.reset()
        return reached and k == n_steps, k

    def reference(self) -> np.ndarray:
        s = min(1.0, self.k / self.n_move)
        return self.a0 + s * (self.a_target - self.a0)

    def tracked_pose(self) -> np.ndarray:
        """The pose the object is to follow (the planner's pose parameter): the reference, or -- for a hand that
        cannot put the object anywhere (a synergy hand, whose NLP plans the grasp nearest the reference: its
        ``pose_weight``) -- the pose its current plan reaches. The synergy hand's 4 set-point coordinates admit
        at most 4 object motions under rolling contacts (:mod:`dexgym.planner.mobility`); measured against the
        reference, the object lags in the other two for good and the reference would wait for ever."""
        if self.nlp.pose_weight is None:
            return self.reference()
        return self.nlp.planned_pose(self.sol.x, self.sol.p)

    # ------------------------------------------------------------------ acting
    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        if not isinstance(obs, dict):
            raise ValueError("sensitivity_planner needs dict observations (flat_obs=False)")
        t0 = time.perf_counter()
        if self.sol is None:
            self._start(obs)
        measured = self.measured_pose(obs)
        if measured is not None:
            lag = float(np.max(np.abs(self.tracked_pose() - self.pose_parameter(*measured)) / self.leash))
        else:
            lag = 0.0
        if lag < 1.0 and self.rejections == 0:  # the reference advances while the object keeps up with it
            self.k += 1
        a_ref = self.reference()
        saturated = False
        if measured is not None and self.integral_gain > 0:
            raw = self.integral + self.integral_gain * (self.tracked_pose() - self.pose_parameter(*measured))
            self.integral = np.clip(raw, -self.integral_limit, self.integral_limit)
            saturated = bool(np.any(np.abs(raw) > self.integral_limit))
        if self.rejections >= self.max_rejections:
            status = "stopped"  # the target lies outside what the hand reaches by rolling: hold the last grasp
        else:
            # a finger may let go on the first infeasible step (not again while the reference waits at the same pose)
            status = self.holding.step(a_ref + self.integral, release=self.rejections == 0)
            if status == "infeasible":
                self.rejections += 1
                self.infeasible_steps += 1
            else:
                self.rejections = 0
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
            "integral_saturated": saturated,
            "holding_fingers": len(self.holding.current.fingers),
        }
        self.unwrapped.set_policy_diagnostics(self.diagnostics)
        return action
