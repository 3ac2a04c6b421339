"""Which grasp the Grasp and HoldForce tasks start from (``grasp=`` of both envs).

* ``closing`` (default): the hand's preshape for the object, closed along the hand's own closing path; the
  object at the hand's grasp centre plus its offset for that object.
* ``robust``: seed 003's task-specific, robust grasp (:mod:`dexgym.grasp.synthesis`, eqs. 9.10-9.18): the hand
  starts at its pre-grasp, its closing path runs through the synthesised contacts and the object is placed where
  the synthesis put it (:mod:`dexgym.grasp.robust_pregrasp`; the task's position, yaw and mass noise still apply).
  The synthesis is solved once per process and (hand, object, gravity set): a few seconds to tens of seconds.
"""

from __future__ import annotations

import numpy as np

from dexgym.hands.model import HandModel
from dexgym.objects import ObjectSpec

GRASP_STARTS = ("closing", "robust")


def check_grasp_start(grasp: str) -> str:
    if grasp not in GRASP_STARTS:
        raise ValueError(f"grasp={grasp!r} is not a grasp start; expected one of {list(GRASP_STARTS)}")
    return grasp


def start_hand(hand: HandModel, obj: ObjectSpec, grasp: str, gravity_obj: np.ndarray) -> tuple[HandModel, float]:
    """``(hand, object yaw (rad))`` a task builds: ``hand`` itself and 0 (``closing``), or the hand posed for the
    robust grasp under the gravity vectors ``gravity_obj`` and the yaw it places the object at."""
    if grasp == "closing":
        return hand, 0.0
    from dexgym.grasp.robust_pregrasp import robust_hand, robust_pregrasp  # casadi/ipopt only when asked for

    start = robust_pregrasp(hand, obj, gravity_obj)
    return robust_hand(hand, obj, start), start.object_yaw_rad
