"""The SDH2 two-finger scene, built with ``mujoco.MjSpec`` from data (:mod:`dexgym.sdh2.builder`), compiled once.

What is in it
-------------
* The hand of :mod:`dexgym.sdh2.hand`, built by the shared hand builder (:func:`dexgym.hands.builder.add_hand`)
  from its DH rows (the same rows the kinematics read): palm (a cylinder), per joint a body with a hinge, box
  phalanges, and on the distal phalanx of f1 and f3 the pad's convex mesh of :mod:`dexgym.sdh2.pad` (a body
  ``<f>_pad`` on its spring) and the fingertip site ``<f>_tip`` at the pad frame. Axis 0 drives ``f1_rot`` and,
  through a joint equality, ``f3_rot = -f1_rot``.
* The object, **constrained to the fingers' plane**: two slide joints (world x, world z) and a
  hinge about the plane normal (``-y``), so it moves exactly in the plane of f1 and f3 while gravity
  (-z) acts *in* that plane -- the grasp, not a table, carries its weight, and a grasp that fails
  lets it fall. Physically: a prism sliding against a frictionless vertical guide plate. The guide
  adds light viscous damping (0.05 N s/m, 2e-5 N m s/rad).
* The object's shape is one of :mod:`dexgym.sdh2.objects`: its pieces fill a fixed set of slots
  (``MAX_BOXES`` box and ``MAX_DISCS`` cylinder geoms); :meth:`SDH2Scene.set_object` writes sizes,
  poses, mass and friction into the compiled model, unused slots are disabled (no collision, not
  drawn), so a new unknown object needs no recompilation and ``model``/``data`` stay the same
  objects for the whole life of an environment.
* Each pad's solid rides on a spring along the pad normal: the rubber layer of the sensor, 2 N/mm
  (2.5 mm at 5 N). The servos are stiff (see :mod:`dexgym.sdh2.hand`), so the grasp's compliance is
  in the pads, as on the real hand, and the joint angles the kinematics read are the commanded ones
  to within a few hundredths of a degree.
* :meth:`SDH2Scene.pad_contacts` reads the pad-object contacts from ``mjData.contact`` and the
  solver's ``efc_force``/``efc_vel`` in one vectorised pass; contact sensors computed in C give per
  finger the net force of the whole finger and of its pads on the object (the difference is the
  force on the other links).

Collision bitmasks are :mod:`dexgym.hands.builder`'s (hand <-> object <-> environment).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from dexgym.hands.builder import ENV_BIT, HAND_BIT, OBJECT_BIT
from dexgym.sdh2 import hand as hand_mod
from dexgym.sdh2.builder import (  # noqa: F401 - PAD_STIFFNESS_N_PER_M, TIMESTEP_S: importable from here as before
    OBJECT_RGBA,
    PAD_SOLIDS,
    PAD_STIFFNESS_N_PER_M,
    TIMESTEP_S,
    build_spec,
)
from dexgym.sdh2.hand import SDH2Model, sdh2
from dexgym.sdh2.objects import MAX_BOXES, MAX_DISCS, UnknownObject
from dexgym.sdh2.pad import CURVE_RADIUS_M, FLAT_LENGTH_M, PAD_OFFSET_M, PAD_START_M

_FLAT, _RADIUS, _PAD_Z0 = FLAT_LENGTH_M, CURVE_RADIUS_M, PAD_START_M
_PAD_Z_TOP = PAD_START_M + FLAT_LENGTH_M
_ARC_CX = PAD_OFFSET_M - CURVE_RADIUS_M
#: length of a pad's row in :attr:`PadState.acc`
ACC_SIZE = 13


@dataclass
class PadContacts:
    """Pad-object contacts of one instant (arrays over the contacts).

    Attributes:
        pad: padded finger index (0 = f1, 1 = f3).
        solid: the pad solid's geom id.
        other: the object geom (slot) id.
        pos: (n, 3) world positions (m).
        normal: (n, 3) unit normals from the pad into the object (world).
        force: (n, 3) solver force in the contact frame: normal (N, >= 0), then the tangential pair.
        slip_speed: (n,) tangential speed of the object relative to the pad at the contact (m/s).
    """

    pad: np.ndarray
    solid: np.ndarray
    other: np.ndarray
    pos: np.ndarray
    normal: np.ndarray
    force: np.ndarray
    slip_speed: np.ndarray

    @property
    def n(self) -> int:
        return len(self.pad)


_EMPTY = PadContacts(
    pad=np.zeros(0, dtype=int),
    solid=np.zeros(0, dtype=int),
    other=np.zeros(0, dtype=int),
    pos=np.zeros((0, 3)),
    normal=np.zeros((0, 3)),
    force=np.zeros((0, 3)),
    slip_speed=np.zeros(0),
)


@dataclass
class PadState:
    """Per pad the solver's contact totals, and the contact groups for the tactile model.

    Attributes:
        acc: per pad ``[f_n, f_t, sum f_n * slip speed, sum f_n * pos (3), sum f_n * normal (3), count,
            tangential force (3)]`` (N, N, N m/s, N m, N, -, N), world frame, normals from the pad into the
            object; the last three are the summed tangential force vector the pad exerts on the object.
        groups: per (pad solid, object piece) pair ``(pad, total_n, centroid_s, s_min, s_max, count)``
            (see :func:`dexgym.sdh2.pad.group_loads`).
    """

    acc: list[list[float]] = field(default_factory=lambda: [[0.0] * ACC_SIZE, [0.0] * ACC_SIZE])
    groups: list[tuple[int, float, float, float, float, int]] = field(default_factory=list)

    def centroid_s(self) -> np.ndarray:
        """(2,) force-weighted chart arc length of each pad's solver contacts (m); NaN without contact."""
        num, den = np.zeros(2), np.zeros(2)
        for pad, total, c, *_ in self.groups:
            num[pad] += total * c
            den[pad] += total
        return np.where(den > 0, num / np.maximum(den, 1e-12), np.nan)


@dataclass(frozen=True)
class ObjectSlots:
    """Model indices of the object's geom slots."""

    box: np.ndarray
    disc: np.ndarray


class SDH2Scene:
    """The compiled scene with every index resolved once (pickles without its MjSpec).

    Args:
        control: mode of the four planar-finger actuators (``position`` or ``torque``); axis 0
            and the thumb are always position servos, held at their parking pose.
        object_centre_m: world position of the object frame's origin at zero joint angles.
        hand: the hand (default :func:`dexgym.sdh2.hand.sdh2`).
    """

    def __init__(
        self, control: str = "position", object_centre_m: np.ndarray | None = None, hand: SDH2Model | None = None
    ) -> None:
        self.hand = hand or sdh2()
        self.control = control
        planar = [f"{f}_{j}" for f in hand_mod.PLANAR_FINGERS for j in ("prox", "dist")]
        self.modes = {a.joint: (control if a.joint in planar else "position") for a in self.hand.actuators}
        centre = np.asarray(self.hand.grasp_centre_m if object_centre_m is None else object_centre_m, dtype=float)
        self.object_centre_m = centre
        self._build_args = (self.hand, self.modes, centre)
        self._spec: mujoco.MjSpec | None = build_spec(*self._build_args)
        self.model = self._spec.compile()
        m = self.model
        self.planar_joints = tuple(planar)
        self.joint_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in planar])
        self.joint_dof = np.array([m.jnt_dofadr[m.joint(n).id] for n in planar])
        self.planar_actuators = np.array([m.actuator(f"act_{n}").id for n in planar])
        self.park_actuators = np.array(
            [m.actuator(f"act_{a.joint}").id for a in self.hand.actuators if a.joint not in planar]
        )
        self.park_targets = np.array(
            [self.hand.open_pose_rad.get(a.joint, 0.0) for a in self.hand.actuators if a.joint not in planar]
        )
        self.all_qpos = {n: int(m.jnt_qposadr[m.joint(n).id]) for n in self.hand.joint_names}
        self.pad_site = np.array([m.site(f"{f}_tip").id for f in hand_mod.PLANAR_FINGERS])
        self.object_body = m.body("object").id
        self.object_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in ("object_x", "object_z", "object_rot")])
        self.object_dof = np.array([m.jnt_dofadr[m.joint(n).id] for n in ("object_x", "object_z", "object_rot")])
        self.slots = ObjectSlots(
            box=np.array([m.geom(f"object_box{k}").id for k in range(MAX_BOXES)]),
            disc=np.array([m.geom(f"object_disc{k}").id for k in range(MAX_DISCS)]),
        )
        self.pad_geoms = np.array([[m.geom(f"{f}_{s}").id for s in PAD_SOLIDS] for f in hand_mod.PLANAR_FINGERS])
        self.pad_body = np.array([m.body(f"{f}_pad").id for f in hand_mod.PLANAR_FINGERS])
        self.pad_qpos = np.array([m.jnt_qposadr[m.joint(f"{f}_pad").id] for f in hand_mod.PLANAR_FINGERS])
        # geom id -> padded finger index (-1 elsewhere); geom id -> is an object slot
        self.geom_pad = np.full(m.ngeom, -1, dtype=int)
        for i, ids in enumerate(self.pad_geoms):
            self.geom_pad[ids] = i
        self.geom_is_object = np.zeros(m.ngeom, dtype=bool)
        self.geom_is_object[np.concatenate([self.slots.box, self.slots.disc])] = True
        net0 = int(m.sensor_adr[m.sensor(f"{hand_mod.PLANAR_FINGERS[0]}_net0").id])
        self._nets_shape = (len(hand_mod.PLANAR_FINGERS), 1 + len(PAD_SOLIDS), 3)
        self.sensor_nets = slice(net0, net0 + int(np.prod(self._nets_shape)))
        self._offsets = np.arange(3)[None, :]
        self._geom_pad_list = self.geom_pad.tolist()
        self._geom_is_object_list = self.geom_is_object.tolist()
        self.object: UnknownObject | None = None

    @property
    def spec(self) -> mujoco.MjSpec:
        """The MjSpec the model was compiled from (rebuilt after unpickling)."""
        if self._spec is None:
            self._spec = build_spec(*self._build_args)
        return self._spec

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_spec"] = None  # MjSpec does not pickle; it is rebuilt on demand
        return state

    def link_forces(self, data: mujoco.MjData) -> np.ndarray:
        """(2,) magnitude (N) of the force each padded finger's links other than its pad exert on the object:
        the whole finger's net contact force less its pad solids' (the C-side contact sensors)."""
        nets = data.sensordata[self.sensor_nets].reshape(self._nets_shape)
        link = nets[:, 0] - nets[:, 1:].sum(axis=1)
        return np.sqrt((link * link).sum(axis=1))

    def pad_contacts(self, data: mujoco.MjData) -> PadContacts:
        """The pad-object contacts of the current state with their solver forces (vectorised)."""
        n = data.ncon
        if n == 0:
            return _EMPTY
        con = data.contact
        geom = con.geom
        pad0 = self.geom_pad[geom[:, 0]]
        pad_first = pad0 >= 0
        pad = np.where(pad_first, pad0, self.geom_pad[geom[:, 1]])
        other = np.where(pad_first, geom[:, 1], geom[:, 0])
        solid = np.where(pad_first, geom[:, 0], geom[:, 1])
        adr = con.efc_address
        sel = (pad >= 0) & self.geom_is_object[other] & (adr >= 0)
        if not sel.any():
            return _EMPTY
        idx = np.nonzero(sel)[0]
        rows = adr[idx][:, None] + self._offsets
        sign = np.where(pad_first[idx], 1.0, -1.0)  # the frame's normal points from geom 0 to geom 1
        return PadContacts(
            pad=pad[idx],
            solid=solid[idx],
            other=other[idx],
            pos=con.pos[idx],
            normal=con.frame[idx, :3] * sign[:, None],
            force=data.efc_force[rows],
            slip_speed=np.hypot(data.efc_vel[rows[:, 1]], data.efc_vel[rows[:, 2]]),
        )

    def read_pads(self, data: mujoco.MjData) -> PadState:
        """Pad-object contacts summarised per pad and grouped per (pad solid, object piece): the per-step path.

        Plain Python over the handful of contacts (numpy's per-call overhead would cost more than
        the arithmetic). Forces from the solver's ``efc_force`` (elliptic cones: normal, then the two
        tangential rows), slip from ``efc_vel`` (the tangential relative velocity at the contact).
        """
        state = PadState()
        n = data.ncon
        if n == 0:
            return state
        con = data.contact
        geom_pad, is_obj = self._geom_pad_list, self._geom_is_object_list
        geoms = con.geom.tolist()
        picks = []
        for i, (g0, g1) in enumerate(geoms):
            p0, p1 = geom_pad[g0], geom_pad[g1]
            if p0 >= 0 and is_obj[g1]:
                picks.append((i, p0, g0, g1, 1.0))
            elif p1 >= 0 and is_obj[g0]:
                picks.append((i, p1, g1, g0, -1.0))
        if not picks:
            return state
        adr = con.efc_address.tolist()
        pos = con.pos.tolist()
        frame = con.frame.tolist()
        force = data.efc_force.tolist()
        vel = data.efc_vel.tolist()
        origin = data.xpos[self.pad_body].tolist()
        rot = data.xmat[self.pad_body].tolist()
        z_top = _PAD_Z_TOP
        groups: dict[tuple[int, int], list] = {}
        acc = state.acc
        sqrt, atan2 = math.sqrt, math.atan2
        for i, pad, solid, other, sign in picks:
            a = adr[i]
            if a < 0:
                continue
            fn = force[a]
            if fn <= 0.0:
                continue
            px, py, pz = pos[i]
            fr = frame[i]
            nx, ny, nz = sign * fr[0], sign * fr[1], sign * fr[2]
            # pad-frame coordinates (x along the pad normal, z along the phalanx) and the chart's s
            ox, oy, oz = origin[pad]
            r = rot[pad]
            dx, dy, dz = px - ox, py - oy, pz - oz
            lx = r[0] * dx + r[3] * dy + r[6] * dz
            lz = r[2] * dx + r[5] * dy + r[8] * dz
            if lz > z_top:
                s = _FLAT + _RADIUS * atan2(lz - z_top, lx - _ARC_CX)
            else:
                s = lz - _PAD_Z0
            f1, f2 = force[a + 1], force[a + 2]
            ft = sqrt(f1 * f1 + f2 * f2)
            slip = sqrt(vel[a + 1] ** 2 + vel[a + 2] ** 2)
            q = acc[pad]
            q[0] += fn
            q[1] += ft
            q[2] += fn * slip
            q[3] += fn * px
            q[4] += fn * py
            q[5] += fn * pz
            q[6] += fn * nx
            q[7] += fn * ny
            q[8] += fn * nz
            q[9] += 1
            # tangential force on the object, world frame (the frame's rows 2-3 span the tangent plane)
            q[10] += sign * (f1 * fr[3] + f2 * fr[6])
            q[11] += sign * (f1 * fr[4] + f2 * fr[7])
            q[12] += sign * (f1 * fr[5] + f2 * fr[8])
            g = groups.get((solid, other))
            if g is None:
                groups[(solid, other)] = [pad, fn, fn * s, s, s, 1]
            else:
                g[1] += fn
                g[2] += fn * s
                g[3] = s if s < g[3] else g[3]
                g[4] = s if s > g[4] else g[4]
                g[5] += 1
        state.groups = [(g[0], g[1], g[2] / g[1], g[3], g[4], g[5]) for g in groups.values()]
        return state

    def set_object(self, data: mujoco.MjData, obj: UnknownObject) -> None:
        """Write ``obj`` into the model's object slots (geometry, mass properties, friction)."""
        m = self.model
        half_t = obj.thickness_m / 2.0
        slots = {"box": list(self.slots.box), "disc": list(self.slots.disc)}
        used = []
        for p in obj.pieces:
            g = slots[p.kind].pop(0)
            used.append(g)
            u, v = p.centre_m
            if p.kind == "box":
                a, b = p.size_m
                size = [a, half_t, b]
                # in-plane rotation by angle about -y (u towards v)
                quat = [math.cos(p.angle_rad / 2), 0.0, -math.sin(p.angle_rad / 2), 0.0]
                aabb = [a, half_t, b]
            else:
                r = p.size_m[0]
                size = [r, half_t, 0.0]
                quat = [math.cos(-math.pi / 4), math.sin(-math.pi / 4), 0.0, 0.0]  # cylinder axis z -> y
                aabb = [r, r, half_t]
            m.geom_size[g] = size
            m.geom_pos[g] = [u, 0.0, v]
            m.geom_quat[g] = quat
            m.geom_aabb[g] = [0.0, 0.0, 0.0, *aabb]
            m.geom_rbound[g] = float(np.linalg.norm(aabb))
            m.geom_contype[g] = OBJECT_BIT
            m.geom_conaffinity[g] = HAND_BIT | ENV_BIT
            m.geom_rgba[g] = OBJECT_RGBA
            m.geom_friction[g] = [obj.friction, 0.005, 0.0001]
        for g in slots["box"] + slots["disc"]:
            m.geom_contype[g] = 0
            m.geom_conaffinity[g] = 0
            m.geom_rgba[g] = (0.0, 0.0, 0.0, 0.0)
            m.geom_size[g] = [0.001, 0.001, 0.001]
            m.geom_pos[g] = 0.0
            m.geom_aabb[g] = [0, 0, 0, 0.001, 0.001, 0.001]
            m.geom_rbound[g] = 0.002
        c, inertia, _ = obj.mass_properties()
        b = self.object_body
        m.body_mass[b] = obj.mass_kg
        m.body_ipos[b] = [c[0], 0.0, c[1]]
        m.body_iquat[b] = [1.0, 0.0, 0.0, 0.0]
        m.body_inertia[b] = inertia
        mujoco.mj_setConst(m, data)
        self.object = obj
