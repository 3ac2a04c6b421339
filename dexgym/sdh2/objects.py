"""Unknown objects: seeded planar-extruded shapes made of convex pieces (seed 004, section 4.2).

Every object is a prism: a planar profile in the object's ``(u, v)`` plane (body x and z axes)
extruded along body y over ``thickness_m``. The profile is a union of convex pieces -- in-plane
rotated **boxes** and **discs** (cylinders whose axis is the extrusion axis) -- so that each piece is
an exact MuJoCo primitive and the union is exactly the extruded profile.

Families (the paper chose "different object shapes (with small and large curvatures) and different
object boundaries (smooth and irregular)"):

==============  =====================================================================================
``rounded_box`` flat faces (zero curvature) with rounded corners of 2-15 mm radius: 2 boxes + 4 discs
``stadium``     two flat sides and two round ends (radius 18-32 mm): a box + 2 discs
``disc``        one circle of radius 20-40 mm: constant curvature, no orientation cue in its normals
``lobed``       2-4 overlapping discs of 12-30 mm: smooth arcs meeting at concave cusps (irregular)
``polygon``     2-3 overlapping rotated boxes: an irregular polygon with flat facets and corners
``toothed``     a disc or square core with 10-26 teeth (2-5 mm wide, 1.5-4 mm high) at a 6-10 mm pitch:
                a toothed boundary that touches a pad in several separate regions (the object of fig. 11)
==============  =====================================================================================

Sizes keep the grasp width between the pads within about 40-100 mm (the open fingers leave
~130 mm); masses are 40-150 g, uniform density. Mass properties of the union (area, centroid,
polar moment) come from a 0.5 mm raster of the profile, so overlaps are not counted twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

FAMILIES = ("rounded_box", "stadium", "disc", "lobed", "polygon", "toothed")
#: how many primitives of each kind an object may use (the scene reserves these slots)
MAX_BOXES = 28
MAX_DISCS = 6
DEFAULT_THICKNESS_M = 0.010
_RASTER_M = 0.0005


@dataclass(frozen=True)
class Piece:
    """A convex piece of a profile.

    Attributes:
        kind: ``"box"`` or ``"disc"``.
        centre_m: (u, v) centre in the object frame (m).
        size_m: box half sizes (along its own u', v') or the disc radius, (m).
        angle_rad: in-plane rotation of a box (counter-clockwise from u towards v).
    """

    kind: str
    centre_m: tuple[float, float]
    size_m: tuple[float, ...]
    angle_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("box", "disc"):
            raise ValueError(f"Piece.kind={self.kind!r} is not a piece kind; expected 'box' or 'disc'")
        expected = 2 if self.kind == "box" else 1
        if len(self.size_m) != expected or not all(np.isfinite(s) and s > 0 for s in self.size_m):
            raise ValueError(f"{self.kind} piece: size_m must hold {expected} positive lengths (m), got {self.size_m}")

    def contains(self, uv: np.ndarray) -> np.ndarray:
        d = np.asarray(uv, dtype=float) - np.asarray(self.centre_m)
        if self.kind == "disc":
            return (d * d).sum(axis=-1) <= self.size_m[0] ** 2
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        lu = c * d[..., 0] + s * d[..., 1]
        lv = -s * d[..., 0] + c * d[..., 1]
        return (np.abs(lu) <= self.size_m[0]) & (np.abs(lv) <= self.size_m[1])

    @property
    def reach_m(self) -> float:
        """Largest distance of the piece from the object origin (m)."""
        return float(np.hypot(*self.centre_m) + (np.hypot(*self.size_m) if self.kind == "box" else self.size_m[0]))


@dataclass(frozen=True)
class UnknownObject:
    """A planar-extruded object: its pieces, thickness, mass and friction.

    The object frame's origin is the profile's reference point (near its centre); the mass
    properties are about the true centroid (:meth:`mass_properties`).
    """

    family: str
    pieces: tuple[Piece, ...]
    thickness_m: float = DEFAULT_THICKNESS_M
    mass_kg: float = 0.08
    friction: float = 0.8
    seed: int | None = None
    name: str = field(default="")

    def __post_init__(self) -> None:
        if self.family not in FAMILIES and self.family != "custom":
            raise ValueError(f"family={self.family!r} is not an object family; expected one of {list(FAMILIES)}")
        if not self.pieces:
            raise ValueError("an UnknownObject needs at least one piece")
        n_box = sum(p.kind == "box" for p in self.pieces)
        n_disc = len(self.pieces) - n_box
        if n_box > MAX_BOXES or n_disc > MAX_DISCS:
            raise ValueError(
                f"object uses {n_box} boxes and {n_disc} discs; the scene holds at most {MAX_BOXES} and {MAX_DISCS}"
            )
        for key in ("thickness_m", "mass_kg"):
            v = getattr(self, key)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{key}={v!r} must be positive")
        if not (np.isfinite(self.friction) and self.friction >= 0):
            raise ValueError(f"friction={self.friction!r} must be a non-negative coefficient")

    @property
    def boxes(self) -> list[Piece]:
        return [p for p in self.pieces if p.kind == "box"]

    @property
    def discs(self) -> list[Piece]:
        return [p for p in self.pieces if p.kind == "disc"]

    @property
    def reach_m(self) -> float:
        """Radius (m) of a circle about the object origin that holds the whole profile."""
        return max(p.reach_m for p in self.pieces)

    def contains(self, uv: np.ndarray) -> np.ndarray:
        """Whether object-frame points (..., 2) lie inside the profile."""
        uv = np.asarray(uv, dtype=float)
        inside = np.zeros(uv.shape[:-1], dtype=bool)
        for p in self.pieces:
            inside |= p.contains(uv)
        return inside

    def raster(self, step_m: float = _RASTER_M) -> tuple[np.ndarray, float]:
        """Object-frame centres (n, 2) of the raster cells inside the profile, and the cell area (m^2)."""
        r = self.reach_m
        g = np.arange(-r, r + step_m, step_m)
        uu, vv = np.meshgrid(g, g, indexing="ij")
        pts = np.stack([uu.ravel(), vv.ravel()], axis=1)
        return pts[self.contains(pts)], step_m * step_m

    def mass_properties(self) -> tuple[np.ndarray, np.ndarray, float]:
        """``(centroid_uv (2,), inertia (3,) about body x, y, z through the centroid, area m^2)``.

        Uniform density ``mass / (area * thickness)``. ``I_y`` (the extrusion axis, the only one the
        planar motion uses) is ``rho t int (u^2 + v^2) dA``; ``I_x``, ``I_z`` add the slab's ``t^2/12``.
        Computed once per (frozen) object by rasterising its profile (~5 ms), then handed out as copies.
        """
        memo = self.__dict__.get("_mass_properties")
        if memo is None:
            memo = self._rastered_mass_properties()
            object.__setattr__(self, "_mass_properties", memo)  # a frozen dataclass: around its __setattr__
        c, inertia, area = memo
        return c.copy(), inertia.copy(), area

    def _rastered_mass_properties(self) -> tuple[np.ndarray, np.ndarray, float]:
        pts, cell = self.raster()
        area = len(pts) * cell
        c = pts.mean(axis=0)
        d = pts - c
        m, t = self.mass_kg, self.thickness_m
        iu = m * float((d[:, 0] ** 2).mean())
        iv = m * float((d[:, 1] ** 2).mean())
        slab = m * t * t / 12.0
        return c, np.array([iv + slab, iu + iv, iu + slab]), area

    def with_friction(self, friction: float) -> UnknownObject:
        return replace(self, friction=float(friction))

    def boundary(self, n: int = 720) -> np.ndarray:
        """(n, 2) profile boundary by ray casting from the origin (for plots; exact for star-shaped profiles)."""
        ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        radii = np.linspace(0.0, self.reach_m, 400)
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        pts = radii[None, :, None] * dirs[:, None, :]
        inside = self.contains(pts)
        last = np.where(inside.any(axis=1), inside.shape[1] - 1 - np.argmax(inside[:, ::-1], axis=1), 0)
        return dirs * radii[last][:, None]


# ---------------------------------------------------------------------------------- generator
def _rounded_box(rng: np.random.Generator) -> list[Piece]:
    a, b = rng.uniform(0.020, 0.042), rng.uniform(0.018, 0.040)
    rc = rng.uniform(0.002, min(0.015, 0.6 * min(a, b)))
    pieces = [Piece("box", (0.0, 0.0), (a, b - rc)), Piece("box", (0.0, 0.0), (a - rc, b))]
    for su in (-1, 1):
        for sv in (-1, 1):
            pieces.append(Piece("disc", (su * (a - rc), sv * (b - rc)), (rc,)))
    return pieces


def _stadium(rng: np.random.Generator) -> list[Piece]:
    r, half = rng.uniform(0.018, 0.032), rng.uniform(0.006, 0.022)
    return [Piece("box", (0.0, 0.0), (half, r)), Piece("disc", (-half, 0.0), (r,)), Piece("disc", (half, 0.0), (r,))]


def _disc(rng: np.random.Generator) -> list[Piece]:
    return [Piece("disc", (0.0, 0.0), (rng.uniform(0.020, 0.040),))]


def _lobed(rng: np.random.Generator) -> list[Piece]:
    n = int(rng.integers(2, 5))
    pieces = [Piece("disc", (0.0, 0.0), (rng.uniform(0.018, 0.030),))]
    while len(pieces) < n:
        base = pieces[int(rng.integers(len(pieces)))]
        r = rng.uniform(0.012, 0.026)
        dist = rng.uniform(0.35, 0.8) * (base.size_m[0] + r)
        ang = rng.uniform(0, 2 * np.pi)
        c = (base.centre_m[0] + dist * math.cos(ang), base.centre_m[1] + dist * math.sin(ang))
        if math.hypot(*c) + r <= 0.048:
            pieces.append(Piece("disc", c, (r,)))
    return pieces


def _polygon(rng: np.random.Generator) -> list[Piece]:
    n = int(rng.integers(2, 4))
    pieces = []
    for _ in range(n):
        a, b = rng.uniform(0.014, 0.034), rng.uniform(0.008, 0.024)
        c = tuple(rng.uniform(-0.008, 0.008, 2))
        pieces.append(Piece("box", (float(c[0]), float(c[1])), (a, b), float(rng.uniform(0, np.pi))))
    return pieces


def _toothed(rng: np.random.Generator) -> list[Piece]:
    width, height = rng.uniform(0.002, 0.005), rng.uniform(0.0015, 0.004)
    pitch = rng.uniform(max(0.006, 1.6 * width), 0.010)
    embed = 0.001  # teeth sink 1 mm into the core so the union is connected
    if rng.random() < 0.5:
        r = rng.uniform(0.022, 0.034)
        n = min(MAX_BOXES, int(round(2 * np.pi * r / pitch)))
        pieces = [Piece("disc", (0.0, 0.0), (r,))]
        rho = r + height / 2 - embed
        for k in range(n):
            ang = 2 * np.pi * k / n
            pieces.append(
                Piece("box", (rho * math.cos(ang), rho * math.sin(ang)), ((height + embed) / 2, width / 2), ang)
            )
        return pieces
    half = rng.uniform(0.020, 0.030)
    per_side = max(2, min((MAX_BOXES - 1) // 4, int(2 * half / pitch)))
    pieces = [Piece("box", (0.0, 0.0), (half, half))]
    offsets = (np.arange(per_side) - (per_side - 1) / 2.0) * (2 * half - width) / max(per_side - 1, 1) * 0.9
    for side in range(4):
        ang = side * np.pi / 2
        cu, cv = math.cos(ang), math.sin(ang)
        for o in offsets:
            c = ((half + height / 2 - embed) * cu - o * cv, (half + height / 2 - embed) * cv + o * cu)
            pieces.append(Piece("box", c, ((height + embed) / 2, width / 2), ang))
    return pieces


_BUILDERS = {
    "rounded_box": _rounded_box,
    "stadium": _stadium,
    "disc": _disc,
    "lobed": _lobed,
    "polygon": _polygon,
    "toothed": _toothed,
}


def generate_object(
    seed: int | np.random.Generator | None = None,
    family: str | None = None,
    friction: float = 0.8,
    thickness_m: float = DEFAULT_THICKNESS_M,
    mass_range_kg: tuple[float, float] = (0.04, 0.15),
) -> UnknownObject:
    """Draw an unknown object.

    Args:
        seed: an int seed or a numpy Generator (None: fresh entropy).
        family: one of :data:`FAMILIES`, or None to draw the family uniformly.
        friction: Coulomb friction coefficient of its surface against the pads.
        thickness_m: extrusion thickness (m).
        mass_range_kg: uniform mass range (kg).
    """
    if family is not None and family not in FAMILIES:
        raise ValueError(f"family={family!r} is not an object family; expected one of {list(FAMILIES)}")
    lo, hi = mass_range_kg
    if not (0 < lo <= hi):
        raise ValueError(f"mass_range_kg={mass_range_kg!r} must satisfy 0 < low <= high (kg)")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    fam = family or FAMILIES[int(rng.integers(len(FAMILIES)))]
    pieces = tuple(_BUILDERS[fam](rng))
    mass = float(rng.uniform(lo, hi))
    return UnknownObject(
        family=fam,
        pieces=pieces,
        thickness_m=float(thickness_m),
        mass_kg=mass,
        friction=float(friction),
        seed=seed if isinstance(seed, int) else None,
        name=f"{fam}_{seed}" if isinstance(seed, int) else fam,
    )
