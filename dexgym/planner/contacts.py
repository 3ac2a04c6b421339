"""Contact models of the grasp NLP: what a planned contact may do between two grasps of a manipulation.

MuJoCo's contacts in dexgym are condim-3 point contacts (hard fingers, :mod:`dexgym.scene`): with the no-slip
pass they stick inside the friction cone, and nothing resists rolling or spinning. A fingertip therefore
*rolls* on the object without slipping. Between a held grasp and the next one the two material points that
touched -- ``c_ref`` on the object (object frame) and ``d_ref`` on the fingertip (fingertip frame) -- must
move alike in the contact's tangent plane; the contact point itself travels on both surfaces as the bodies
roll. :func:`rolling_residual` is that condition; it is exact for the sliding velocity (first order in the
step), and a plan that advances the held points to each new grasp's own contacts integrates the rolling
kinematics (Montana's contact equations) step by step.

Hand-checkable case (``tests/test_planner.py``): a sphere of radius r rolling without slipping around a fixed
cylinder of radius R, its centre carried through the angle psi about the axis, turns by ``psi (R + r) / r``
about the axis, and the contact travels the same arc length ``R psi`` on both surfaces.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: contact models of :class:`dexgym.planner.GraspNLP`: ``free`` (the thesis's NLP: contacts free on the
#: surface) and ``rolling`` (rolling without slipping from the held contacts)
CONTACT_MODELS = ("free", "rolling")


def rolling_residual(
    tip_pos: Any,
    tip_rot: Any,
    d_ref: Any,
    obj_pos: Any,
    obj_rot: Any,
    c_ref: Any,
    tangents: tuple[Any, Any],
    dot: Any = np.dot,
) -> tuple[Any, Any]:
    """Tangential separation (m) of the held material points after a step: zero for rolling without slipping.

    Args:
        tip_pos, tip_rot: the fingertip frame (position m, rotation) at the new grasp, palm frame.
        d_ref: the held contact point on the fingertip, fingertip frame (m).
        obj_pos, obj_rot: the object pose at the new grasp, palm frame.
        c_ref: the held contact point on the object, object frame (m).
        tangents: the new contact's two unit tangents, palm frame.
        dot: the inner product of the backend (numpy's, or ``casadi.dot``).

    Returns:
        ``(t_1 . s, t_2 . s)`` with ``s = (tip_pos + tip_rot d_ref) - (obj_pos + obj_rot c_ref)``.
    """
    sep = (tip_pos + tip_rot @ d_ref) - (obj_pos + obj_rot @ c_ref)
    return dot(tangents[0], sep), dot(tangents[1], sep)
