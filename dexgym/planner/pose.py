"""The object pose parameter ``a = [x, y, z, alpha, beta, gamma]`` of the planner (seed 002, section 4.2).

Position ``(x, y, z)`` (m) of the object centre in the palm (wrist) frame, and the orientation as
rotations about the palm frame's x, y and z axes applied to a reference orientation ``R0``::

    R(a) = Rz(gamma) Ry(beta) Rx(alpha) R0

(extrinsic x-y-z angles, rad). ``a = (p0, 0, 0, 0)`` is the reference pose. The map is smooth at the
reference (no singularity short of |beta| = 90 deg), so the sensitivities dx*/da exist there.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dexgym.transforms import rot_x, rot_y, rot_z


def rotation(angles_rad: np.ndarray) -> np.ndarray:
    """``Rz(gamma) Ry(beta) Rx(alpha)`` (numpy) of ``(alpha, beta, gamma)``."""
    a, b, c = np.asarray(angles_rad, dtype=float)
    return rot_z(c) @ rot_y(b) @ rot_x(a)


def rotation_casadi(angles: Any) -> Any:
    """:func:`rotation` for CasADi symbols (3x3 ``SX``/``MX``)."""
    import casadi as ca

    a, b, c = angles[0], angles[1], angles[2]
    rx = ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, ca.cos(a), -ca.sin(a)), ca.horzcat(0, ca.sin(a), ca.cos(a)))
    ry = ca.vertcat(ca.horzcat(ca.cos(b), 0, ca.sin(b)), ca.horzcat(0, 1, 0), ca.horzcat(-ca.sin(b), 0, ca.cos(b)))
    rz = ca.vertcat(ca.horzcat(ca.cos(c), -ca.sin(c), 0), ca.horzcat(ca.sin(c), ca.cos(c), 0), ca.horzcat(0, 0, 1))
    return ca.mtimes(rz, ca.mtimes(ry, rx))


def angles_of(rot: np.ndarray) -> np.ndarray:
    """``(alpha, beta, gamma)`` with ``Rz(gamma) Ry(beta) Rx(alpha) = rot`` (|beta| < 90 deg)."""
    r = np.asarray(rot, dtype=float)
    beta = float(np.arcsin(np.clip(-r[2, 0], -1.0, 1.0)))
    alpha = float(np.arctan2(r[2, 1], r[2, 2]))
    gamma = float(np.arctan2(r[1, 0], r[0, 0]))
    return np.array([alpha, beta, gamma])


def pose_parameter(pos_m: np.ndarray, rot: np.ndarray, rot0: np.ndarray) -> np.ndarray:
    """The parameter ``a`` of an object pose ``(pos_m, rot)`` relative to the reference orientation ``rot0``."""
    return np.concatenate([np.asarray(pos_m, dtype=float), angles_of(np.asarray(rot) @ np.asarray(rot0).T)])


def rotation_error_rad(rot_a: np.ndarray, rot_b: np.ndarray) -> float:
    """Angle (rad) of the relative rotation ``rot_a^T rot_b``."""
    c = 0.5 * (np.trace(np.asarray(rot_a).T @ np.asarray(rot_b)) - 1.0)
    return float(np.arccos(np.clip(c, -1.0, 1.0)))
