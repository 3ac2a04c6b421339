"""The sensitivity-analysis manipulation planner of seed 002 (chapter 4).

* :mod:`~dexgym.planner.nlp` -- the grasp NLP (eqs. 4.8-4.14) in CasADi over the hand's own DH rows;
* :mod:`~dexgym.planner.sensitivity` -- its parametric sensitivities dx*/da from the KKT system
  (eqs. 4.18-4.24) and the predictor-corrector step along the object pose;
* :mod:`~dexgym.planner.surfaces` -- analytic object surfaces (cylinder, sphere, box);
* :mod:`~dexgym.planner.pose` -- the object pose parameter ``a``;
* :mod:`~dexgym.planner.manipulation` -- a manipulation as a sequence of grasps (section 4.2);
* :mod:`~dexgym.planner.mobility` -- the object motions a grasp's constraints admit (why 4 synergies cannot follow a
  6-D command under rolling contacts).
"""

from dexgym.planner.nlp import GraspNLP, GraspSolution, NLPOptions, PlannerWeights, SynergyActuation
from dexgym.planner.sensitivity import ActiveSet, KKTSensitivity

__all__ = [
    "ActiveSet",
    "GraspNLP",
    "GraspSolution",
    "KKTSensitivity",
    "NLPOptions",
    "PlannerWeights",
    "SynergyActuation",
]
