"""Tactile frames as LeRobot-proposal point sets ``[dx, dy, dz, Fx, Fy, Fz]`` per taxel."""

from __future__ import annotations

from typing import Any

import numpy as np


def tactile_point_sets(taxels: np.ndarray, metadata: dict[str, Any]) -> dict[str, np.ndarray]:
    """Per-fingertip point sets in the layout of LeRobot's tactile proposal (PR #4469).

    Args:
        taxels: (..., n_fingers, rows, cols) taxel normal forces (N), e.g. :func:`taxel_grid` of a
            dataset's ``observation.tactile.<finger>`` features.
        metadata: ``meta/dexgym.json`` of the dataset (its ``tactile`` and ``finger_names``).

    Returns:
        ``{"observation.tactile.<finger>": (..., rows*cols, 6)}``: each taxel's position in its
        fingertip frame (m) and its force vector (N) along the taxel's inward normal, i.e. the
        force the object exerts on the pad.
    """
    tac = metadata["tactile"]
    pos = np.asarray(tac["taxel_positions_tip_m"], dtype=float)  # (n_f, rows, cols, 3)
    nrm = np.asarray(tac["taxel_normals_tip"], dtype=float)
    taxels = np.asarray(taxels, dtype=float)
    out = {}
    for k, name in enumerate(metadata["finger_names"]):
        f = taxels[..., k, :, :].reshape(*taxels.shape[:-3], -1, 1)
        p = np.broadcast_to(pos[k].reshape(-1, 3), f.shape[:-1] + (3,))
        force = -f * nrm[k].reshape(-1, 3)  # pressure pushes into the pad
        out[f"observation.tactile.{name}"] = np.concatenate([p, force], axis=-1)
    return out


def taxel_grid(columns: dict[str, Any], metadata: dict[str, Any]) -> np.ndarray:
    """The (..., n_fingers, rows, cols) taxel array of a dataset's ``observation.tactile.<finger>`` features.

    Args:
        columns: the features (each (..., rows * cols)), e.g. one frame of ``LeRobotDataset`` or a batch.
        metadata: ``meta/dexgym.json`` of the dataset.
    """
    from dexgym.data.features import TACTILE_PREFIX

    fingers = metadata["observation_layout"]["fingers"]
    shape = metadata["observation_layout"]["shapes"]["tactile"]
    pads = [np.asarray(columns[TACTILE_PREFIX + f], dtype=float) for f in fingers]
    return np.stack([p.reshape(*p.shape[:-1], shape[1], shape[2]) for p in pads], axis=-3)
