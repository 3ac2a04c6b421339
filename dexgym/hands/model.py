"""A robot hand described as data.

A :class:`HandModel` is the single source of truth for a hand: the MuJoCo builder
(:mod:`dexgym.hands.builder`) and the kinematics (:mod:`dexgym.kinematics`, numpy and
CasADi) both read it, so the simulated hand and the hand the planners reason about are
the same hand.

Conventions
-----------
* Lengths in metres, angles in radians, masses in kilograms, torques in N m.
* Each finger is a serial chain. A joint is one row of the **modified Denavit-Hartenberg**
  convention (Craig): the transform from the previous frame to the joint's frame is
  ``Rx(alpha) Tx(a) Rz(theta_offset + q) Tz(d)``, and the joint rotates about the new z axis.
* The finger's ``base`` is a fixed 4x4 transform from the palm frame to the finger's
  base frame; ``tip`` is a chain of fixed rows (no joint) from the last joint frame to the
  *fingertip frame*, whose origin is the centre of the fingertip sphere and whose +x axis
  points out of the palmar (gripping) side and +z along the distal phalanx. (A hand without
  fingertip spheres, ``tip_radius_m = 0``, puts it where its pads are defined: the SDH2-like
  hand's pad frame.)
* Links are capsules from joint to joint unless a joint lists its own geoms
  (:class:`GeomSpec`); a fingertip part may ride on a spring (:class:`SprungTip`, a pad's rubber
  layer). The builder reads both (:mod:`dexgym.hands.builder`).
* A joint may be *coupled*: ``q = ratio * q_leader`` (the DLR/HIT II distal joint follows
  the middle joint 1:1, seed 002 appendix A). Coupled joints are not actuated. Couplings across
  fingers (the SDH2's mirrored axis 0) extend :attr:`HandModel.joint_couplings` and
  :meth:`HandModel.coupling_matrix` in a subclass (:class:`dexgym.sdh2.hand.SDH2Model`).
* A hand may instead be *tendon-driven* (seed 001): :class:`TendonSpec` tendons run over pulleys on
  a finger's joints (``l = H_c theta``, eq. 4), and an actuator with ``tendons`` pulls several of them
  through a pulley differential (equal tension in every branch). Such joints are positioned by no
  actuator (their rows of :meth:`HandModel.coupling_matrix` are zero): their torsional springs,
  the tendon tension and the contacts set them.

The parts (:class:`DHRow`, :class:`JointSpec`, :class:`FingerSpec`, :class:`PadSpec`, :class:`TendonSpec`,
:class:`ActuatorSpec`, :class:`BoxGeom`, :class:`InHandStart`, and the shaped links of :class:`GeomSpec`,
:class:`SprungTip`, :class:`MeshSpec`) are in :mod:`dexgym.hands.specs`; the
actuator-to-joint maps (coupling, tendon and drive matrices, actuated ranges, pose vectors) in the
:class:`~dexgym.hands.actuation.HandActuation` mixin. All are importable from here.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from dexgym.hands.actuation import HandActuation
from dexgym.hands.specs import (
    ActuatorSpec,
    BoxGeom,
    DHRow,
    FingerSpec,
    GeomSpec,
    InHandStart,
    JointSpec,
    Matrix4,
    MeshSpec,
    PadSpec,
    SprungTip,
    TendonSpec,
)

__all__ = [
    "ActuatorSpec",
    "BoxGeom",
    "DHRow",
    "FingerSpec",
    "GeomSpec",
    "HandActuation",
    "HandModel",
    "InHandStart",
    "JointSpec",
    "Matrix4",
    "MeshSpec",
    "PadSpec",
    "SprungTip",
    "TendonSpec",
]


@dataclass(frozen=True)
class HandModel(HandActuation):
    """A complete hand description.

    Attributes:
        name: registry name of the hand.
        fingers: the fingers, in observation order.
        actuators: one per actuated joint, in action order.
        palm: box geoms of the palm, in the palm frame.
        palm_mass_kg: mass of the palm body.
        link_density_kg_m3: density of phalanx and fingertip geoms.
        grasp_centre_m: nominal object centre for a grasp, in the palm frame (m).
        grasp_object_offset_m: where the Grasp and HoldForce tasks put the object's nominal centre
            relative to ``grasp_centre_m`` (palm frame, m): the spot where this hand's thumb best
            opposes its fingers (chosen by measuring force-closure margins at first contact).
        grasp_object_offsets_m: per-object overrides of ``grasp_object_offset_m`` (object name ->
            palm-frame offset, m), where one object is held better elsewhere (measured: see the library).
        grasp_preshape_offsets_rad: per-object changes of the preshape for the Grasp and HoldForce
            tasks (object name -> {joint name: angle (rad) added to both the open and the closing
            pose}), where one object is grasped better with the fingers placed otherwise (measured:
            see the library); :meth:`for_object` applies them.
        mount_rot: default mounting rotation world <- palm (3x3, rows), used by the
            environments: a palm-frame vector v points along ``mount_rot @ v`` in the world.
        open_pose_rad: preshape joint angles by global joint name (others: range midpoint
            clipped to the range); coupled joints follow their leader.
        close_pose_rad: fully closed joint angles by global joint name, used by the
            settle-grasp routine and experts as a closing direction.
        description: one line for docs.
        tendons: the tendons of a tendon-driven hand (pulled by actuators with ``tendons``).
        in_hand_starts: where the in-hand tasks hold each object (object name -> :class:`InHandStart`;
            :meth:`in_hand_start`): measured, see the library.
        palm_inertia_kgm2: the palm body's principal moments of inertia (kg m^2, all three).
        meshes: the meshes the hand's :class:`GeomSpec` geoms use.
        geom_friction: MuJoCo friction (sliding, torsional, rolling) of every hand geom; None: MuJoCo's default.
            A contact takes the larger of its two geoms' coefficients, so zeros leave the object's alone.
        rgba: the colour of the hand's geoms (a :class:`GeomSpec` may give its own).
    """

    name: str
    fingers: tuple[FingerSpec, ...]
    actuators: tuple[ActuatorSpec, ...]
    palm: tuple[BoxGeom, ...]
    palm_mass_kg: float = 0.5
    link_density_kg_m3: float = 1500.0
    grasp_centre_m: tuple[float, float, float] = (0.0, 0.0, 0.1)
    grasp_object_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    grasp_object_offsets_m: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    grasp_preshape_offsets_rad: dict[str, dict[str, float]] = field(default_factory=dict)
    mount_rot: tuple[tuple[float, float, float], ...] = ((1.0, 0, 0), (0, 1.0, 0), (0, 0, 1.0))
    open_pose_rad: dict[str, float] = field(default_factory=dict)
    close_pose_rad: dict[str, float] = field(default_factory=dict)
    description: str = ""
    tendons: tuple[TendonSpec, ...] = ()
    in_hand_starts: dict[str, InHandStart] = field(default_factory=dict)
    palm_inertia_kgm2: float = 1e-3
    meshes: tuple[MeshSpec, ...] = ()
    geom_friction: tuple[float, float, float] | None = None
    rgba: tuple[float, float, float, float] = (0.55, 0.58, 0.62, 1.0)

    def __post_init__(self) -> None:
        names = self.joint_names
        if len(set(names)) != len(names):
            raise ValueError(f"hand {self.name!r}: duplicate joint names")
        known = set(names)
        tendon_names = [t.name for t in self.tendons]
        if len(set(tendon_names)) != len(tendon_names):
            raise ValueError(f"hand {self.name!r}: duplicate tendon names {tendon_names}")
        for t in self.tendons:
            for joint, _ in t.joints:
                if joint not in known:
                    raise ValueError(f"hand {self.name!r}: tendon {t.name!r} runs over unknown joint {joint!r}")
                if self.joint(joint).coupled_to is not None:
                    raise ValueError(f"hand {self.name!r}: tendon {t.name!r} runs over coupled joint {joint!r}")
        for act in self.actuators:
            if act.tendons:
                unknown = [t for t in act.tendons if t not in tendon_names]
                if unknown:
                    raise ValueError(
                        f"hand {self.name!r}: actuator pulls unknown tendon(s) {unknown}; "
                        f"expected some of {tendon_names}"
                    )
                continue
            if act.joint not in known:
                raise ValueError(f"hand {self.name!r}: actuator on unknown joint {act.joint!r}")
            if self.joint(act.joint).coupled_to is not None:
                raise ValueError(f"hand {self.name!r}: actuator on coupled joint {act.joint!r}")
        for pose in (self.open_pose_rad, self.close_pose_rad):
            for key in pose:
                if key not in known:
                    raise ValueError(f"hand {self.name!r}: pose names unknown joint {key!r}")
        for key, off in self.grasp_object_offsets_m.items():
            if np.shape(off) != (3,) or not np.all(np.isfinite(off)):
                raise ValueError(f"hand {self.name!r}: grasp_object_offsets_m[{key!r}] = {off!r} is not a 3-vector (m)")
        for key, offsets in self.grasp_preshape_offsets_rad.items():
            for joint, angle in offsets.items():
                if joint not in known:
                    raise ValueError(
                        f"hand {self.name!r}: grasp_preshape_offsets_rad[{key!r}] names unknown joint {joint!r}"
                    )
                if self.joint(joint).coupled_to is not None:
                    raise ValueError(
                        f"hand {self.name!r}: grasp_preshape_offsets_rad[{key!r}] moves coupled joint {joint!r}"
                    )
                if not np.isfinite(angle):
                    raise ValueError(
                        f"hand {self.name!r}: grasp_preshape_offsets_rad[{key!r}][{joint!r}] = {angle!r} is not finite"
                    )
        fingers = set(self.finger_names)
        for key, start in self.in_hand_starts.items():
            if not set(start.fingers) <= fingers or len(set(start.fingers)) != len(start.fingers):
                raise ValueError(
                    f"hand {self.name!r}: in_hand_starts[{key!r}].fingers={start.fingers!r} must name distinct fingers "
                    f"of {self.finger_names}"
                )
            unknown = [j for j in start.parked_pose_rad if j not in known]
            if unknown:
                raise ValueError(f"hand {self.name!r}: in_hand_starts[{key!r}] parks unknown joint(s) {unknown}")
        meshes = {m.name for m in self.meshes}
        for f in self.fingers:
            geoms = [g for j in f.joints for g in (j.link_geoms or ())]
            geoms += list(f.sprung_tip.geoms) if f.sprung_tip is not None else []
            missing = sorted({g.mesh for g in geoms if g.mesh and g.mesh not in meshes})
            if missing:
                raise ValueError(
                    f"hand {self.name!r}: finger {f.name!r} uses unknown mesh(es) {missing}; the hand's meshes are "
                    f"{sorted(meshes)}"
                )

    def in_hand_start(self, object_name: str) -> InHandStart:
        """Where the in-hand tasks hold ``object_name`` (every finger at the grasp centre if not measured)."""
        return self.in_hand_starts.get(object_name, InHandStart())

    def for_object(self, object_name: str) -> HandModel:
        """This hand with ``object_name``'s preshape offsets built into its open and closing poses.

        The copy carries no further offsets (applying it twice changes nothing); a hand without
        offsets for the object is returned as it is.
        """
        offsets = self.grasp_preshape_offsets_rad.get(object_name)
        if not offsets:
            return self
        index = {n: i for i, n in enumerate(self.joint_names)}
        open_q, close_q = self.open_pose, self.close_pose
        open_pose = dict(self.open_pose_rad)
        close_pose = dict(self.close_pose_rad)
        for joint, angle in offsets.items():
            open_pose[joint] = float(open_q[index[joint]] + angle)
            close_pose[joint] = float(close_q[index[joint]] + angle)
        return replace(self, open_pose_rad=open_pose, close_pose_rad=close_pose, grasp_preshape_offsets_rad={})

    def sub_hand(self, finger_names: tuple[str, ...] | list[str]) -> HandModel:
        """This hand restricted to some of its fingers (in this hand's order), with their actuators and poses: the
        model a planner reasons about when only those fingers hold the object. Tendon hands have none."""
        unknown = [n for n in finger_names if n not in self.finger_names]
        if unknown or not finger_names:
            raise ValueError(f"finger_names={list(finger_names)!r} must name some of {self.finger_names}")
        if self.tendons:
            raise ValueError(f"hand {self.name!r} is tendon-driven: its fingers share motors and cannot be split")
        fingers = tuple(f for f in self.fingers if f.name in finger_names)
        joints = {f.joint_name(j) for f in fingers for j in f.joints}
        return replace(
            self,
            name=f"{self.name}[{','.join(f.name for f in fingers)}]",
            fingers=fingers,
            actuators=tuple(a for a in self.actuators if a.joint in joints),
            open_pose_rad={k: v for k, v in self.open_pose_rad.items() if k in joints},
            close_pose_rad={k: v for k, v in self.close_pose_rad.items() if k in joints},
            grasp_preshape_offsets_rad={},
            in_hand_starts={},
        )

    def object_offset_m(self, object_name: str) -> tuple[float, float, float]:
        """Where the Grasp/HoldForce tasks put ``object_name``'s centre relative to ``grasp_centre_m`` (palm, m)."""
        return tuple(self.grasp_object_offsets_m.get(object_name, self.grasp_object_offset_m))

    # -- joint bookkeeping --------------------------------------------------------------
    @property
    def joint_names(self) -> list[str]:
        """Global joint names, finger by finger, base to tip (the MuJoCo qpos order)."""
        return self._derived("joint_names", lambda: [f.joint_name(j) for f in self.fingers for j in f.joints])

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def n_actuators(self) -> int:
        return len(self.actuators)

    @property
    def finger_names(self) -> list[str]:
        return [f.name for f in self.fingers]

    def joint(self, global_name: str) -> JointSpec:
        for f in self.fingers:
            for j in f.joints:
                if f.joint_name(j) == global_name:
                    return j
        raise KeyError(global_name)

    @property
    def joint_couplings(self) -> list[tuple[str, str, float]]:
        """``(follower, leader, ratio)`` global joint names, ``q_follower = ratio * q_leader``: the couplings the
        builder makes joint equalities of (``couple_<follower>``)."""
        return [
            (f.joint_name(j), f.joint_name(j.coupled_to), j.coupling_ratio)
            for f in self.fingers
            for j in f.joints
            if j.coupled_to is not None
        ]

    def finger_joint_slices(self) -> list[slice]:
        """Index range of each finger's joints in the hand joint vector."""
        out, start = [], 0
        for f in self.fingers:
            out.append(slice(start, start + len(f.joints)))
            start += len(f.joints)
        return out

    @property
    def joint_ranges(self) -> np.ndarray:
        """(n_joints, 2) joint limits (rad)."""
        return np.array([f_j.range_rad for f in self.fingers for f_j in f.joints], dtype=float)

    @property
    def pads(self) -> list[PadSpec | None]:
        return [f.pad for f in self.fingers]
