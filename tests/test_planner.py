"""The seed-002 grasp NLP and its sensitivities: planned grasps satisfy their constraints (checked with the numpy
kinematics and dexgym.grasp, independently of the CasADi expressions), dx*/da matches finite differences of
re-solved optima, and the predictor-corrector tracks the re-solved path."""

from __future__ import annotations

import numpy as np
import pytest

from dexgym.grasp import grasp_matrix, joint_range_index, manipulability
from dexgym.hands import make_hand
from dexgym.kinematics import HandKinematics
from dexgym.objects import ObjectSpec, make_object
from dexgym.planner import GraspNLP, KKTSensitivity, NLPOptions, SynergyActuation
from dexgym.planner.contacts import rolling_residual
from dexgym.planner.manipulation import SensitivityPlanner
from dexgym.planner.pose import angles_of, rotation
from dexgym.planner.surfaces import NP, make_surface
from dexgym.starts.in_hand import InHandStarts

#: the seed-002 cylinder's axis along the wrist y axis (object z -> palm y)
ROT0 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
A0 = np.array([-0.06, 0.0, 0.20, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def hand():
    return make_hand("dlr_hit2")


@pytest.fixture(scope="module")
def nlp(hand):
    return GraspNLP(hand, make_object("cylinder"), options=NLPOptions(joint_margin_rad=np.deg2rad(0.5)))


@pytest.fixture(scope="module")
def grasp(nlp):
    p = nlp.parameters(A0, ROT0)
    sol = nlp.solve(p, nlp.initial_guess(nlp.nominal_posture(), p))
    assert sol.success, sol.status
    return sol


# ---------------------------------------------------------------------- surfaces and poses
@pytest.mark.parametrize("name", ["cylinder", "sphere", "box"])
def test_surface_points_normals_and_distances(name):
    obj = make_object(name)
    rng = np.random.default_rng(0)
    guesses = rng.normal(size=(5, 3)) * 0.1
    surf = make_surface(obj, guesses)
    for i in range(5):
        lo, hi = surf.bounds(i)
        for _ in range(20):
            u = rng.uniform(np.maximum(lo, -3), np.minimum(hi, 3))
            c = surf.point(u, i, NP)
            n_in, t1, t2 = surf.frame(u, i, NP)
            assert abs(obj.surface_distance(c)[0]) < 1e-12
            frame = np.stack([n_in, t1, t2])
            np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(frame) == pytest.approx(1.0)
            # the outward normal: a step along it leaves the object by that much
            assert obj.surface_distance(c - 1e-3 * n_in)[0] == pytest.approx(1e-3, abs=1e-9)
            np.testing.assert_allclose(surf.point(surf.project(c - 2e-3 * n_in, i), i, NP), c, atol=1e-9)
    # the smooth signed distance never exceeds the exact one (conservative)
    pts = rng.normal(size=(500, 3)) * 0.06
    smooth = np.array([surf.signed_distance(p, NP) for p in pts])
    exact = obj.surface_distance(pts)
    assert np.all(smooth <= exact + 1e-12)
    # ... and close to it away from edges and corners (where a single face or the lateral surface is nearest)
    size = np.asarray(obj.size_m)
    if name == "cylinder":
        single = np.abs(pts[:, 2]) < size[1] - 0.01
    elif name == "box":
        single = (np.abs(pts) > size).sum(axis=1) <= 1
    else:
        single = np.ones(len(pts), dtype=bool)
    assert single.sum() > 50
    assert np.all((exact - smooth)[single] <= 1.5e-3)  # the smoothing costs only near edges and corners
    assert np.median((exact - smooth)[single]) < 1e-4


def test_pose_parameter_round_trip():
    rng = np.random.default_rng(1)
    for _ in range(20):
        ang = rng.uniform(-0.5, 0.5, 3)
        np.testing.assert_allclose(angles_of(rotation(ang)), ang, atol=1e-12)


# ---------------------------------------------------------------------- the grasp
def test_first_grasp_satisfies_every_constraint(nlp, grasp, hand):
    """Checked independently: numpy FK, ObjectSpec distances, dexgym.grasp's G and quality measures."""
    x, p = grasp.x, grasp.p
    assert grasp.violation < 1e-6
    parts, det = nlp.split(x), nlp.details(x, p)
    obj, kin, C = nlp.obj, HandKinematics(hand), hand.coupling_matrix()
    q = C @ parts["theta"]
    tips = kin.fingertip_positions(q)
    rot, pos = nlp.object_rotation(p), A0[:3]
    # eq. 4.12: every fingertip sphere touches the cylinder (centre one tip radius off the surface)
    dist = obj.surface_distance((tips - pos) @ rot)
    np.testing.assert_allclose(dist, [f.tip_radius_m for f in hand.fingers], atol=1e-7)
    np.testing.assert_allclose(det["tips"], tips, atol=1e-9)
    # eq. 4.1: the contact forces carry the object's weight (forces and moments about its centre)
    normals = det["normals"]
    frames = np.stack([np.stack(nlp.surface.frame(u, i, NP)) for i, u in enumerate(parts["u"])])
    frames = np.einsum("ij,nkj->nki", rot, frames)  # object -> palm frame, rows stay rows
    np.testing.assert_allclose(frames[:, 0], normals, atol=1e-9)
    G = grasp_matrix(det["contacts"], frames, pos)
    weight = np.zeros(6)
    weight[:3] = obj.total_mass_kg * np.array(nlp.options.gravity_palm)
    np.testing.assert_allclose(G @ parts["f"].reshape(-1), -weight, atol=1e-6)
    # eq. 4.10: forces inside the (safety-scaled) friction cones; eq. 4.11: joint limits
    f = parts["f"]
    mu = nlp.options.mu_safety * obj.friction
    assert np.all(np.hypot(f[:, 1], f[:, 2]) <= mu * f[:, 0] + 1e-6)
    assert np.all(f[:, 0] >= nlp.options.min_normal_n - 1e-7)
    lo, hi = hand.actuated_ranges.T
    assert np.all(parts["theta"] >= lo - 1e-9) and np.all(parts["theta"] <= hi + 1e-9)
    # eq. 4.14: no phalanx inside the object -- every link capsule's axis a link radius off the cylinder
    for fr, finger in zip(kin.finger_frames(q), hand.fingers, strict=True):
        origins = [m[:3, 3] for m in fr]
        for a, b in zip(origins[1:-1], origins[2:], strict=True):
            for s in np.linspace(0, 1, 11):
                d = obj.surface_distance(((a + s * (b - a)) - pos) @ rot)[0]
                assert d >= finger.link_radius_m - 1e-4
    # eq. 4.13: abduction ordering of the fingers opposed to the thumb (lateral tip order along palm y)
    assert np.all(np.diff(tips[1:, 1]) > 0)
    # the objective's terms are eqs. 4.5-4.7
    jacp, _ = kin.fingertip_jacobians(q)
    j_hand = np.vstack([jacp[i] @ C for i in range(5)])  # 15 x 15, block diagonal over the fingers
    terms = nlp.terms(x, p)
    assert terms["inv_manipulability"] == pytest.approx(nlp.m_ref / manipulability(j_hand), rel=1e-6)
    assert terms["joint_range"] == pytest.approx(joint_range_index(parts["theta"], lo, hi), rel=1e-9)
    assert terms["force"] == pytest.approx(f[:, 0].sum(), rel=1e-12)


def test_sphere_grasp(hand):
    """The analytic sphere surface in the NLP (the shipped 3.5 cm sphere; the box surface is checked geometrically
    above -- the DLR/HIT II's thumb does not reach a flat face opposite four fingertips)."""
    obj = make_object("sphere")
    kin = HandKinematics(hand)
    a0 = np.array([-0.065, 0.0, 0.19, 0.0, 0.0, 0.0])
    pinv = np.linalg.pinv(hand.coupling_matrix())
    theta = pinv @ hand.open_pose + 0.1 * (pinv @ hand.close_pose - pinv @ hand.open_pose)
    tips = kin.fingertip_positions(hand.coupling_matrix() @ theta)
    surface = make_surface(obj, (tips - a0[:3]) @ ROT0)
    nlp = GraspNLP(hand, obj, options=NLPOptions(joint_margin_rad=np.deg2rad(0.5)), surface=surface)
    p = nlp.parameters(a0, ROT0)
    sol = nlp.solve(p, nlp.initial_guess(theta, p))
    assert sol.success, sol.status
    assert sol.violation < 1e-6
    tips = kin.fingertip_positions(hand.coupling_matrix() @ nlp.split(sol.x)["theta"])
    np.testing.assert_allclose(obj.surface_distance((tips - a0[:3]) @ ROT0), 0.010, atol=1e-6)


# ---------------------------------------------------------------------- sensitivities
@pytest.fixture(scope="module")
def starts(hand):
    """The in-hand tasks' start grasps of the seed-002 cylinder: its reference grasp has room to roll (the upright
    grasp of ``grasp`` has joints at their limits, which block rolling in some directions)."""
    return InHandStarts(hand, make_object("cylinder"))


@pytest.fixture(scope="module")
def rolling(starts):
    return starts.rolling_nlp


@pytest.fixture(scope="module")
def held(starts):
    """The reference grasp as the start of a rolling manipulation (its held contacts its own)."""
    palm_rot0 = np.asarray(starts.hand.mount_rot, dtype=float).T
    sol = starts.reference(*starts.reference_pose(palm_rot0), palm_rot0)
    assert sol.success and sol.violation < 1e-6, sol.status
    return sol


@pytest.mark.parametrize("model", ["free", "rolling"])
def test_sensitivity_matches_finite_differences(nlp, rolling, grasp, held, model):
    """dx*/da (eqs. 4.18-4.24) against differences of ipopt optima at a +- h e_k (held contacts fixed).

    Where the active set is the same on both sides the central difference must match (also where the optimum
    curves strongly, as the rolling grasp's forces do: forward and backward differences then disagree at O(h) but
    their mean is O(h^2) off); at a kink the sensitivity (of the current active set) must match one side.
    """
    problem, s0 = (nlp, grasp) if model == "free" else (rolling, held)
    a0 = problem.pose_of(s0.p)
    sens = KKTSensitivity(problem)
    dxda, _, _ = sens.sensitivity(s0)
    smooth = 0
    for k in range(6):
        h = 2e-5 if k < 3 else 2e-4
        e = np.zeros(6)
        e[k] = h
        sp = problem.solve(problem.with_pose(s0.p, a0 + e), s0.x, s0.lam_g, s0.lam_x)
        sm = problem.solve(problem.with_pose(s0.p, a0 - e), s0.x, s0.lam_g, s0.lam_x)
        assert sp.success and sm.success
        fwd, bwd = (sp.x - s0.x) / h, (s0.x - sm.x) / h
        scale = max(1.0, np.abs(fwd).max(), np.abs(bwd).max())
        err_c = np.abs(0.5 * (fwd + bwd) - dxda[:, k]).max() / scale
        side = min(np.abs(fwd - dxda[:, k]).max(), np.abs(bwd - dxda[:, k]).max()) / scale
        if np.abs(fwd - bwd).max() / scale < 0.02:
            smooth += 1
            assert err_c < 0.02, (model, k, err_c)
        else:
            assert err_c < 0.02 or side < 0.05, (model, k, err_c, side)
    assert smooth >= 3  # the test must have compared real derivatives


def test_predictor_corrector_tracks_the_resolved_path(nlp, grasp):
    task = np.array([0.0, 0.0, -0.003, 0.0, 0.06, 0.0])
    ratios, drift = {}, {}
    for corr in (0, 1):
        sens = KKTSensitivity(nlp, corrector_iterations=corr)
        s, r, out = grasp, grasp, []
        for k in range(1, 11):
            a = A0 + task * k / 10
            s = sens.step(s, a)
            r = nlp.solve(nlp.with_pose(grasp.p, a), r.x, r.lam_g, r.lam_x)
            out.append((s.objective / r.objective, s.violation, np.abs(s.x - r.x).max()))
        ratios[corr] = np.array(out)
        drift[corr] = ratios[corr][:, 2].max()
    corrected = ratios[1]
    assert np.all(np.abs(corrected[:, 0] - 1.0) < 1e-4)
    assert corrected[:, 1].max() < 1e-5
    assert drift[1] < 1e-3
    assert drift[0] > 10 * drift[1]  # the corrector removes the predictor's linearisation drift


def test_reused_hessian_steps_reuse_the_sensitivity_and_still_track_the_path(nlp, grasp):
    """hessian_refresh=5: four of five steps reuse the cached KKT evaluation *and* its dx/da (the same linear system,
    not solved again); the corrector, on fresh first-order data, keeps them on the re-solved path."""
    task = np.array([0.0, 0.0, -0.003, 0.0, 0.06, 0.0])
    sens = KKTSensitivity(nlp, corrector_iterations=1, hessian_refresh=5)
    solves = []
    original = sens._sensitivity
    sens._sensitivity = lambda ev, active: solves.append(1) or original(ev, active)
    s, r, events = grasp, grasp, 0
    for k in range(1, 11):
        a = A0 + task * k / 10
        s = sens.step(s, a)
        events += sens.last_report.events
        r = nlp.solve(nlp.with_pose(grasp.p, a), r.x, r.lam_g, r.lam_x)
        assert abs(s.objective / r.objective - 1.0) < 1e-3 and s.violation < 1e-4, k
    # 10 steps, a refresh every 5: 2 solves (not 10), plus two for each active-set change (the event's own
    # solve and the fresh evaluation of the next step)
    assert len(solves) <= 2 + 2 * events, (len(solves), events)


# ---------------------------------------------------------------------- rolling contacts
def test_rolling_residual_integrates_a_sphere_rolling_around_a_cylinder():
    """A sphere (r) carried around a fixed cylinder (R) through psi about its axis rolls without slipping when it
    turns by psi (R + r) / r; the contact then travels the arc R psi on both surfaces. Integrated step by step as
    the planner does (the held points advanced to each new contact), with the sphere's turn solved from the
    residual alone."""
    big_r, r, psi_total, n = 0.03, 0.01, 0.6, 200
    axis = np.array([0.0, 0.0, 1.0])

    def e_r(psi):
        return np.array([np.cos(psi), np.sin(psi), 0.0])

    def e_psi(psi):
        return np.array([-np.sin(psi), np.cos(psi), 0.0])

    def rot_z(b):
        return np.array([[np.cos(b), -np.sin(b), 0.0], [np.sin(b), np.cos(b), 0.0], [0.0, 0.0, 1.0]])

    def residual(psi, beta, c_ref, d_ref):
        centre = (big_r + r) * e_r(psi)
        return rolling_residual(centre, rot_z(beta), d_ref, np.zeros(3), np.eye(3), c_ref, (axis, e_psi(psi)))

    psi, beta = 0.0, 0.0
    d0 = rot_z(beta).T @ (-r * e_r(psi))  # the first contact on the sphere, sphere frame
    for k in range(1, n + 1):
        c_ref, d_ref = big_r * e_r(psi), rot_z(beta).T @ (-r * e_r(psi))  # held: the current contact
        psi_new = psi_total * k / n
        # the residual is linear near the solution: one secant step from two trial turns
        b0, b1 = beta, beta + 1e-3
        f0, f1 = residual(psi_new, b0, c_ref, d_ref)[1], residual(psi_new, b1, c_ref, d_ref)[1]
        beta_new = b0 - f0 * (b1 - b0) / (f1 - f0)
        assert abs(residual(psi_new, beta_new, c_ref, d_ref)[0]) < 1e-15  # nothing slides along the axis
        psi, beta = psi_new, beta_new
    assert beta == pytest.approx(psi_total * (big_r + r) / r, rel=1e-3)
    d_end = rot_z(beta).T @ (-r * e_r(psi))
    travel_sphere = r * np.arccos(np.clip(d0 @ d_end / r**2, -1, 1))
    assert travel_sphere == pytest.approx(big_r * psi_total, rel=1e-3)
    # sliding instead (the sphere carried round 0.01 rad without turning): its held point moves with the centre
    sliding = residual(0.01, 0.0, big_r * e_r(0.0), -r * e_r(0.0))
    assert abs(sliding[1]) == pytest.approx((big_r + r) * 0.01, rel=1e-3)


def test_rolling_nlp_rows_are_the_rolling_residual(rolling, held, hand):
    """The NLP's ``rolling`` rows, evaluated at a perturbed point, equal :func:`rolling_residual` computed with the
    numpy kinematics and surfaces."""
    rng = np.random.default_rng(5)
    x = held.x + rng.normal(size=held.x.shape) * 1e-3
    p = rolling.with_pose(held.p, rolling.pose_of(held.p) + np.array([1e-3, -1e-3, 5e-4, 0.01, -0.02, 0.01]))
    g = np.asarray(rolling.f_g(x, p)).ravel()[rolling.layout.g["rolling"]]
    kin = HandKinematics(hand)
    poses = kin.fingertip_poses(hand.coupling_matrix() @ rolling.split(x)["theta"])
    rot = rolling.object_rotation(p)
    c_ref = p[rolling.layout.p["c_ref"]].reshape(-1, 3)
    d_ref = p[rolling.layout.p["d_ref"]].reshape(-1, 3)
    expected = []
    for i, u in enumerate(rolling.split(x)["u"]):
        _, t1, t2 = (rot @ v for v in rolling.surface.frame(u, i, NP))
        expected += rolling_residual(poses[i, :3, 3], poses[i, :3, :3], d_ref[i], p[:3], rot, c_ref[i], (t1, t2))
    np.testing.assert_allclose(g, expected, atol=1e-12)


def test_rolling_plan_keeps_contacts_from_sliding(rolling, held, hand):
    """Along a rolling plan the held material points never separate tangentially by more than second order, while
    the free NLP's plan of the same motion slides its contacts over the object."""
    planner = SensitivityPlanner(rolling)
    target = rolling.pose_of(held.p) + np.array([0.0, 0.0, -0.002, 0.03, 0.0, 0.0])
    plan = planner.plan(held, target, 10)
    assert all(s.success and s.violation < 1e-5 for s in plan)
    assert np.allclose(rolling.pose_of(plan[-1].p), target)
    kin = HandKinematics(hand)
    worst = 0.0
    for a, b in zip(plan[:-1], plan[1:], strict=True):
        c_ref, d_ref = rolling.held_contacts(a.x, a.p)  # the contacts at the start of the step
        pose = kin.fingertip_poses(hand.coupling_matrix() @ rolling.split(b.x)["theta"])
        rot = rolling.object_rotation(b.p)
        on_tip = pose[:, :3, 3] + np.einsum("nij,nj->ni", pose[:, :3, :3], d_ref)
        on_obj = b.p[:3] + c_ref @ rot.T
        normals = rolling.details(b.x, b.p)["normals"]
        sep = on_tip - on_obj
        tangential = sep - np.sum(sep * normals, axis=1, keepdims=True) * normals
        worst = max(worst, float(np.abs(tangential).max()))
    assert worst < 1e-6  # m: no slip (the steps move the contacts ~0.1 mm)
    # the contacts roll: they move on the object, by less than the object moves
    c0, c1 = rolling.contact_points_object(held.x), rolling.contact_points_object(plan[-1].x)
    assert 1e-5 < np.linalg.norm(c1 - c0, axis=1).max() < 2e-3


def test_infeasible_rolling_step_is_reported(rolling, held):
    """A pose the hand cannot reach by rolling (far beyond the joints' room) fails; it is not planned."""
    planner = SensitivityPlanner(rolling, fallback_violation=1e-4, fallback_max_iter=30)
    far = planner.step(held, rolling.pose_of(held.p) + np.array([0.03, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert not (far.success and far.violation < 1e-4)


def test_synergy_restricted_nlp(hand, grasp, nlp):
    """With P = I the synergy NLP is the fully actuated one; its references always lie in qbar + span(P^T)."""
    n_a = hand.n_actuators
    full = SynergyActuation(np.zeros(n_a), np.eye(n_a), -np.full(n_a, 3.0), np.full(n_a, 3.0))
    syn = GraspNLP(hand, nlp.obj, options=nlp.options, synergy=full)
    p = syn.parameters(A0, ROT0)
    x0 = syn.initial_guess(nlp.split(grasp.x)["theta"], p)
    x0[: nlp.layout.nx] = grasp.x
    x0[syn.layout.x["sigma"]] = nlp.details(grasp.x, grasp.p)["theta_cmd"]
    s = syn.solve(p, x0)
    assert s.success and s.objective == pytest.approx(grasp.objective, rel=1e-6)
    # a 3-dimensional subspace through the grasp's own references: the solution's references stay in it
    rng = np.random.default_rng(3)
    basis = np.linalg.qr(rng.normal(size=(n_a, 3)))[0].T
    ref = nlp.details(grasp.x, grasp.p)["theta_cmd"]
    sub = SynergyActuation(ref, basis, -np.ones(3), np.ones(3))
    syn3 = GraspNLP(hand, nlp.obj, options=nlp.options, synergy=sub)
    p3 = syn3.parameters(A0, ROT0)
    x3 = np.concatenate([grasp.x, np.zeros(3)])
    s3 = syn3.solve(p3, x3)
    assert s3.success and s3.violation < 1e-6
    refs = syn3.details(s3.x, p3)["theta_cmd"]
    sigma = syn3.split(s3.x)["sigma"]
    np.testing.assert_allclose(refs, ref + basis.T @ sigma, atol=1e-7)


def test_bad_arguments(hand, nlp):
    with pytest.raises(ValueError, match="a must be the 6-vector"):
        nlp.parameters(np.zeros(3), ROT0)
    with pytest.raises(ValueError, match="c_ref must be 5 finite contact points"):
        nlp.parameters(A0, ROT0, c_ref=np.zeros((4, 3)))
    with pytest.raises(ValueError, match="contact_model='sliding'"):
        GraspNLP(hand, nlp.obj, contact_model="sliding")
    with pytest.raises(ValueError, match="method='newton'.*sensitivity"):
        SensitivityPlanner(nlp, method="newton")
    with pytest.raises(ValueError, match="corrector_iterations"):
        KKTSensitivity(nlp, corrector_iterations=-1)
    with pytest.raises(ValueError, match="mu_safety"):
        NLPOptions(mu_safety=1.5)
    with pytest.raises(ValueError, match="guess_points_obj"):
        make_surface(ObjectSpec("b", "box", (0.02, 0.02, 0.02), 0.1))


def test_holding_planner_lets_a_blocked_finger_go(starts, held):
    """Lowering the cylinder 4 mm (-y) while lifting it 5 mm (+z) drives a finger to its joint limit: the plan of all
    five fingers stops there, the holding planner lets that finger go (never the thumb), lifts it off and goes on
    with the others; the released fingertip is clear of the object."""
    from dexgym.planner.holding import LIFT_M
    from dexgym.planner.in_hand import command_delta

    command = np.array([0.0, -0.004, 0.005, 0.0, 0.0, 0.0])
    starts.holding.release = False
    try:
        stuck = starts.roll(held, command_delta(command))
    finally:
        starts.holding.release = True
    steps = starts.roll_steps(command_delta(command))
    assert len(stuck) - 1 < steps  # blocked without releasing
    path = starts.roll(held, command_delta(command))
    assert len(path) > len(stuck)
    sol, fingers, lifted = path[-1]
    assert len(fingers) < 5 and 0 in fingers and lifted and 0 not in lifted
    hold = starts.holding
    hold.start_from(sol, fingers, lifted)
    theta = hold.theta()
    kin = HandKinematics(hold.hand)
    tips = kin.fingertip_positions(hold.hand.coupling_matrix() @ theta)
    nlp = hold.nlp
    pos, rot = nlp.planned_pose(sol.x, sol.p)[:3], nlp.object_rotation(sol.p, sol.x)
    for finger in lifted:
        gap = nlp.obj.surface_distance((tips[finger] - pos) @ rot)[0] - hold.hand.fingers[finger].tip_radius_m
        assert gap > 0.5 * LIFT_M


# ---------------------------------------------------------------------- mobility (dexgym.planner.mobility)
@pytest.mark.parametrize(("hand", "expected"), [("dlr_hit2", 6), ("dlr_hit2_synergy", 4)])
def test_mobility_of_the_first_in_hand_grasp_counts_the_synergies(hand, expected):
    """By hand (the module docstring's count): under rolling contacts the fully actuated hand can move the object
    in all 6 pose directions, the 4-synergy hand in exactly n_s = 4 -- whatever the solver."""
    import gymnasium as gym

    from dexgym.experts import make_expert
    from dexgym.planner.mobility import MobilityAnalysis

    env = gym.make("dexgym/Translate-v0", hand=hand)
    expert = make_expert("sensitivity_planner", env)
    obs, info = env.reset(seed=0)
    expert.act(obs, info)
    m = MobilityAnalysis(expert.nlp)(expert.sol.x, expert.sol.p)
    assert m.rank == expected
    # the pose the expert's reference waits for: the reference itself, or the synergy plan's reachable pose
    followed = expert.nlp.planned_pose(expert.sol.x, expert.sol.p) if expected < 6 else expert.reference()
    np.testing.assert_allclose(expert.tracked_pose(), followed)
    assert m.directions.shape == (6, expected)
    np.testing.assert_allclose(m.directions.T @ m.directions, np.eye(expected), atol=1e-9)
    assert m.variables - m.equalities >= expected
    inside = m.directions[:, 0] * np.array([1e-3, 1e-3, 1e-3, np.pi / 180, np.pi / 180, np.pi / 180])
    assert m.residual(inside) == pytest.approx(0.0, abs=1e-9)
    assert m.residual(np.zeros(6)) == 0.0
    if expected < 6:  # a direction orthogonal to the admitted ones is wholly outside
        out = np.linalg.svd(m.directions)[0][:, -1] * np.array([1e-3] * 3 + [np.pi / 180] * 3)
        assert m.residual(out) == pytest.approx(1.0, abs=1e-9)
    env.close()


def test_mobility_rejects_a_bad_tolerance():
    from dexgym.planner.mobility import MobilityAnalysis

    with pytest.raises(ValueError, match="rtol=0"):
        MobilityAnalysis(object(), rtol=0)  # type: ignore[arg-type]
