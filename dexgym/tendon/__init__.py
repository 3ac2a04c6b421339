"""Seed 001 for the ``tendon3`` hand: the analytic force model (eq. 6), the force-prediction network,
the squeeze-and-release and lift experiments, and slip detection.

* :mod:`dexgym.tendon.statics` -- ``F_c = R J^-T (H_c^T sigma^-1 T - tau_f - tau_r(theta) - g(theta))``.
"""

from dexgym.tendon.statics import StaticForces, TendonStatics

__all__ = ["StaticForces", "TendonStatics"]
