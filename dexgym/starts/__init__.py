"""Settled starts of the tasks (the layer between the planners and the environments).

* :mod:`~dexgym.starts.in_hand` -- the in-hand tasks' start grasp (the most dexterous grasp, rolled back along the
  command so that the commanded motion fits the hand's reach).
"""
