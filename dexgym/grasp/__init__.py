"""Grasp mechanics: pure functions on numpy arrays (SI units), after seeds 000, 002 and 003.

Conventions (shared with :class:`dexgym.scene.ContactSet`):

* a contact frame is a (3, 3) array whose **rows** are (normal from the hand into the object,
  tangent 1, tangent 2) in world coordinates -- the transpose of seed 002's ``R_i = [n_i t_i o_i]``;
* contact forces are forces **on the object** in the contact frame, ``(f_n, f_t1, f_t2)``, stacked
  contact by contact (3n,) or as (n, 3);
* wrenches are ``[force (N); moment (N m)]`` in world coordinates about a reference point (the
  object's centre of mass); ``G f`` is the wrench the contacts exert, ``J^T f`` the joint torques
  that exert them.

Modules: :mod:`~dexgym.grasp.frames` (contact frames), :mod:`~dexgym.grasp.matrices` (G, H, J in the
contact frames), :mod:`~dexgym.grasp.jacobians` (point Jacobians from MuJoCo and from the DH rows),
:mod:`~dexgym.grasp.friction` (pyramids, exact cones, margins), :mod:`~dexgym.grasp.closure` (force
closure), :mod:`~dexgym.grasp.quality` (epsilon, Q distance, manipulability, joint range,
transmission/compatibility), :mod:`~dexgym.grasp.state` (from a ContactSet),
:mod:`~dexgym.grasp.monitor` (per-step quality), :mod:`~dexgym.grasp.force_optimizer` (QP/LP/SOCP),
:mod:`~dexgym.grasp.grip_margin` (most friction margin at a grip, least grip for a margin); seed 003's robust
grasping: :mod:`~dexgym.grasp.surface` (sampled and analytic object surfaces), :mod:`~dexgym.grasp.icr`
(independent contact regions), :mod:`~dexgym.grasp.synthesis` (the grasp-synthesis NLPs, eqs. 9.10-9.18),
:mod:`~dexgym.grasp.robust_pregrasp` (a start from it), :mod:`~dexgym.grasp.uncertainty` (the LP's torque margin,
eq. 9.24).
"""

from dexgym.grasp.closure import ForceClosureResult, force_closure, internal_forces_controllable
from dexgym.grasp.force_optimizer import METHODS, ForceOptimizer, ForceSolution, internal_force_coordinates
from dexgym.grasp.frames import check_frames, contact_frames, skew
from dexgym.grasp.friction import (
    block_pyramid_halfspaces,
    cone_margins,
    friction_margin,
    in_cone,
    in_pyramid,
    pyramid_edges,
    pyramid_halfspaces,
)
from dexgym.grasp.grip_margin import GripMarginOptimizer, MarginSolution
from dexgym.grasp.jacobians import kinematic_point_jacobians, link_of_body, mujoco_point_jacobians
from dexgym.grasp.matrices import (
    complete_grasp_matrix,
    contact_hand_jacobian,
    grasp_matrix,
    hard_finger_selection,
    partial_grasp_matrix,
)
from dexgym.grasp.monitor import EpsilonTracker, GraspQualityMonitor
from dexgym.grasp.quality import (
    compatibility_index,
    ferrari_canny_epsilon,
    grasp_epsilon,
    joint_range_index,
    manipulability,
    primitive_wrenches,
    q_distance,
    transmission_ratios,
)
from dexgym.grasp.state import (
    GraspState,
    contact_bodies,
    grasp_state_from_contacts,
    hand_jacobian,
    solver_contact_indices,
    solver_friction,
)

__all__ = [
    "METHODS",
    "EpsilonTracker",
    "ForceClosureResult",
    "ForceOptimizer",
    "ForceSolution",
    "GraspQualityMonitor",
    "GraspState",
    "GripMarginOptimizer",
    "MarginSolution",
    "block_pyramid_halfspaces",
    "check_frames",
    "compatibility_index",
    "complete_grasp_matrix",
    "cone_margins",
    "contact_bodies",
    "contact_frames",
    "contact_hand_jacobian",
    "ferrari_canny_epsilon",
    "force_closure",
    "friction_margin",
    "grasp_epsilon",
    "grasp_matrix",
    "grasp_state_from_contacts",
    "hand_jacobian",
    "hard_finger_selection",
    "in_cone",
    "in_pyramid",
    "internal_force_coordinates",
    "internal_forces_controllable",
    "joint_range_index",
    "kinematic_point_jacobians",
    "link_of_body",
    "manipulability",
    "mujoco_point_jacobians",
    "partial_grasp_matrix",
    "primitive_wrenches",
    "pyramid_edges",
    "pyramid_halfspaces",
    "q_distance",
    "skew",
    "solver_contact_indices",
    "solver_friction",
    "transmission_ratios",
]
