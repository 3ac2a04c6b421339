"""Analytic object surfaces for the grasp NLP (seed 002, eq. 4.12: fingertips on the object surface).

A contact point is given by two *surface coordinates* ``u`` per finger (decision variables of the
NLP); each surface maps them to a point, its outward unit normal and two unit tangents, all in the
object frame (origin at the object's centre, symmetry axis along z, as :mod:`dexgym.objects`), and
offers a smooth signed distance for the no-penetration constraints of the links (eq. 4.14).

Every function is written once for both backends: ``ops`` is :data:`NP` (numpy, scalars/arrays)
or :data:`CA` (CasADi symbols), so the NLP and the numeric checks share the same surface.

* cylinder (and the bottle): ``u = (phi, z)``: azimuth about the axis (rad) and height (m); the
  lateral surface only (the caps are kept out of reach by the bounds on ``z``);
* sphere: ``u = (phi, psi)``: azimuth and elevation (rad), elevation bounded away from the poles;
* box: ``u = (s, t)`` on one face per finger (faces fixed when the NLP is built: the face nearest
  each fingertip's initial guess), ``s, t`` along the face's two edge directions (m).

Tangents: ``t1`` and ``t2 = n_in x t1`` with ``n_in = -n`` (the normal from the finger into the
object), so that the rows ``(n_in, t1, t2)`` are a right-handed contact frame, as in
:mod:`dexgym.grasp` (cylinder: ``t1`` along the axis, ``t2`` around it).

The signed distances are *conservative* smooth under-estimates (never larger than the exact
distance): ``|x| ~ x^2 / sqrt(x^2 + eps^2)`` (below ``|x|`` by at most ``eps``, by ``eps^2 / (2|x|)`` away from 0),
``max(a, b) = (a + b)/2 + |a - b|/2 ~`` the same with the smooth ``|.|``, and the radial distance of a cylinder
likewise, so "distance >= clearance" holds exactly wherever the smooth version holds, and the smoothing only
costs where two faces meet (edges, corners).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dexgym.grasp.surface import BOX_FACES, SMOOTH_M, smooth_abs, smooth_max
from dexgym.kinematics import CasadiOps, NumpyOps
from dexgym.objects import ObjectSpec

#: the numpy and CasADi backends the surfaces are written for (:class:`dexgym.kinematics.NumpyOps`, ``CasadiOps``)
NP = NumpyOps()
CA = CasadiOps()


@dataclass(frozen=True)
class Surface:
    """Base class: see the module docstring. Subclasses define the maps for one shape."""

    spec: ObjectSpec

    #: per-finger lower/upper bounds of the two surface coordinates (set by subclasses)
    def bounds(self, finger: int) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def point(self, u: Any, finger: int, ops: Any = NP) -> Any:
        raise NotImplementedError

    def normal(self, u: Any, finger: int, ops: Any = NP) -> Any:
        raise NotImplementedError

    def tangent1(self, u: Any, finger: int, ops: Any = NP) -> Any:
        raise NotImplementedError

    def signed_distance(self, p: Any, ops: Any = NP) -> Any:
        """Smooth conservative signed distance (m, > 0 outside) of an object-frame point."""
        raise NotImplementedError

    def project(self, p: np.ndarray, finger: int) -> np.ndarray:
        """Surface coordinates of the surface point nearest to an object-frame point (numpy)."""
        raise NotImplementedError

    def with_margin(self, margin_m: float) -> Surface:
        """This surface with the contacts kept ``margin_m`` farther from its edges (caps, poles, face edges)."""
        raise NotImplementedError

    def frame(self, u: Any, finger: int, ops: Any = NP) -> tuple[Any, Any, Any]:
        """``(n_in, t1, t2)``: the right-handed contact frame (normal into the object first)."""
        n_in = -self.normal(u, finger, ops)
        t1 = self.tangent1(u, finger, ops)
        return n_in, t1, ops.cross(n_in, t1)


@dataclass(frozen=True)
class CylinderSurface(Surface):
    """Lateral surface of a cylinder of radius R, half height h: ``u = (phi, z)``.

    Attributes:
        edge_margin_m: contacts stay this far from the caps (|z| <= h - margin).
    """

    edge_margin_m: float = 0.012

    @property
    def radius(self) -> float:
        return float(self.spec.size_m[0])

    @property
    def half_height(self) -> float:
        return float(self.spec.size_m[1])

    def with_margin(self, margin_m: float) -> CylinderSurface:
        return replace(self, edge_margin_m=self.edge_margin_m + margin_m)

    def bounds(self, finger: int) -> tuple[np.ndarray, np.ndarray]:
        zmax = self.half_height - self.edge_margin_m
        return np.array([-4 * np.pi, -zmax]), np.array([4 * np.pi, zmax])

    def point(self, u: Any, finger: int, ops: Any = NP) -> Any:
        r = self.radius
        return ops.vec(r * ops.cos(u[0]), r * ops.sin(u[0]), u[1])

    def normal(self, u: Any, finger: int, ops: Any = NP) -> Any:
        return ops.vec(ops.cos(u[0]), ops.sin(u[0]), 0.0 * u[1])

    def tangent1(self, u: Any, finger: int, ops: Any = NP) -> Any:
        return ops.vec(0.0 * u[0], 0.0 * u[0], 1.0 + 0.0 * u[0])

    def signed_distance(self, p: Any, ops: Any = NP) -> Any:
        rho2 = p[0] * p[0] + p[1] * p[1]
        radial = rho2 / ops.sqrt(rho2 + SMOOTH_M**2) - self.radius  # <= the exact radial distance
        return smooth_max(radial, smooth_abs(p[2], ops) - self.half_height, ops)

    def project(self, p: np.ndarray, finger: int) -> np.ndarray:
        lo, hi = self.bounds(finger)
        return np.array([np.arctan2(p[1], p[0]), np.clip(p[2], lo[1], hi[1])])


@dataclass(frozen=True)
class SphereSurface(Surface):
    """A sphere of radius R: ``u = (phi, psi)`` azimuth about z and elevation (rad).

    Attributes:
        max_elevation_rad: |psi| bound (keeps the parametrisation away from the poles).
    """

    max_elevation_rad: float = 1.2

    @property
    def radius(self) -> float:
        return float(self.spec.size_m[0])

    def with_margin(self, margin_m: float) -> SphereSurface:
        return replace(self, max_elevation_rad=max(0.0, self.max_elevation_rad - margin_m / self.radius))

    def bounds(self, finger: int) -> tuple[np.ndarray, np.ndarray]:
        e = self.max_elevation_rad
        return np.array([-4 * np.pi, -e]), np.array([4 * np.pi, e])

    def normal(self, u: Any, finger: int, ops: Any = NP) -> Any:
        cp = ops.cos(u[1])
        return ops.vec(cp * ops.cos(u[0]), cp * ops.sin(u[0]), ops.sin(u[1]))

    def point(self, u: Any, finger: int, ops: Any = NP) -> Any:
        return self.radius * self.normal(u, finger, ops)

    def tangent1(self, u: Any, finger: int, ops: Any = NP) -> Any:
        return ops.vec(-ops.sin(u[0]), ops.cos(u[0]), 0.0 * u[1])

    def signed_distance(self, p: Any, ops: Any = NP) -> Any:
        r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
        return r2 / ops.sqrt(r2 + SMOOTH_M**2) - self.radius

    def project(self, p: np.ndarray, finger: int) -> np.ndarray:
        lo, hi = self.bounds(finger)
        psi = np.arctan2(p[2], np.hypot(p[0], p[1]))
        return np.array([np.arctan2(p[1], p[0]), np.clip(psi, lo[1], hi[1])])


@dataclass(frozen=True)
class BoxSurface(Surface):
    """A box of half sizes (hx, hy, hz): one face per finger, ``u = (s, t)`` along its two edges (m).

    Attributes:
        faces: per finger, an index into ``BOX_FACES`` (+x, -x, +y, -y, +z, -z).
        edge_margin_m: contacts stay this far from the face's edges.
    """

    faces: tuple[int, ...] = ()
    edge_margin_m: float = 0.008

    def _axes(self, finger: int) -> tuple[int, float, int, int]:
        axis, sign = BOX_FACES[self.faces[finger]]
        a, b = (k for k in range(3) if k != axis)
        return axis, sign, a, b

    def with_margin(self, margin_m: float) -> BoxSurface:
        return replace(self, edge_margin_m=self.edge_margin_m + margin_m)

    def bounds(self, finger: int) -> tuple[np.ndarray, np.ndarray]:
        _, _, a, b = self._axes(finger)
        h = np.asarray(self.spec.size_m, dtype=float)
        hi = np.maximum(np.array([h[a], h[b]]) - self.edge_margin_m, 1e-4)
        return -hi, hi

    def _compose(self, values: dict[int, Any], ops: Any) -> Any:
        return ops.vec(values[0], values[1], values[2])

    def point(self, u: Any, finger: int, ops: Any = NP) -> Any:
        axis, sign, a, b = self._axes(finger)
        h = self.spec.size_m
        return self._compose({axis: sign * h[axis] + 0.0 * u[0], a: u[0], b: u[1]}, ops)

    def normal(self, u: Any, finger: int, ops: Any = NP) -> Any:
        axis, sign, a, b = self._axes(finger)
        zero = 0.0 * u[0]
        return self._compose({axis: sign + zero, a: zero, b: zero}, ops)

    def tangent1(self, u: Any, finger: int, ops: Any = NP) -> Any:
        axis, _, a, b = self._axes(finger)
        zero = 0.0 * u[0]
        return self._compose({axis: zero, a: 1.0 + zero, b: zero}, ops)

    def signed_distance(self, p: Any, ops: Any = NP) -> Any:
        h = self.spec.size_m
        d = [smooth_abs(p[k], ops) - h[k] for k in range(3)]
        return smooth_max(smooth_max(d[0], d[1], ops), d[2], ops)

    def project(self, p: np.ndarray, finger: int) -> np.ndarray:
        _, _, a, b = self._axes(finger)
        lo, hi = self.bounds(finger)
        return np.clip(np.array([p[a], p[b]]), lo, hi)

    @staticmethod
    def nearest_face(spec: ObjectSpec, p: np.ndarray) -> int:
        """Index of the face whose plane is nearest an object-frame point outside the box."""
        h = np.asarray(spec.size_m, dtype=float)
        scores = [sign * p[axis] - h[axis] for axis, sign in BOX_FACES]
        return int(np.argmax(scores))


SURFACE_SHAPES = ("cylinder", "bottle", "sphere", "box")


def make_surface(spec: ObjectSpec, guess_points_obj: np.ndarray | None = None) -> Surface:
    """The analytic surface of an object (``cylinder``/``bottle``, ``sphere``, ``box``).

    Args:
        spec: the object.
        guess_points_obj: (n_fingers, 3) object-frame fingertip guesses; needed for a box (they pick
            each finger's face).
    """
    if spec.shape in ("cylinder", "bottle"):
        return CylinderSurface(spec)
    if spec.shape == "sphere":
        return SphereSurface(spec)
    if spec.shape == "box":
        if guess_points_obj is None:
            raise ValueError("guess_points_obj is required for a box: it picks each finger's face")
        faces = tuple(BoxSurface.nearest_face(spec, p) for p in np.asarray(guess_points_obj, dtype=float))
        return BoxSurface(spec, faces=faces)
    raise ValueError(f"object shape={spec.shape!r} has no analytic surface; expected one of {list(SURFACE_SHAPES)}")
