"""Grasp matrix, hard-finger selection and hand Jacobian in the contact frames (seed 002, sections 2.2-2.3).

Conventions:

* ``frames`` (n, 3, 3): rows (normal, tangent 1, tangent 2) in world coordinates, i.e. ``R_i^T``
  (see :mod:`dexgym.grasp.frames`).
* Contact forces are **forces on the object** in the contact frame, ordered
  ``(f_n, f_t1, f_t2)`` per contact and stacked contact by contact: ``f = [f_1; ...; f_n]`` (3n,).
* Object wrenches are ``[force (N); moment about the reference point (N m)]`` in world coordinates;
  the reference point ``p`` is usually the object's centre of mass.
* With these, the object wrench the contacts exert is ``G f`` and the joint torques that exert
  them are ``J^T f`` (virtual work).
"""

from __future__ import annotations

import numpy as np

from dexgym.grasp._checks import as_array
from dexgym.grasp.frames import skew


def partial_grasp_matrix(point: np.ndarray, frame: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Partial grasp matrix ``G~_i`` (6 x 6) with ``G~_i^T = R̄_i^T P_i^T`` (seed 002, eq. 2.6).

    ``P_i = [[I, 0], [S(c_i - p), I]]`` (eq. 2.2) and ``R̄_i = blockdiag(R_i, R_i)``, so ``G~_i``
    maps a contact-frame wrench ``(f; m)`` at ``c_i`` to the object wrench about ``p``.

    Args:
        point: (3,) contact point c_i (world, m).
        frame: (3, 3) contact frame, rows (n, t, o).
        reference: (3,) reference point p (world, m).
    """
    c = as_array("point", point, (3,))
    fr = as_array("frame", frame, (3, 3))
    p = as_array("reference", reference, (3,))
    big_p = np.eye(6)
    big_p[3:, :3] = skew(c - p)
    r_bar = np.zeros((6, 6))
    r_bar[:3, :3] = r_bar[3:, 3:] = fr.T
    return big_p @ r_bar


def complete_grasp_matrix(points: np.ndarray, frames: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Complete grasp matrix ``G = [G~_1 ... G~_n]`` (6 x 6n) (seed 002, eq. 2.13, transposed blocks)."""
    pts = as_array("points", points, (None, 3))
    fr = as_array("frames", frames, (len(pts), 3, 3))
    return (
        np.hstack([partial_grasp_matrix(c, f, reference) for c, f in zip(pts, fr, strict=True)])
        if len(pts)
        else (np.zeros((6, 0)))
    )


def hard_finger_selection(n_contacts: int) -> np.ndarray:
    """Hard-finger selection ``H = blockdiag(H_1, ..., H_n)``, ``H_i = [I_3 0]`` (3n x 6n) (seed 002, eq. 2.16).

    It keeps the three translational components of each contact twist (and the three force
    components of each contact wrench): ``G_hf = G H^T``, ``J_hf = H J~``.
    """
    h = np.zeros((3 * n_contacts, 6 * n_contacts))
    for i in range(n_contacts):
        h[3 * i : 3 * i + 3, 6 * i : 6 * i + 3] = np.eye(3)
    return h


def grasp_matrix(points: np.ndarray, frames: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Hard-finger grasp matrix ``G = G_complete H^T`` (6 x 3n): column block i is ``[R_i; S(c_i - p) R_i]``.

    Equal to ``complete_grasp_matrix(...) @ hard_finger_selection(n).T`` (seed 002, eqs. 2.6, 2.16),
    computed directly (vectorised over contacts).

    Args:
        points: (n, 3) contact points (world, m).
        frames: (n, 3, 3) contact frames, rows (n, t, o).
        reference: (3,) reference point of the object wrench (world, m), e.g. the centre of mass.

    Returns:
        (6, 3n): maps stacked contact-frame forces on the object (N) to the object wrench
        ``[force (N); moment about reference (N m)]`` in world coordinates.
    """
    pts = as_array("points", points, (None, 3))
    fr = as_array("frames", frames, (len(pts), 3, 3))
    p = as_array("reference", reference, (3,))
    rot = np.transpose(fr, (0, 2, 1))  # R_i: columns are the contact axes
    mom = skew(pts - p) @ rot  # S(c_i - p) R_i
    g = np.empty((6, 3 * len(pts)))
    g[:3] = np.transpose(rot, (1, 0, 2)).reshape(3, -1)
    g[3:] = np.transpose(mom, (1, 0, 2)).reshape(3, -1)
    return g


def contact_hand_jacobian(
    jacp: np.ndarray,
    frames: np.ndarray,
    jacr: np.ndarray | None = None,
    coupling: np.ndarray | None = None,
) -> np.ndarray:
    """Hand Jacobian in the contact frames: ``J~_i = R̄_i^T Z_i`` (seed 002, eq. 2.10), stacked over contacts.

    Args:
        jacp: (n, 3, n_q) translational Jacobians of the contact points on the hand links (world).
        frames: (n, 3, 3) contact frames, rows (n, t, o).
        jacr: optional (n, 3, n_q) rotational Jacobians of the links. With it the complete
            Jacobian (6n x n_q, per contact ``[R_i^T Jp_i; R_i^T Jr_i]``) is returned; without it
            the hard-finger Jacobian ``H J~`` (3n x n_q, per contact ``R_i^T Jp_i``).
        coupling: optional (n_q, n_a) coupling matrix ``C`` (``q = C theta``,
            :meth:`dexgym.hands.model.HandModel.coupling_matrix`): the result is then with
            respect to the actuated coordinates, ``J C``.

    Returns:
        (3n x n_q) or (6n x n_q), or ``n_a`` columns with ``coupling``. The torques that exert
        stacked contact forces ``f`` (on the object, contact frames) are ``J^T f``.
    """
    jp = as_array("jacp", jacp, (None, 3, None))
    n, _, nq = jp.shape
    fr = as_array("frames", frames, (n, 3, 3))
    rows = np.einsum("nij,njq->niq", fr, jp)  # R_i^T Jp_i
    if jacr is not None:
        jr = as_array("jacr", jacr, (n, 3, nq))
        rows = np.concatenate([rows, np.einsum("nij,njq->niq", fr, jr)], axis=1)
    out = rows.reshape(-1, nq)
    if coupling is not None:
        c = as_array("coupling", coupling, (nq, None))
        out = out @ c
    return out
