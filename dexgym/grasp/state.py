"""Grasp mechanics of a simulated instant: G, frames and hand Jacobians from a :class:`~dexgym.scene.ContactSet`.

The thin adapter between the environments and the pure functions: it reads the contacts the solver
reports (positions, frames with rows (normal into the object, t1, t2), forces on the object in those
frames) and assembles the matrices of seed 002 (eqs. 2.6, 2.10, 2.16).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dexgym.grasp._checks import as_array, friction_coefficients
from dexgym.grasp.frames import check_frames
from dexgym.grasp.jacobians import mujoco_point_jacobians
from dexgym.grasp.matrices import contact_hand_jacobian, grasp_matrix
from dexgym.scene import ContactSet, Scene


@dataclass(frozen=True)
class GraspState:
    """Contacts and grasp matrix of one instant.

    Attributes:
        points: (n, 3) contact points (world, m).
        frames: (n, 3, 3) contact frames, rows (normal into the object, t1, t2), world.
        forces: (n, 3) contact forces on the object in the contact frames (N), as the solver reports them.
        mu: (n,) friction coefficients.
        fingers: (n,) finger index per contact (-1: palm); ``is_tip`` (n,) fingertip contacts.
        reference: (3,) reference point of the wrenches (world, m), e.g. the object's centre of mass.
        G: (6, 3n) hard-finger grasp matrix about ``reference``.
    """

    points: np.ndarray
    frames: np.ndarray
    forces: np.ndarray
    mu: np.ndarray
    fingers: np.ndarray
    is_tip: np.ndarray
    reference: np.ndarray
    G: np.ndarray

    @property
    def n_contacts(self) -> int:
        return len(self.points)

    @property
    def lever_arm_m(self) -> float:
        """Largest distance of a contact from the reference point (m); 0 without contacts."""
        return float(np.linalg.norm(self.points - self.reference, axis=1).max(initial=0.0))


def grasp_state_from_contacts(
    contacts: ContactSet,
    object_com: np.ndarray,
    mu: float | np.ndarray,
    tips_only: bool = False,
    validate_frames: bool = False,
) -> GraspState:
    """Assemble :class:`GraspState` (frames, G) from the solver's contacts (seed 002, eqs. 2.6, 2.16).

    Args:
        contacts: ``env.unwrapped.contacts``.
        object_com: (3,) the object's centre of mass (world, m): the wrench reference point
            (``data.xipos[scene.object_body]``).
        mu: friction coefficient(s), scalar or one per contact *of ``contacts``* (before ``tips_only``).
        tips_only: keep only fingertip contacts (the hard-finger model of the seeds).
        validate_frames: check the frames are orthonormal and right-handed (costs ~10 us).
    """
    p = as_array("object_com", object_com, (3,))
    mu_all = friction_coefficients(mu, contacts.n)
    keep = contacts.is_tip if tips_only else slice(None)
    frames = contacts.frame[keep]
    if validate_frames:
        frames = check_frames(frames)
    points = contacts.pos[keep]
    return GraspState(
        points=points,
        frames=frames,
        forces=contacts.force[keep],
        mu=mu_all[keep],
        fingers=contacts.finger[keep],
        is_tip=contacts.is_tip[keep],
        reference=p,
        G=grasp_matrix(points, frames, p),
    )


def _match_points(data: mujoco.MjData, points: np.ndarray) -> np.ndarray:
    """Index into ``data.contact`` of the solver contact at each of ``points`` (exact positions)."""
    pos = data.contact.pos[: data.ncon]
    out = np.empty(len(points), dtype=int)
    for i, p in enumerate(points):
        k = np.nonzero(np.all(np.abs(pos - p) < 1e-12, axis=1))[0]
        if k.size == 0:
            raise ValueError(f"contact {i} at {p.tolist()} is not among data.contact")
        out[i] = k[0]
    return out


def solver_contact_indices(scene: Scene, data: mujoco.MjData, state: GraspState) -> np.ndarray:
    """Index into ``data.contact`` of each contact of ``state`` (matched by position; ``ContactSet`` keeps none)."""
    return _match_points(data, state.points)


def contact_bodies(scene: Scene, data: mujoco.MjData, state: GraspState) -> np.ndarray:
    """Body id of the hand link carrying each contact of ``state``.

    Fingertip contacts use ``scene.tip_body``; other contacts are matched to the solver's contacts
    in ``data.contact`` by position.
    """
    out = np.empty(state.n_contacts, dtype=int)
    tip = state.is_tip & (state.fingers >= 0)
    out[tip] = scene.tip_body[state.fingers[tip]]
    others = np.nonzero(~tip)[0]
    for i, k in zip(others, _match_points(data, state.points[others]), strict=True):
        g1, g2 = data.contact.geom[k]
        out[i] = scene.model.geom_bodyid[g2 if g1 == scene.object_geom else g1]
    return out


def solver_friction(scene: Scene, data: mujoco.MjData, state: GraspState) -> np.ndarray:
    """The sliding friction coefficient MuJoCo applies at each contact of ``state`` (``data.contact.friction[:, 0]``).

    MuJoCo combines the two geoms' coefficients (by default the larger one wins), so this can differ
    from the object's own ``friction``; pass it as ``mu`` to compare the solver's forces with their cone.
    """
    return data.contact.friction[solver_contact_indices(scene, data, state), 0].copy()


def hand_jacobian(
    scene: Scene,
    data: mujoco.MjData,
    state: GraspState,
    actuated: bool = True,
    bodies: np.ndarray | None = None,
) -> np.ndarray:
    """Hard-finger hand Jacobian in the contact frames from MuJoCo (seed 002, eq. 2.10, ``H J~``).

    Args:
        scene, data: the environment's scene and data (kinematics of the current state).
        state: the contacts.
        actuated: map through the coupling matrix to actuated coordinates (``J C``, columns =
            actuators, the coordinates ``scene.torque_limits`` refer to); else hand joints.
        bodies: body id per contact (default :func:`contact_bodies`).

    Returns:
        (3n, n_actuators) or (3n, n_joints).
    """
    body_ids = contact_bodies(scene, data, state) if bodies is None else bodies
    jacp, _ = mujoco_point_jacobians(scene.model, data, state.points, body_ids, scene.joint_dof)
    return contact_hand_jacobian(jacp, state.frames, coupling=scene.coupling if actuated else None)
