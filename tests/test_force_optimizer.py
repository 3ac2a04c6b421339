"""ForceOptimizer: golden optima derived by hand, infeasibility, argument checks, an independent solver."""

from __future__ import annotations

import clarabel
import numpy as np
import pytest
import scipy.optimize
import scipy.sparse as sp

from dexgym.grasp import (
    ForceOptimizer,
    contact_frames,
    grasp_matrix,
    in_cone,
    in_pyramid,
    internal_force_coordinates,
    pyramid_halfspaces,
)

MASS_KG, G_MS2 = 0.2, 9.81
WEIGHT_N = MASS_KG * G_MS2
GRAVITY_WRENCH = np.array([0.0, 0.0, -WEIGHT_N, 0.0, 0.0, 0.0])  # on the object, about its centre


def _antipodal_box(half_width_m: float = 0.03, tangent_hint=(0.0, 0.0, 1.0)):
    """Two fingers squeezing a box along x at (-a, 0, 0) and (a, 0, 0); t1 along ``tangent_hint``."""
    pts = np.array([[-half_width_m, 0.0, 0.0], [half_width_m, 0.0, 0.0]])
    frames = contact_frames(np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]), tangent_hints=[tangent_hint] * 2)
    return grasp_matrix(pts, frames, np.zeros(3)), frames


def _sphere_equator(n: int = 3, radius_m: float = 0.04):
    """n contacts 360/n degrees apart on a sphere's equator, normals inward, t1 = +z (up)."""
    ang = 2 * np.pi * np.arange(n) / n
    pts = radius_m * np.c_[np.cos(ang), np.sin(ang), np.zeros(n)]
    frames = contact_frames(-pts, tangent_hints=[[0.0, 0.0, 1.0]] * n)
    return grasp_matrix(pts, frames, np.zeros(3)), frames


def _random_instance(rng: np.random.Generator, n: int = 4, nj: int = 12, mu: float = 0.5):
    """Random contacts on a sphere (normals inward), a block-diagonal finger Jacobian, a feasible load."""
    p = rng.normal(size=(n, 3))
    p *= 0.03 / np.linalg.norm(p, axis=1, keepdims=True)
    g = grasp_matrix(p, contact_frames(-p), np.zeros(3))
    j = np.zeros((3 * n, nj))
    per = nj // n
    for i in range(n):
        j[3 * i : 3 * i + 3, per * i : per * (i + 1)] = rng.normal(size=(3, per)) * 0.05
    w = GRAVITY_WRENCH + np.r_[rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.005]
    return g, j, w, mu


# ---------------------------------------------------------------------------- golden optima
@pytest.mark.parametrize("method", ["lp", "socp"])
def test_antipodal_box_carrying_its_weight_needs_mg_over_mu(method):
    # Vertical balance: f_z,1 + f_z,2 = mg. Each |f_z,i| <= |f_t,i| <= mu f_n,i, so sum f_n >= mg/mu.
    # The moment balance about y forces f_z,1 = f_z,2 = mg/2, and f_i = (mg/(2 mu), mg/2, 0) -- along
    # the pyramid edge s_8 = [1, mu, 0] (t1 = +z), on the exact cone too -- attains the bound.
    mu = 0.4
    g, _ = _antipodal_box()
    sol = ForceOptimizer(2, 6, 8, method).solve(g, np.eye(6), GRAVITY_WRENCH, mu, 100.0)
    assert sol.status == "optimal" and sol.feasible and not sol.relaxed
    assert sol.objective == pytest.approx(WEIGHT_N / mu, rel=1e-6)
    np.testing.assert_allclose(sol.forces, [[WEIGHT_N / (2 * mu), WEIGHT_N / 2, 0.0]] * 2, atol=1e-5)
    np.testing.assert_allclose(sol.wrench_residual, 0.0, atol=1e-8)
    assert sol.solver == ("daqp" if method == "lp" else "clarabel")


def test_pyramid_turned_half_a_face_needs_the_inner_approximation():
    # t1 turned by pi/8 about the normal: gravity now points midway between two edges, where the
    # 8-sided pyramid reaches only mu cos(pi/8) f_n -> sum f_n = mg / (mu cos(pi/8)); the exact cone
    # is unchanged (mg/mu).
    mu, tilt = 0.4, np.pi / 8
    g, _ = _antipodal_box(tangent_hint=(0.0, np.sin(tilt), np.cos(tilt)))
    lp = ForceOptimizer(2, 6, 8, "lp").solve(g, np.eye(6), GRAVITY_WRENCH, mu, 100.0)
    socp = ForceOptimizer(2, 6, 8, "socp").solve(g, np.eye(6), GRAVITY_WRENCH, mu, 100.0)
    assert lp.objective == pytest.approx(WEIGHT_N / (mu * np.cos(np.pi / 8)), rel=1e-6)
    assert socp.objective == pytest.approx(WEIGHT_N / mu, rel=1e-6)


@pytest.mark.parametrize("method", ["lp", "socp"])
def test_three_contacts_on_a_sphere_equator_need_mg_over_mu(method):
    # Normals are horizontal, so each contact's vertical force is tangential: sum f_z = mg with
    # |f_z,i| <= mu f_n,i gives sum f_n >= mg/mu. f_i = (mg/(3 mu), mg/3, 0) attains it: the inward
    # normal forces of equal size cancel (120 deg apart), and the moments c_i x (mg/3) z sum to zero.
    mu = 0.5
    g, _ = _sphere_equator(3)
    sol = ForceOptimizer(3, 9, 8, method).solve(g, np.eye(9), GRAVITY_WRENCH, mu, 100.0)
    assert sol.status == "optimal" and sol.feasible
    assert sol.objective == pytest.approx(WEIGHT_N / mu, rel=1e-6)
    np.testing.assert_allclose(sol.forces[:, 0], WEIGHT_N / (3 * mu), rtol=1e-5)


def test_qp_with_identity_jacobian_by_hand():
    # J = I: tau = f and the objective is 1/2 |f|^2. Balance forces f_t1 = mg/2 at both contacts and
    # f_t2 = 0 (moments about y and z, force along y); f_n,1 = f_n,2 (force along x) and the pyramid
    # edge along t1 needs f_n >= (mg/2)/mu. So f_n = mg/(2 mu) and 1/2 |f|^2 = (mg/(2 mu))^2 + (mg/2)^2.
    mu = 0.4
    g, _ = _antipodal_box()
    for method in ("qp", "socp_qp"):
        sol = ForceOptimizer(2, 6, 8, method).solve(g, np.eye(6), GRAVITY_WRENCH, mu, 100.0)
        assert sol.status == "optimal"
        expected = (WEIGHT_N / (2 * mu)) ** 2 + (WEIGHT_N / 2) ** 2
        assert sol.objective == pytest.approx(expected, rel=1e-6)
        np.testing.assert_allclose(sol.tau, sol.forces.reshape(-1), atol=1e-12)
    # A torque offset tau_u = c shifts the objective to 1/2 |f + c|^2: with c = -f* the optimum is 0
    # at the same forces (they stay the only way to hold the box at minimal squeeze... and any
    # larger squeeze costs more), so the objective is 0 and tau = f* - f* = 0.
    f_star = np.tile([WEIGHT_N / (2 * mu), WEIGHT_N / 2, 0.0], 2)
    sol = ForceOptimizer(2, 6, 8, "qp").solve(g, np.eye(6), GRAVITY_WRENCH, mu, 100.0, tau_offset=-f_star)
    assert sol.objective == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(sol.forces.reshape(-1), f_star, atol=1e-5)


def test_torque_limits_and_margin_bind():
    # J = I, so |tau| <= tau_max - delta_tau caps every force component. The box needs f_n = mg/(2 mu)
    # = 2.4525 N at mu = 0.4: a limit of 3 N m holds, 3 N m with a 1 N m margin (2 N m) does not.
    mu = 0.4
    g, _ = _antipodal_box()
    opt = ForceOptimizer(2, 6, 8, "lp")
    ok = opt.solve(g, np.eye(6), GRAVITY_WRENCH, mu, 3.0, tau_margin=0.5)
    assert ok.feasible and np.abs(ok.tau).max() <= 2.5 + 1e-9
    bad = opt.solve(g, np.eye(6), GRAVITY_WRENCH, mu, 3.0, tau_margin=1.0)
    assert bad.status == "infeasible" and not bad.feasible and bad.relaxed
    assert bad.torque_excess.max() > 0 or np.abs(bad.wrench_residual).max() > 1e-3
    with pytest.raises(ValueError, match="tau_margin exceeds tau_max"):
        opt.solve(g, np.eye(6), GRAVITY_WRENCH, mu, 3.0, tau_margin=4.0)


@pytest.mark.parametrize("method", ["qp", "lp", "socp", "socp_qp"])
@pytest.mark.parametrize("mu", [0.0, 1e-6])
def test_vertical_load_without_friction_is_infeasible(method, mu):
    # Horizontal normals: only friction can carry the weight. mu = 0 cannot; mu = 1e-6 needs
    # f_n = mg/(2 mu) ~ 1e6 N, beyond the 100 N m torque limit of J = I.
    g, _ = _antipodal_box()
    sol = ForceOptimizer(2, 6, 8, method).solve(g, np.eye(6), GRAVITY_WRENCH, mu, 100.0)
    assert sol.status == "infeasible" and not sol.feasible and sol.relaxed
    assert sol.solve_time_s > 0 and sol.iterations is not None and sol.iterations > 0
    # The least-infeasible forces respect the cones and the limits (slack only on the balance):
    # the weight stays (nearly) unbalanced.
    assert sol.wrench_residual[2] < -0.5 * WEIGHT_N
    cone_ok = in_cone(sol.forces, mu, tol=1e-6) if method.startswith("socp") else in_pyramid(sol.forces, mu, 8, 1e-6)
    assert cone_ok.all()
    assert np.abs(sol.tau).max() <= 100.0 + 1e-6


@pytest.mark.parametrize("method", ["qp", "lp"])
def test_infeasibility_is_reported_by_daqp_without_a_second_solver(method):
    # The torque-limited box of test_torque_limits_and_margin_bind: DAQP's own infeasibility exit is
    # reported, with relax=False at once (no forces), by default with Clarabel's least-infeasible forces.
    g, _ = _antipodal_box()
    opt = ForceOptimizer(2, 6, 8, method)
    quick = opt.solve(g, np.eye(6), GRAVITY_WRENCH, 0.4, 3.0, tau_margin=1.0, relax=False)
    assert quick.status == "infeasible" and not quick.feasible and not quick.relaxed
    assert quick.solver == "daqp" and quick.solver_status == {"daqp": "infeasible"}
    assert np.all(np.isnan(quick.forces)) and quick.solve_time_s > 0
    full = opt.solve(g, np.eye(6), GRAVITY_WRENCH, 0.4, 3.0, tau_margin=1.0)
    assert full.status == "infeasible" and full.relaxed and full.solver == "clarabel"
    assert set(full.solver_status) == {"daqp", "clarabel_relaxed"}  # no non-relaxed Clarabel solve
    # the same forces as a problem that reaches the relaxation through Clarabel's own verdict
    direct = ForceOptimizer(2, 6, 8, method)._solve_clarabel(
        opt._validate(g, np.eye(6), GRAVITY_WRENCH, 0.4, 3.0, None, 1.0)
    )
    np.testing.assert_allclose(full.forces, direct.forces, atol=1e-9)
    ok = opt.solve(g, np.eye(6), GRAVITY_WRENCH, 0.4, 3.0, tau_margin=0.5, relax=False)
    assert ok.feasible and ok.status == "optimal"  # relax changes nothing for a feasible problem


# ---------------------------------------------------------------------------- agreement and structure
def _reference(g, j, w, mu, tau_max, objective: str, n_edges: int = 8) -> float:
    """The same problem built here independently and solved by Clarabel at tight tolerances."""
    n = g.shape[1] // 3
    nf = 3 * n
    faces = np.zeros((n * n_edges, nf))
    for i in range(n):
        faces[i * n_edges : (i + 1) * n_edges, 3 * i : 3 * i + 3] = pyramid_halfspaces(mu, n_edges)
    a = np.vstack([g, j.T, -j.T, faces])
    b = np.r_[-w, np.full(2 * j.shape[1], tau_max), np.zeros(n * n_edges)]
    cones = [clarabel.ZeroConeT(6), clarabel.NonnegativeConeT(2 * j.shape[1] + n * n_edges)]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-11
    if objective == "torque":
        p, q = sp.csc_matrix(np.triu(j @ j.T)), np.zeros(nf)
    else:
        p, q = sp.csc_matrix((nf, nf)), np.tile([1.0, 0.0, 0.0], n)
    res = clarabel.DefaultSolver(p, q, sp.csc_matrix(a), b, cones, settings).solve()
    assert str(res.status) == "Solved"
    return float(res.obj_val)


def test_qp_and_lp_agree_with_an_independent_solver_and_reuse_their_structure():
    rng = np.random.default_rng(11)
    qp, lp = ForceOptimizer(4, 12, 8, "qp"), ForceOptimizer(4, 12, 8, "lp")
    socp = ForceOptimizer(4, 12, 8, "socp")
    n_checked = 0
    for k in range(40):
        g, j, w, _ = _random_instance(rng)
        mu = 0.3 + 0.4 * (k % 3)  # the pyramid rows are rewritten when mu changes
        s_lp = lp.solve(g, j, w, mu, 10.0)
        if not s_lp.feasible:
            continue
        s_qp = qp.solve(g, j, w, mu, 10.0)
        assert s_qp.status == "optimal" and s_qp.solver == "daqp"
        assert s_qp.objective == pytest.approx(_reference(g, j, w, mu, 10.0, "torque"), rel=1e-6, abs=1e-12)
        assert s_lp.objective == pytest.approx(_reference(g, j, w, mu, 10.0, "normal"), rel=1e-6)
        assert in_pyramid(s_lp.forces, mu, 8, tol=1e-6).all()
        # the exact cone contains the pyramid: never a larger optimum
        assert socp.solve(g, j, w, mu, 10.0).objective <= s_lp.objective * (1 + 1e-6)
        n_checked += 1
    assert n_checked >= 20


def test_lp_in_force_coordinates_equals_the_seed_003_lambda_lp():
    # Seed 003 solves over lambda in f = -G^+ w + E lambda; we solve over f with G f = -w. Solve the
    # lambda-form here (scipy HiGHS) and compare: same optimum, and our f decomposes exactly.
    rng = np.random.default_rng(5)
    g, j, w, mu = _random_instance(rng, n=5, nj=15)
    sol = ForceOptimizer(5, 15, 8, "lp").solve(g, j, w, mu, 10.0)
    assert sol.feasible
    f_p, e, lam, residual = internal_force_coordinates(g, w, sol.forces)
    assert e.shape == (15, 9) and residual < 1e-9
    faces = np.kron(np.eye(5), pyramid_halfspaces(mu, 8))
    c = np.tile([1.0, 0.0, 0.0], 5)
    a_ub = np.vstack([faces @ e, j.T @ e, -j.T @ e])
    b_ub = np.r_[-faces @ f_p, 10.0 - j.T @ f_p, 10.0 + j.T @ f_p]
    res = scipy.optimize.linprog(c @ e, A_ub=a_ub, b_ub=b_ub, bounds=(None, None))
    assert res.status == 0
    assert sol.objective == pytest.approx(c @ f_p + res.fun, rel=1e-7)


def test_batch_equals_single_solves_and_results_are_independent_copies():
    rng = np.random.default_rng(2)
    insts = [_random_instance(rng) for _ in range(5)]
    opt = ForceOptimizer(4, 12, 8, "qp")
    batch = opt.solve_batch(
        np.stack([i[0] for i in insts]), np.stack([i[1] for i in insts]), np.stack([i[2] for i in insts]), 0.5, 10.0
    )
    singles = [opt.solve(g, j, w, mu, 10.0) for g, j, w, mu in insts]
    assert len(batch) == 5
    for b, s in zip(batch, singles, strict=True):
        assert b.status == s.status
        np.testing.assert_allclose(b.forces, s.forces, atol=1e-12)
    assert not np.shares_memory(batch[0].forces, batch[1].forces)


def test_singular_hessian_from_more_contacts_than_actuated_joints():
    # 5 contacts but only 12 joint coordinates (J J^T of rank 12 < 15): the torque objective is flat
    # along N(J^T); DAQP's proximal iterations still find the optimum value.
    rng = np.random.default_rng(9)
    for _ in range(5):
        g, _, w, mu = _random_instance(rng, n=5, nj=15)
        j = rng.normal(size=(15, 12)) * 0.05
        sol = ForceOptimizer(5, 12, 8, "qp").solve(g, j, w, mu, 10.0)
        if sol.feasible:
            assert sol.objective == pytest.approx(_reference(g, j, w, mu, 10.0, "torque"), rel=1e-5, abs=1e-10)


# ---------------------------------------------------------------------------- argument checks
def test_bad_arguments_raise_clear_value_errors():
    g, _ = _antipodal_box()
    opt = ForceOptimizer(2, 6, 8, "qp")
    j = np.eye(6)
    with pytest.raises(ValueError, match=r"G must have shape \(6, 6\)"):
        opt.solve(g[:5], j, GRAVITY_WRENCH, 0.5, 1.0)
    with pytest.raises(ValueError, match=r"J must have shape \(6, 6\)"):
        opt.solve(g, j[:, :5], GRAVITY_WRENCH, 0.5, 1.0)
    with pytest.raises(ValueError, match="mu must be finite and non-negative"):
        opt.solve(g, j, GRAVITY_WRENCH, -0.1, 1.0)
    bad_g = g.copy()
    bad_g[0, 0] = np.nan
    with pytest.raises(ValueError, match="G must be finite"):
        opt.solve(bad_g, j, GRAVITY_WRENCH, 0.5, 1.0)
    bad_w = GRAVITY_WRENCH.copy()
    bad_w[2] = np.inf
    with pytest.raises(ValueError, match="w must be finite"):
        opt.solve(g, j, bad_w, 0.5, 1.0)
    with pytest.raises(ValueError, match="tau_offset must be finite"):
        opt.solve(g, j, GRAVITY_WRENCH, 0.5, 1.0, tau_offset=np.r_[np.nan, np.zeros(5)])
    with pytest.raises(ValueError, match="tau_max must be"):
        opt.solve(g, j, GRAVITY_WRENCH, 0.5, -1.0)
    with pytest.raises(ValueError, match="tau_offset must have shape"):
        opt.solve(g, j, GRAVITY_WRENCH, 0.5, 1.0, tau_offset=np.zeros(3))
    with pytest.raises(ValueError, match="method="):
        ForceOptimizer(2, 6, 8, "newton")
    with pytest.raises(ValueError, match="n_edges must be an integer >= 3"):
        ForceOptimizer(2, 6, 2)
    with pytest.raises(ValueError, match="n_contacts must be an integer >= 1"):
        ForceOptimizer(0, 6)
    # the Clarabel path validates the same way
    with pytest.raises(ValueError, match="G must be finite"):
        ForceOptimizer(2, 6, 8, "socp").solve(bad_g, j, GRAVITY_WRENCH, 0.5, 1.0)
