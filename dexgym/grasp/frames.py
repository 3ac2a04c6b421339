"""Contact frames and the cross-product matrix (seed 002, section 2.2).

Frame convention (the same as :class:`dexgym.scene.ContactSet`): a contact frame is stored as a
(3, 3) array whose **rows** are the contact axes in world coordinates, ``(n, t, o)`` = (normal
from the hand into the object, first tangent, second tangent), right-handed (``o = n x t``).
Seed 002 writes the orientation as ``R_i = [n_i t_i o_i]`` (axes as *columns*), so a stored frame
is ``R_i^T`` and a contact-frame vector ``v_c`` is ``R_i @ v_c = frame.T @ v_c`` in the world.
"""

from __future__ import annotations

import numpy as np

from dexgym.grasp._checks import as_array

#: a normal or tangent hint whose norm is below this is refused (m or unitless)
_MIN_NORM = 1e-12


def skew(r: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``S(r)`` with ``S(r) @ v = r x v`` (seed 002, eq. 2.3).

    Args:
        r: (3,) or (n, 3) vectors.

    Returns:
        (3, 3) or (n, 3, 3).
    """
    r = np.asarray(r, dtype=float)
    if r.shape[-1] != 3:
        raise ValueError(f"r must have a last axis of size 3, got shape {r.shape}")
    out = np.zeros((*r.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -r[..., 2], r[..., 1]
    out[..., 1, 0], out[..., 1, 2] = r[..., 2], -r[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -r[..., 1], r[..., 0]
    return out


def contact_frames(normals: np.ndarray, tangent_hints: np.ndarray | None = None) -> np.ndarray:
    """Right-handed contact frames ``(n, t, o)`` from contact normals (seed 002: ``R_i = [n_i t_i o_i]``).

    The first tangent is deterministic: with no hint it is the world axis least aligned with
    the normal (lowest index on ties), projected onto the tangent plane and normalised; with a
    hint it is the hint projected onto the tangent plane. ``o = n x t``.

    Args:
        normals: (n, 3) normals from the hand into the object (any length > 0; normalised here).
        tangent_hints: optional (n, 3) directions for the first tangent (not parallel to the normal).

    Returns:
        (n, 3, 3) frames, rows (normal, tangent 1, tangent 2) in world coordinates.
    """
    nrm = as_array("normals", normals, (None, 3))
    lengths = np.linalg.norm(nrm, axis=1)
    if np.any(lengths < _MIN_NORM):
        raise ValueError(f"normals must be non-zero vectors, got lengths {lengths.tolist()}")
    nrm = nrm / lengths[:, None]
    if tangent_hints is None:
        axis = np.argmin(np.abs(nrm), axis=1)
        hint = np.zeros_like(nrm)
        hint[np.arange(len(nrm)), axis] = 1.0
    else:
        hint = as_array("tangent_hints", tangent_hints, (len(nrm), 3))
    t = hint - np.sum(hint * nrm, axis=1, keepdims=True) * nrm
    t_len = np.linalg.norm(t, axis=1)
    if np.any(t_len < 1e-9 * np.maximum(np.linalg.norm(hint, axis=1), _MIN_NORM)):
        bad = np.nonzero(t_len < 1e-9 * np.maximum(np.linalg.norm(hint, axis=1), _MIN_NORM))[0]
        raise ValueError(f"tangent_hints must not be parallel to the normals (contacts {bad.tolist()})")
    t /= t_len[:, None]
    o = np.cross(nrm, t)
    return np.stack([nrm, t, o], axis=1)


def check_frames(frames: np.ndarray, n_contacts: int | None = None, tol: float = 1e-6) -> np.ndarray:
    """Validate (n, 3, 3) contact frames: orthonormal rows, right-handed. Returns them as floats."""
    fr = as_array("frames", frames, (n_contacts, 3, 3))
    gram = np.einsum("nij,nkj->nik", fr, fr)
    err = np.abs(gram - np.eye(3)).max(axis=(1, 2)) if len(fr) else np.zeros(0)
    if np.any(err > tol):
        raise ValueError(f"frames must have orthonormal rows; orthonormality errors {err.tolist()} exceed {tol}")
    det = np.linalg.det(fr) if len(fr) else np.zeros(0)
    if np.any(det < 0):
        raise ValueError(f"frames must be right-handed (det +1), got determinants {det.tolist()}")
    return fr
