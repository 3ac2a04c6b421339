"""Jacobians of contact points on the hand links, from MuJoCo and from :class:`~dexgym.kinematics.HandKinematics`.

Both return world-frame point Jacobians ``(jacp, jacr)``, each (n, 3, n_q): row block i is the
translational (rotational) velocity of contact point i, taken as a point fixed to the hand link it
touches, per unit joint velocity. Columns are the hand's joints in
:attr:`dexgym.hands.model.HandModel.joint_names` order (coupled joints included). Express them in
the contact frames, and optionally in actuated coordinates, with
:func:`dexgym.grasp.matrices.contact_hand_jacobian` (seed 002, eq. 2.10).
"""

from __future__ import annotations

import mujoco
import numpy as np

from dexgym.grasp._checks import as_array
from dexgym.kinematics import HandKinematics, point_jacobian


def mujoco_point_jacobians(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    points: np.ndarray,
    bodies: np.ndarray,
    dofs: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Point Jacobians from ``mujoco.mj_jac`` at world points on given bodies.

    ``data`` must hold the kinematics of the current ``qpos`` (after ``mj_forward`` or a step).

    Args:
        model, data: the MuJoCo model and data.
        points: (n, 3) world points (m), each treated as fixed to its body.
        bodies: (n,) body ids carrying the points (e.g. ``scene.tip_body[finger]`` for fingertips).
        dofs: (n_q,) dof addresses of the hand joints (``scene.joint_dof``), the column order.

    Returns:
        ``(jacp, jacr)``, each (n, 3, n_q).
    """
    pts = as_array("points", points, (None, 3))
    body_ids = np.asarray(bodies, dtype=int).reshape(-1)
    if body_ids.shape != (len(pts),) or np.any((body_ids < 0) | (body_ids >= model.nbody)):
        raise ValueError(f"bodies must be {len(pts)} body ids in [0, {model.nbody}), got {np.asarray(bodies).tolist()}")
    dof_ids = np.asarray(dofs, dtype=int).reshape(-1)
    if np.any((dof_ids < 0) | (dof_ids >= model.nv)):
        raise ValueError(f"dofs must be dof addresses in [0, {model.nv}), got {dof_ids.tolist()}")
    jp_full, jr_full = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    jacp = np.zeros((len(pts), 3, len(dof_ids)))
    jacr = np.zeros((len(pts), 3, len(dof_ids)))
    for i, (p, b) in enumerate(zip(pts, body_ids, strict=True)):
        mujoco.mj_jac(model, data, jp_full, jr_full, p, int(b))
        jacp[i] = jp_full[:, dof_ids]
        jacr[i] = jr_full[:, dof_ids]
    return jacp, jacr


def kinematic_point_jacobians(
    kin: HandKinematics,
    q: np.ndarray,
    points: np.ndarray,
    fingers: np.ndarray,
    links: np.ndarray | None = None,
    palm_pose: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Point Jacobians from the hand's DH rows (numpy), for points on any link of a finger.

    Args:
        kin: the hand's kinematics.
        q: (n_joints,) hand joint vector (rad), coupled joints included.
        points: (n, 3) world points (m).
        fingers: (n,) finger index of each point.
        links: (n,) index of the link within its finger: link ``k`` is the body moved by the
            finger's joint ``k`` (``-1`` or omitted: the distal link, which carries the fingertip).
        palm_pose: 4x4 world <- palm transform (default identity).

    Returns:
        ``(jacp, jacr)``, each (n, 3, n_joints). A point on link ``k`` only moves with joints
        ``0..k`` of its finger.
    """
    pts = as_array("points", points, (None, 3))
    n = len(pts)
    finger_ids = np.asarray(fingers, dtype=int).reshape(-1)
    n_fingers = len(kin.hand.fingers)
    if finger_ids.shape != (n,) or np.any((finger_ids < 0) | (finger_ids >= n_fingers)):
        raise ValueError(f"fingers must be {n} finger indices in [0, {n_fingers}), got {np.asarray(fingers).tolist()}")
    link_ids = np.full(n, -1, dtype=int) if links is None else np.asarray(links, dtype=int).reshape(-1)
    if link_ids.shape != (n,):
        raise ValueError(f"links must have shape ({n},), got {link_ids.shape}")
    frames = kin.finger_frames(q, palm_pose)
    jacp = np.zeros((n, 3, kin.n_joints))
    jacr = np.zeros((n, 3, kin.n_joints))
    for i in range(n):
        f = finger_ids[i]
        n_j = len(kin.hand.fingers[f].joints)
        k = n_j - 1 if link_ids[i] < 0 else int(link_ids[i])
        if k >= n_j:
            raise ValueError(f"links[{i}]={link_ids[i]} is not a link of finger {f} (it has {n_j} joints)")
        sl = kin.slices[f]
        # point_jacobian uses every frame but the last as a joint frame: pass joints 0..k and a dummy end.
        jp, jr = point_jacobian([*frames[f][: k + 1], frames[f][-1]], pts[i])
        jacp[i, :, sl.start : sl.start + k + 1] = jp
        jacr[i, :, sl.start : sl.start + k + 1] = jr
    return jacp, jacr


def link_of_body(model: mujoco.MjModel, kin: HandKinematics, body: int) -> tuple[int, int]:
    """``(finger, link)`` of a hand body built by :mod:`dexgym.hands.builder` (body ``<finger>_<joint>``).

    Raises:
        ValueError: if ``body`` is not a finger link of ``kin.hand``.
    """
    name = model.body(int(body)).name
    for f, finger in enumerate(kin.hand.fingers):
        for k, joint in enumerate(finger.joints):
            if finger.joint_name(joint) == name:
                return f, k
    raise ValueError(f"body={body} ({name!r}) is not a finger link of hand {kin.hand.name!r}")
