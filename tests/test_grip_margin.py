"""The grip-margin problems (dexgym.grasp.grip_margin) against optima derived by hand."""

from __future__ import annotations

import numpy as np
import pytest

from dexgym.grasp import contact_frames, grasp_matrix
from dexgym.grasp.grip_margin import GripMarginOptimizer

MASS_KG, G_MS2 = 0.2, 9.81
WEIGHT_N = MASS_KG * G_MS2
GRAVITY_WRENCH = np.array([0.0, 0.0, -WEIGHT_N, 0.0, 0.0, 0.0])
COS8 = np.cos(np.pi / 8)


def _antipodal_box(half_width_m: float = 0.03):
    """Two fingers squeezing along x at (-a, 0, 0) and (a, 0, 0); t1 = +z (gravity along a pyramid edge)."""
    pts = np.array([[-half_width_m, 0.0, 0.0], [half_width_m, 0.0, 0.0]])
    frames = contact_frames(np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]), tangent_hints=[(0.0, 0.0, 1.0)] * 2)
    return grasp_matrix(pts, frames, np.zeros(3))


def _face_distance(f_n: float, f_t: float, mu: float) -> float:
    """Distance (N) of (f_n, f_t along an edge) from the nearest face of the 8-sided pyramid.

    The nearest faces are half a face (pi/8) from the edge: face normal (-mu cos(pi/8), cos(pi/8), ...)
    normalised by sqrt(1 + mu^2 cos^2(pi/8)), so the distance is (mu cos(pi/8) f_n - cos(pi/8) f_t) / norm.
    """
    return (mu * COS8 * f_n - COS8 * f_t) / np.sqrt(1.0 + (mu * COS8) ** 2)


@pytest.mark.parametrize("grip_n", [1.5, 3.0])
def test_margin_at_a_grip_splits_the_weight_and_squeezes_evenly(grip_n):
    # By symmetry each contact carries mg/2 along t1 and f_n = grip (sum f_n = 2 grip): the margin
    # is the face distance of (grip, mg/2) at both contacts.
    mu = 0.5
    sol = GripMarginOptimizer(2, 6).solve(
        _antipodal_box(), np.eye(6), GRAVITY_WRENCH, mu, np.full(6, 100.0), grip_n=grip_n
    )
    assert sol.feasible and sol.status == "optimal"
    np.testing.assert_allclose(sol.forces, [[grip_n, WEIGHT_N / 2, 0.0]] * 2, atol=1e-4)
    assert sol.grip_n == pytest.approx(grip_n, abs=1e-9)
    assert sol.margin_n == pytest.approx(_face_distance(grip_n, WEIGHT_N / 2, mu), abs=1e-4)


@pytest.mark.parametrize("margin_n", [0.0, 0.2])
def test_least_grip_for_a_margin_is_the_seed_003_lp_on_shrunk_pyramids(margin_n):
    # margin 0: sum f_n = mg/mu (the seed-003 LP's optimum); margin t: each f_n solves
    # _face_distance(f_n, mg/2) = t, i.e. f_n = (mg/2 + t sqrt(1 + mu^2 cos^2) / cos) / mu.
    mu = 0.5
    sol = GripMarginOptimizer(2, 6).solve(
        _antipodal_box(), np.eye(6), GRAVITY_WRENCH, mu, np.full(6, 100.0), margin_n=margin_n
    )
    f_n = (WEIGHT_N / 2 + margin_n * np.sqrt(1.0 + (mu * COS8) ** 2) / COS8) / mu
    assert sol.feasible
    assert sol.grip_n == pytest.approx(f_n, rel=1e-4)
    assert sol.margin_n == pytest.approx(margin_n, abs=1e-5)


def test_without_friction_a_vertical_load_has_no_margin_and_no_least_grip():
    opt = GripMarginOptimizer(2, 6)
    g = _antipodal_box()
    at_grip = opt.solve(g, np.eye(6), GRAVITY_WRENCH, 0.0, np.full(6, 100.0), grip_n=3.0)
    assert at_grip.feasible and at_grip.margin_n < 0  # balanced only outside the (degenerate) cones
    least = opt.solve(g, np.eye(6), GRAVITY_WRENCH, 0.0, np.full(6, 100.0), margin_n=0.0)
    assert not least.feasible and np.isnan(least.grip_n)


def test_torque_limits_bound_the_grip():
    # J = I: every force component is a joint torque; a 2 N limit caps f_n at 2 N, so grip 3 N is
    # infeasible while grip 1.5 N is not.
    opt = GripMarginOptimizer(2, 6)
    g = _antipodal_box()
    assert not opt.solve(g, np.eye(6), GRAVITY_WRENCH, 0.5, np.full(6, 2.0), grip_n=3.0).feasible
    assert opt.solve(g, np.eye(6), GRAVITY_WRENCH, 0.5, np.full(6, 2.0), grip_n=1.5).feasible


def test_bad_arguments_raise():
    opt = GripMarginOptimizer(2, 6)
    g = _antipodal_box()
    with pytest.raises(ValueError, match="exactly one"):
        opt.solve(g, np.eye(6), GRAVITY_WRENCH, 0.5, np.full(6, 100.0))
    with pytest.raises(ValueError, match="expected"):
        opt.solve(g[:, :3], np.eye(6), GRAVITY_WRENCH, 0.5, np.full(6, 100.0), grip_n=1.0)
    with pytest.raises(ValueError, match="rho"):
        GripMarginOptimizer(2, 6, rho=0.0)
