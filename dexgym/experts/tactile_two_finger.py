"""Seed 004's reactive tactile manipulation (Algorithm 1) as an expert for the two-finger tasks.

The expert is the paper's robot: it reads the joint angles and the tactile pads of the observation
(plus the task's command in ``obs["goal"]``) and knows only its own hand (the DH rows, the pad geometry
and stiffness). To measure the friction instead of assuming it, it also reads what a 3-axis skin would
give -- each pad's tangential force and slip speed, from ``info`` -- see :class:`TactileTwoFingerExpert`.
It never reads the object model or the simulator state.

This module holds the expert (its options, episode state and the step that sequences Algorithm 1's phases);
its parts are modules of their own: what it reads of the observation and the pads
(:mod:`dexgym.experts.two_finger_pads`), the blind grasp, friction probe and regrip
(:mod:`dexgym.experts.two_finger_grasp`), one manipulation run -- its iterations, stop conditions, moves and the
walk back to its best (:mod:`dexgym.experts.two_finger_run`), the strategies' joint steps on the hand's model
(:mod:`dexgym.experts.two_finger_steps`), the friction probe and the friction stop (:mod:`dexgym.sdh2.friction`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.experts.base import ExpertBase, register_expert
from dexgym.experts.two_finger_grasp import PAPER_MU, GraspPhases
from dexgym.experts.two_finger_pads import TwoFingerPadReader
from dexgym.experts.two_finger_rolling import RollingContacts
from dexgym.experts.two_finger_run import RECOVERY_GQ_WEIGHT, STOP_REASONS, ManipulationRun
from dexgym.experts.two_finger_steps import COMBINATIONS, STRATEGIES
from dexgym.sdh2.friction import FrictionStop, GripReleaseProbe
from dexgym.sdh2.hand import DEG
from dexgym.sdh2.pad import ROW_PITCH_M
from dexgym.sdh2.planar import PlanarHand
from dexgym.sdh2.scene import PAD_STIFFNESS_N_PER_M

__all__ = ["PAPER_MU", "RECOVERY_GQ_WEIGHT", "STOP_REASONS", "TactileTwoFingerExpert", "parse_strategy"]


def parse_strategy(strategy: str | Mapping[str, float]) -> dict[str, float]:
    """A strategy name or a dict of weights as eq. 25's weights (normalised to sum 1; zero weights dropped)."""
    if isinstance(strategy, str):
        if strategy not in STRATEGIES:
            raise ValueError(f"strategy={strategy!r} is not a strategy; expected one of {list(STRATEGIES)} or a dict")
        return {strategy: 1.0}
    weights = {k: float(v) for k, v in dict(strategy).items()}
    unknown = set(weights) - set(STRATEGIES)
    if unknown or not weights or any(v < 0 for v in weights.values()) or sum(weights.values()) <= 0:
        raise ValueError(
            f"strategy={strategy!r} must map some of {list(STRATEGIES)} to non-negative weights with a positive sum"
        )
    total = sum(weights.values())
    return {k: v / total for k, v in weights.items() if v > 0}  # eq. 25: the weights sum to 1


def _rolling_contacts(option: bool | RollingContacts | Mapping[str, float]) -> RollingContacts | None:
    """The expert's ``rolling_contacts`` option as the estimator it uses (None: seed 004's virtual links)."""
    if option is False:
        return None
    if isinstance(option, RollingContacts):
        return option
    if option is True or isinstance(option, Mapping):
        return RollingContacts(**({} if option is True else dict(option)))
    raise ValueError(f"rolling_contacts={option!r} must be True, False, a RollingContacts or a dict of its options")


def _check_options(
    u: Any,
    grip_force_n: float,
    lam_m_per_n: float,
    mu_assumed: float | None,
    safety_factor: float,
    combination: str,
    patience: int,
) -> None:
    """Raise ValueError for an environment the expert cannot drive or an option out of its range."""
    if getattr(u, "control", None) != "position":
        raise ValueError(
            f"tactile_two_finger needs control='position' (seed 004's hand is position-controlled), "
            f"got control={getattr(u, 'control', None)!r}"
        )
    if "tactile" not in getattr(u, "obs_mode", ""):
        raise ValueError(
            f"tactile_two_finger reads the tactile pads: obs_mode must include 'tactile', got {u.obs_mode!r}"
        )
    for key, value in (("grip_force_n", grip_force_n), ("lam_m_per_n", lam_m_per_n)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{key}={value!r} must be positive")
    if mu_assumed is not None and not (np.isfinite(mu_assumed) and mu_assumed > 0):
        raise ValueError(f"mu_assumed={mu_assumed!r} must be None (measure it) or a positive coefficient")
    if not (np.isfinite(safety_factor) and safety_factor >= 1.0):
        raise ValueError(f"safety_factor={safety_factor!r} must be a number >= 1")
    if combination not in COMBINATIONS:
        raise ValueError(f"combination={combination!r} is not valid; expected one of {list(COMBINATIONS)}")
    if not (isinstance(patience, int) and patience >= 1):
        raise ValueError(f"patience={patience!r} must be a positive integer")


@register_expert(
    "tactile_two_finger",
    ("dexgym/TactileRotate-v0", "dexgym/TactileRegrasp-v0"),
    "seed 004 Algorithm 1: tactile + kinematic manipulation of unknown objects (I_hc, I_gq, I_oe and combinations)",
)
class TactileTwoFingerExpert(GraspPhases, ManipulationRun, ExpertBase):
    """Reactive tactile manipulation of an unknown object with two fingers (seed 004, Algorithm 1).

    Reads: ``obs["joint_pos"]`` (measured joint angles), ``obs["tactile"]`` (texel forces) and
    ``obs["goal"]`` (gamma_d for Rotate, the index weights for Regrasp); what it knows is the hand's own
    kinematics, pad geometry and pad stiffness. It does **not** read the object (shape, pose, mass,
    friction) or the simulator state. Position control only.

    **What it reads that a real SDH2 pad would not give** (only to measure the friction, step 1b; with
    ``mu_assumed`` set, none of it): from ``info``, each pad's normal force and signed in-plane tangential
    force (``contact_normal_force``, ``contact_shear_force``: a 3-axis skin such as seed 004's reference
    [45] reads both; the SDH2's texels read pressure only) and its slip speed (``slip_speed``: a real pad
    senses the onset of slip from the vibration of its signal). Without them (``predict`` with no
    ``info``) it falls back to the paper's assumed mu = 0.4 and says so in ``diagnostics["friction_source"]``.

    Per step (one step = one iteration k of Algorithm 1):

    1. *Blind grasp* (lines 2-4), while the mean pad force F_k is below F_d or a pad does not touch:
       close both fingers along the predefined path (1 deg/step until a pad touches, then 0.05 deg/step,
       about 0.1 N/step). From an environment's own blind grasp this takes at most a step or two.

       1b. *Friction probe* (not in the paper, which assumes mu; skipped with ``mu_assumed``): the
       fingers hold their pose and open the grip, paced by the measured tangential/normal ratio, until a
       pad starts to slip or the ratio reaches ``probe.ratio_cap`` (0.75) without slip
       (:class:`dexgym.sdh2.friction.GripReleaseProbe`); the largest ratio is the estimate of mu (a lower
       bound at the cap). Then the probe's starting command is restored (after a slip, closed by a
       further ``max_dd_m``: an object sliding where the pads diverge loses grip as it slides) and eq. 4
       brings F_k within 10 % of F_d before the manipulation starts. About 10-45 steps. Below the cap
       the onset slip is real, a few to ~30 mm/s, and can turn the object by up to ~2 deg where a corner
       touches; at the default mu = 0.8 the probe stops at the cap without slip.
    2. *State* (lines 6-7): per pad the force-weighted barycentre of the active texels (the contact
       point, mapped onto the pad surface), the pad total F_i, ``F_k = (F_1 + F_2)/2`` (eq. 2); the
       contact points C_i and inward normals by forward kinematics with the contact fixed on the pad
       (the virtual link of fig. 1); ``d_k = |C_1 C_2|`` (eq. 1); the contact angles beta_i (eqs. 12-13).
    3. *Orientation estimate* (section 3.3.2): the object turns with the finger material points at the
       contacts. If they do not slip, ``omega (C_2 - C_1)^perp = u_2 - u_1`` for any object shape,
       so each iteration adds ``dgamma = (C_2 - C_1) x (du_2 - du_1) / d^2`` with ``du_i`` the
       displacement of the pad point at the contact between the last two measured configurations
       (midpoint rule). This is the exact no-slip form of eqs. 17-18, which approximate it for circular
       fingertips; it uses only joint angles and tactile contact points.
    4. *Strategy* (line 8, section 3): the virtual configuration ``Q* = Q_k + sum_j w_j dQ_j`` (eq. 25)
       with, in degrees as the paper (steps of at most 1 deg),

       * ``hc``: ``dQ = tanh(|Q0 - Q|) / |Q0 - Q| (Q0 - Q)`` (eq. 10);
       * ``gq``: ``dQ = -1/2 sum_i tanh(beta_i) grad beta_i / |grad beta_i|`` (eq. 15; the minus makes it a
         descent of |beta_i|, which the printed equation leaves to the sign convention; the gradient is
         by central differences with the contacts fixed on the pads: eq. 15 takes only its direction);
       * ``oe``: the contacts moved on the circle of diameter d_k about their midpoint R_k (eqs. 19-22)
         by ``tanh(gamma_d - gamma_k) dgamma`` (eq. 23, read with the set-point error: as printed,
         ``tanh(gamma_k)``, it would never start from gamma = 0), turned into ``dQ`` by inverse kinematics.

       The weights of a combination (section 3.4): ``combination="paper"`` uses eq. 25's w_j as given.
       Each dQ_j is normalised to about 1 deg, so eq. 25 adds *directions*; on this hand a degree of
       ``hc`` changes the contact angles about ten times as much (in I_gq's radians) as it lowers I_hc, and
       the plain sum raises I_cq = sum_j w_j I_j (eq. 24) from most blind grasps -- the combined runs then
       stop after ``patience`` iterations worse than they began. ``"descent"`` (default) takes, for an
       ``hc`` + ``gq`` combination, one majorise-minimise step of I_cq = sum_j w_j I_j (eq. 24) itself on
       the hand's model: I_hc is quadratic in Q, each |beta_i| is majorised at the current angle by
       ``(beta_i + J_i dQ)^2 / (2 b_i) + b_i / 2`` (b_i = max(|beta_i|, the ``gq`` tolerance), J_i =
       d beta_i / dQ with the contacts rolling along the pads by radii measured during the run,
       ``rolling_contacts``: the descent weighs what a degree of ``hc`` costs in beta, and seed 004's
       contacts fixed on the pads make that 3-30 times too much on these objects,
       :mod:`dexgym.experts.two_finger_rolling`); the quadratic is minimised with d_k kept to
       first order and the step bounded to 1 deg: a descent of I_cq wherever the grasp is not
       stationary, which moves towards Q0 along the grasps as good as the current one once the contact
       angles are small (`benchmarks/tactile_two_finger.py` compares it with ``"sensitivity"`` on the same
       objects). ``"sensitivity"`` scales each w_j by the rate ``-grad I_j . dQ_j / |dQ_j|`` at which its
       own step lowers its index, renormalised to sum 1 (eq. 25's condition): still a sum of directions,
       blind to what each step does to the other index. With one strategy all three are the paper's.
       With ``tangent_steps`` the ``hc`` step loses its component that changes d_k (with the contacts
       fixed on the pads) and keeps its length: eq. 5 would cancel that component (the object's width
       forbids Q0's open fingers), leaving a fraction of a degree per iteration. Then ``C*_i = FK(Q*)``.
    5. *Force regulation* (lines 10-12): ``d_{k+1} = d_k + dd`` (eq. 3) with ``e = F_k - F_d`` and
       ``dd = 2 lambda (e - e^2)`` for ``e <= 0``, ``lambda e`` for ``e > 0`` (eq. 4: the printed
       ``e + e^2`` would change sign at e = -1 and open the grasp when it is weakest, against the stated
       intent -- a larger gain the larger the force deficit; ``e - e^2`` keeps that intent). When a pad
       saturates (some texel at full scale, the reading under-estimates the force) a deficit is not
       chased (``dd = 0``), as section 4.1 advises. ``|dd|`` is bounded by ``max_dd_m`` (3 mm), a
       safety bound the paper does not state. Targets ``C_i = R + (d_{k+1}/2) delta_i`` (eq. 5) with R
       and delta_i from C*; joints by inverse kinematics (branch nearest Q*).
    6. *Stop* (line 13): ``optimal`` -- the index reaches its optimum (within ``tolerances``);
       ``no_improvement`` -- no new best for ``patience`` iterations; ``friction`` -- the grasp expected
       at the targets leaves the friction cones: with ``mu_assumed`` (the paper) a predicted |beta_i|
       reaches ``atan(mu_assumed)``; with the estimate, a predicted force angle ``|psi_i|`` (plus the last
       iteration's own change where the model moved it less: rolling contacts) reaches
       ``atan(mu_est / safety_factor)``, where ``psi_i`` keeps the measured tilt of the contact force off
       the line C_1 C_2 that the weight adds (:func:`dexgym.sdh2.friction.predicted_force_angles`); a
       contact already past that limit stops every move but a ``gq`` one that lowers |beta_i|
       (``allow_recovery``, on with the estimate). Before stopping on friction an ``oe`` or ``hc`` run
       tries its step blended with the ``gq`` step (``friction_blends``, eq. 25 again: turning the object
       while lowering |beta_i|), taking the first blend that stays inside and still advances its own
       index (a pure ``gq`` step, the paper's examples 1-4 order, need only stay inside; from a start past
       the limit -- before any other move of the run -- it may begin outside if it lowers |beta_i| (in an
       ``oe`` run only with ``rotation_recovery``), later a
       contact past the limit stops the run, since the estimate is a lower bound; a pure ``gq`` step
       restarts the no-improvement clock and the run's best from the recovered grasp: a detour, not a
       failure to improve).
       ``workspace`` -- the targets are unreachable or outside the joint limits (a target beyond a stretched
       finger's reach first carries the grasp towards that finger, by at most ``reach_shift_m`` an iteration:
       a disc rolled along a pad turns by the fingers' reach, not its friction), a contact centroid is
       within ``edge_margin_m`` of a pad end (off the pad the contact is not where the virtual link puts
       it), or the contacts' midpoint has travelled ``max_travel_m`` from the blind grasp (the
       environments count an object 3 cm from its grasp position as dropped). ``lost_contact`` -- a pad
       has not touched the object for ``LOST_CONTACT_PATIENCE`` (20) iterations while the expert held.
       After a ``friction`` or ``workspace`` stop, or a ``no_improvement`` stop more than 5 % above the
       run's best index, the hand steps back to the configuration where the index was best
       (``return_to_best``: the path there was just travelled inside the cones; seed 004 stops where it
       is, so its runs can end worse than they began), then holds; ``diagnostics["run_over"]`` says when.

    A change of ``obs["goal"]`` (a new set-point or new weights) starts a new run from the current
    grasp, with gamma_i = the current estimate (eq. 16); :meth:`begin` does it programmatically.

    Args:
        env: a ``TactileRotate-v0`` or ``TactileRegrasp-v0`` environment (position control, tactile obs).
        strategy: ``None`` (from the task: ``oe`` for Rotate; the goal's weights of ``hc``/``gq`` for
            Regrasp), one of ``hc``, ``gq``, ``oe``, or a dict of weights, e.g. ``{"hc": .5, "gq": .5}``.
        grip_force_n: F_d (N).
        mu_assumed: ``None`` (default): measure the friction (step 1b); a number: the paper's behaviour,
            an assumed coefficient in the two-force friction stop and no probe (seed 004 used 0.4).
        safety_factor: the estimate is divided by this in the friction stop (> 1).
        probe: options of the friction probe (a :class:`GripReleaseProbe` or a dict of its fields).
        combination: ``descent``, ``sensitivity`` or ``paper`` (step 4).
        lam_m_per_n: lambda of eq. 4 (m/N; 0.25 mm). dgamma_rad: the orientation step (0.25 deg).
        q0_rad: the desired configuration Q0 (rad). patience: N of the no-improvement stop (10).
        tolerances: index values counted optimal, per strategy (``hc`` 1e-4, ``gq`` 0.2 deg, ``oe`` 0.01).
        max_dd_m: bound on |dd| per iteration (m).
        pad_stiffness_n_per_m: the stiffness of the hand's pad rubber; a pad reading F_i is taken to
            press it in by ``F_i / stiffness`` (contact points lie on the compressed surface).
        substeps: integration steps of the orientation estimate between two measurements.
        grasp_fraction: the blind grasp ends at ``F_k >= grasp_fraction * F_d``.
        allow_recovery: let a ``gq`` move start beyond the friction limit if it lowers |beta| (step 6);
            ``None``: on with the estimate, off with ``mu_assumed`` (as the paper).
        rotation_recovery: let an ``oe`` run's pure ``gq`` blend start beyond the friction limit too (with
            ``allow_recovery``). Off by default: on 600 Rotate runs (env seeds 0-299) it gained 5 set-points and
            cost 4 slips, recoveries that opened the grip (``benchmarks/README.md``, seed 004).
        return_to_best: after a stop on a motion constraint (or a no-improvement stop that drifted off
            the best), step back to where the run's index was best (step 6); off: the paper's behaviour.
        friction_blends: the ``gq`` weights tried, in order, when a move of an ``oe`` or ``hc`` run would
            leave the friction cones (step 6); ``()``: stop there, as the paper.
        edge_margin_m: a contact centroid this close to either end of the pad stops the run (step 6).
        tangent_steps: keep the ``hc`` step's length along the grasp (step 4).
        max_travel_m: how far the contacts' midpoint may travel from the blind grasp (step 6, m).
        reach_shift_m: the most a move's targets are carried into a stretched finger's reach (step 6, m an
            iteration; 0: seed 004's workspace stop there).
        rolling_contacts: how the descent of I_cq predicts a move's change of the contact angles (step 4):
            ``True`` -- the contacts roll along the pads by radii estimated online (a
            :class:`~dexgym.experts.two_finger_rolling.RollingContacts` or a dict of its options sets them);
            ``False`` -- seed 004's virtual links, fixed on the pads.
    """

    def __init__(
        self,
        env: gym.Env,
        strategy: str | Mapping[str, float] | None = None,
        grip_force_n: float = 5.0,
        mu_assumed: float | None = None,
        safety_factor: float = 1.15,
        probe: GripReleaseProbe | Mapping[str, Any] | None = None,
        combination: str = "descent",
        lam_m_per_n: float = 0.25e-3,
        dgamma_rad: float = 0.25 * DEG,
        q0_rad: tuple[float, ...] = (-45 * DEG, 45 * DEG, -45 * DEG, 45 * DEG),
        patience: int = 10,
        tolerances: Mapping[str, float] | None = None,
        max_dd_m: float = 3e-3,
        pad_stiffness_n_per_m: float = PAD_STIFFNESS_N_PER_M,
        substeps: int = 4,
        grasp_fraction: float = 1.0,
        allow_recovery: bool | None = None,
        rotation_recovery: bool = False,
        return_to_best: bool = True,
        friction_blends: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0),
        edge_margin_m: float = 0.6 * ROW_PITCH_M,
        tangent_steps: bool = True,
        max_travel_m: float = 0.025,
        reach_shift_m: float = 1e-3,
        rolling_contacts: bool | RollingContacts | Mapping[str, float] = True,
    ) -> None:
        super().__init__(env)
        u = self.unwrapped
        _check_options(u, grip_force_n, lam_m_per_n, mu_assumed, safety_factor, combination, patience)
        self.task = "rotate" if hasattr(u, "set_gamma_d") else "regrasp"
        self.fixed_strategy = None if strategy is None else self._parse_strategy(strategy)
        self.grip_force_n = float(grip_force_n)
        self.mu_assumed = None if mu_assumed is None else float(mu_assumed)
        self.safety_factor = float(safety_factor)
        if isinstance(probe, GripReleaseProbe):
            self.probe = probe
        else:
            if probe is not None and not isinstance(probe, Mapping):
                raise ValueError(f"probe={probe!r} must be a GripReleaseProbe or a dict of its options")
            self.probe = GripReleaseProbe(**dict(probe or {}))
        self.combination = combination
        self.lam, self.dgamma = float(lam_m_per_n), float(dgamma_rad)
        self.q0 = np.asarray(q0_rad, dtype=float)
        self.patience = patience
        self.tolerances = {"hc": 1e-4, "gq": 0.2 * DEG, "oe": 0.01} | dict(tolerances or {})
        self.max_dd = float(max_dd_m)
        self.pad_stiffness = float(pad_stiffness_n_per_m)
        self.substeps = int(substeps)
        self.grasp_fraction = float(grasp_fraction)
        self.allow_recovery = (self.mu_assumed is None) if allow_recovery is None else bool(allow_recovery)
        self.rotation_recovery = bool(rotation_recovery)
        self.return_to_best = bool(return_to_best)
        self.edge_margin_m = float(edge_margin_m)
        self.tangent_steps = bool(tangent_steps)
        self.max_travel_m = float(max_travel_m)
        if not (np.isfinite(reach_shift_m) and reach_shift_m >= 0):
            raise ValueError(f"reach_shift_m={reach_shift_m!r} must be a distance >= 0 (m)")
        self.reach_shift_m = float(reach_shift_m)
        self.rolling = _rolling_contacts(rolling_contacts)
        self.friction_blends = tuple(float(w) for w in friction_blends)
        if any(not (0.0 < w <= 1.0) for w in self.friction_blends):
            raise ValueError(f"friction_blends={friction_blends!r} must be weights in (0, 1]")
        self.planar = PlanarHand(u.hand)
        self.q_min, self.q_max = self.planar.q_min, self.planar.q_max
        path = u.hand.close_pose - u.hand.open_pose
        self.closing = path / np.linalg.norm(path)
        self.pads = TwoFingerPadReader(u)
        self.reset()

    # ------------------------------------------------------------------ configuration
    _parse_strategy = staticmethod(parse_strategy)

    def _strategy_from_goal(self, goal: np.ndarray) -> dict[str, float]:
        if self.fixed_strategy is not None:
            return self.fixed_strategy
        if self.task == "rotate":
            return {"oe": 1.0}
        return self._parse_strategy({"hc": float(goal[0]), "gq": float(goal[1])})

    # ------------------------------------------------------------------ episode state
    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.phase = "blind_grasp"
        self.k = 0
        self.gamma = 0.0
        self._goal: np.ndarray | None = None
        self._prev: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._q_cmd: np.ndarray | None = None
        self.probe.reset()
        if self.rolling is not None:
            self.rolling.reset()
        self.friction = FrictionStop(self.mu_assumed, self.safety_factor, self.allow_recovery, PAPER_MU)
        self.friction_source = "assumed" if self.mu_assumed is not None else "not measured yet"
        self._regrip_steps = 0
        self._q_pre_probe = np.zeros(4)
        self._mid0: np.ndarray | None = None
        self._begin_run(None, np.zeros(1))

    @property
    def friction_limit(self) -> float:
        """The coefficient the friction stop uses: ``mu_assumed``, or the estimate / ``safety_factor``."""
        return self.friction.limit

    @property
    def mu_estimate(self) -> float | None:
        """The friction coefficient the probe measured (None before it ends, or with ``mu_assumed``)."""
        return self.friction.mu_estimate

    def begin(self, strategy: str | Mapping[str, float] | None = None, gamma_d: float | None = None) -> None:
        """Start a new manipulation run from the current grasp (as a change of set-point does)."""
        if strategy is not None:
            self.fixed_strategy = self._parse_strategy(strategy)
        goal = self._goal if self._goal is not None else np.zeros(1)
        if gamma_d is not None:
            goal = np.array([gamma_d])
        self._begin_run(self.fixed_strategy, goal)

    # ------------------------------------------------------------------ perception
    def contacts_from_tactile(self, tactile: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per pad: total force F_i (N), barycentre s_i of the active texels (m), in contact, saturated."""
        return self.pads.contacts_from_tactile(tactile)

    # ------------------------------------------------------------------ the algorithm
    def act(self, obs: Any, info: dict[str, Any] | None = None) -> np.ndarray:
        t0 = time.perf_counter()
        q, tactile, goal = self.pads.parse_obs(obs)
        forces, s, touching, saturated = self.contacts_from_tactile(tactile)
        f_k = float(forces.mean())  # eq. 2
        reading = self.pads.shear_reading(info if info else self._last_info)
        if self._q_cmd is None:
            self._q_cmd = q.copy()
        if self._goal is None or not np.array_equal(goal, self._goal):
            self._goal = goal.copy()
            self._begin_run(self._strategy_from_goal(goal), goal)  # a new command: a new run (gamma_i = gamma)
        diag: dict[str, Any] = {"F_k": f_k, "touching": touching.copy()}
        comp = forces / self.pad_stiffness  # the rubber layer's compression (m): the hand's own pads
        if self.phase == "blind_grasp":
            self._blind_grasp_step(f_k, touching, reading, goal)
        if self.phase in ("probe", "regrip", "manipulate") and touching.all():
            self._track(q, s, comp)
        if self.phase == "probe":
            self._probe_step(q, s, comp, forces, touching, reading, goal, diag)
        if self.phase == "regrip":
            self._regrip_step(q, s, comp, forces, f_k, touching, saturated, goal)
        if self.phase == "manipulate":
            self._iterate(q, s, comp, forces, saturated, touching, reading, diag)
        self.k += 1
        diag.update(
            {
                "iteration": self.run_k,
                "phase": self.phase,
                "strategy": dict(self.strategy),
                "weights": dict(self.weights),
                "stop_reason": self.stop_reason,
                "returning": self._returning,
                "run_over": self.stop_reason is not None and not self._returning,
                "gamma_est": self.gamma,
                "gamma_d": self.gamma_d,
                "mu_estimate": self.mu_estimate,
                "mu_limit": self.friction_limit,
                "friction_source": self.friction_source,
                "probe_steps": self.probe.steps,
                "rolling_radius_m": None if self.rolling is None else self.rolling.radius_m.copy(),
                "solve_time_s": time.perf_counter() - t0,
                "status": "ok" if self.stop_reason is None else "none",
            }
        )
        self.diagnostics = diag
        self.unwrapped.set_policy_diagnostics(diag)  # info["expert_solve_time_s"], info["expert_status"]
        return self.unwrapped.joint_targets_to_action(self._q_cmd)
