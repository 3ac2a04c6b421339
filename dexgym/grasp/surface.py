"""Object surfaces for the robust-grasp machinery: point samples (ICR) and smooth contact geometry (synthesis).

Two views of the same shapes of :mod:`dexgym.objects` (cylinder/bottle, sphere, box; object frame: origin at the
centre, symmetry axis along z):

* :class:`SampledSurface` -- the surface as points with outward unit normals, an area per point and a
  neighbour graph: what the independent contact regions are grown over (:mod:`dexgym.grasp.icr`;
  Roa and Suarez work on such point-sampled objects). :func:`sample_surface` builds one for an
  :class:`~dexgym.objects.ObjectSpec` at a given spacing; any other point cloud with normals can be wrapped.
* :class:`ContactGeometry` -- where a fingertip sphere touching the object puts the contact, written once for
  numpy and CasADi (``ops``): the signed distance of the fingertip centre to the contact face, the outward
  normal there, a tangent, and a smooth conservative signed distance of the whole object (no-penetration
  constraints of links). Used by the grasp synthesis (:mod:`dexgym.grasp.synthesis`, seed 003 eq. 9.12, 9.14).

The grasp layer may not import the planner, whose :mod:`dexgym.planner.surfaces` parametrises the same shapes
by surface coordinates; here the contact is located by the distance function instead (no surface coordinates
in the decision vector).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from dexgym.kinematics import NumpyOps
from dexgym.objects import ObjectSpec

#: smoothing length (m) of the conservative signed distance
SMOOTH_M = 1e-3


# ---------------------------------------------------------------------------------------------- sampled surfaces
@dataclass
class SampledSurface:
    """A surface as points, outward unit normals and areas, with a neighbour graph.

    Attributes:
        points: (m, 3) sample points (object frame, m).
        normals: (m, 3) outward unit normals.
        areas: (m,) surface area each sample stands for (m^2).
        spacing_m: typical distance between neighbouring samples (m).
        neighbors: per sample, the indices of the samples within ``neighbor_factor * spacing_m``.
    """

    points: np.ndarray
    normals: np.ndarray
    areas: np.ndarray
    spacing_m: float
    neighbor_factor: float = 1.6
    neighbors: list[np.ndarray] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.points = np.asarray(self.points, dtype=float)
        m = len(self.points)
        if self.points.shape != (m, 3) or m == 0:
            raise ValueError(f"points must be a non-empty (m, 3) array, got shape {self.points.shape}")
        self.normals = np.asarray(self.normals, dtype=float)
        if self.normals.shape != (m, 3):
            raise ValueError(f"normals must have shape ({m}, 3), got {self.normals.shape}")
        norms = np.linalg.norm(self.normals, axis=1)
        if np.any(norms < 1e-9):
            raise ValueError("normals must be non-zero vectors")
        self.normals = self.normals / norms[:, None]
        self.areas = np.broadcast_to(np.asarray(self.areas, dtype=float), (m,)).copy()
        if not (np.isfinite(self.spacing_m) and self.spacing_m > 0):
            raise ValueError(f"spacing_m={self.spacing_m!r} must be a positive length (m)")
        self.tree = cKDTree(self.points)
        if not self.neighbors:
            pairs = self.tree.query_ball_point(self.points, self.neighbor_factor * self.spacing_m)
            self.neighbors = [np.asarray(p, dtype=int) for p in pairs]

    def __len__(self) -> int:
        return len(self.points)

    def nearest(self, points: np.ndarray) -> np.ndarray:
        """Index of the sample nearest each of ``points`` (k, 3)."""
        _, idx = self.tree.query(np.atleast_2d(np.asarray(points, dtype=float)))
        return np.asarray(idx, dtype=int)


def _fibonacci_sphere(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _disc(radius: float, spacing: float) -> np.ndarray:
    """(k, 2) points of concentric rings filling a disc."""
    pts = [np.zeros((1, 2))]
    n_rings = max(1, int(round(radius / spacing)))
    for j in range(1, n_rings + 1):
        r = radius * j / n_rings
        n = max(6, int(round(2 * np.pi * r / spacing)))
        a = 2 * np.pi * (np.arange(n) + 0.5 * (j % 2)) / n
        pts.append(np.stack([r * np.cos(a), r * np.sin(a)], axis=1))
    return np.concatenate(pts)


def sample_surface(spec: ObjectSpec, spacing_m: float = 0.002) -> SampledSurface:
    """Point samples of an object's surface about ``spacing_m`` apart (object frame)."""
    if not (np.isfinite(spacing_m) and spacing_m > 0):
        raise ValueError(f"spacing_m={spacing_m!r} must be a positive length (m)")
    h = spacing_m
    if spec.shape == "sphere":
        r = float(spec.size_m[0])
        n = max(12, int(round(4 * np.pi * r * r / (h * h))))
        normals = _fibonacci_sphere(n)
        return SampledSurface(r * normals, normals, 4 * np.pi * r * r / n, h)
    if spec.shape in ("cylinder", "bottle"):
        r, hz = (float(v) for v in spec.size_m)
        n_phi = max(8, int(round(2 * np.pi * r / h)))
        n_z = max(2, int(round(2 * hz / h)) + 1)
        phi = 2 * np.pi * np.arange(n_phi) / n_phi
        z = np.linspace(-hz, hz, n_z)
        pp, zz = np.meshgrid(phi, z)
        lat_n = np.stack([np.cos(pp.ravel()), np.sin(pp.ravel()), np.zeros(pp.size)], axis=1)
        lat_p = np.stack([r * lat_n[:, 0], r * lat_n[:, 1], zz.ravel()], axis=1)
        lat_a = np.full(len(lat_p), 2 * np.pi * r * 2 * hz / len(lat_p))
        disc = _disc(r - 0.5 * h, h) if r > h else np.zeros((1, 2))
        caps_p, caps_n = [], []
        for sign in (1.0, -1.0):
            caps_p.append(np.column_stack([disc, np.full(len(disc), sign * hz)]))
            caps_n.append(np.tile([0.0, 0.0, sign], (len(disc), 1)))
        cap_a = np.full(2 * len(disc), np.pi * r * r / len(disc))
        return SampledSurface(
            np.concatenate([lat_p, *caps_p]), np.concatenate([lat_n, *caps_n]), np.concatenate([lat_a, cap_a]), h
        )
    if spec.shape == "box":
        half = np.asarray(spec.size_m, dtype=float)
        pts, nrm, area = [], [], []
        for axis in range(3):
            a, b = (k for k in range(3) if k != axis)
            na, nb = (max(2, int(round(2 * half[k] / h)) + 1) for k in (a, b))
            ga, gb = np.meshgrid(np.linspace(-half[a], half[a], na), np.linspace(-half[b], half[b], nb))
            for sign in (1.0, -1.0):
                p = np.zeros((ga.size, 3))
                p[:, axis], p[:, a], p[:, b] = sign * half[axis], ga.ravel(), gb.ravel()
                n = np.zeros_like(p)
                n[:, axis] = sign
                pts.append(p)
                nrm.append(n)
                area.append(np.full(len(p), 4 * half[a] * half[b] / len(p)))
        return SampledSurface(np.concatenate(pts), np.concatenate(nrm), np.concatenate(area), h)
    raise ValueError(f"object shape={spec.shape!r} has no sampled surface; expected cylinder, bottle, sphere or box")


# ---------------------------------------------------------------------------------------------- contact geometry
NP = NumpyOps()


def smooth_abs(x: Any, ops: Any = NP, eps: float = SMOOTH_M) -> Any:
    """``x^2 / sqrt(x^2 + eps^2)``: smooth, never above ``|x|``, within ``eps`` of it."""
    return x * x / ops.sqrt(x * x + eps * eps)


def smooth_max(a: Any, b: Any, ops: Any = NP, eps: float = SMOOTH_M) -> Any:
    """Smooth ``max(a, b)`` never above the exact value (``(a + b)/2 + smooth_abs((a - b)/2)``)."""
    return 0.5 * (a + b) + smooth_abs(0.5 * (a - b), ops, eps)


#: box faces: (outward normal axis, sign)
BOX_FACES = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0), (2, -1.0))


@dataclass(frozen=True)
class ContactGeometry:
    """Where a point near the object meets its contact face (object frame), for numpy and CasADi.

    Contacts lie on the cylinder's lateral surface, anywhere on the sphere, and on one face per finger of
    the box (``faces``: indices into :data:`BOX_FACES`, picked from a guess by :meth:`for_points`).

    Attributes:
        spec: the object.
        faces: box only: the face of each finger.
        edge_margin_m: contacts keep this far from the cylinder's caps and the box's edges.
    """

    spec: ObjectSpec
    faces: tuple[int, ...] = ()
    edge_margin_m: float = 0.005

    @classmethod
    def for_points(cls, spec: ObjectSpec, points_obj: np.ndarray, edge_margin_m: float = 0.005) -> ContactGeometry:
        """The geometry for fingertips near ``points_obj`` (n, 3): a box's faces are the nearest ones."""
        if spec.shape != "box":
            return cls(spec, (), edge_margin_m)
        half = np.asarray(spec.size_m, dtype=float)
        faces = tuple(
            int(np.argmax([sign * p[axis] - half[axis] for axis, sign in BOX_FACES])) for p in np.atleast_2d(points_obj)
        )
        return cls(spec, faces, edge_margin_m)

    def face_distance(self, p: Any, finger: int, ops: Any = NP) -> Any:
        """Signed distance (m) of an object-frame point to the finger's contact face (its plane, cylinder, sphere)."""
        s = self.spec
        if s.shape == "sphere":
            return ops.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) - float(s.size_m[0])
        if s.shape in ("cylinder", "bottle"):
            return ops.sqrt(p[0] * p[0] + p[1] * p[1]) - float(s.size_m[0])
        axis, sign = BOX_FACES[self.faces[finger]]
        return sign * p[axis] - float(s.size_m[axis])

    def normal(self, p: Any, finger: int, ops: Any = NP) -> Any:
        """Outward unit normal of the contact face at the point nearest ``p``."""
        s = self.spec
        if s.shape == "sphere":
            r = ops.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
            return ops.vec(p[0] / r, p[1] / r, p[2] / r)
        if s.shape in ("cylinder", "bottle"):
            r = ops.sqrt(p[0] * p[0] + p[1] * p[1])
            return ops.vec(p[0] / r, p[1] / r, 0.0 * p[2])
        axis, sign = BOX_FACES[self.faces[finger]]
        zero = 0.0 * p[0]
        return ops.vec(*[sign + zero if k == axis else zero for k in range(3)])

    def tangent1(self, n_out: Any, finger: int, ops: Any = NP) -> Any:
        """A unit tangent at a contact of outward normal ``n_out``: the axis (cylinder), the azimuth (sphere), an
        edge direction (box)."""
        s = self.spec
        if s.shape in ("cylinder", "bottle"):
            zero = 0.0 * n_out[0]
            return ops.vec(zero, zero, 1.0 + zero)
        if s.shape == "sphere":
            rho = ops.sqrt(n_out[0] * n_out[0] + n_out[1] * n_out[1] + 1e-12)
            return ops.vec(-n_out[1] / rho, n_out[0] / rho, 0.0 * n_out[2])
        axis, _ = BOX_FACES[self.faces[finger]]
        a = next(k for k in range(3) if k != axis)
        zero = 0.0 * n_out[0]
        return ops.vec(*[1.0 + zero if k == a else zero for k in range(3)])

    def project(self, p: Any, finger: int, ops: Any = NP) -> Any:
        """The point of the contact face nearest ``p`` (exact for these faces)."""
        d = self.face_distance(p, finger, ops)
        n = self.normal(p, finger, ops)
        return ops.vec(p[0] - d * n[0], p[1] - d * n[1], p[2] - d * n[2])

    def in_face(self, c: Any, finger: int) -> list[tuple[Any, float, float]]:
        """Inequalities ``(expr, lo, hi)`` keeping a contact point inside its face, ``edge_margin_m`` from the rims."""
        s, m = self.spec, self.edge_margin_m
        if s.shape in ("cylinder", "bottle"):
            hz = float(s.size_m[1]) - m
            return [(c[2], -hz, hz)]
        if s.shape == "box":
            axis, _ = BOX_FACES[self.faces[finger]]
            return [(c[k], -(float(s.size_m[k]) - m), float(s.size_m[k]) - m) for k in range(3) if k != axis]
        return []

    def signed_distance(self, p: Any, ops: Any = NP) -> Any:
        """Smooth signed distance (m, > 0 outside) of an object-frame point, never above the exact one."""
        s = self.spec
        if s.shape == "sphere":
            r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
            return r2 / ops.sqrt(r2 + SMOOTH_M**2) - float(s.size_m[0])
        if s.shape in ("cylinder", "bottle"):
            rho2 = p[0] * p[0] + p[1] * p[1]
            radial = rho2 / ops.sqrt(rho2 + SMOOTH_M**2) - float(s.size_m[0])
            return smooth_max(radial, smooth_abs(p[2], ops) - float(s.size_m[1]), ops)
        h = s.size_m
        d = [smooth_abs(p[k], ops) - float(h[k]) for k in range(3)]
        return smooth_max(smooth_max(d[0], d[1], ops), d[2], ops)
