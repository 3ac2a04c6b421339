"""What holds the object in the in-hand tasks, shared by their starts and their expert.

The fingers that hold (``hand.in_hand_start``), the parked pose of the others, a synergy hand's subspace on the
holding fingers, the rolling NLP's settings while the object is moved, and a command as the planner's pose change.
:mod:`dexgym.starts.in_hand` builds the start grasp from them and ``sensitivity_planner``
(:mod:`dexgym.experts.sensitivity_planner`) plans the motion with the same ones.
"""

from __future__ import annotations

import numpy as np

from dexgym.hands.model import HandModel
from dexgym.hands.synergy import SynergyActuation
from dexgym.objects import ObjectSpec
from dexgym.planner.nlp import NLPOptions
from dexgym.planner.pose import angles_of, rotation

DEG = np.pi / 180.0
#: least normal force of every holding contact while the object is moved (N). Measured (the workspace benchmark's
#: command set on the seed-002 cylinder): with 0.5 N on every finger 64 % of the commands are planned, the
#: fingers whose normals push the object against its weight making the forces infeasible long before any joint
#: limit; with 0.2 N 83 % (0.1 N: the same). The reference grasp keeps 0.5 N (:data:`REFERENCE_MIN_NORMAL_N`).
MANIPULATION_MIN_NORMAL_N = 0.2
#: a synergy hand's rolling NLP plans the grasp nearest the reference pose with this weight
#: (:class:`dexgym.planner.GraspNLP`'s ``pose_weight``): its set-points cannot put the object anywhere
SYNERGY_POSE_WEIGHT = 10.0


def holding_fingers(hand: HandModel, obj: ObjectSpec) -> tuple[str, ...]:
    """The fingers that hold ``obj`` in the in-hand tasks (``hand.in_hand_start``), in the hand's order."""
    names = hand.in_hand_start(obj.name).fingers or tuple(hand.finger_names)
    return tuple(n for n in hand.finger_names if n in names)


def holding_actuators(hand: HandModel, obj: ObjectSpec) -> np.ndarray:
    """Indices of the actuators of the holding fingers (the sub-hand's, in its order)."""
    joints = {a.joint for a in hand.sub_hand(holding_fingers(hand, obj)).actuators}
    return np.array([k for k, a in enumerate(hand.actuators) if a.joint in joints])


def parked_actuated_angles(hand: HandModel, obj: ObjectSpec) -> np.ndarray:
    """Actuated angles (rad) of the whole hand with the fingers that do not hold ``obj`` at their parked pose
    (``InHandStart.parked_pose_rad``, else the open pose); the holding fingers' entries are the open pose's."""
    q = hand.open_pose.copy()
    names = hand.joint_names
    for joint, angle in hand.in_hand_start(obj.name).parked_pose_rad.items():
        q[names.index(joint)] = angle
    return np.linalg.pinv(hand.coupling_matrix()) @ q


def holding_synergy(hand: HandModel, obj: ObjectSpec) -> SynergyActuation | None:
    """A synergy hand's subspace restricted to the holding fingers' actuators (None for a fully actuated hand):
    their set-points are ``(qbar + P^T sigma)`` on those actuators (the parked fingers follow the same sigma)."""
    from dexgym.hands.synergy import synergy_actuation

    syn = synergy_actuation(hand)
    if syn is None:
        return None
    cols = holding_actuators(hand, obj)
    return SynergyActuation(syn.mean[cols], syn.matrix[:, cols], syn.sigma_low, syn.sigma_high)


def command_delta(command: np.ndarray, fraction: float = 1.0) -> np.ndarray:
    """The planner's pose change (6: m, rad) of a ``fraction`` of a command (dx, dy, dz m; rx, ry, rz rad applied
    about the palm axes, :mod:`dexgym.planner.pose`); a negative fraction undoes it."""
    command = np.asarray(command, dtype=float)
    turn = rotation(abs(fraction) * command[3:])
    return np.concatenate([fraction * command[:3], angles_of(turn if fraction >= 0 else turn.T)])


def in_hand_nlp_options(**overrides) -> NLPOptions:
    """The in-hand rolling NLP's settings: cones at 0.7 mu, at least :data:`MANIPULATION_MIN_NORMAL_N` per contact,
    joints 0.5 deg inside their limits."""
    defaults = {"mu_safety": 0.7, "min_normal_n": MANIPULATION_MIN_NORMAL_N, "joint_margin_rad": 0.5 * DEG}
    return NLPOptions(**{**defaults, **overrides})
