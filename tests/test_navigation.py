"""Navigation functions (seed 003, eqs. 9.8-9.9): B-splines, gradients against finite differences,
a sphere world checked by hand, the learning, and the shipped models."""

from __future__ import annotations

import numpy as np
import pytest

from dexgym.planner.navigation import (
    BSplineObstacle,
    NavigationFunction,
    NFReachModel,
    SphereObstacle,
    TensorBSpline,
    bspline_basis,
    clamped_knots,
    fit_nf_model,
    integrate_reach,
)


def _fd_gradient(f, z: np.ndarray, h: float = 1e-6) -> np.ndarray:
    g = np.zeros_like(z)
    for i in range(len(z)):
        dz = np.zeros_like(z)
        dz[i] = h
        g[i] = (f(z + dz) - f(z - dz)) / (2 * h)
    return g


def test_bspline_basis_partition_of_unity_and_derivatives():
    knots = clamped_knots(-1.0, 2.0, 7)
    x = np.linspace(-1.0, 2.0, 301)
    b, db = bspline_basis(x, knots)
    np.testing.assert_allclose(b.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(b >= -1e-15)
    h = 1e-6
    inner = x[1:-1]
    fd = (bspline_basis(inner + h, knots)[0] - bspline_basis(inner - h, knots)[0]) / (2 * h)
    np.testing.assert_allclose(db[1:-1], fd, atol=1e-5)


def test_tensor_spline_point_evaluation_matches_the_design_matrix_and_its_bound():
    rng = np.random.default_rng(0)
    sp = TensorBSpline(np.array([-1.0, -2.0, -0.5]), np.array([2.0, 1.0, 0.5]), 5, rng.normal(size=125))
    z = rng.uniform([-1.2, -2.2, -0.6], [2.2, 1.2, 0.6], (100, 3))
    value, grad = sp.design(z)
    for i, zi in enumerate(z):
        v, g = sp.value_and_gradient(zi)
        assert v == pytest.approx(value[i] @ sp.coefficients, abs=1e-12)
        np.testing.assert_allclose(g, grad[i] @ sp.coefficients, atol=1e-12)
    inside = rng.uniform(sp.lo, sp.hi, (2000, 3))
    assert np.max(np.linalg.norm(sp.gradient(inside), axis=1)) <= sp.gradient_bound() + 1e-9


@pytest.mark.parametrize("with_spline", [False, True])
def test_nf_gradient_matches_finite_differences(with_spline):
    rng = np.random.default_rng(1)
    obstacles = [SphereObstacle((0.0, 0.0, 0.0), 5.0, bound=True), SphereObstacle((1.5, 0.3, -0.2), 0.6)]
    if with_spline:
        sp = TensorBSpline(np.full(3, -4.0), np.full(3, 4.0), 5, 0.3 * rng.normal(size=125))
        obstacles.append(BSplineObstacle(sp))
    for k in (2, 3, 5):
        nf = NavigationFunction(np.array([-1.0, 0.5, 0.2]), obstacles, k=k)
        for _ in range(10):
            z = rng.uniform(-2.5, 2.5, 3)
            if any(o.value(z) <= 0.05 for o in obstacles[:2]):
                continue
            np.testing.assert_allclose(nf.gradient(z), _fd_gradient(nf.value, z), rtol=1e-5, atol=1e-8)


def test_sphere_world_by_hand():
    """A disc world of radius 4 with one disc obstacle (centre (2, 0), radius 0.5), the goal at the origin, k = 4."""
    boundary = SphereObstacle((0.0, 0.0), 4.0, bound=True)
    obstacle = SphereObstacle((2.0, 0.0), 0.5)
    nf = NavigationFunction(np.zeros(2), [boundary, obstacle], k=4)
    # eq. 9.9 by hand: 0 at the goal, 1 on every boundary (beta = 0 there: phi = gamma / gamma)
    assert nf.value(np.zeros(2)) == 0.0
    for p in ([4.0, 0.0], [0.0, -4.0], [2.5, 0.0], [2.0, 0.5]):
        assert nf.value(np.array(p)) == pytest.approx(1.0)
    # at z = (0, 1): gamma = 1, beta = (16 - 1)(4 + 1 - 0.25) = 71.25; grad gamma = (0, 2),
    # grad beta = -2 z * 4.75 + 15 * 2 (z - c) = (0, -9.5) + (-60, 30) = (-60, 20.5)
    z = np.array([0.0, 1.0])
    beta, gbeta = nf.beta(z)
    assert beta == pytest.approx(71.25)
    np.testing.assert_allclose(gbeta, [-60.0, 20.5])
    expected = (1 + 71.25) ** (-1.25) * (71.25 * np.array([0.0, 2.0]) - 0.25 * np.array([-60.0, 20.5]))
    np.testing.assert_allclose(nf.gradient(z), expected)

    def flow(z0: np.ndarray, steps: int = 1500, dt: float = 0.02) -> np.ndarray:
        z = z0.copy()
        for _ in range(steps):
            g = nf.gradient(z)
            speed = min(1.0, 5.0 * float(np.linalg.norm(z)))  # eq. 9.8 with a positive (normalising) gain
            z = z - dt * speed * g / max(np.linalg.norm(g), 1e-12)
            assert obstacle.value(z) > 0 and boundary.value(z) > 0  # never inside an obstacle
            if z @ z < 1e-4:
                break
        return z

    # from the side and from behind the obstacle (slightly off its axis): to the goal
    for z0 in ([0.5, 3.2], [-3.0, -1.0], [3.4, 0.05], [3.4, -0.05]):
        assert np.linalg.norm(flow(np.array(z0))) < 0.05
    # exactly on the axis behind the obstacle the flow stays on the axis (the symmetry), stopped by the
    # saddle between obstacle and boundary: the measure-zero set a navigation function may not avoid
    end = flow(np.array([3.4, 0.0]), steps=500)
    assert end[1] == 0.0 and end[0] > 2.5


def _curved_demos(n: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Paths in 6-D whose first three coordinates bow out (a half sine) on the way to goals near the origin."""
    out = []
    for _ in range(n):
        start = np.array([3.0, 0.0, 0.0, 0.2, 0.0, 0.0]) + rng.normal(0, 0.05, 6)
        goal = np.array([0.0, 0.0, 0.0, 0.0, 0.1, 0.0]) + rng.normal(0, 0.1, 6)
        s = np.linspace(0.0, 1.0, 60)[:, None]
        bow = np.sin(np.pi * s) * np.array([0.0, 1.2, 0.4, 0.0, 0.0, 0.0])
        out.append(start + s * (goal - start) + bow)
    return out


def test_fit_reproduces_curved_demonstrations_and_converges(tmp_path):
    rng = np.random.default_rng(2)
    train, test = _curved_demos(30, rng), _curved_demos(8, rng)
    model = fit_nf_model(train, "toy", durations_s=[2.0] * len(train))
    assert model.info["explained_variance_3"] > 0.95

    def resample(p: np.ndarray, k: int = 40) -> np.ndarray:
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        s /= s[-1]
        return np.stack([np.interp(np.linspace(0, 1, k), s, p[:, j]) for j in range(p.shape[1])], axis=1)

    nf_err, line_err = [], []
    for demo in test:
        path, ok = integrate_reach(model, demo[0], demo[-1], max_s=10.0)
        assert ok
        line = demo[0] + np.linspace(0, 1, 40)[:, None] * (demo[-1] - demo[0])
        zd = resample(model.project(demo))
        nf_err.append(np.mean(np.linalg.norm(resample(model.project(path)) - zd, axis=1)))
        line_err.append(np.mean(np.linalg.norm(model.project(line) - zd, axis=1)))
    assert np.mean(nf_err) < 0.5 * np.mean(line_err)
    model.save(tmp_path / "toy.npz")
    again = NFReachModel.load(tmp_path / "toy.npz")
    x, goal = test[0][5], test[0][-1]
    np.testing.assert_array_equal(again.velocity(x, goal, 1.0), model.velocity(x, goal, 1.0))
    assert again.relative == model.relative and again.k == model.k


def test_model_velocity_follows_the_navigation_function():
    """The commanded synergy rate is along -grad phi of eq. 9.9 (a positive multiple) and phi decreases."""
    rng = np.random.default_rng(3)
    model = fit_nf_model(_curved_demos(20, rng), "toy")
    demo = _curved_demos(1, rng)[0]
    goal = demo[-1]
    nf = model.navigation_function(model.project(goal))
    x = demo[0].copy()
    last = np.inf
    for step in range(60):
        v = model.velocity(x, goal, step * 0.04)
        z = model.project(x)
        zdot = v @ model.components.T
        g = nf.gradient(z)
        cos = -zdot @ g / (np.linalg.norm(zdot) * np.linalg.norm(g))
        assert cos == pytest.approx(1.0, abs=1e-9)
        phi = nf.value(z)
        assert phi <= last + 1e-12
        last = phi
        x = x + 0.04 * v


@pytest.mark.parametrize("name", ["cylinder", "bottle", "sphere", "box"])
def test_shipped_models_converge_from_a_fresh_start(name):
    from dexgym.planner.nf_models import generate_demonstrations, load_nf_model

    model = load_nf_model(name)
    assert model.n_z == 3 and model.info["training_starts_converged"] == model.info["demonstrations"]
    demo = generate_demonstrations(name, 1, seed=987)[0]  # a start and a goal not trained on
    path, ok = integrate_reach(model, demo.x[0], demo.x_reach[-1])
    assert ok
    assert model.in_trained_region(demo.x[0])
