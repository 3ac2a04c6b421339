"""Closing a hand onto an object: where along a closing path each finger first touches it.

Used to start tasks from a settled grasp (HoldForce, the in-hand tasks). It asks MuJoCo's
own collision detection, so it works for any hand, object and contact geometry.
"""

from __future__ import annotations

import mujoco
import numpy as np

from dexgym.scene import Scene


def _finger_touches(scene: Scene, data: mujoco.MjData, finger: int) -> tuple[bool, bool]:
    """(touches, tip_first): does any geom of ``finger`` penetrate the object now?"""
    mujoco.mj_kinematics(scene.model, data)
    mujoco.mj_collision(scene.model, data)
    n = data.ncon
    if n == 0:
        return False, False
    geom = data.contact.geom[:n]
    dist = data.contact.dist[:n]
    obj = scene.object_geom
    other = np.where(geom[:, 0] == obj, geom[:, 1], geom[:, 0])
    hit = ((geom[:, 0] == obj) | (geom[:, 1] == obj)) & (scene.geom_finger[other] == finger) & (dist < 0)
    if not hit.any():
        return False, False
    return True, bool(scene.geom_is_tip[other[hit]].all())


def first_contact_pose(
    scene: Scene,
    qpos_world: np.ndarray,
    q_open: np.ndarray,
    q_close: np.ndarray,
    tol: float = 1e-3,
    n_samples: int = 40,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per finger, the first configuration on the straight joint path open -> close that touches.

    Args:
        scene: the compiled scene.
        qpos_world: a full qpos holding the object's pose (the hand part is overwritten).
        q_open, q_close: hand joint vectors (rad) bounding each finger's closing path.
        tol: bisection tolerance on the path parameter s in [0, 1].
        n_samples: samples along the path before bisecting (the path may pass the object).

    Returns:
        ``(q_contact, s, tip_first)``: the hand joint vector with every finger at its first
        contact (fingers that never touch stay at ``q_close``'s end, ``s = 1``), the path
        parameter per finger, and whether the fingertip sphere made that first contact.
    """
    data = mujoco.MjData(scene.model)
    data.qpos[:] = qpos_world
    jq = scene.joint_qpos
    slices = scene.hand.finger_joint_slices()
    q_open = np.asarray(q_open, dtype=float)
    q_close = np.asarray(q_close, dtype=float)
    q_contact = q_open.copy()
    s_out = np.ones(len(slices))
    tip_first = np.zeros(len(slices), dtype=bool)
    samples = np.linspace(0.0, 1.0, n_samples + 1)
    for k, sl in enumerate(slices):
        q = q_open.copy()

        def touches(s: float, q: np.ndarray = q, sl: slice = sl, k: int = k) -> tuple[bool, bool]:
            q[sl] = q_open[sl] + s * (q_close[sl] - q_open[sl])
            data.qpos[jq] = q
            return _finger_touches(scene, data, k)

        # March along the path (a closed fist may pass the object: the end need not touch) ...
        first = next((i for i, s in enumerate(samples) if touches(s)[0]), None)
        if first is None:
            q_contact[sl] = q_close[sl]
            continue
        if first == 0:  # already touching when open
            s_out[k], tip_first[k] = 0.0, touches(0.0)[1]
            continue
        # ... then bisect between the last free and the first touching sample.
        lo, hi = samples[first - 1], samples[first]
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            if touches(mid)[0]:
                hi = mid
            else:
                lo = mid
        tip_first[k] = touches(hi)[1]
        q_contact[sl] = q_open[sl] + lo * (q_close[sl] - q_open[sl])
        s_out[k] = lo
    return q_contact, s_out, tip_first
