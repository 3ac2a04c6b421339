"""dexgym.grasp mechanics: frames, G, J, cones, force closure, quality measures, the env adapter.

Hand-derived values are worked out in the comments next to each assertion.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401 - registers the environments
from dexgym.grasp import (
    EpsilonTracker,
    GraspQualityMonitor,
    check_frames,
    compatibility_index,
    complete_grasp_matrix,
    contact_bodies,
    contact_frames,
    contact_hand_jacobian,
    ferrari_canny_epsilon,
    force_closure,
    friction_margin,
    grasp_epsilon,
    grasp_matrix,
    grasp_state_from_contacts,
    hand_jacobian,
    hard_finger_selection,
    in_cone,
    in_pyramid,
    internal_forces_controllable,
    joint_range_index,
    kinematic_point_jacobians,
    link_of_body,
    manipulability,
    mujoco_point_jacobians,
    partial_grasp_matrix,
    primitive_wrenches,
    pyramid_edges,
    pyramid_halfspaces,
    q_distance,
    skew,
    solver_friction,
    transmission_ratios,
)
from dexgym.kinematics import HandKinematics
from dexgym.scene import ContactSet

RNG = np.random.default_rng(1234)


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _sphere_grasp(n: int, rng: np.random.Generator, radius: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
    p = rng.normal(size=(n, 3))
    p *= radius / np.linalg.norm(p, axis=1, keepdims=True)
    return p, contact_frames(-p)


def _cube_frictionless_grasp(a: float = 0.05, b: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """12 frictionless contacts, two per face of a cube of half-size a, offset +-b from the face centre.

    Face +-x at (+-a, 0, +-b), face +-y at (+-b, +-a, 0), face +-z at (0, +-b, +-a), normals into the cube.
    With torque scale L = b their wrenches (f, m / L) are the 4 points (+-1, +-1) in each of the
    three orthogonal planes (f_x, m_y), (f_y, m_z), (f_z, m_x) -- e.g. the contact (a, 0, b) with
    normal -x has moment (a, 0, b) x (-1, 0, 0) = (0, -b, 0).
    """
    pts, nrm = [], []
    for s in (1.0, -1.0):
        for o in (1.0, -1.0):
            pts += [(s * a, 0.0, o * b), (o * b, s * a, 0.0), (0.0, o * b, s * a)]
            nrm += [(-s, 0.0, 0.0), (0.0, -s, 0.0), (0.0, 0.0, -s)]
    pts, nrm = np.array(pts), np.array(nrm)
    return pts, contact_frames(nrm)


# ---------------------------------------------------------------------------- frames and matrices
def test_skew_is_the_cross_product():
    r, v = RNG.normal(size=3), RNG.normal(size=3)
    np.testing.assert_allclose(skew(r) @ v, np.cross(r, v), atol=1e-15)
    rs = RNG.normal(size=(4, 3))
    np.testing.assert_allclose(np.einsum("nij,j->ni", skew(rs), v), np.cross(rs, v), atol=1e-15)


def test_contact_frames_are_right_handed_deterministic_and_follow_hints():
    normals = RNG.normal(size=(20, 3))
    fr = contact_frames(normals)
    check_frames(fr)  # orthonormal rows, det +1
    np.testing.assert_allclose(fr[:, 0], normals / np.linalg.norm(normals, axis=1, keepdims=True), atol=1e-15)
    np.testing.assert_array_equal(fr, contact_frames(normals.copy()))
    np.testing.assert_allclose(np.cross(fr[:, 0], fr[:, 1]), fr[:, 2], atol=1e-15)
    # Normal +x: least aligned world axis is y (first of the tied y, z), so t = +y and o = x cross y = +z.
    np.testing.assert_allclose(contact_frames([[2.0, 0.0, 0.0]])[0], np.eye(3), atol=1e-15)
    # A hint is projected onto the tangent plane.
    hinted = contact_frames([[1.0, 0.0, 0.0]], tangent_hints=[[1.0, 0.0, 5.0]])[0]
    np.testing.assert_allclose(hinted[1], [0.0, 0.0, 1.0], atol=1e-15)
    with pytest.raises(ValueError, match="normals must be non-zero"):
        contact_frames([[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="parallel"):
        contact_frames([[0.0, 0.0, 1.0]], tangent_hints=[[0.0, 0.0, 3.0]])
    with pytest.raises(ValueError, match=r"normals must have shape \(n, 3\)"):
        contact_frames(np.ones((2, 2)))
    with pytest.raises(ValueError, match="right-handed"):
        check_frames(fr[:1] * np.array([1.0, 1.0, -1.0])[:, None])


def test_grasp_matrix_matches_eq_2_6_and_the_wrench_it_describes():
    n = 4
    pts, fr = _sphere_grasp(n, RNG)
    ref = RNG.normal(size=3) * 0.01
    g = grasp_matrix(pts, fr, ref)
    assert g.shape == (6, 3 * n)
    # G = G_complete H^T (eqs. 2.6, 2.13, 2.16)
    np.testing.assert_allclose(g, complete_grasp_matrix(pts, fr, ref) @ hard_finger_selection(n).T, atol=1e-15)
    # G~_i = P_i Rbar_i with P_i = [[I, 0], [S(c - p), I]]
    p_i = np.eye(6)
    p_i[3:, :3] = skew(pts[0] - ref)
    r_bar = np.kron(np.eye(2), fr[0].T)
    np.testing.assert_allclose(partial_grasp_matrix(pts[0], fr[0], ref), p_i @ r_bar, atol=1e-15)
    # G f is the net force and moment about ref of the world forces R_i f_i at c_i.
    f = RNG.normal(size=(n, 3))
    world = np.einsum("nji,nj->ni", fr, f)  # R_i f_i = frame^T f
    expected = np.r_[world.sum(axis=0), np.cross(pts - ref, world).sum(axis=0)]
    np.testing.assert_allclose(g @ f.reshape(-1), expected, atol=1e-14)


def test_hand_jacobian_in_contact_frames_eq_2_10():
    n, nq = 3, 7
    _, fr = _sphere_grasp(n, RNG)
    jp, jr = RNG.normal(size=(n, 3, nq)), RNG.normal(size=(n, 3, nq))
    full = contact_hand_jacobian(jp, fr, jr)
    hf = contact_hand_jacobian(jp, fr)
    assert full.shape == (6 * n, nq) and hf.shape == (3 * n, nq)
    for i in range(n):  # J~_i = Rbar_i^T Z_i
        np.testing.assert_allclose(full[6 * i : 6 * i + 6], np.kron(np.eye(2), fr[i]) @ np.vstack([jp[i], jr[i]]))
    np.testing.assert_allclose(hf, hard_finger_selection(n) @ full, atol=1e-14)  # H J~
    c = RNG.normal(size=(nq, 4))
    np.testing.assert_allclose(contact_hand_jacobian(jp, fr, coupling=c), hf @ c, atol=1e-13)
    with pytest.raises(ValueError, match="coupling must have shape"):
        contact_hand_jacobian(jp, fr, coupling=np.ones((nq + 1, 2)))


# ---------------------------------------------------------------------------- friction
def test_pyramid_edges_and_faces_eq_2_23():
    mu, ng = 0.4, 8
    s = pyramid_edges(mu, ng)
    theta = 2 * np.pi * np.arange(1, ng + 1) / ng
    np.testing.assert_allclose(s, np.c_[np.ones(ng), mu * np.cos(theta), mu * np.sin(theta)], atol=1e-15)
    np.testing.assert_allclose(s[-1], [1.0, mu, 0.0], atol=1e-15)  # an edge along +t1
    a = pyramid_halfspaces(mu, ng)
    faces_at_edges = a @ s.T  # each edge lies on exactly two faces and strictly inside the others
    assert np.all(faces_at_edges <= 1e-15)
    assert np.all(np.sum(np.abs(faces_at_edges) < 1e-12, axis=0) == 2)
    # A tangential load midway between two edges needs f_n = |f_t| / (mu cos(pi / n_g)).
    phi = theta[0] + np.pi / ng
    f_mid = np.array([1.0 / (mu * np.cos(np.pi / ng)), np.cos(phi), np.sin(phi)])
    assert abs((a @ f_mid).max()) < 1e-14
    # Inner approximation: random pyramid forces are inside the exact cone; the cone's boundary
    # between edges is outside the pyramid.
    forces = RNG.uniform(0, 1, size=(200, ng)) @ s
    assert in_pyramid(forces, mu, ng).all() and in_cone(forces, mu, tol=1e-12).all()
    boundary = np.array([[1.0, mu * np.cos(phi), mu * np.sin(phi)]])
    assert in_cone(boundary, mu, tol=1e-12).all() and not in_pyramid(boundary, mu, ng, tol=1e-9).any()
    # mu = 0: the faces force f_t = 0 only
    np.testing.assert_allclose(pyramid_halfspaces(0.0, 4)[:, 0], 0.0)
    with pytest.raises(ValueError, match="mu must be finite and non-negative"):
        pyramid_edges(-0.1)
    with pytest.raises(ValueError, match="n_edges must be an integer >= 3"):
        pyramid_halfspaces(0.5, 2)


def test_exact_cone_and_friction_margin():
    mu = 0.5
    f = np.array([[2.0, 0.6, 0.8], [1.0, 0.0, 0.5], [1.0, 0.3, 0.4], [-1.0, 0.0, 0.0]])
    # margins mu f_n - |f_t|: 1 - 1 = 0, 0.5 - 0.5 = 0, 0.5 - 0.5 = 0, -0.5
    np.testing.assert_array_equal(in_cone(f, mu, tol=1e-12), [True, True, True, False])
    assert friction_margin(f[:3], mu) == pytest.approx(0.0, abs=1e-15)
    assert friction_margin(f, mu) == pytest.approx(-0.5)
    assert friction_margin(np.array([[2.0, 0.3, 0.4]]), [0.5]) == pytest.approx(0.5)  # 1 - 0.5
    assert friction_margin(np.zeros((0, 3)), 0.5) == np.inf
    with pytest.raises(ValueError, match=r"mu must be a scalar or have shape \(4,\)"):
        friction_margin(f, [0.5, 0.5])


# ---------------------------------------------------------------------------- force closure
def _box_grasp(mu_faces: int = 2, a: float = 0.03, h: float = 0.02):
    """Contacts on the faces x = +-a of a box, at z = +-h (two per face) or z = 0 (one per face)."""
    zs = (h, -h) if mu_faces == 2 else (0.0,)
    pts = np.array([(s * a, 0.0, z) for s in (-1.0, 1.0) for z in zs])
    return pts, contact_frames(-np.sign(pts[:, :1]) * np.array([[1.0, 0.0, 0.0]]))


def test_force_closure_antipodal_box_with_friction():
    pts, fr = _box_grasp(2)
    g = grasp_matrix(pts, fr, np.zeros(3))
    res = force_closure(g, 0.5)
    assert res.force_closure and res.rank_g == 6 and res.status == "optimal" and res.solver == "daqp"
    assert res.margin > 0.1
    lam = res.internal_force
    np.testing.assert_allclose(g @ lam.reshape(-1), 0.0, atol=1e-9)  # an internal force
    assert in_pyramid(lam, 0.5, 8, tol=1e-9).all()
    # the exact cone and the Clarabel path agree
    exact = force_closure(g, 0.5, cone="exact")
    assert exact.force_closure and exact.solver == "clarabel" and exact.margin >= res.margin - 1e-7
    # Two hard-finger antipodal contacts cannot resist a moment about the line through them:
    # rank G = 5, although a squeezing internal force strictly inside the cones exists.
    pts2, fr2 = _box_grasp(1)
    res2 = force_closure(grasp_matrix(pts2, fr2, np.zeros(3)), 0.5)
    assert not res2.force_closure and res2.rank_g == 5 and res2.margin > 0


def test_force_closure_false_without_friction_and_with_uncontrollable_internal_forces():
    pts, fr = _box_grasp(1)
    res = force_closure(grasp_matrix(pts, fr, np.zeros(3)), 0.0)
    assert not res.force_closure and res.rank_g < 6
    pts, fr = _box_grasp(2)
    g = grasp_matrix(pts, fr, np.zeros(3))
    assert not force_closure(g, 0.0).force_closure  # four frictionless contacts: rank 4
    assert not force_closure(g, 0.0, cone="exact").force_closure
    # Friction on one side only is not enough for a squeeze.
    assert not force_closure(g, [0.5, 0.5, 0.0, 0.0]).force_closure
    # Condition 2: J^T that cannot act on the internal forces (all contacts on one rigid, fixed link).
    j_ok = np.eye(12)
    j_bad = np.zeros((12, 3))
    j_bad[:3] = np.eye(3)
    assert internal_forces_controllable(g, j_ok) and not internal_forces_controllable(g, j_bad)
    res = force_closure(g, 0.5, J=j_bad)
    assert res.internal_controllable is False and not res.force_closure
    assert force_closure(g, 0.5, J=j_ok).force_closure


def test_force_closure_of_twelve_frictionless_contacts_and_random_grasps_agree_across_solvers():
    pts, fr = _cube_frictionless_grasp()
    g = grasp_matrix(pts, fr, np.zeros(3))
    assert force_closure(g, 0.0).force_closure  # frictionless form closure
    assert force_closure(g, 0.0, cone="exact").force_closure
    rng = np.random.default_rng(7)
    for _ in range(30):
        n = int(rng.integers(2, 6))
        pts, fr = _sphere_grasp(n, rng)
        g = grasp_matrix(pts, fr, np.zeros(3))
        mu = float(rng.choice([0.0, 0.2, 0.6]))
        pyr, exact = force_closure(g, mu, 8), force_closure(g, mu, cone="exact")
        assert not (pyr.force_closure and not exact.force_closure)  # the pyramid is inscribed
        if pyr.force_closure:
            assert ferrari_canny_epsilon(primitive_wrenches(g, mu, 8, 0.03)) > 0


# ---------------------------------------------------------------------------- quality measures
def test_epsilon_of_the_twelve_contact_cube_by_hand():
    # With L = b the primitive wrenches are (+-1, +-1) in three orthogonal planes; the support
    # function of their hull is h(u) = max_k |u_k|_1 (u_k the projection on plane k), and
    # min_{|u|=1} max_k |u_k|_1 = 1/sqrt(3): every |u_k|_1 >= |u_k|_2 and some |u_k|_2 >= 1/sqrt(3).
    # With L = 2b the planes hold (+-1, +-1/2): h_k(u_k) >= |u_k|_2 / 2 -> epsilon = 1/(2 sqrt(3)).
    b = 0.02
    pts, fr = _cube_frictionless_grasp(b=b)
    g = grasp_matrix(pts, fr, np.zeros(3))
    assert grasp_epsilon(g, 0.0, torque_scale_m=b) == pytest.approx(1 / np.sqrt(3), rel=1e-9)
    assert grasp_epsilon(g, 0.0, torque_scale_m=2 * b) == pytest.approx(1 / (2 * np.sqrt(3)), rel=1e-9)
    # Friction only adds wrenches: epsilon grows with mu.
    e0, e1, e2 = (grasp_epsilon(g, mu, 8, b) for mu in (0.0, 0.2, 0.5))
    assert e0 < e1 < e2
    # Rotating and translating the whole grasp about the reference changes nothing.
    rot = _random_rotation(RNG)
    shift = RNG.normal(size=3)
    g_rot = grasp_matrix(pts @ rot.T + shift, np.einsum("ij,nkj->nki", rot, fr), shift)
    assert grasp_epsilon(g_rot, 0.2, 8, b) == pytest.approx(e1, rel=1e-9)


def test_epsilon_reference_polytopes_and_degenerate_sets():
    eye = np.eye(6)
    assert ferrari_canny_epsilon(np.vstack([eye, -eye])) == pytest.approx(1 / np.sqrt(6))  # cross-polytope
    cube = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6)).reshape(6, -1).T
    assert ferrari_canny_epsilon(cube) == pytest.approx(1.0)
    assert ferrari_canny_epsilon(cube + np.r_[1.5, np.zeros(5)]) == 0.0  # origin outside
    assert ferrari_canny_epsilon(np.vstack([eye[:5], -eye[:5]])) == 0.0  # flat (rank 5)
    pts, fr = _box_grasp(1)  # two hard-finger contacts: rank 5
    assert grasp_epsilon(grasp_matrix(pts, fr, np.zeros(3)), 0.5, 8, 0.03) == 0.0


def test_q_distance_by_hand():
    b = 0.02
    pts, fr = _cube_frictionless_grasp(b=b)
    w = primitive_wrenches(grasp_matrix(pts, fr, np.zeros(3)), 0.0, torque_scale_m=b)
    # Q = conv{+-e_k}: the largest s with s e_k in W is 1 for every k (the point (1, 0) of a square
    # [-1, 1]^2), so d_Q = -1.
    assert q_distance(w) == pytest.approx(-1.0, rel=1e-9)
    # Q = [-1, 1]^6: s (1, ..., 1) has gauge 3 s in W (the sum over the three squares of the
    # inf-norm gauge of (s, s)), so s* = 1/3.
    cube = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6)).reshape(6, -1).T
    assert q_distance(w, cube) == pytest.approx(-1 / 3, rel=1e-9)
    # Outside: W = conv{2 e_1 +- e_k}, Q = conv{+-e_k}: min s with |x|_1 <= s, |x - 2 e_1|_1 <= 1 is 1.
    eye = np.eye(6)
    assert q_distance(np.vstack([eye, -eye]) + 2 * eye[0]) == pytest.approx(1.0, abs=1e-8)
    # For a Q inside the unit ball the depth is at least epsilon.
    dirs = RNG.normal(size=(200, 6))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    assert -q_distance(w, dirs) >= ferrari_canny_epsilon(w) - 1e-12
    with pytest.raises(ValueError, match="origin strictly inside"):
        q_distance(w, np.abs(cube))


def test_manipulability_joint_range_transmission_and_compatibility():
    assert manipulability(np.diag([2.0, 3.0, 0.5])) == pytest.approx(3.0)  # sqrt(det) = |2 * 3 * 0.5|
    j = np.array([[1.0, 0.0, 1.0], [0.0, 2.0, 0.0]])
    assert manipulability(j) == pytest.approx(np.sqrt(np.linalg.det(j @ j.T)))  # det [[2, 0], [0, 4]] = 8
    assert manipulability(j) == pytest.approx(np.sqrt(8.0))
    assert manipulability(np.ones((3, 2))) == 0.0  # more rows than rank
    # Q = ((0.5 - 0.5)/1)^2 + ((1 - 0)/2)^2 = 0.25 for ranges [0, 1] and [-1, 1]
    assert joint_range_index([0.5, 1.0], [0.0, -1.0], [1.0, 1.0]) == pytest.approx(0.25)
    with pytest.raises(ValueError, match="q_max must exceed q_min"):
        joint_range_index([0.0], [1.0], [1.0])
    jf = np.diag([2.0, 1.0, 0.5])  # r_k = [u^T J J^T u]^(-1/2): 1/2 along x, 2 along z
    np.testing.assert_allclose(transmission_ratios(jf, np.eye(3)), [0.5, 1.0, 2.0])
    assert transmission_ratios(np.diag([1.0, 1.0, 0.0]), [[0.0, 0.0, 1.0]])[0] == np.inf
    # c = sum_i w_i sum_k r_k^2 over given directions: (1/4 + 1 + 4) w_1 + (1/4) w_2
    c = compatibility_index([jf, jf], 0.5, weights=[1.0, 2.0], directions=[np.eye(3), np.eye(3)[:1]])
    assert c == pytest.approx(5.25 + 0.5)
    # default directions: the 8 pyramid edges, r_k^2 = 1 / (u_k^T J J^T u_k)
    u = pyramid_edges(0.5, 8)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    assert compatibility_index([jf], 0.5) == pytest.approx(np.sum(1.0 / np.einsum("ki,ij,kj->k", u, jf @ jf.T, u)))


def test_epsilon_tracker_bound_holds_and_recomputes_on_contact_changes():
    pts, fr = _sphere_grasp(5, np.random.default_rng(3))
    mu = 0.6
    tracker = EpsilonTracker(abs_tol=0.05, rel_tol=0.5)
    w = primitive_wrenches(grasp_matrix(pts, fr, np.zeros(3)), mu, 8, 0.03)
    est, bound = tracker(w, key="a")
    assert bound == 0.0 and est == pytest.approx(ferrari_canny_epsilon(w))
    rng = np.random.default_rng(4)
    cached = 0
    for _ in range(25):
        pts = pts + rng.normal(size=pts.shape) * 2e-4
        fr = contact_frames(-pts)
        w = primitive_wrenches(grasp_matrix(pts, fr, np.zeros(3)), mu, 8, 0.03)
        est, bound = tracker(w, key="a")
        exact = ferrari_canny_epsilon(w)
        assert est - bound - 1e-12 <= exact <= est + 1e-12  # the stated interval holds
        cached += bound > 0
    assert cached > 0 and tracker.n_cached > 0
    n_exact = tracker.n_exact
    tracker(w, key="b")  # another contact set: recomputed
    assert tracker.n_exact == n_exact + 1


# ---------------------------------------------------------------------------- a real dexgym scene
@pytest.fixture(scope="module")
def held_env():
    env = gym.make("dexgym/HoldForce-v0", disturbances=())
    env.reset(seed=0)
    yield env.unwrapped
    env.close()


def test_mujoco_and_kinematic_contact_jacobians_agree(held_env):
    u = held_env
    sc, d = u.scene, u.data
    state = grasp_state_from_contacts(u.contacts, d.xipos[sc.object_body], 0.3, validate_frames=True)
    assert state.n_contacts >= 3
    bodies = contact_bodies(sc, d, state)
    jp, jr = mujoco_point_jacobians(u.model, d, state.points, bodies, sc.joint_dof)
    kin = HandKinematics(u.hand)
    links = [link_of_body(u.model, kin, b) for b in bodies]
    q = d.qpos[sc.joint_qpos]
    jp2, jr2 = kinematic_point_jacobians(
        kin, q, state.points, [f for f, _ in links], [k for _, k in links], u.palm_pose
    )
    np.testing.assert_allclose(jp, jp2, atol=1e-8)
    np.testing.assert_allclose(jr, jr2, atol=1e-8)
    # In the contact frames and actuated coordinates: (3n, n_actuators) = J_joints C.
    j_act = hand_jacobian(sc, d, state)
    j_joint = hand_jacobian(sc, d, state, actuated=False)
    assert j_act.shape == (3 * state.n_contacts, u.hand.n_actuators)
    np.testing.assert_allclose(j_act, contact_hand_jacobian(jp2, state.frames) @ sc.coupling, atol=1e-8)
    np.testing.assert_allclose(j_act, j_joint @ sc.coupling, atol=1e-12)
    with pytest.raises(ValueError, match="bodies must be"):
        mujoco_point_jacobians(u.model, d, state.points, bodies[:-1], sc.joint_dof)


def test_grasp_state_balances_the_held_object_and_monitor_reports(held_env):
    u = held_env
    sc, d = u.scene, u.data
    state = grasp_state_from_contacts(u.contacts, d.xipos[sc.object_body], 1.0)
    mass = float(u.model.body_mass[sc.object_bodies].sum())
    gravity = np.r_[mass * u.model.opt.gravity, np.zeros(3)]
    # The settled object is (nearly) static: the solver's contact forces carry its weight.
    residual = state.G @ state.forces.reshape(-1) + gravity
    assert np.abs(residual[:3]).max() < 0.02 * mass * 9.81
    # The solver's forces lie in the friction cones of the coefficients MuJoCo applies.
    mu_sim = solver_friction(sc, d, state)
    assert mu_sim.shape == (state.n_contacts,) and np.all(mu_sim > 0)
    assert friction_margin(state.forces, mu_sim) >= -1e-9
    assert np.all(state.forces[:, 0] >= 0)
    monitor = GraspQualityMonitor(torque_scale_m=sc.obj.size_m[0])
    quality = monitor(state)
    assert set(quality) == {"force_closure", "epsilon", "epsilon_error_bound", "friction_margin"}
    assert isinstance(quality["force_closure"], bool)
    assert quality["epsilon"] >= 0 and quality["epsilon_error_bound"] == 0.0
    assert quality["friction_margin"] == pytest.approx(friction_margin(state.forces, 1.0))
    tips = grasp_state_from_contacts(u.contacts, d.xipos[sc.object_body], 1.0, tips_only=True)
    assert tips.is_tip.all() and tips.n_contacts == int(u.contacts.is_tip.sum())
    none = ContactSet(
        finger=np.zeros(0, dtype=int),
        is_tip=np.zeros(0, dtype=bool),
        pos=np.zeros((0, 3)),
        normal=np.zeros((0, 3)),
        force=np.zeros((0, 3)),
        frame=np.zeros((0, 3, 3)),
    )
    empty = GraspQualityMonitor()(grasp_state_from_contacts(none, np.zeros(3), 1.0))
    assert empty == {"friction_margin": np.inf, "force_closure": False, "epsilon": 0.0, "epsilon_error_bound": 0.0}
    with pytest.raises(ValueError, match="epsilon="):
        GraspQualityMonitor(epsilon="sometimes")
