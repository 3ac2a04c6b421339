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
"""

from __future__ import annotations

from dataclasses import dataclass, field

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
    """

    rows: int = 4
    cols: int = 4
    pitch_m: float = 0.004
    normal_tip: tuple[float, float, float] = (1.0, 0.0, 0.0)
    row_axis_tip: tuple[float, float, float] = (0.0, 0.0, 1.0)
    skin_sigma_m: float = 0.0012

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
class ActuatorSpec:
    """A motor driving one joint.

    Attributes:
        joint: global joint name (``<finger>_<joint>``).
        torque_limit_nm: peak motor torque (N m); the torque-mode action range and the
            position servo's force limit.
        kp_nm_per_rad: position-servo stiffness (N m / rad) in position mode.
        dampratio: position-servo damping ratio in position mode.
    """

    joint: str
    torque_limit_nm: float
    kp_nm_per_rad: float = 4.0
    dampratio: float = 1.0


@dataclass(frozen=True)
class BoxGeom:
    """A box geom of the palm, in the palm frame (m)."""

    half_size_m: tuple[float, float, float]
    pos_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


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
        mount_rot: default mounting rotation world <- palm (3x3, rows), used by the
            environments: a palm-frame vector v points along ``mount_rot @ v`` in the world.
        open_pose_rad: preshape joint angles by global joint name (others: range midpoint
            clipped to the range); coupled joints follow their leader.
        close_pose_rad: fully closed joint angles by global joint name, used by the
            settle-grasp routine and experts as a closing direction.
        description: one line for docs.
    """

    name: str
    fingers: tuple[FingerSpec, ...]
    actuators: tuple[ActuatorSpec, ...]
    palm: tuple[BoxGeom, ...]
    palm_mass_kg: float = 0.5
    link_density_kg_m3: float = 1500.0
    grasp_centre_m: tuple[float, float, float] = (0.0, 0.0, 0.1)
    grasp_object_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_rot: tuple[tuple[float, float, float], ...] = ((1.0, 0, 0), (0, 1.0, 0), (0, 0, 1.0))
    open_pose_rad: dict[str, float] = field(default_factory=dict)
    close_pose_rad: dict[str, float] = field(default_factory=dict)
    description: str = ""

    def __post_init__(self) -> None:
        names = self.joint_names
        if len(set(names)) != len(names):
            raise ValueError(f"hand {self.name!r}: duplicate joint names")
        known = set(names)
        for act in self.actuators:
            if act.joint not in known:
                raise ValueError(f"hand {self.name!r}: actuator on unknown joint {act.joint!r}")
            if self.joint(act.joint).coupled_to is not None:
                raise ValueError(f"hand {self.name!r}: actuator on coupled joint {act.joint!r}")
        for pose in (self.open_pose_rad, self.close_pose_rad):
            for key in pose:
                if key not in known:
                    raise ValueError(f"hand {self.name!r}: pose names unknown joint {key!r}")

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
        """
        names = self.joint_names
        c = np.zeros((len(names), self.n_actuators))
        act_index = {a.joint: k for k, a in enumerate(self.actuators)}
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
        """(n_actuators, 2) limits of the actuated coordinates (rad), coupled limits included."""
        names = self.joint_names
        c = self.coupling_matrix()
        ranges = self.joint_ranges
        out = np.empty((self.n_actuators, 2))
        for k, act in enumerate(self.actuators):
            lo, hi = ranges[names.index(act.joint)]
            for row in np.nonzero(c[:, k])[0]:
                ratio = c[row, k]
                r_lo, r_hi = sorted((ranges[row, 0] / ratio, ranges[row, 1] / ratio))
                lo, hi = max(lo, r_lo), min(hi, r_hi)
            out[k] = lo, hi
        return out

    @property
    def actuator_fingers(self) -> np.ndarray:
        """(n_actuators,) index of the finger each actuator drives."""
        owner = {f.joint_name(j): i for i, f in enumerate(self.fingers) for j in f.joints}
        return np.array([owner[a.joint] for a in self.actuators], dtype=int)

    @property
    def torque_limits(self) -> np.ndarray:
        return np.array([a.torque_limit_nm for a in self.actuators], dtype=float)

    def pose_vector(self, pose: dict[str, float]) -> np.ndarray:
        """Full joint vector from a pose dict (actuated joints; coupled joints follow)."""
        ranges = self.actuated_ranges
        theta = np.array(
            [
                np.clip(pose.get(a.joint, 0.5 * (lo + hi)), lo, hi)
                for a, (lo, hi) in zip(self.actuators, ranges, strict=True)
            ]
        )
        return self.coupling_matrix() @ theta

    @property
    def open_pose(self) -> np.ndarray:
        return self.pose_vector(self.open_pose_rad)

    @property
    def close_pose(self) -> np.ndarray:
        return self.pose_vector(self.close_pose_rad)

    @property
    def pads(self) -> list[PadSpec | None]:
        return [f.pad for f in self.fingers]
