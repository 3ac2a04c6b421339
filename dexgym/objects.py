"""Objects to grasp: the seed-002 cylinder, the seed-003 liquid bottle, a sphere and a box.

Every object is a free body named ``object`` whose frame is at its geometric centre, with
its symmetry axis along the body z axis. Sizes in metres, masses in kilograms.

The **bottle** (seed 003, section 9.5) carries a liquid whose centre of mass moves as the
bottle tilts or turns. We model the liquid with the standard equivalent mechanical model of
sloshing: a damped spherical pendulum of the liquid's mass hung from the bottle's centre
(ball joint, non-colliding). When gravity (or the carrying acceleration) changes direction in
the bottle's frame, the pendulum swings to the lowest point and the combined centre of mass
shifts by up to ``liquid_arm_m``; the damping settles it in a few tenths of a second.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np

from dexgym.hands.builder import ENV_BIT, HAND_BIT, OBJECT_BIT

SHAPES = ("cylinder", "bottle", "sphere", "box")


@dataclass(frozen=True)
class ObjectSpec:
    """An object's geometry, mass and surface.

    Attributes:
        name: registry name.
        shape: ``cylinder``, ``bottle`` (a cylinder with liquid), ``sphere`` or ``box``.
        size_m: cylinder/bottle ``(radius, half_height)``, sphere ``(radius,)``,
            box half sizes ``(hx, hy, hz)``.
        mass_kg: mass of the rigid body (for the bottle: the empty bottle).
        liquid_mass_kg: mass of the sloshing liquid (bottle only).
        liquid_arm_m: pendulum length of the liquid model: the largest CoM shift of the liquid.
        liquid_damping_nms: damping of the liquid pendulum's ball joint.
        friction: Coulomb friction coefficient mu at the hand contacts (default 0.3, seeds 002/003).
    """

    name: str
    shape: str
    size_m: tuple[float, ...]
    mass_kg: float
    liquid_mass_kg: float = 0.0
    liquid_arm_m: float = 0.0
    liquid_damping_nms: float = 2e-3
    friction: float = 0.3

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"shape={self.shape!r} is not an object shape; expected one of {list(SHAPES)}")
        expected = {"cylinder": 2, "bottle": 2, "sphere": 1, "box": 3}[self.shape]
        if len(self.size_m) != expected or not all(np.isfinite(s) and s > 0 for s in self.size_m):
            raise ValueError(
                f"object {self.name!r}: size_m must hold {expected} positive lengths "
                f"for a {self.shape}, got {self.size_m}"
            )
        if not (np.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise ValueError(f"object {self.name!r}: mass_kg must be positive, got {self.mass_kg!r}")
        if not (np.isfinite(self.friction) and self.friction >= 0):
            raise ValueError(f"friction must be a non-negative coefficient, got {self.friction!r}")

    @property
    def total_mass_kg(self) -> float:
        return self.mass_kg + self.liquid_mass_kg

    @property
    def half_height_m(self) -> float:
        """Half extent along the object's z axis (m)."""
        return {"cylinder": self.size_m[-1], "bottle": self.size_m[-1], "sphere": self.size_m[0]}.get(
            self.shape, self.size_m[-1]
        )

    @property
    def bounding_radius_m(self) -> float:
        """Radius (m) of the smallest centred sphere containing the object."""
        if self.shape == "sphere":
            return float(self.size_m[0])
        return float(np.linalg.norm(self.size_m)) if self.shape == "box" else float(np.hypot(*self.size_m))

    def surface_distance(self, points_obj: np.ndarray) -> np.ndarray:
        """Signed distance (m) of points given in the object frame to the surface (> 0 outside).

        Args:
            points_obj: (..., 3) points (a single (3,) point is taken as (1, 3)).

        Returns:
            (...) distances, elementwise (a few ufuncs: this is also the envs' per-step path).
        """
        p = np.asarray(points_obj, dtype=float)
        if p.ndim == 1:
            p = p[None]
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        if self.shape == "sphere":
            return np.sqrt(x * x + y * y + z * z) - self.size_m[0]
        if self.shape in ("cylinder", "bottle"):
            r, h = self.size_m
            a, b = np.hypot(x, y) - r, np.abs(z) - h
            return np.hypot(np.maximum(a, 0.0), np.maximum(b, 0.0)) + np.minimum(np.maximum(a, b), 0.0)
        hx, hy, hz = self.size_m
        a, b, c = np.abs(x) - hx, np.abs(y) - hy, np.abs(z) - hz
        a_out, b_out, c_out = np.maximum(a, 0.0), np.maximum(b, 0.0), np.maximum(c, 0.0)
        outside = np.sqrt(a_out * a_out + b_out * b_out + c_out * c_out)
        return outside + np.minimum(np.maximum(np.maximum(a, b), c), 0.0)

    def with_friction(self, friction: float) -> ObjectSpec:
        return replace(self, friction=float(friction))


OBJECTS: dict[str, ObjectSpec] = {
    "cylinder": ObjectSpec("cylinder", "cylinder", (0.03, 0.065), 0.150),
    "bottle": ObjectSpec("bottle", "bottle", (0.0225, 0.065), mass_kg=0.040, liquid_mass_kg=0.100, liquid_arm_m=0.015),
    "sphere": ObjectSpec("sphere", "sphere", (0.035,), 0.100),
    # an 80 g carton: with the DLR/HIT II's fingertip opposition on flat faces a 150 g box needs a
    # 3.7-5 N grip at rest (LP optimum), beyond a 5 N target once its load grows
    "box": ObjectSpec("box", "box", (0.025, 0.025, 0.05), 0.080),
}


def make_object(name: str | ObjectSpec, friction: float | None = None) -> ObjectSpec:
    """Look up a shipped object (``cylinder``, ``bottle``, ``sphere``, ``box``) or pass a spec through."""
    if isinstance(name, ObjectSpec):
        spec = name
    elif name in OBJECTS:
        spec = OBJECTS[name]
    else:
        raise ValueError(f"object={name!r} is not a known object; expected one of {sorted(OBJECTS)}")
    if friction is not None:
        if not (np.isfinite(friction) and friction >= 0):
            raise ValueError(f"friction={friction!r} must be a non-negative coefficient")
        spec = spec.with_friction(friction)
    return spec


@dataclass(frozen=True)
class ObjectNames:
    body: str
    geom: str
    joint: str
    liquid_body: str | None


def add_object(spec: mujoco.MjSpec, obj: ObjectSpec, pos_m: np.ndarray, quat: np.ndarray = (1, 0, 0, 0)) -> ObjectNames:
    """Add ``obj`` as a free body named ``object`` at a world pose."""
    body = spec.worldbody.add_body(name="object", pos=np.asarray(pos_m, float), quat=np.asarray(quat, float))
    body.add_freejoint(name="object_free")
    geom_type = {
        "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
        "bottle": mujoco.mjtGeom.mjGEOM_CYLINDER,
        "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
        "box": mujoco.mjtGeom.mjGEOM_BOX,
    }[obj.shape]
    size = list(obj.size_m) + [0.0] * (3 - len(obj.size_m))
    body.add_geom(
        name="object_geom",
        type=geom_type,
        size=size,
        mass=obj.mass_kg,
        friction=[obj.friction, 0.005, 0.0001],
        contype=OBJECT_BIT,
        conaffinity=HAND_BIT | ENV_BIT,
        condim=3,
        # The object's friction is the contact's: with a higher priority MuJoCo takes this geom's
        # friction instead of the larger of the pair (the hand geoms keep MuJoCo's default of 1).
        priority=1,
        rgba=(0.85, 0.45, 0.2, 1.0) if obj.shape != "bottle" else (0.3, 0.7, 0.9, 0.6),
    )
    liquid = None
    if obj.shape == "bottle" and obj.liquid_mass_kg > 0:
        liquid = "object_liquid"
        lb = body.add_body(name=liquid)
        lb.add_joint(
            name="object_liquid_ball",
            type=mujoco.mjtJoint.mjJNT_BALL,
            damping=obj.liquid_damping_nms,
            armature=1e-6,
        )
        r = 0.6 * obj.size_m[0]
        lb.add_geom(
            name="object_liquid_geom",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            pos=[0.0, 0.0, -obj.liquid_arm_m],
            size=[r, 0, 0],
            mass=obj.liquid_mass_kg,
            contype=0,
            conaffinity=0,
            rgba=(0.1, 0.3, 0.9, 0.5),
            group=2,
        )
    return ObjectNames("object", "object_geom", "object_free", liquid)
