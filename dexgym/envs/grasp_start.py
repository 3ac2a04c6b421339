"""Which grasp the Grasp and HoldForce tasks start from (``grasp=`` of both envs).

* ``closing`` (default): the hand's preshape for the object, closed along the hand's own closing path; the
  object at the hand's grasp centre plus its offset for that object.
* ``robust``: seed 003's task-specific, robust grasp (:mod:`dexgym.grasp.synthesis`, eqs. 9.10-9.18): the hand
  starts at its pre-grasp, its closing path runs through the synthesised contacts and the object is placed where
  the synthesis put it (:mod:`dexgym.grasp.robust_pregrasp`; the task's position, yaw and mass noise still apply).
  The synthesis is solved once per process and (hand, object, gravity set): a few seconds to tens of seconds.
  It needs a motor on every actuated joint: ``grasp="robust"`` with a tendon-driven hand (``tendon3``) is refused
  when the env is made (an ``ArgumentError`` naming ``grasp`` and ``hand``).
"""

from __future__ import annotations

import numpy as np

from dexgym.arguments import ArgumentError, Choice
from dexgym.hands.model import HandModel
from dexgym.objects import ObjectSpec

GRASP_STARTS = ("closing", "robust")


def check_grasp_start(grasp: str) -> str:
    """``grasp``: one of :data:`GRASP_STARTS` (an ``ArgumentError`` naming it otherwise; a non-string also a
    ``TypeError``)."""
    return Choice(GRASP_STARTS).check("grasp", grasp)


def _check_robust_hand(hand: HandModel) -> None:
    """The robust start's synthesis needs a motor on every actuated joint (as :class:`GraspSynthesis` checks)."""
    if hand.tendon_actuators.size or np.any(np.abs(hand.coupling_matrix()).sum(axis=0) == 0):
        raise ArgumentError(
            f"grasp='robust' cannot be used with hand={hand.name!r}: the robust grasp's synthesis needs a motor on "
            "every actuated joint (a tendon-driven hand has none); use grasp='closing'"
        )


def start_hand(hand: HandModel, obj: ObjectSpec, grasp: str, gravity_obj: np.ndarray) -> tuple[HandModel, float]:
    """``(hand, object yaw (rad))`` a task builds: ``hand`` itself and 0 (``closing``), or the hand posed for the
    robust grasp under the gravity vectors ``gravity_obj`` and the yaw it places the object at."""
    if grasp == "closing":
        return hand, 0.0
    _check_robust_hand(hand)
    from dexgym.grasp.robust_pregrasp import robust_hand, robust_pregrasp  # casadi/ipopt only when asked for

    start = robust_pregrasp(hand, obj, gravity_obj)
    return robust_hand(hand, obj, start), start.object_yaw_rad
