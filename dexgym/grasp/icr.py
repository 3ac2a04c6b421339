"""Independent contact regions (ICR) of a force-closure grasp, after Roa and Suarez (seed 003, section 9.4.2).

An ICR is a region of the object's surface around each contact of a force-closure grasp such that a grasp with
*any* contact point inside each region still has force closure: the fingertips may land anywhere in them. The
seed constrains the contacts displaced by the hand's positioning errors to lie in them (eq. 9.18).

**The regions (the Roa-Suarez construction).** The primitive wrenches ``w_ij`` of the starting grasp (pyramid
edge j of contact i, unit normal component, moments divided by a length ``L``; :mod:`dexgym.grasp.quality`) span
the convex hull ``CH(W)``, which holds the origin inside when the grasp has force closure. Its facets are the
half-spaces ``a_k . x <= b_k`` (``|a_k| = 1``). A *search polytope* ``rho Q`` inside the hull (Roa-Suarez: a ball
of radius rho below the grasp's quality; here any task polytope Q with the origin inside, the ball by default, as
seed 003 makes the regions task-specific) sets how much quality every grasp drawn from the regions keeps. The
regions are grown over a point-sampled surface (:class:`~dexgym.grasp.surface.SampledSurface`) by a breadth-first
flood from each starting contact, accepting a sample ``p`` into ICR_i when its primitive wrenches pass:

    a_k . w_ij(p) >= rho h_Q(a_k)   for every edge j of contact i that is a vertex of CH(W)
                                     and every facet k of CH(W) that vertex lies on          (*)

(``h_Q`` the support function of Q: 1 for the ball, ``max_k |a_k|`` for the cross-polytope). The edges of a new
contact are taken in the frame of the starting contact's tangent projected onto the new tangent plane.

**Why (*) guarantees closure.** Every unit direction u lies in the normal cone of some vertex ``v = w_ij`` of
CH(W), the cone spanned by the normals ``a_k`` of the facets on v: ``u = sum_k l_k a_k``, ``l_k >= 0``. Then for
the new contact's edge j, ``u . w_ij(p) = sum_k l_k a_k . w_ij(p) >= rho sum_k l_k h_Q(a_k) >= rho h_Q(u)``
(``h_Q`` is sublinear), so the new grasp's hull reaches at least as far as ``rho Q`` in every direction: it holds
``rho Q``, the origin strictly inside -- force closure with the pyramids, hence with the exact cones they are
inscribed in -- whichever points of the regions the fingers take, because (*) speaks of one contact at a time.
The starting contacts pass (*) for any ``rho`` up to the grasp's Q depth ``s* = -d_Q(0, co(W))``
(:func:`~dexgym.grasp.quality.q_distance`); ``rho = search_fraction * s*``. A smaller rho grows larger regions
that guarantee less. (Asking instead, as a looser reading of the construction would, for *some* new wrench
beyond each facet's shifted hyperplane is not sufficient: three wrenches can each lie beyond one of a square's
four shifted sides and still leave the origin outside their hull -- ``tests/test_icr.py`` keeps the counterexample.)

**Wrench spaces.** ``selection`` picks the components the closure is asked of: the full wrench (default), the
force alone (e.g. two contacts on a sphere, which can never resist a torque about the line through them), or the
planar ``(f_x, f_y, m_z)`` / ``(f_x, f_y)`` of a planar grasp. Hand-checked cases (``tests/test_icr.py``): two
antipodal contacts on a sphere in force space grow caps of half-angle ``atan mu`` (Nguyen's two-finger condition);
three frictionless planar contacts 120 deg apart on a disc grow arcs of +-30 deg, +-(30 deg + atan mu) with friction.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull, QhullError, cKDTree

from dexgym.grasp._checks import as_array, positive_float, positive_int
from dexgym.grasp.surface import SampledSurface

#: component selections (rows of the 6 x 6 identity): full wrench, force only, planar wrench, planar force
WRENCH = np.eye(6)
FORCE = np.eye(6)[:3]
PLANAR = np.eye(6)[[0, 1, 5]]
PLANAR_FORCE = np.eye(6)[[0, 1]]
#: normals of a vertex's facets closer than this (unit vectors) count as one
_NORMAL_DEDUP = 1e-7


def tangent_frames(normals_in: np.ndarray, tangent_hint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(t1, t2)`` (m, 3): ``tangent_hint`` projected onto each tangent plane, and ``t2 = n_in x t1``.

    Where the hint is (nearly) parallel to the normal another axis is projected instead.
    """
    n = np.atleast_2d(normals_in)
    hint = np.broadcast_to(np.asarray(tangent_hint, dtype=float), n.shape)
    t1 = hint - np.sum(hint * n, axis=1, keepdims=True) * n
    bad = np.linalg.norm(t1, axis=1) < 1e-6
    if bad.any():
        alt = np.where(np.abs(n[bad, 0:1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        t1[bad] = alt - np.sum(alt * n[bad], axis=1, keepdims=True) * n[bad]
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return t1, np.cross(n, t1)


def edge_forces(normals_in: np.ndarray, t1: np.ndarray, t2: np.ndarray, mu: float, n_edges: int) -> np.ndarray:
    """(m, n_edges, 3) pyramid edge forces ``n + mu (cos th_j t1 + sin th_j t2)``, ``th_j = 2 pi j / n_edges``
    (seed 002, eq. 2.23; ``j = 1..n_edges``, as :func:`~dexgym.grasp.friction.pyramid_edges`)."""
    th = 2 * np.pi * np.arange(1, n_edges + 1) / n_edges
    c, s = np.cos(th), np.sin(th)
    n = np.atleast_2d(normals_in)[:, None, :]
    return n + mu * (
        c[None, :, None] * np.atleast_2d(t1)[:, None, :] + s[None, :, None] * np.atleast_2d(t2)[:, None, :]
    )


def edge_wrenches(
    points: np.ndarray,
    normals_in: np.ndarray,
    t1: np.ndarray,
    mu: float,
    n_edges: int,
    reference: np.ndarray,
    torque_scale_m: float,
    selection: np.ndarray = WRENCH,
) -> np.ndarray:
    """(m, n_edges, d) primitive wrenches ``S (s_j, (p - ref) x s_j / L)`` of contacts at ``points``."""
    n = np.atleast_2d(normals_in)
    t1, t2 = tangent_frames(n, t1)
    f = edge_forces(n, t1, t2, mu, n_edges)
    r = np.atleast_2d(points) - np.asarray(reference, dtype=float)
    m = np.cross(r[:, None, :], f) / torque_scale_m
    return np.concatenate([f, m], axis=2) @ np.asarray(selection, dtype=float).T


def support(task_vertices: np.ndarray | None, directions: np.ndarray) -> np.ndarray:
    """Support function ``h_Q(a) = max_v a . q_v`` of the task polytope (None: the unit ball, ``|a|``)."""
    a = np.atleast_2d(directions)
    if task_vertices is None:
        return np.linalg.norm(a, axis=1)
    return (a @ np.asarray(task_vertices, dtype=float).T).max(axis=1)


@dataclass
class ContactConstraints:
    """Condition (*) of one contact: ``normals[r] . w_{edges[r]}(p) >= bounds[r]`` for every row r."""

    edges: np.ndarray
    normals: np.ndarray
    bounds: np.ndarray

    @property
    def n_rows(self) -> int:
        return len(self.edges)


@dataclass
class ICRResult:
    """Independent contact regions of one grasp.

    Attributes:
        force_closure: the starting grasp's hull holds the origin strictly inside (else no regions).
        depth: ``s* = -d_Q(0, co(W))`` of the starting grasp (0 without closure).
        rho: the search polytope's scale ``search_fraction * s*``.
        constraints: per contact, condition (*).
        regions: per contact, the indices of the surface samples of its region (grown from the contact).
        boundaries: per contact, the samples next to its region that failed the test (the region's rim).
        area_m2: per contact, the region's area (m^2).
        inscribed_radius_m: per contact, the distance from the contact to the nearest rim sample (m): every
            point closer than this is in the region (to the sampling).
        points, normals_in, tangents: the starting contacts (object frame).
    """

    force_closure: bool
    depth: float
    rho: float
    constraints: list[ContactConstraints]
    regions: list[np.ndarray] = field(default_factory=list)
    boundaries: list[np.ndarray] = field(default_factory=list)
    area_m2: np.ndarray = field(default_factory=lambda: np.zeros(0))
    inscribed_radius_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    points: np.ndarray | None = None
    normals_in: np.ndarray | None = None
    tangents: np.ndarray | None = None
    mu: float = 0.0
    n_edges: int = 8
    reference: np.ndarray | None = None
    torque_scale_m: float = 1.0
    selection: np.ndarray = field(default_factory=lambda: WRENCH)

    def margins(self, contact: int, points: np.ndarray, normals_in: np.ndarray) -> np.ndarray:
        """(m,) smallest slack of condition (*) for contact ``contact`` placed at ``points`` (>= 0: inside)."""
        cons = self.constraints[contact]
        if cons.n_rows == 0:
            return np.full(len(np.atleast_2d(points)), np.inf)
        w = edge_wrenches(
            points,
            normals_in,
            self.tangents[contact],
            self.mu,
            self.n_edges,
            self.reference,
            self.torque_scale_m,
            self.selection,
        )
        out = np.full(len(w), np.inf)
        for j in np.unique(cons.edges):
            rows = cons.edges == j
            out = np.minimum(out, (w[:, j, :] @ cons.normals[rows].T - cons.bounds[rows]).min(axis=1))
        return out

    def row_slacks(self, contact: int, points: np.ndarray, normals_in: np.ndarray) -> np.ndarray:
        """(m, rows) slack of every row of condition (*) for contact ``contact`` placed at ``points``."""
        cons = self.constraints[contact]
        w = edge_wrenches(
            points,
            normals_in,
            self.tangents[contact],
            self.mu,
            self.n_edges,
            self.reference,
            self.torque_scale_m,
            self.selection,
        )
        return np.einsum("mrd,rd->mr", w[:, cons.edges, :], cons.normals) - cons.bounds

    def contains(self, contact: int, points: np.ndarray, normals_in: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Whether contact ``contact`` at ``points`` (with inward normals) passes (*) (bool per point)."""
        return self.margins(contact, points, normals_in) >= -tol


def _contact_constraints(
    wrenches: np.ndarray, n_contacts: int, n_edges: int, hull: ConvexHull, rho: float, task: np.ndarray | None
) -> list[ContactConstraints]:
    normals, offsets = hull.equations[:, :-1], hull.equations[:, -1]
    scale = np.linalg.norm(normals, axis=1)
    normals = normals / scale[:, None]
    del offsets
    h = support(task, normals)
    out = []
    for i in range(n_contacts):
        edges, rows, bounds = [], [], []
        for j in range(n_edges):
            v = i * n_edges + j
            facets = np.nonzero(np.any(hull.simplices == v, axis=1))[0]
            if facets.size == 0:  # not a vertex of the hull: free
                continue
            a = normals[facets]
            _, keep = np.unique(np.round(a / _NORMAL_DEDUP).astype(np.int64), axis=0, return_index=True)
            keep = np.sort(keep)
            edges += [j] * len(keep)
            rows.append(a[keep])
            bounds.append(rho * h[facets[keep]])
        if rows:
            out.append(ContactConstraints(np.array(edges), np.concatenate(rows), np.concatenate(bounds)))
        else:
            out.append(ContactConstraints(np.zeros(0, int), np.zeros((0, wrenches.shape[1])), np.zeros(0)))
    return out


def icr_constraints(
    points: np.ndarray,
    normals_in: np.ndarray,
    tangents: np.ndarray,
    mu: float,
    reference: np.ndarray,
    n_edges: int = 8,
    torque_scale_m: float = 1.0,
    selection: np.ndarray = WRENCH,
    task_vertices: np.ndarray | None = None,
    search_fraction: float = 0.5,
) -> ICRResult:
    """Condition (*) of every contact of a grasp (no regions grown; see :func:`independent_contact_regions`)."""
    pts = as_array("points", points, (None, 3))
    n_c = len(pts)
    nin = as_array("normals_in", normals_in, (n_c, 3))
    nin = nin / np.linalg.norm(nin, axis=1, keepdims=True)
    tan = as_array("tangents", tangents, (n_c, 3))
    mu = positive_float("mu", mu, allow_zero=True)
    # frictionless: every edge is the normal (one primitive wrench per contact)
    n_edges = 1 if mu == 0 else positive_int("n_edges", n_edges, minimum=3)
    length = positive_float("torque_scale_m", torque_scale_m)
    sel = np.asarray(selection, dtype=float)
    if not 0 < search_fraction <= 1:
        raise ValueError(f"search_fraction={search_fraction!r} must be in (0, 1]")
    ref = as_array("reference", reference, (3,))
    t1, _ = tangent_frames(nin, tan)
    w = np.concatenate(
        [edge_wrenches(pts[i : i + 1], nin[i : i + 1], t1[i], mu, n_edges, ref, length, sel)[0] for i in range(n_c)]
    )
    task = None if task_vertices is None else as_array("task_vertices", task_vertices, (None, sel.shape[0]))
    common = dict(
        points=pts,
        normals_in=nin,
        tangents=t1,
        mu=mu,
        n_edges=n_edges,
        reference=ref,
        torque_scale_m=length,
        selection=sel,
    )
    empty = [ContactConstraints(np.zeros(0, int), np.zeros((0, sel.shape[0])), np.zeros(0)) for _ in range(n_c)]
    try:
        centred = w - w.mean(axis=0)
        sv = np.linalg.svd(centred, compute_uv=False)
        if len(w) <= sel.shape[0] or np.sum(sv > 1e-9 * sv[0]) < sel.shape[0]:
            raise QhullError("degenerate")
        hull = ConvexHull(w, qhull_options="QJ")
    except QhullError:
        return ICRResult(False, 0.0, 0.0, empty, **common)
    norms = np.linalg.norm(hull.equations[:, :-1], axis=1)
    b = -hull.equations[:, -1] / norms
    if not np.all(b > 1e-12):
        return ICRResult(False, 0.0, 0.0, empty, **common)
    depth = float((b / support(task, hull.equations[:, :-1] / norms[:, None])).min())
    rho = search_fraction * depth
    cons = _contact_constraints(w, n_c, n_edges, hull, rho, task)
    return ICRResult(True, depth, rho, cons, **common)


def independent_contact_regions(
    surface: SampledSurface,
    points: np.ndarray,
    normals_in: np.ndarray,
    tangents: np.ndarray,
    mu: float,
    reference: np.ndarray,
    n_edges: int = 8,
    torque_scale_m: float = 1.0,
    selection: np.ndarray = WRENCH,
    task_vertices: np.ndarray | None = None,
    search_fraction: float = 0.5,
) -> ICRResult:
    """The ICR of a grasp (module docstring): condition (*) and the regions grown over ``surface``.

    Args:
        surface: the object's sampled surface (object frame, like every other argument).
        points: (n, 3) the starting contacts.
        normals_in: (n, 3) their normals from the finger into the object.
        tangents: (n, 3) their first tangent (fixes the pyramid edges' orientation).
        mu: friction coefficient.
        reference: (3,) the wrenches' reference point (the centre of mass).
        n_edges: pyramid edges per contact (seed 003: 8).
        torque_scale_m: ``L`` dividing the moments (m), e.g. the object's radius.
        selection: the wrench components (:data:`WRENCH`, :data:`FORCE`, :data:`PLANAR`, :data:`PLANAR_FORCE`).
        task_vertices: (v, d) vertices of the task polytope Q in the selected components (None: the unit ball).
        search_fraction: ``rho / s*`` in (0, 1].

    Returns:
        An :class:`ICRResult`; without force closure its regions are empty.
    """
    res = icr_constraints(
        points, normals_in, tangents, mu, reference, n_edges, torque_scale_m, selection, task_vertices, search_fraction
    )
    n_c = len(res.points)
    res.regions = [np.zeros(0, int) for _ in range(n_c)]
    res.boundaries = [np.zeros(0, int) for _ in range(n_c)]
    res.area_m2 = np.zeros(n_c)
    res.inscribed_radius_m = np.zeros(n_c)
    if not res.force_closure:
        return res
    start = surface.nearest(res.points)
    inward = -surface.normals
    for i in range(n_c):
        # breadth-first growth, one ring of candidates (the unseen neighbours of the last ring) at a time
        seen = np.zeros(len(surface), dtype=bool)
        member = np.zeros(len(surface), dtype=bool)
        ring = np.array([int(start[i])])
        seen[ring] = True
        while ring.size:
            ok = res.contains(i, surface.points[ring], inward[ring])
            member[ring[ok]] = True
            cand = np.unique(np.concatenate([surface.neighbors[k] for k in ring[ok]])) if ok.any() else ring[:0]
            ring = cand[~seen[cand]]
            seen[ring] = True
        region = np.nonzero(member)[0]
        res.regions[i] = region
        res.boundaries[i] = np.nonzero(seen & ~member)[0]
        if region.size == 0:
            continue
        res.area_m2[i] = float(surface.areas[region].sum())
        rim = res.boundaries[i]
        res.inscribed_radius_m[i] = (
            float(np.linalg.norm(surface.points[rim] - res.points[i], axis=1).min()) if rim.size else np.inf
        )
    return res


def largest_inscribed_disc(
    surface: SampledSurface,
    region: np.ndarray,
    rim: np.ndarray,
    near: np.ndarray | None = None,
    within_m: float = np.inf,
) -> tuple[np.ndarray, float]:
    """``(centre (3,), radius m)``: the region's sample farthest from its rim samples (only samples within
    ``within_m`` of ``near``, when given), and that distance -- the largest disc of samples the region holds
    there; ``(nan, 0)`` for an empty region (or none near), ``inf`` without a rim."""
    region, rim = np.asarray(region, dtype=int), np.asarray(rim, dtype=int)
    if near is not None:
        region = region[np.linalg.norm(surface.points[region] - np.asarray(near), axis=1) <= within_m]
    if region.size == 0:
        return np.full(3, np.nan), 0.0
    if rim.size == 0:
        return surface.points[region[0]].copy(), np.inf
    dist, _ = cKDTree(surface.points[rim]).query(surface.points[region])
    k = int(np.argmax(dist))
    return surface.points[region[k]].copy(), float(dist[k])


def deviated_points(
    points: np.ndarray, normals_in: np.ndarray, tangents: np.ndarray, distance_m: float, n_points: int = 4
) -> np.ndarray:
    """(n, n_points, 3) points ``distance_m`` from each contact in its tangent plane, evenly around it (seed 003:
    four deviated points at 4 mm), starting along the first tangent (before projection onto the surface)."""
    nin = np.atleast_2d(normals_in)
    t1, t2 = tangent_frames(nin, tangents)
    a = 2 * np.pi * np.arange(n_points) / n_points
    d = np.cos(a)[None, :, None] * t1[:, None, :] + np.sin(a)[None, :, None] * t2[:, None, :]
    return np.atleast_2d(points)[:, None, :] + distance_m * d
