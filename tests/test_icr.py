"""Independent contact regions (dexgym.grasp.icr) on cases checked by hand, and their guarantee."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from dexgym.grasp import force_closure, grasp_matrix
from dexgym.grasp.icr import (
    FORCE,
    PLANAR,
    PLANAR_FORCE,
    WRENCH,
    edge_wrenches,
    icr_constraints,
    independent_contact_regions,
    largest_inscribed_disc,
)
from dexgym.grasp.quality import ferrari_canny_epsilon, q_distance
from dexgym.grasp.surface import SampledSurface, sample_surface
from dexgym.objects import ObjectSpec

MU = 0.3


def _circle(radius: float, n: int = 3600) -> SampledSurface:
    a = 2 * np.pi * np.arange(n) / n
    normals = np.stack([np.cos(a), np.sin(a), 0 * a], axis=1)
    return SampledSurface(radius * normals, normals, 2 * np.pi * radius / n, 2 * np.pi * radius / n)


def _planar_contacts(radius: float, angles_deg: list[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = np.radians(angles_deg)
    p = np.stack([radius * np.cos(a), radius * np.sin(a), 0 * a], axis=1)
    t = np.stack([-np.sin(a), np.cos(a), 0 * a], axis=1)
    return p, -p / radius, t


def _half_arc_deg(region: np.ndarray, n: int = 3600) -> float:
    return 0.5 * len(region) * 360.0 / n


def test_two_antipodal_contacts_on_a_sphere_grow_caps_of_half_angle_atan_mu():
    # Force space (two contacts cannot resist a torque about the line through them). By hand: the contacts keep
    # closure while the chord between them stays inside both cones (Nguyen): caps of half-angle atan(mu) along
    # the pyramid's edges, atan(mu cos(pi/8)) between them (the 8-sided pyramid is inscribed in the cone).
    r = 0.035
    surf = sample_surface(ObjectSpec("s", "sphere", (r,), 0.1), spacing_m=0.0007)
    pts = np.array([[r, 0.0, 0.0], [-r, 0.0, 0.0]])
    res = independent_contact_regions(
        surf, pts, -pts / r, np.array([[0.0, 1.0, 0.0]] * 2), MU, np.zeros(3), selection=FORCE, search_fraction=1e-6
    )
    assert res.force_closure
    p = surf.points[res.regions[0]]
    polar = np.degrees(np.arccos(np.clip(p[:, 0] / r, -1.0, 1.0)))
    cap = np.degrees(np.arctan(MU))
    assert polar.max() <= cap + 1e-6  # never beyond the cap
    along_t1 = np.abs(p[:, 2]) < 1e-3
    reach = np.degrees(np.arctan2(np.abs(p[along_t1, 1]), p[along_t1, 0])).max()
    assert reach == pytest.approx(cap, abs=0.3)  # reaches it along an edge (sample spacing 1.1 deg)
    inscribed = np.degrees(res.inscribed_radius_m[0] / r)
    assert inscribed == pytest.approx(np.degrees(np.arctan(MU * np.cos(np.pi / 8))), abs=0.3)


@pytest.mark.parametrize("mu", [0.0, MU])
def test_three_planar_contacts_120_deg_apart_grow_arcs_of_30_deg_plus_atan_mu(mu):
    # Planar forces: three contact cones of half-angle atan(mu) 120 deg apart positively span the plane until a gap
    # between neighbouring cones reaches 180 deg: each contact may turn by 30 deg + atan(mu) (frictionless: 30 deg).
    r = 0.03
    surf = _circle(r)
    p, n, t = _planar_contacts(r, [0.0, 120.0, 240.0])
    res = independent_contact_regions(surf, p, n, t, mu, np.zeros(3), selection=PLANAR_FORCE, search_fraction=1e-6)
    expected = 30.0 + np.degrees(np.arctan(mu))
    for region in res.regions:
        assert _half_arc_deg(region) == pytest.approx(expected, abs=0.15)


def test_two_antipodal_planar_contacts_in_wrench_space_by_hand():
    # Planar wrench (f_x, f_y, m_z), contacts at 0 and 180 deg on a disc. The hull of the four edge wrenches is a
    # tetrahedron; an edge of the contact turned by alpha stays beyond its three facets while sin(alpha) < mu /
    # (1 + mu^2) -- whatever the torque scale. That is inside Nguyen's exact caps (atan mu), as it must be.
    r = 0.03
    surf = _circle(r)
    p, n, t = _planar_contacts(r, [0.0, 180.0])
    for length in (r, 2.5 * r):
        res = independent_contact_regions(
            surf, p, n, t, MU, np.zeros(3), torque_scale_m=length, selection=PLANAR, search_fraction=1e-6
        )
        half = np.degrees(np.arcsin(MU / (1 + MU * MU)))
        for region in res.regions:
            assert _half_arc_deg(region) == pytest.approx(half, abs=0.15)
            assert _half_arc_deg(region) < np.degrees(np.arctan(MU))


def test_any_contacts_drawn_from_the_regions_keep_force_closure_and_the_search_ball():
    # A five-contact grasp of a cylinder in the full wrench space: draw one point from each region, 200 times.
    spec = ObjectSpec("c", "cylinder", (0.03, 0.065), 0.15)
    surf = sample_surface(spec, 0.002)
    az = np.radians([180.0, 20.0, -10.0, 10.0, -20.0])
    z = np.array([0.0, 0.03, 0.01, -0.01, -0.03])
    pts = np.stack([0.03 * np.cos(az), 0.03 * np.sin(az), z], axis=1)
    normals = -np.stack([np.cos(az), np.sin(az), 0 * az], axis=1)
    tangents = np.tile([0.0, 0.0, 1.0], (5, 1))
    res = independent_contact_regions(surf, pts, normals, tangents, MU, np.zeros(3), torque_scale_m=0.03)
    assert res.force_closure and res.rho > 0
    assert all(r.size > 1 for r in res.regions)
    rng = np.random.default_rng(0)
    for _ in range(200):
        pick = np.array([rng.choice(r) for r in res.regions])
        p, n = surf.points[pick], -surf.normals[pick]
        w = np.concatenate(
            [edge_wrenches(p[i : i + 1], n[i : i + 1], tangents[i], MU, 8, np.zeros(3), 0.03)[0] for i in range(5)]
        )
        assert q_distance(w) <= -res.rho + 1e-9  # the new hull holds the search ball of radius rho
        frames = np.stack([n, tangents, np.cross(n, tangents)], axis=1)
        assert force_closure(grasp_matrix(p, frames, np.zeros(3)), MU).force_closure


def test_regions_shrink_as_the_search_ball_grows():
    r = 0.03
    surf = _circle(r)
    p, n, t = _planar_contacts(r, [0.0, 120.0, 240.0])
    sizes = [
        len(
            independent_contact_regions(
                surf, p, n, t, MU, np.zeros(3), selection=PLANAR_FORCE, search_fraction=f
            ).regions[0]
        )
        for f in (0.1, 0.5, 0.9)
    ]
    assert sizes[0] > sizes[1] > sizes[2] >= 1


def test_some_wrench_beyond_every_shifted_facet_is_not_enough():
    # Why condition (*) is asked per wrench: three points each beyond some side of a square shifted to the origin
    # (x > 0.5, x < -0.5, y > 0.5, y < -0.5 all covered) whose hull still leaves the origin outside.
    w = np.array([[2.0, 10.0], [-2.0, 10.0], [100.0, -0.6]])
    assert (w[:, 0] > 0.5).any() and (w[:, 0] < -0.5).any() and (w[:, 1] > 0.5).any() and (w[:, 1] < -0.5).any()
    assert ferrari_canny_epsilon(np.vstack([w, w + 1e-3])) == 0.0
    hull = ConvexHull(w)
    assert np.any(hull.equations[:, -1] > 0)  # the origin violates a facet: outside


def test_a_grasp_without_closure_has_no_regions():
    surf = sample_surface(ObjectSpec("s", "sphere", (0.035,), 0.1), 0.003)
    pts = np.array([[0.035, 0.0, 0.0], [-0.035, 0.0, 0.0]])
    res = independent_contact_regions(surf, pts, -pts / 0.035, np.array([[0, 1.0, 0]] * 2), MU, np.zeros(3))
    assert not res.force_closure  # two hard fingers never resist a torque about their axis (full wrench space)
    assert all(r.size == 0 for r in res.regions)


def test_largest_inscribed_disc_of_a_planar_arc():
    r = 0.03
    surf = _circle(r)
    p, n, t = _planar_contacts(r, [0.0, 120.0, 240.0])
    res = independent_contact_regions(surf, p, n, t, 0.0, np.zeros(3), selection=PLANAR_FORCE, search_fraction=1e-6)
    centre, radius = largest_inscribed_disc(surf, res.regions[0], res.boundaries[0])
    chord = 2 * r * np.sin(np.radians(30.0) / 2)  # the rim is 30 deg away (chord length)
    assert radius == pytest.approx(chord, rel=0.01)
    assert np.linalg.norm(centre - p[0]) < 2 * surf.spacing_m
    assert res.inscribed_radius_m[0] == pytest.approx(chord, rel=0.01)


def test_bad_arguments_are_refused():
    p, n, t = _planar_contacts(0.03, [0.0, 180.0])
    with pytest.raises(ValueError, match="search_fraction"):
        icr_constraints(p, n, t, MU, np.zeros(3), search_fraction=0.0)
    with pytest.raises(ValueError, match="mu"):
        icr_constraints(p, n, t, -1.0, np.zeros(3))
    with pytest.raises(ValueError, match="normals"):
        SampledSurface(np.zeros((2, 3)), np.zeros((2, 3)), 1.0, 0.001)
    assert WRENCH.shape == (6, 6)
