"""Seed 001 for the ``tendon3`` hand (:mod:`dexgym.hands.tendon`): grasp-force prediction from the actuator torque.

* :mod:`dexgym.tendon.statics` -- the analytic model, eq. 6:
  ``F_c = R J^-T (H_c^T sigma^-1 T - tau_f - tau_r(theta) - g(theta))``, from the hand's data.
* :mod:`dexgym.tendon.experiment` -- the rig (the hand around a polyhedral object on a removable base),
  the squeeze-and-release cycles of section 5.2 and the lifts of section 6.
* :mod:`dexgym.tendon.network` -- the 1-15-3 tansig network, ``mapminmax`` scaling, ``dividerand`` and
  Levenberg-Marquardt training with validation stopping (MATLAB's ``trainlm``).
* :mod:`dexgym.tendon.slip` -- slip detection: the pads' tangential forces against the friction of the
  predicted grip.

The expert ``tendon_grip`` (:mod:`dexgym.experts.tendon`) grasps and holds with the hand through eq. 6;
``benchmarks/force_prediction.py`` measures the predictor against the paper.
"""

from dexgym.tendon.statics import StaticForces, TendonStatics

__all__ = ["StaticForces", "TendonStatics"]
