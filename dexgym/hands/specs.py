"""The parts a :class:`~dexgym.hands.model.HandModel` is built from, as frozen dataclasses.

* :class:`DHRow` -- one modified Denavit-Hartenberg row; :class:`JointSpec` -- a revolute joint (its row, limits,
  damping, spring, coupling); :class:`FingerSpec` -- a finger's serial chain and fingertip;
* :class:`PadSpec` -- a tactile pad's taxel layout on a fingertip;
* :class:`TendonSpec` -- a tendon over a finger's pulleys; :class:`ActuatorSpec` -- a motor on a joint or on tendons;
* :class:`BoxGeom` -- a palm box; :class:`InHandStart` -- where a hand holds an object for the in-hand tasks;
* :class:`GeomSpec`, :class:`SprungTip`, :class:`MeshSpec` -- the shaped links, sprung pads and meshes of a hand whose
  bodies are not the default capsules and fingertip spheres (the SDH2-like hand, :mod:`dexgym.sdh2.hand`).

Units and the DH, coupling and tendon conventions: :mod:`dexgym.hands.model` (every name here is importable
from there too).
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


#: the shapes a :class:`GeomSpec` may have (MuJoCo geom types)
GEOM_KINDS = ("box", "cylinder", "sphere", "capsule", "mesh")


@dataclass(frozen=True)
class GeomSpec:
    """A geom of a hand body, in that body's frame: a shaped phalanx, a knuckle housing, a pad solid.

    Attributes:
        kind: one of :data:`GEOM_KINDS`.
        size_m: MuJoCo's size triple of the kind (m): half sizes of a box; radius and half height of a
            cylinder or capsule; the radius of a sphere; unused for a mesh.
        pos_m: the geom's centre in the body frame (m).
        name: the geom's name after its finger's (``<finger>_<name>``); "" leaves it unnamed.
        collide: takes part in contacts with objects (else it is drawn only).
        mesh: the name of one of the hand's :class:`MeshSpec` (kind ``mesh``).
        density_kg_m3: the geom's density; None: the hand's ``link_density_kg_m3``.
        solref: the contact's (time constant s, damping ratio); None: MuJoCo's default.
        rgba: the geom's colour; None: the hand's ``rgba``.
    """

    kind: str
    size_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    pos_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = ""
    collide: bool = True
    mesh: str = ""
    density_kg_m3: float | None = None
    solref: tuple[float, float] | None = None
    rgba: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.kind not in GEOM_KINDS:
            raise ValueError(f"GeomSpec.kind={self.kind!r} is not a geom kind; expected one of {list(GEOM_KINDS)}")
        if (self.kind == "mesh") != bool(self.mesh):
            raise ValueError(
                f"GeomSpec {self.name!r}: a mesh geom names its mesh, no other kind does (mesh={self.mesh!r})"
            )


@dataclass(frozen=True)
class MeshSpec:
    """A convex mesh a hand's geoms use (``GeomSpec(kind="mesh", mesh=name)``): its vertices, flat x y z (m)."""

    name: str
    vertices_m: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.vertices_m) < 12 or len(self.vertices_m) % 3:
            raise ValueError(f"mesh {self.name!r}: vertices_m must hold at least 4 points as flat x y z triples")


@dataclass(frozen=True)
class SprungTip:
    """A fingertip part that rides on a spring along the fingertip frame's +x (the pad normal): a tactile pad's
    rubber layer (seed 004's SDH2 pads, :mod:`dexgym.sdh2.hand`).

    Built as a body ``<finger>_<name>`` at the fingertip frame with a slide joint of the same name.

    Attributes:
        geoms: the part's geoms, in the fingertip frame.
        stiffness_n_per_m: the spring's stiffness (N/m).
        damping_ns_per_m: its viscous damping (N s/m).
        armature_kg: reflected inertia of the slide (kg).
        travel_m: (lower, upper) limits of the slide (m; negative = compressed).
        name: the body's and joint's name after the finger's.
    """

    geoms: tuple[GeomSpec, ...]
    stiffness_n_per_m: float
    damping_ns_per_m: float
    armature_kg: float
    travel_m: tuple[float, float]
    name: str = "pad"

    def __post_init__(self) -> None:
        lo, hi = self.travel_m
        if not lo < hi:
            raise ValueError(f"SprungTip {self.name!r}: travel_m must satisfy lower < upper, got {self.travel_m}")
        if not (self.stiffness_n_per_m > 0 and self.damping_ns_per_m >= 0 and self.armature_kg >= 0):
            raise ValueError(
                f"SprungTip {self.name!r}: stiffness must be positive and damping, armature non-negative, got "
                f"{self.stiffness_n_per_m!r}, {self.damping_ns_per_m!r}, {self.armature_kg!r}"
            )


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
        link_geoms: the geoms of the link this joint moves, in the joint's body frame; None (the default): a
            capsule from this joint to the next (to the fingertip for the last), a sphere where two axes meet.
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
    link_geoms: tuple[GeomSpec, ...] | None = None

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
        tip_radius_m: radius of the fingertip sphere (m); 0: no sphere (the links' geoms end the finger).
        link_radius_m: radius of the phalanx capsules (m).
        pad: tactile pad on the fingertip, or None.
        sprung_tip: a part on a spring at the fingertip (a pad's rubber layer), or None.
    """

    name: str
    base: Matrix4
    joints: tuple[JointSpec, ...]
    tip: tuple[DHRow, ...]
    tip_radius_m: float = 0.010
    link_radius_m: float = 0.009
    pad: PadSpec | None = field(default_factory=PadSpec)
    sprung_tip: SprungTip | None = None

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
        servo_timeconst_s: time constant of a low-pass filter on the position servo's set-point (s; 0: none),
            a controller's smooth motion profile: a step command does not jolt the grasp.
    """

    joint: str
    torque_limit_nm: float
    kp_nm_per_rad: float = 4.0
    dampratio: float = 1.0
    tendons: tuple[str, ...] = ()
    gear: float = 1.0
    pull_only: bool = False
    servo_timeconst_s: float = 0.0

    def __post_init__(self) -> None:
        if bool(self.joint) == bool(self.tendons):
            raise ValueError(
                f"actuator {self.joint or self.tendons!r}: give either joint (a joint actuator) or tendons "
                f"(a tendon actuator, with joint=''), not both or neither"
            )
        if not (np.isfinite(self.gear) and self.gear > 0):
            raise ValueError(f"actuator {self.name!r}: gear must be positive, got {self.gear!r}")
        if not (np.isfinite(self.servo_timeconst_s) and self.servo_timeconst_s >= 0):
            raise ValueError(
                f"actuator {self.name!r}: servo_timeconst_s must be a non-negative time (s), "
                f"got {self.servo_timeconst_s!r}"
            )

    @property
    def name(self) -> str:
        """The actuator's name stem (the MuJoCo actuator is ``act_<name>``)."""
        return self.joint if self.joint else "drive_" + "_".join(self.tendons)


@dataclass(frozen=True)
class BoxGeom:
    """A box geom of the palm, in the palm frame (m).

    ``shape="cylinder"`` builds the upright cylinder inscribed in the box instead (radius ``half_size_m[0]``,
    half height ``half_size_m[2]``, axis palm z); the box stays its bound for clearance checks."""

    half_size_m: tuple[float, float, float]
    pos_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    shape: str = "box"

    def __post_init__(self) -> None:
        if self.shape not in ("box", "cylinder"):
            raise ValueError(f"BoxGeom.shape={self.shape!r} is not a palm shape; expected 'box' or 'cylinder'")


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
