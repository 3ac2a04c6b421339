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
  points out of the palmar (gripping) side and +z along the distal phalanx.
* A joint may be *coupled*: ``q = ratio * q_leader`` (the DLR/HIT II distal joint follows
  the middle joint 1:1, seed 002 appendix A). Coupled joints are not actuated.
* A hand may instead be *tendon-driven* (seed 001): :class:`TendonSpec` tendons run over pulleys on
  a finger's joints (``l = H_c theta``, eq. 4), and an actuator with ``tendons`` pulls several of them
  through a pulley differential (equal tension in every branch). Such joints are positioned by no
  actuator (their rows of :meth:`HandModel.coupling_matrix` are zero): their torsional springs,
  the tendon tension and the contacts set them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from dexgym.transforms import homogeneous, rot_x, rot_z

Matrix4 = tuple[tuple[float, float, float, float], ...]


@dataclass(frozen=True)
class DHRow:
    """One modified Denavit-Hartenberg row: ``Rx(alpha) Tx(a) Rz(theta) Tz(d)``.

    Attributes:
        alpha_rad: twist about the previous x axis (alpha_{i-1}).
        a_m: distance along the previous x axis (a_{i-1}).
        d_m: offset along the new z axis (d_i).
        theta_rad: constant rotation about the new z axis (the joint offset for a joint row).
    """

    alpha_rad: float = 0.0
    a_m: float = 0.0
    d_m: float = 0.0
    theta_rad: float = 0.0

    def matrix(self, q_rad: float = 0.0) -> np.ndarray:
        """4x4 transform of the row at joint angle ``q_rad`` (added to ``theta_rad``)."""
        t = homogeneous(rot_x(self.alpha_rad), np.array([self.a_m, 0.0, 0.0]))
        t = t @ homogeneous(rot_z(self.theta_rad + q_rad))
        return t @ homogeneous(translation_m=np.array([0.0, 0.0, self.d_m]))


@dataclass(frozen=True)
class JointSpec:
    """A revolute joint of a finger.

    Attributes:
        name: short name, unique within the finger (the MuJoCo name is ``<finger>_<name>``).
        dh: the joint's modified DH row (``theta_rad`` is the angle offset at q = 0).
        range_rad: (lower, upper) mechanical limits of q.
        damping_nms: viscous joint damping (N m s / rad).
        armature_kgm2: reflected rotor inertia (kg m^2).
        frictionloss_nm: dry joint friction (N m).
        stiffness_nm: torsional spring stiffness (N m / rad) about ``springref_rad``.
        springref_rad: spring rest angle.
        coupled_to: name of the leading joint in the same finger, or None.
        coupling_ratio: q = coupling_ratio * q_leader for a coupled joint.
    """

    name: str
    dh: DHRow
    range_rad: tuple[float, float]
    damping_nms: float = 0.02
    armature_kgm2: float = 1e-3
    frictionloss_nm: float = 0.0
    stiffness_nm: float = 0.0
    springref_rad: float = 0.0
    coupled_to: str | None = None
    coupling_ratio: float = 1.0

    def __post_init__(self) -> None:
        lo, hi = self.range_rad
        if not lo < hi:
            raise ValueError(f"joint {self.name!r}: range_rad must satisfy lower < upper, got {self.range_rad}")


@dataclass(frozen=True)
class PadSpec:
    """Layout of a tactile pad on a spherical fingertip.

    The taxels form a ``rows x cols`` grid in the pad's chart: arc-length coordinates
    (u, v) in metres on the fingertip sphere, u along ``row_axis_tip`` (from the first row
    to the last), v along ``normal x row_axis``. The chart is the azimuthal-equidistant
    projection about ``normal_tip``, so a taxel's (u, v) is its geodesic offset from the
    pad centre. Default: the 4x4 Tekscan array of seed 003 (section 9.4.3).

    Attributes:
        rows, cols: taxel counts.
        pitch_m: centre-to-centre spacing of taxels, both directions (m).
        normal_tip: unit direction (fingertip frame) of the pad centre.
        row_axis_tip: tangent direction (fingertip frame) along which the row index grows.
        skin_sigma_m: standard deviation (m) of the elastomer skin's load spreading;
            a point load is read as a Gaussian pressure of this width.
        measures_tangential: the fingertip also senses the tangential (shear) contact force
            (seed 001's second FlexiForce sensor); the environments then observe ``tactile_tangential``.
    """

    rows: int = 4
    cols: int = 4
    pitch_m: float = 0.004
    normal_tip: tuple[float, float, float] = (1.0, 0.0, 0.0)
    row_axis_tip: tuple[float, float, float] = (0.0, 0.0, 1.0)
    skin_sigma_m: float = 0.0012
    measures_tangential: bool = False

    def __post_init__(self) -> None:
        for key in ("rows", "cols"):
            value = getattr(self, key)
            if not (isinstance(value, int | np.integer) and value >= 1):
                raise ValueError(f"PadSpec.{key} must be a positive integer, got {value!r}")
        for key in ("pitch_m", "skin_sigma_m"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"PadSpec.{key} must be a positive length in metres, got {value!r}")
        n = np.asarray(self.normal_tip, dtype=float)
        r = np.asarray(self.row_axis_tip, dtype=float)
        if abs(np.linalg.norm(n) - 1) > 1e-6 or abs(np.linalg.norm(r) - 1) > 1e-6 or abs(n @ r) > 1e-6:
            raise ValueError("PadSpec.normal_tip and row_axis_tip must be orthonormal unit vectors")

    @property
    def n_taxels(self) -> int:
        return self.rows * self.cols


@dataclass(frozen=True)
class FingerSpec:
    """A finger: a fixed base transform, a chain of joints and a fixed tip chain.

    Attributes:
        name: finger name (``thumb``, ``index``, ...).
        base: 4x4 transform palm -> finger base frame (nested tuples, metres).
        joints: the joint rows from base to tip.
        tip: fixed DH rows from the last joint frame to the fingertip frame.
        tip_radius_m: radius of the fingertip sphere (m).
        link_radius_m: radius of the phalanx capsules (m).
        pad: tactile pad on the fingertip, or None.
    """

    name: str
    base: Matrix4
    joints: tuple[JointSpec, ...]
    tip: tuple[DHRow, ...]
    tip_radius_m: float = 0.010
    link_radius_m: float = 0.009
    pad: PadSpec | None = field(default_factory=PadSpec)

    def __post_init__(self) -> None:
        names = [j.name for j in self.joints]
        if len(set(names)) != len(names):
            raise ValueError(f"finger {self.name!r}: duplicate joint names {names}")
        for j in self.joints:
            if j.coupled_to is not None and j.coupled_to not in names:
                raise ValueError(f"finger {self.name!r}: joint {j.name!r} coupled to unknown joint {j.coupled_to!r}")

    @property
    def base_matrix(self) -> np.ndarray:
        return np.asarray(self.base, dtype=float)

    def joint_name(self, joint: JointSpec | str) -> str:
        """Global (MuJoCo) name of one of this finger's joints."""
        return f"{self.name}_{joint if isinstance(joint, str) else joint.name}"


@dataclass(frozen=True)
class TendonSpec:
    """A tendon routed over pulleys on one finger's joints (seed 001, eqs. 3-4).

    Its displacement is linear in the joint angles, ``l = H_c theta`` (eq. 4, tendon friction and
    elasticity neglected): closing joint j by dq takes up ``r_j dq`` of tendon, and a tension F_t puts
    ``r_j F_t`` on the joint (``tau = H_c^T F_t``, eq. 3). Built as a MuJoCo fixed tendon
    ``tendon_<name>`` (its ``ten_length`` is l).

    Attributes:
        name: tendon name, unique in the hand.
        joints: ``(global joint name, pulley radius r_j in m)`` pairs: the row of H_c.
        frictionloss_n: dry friction of the tendon over its pulleys (N), 0 as in eq. 4.
    """

    name: str
    joints: tuple[tuple[str, float], ...]
    frictionloss_n: float = 0.0

    def __post_init__(self) -> None:
        if not self.joints:
            raise ValueError(f"tendon {self.name!r}: joints must name at least one (joint, pulley radius) pair")
        for joint, radius in self.joints:
            if not (np.isfinite(radius) and radius != 0):
                raise ValueError(
                    f"tendon {self.name!r}: pulley radius of {joint!r} must be finite and non-zero, got {radius!r}"
                )
        if not (np.isfinite(self.frictionloss_n) and self.frictionloss_n >= 0):
            raise ValueError(f"tendon {self.name!r}: frictionloss_n must be non-negative, got {self.frictionloss_n!r}")


@dataclass(frozen=True)
class ActuatorSpec:
    """A motor driving one joint, or pulling tendons.

    Attributes:
        joint: global joint name (``<finger>_<joint>``) of a joint actuator; ``""`` for a tendon actuator.
        torque_limit_nm: peak motor torque (N m); the torque-mode action range and the
            position servo's force limit.
        kp_nm_per_rad: position-servo stiffness (N m / rad) in position mode.
        dampratio: position-servo damping ratio in position mode.
        tendons: names of :class:`TendonSpec` tendons this actuator pulls (instead of a joint) through a
            pulley differential: every branch carries the same tension, and the actuator's transmission
            is the mean branch displacement ``x = (1/n) sum_i l_i`` (the travel of the pulley block,
            e.g. the nut of a power screw, seed 001 section 4.1).
        gear: transmission ratio: actuator length = ``gear * x`` and the force along the transmission
            = ``gear *`` actuator force (a power screw of lead p: ``gear = 2 pi / p``, so the actuator
            length is the screw angle and its force the screw torque T, seed 001 eq. 5).
        pull_only: the actuator can only pull (a tendon): torque mode spans ``[0, torque_limit_nm]`` and
            the position servo's force is limited to ``[0, torque_limit_nm]``.
    """

    joint: str
    torque_limit_nm: float
    kp_nm_per_rad: float = 4.0
    dampratio: float = 1.0
    tendons: tuple[str, ...] = ()
    gear: float = 1.0
    pull_only: bool = False

    def __post_init__(self) -> None:
        if bool(self.joint) == bool(self.tendons):
            raise ValueError(
                f"actuator {self.joint or self.tendons!r}: give either joint (a joint actuator) or tendons "
                f"(a tendon actuator, with joint=''), not both or neither"
            )
        if not (np.isfinite(self.gear) and self.gear > 0):
            raise ValueError(f"actuator {self.name!r}: gear must be positive, got {self.gear!r}")

    @property
    def name(self) -> str:
        """The actuator's name stem (the MuJoCo actuator is ``act_<name>``)."""
        return self.joint if self.joint else "drive_" + "_".join(self.tendons)


@dataclass(frozen=True)
class BoxGeom:
    """A box geom of the palm, in the palm frame (m)."""

    half_size_m: tuple[float, float, float]
    pos_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class InHandStart:
    """Where a hand holds an object for in-hand manipulation (the in-hand tasks' reference grasp).

    The reference grasp is the seed-002 grasp NLP's optimum with every kinematic inequality a margin inside its
    bound (:meth:`dexgym.planner.NLPOptions.with_margins`) at this object pose: the grasp of the pose with the
    most room to move (found by ``benchmarks/in_hand_workspace.py``, which maximises the smallest joint margin).

    Attributes:
        fingers: the fingers that hold the object (the others are parked); all the hand's if empty.
        object_offset_m: the object centre relative to the hand's ``grasp_centre_m`` (palm frame, m).
        object_angles_rad: the object's rotation from its nominal orientation, as the planner's pose angles
            (about the palm x, y, z axes, :mod:`dexgym.planner.pose`), rad.
        parked_pose_rad: joint angles of the parked fingers (global joint name -> rad; others: open pose).
        joint_margin_rad: the reference grasp's least joint margin (its joints this far inside their limits).
    """

    fingers: tuple[str, ...] = ()
    object_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    object_angles_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    parked_pose_rad: dict[str, float] = field(default_factory=dict)
    joint_margin_rad: float = 0.0

    def __post_init__(self) -> None:
        for key in ("object_offset_m", "object_angles_rad"):
            value = getattr(self, key)
            if np.shape(value) != (3,) or not np.all(np.isfinite(value)):
                raise ValueError(f"InHandStart.{key}={value!r} must be 3 finite numbers")
        if not (np.isfinite(self.joint_margin_rad) and self.joint_margin_rad >= 0):
            raise ValueError(f"InHandStart.joint_margin_rad={self.joint_margin_rad!r} must be a non-negative angle")


@dataclass(frozen=True)
class HandModel:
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
        return [f.joint_name(j) for f in self.fingers for j in f.joints]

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

    def coupling_matrix(self) -> np.ndarray:
        """``C`` (n_joints x n_actuators) with q = C theta for actuated coordinates theta.

        Column k is actuator k's joint plus every joint coupled to it (with its ratio).
        The actuated torque that balances joint torques tau is ``C.T @ tau`` (virtual work).
        A tendon actuator positions no joint rigidly: its column is zero (its transmission is
        :meth:`drive_matrix`, the tendons' :meth:`tendon_matrix`).
        """
        names = self.joint_names
        c = np.zeros((len(names), self.n_actuators))
        act_index = {a.joint: k for k, a in enumerate(self.actuators) if a.joint}
        for f in self.fingers:
            for j in f.joints:
                row = names.index(f.joint_name(j))
                if j.coupled_to is None:
                    if f.joint_name(j) in act_index:
                        c[row, act_index[f.joint_name(j)]] = 1.0
                else:
                    lead = f.joint_name(j.coupled_to)
                    c[row, act_index[lead]] = j.coupling_ratio
        return c

    @property
    def actuated_ranges(self) -> np.ndarray:
        """(n_actuators, 2) limits of the actuated coordinates (rad), coupled limits included.

        For a tendon actuator: its actuator length (``gear * x``, e.g. the screw angle) from the open
        pose (every tendon just taut) to the joints' closing limits plus the servo's stretch at peak torque.
        """
        names = self.joint_names
        c = self.coupling_matrix()
        ranges = self.joint_ranges
        out = np.empty((self.n_actuators, 2))
        drive = self.drive_matrix()
        for k, act in enumerate(self.actuators):
            if act.tendons:
                # gear * [x at the open pose (tendons just taut), x with every joint closed to its limit
                # plus the position servo's stretch at peak torque]
                x_open = drive[k] @ self._passive_pose(self.open_pose_rad)
                x_max = float(np.maximum(drive[k] * ranges[:, 0], drive[k] * ranges[:, 1]).sum())
                out[k] = act.gear * x_open, act.gear * x_max + act.torque_limit_nm / act.kp_nm_per_rad
                continue
            lo, hi = ranges[names.index(act.joint)]
            for row in np.nonzero(c[:, k])[0]:
                ratio = c[row, k]
                r_lo, r_hi = sorted((ranges[row, 0] / ratio, ranges[row, 1] / ratio))
                lo, hi = max(lo, r_lo), min(hi, r_hi)
            out[k] = lo, hi
        return out

    @property
    def actuator_fingers(self) -> np.ndarray:
        """(n_actuators,) index of the finger each actuator drives (-1: a tendon actuator, several fingers)."""
        owner = {f.joint_name(j): i for i, f in enumerate(self.fingers) for j in f.joints}
        return np.array([owner[a.joint] if a.joint else -1 for a in self.actuators], dtype=int)

    @property
    def torque_limits(self) -> np.ndarray:
        return np.array([a.torque_limit_nm for a in self.actuators], dtype=float)

    def pose_vector(self, pose: dict[str, float]) -> np.ndarray:
        """Full joint vector from a pose dict (actuated joints; coupled joints follow).

        Joints no actuator positions (tendon-driven ones) take the pose's value, else their spring's rest angle.
        """
        ranges = self.actuated_ranges
        theta = np.array(
            [
                np.clip(pose.get(a.joint, 0.5 * (lo + hi)), lo, hi)
                for a, (lo, hi) in zip(self.actuators, ranges, strict=True)
            ]
        )
        c = self.coupling_matrix()
        q = c @ theta
        passive = ~np.any(c != 0, axis=1)
        if passive.any():
            q[passive] = self._passive_pose(pose)[passive]
        return q

    def _passive_pose(self, pose: dict[str, float]) -> np.ndarray:
        """Joint vector of a pose dict where every joint takes its own value or its spring's rest angle."""
        return np.array(
            [np.clip(pose.get(f.joint_name(j), j.springref_rad), *j.range_rad) for f in self.fingers for j in f.joints]
        )

    # -- tendons ------------------------------------------------------------------------
    def tendon(self, name: str) -> TendonSpec:
        for t in self.tendons:
            if t.name == name:
                return t
        raise KeyError(name)

    def tendon_matrix(self) -> np.ndarray:
        """``H`` (n_tendons x n_joints): tendon displacements ``l = H q`` (seed 001, eq. 4, one row per tendon).

        A tension vector F_t puts the joint torques ``H.T @ F_t`` on the fingers (eq. 3).
        """
        names = self.joint_names
        h = np.zeros((len(self.tendons), len(names)))
        for i, t in enumerate(self.tendons):
            for joint, radius in t.joints:
                h[i, names.index(joint)] += radius
        return h

    def drive_matrix(self) -> np.ndarray:
        """``D`` (n_actuators x n_joints): transmission displacement ``x = D q`` of each tendon actuator.

        A tendon actuator pulls its n tendons through a differential: ``x`` is the mean of their
        displacements, and a transmission force F_a puts ``F_a / n`` on every branch, so the joint
        torques are ``D.T @ F_a``. Rows of joint actuators are zero.
        """
        h = self.tendon_matrix()
        index = {t.name: i for i, t in enumerate(self.tendons)}
        d = np.zeros((self.n_actuators, self.n_joints))
        for k, act in enumerate(self.actuators):
            for t in act.tendons:
                d[k] += h[index[t]] / len(act.tendons)
        return d

    @property
    def tendon_actuators(self) -> np.ndarray:
        """Indices of the actuators that pull tendons."""
        return np.array([k for k, a in enumerate(self.actuators) if a.tendons], dtype=int)

    @property
    def open_pose(self) -> np.ndarray:
        return self.pose_vector(self.open_pose_rad)

    @property
    def close_pose(self) -> np.ndarray:
        return self.pose_vector(self.close_pose_rad)

    @property
    def pads(self) -> list[PadSpec | None]:
        return [f.pad for f in self.fingers]
