"""Settled starts of the tasks (the layer between the planners and experts and the environments: ``dexgym.envs``
imports neither ``dexgym.experts`` nor ``dexgym.planner``, only this package, when a reset needs a start made).

* :mod:`~dexgym.starts.in_hand` -- the in-hand tasks' start grasp (the most dexterous grasp, rolled back along the
  command so that the commanded motion fits the hand's reach).
* :mod:`~dexgym.starts.hold_force` -- HoldForce's settle: the object grasped on its support by ``grasp_qp`` (or
  ``tendon_grip`` on a one-tendon hand), then the support taken away.
* :mod:`~dexgym.starts.two_finger` -- the two-finger tasks' start: the unknown object placed between the open
  fingers and seed 004's blind grasp.
"""
