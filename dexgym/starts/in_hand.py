"""The in-hand tasks' start grasp: the hand's most dexterous grasp of the object, rolled back along the command.

1. **Reference grasp.** At the hand's in-hand placement (:class:`dexgym.hands.InHandStart`: measured by
   ``benchmarks/in_hand_workspace.py`` as the object pose whose grasp keeps the smallest joint margin largest) the
   grasp is the seed-002 NLP's optimum (eqs. 4.8-4.14) with every kinematic inequality a margin inside its bound
   (:data:`REFERENCE_MARGINS`; every joint at least 5 deg inside its limits, :data:`REFERENCE_MARGIN_FRACTION`)
   and the joint-range index (eq. 4.7) weighted up (:data:`REFERENCE_WEIGHTS`). The episode's pose noise moves
   the object from there by rolling (the nominal grasp's margins absorb it).
2. **Start grasp.** The commanded motion is fitted around it: from the reference grasp the object is rolled
   (contacts rolling without slipping, :mod:`dexgym.planner.contacts`) forwards along the command and backwards
   against it, each as far as the grasps stay feasible (joint limits, cones, torques...). When the two reaches
   together cover the command, the episode starts on the backward path at the point that leaves equal slack at
   both ends (half the command back when both reaches are unlimited); rolling forwards by the command from there
   passes through the reference grasp and ends inside the forward reach. Rolling contacts are reversible (the same
   path backwards retraces the same grasps), so the forward plan exists whenever both rolls did. A command the two
   reaches do not cover is ``out_of_reach``: no start on that line reaches its target (it starts half the command
   back, and the episode counts as a miss). A finger that runs out of room on the way lets go
   (:class:`dexgym.planner.holding.HoldingPlanner`): the episode may start with it lifted off.

Only the fingers of the placement hold the object; the others are parked at ``InHandStart.parked_pose_rad`` (or
their open pose). The planner reasons about the holding fingers as a hand of their own
(:meth:`dexgym.hands.HandModel.sub_hand`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dexgym.hands.model import HandModel, InHandStart
from dexgym.objects import ObjectSpec
from dexgym.planner import GraspNLP, GraspSolution, PlannerWeights
from dexgym.planner.holding import HoldingPlanner
from dexgym.planner.in_hand import (
    SYNERGY_POSE_WEIGHT,
    command_delta,
    holding_synergy,
    in_hand_nlp_options,
    parked_actuated_angles,
)
from dexgym.planner.pose import angles_of, rotation
from dexgym.planner.surfaces import make_surface

DEG = np.pi / 180.0
#: kinematic margins of the reference grasp beyond the joint margin: (ordering rad, pad cone rad, gap m) --
#: the arguments of :meth:`dexgym.planner.NLPOptions.with_margins` after the joint margin
REFERENCE_MARGINS = (0.5 * DEG, 30.0 * DEG, 0.003)
#: ... and the contacts' margin from the surface's edges (:meth:`dexgym.planner.surfaces.Surface.with_margin`), m
REFERENCE_EDGE_MARGIN_M = 0.006
#: objective weights of the reference grasp: the joint-range index (eq. 4.7) weighted up
REFERENCE_WEIGHTS = PlannerWeights(joint_range=10.0)
#: the nominal reference grasp keeps at least this fraction of the placement's joint margin (5 deg of the DLR/HIT II's
#: 5.8 deg on the seed-002 cylinder)
REFERENCE_MARGIN_FRACTION = 0.86
#: least normal force of the reference (start) grasp's contacts (N)
REFERENCE_MIN_NORMAL_N = 0.5
#: rolling steps per metre / radian of the rolled-back half command (at least 4)
ROLL_STEPS_PER_M, ROLL_STEPS_PER_RAD = 3000.0, 180.0


@dataclass
class StartGrasp:
    """A start grasp of the holding fingers (:class:`InHandStarts`).

    Attributes:
        solution: the grasp of the holding set's rolling NLP (decision vector, parameters with its held contacts).
        holding: the fingers that hold the object at the start (names; the placement's, less any released on the
            way back).
        theta: (n_a,) actuated joint angles of the whole hand (released fingers lifted, parked ones parked), rad.
        theta_cmd: (n_a,) servo set-points that exert the planned forces (seed 003, eq. 9.27), rad.
        tau: (n_a,) joint torques of the planned contact forces (other fingers: 0), N m.
        reference: the reference grasp the start was rolled back from.
        rolled_steps: rolling steps taken back.
        status: ``ok``; ``out_of_reach`` (the hand rolls the object less far forwards and backwards along the
            command, together, than the command asks: no start on that line reaches the target) or
            ``reference_failed``.
    """

    solution: GraspSolution
    holding: tuple[str, ...]
    theta: np.ndarray
    theta_cmd: np.ndarray
    tau: np.ndarray
    reference: GraspSolution
    rolled_steps: int
    status: str


class InHandStarts:
    """Start grasps of one hand and object for the in-hand tasks (see the module docstring).

    Args:
        hand: the whole hand.
        obj: the object.
        placement: where the hand holds it (default ``hand.in_hand_start(obj.name)``).
        release: whether the rolls may let a finger go (:class:`dexgym.planner.holding.HoldingPlanner`).
    """

    def __init__(
        self, hand: HandModel, obj: ObjectSpec, placement: InHandStart | None = None, release: bool = True
    ) -> None:
        self.hand, self.obj = hand, obj
        self.placement = placement or hand.in_hand_start(obj.name)
        names = self.placement.fingers or tuple(hand.finger_names)
        self.finger_names = tuple(n for n in hand.finger_names if n in names)
        self.fingers = np.array([hand.finger_names.index(n) for n in self.finger_names])
        self.sub_hand = hand.sub_hand(self.finger_names)
        #: actuated angles of the whole hand with the parked fingers parked (the holding ones overwritten)
        self.parked_theta = parked_actuated_angles(hand, obj)
        self.synergy = synergy = holding_synergy(hand, obj)
        margin = REFERENCE_MARGIN_FRACTION * self.placement.joint_margin_rad
        self.reference_nlp = GraspNLP(
            self.sub_hand,
            obj,
            weights=REFERENCE_WEIGHTS,
            options=in_hand_nlp_options(min_normal_n=REFERENCE_MIN_NORMAL_N).with_margins(
                max(margin, 0.5 * DEG), *REFERENCE_MARGINS
            ),
            synergy=synergy,
            surface=make_surface(obj).with_margin(REFERENCE_EDGE_MARGIN_M),
        )
        self.release = release
        self.holding = HoldingPlanner(
            hand,
            obj,
            self.finger_names,
            in_hand_nlp_options(),
            self.parked_theta,
            release=release,
            synergy=synergy,
            pose_weight=SYNERGY_POSE_WEIGHT if synergy is not None else None,
        )
        #: the rolling NLP and planner of the placement's fingers
        self.rolling_nlp = self.holding.nlp
        self.planner = self.holding.current.planner
        self._nominal: tuple | None = None

    # ------------------------------------------------------------------ poses
    def reference_pose(self, palm_rot0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The placement's object centre and orientation in the palm frame, for the nominal orientation
        ``palm_rot0`` (the object's orientation in the palm frame before the placement's rotation)."""
        pos = np.asarray(self.hand.grasp_centre_m, dtype=float) + np.asarray(self.placement.object_offset_m)
        return pos, rotation(np.asarray(self.placement.object_angles_rad)) @ np.asarray(palm_rot0, dtype=float)

    # ------------------------------------------------------------------ grasps
    def nominal_reference(self, palm_rot0: np.ndarray, mass_kg: float) -> GraspSolution:
        """The reference grasp at the nominal placement (the object's nominal orientation ``palm_rot0``), as the start
        of a rolling plan: the NLP of the placement's fingers with every kinematic margin (solved once per mass and
        orientation, from postures between the open and closed poses)."""
        key = (tuple(np.round(np.asarray(palm_rot0, dtype=float).ravel(), 12)), round(float(mass_kg), 12))
        if self._nominal is None or self._nominal[0] != key:
            nlp = self.reference_nlp
            pos, rot = self.reference_pose(palm_rot0)
            p0 = nlp.parameters(np.concatenate([pos, np.zeros(3)]), rot, mass_kg=mass_kg)
            pinv = np.linalg.pinv(nlp.C)
            t_open, t_close = pinv @ self.sub_hand.open_pose, pinv @ self.sub_hand.close_pose
            tries = [nlp.solve(p0, nlp.initial_guess(t_open + f * (t_close - t_open), p0)) for f in (0.1, 0.25, 0.4)]
            good = [s for s in tries if s.success]
            best = min(good or tries, key=lambda s: (not s.success, s.objective))
            self._nominal = (key, self.planner.anchored(best, self.reference_nlp))
        return self._nominal[1]

    def roll(self, sol: GraspSolution, delta: np.ndarray) -> list[tuple]:
        """Roll the object from the reference-set grasp ``sol`` by the pose change ``delta`` (6: m, the planner's
        rad) in :meth:`roll_steps` steps, as far as the grasps stay feasible (fingers released on the way): the
        :meth:`HoldingPlanner.snapshot` of every grasp reached, ``sol``'s first."""
        n = self.roll_steps(delta)
        a0 = self.rolling_nlp.pose_of(sol.p)
        self.holding.start_from(sol)
        path = [self.holding.snapshot()]
        for k in range(1, n + 1):
            if self.holding.step(a0 + np.asarray(delta, dtype=float) * k / n) == "infeasible":
                break
            path.append(self.holding.snapshot())
        return path

    @staticmethod
    def roll_steps(delta: np.ndarray) -> int:
        """Steps of a roll by the pose change ``delta`` (at least 4)."""
        delta = np.asarray(delta, dtype=float)
        per = max(np.linalg.norm(delta[:3]) * ROLL_STEPS_PER_M, np.linalg.norm(delta[3:]) * ROLL_STEPS_PER_RAD)
        return max(4, math.ceil(per))

    def command_reach(self, ref: GraspSolution, command: np.ndarray) -> tuple[float, list[tuple]]:
        """How far the hand rolls the object from ``ref`` along ``command`` (forwards, the fraction of the command
        reached) and against it (the backward path, whose last grasp is ``len(path) - 1`` steps back)."""
        forward = self.roll(ref, command_delta(command))
        backward = self.roll(ref, command_delta(command, -1.0))
        return (len(forward) - 1) / self.roll_steps(command_delta(command)), backward

    def reference(
        self, pos: np.ndarray, rot: np.ndarray, palm_rot0: np.ndarray, mass_kg: float | None = None
    ) -> GraspSolution:
        """The reference grasp at the object pose ``(pos, rot)`` (palm frame; near the placement of the nominal
        orientation ``palm_rot0``): the nominal reference grasp rolled there (the pose noise moves the object in
        the hand, the margins of the nominal grasp absorbing it), its pose parameter re-based so that ``a = (pos,
        0)`` and ``R0 = rot``. Where the roll does not reach (rare) the NLP is solved at the pose itself."""
        mass = self.obj.total_mass_kg if mass_kg is None else float(mass_kg)
        nominal = self.nominal_reference(palm_rot0, mass)
        nlp = self.rolling_nlp
        a0 = nlp.pose_of(nominal.p)
        rot0 = np.asarray(nominal.p[nlp.layout.p["rot0"]]).reshape(3, 3)
        delta = np.concatenate([np.asarray(pos, dtype=float) - a0[:3], angles_of(np.asarray(rot) @ rot0.T)])
        self.holding.release = False
        try:
            path = self.roll(nominal, delta)
        finally:
            self.holding.release = self.release
        sol = path[-1][0]
        if len(path) - 1 < self.roll_steps(delta):  # not reached: the grasp of the pose itself
            p = nlp.parameters(np.concatenate([pos, np.zeros(3)]), rot, *nlp.held_contacts(sol.x, sol.p), mass_kg=mass)
            sol = self.planner.hold_own_contacts(nlp.solve(p, sol.x, max_iter=150))
        # (a pose-free grasp's own pose is its new reference)
        here = nlp.planned_pose(sol.x, sol.p)[:3] if nlp.pose_weight is not None else np.asarray(pos, dtype=float)
        p = nlp.with_pose(sol.p, np.concatenate([here, np.zeros(3)]))
        p[nlp.layout.p["rot0"]] = np.asarray(nlp.object_rotation(sol.p, sol.x)).reshape(9)
        return self.planner.hold_own_contacts(nlp.solve(p, sol.x, sol.lam_g, sol.lam_x, max_iter=60))

    def grasp(
        self,
        pos: np.ndarray,
        rot: np.ndarray,
        command: np.ndarray,
        palm_rot0: np.ndarray,
        mass_kg: float | None = None,
    ) -> StartGrasp:
        """The start grasp for a reference object pose ``(pos, rot)`` (palm frame; the nominal orientation
        ``palm_rot0``) and a command (6: m, rad)."""
        ref = self.reference(pos, rot, palm_rot0, mass_kg)
        status = "ok" if ref.success and ref.violation < 1e-5 else "reference_failed"
        reach_forward, backward = self.command_reach(ref, command)
        reach_backward = (len(backward) - 1) / self.roll_steps(command_delta(command, -1.0))
        # the command fits between the backward and forward reach: start mid-way in the slack on either end
        if reach_forward + reach_backward < 1.0 and status == "ok":
            status = "out_of_reach"
        back = 0.5 * (1.0 - reach_forward + reach_backward) if status != "out_of_reach" else 0.5
        back = min(back, reach_backward)
        steps = min(int(round(back * self.roll_steps(command_delta(command, -1.0)))), len(backward) - 1)
        sol, fingers, lifted = backward[steps]
        self.holding.start_from(sol, fingers, lifted)
        hs = self.holding.current
        # the start as a clean optimum of its rolling NLP at the pose reached (held contacts its own)
        final = hs.nlp.solve(sol.p, sol.x, sol.lam_g, sol.lam_x, max_iter=60)
        if final.success and final.violation < 1e-5:
            self.holding.start_from(hs.planner.hold_own_contacts(final), fingers, lifted)
        sol = self.holding.sol
        det = hs.nlp.details(sol.x, sol.p)
        theta = self.holding.theta()
        rest = theta.copy()
        if self.synergy is not None:  # every servo follows the synergies; the parked fingers go to their references
            from dexgym.hands.synergy import synergy_actuation

            full = synergy_actuation(self.hand)
            rest = full.mean + full.matrix.T @ hs.nlp.split(sol.x)["sigma"]
            theta = self.holding.whole(hs.nlp.split(sol.x)["theta"], rest)
        theta_cmd = self.holding.whole(det["theta_cmd"], rest)
        tau = self.holding.whole(det["tau"], np.zeros(self.hand.n_actuators))
        return StartGrasp(sol, self.holding.holding_names, theta, theta_cmd, tau, ref, steps, status)
