"""The torque margin of seed 003's grasping-force LP from the uncertainties of the grasp (eq. 9.24).

The LP (eqs. 9.21-9.25, :class:`~dexgym.grasp.force_optimizer.ForceOptimizer` ``method="lp"``) bounds every
joint torque by ``|tau_k| <= |tau_k,max| - |delta tau_k,max|`` (9.24). Seed 003 derives the margin from what is
uncertain -- the contact points (1 cm in its experiment) and the object's centre of mass (3 cm) -- and we derive it
the same way here, per actuated coordinate, to first order:

* **a contact displaced by** ``dp`` (|dp| <= ``contact_m``): joint k's torque from contact i is
  ``z_k . ((p_i - o_k) x f_i)``; displacing ``p_i`` by ``dp`` changes it by ``z_k . (dp x f_i)``, at most
  ``contact_m |f_i|`` (``|z_k| = 1``) -- summed over the joints an actuator drives (the coupling ``C``);
* **the centre of mass displaced by** ``dc`` (|dc| <= ``com_m``): the weight's moment about the assumed centre
  changes by ``dc x m g`` (a moment of at most ``com_m m |g|``, perpendicular to g); the contacts balance it with
  the least-norm forces ``df = -G^+ [0; dc x m g]``, which the joints exert as ``J^T df``: at most
  ``com_m m |g| |B_k|`` for row k of ``B = J^T G^+_moment P_perp`` (``P_perp`` the projector orthogonal to g).

``delta tau = |C|^T (contact part per joint) + com part``, capped at ``max_fraction`` of the torque limits (so the
LP keeps some torque to work with). The forces ``f`` are a plan's (e.g. the previous step's): the LP is then
re-solved with the reduced limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dexgym.grasp._checks import as_array, positive_float

#: seed 003, section 9.5.2: contact-point and centre-of-mass uncertainty of the bottle experiment (m)
SEED003_CONTACT_UNCERTAINTY_M = 0.01
SEED003_COM_UNCERTAINTY_M = 0.03


@dataclass(frozen=True)
class Uncertainty:
    """What the grasp does not know (m): contact positions and the object's centre of mass.

    Attributes:
        contact_m: largest displacement of a contact point (seed 003: 1 cm).
        com_m: largest displacement of the centre of mass (seed 003: 3 cm).
        max_fraction: the margin is capped at this fraction of each torque limit.
    """

    contact_m: float = SEED003_CONTACT_UNCERTAINTY_M
    com_m: float = SEED003_COM_UNCERTAINTY_M
    max_fraction: float = 0.5

    def __post_init__(self) -> None:
        for key in ("contact_m", "com_m"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"Uncertainty.{key}={value!r} must be a non-negative length (m)")
        if not 0 <= self.max_fraction < 1:
            raise ValueError(f"Uncertainty.max_fraction={self.max_fraction!r} must be in [0, 1)")


def torque_margin(
    G: np.ndarray,
    J: np.ndarray,
    forces: np.ndarray,
    contact_joint_map: np.ndarray,
    weight_n: np.ndarray,
    tau_max: np.ndarray,
    uncertainty: Uncertainty | None = None,
) -> np.ndarray:
    """``delta tau_max`` (n_a,) of eq. 9.24 from the uncertainties (module docstring).

    Args:
        G: (6, 3n) grasp matrix about the assumed centre of mass (moments in N m).
        J: (3n, n_a) hand Jacobian in the contact frames, actuated coordinates.
        forces: (3n,) or (n, 3) the planned contact forces (contact frames, N).
        contact_joint_map: (n, n_a) how many of the joints actuator a drives carry contact i's torque (|C| summed
            over the finger's joints: 0 for an actuator of another finger).
        weight_n: (3,) the object's weight ``m g`` (N, world).
        tau_max: (n_a,) torque limits (N m).
        uncertainty: the uncertainties (default seed 003's 1 cm / 3 cm).
    """
    unc = uncertainty or Uncertainty()
    g = as_array("G", G, (6, None))
    n = g.shape[1] // 3
    j = as_array("J", J, (3 * n, None))
    f = as_array("forces", np.asarray(forces, dtype=float).reshape(-1), (3 * n,)).reshape(n, 3)
    cmap = as_array("contact_joint_map", contact_joint_map, (n, j.shape[1]))
    w = as_array("weight_n", weight_n, (3,))
    lim = as_array("tau_max", tau_max, (j.shape[1],))
    positive_float("contact_m", unc.contact_m, allow_zero=True)
    contact = unc.contact_m * (np.linalg.norm(f, axis=1) @ cmap)
    mg = float(np.linalg.norm(w))
    com = np.zeros(j.shape[1])
    if mg > 0 and unc.com_m > 0:
        u = w / mg
        perp = np.eye(3) - np.outer(u, u)
        b = j.T @ np.linalg.pinv(g)[:, 3:] @ perp
        com = unc.com_m * mg * np.linalg.norm(b, axis=1)
    return np.minimum(contact + com, unc.max_fraction * lim)


def contact_joint_map(coupling: np.ndarray, actuator_fingers: np.ndarray, contact_fingers: np.ndarray) -> np.ndarray:
    """(n, n_a): for contact i (on finger ``contact_fingers[i]``), the number of joints each actuator of that
    finger drives (the column sums of ``|C|``), 0 for the other fingers' actuators."""
    drive = np.abs(np.asarray(coupling, dtype=float)).sum(axis=0)
    fingers = np.asarray(actuator_fingers)
    return np.array([np.where(fingers == k, drive, 0.0) for k in np.asarray(contact_fingers)])
