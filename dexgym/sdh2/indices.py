"""The three manipulation indices of seed 004 (section 3) and the contact angles beta.

Shared by the environments (evaluated on the true simulator state) and the expert (on its tactile
estimates). Angles in radians; ``I_gq`` is therefore in radians (the paper's figures plot degrees).
"""

from __future__ import annotations

import math

import numpy as np


def hand_configuration_index(q: np.ndarray, q0: np.ndarray, q_min: np.ndarray, q_max: np.ndarray) -> float:
    """``I_hc = sum ((q - q0) / (q_max - q_min))^2`` (seed 004, eq. 6), dimensionless."""
    z = (np.asarray(q, dtype=float) - q0) / (np.asarray(q_max) - np.asarray(q_min))
    return float(z @ z)


def contact_angles(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Signed angles beta_i (rad) between each inward contact normal and the line to the other contact.

    Seed 004, eqs. 12-13 (computed with vectors instead of the law of cosines): ``beta_1`` is the
    angle from ``n_1`` to ``C_2 - C_1``, ``beta_2`` from ``n_2`` to ``C_1 - C_2``, counter-clockwise
    positive. The grasp is inside the friction cones when ``|beta_i| < atan(mu)``.

    Args:
        points: (2, 2) plane contact points C_1, C_2 (m).
        normals: (2, 2) unit normals pointing from each pad into the object.
    """
    p = np.asarray(points, dtype=float)
    n = np.asarray(normals, dtype=float)
    out = np.empty(2)
    for i in range(2):
        v = p[1 - i] - p[i]
        out[i] = math.atan2(n[i, 0] * v[1] - n[i, 1] * v[0], n[i, 0] * v[0] + n[i, 1] * v[1])
    return out


def grasp_quality_index(beta: np.ndarray) -> float:
    """``I_gq = 1/2 sum |beta_i|`` (seed 004, eq. 11), rad."""
    return 0.5 * float(np.abs(beta).sum())


def orientation_index(gamma_d: float, gamma_k: float, gamma_i: float) -> float:
    """``I_oe = |(gamma_d - gamma_k) / (gamma_d - gamma_i)|`` (seed 004, eq. 16).

    ``gamma_i`` is the orientation when the set-point ``gamma_d`` was given; if they coincide the
    index is 0 at the set-point and 1 elsewhere (the normalisation is undefined).
    """
    den = gamma_d - gamma_i
    if abs(den) < 1e-12:
        return 0.0 if abs(gamma_d - gamma_k) < 1e-12 else 1.0
    return abs((gamma_d - gamma_k) / den)
