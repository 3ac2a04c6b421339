"""How the contacts of :class:`~dexgym.experts.tactile_two_finger.TactileTwoFingerExpert` roll along its pads.

Seed 004's virtual links (its fig. 1) keep each contact fixed on its pad: a move of the joints then turns each
pad's normal at the contact with the pad, and the contact angles beta_i change by as much. The objects roll
instead: a pad that turns relative to the object carries the contact along itself (planar rolling, Montana's
contact kinematics), by

    ds_i = -sigma_i rho_i (dgamma - dtheta_i)

where ``dtheta_i`` is the pad's turn, ``dgamma`` the object's (the no-slip rate of
:func:`~dexgym.experts.two_finger_steps.rotation_increment`), ``sigma_i = +-1`` the sense of the pad's arc length
about its normal, and ``rho_i = 1 / (kappa_pad + kappa_object)`` the contact's relative radius of curvature (m/rad):
infinite between two flat faces, the object's radius on the pad's flat part, 0 for a corner (the virtual link).
On the expert's own runs (``benchmarks/two_finger_model.py``, 90 runs on 30 objects) the virtual links predict
the change of beta over a run 3-30 times too large (least-squares slope of the true change on the predicted one
0.03-0.30 by object family, correlation 0.16-0.83); the contacts rolled by the radii estimated here get its size
(slope 0.96-1.34) and direction (correlation 0.67-0.96).

The object is unknown, so is its curvature: :class:`RollingContacts` estimates ``rho_i`` per contact from what
the expert measures every iteration -- the contact's motion along its pad (the tactile barycentre) against the
turn its joints made -- by exponentially weighted least squares from a prior, kept in ``[0, max_m]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dexgym.sdh2.planar import PlanarHand

#: arc-length step of the pad tangent's central difference (m)
_H_S = 1e-5


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def contact_frame(
    planar: PlanarHand, q0: np.ndarray, s0: np.ndarray, comp: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The contacts at pad arc lengths ``s0`` (m) before a move: points and inward normals (2, 2) and ``sigma_i``
    (2,), the sense of each pad's arc length about its normal."""
    c0, n0 = planar.contacts(q0, s0, comp)
    c_plus, _ = planar.contacts(q0, s0 + _H_S, comp)
    c_minus, _ = planar.contacts(q0, s0 - _H_S, comp)
    tangent = c_plus - c_minus
    return c0, n0, np.sign(tangent[:, 0] * n0[:, 1] - tangent[:, 1] * n0[:, 0])


def relative_turn(
    planar: PlanarHand,
    q0: np.ndarray,
    s0: np.ndarray,
    comp: np.ndarray,
    q1: np.ndarray,
    frame: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """(2,) ``-sigma_i (dgamma - dtheta_i)`` (rad) of the joint move ``q0 -> q1``: each contact's motion along its
    pad (m) per unit of rolling radius, first order, the contacts at pad arc lengths ``s0`` (m); ``frame``: their
    :func:`contact_frame` at ``q0`` where already known."""
    c0, n0, sigma = frame if frame is not None else contact_frame(planar, q0, s0, comp)
    c1, n1 = planar.contacts(q1, s0, comp)
    u = c1 - c0  # the pad material's displacement at each contact
    v, du = c0[1] - c0[0], u[1] - u[0]
    dgamma = float(v[0] * du[1] - v[1] * du[0]) / float(v @ v)  # the object's turn if nothing slips
    dtheta = _wrap(np.arctan2(n1[:, 1], n1[:, 0]) - np.arctan2(n0[:, 1], n0[:, 0]))
    return -sigma * (dgamma - dtheta)


@dataclass
class RollingContacts:
    """Each contact's rolling radius, estimated online (see the module docstring).

    Args:
        prior_m: the radius (m/rad) before anything is measured (0: seed 004's virtual links).
        prior_weight: the prior's weight, in squared radians of relative turn.
        forgetting: the weight kept per iteration by earlier measurements (< 1: a contact moving onto another
            face or corner is followed).
        max_m: the largest radius believed (m/rad; two flat faces would give infinity).
    """

    prior_m: float = 0.02
    prior_weight: float = 1e-3
    forgetting: float = 0.95
    max_m: float = 0.08
    radius_m: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        checks = {
            "prior_m": 0.0 <= self.prior_m <= self.max_m,
            "prior_weight": self.prior_weight > 0.0,
            "forgetting": 0.0 < self.forgetting <= 1.0,
            "max_m": self.max_m > 0.0,
        }
        for key, ok in checks.items():
            value = getattr(self, key)
            if not (ok and np.isfinite(value)):
                raise ValueError(f"RollingContacts: {key}={value!r} is out of range (prior_m in [0, max_m], "
                                 f"prior_weight > 0, forgetting in (0, 1], max_m > 0)")  # fmt: skip
        self.reset()

    def reset(self) -> None:
        """Back to the prior (a new episode)."""
        self._frame_key: tuple | None = None
        self._frame: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._sxx = np.full(2, self.prior_weight)
        self._sxy = np.full(2, self.prior_m * self.prior_weight)
        self.radius_m = np.full(2, self.prior_m)

    def update(
        self, planar: PlanarHand, q0: np.ndarray, s0: np.ndarray, comp0: np.ndarray, q1: np.ndarray, s1: np.ndarray
    ) -> None:
        """Take one measured iteration: joints ``q0 -> q1`` (rad), contacts ``s0 -> s1`` along the pads (m)."""
        x = relative_turn(planar, q0, s0, comp0, q1)
        y = np.asarray(s1, dtype=float) - np.asarray(s0, dtype=float)
        lam = self.forgetting
        self._sxx = lam * self._sxx + x * x
        self._sxy = lam * self._sxy + x * y
        self.radius_m = np.clip(self._sxy / self._sxx, 0.0, self.max_m)

    def contacts(
        self, planar: PlanarHand, q0: np.ndarray, s0: np.ndarray, comp: np.ndarray, q1: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Contact points and inward pad normals (2, 2) after the move ``q0 -> q1``, the contacts rolled.

        The contacts' frame at ``q0`` is kept from the last call (the derivatives of beta move the joints about
        one grasp: the same ``q0``, ``s0`` and compression for every column)."""
        key = (id(planar), np.asarray(q0).tobytes(), np.asarray(s0).tobytes(), np.asarray(comp).tobytes())
        if key != self._frame_key:
            self._frame_key, self._frame = key, contact_frame(planar, q0, s0, comp)
        ds = self.radius_m * relative_turn(planar, q0, s0, comp, q1, self._frame)
        return planar.contacts(q1, np.asarray(s0, dtype=float) + ds, comp)
